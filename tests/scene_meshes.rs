//! Mesh files: OBJ (groups, normals, missing .mtl) and PLY (ASCII, binary LE and BE)
//! written to a temporary folder and loaded through `.scn` files; the scale series; and
//! a mutation sweep checking that corrupt input gives an error, never a panic.

use glam::Vec3;
use pathlight::scene::{
    LoadedScene, MemoryMeshes, Mesh, Shape, load_scene, parse_scene, scale_scene,
    write_scale_series,
};
use std::collections::HashMap;
use std::path::Path;

/// Writes `mesh` and a scene using it (`mesh NAME args`) into a fresh folder; loads it.
fn load_with_mesh(name: &str, bytes: &[u8], args: &str) -> (LoadedScene, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("m")).unwrap();
    std::fs::write(dir.path().join("m").join(name), bytes).unwrap();
    let scn = dir.path().join("s.scn");
    std::fs::write(
        &scn,
        format!("screen 4 4\ncamera 0 0 9 1\nlight 1 1 1\nsphere 0 0 20 1\nbrdf 0.5 0.5 0.5 0 0 0 1\nmesh m/{name} {args}\n"),
    )
    .unwrap();
    let l = load_scene(&scn).unwrap_or_else(|e| panic!("{e}"));
    (l, dir)
}

fn only_mesh(l: &LoadedScene) -> &Mesh {
    match l.scene.shapes.last() {
        Some(Shape::Mesh(m)) => m,
        other => panic!("expected a mesh, got {other:?}"),
    }
}

const OBJ: &str = "\
mtllib missing.mtl
o first
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vn 0 0 2
usemtl nothing
f 1//1 2//1 3//1 4//1
g second
v 0 0 1
v 1 0 1
v 0 1 1
vn 0 0 1
f -3//1 -2//1 -1//1
";

#[test]
fn obj_groups_normals_and_missing_mtl() {
    let (l, _dir) = load_with_mesh("a.obj", OBJ.as_bytes(), "0 0 0 1");
    let m = only_mesh(&l);
    // A quad (two fan triangles) and a triangle, from two objects merged into one mesh.
    assert_eq!(m.triangles.len(), 3);
    assert_eq!(m.normals.len(), m.positions.len());
    for n in &m.normals {
        assert!((*n - Vec3::Z).length() < 1e-6, "normal {n} (renormalised)");
    }
    let zs: Vec<f32> = m
        .triangles
        .iter()
        .map(|t| m.positions[t[0] as usize].z)
        .collect();
    assert_eq!(zs, [0.0, 0.0, 1.0]);
}

#[test]
fn obj_transform_rotates_normals() {
    // translate (1,2,3) · scale 2 · rotate x 90: y → z, z → −y.
    let (l, _dir) = load_with_mesh("a.obj", OBJ.as_bytes(), "1 2 3 2 x 90");
    let m = only_mesh(&l);
    let p = m.positions[m.triangles[0][2] as usize]; // (1,1,0) in the file
    assert!((p - Vec3::new(3.0, 2.0, 5.0)).length() < 1e-5, "{p}");
    for n in &m.normals {
        assert!((*n - Vec3::NEG_Y).length() < 1e-6, "{n}");
    }
}

#[test]
fn zero_area_triangles_are_dropped_with_a_note() {
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 3 3 1\n";
    let (l, _dir) = load_with_mesh("d.obj", obj.as_bytes(), "0 0 0 1");
    assert_eq!(only_mesh(&l).triangles, vec![[0, 1, 2]]);
    assert!(
        only_mesh(&l).normals.is_empty(),
        "no vn lines: flat shading"
    );
    assert_eq!(l.notes.len(), 1, "{:?}", l.notes);
    assert!(
        l.notes[0].contains("s.scn:6: note: mesh 'm/d.obj': dropped 2 zero-area triangles"),
        "{:?}",
        l.notes
    );
}

/// A PLY with a square (quad face, fanned), a triangle and an extra element, with
/// normals, in the given encoding; coordinates as `double` for x and `float` otherwise.
fn ply(format: &str) -> Vec<u8> {
    let verts: [[f32; 6]; 5] = [
        [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        [1.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        [0.0, 0.0, 1.0, 0.0, 0.0, 1.0],
    ];
    let faces: [&[u32]; 2] = [&[0, 1, 2, 3], &[0, 1, 4]];
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment test\nelement vertex 5\nproperty double x\nproperty float y\n\
         property float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty uchar red\n\
         element face 2\nproperty list uchar uint vertex_index\nproperty int flags\n\
         element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n"
    )
    .into_bytes();
    let be = format == "binary_big_endian";
    let f32b = |x: f32| if be { x.to_be_bytes() } else { x.to_le_bytes() };
    let u32b = |x: u32| if be { x.to_be_bytes() } else { x.to_le_bytes() };
    if format == "ascii" {
        for v in verts {
            out.extend(
                format!("{} {} {} {} {} {} 7\n", v[0], v[1], v[2], v[3], v[4], v[5]).bytes(),
            );
        }
        for f in faces {
            let idx: Vec<String> = f.iter().map(|k| k.to_string()).collect();
            out.extend(format!("{} {} 0\n", f.len(), idx.join(" ")).bytes());
        }
        out.extend(b"0 1\n");
    } else {
        for v in verts {
            let x = v[0] as f64;
            out.extend(if be { x.to_be_bytes() } else { x.to_le_bytes() });
            for c in &v[1..] {
                out.extend(f32b(*c));
            }
            out.push(7);
        }
        for f in faces {
            out.push(f.len() as u8);
            for k in f {
                out.extend(u32b(*k));
            }
            out.extend(u32b(0));
        }
        out.extend(u32b(0));
        out.extend(u32b(1));
    }
    out
}

#[test]
fn ply_ascii_and_binary_le_and_be() {
    let mut seen = Vec::new();
    for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
        let (l, _dir) = load_with_mesh("a.ply", &ply(format), "0 0 0 1");
        let m = only_mesh(&l).clone();
        assert_eq!(m.positions.len(), 5, "{format}");
        assert_eq!(
            m.triangles,
            vec![[0, 1, 2], [0, 2, 3], [0, 1, 4]],
            "{format}"
        );
        assert_eq!(m.normals, vec![Vec3::Z; 5], "{format}");
        assert_eq!(m.positions[4], Vec3::Z, "{format}");
        seen.push(m);
    }
    assert_eq!(seen[0], seen[1]);
    assert_eq!(seen[1], seen[2]);
}

#[test]
fn committed_bunny_obj_and_ply_agree() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let text = "screen 4 4\ncamera 0 0 9 1\nmesh meshes/bunny.obj 0 0 0 1\nmesh meshes/bunny.ply 0 0 0 1\n";
    let files = MemoryMeshes::new()
        .with(
            "meshes/bunny.obj",
            std::fs::read(root.join("meshes/bunny.obj")).unwrap(),
        )
        .with(
            "meshes/bunny.ply",
            std::fs::read(root.join("meshes/bunny.ply")).unwrap(),
        );
    let l = parse_scene("b.scn", text, Path::new(""), &files).unwrap();
    let (Shape::Mesh(obj), Shape::Mesh(ply)) = (&l.scene.shapes[0], &l.scene.shapes[1]) else {
        panic!()
    };
    assert_eq!(obj.triangles.len(), 3674);
    assert_eq!(ply.triangles.len(), 3674);
    // The OBJ loader numbers vertices in order of first use, so compare the triangles' corner positions
    // (same order). The OBJ has the package's decimals, the PLY their f32 rounding.
    for (a, b) in obj.triangles.iter().zip(&ply.triangles) {
        for k in 0..3 {
            let d = obj.positions[a[k] as usize] - ply.positions[b[k] as usize];
            assert!(d.length() < 1e-5, "{a:?} vs {b:?}");
        }
    }
    assert!(obj.normals.is_empty() && ply.normals.len() == ply.positions.len());
}

/// Every edge of a closed, crack-free mesh is shared by exactly two triangles (matched
/// by exact vertex positions, so duplicated vertices on shared edges must coincide).
#[test]
fn scale_mesh_is_closed_and_about_the_target_size() {
    for target in [5_000, 100_000] {
        let s = scale_scene(target);
        let Some(Shape::Mesh(m)) = s.shapes.last() else {
            panic!()
        };
        let n = m.triangles.len();
        assert!(
            n >= target && (n as f64) < target as f64 * 1.03,
            "{n} for {target}"
        );
        let key = |p: Vec3| p.to_array().map(f32::to_bits);
        let mut edges: HashMap<([u32; 3], [u32; 3]), u32> = HashMap::new();
        for t in &m.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let (ka, kb) = (key(m.positions[a as usize]), key(m.positions[b as usize]));
                *edges
                    .entry(if ka < kb { (ka, kb) } else { (kb, ka) })
                    .or_default() += 1;
            }
        }
        assert!(
            edges.values().all(|&c| c == 2),
            "open or non-manifold edges"
        );
    }
}

#[test]
fn scale_series_files_load_as_the_scale_scene() {
    let dir = tempfile::tempdir().unwrap();
    let paths = write_scale_series(dir.path()).unwrap();
    assert_eq!(paths.len(), 4);
    let small = load_scene(&paths[0]).unwrap();
    let direct = scale_scene(5_000);
    assert_eq!(small.scene.shapes, direct.shapes);
    assert_eq!(small.scene.materials, direct.materials);
    let big = std::fs::metadata(paths[3].with_extension("ply"))
        .unwrap()
        .len();
    // 4,014,080 triangles · 13 bytes + 2,007,040 (20 · 449 · 450 / 2 · …) vertices · 12 bytes.
    assert!(big > 4_000_000 * 13, "{big}");
}

/// Truncations and byte flips of real scene and mesh files: each must load or fail with
/// an error, never panic. Deterministic (a fixed linear congruential sequence).
#[test]
fn mutated_inputs_never_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let scene = std::fs::read(root.join("testscene.scn")).unwrap();
    let dwarf = std::fs::read(root.join("meshes/dwarf.obj")).unwrap();
    let bunny = std::fs::read(root.join("meshes/bunny.ply")).unwrap();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = |n: usize| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 33) as usize) % n.max(1)
    };
    let mut failures = 0;
    for round in 0..300 {
        let (mut s, mut d, mut b) = (scene.clone(), dwarf.clone(), bunny.clone());
        let target = match round % 3 {
            0 => &mut s,
            1 => &mut d,
            _ => &mut b,
        };
        if round % 2 == 0 {
            let cut = next(target.len());
            target.truncate(cut);
        } else {
            for _ in 0..1 + next(8) {
                let i = if round % 4 == 1 {
                    next(target.len().min(400))
                } else {
                    next(target.len())
                };
                target[i] = next(256) as u8;
            }
        }
        let text = String::from_utf8_lossy(&s).into_owned();
        let files = MemoryMeshes::new()
            .with("meshes/dwarf.obj", d)
            .with("meshes/bunny.ply", b);
        if let Err(e) = parse_scene("m.scn", &text, Path::new(""), &files) {
            assert!(!e.to_string().contains('\n'), "{e:?}");
            failures += 1;
        }
    }
    assert!(
        failures > 30,
        "the mutations should break many inputs ({failures})"
    );
}
