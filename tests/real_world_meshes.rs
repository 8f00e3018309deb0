//! Mesh files as other tools write them: every OBJ and PLY file of Debian's
//! `assimp-testmodels` package (a corpus the assimp project keeps for its own loaders,
//! installed by `.ci/run`), and small files for each leniency the loaders allow (`l` and
//! `p` elements, material statements, bytes that are not UTF-8 outside the geometry, PLY
//! header lines without a keyword).

use pathlight::scene::mesh::{MeshData, parse_mesh};
use pathlight::scene::{LoadedScene, MemoryMeshes, SceneError, Shape, parse_scene};
use std::path::{Path, PathBuf};

/// Where `assimp-testmodels` installs its models.
const CORPUS: &str = "/usr/share/assimp/models";

/// What loading a corpus file gives.
#[derive(Debug)]
enum Expect {
    /// This many triangles.
    Triangles(usize),
    /// An error containing this text.
    Refused(&'static str),
}
use Expect::{Refused, Triangles};

/// Every OBJ and PLY file of the corpus, with the triangles `assimp info FILE` (assimp
/// 5.2, default processing) reports for it (those of its meshes whose primitive type is
/// triangle; 0 where it loads no triangles or fails), and what pathlight gives.
const FILES: &[(&str, usize, Expect)] = &[
    ("OBJ/WusonOBJ.obj", 3732, Triangles(3732)),
    ("OBJ/box.obj", 12, Triangles(12)),
    // UTF-16 text (assimp loads no mesh from it either).
    ("OBJ/box_UTF16BE.obj", 0, Refused("UTF-16 text")),
    // One face goes round the square 1 2 3 4 234 times: 468 triangles, half of its
    // 934 fan triangles (the others are degenerate), plus the 5 other quads.
    ("OBJ/box_longline.obj", 478, Triangles(478)),
    ("OBJ/box_mat_with_spaces.obj", 12, Triangles(12)),
    ("OBJ/box_without_lineending.obj", 12, Triangles(12)),
    ("OBJ/concave_polygon.obj", 64, Triangles(64)),
    ("OBJ/cube_mtllib_after_g.obj", 12, Triangles(12)),
    ("OBJ/cube_usemtl.obj", 12, Triangles(12)),
    ("OBJ/cube_with_vertexcolors.obj", 12, Triangles(12)),
    ("OBJ/cube_with_vertexcolors_uni.obj", 12, Triangles(12)),
    ("OBJ/empty_mat.obj", 256, Triangles(256)),
    ("OBJ/multiple_spaces.obj", 1, Triangles(1)),
    // Line 11 writes `3.1+e2`, which is no number; assimp reads a prefix of it.
    (
        "OBJ/number_formats.obj",
        1,
        Refused("line 11: '3.1+e2' is not a number"),
    ),
    ("OBJ/point_cloud.obj", 0, Refused("a point cloud")),
    // Four of its triangles have collinear corners (lines 2356, 2382, 2546, 2572):
    // pathlight drops zero-area triangles, assimp drops only those with repeated corners.
    ("OBJ/regr01.obj", 2710, Triangles(2706)),
    ("OBJ/regr_3429812.obj", 4, Triangles(4)),
    ("OBJ/space_in_material_name.obj", 64, Triangles(64)),
    ("OBJ/spider.obj", 1312, Triangles(1312)),
    (
        "OBJ/testline.obj",
        0,
        Refused("no faces (skipped 6 'l' (line)"),
    ),
    ("OBJ/testmixed.obj", 12, Triangles(12)),
    (
        "OBJ/testpoints.obj",
        0,
        Refused("no faces (skipped 0 'l' (line) and 6 'p' (point)"),
    ),
    ("PLY/Wuson.ply", 3732, Triangles(3732)),
    ("PLY/cube.ply", 12, Triangles(12)),
    ("PLY/cube_binary.ply", 12, Triangles(12)),
    ("PLY/cube_uv.ply", 12, Triangles(12)),
    ("PLY/float-color.ply", 1, Triangles(1)),
    ("PLY/issue623.ply", 0, Refused("a point cloud")),
    ("PLY/points.ply", 0, Refused("a point cloud")),
    // Also 68 bytes short of the 70051 vertices its header declares.
    ("PLY/pond.0.ply", 0, Refused("a point cloud")),
    ("invalid/empty.obj", 0, Refused("is empty")),
    ("invalid/empty.ply", 0, Refused("is empty")),
    (
        "invalid/malformed.obj",
        0,
        Refused("line 23: face vertex index 12 is out of range"),
    ),
    // An `f` without corners on line 23; assimp skips it and loads the 5 quads.
    (
        "invalid/malformed2.obj",
        10,
        Refused("line 23: a face with 0 vertices"),
    ),
];

fn corpus() -> PathBuf {
    let dir = PathBuf::from(CORPUS);
    assert!(
        dir.is_dir(),
        "{CORPUS} is missing: install the Debian package assimp-testmodels (.ci/run does)"
    );
    dir
}

/// `name` (holding `bytes`) through a scene: `mesh NAME 0 0 0 1` on line 3.
fn load(name: &str, bytes: Vec<u8>) -> Result<LoadedScene, SceneError> {
    let text = format!("screen 4 4\ncamera 0 0 9 1\nmesh {name} 0 0 0 1\n");
    let files = MemoryMeshes::new().with(name, bytes);
    parse_scene("c.scn", &text, Path::new(""), &files)
}

fn triangles(l: &LoadedScene) -> usize {
    match l.scene.shapes.last() {
        Some(Shape::Mesh(m)) => m.triangles.len(),
        other => panic!("expected a mesh, got {other:?}"),
    }
}

/// OBJ and PLY files below `dir`, as paths relative to `root`.
fn mesh_files(root: &Path, dir: &Path, out: &mut Vec<String>) {
    for entry in std::fs::read_dir(dir).expect("readable corpus folder") {
        let path = entry.expect("folder entry").path();
        if path.is_dir() {
            mesh_files(root, &path, out);
        } else if path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("obj") || e.eq_ignore_ascii_case("ply"))
        {
            let rel = path.strip_prefix(root).expect("below the root");
            out.push(rel.to_string_lossy().into_owned());
        }
    }
}

/// Each file loads with the recorded number of triangles or is refused with a one-line
/// message naming it and its scene line; the list is the corpus's whole OBJ/PLY content.
#[test]
fn assimp_corpus_loads_or_is_refused_with_a_reason() {
    let root = corpus();
    let mut found = Vec::new();
    mesh_files(&root, &root, &mut found);
    found.sort();
    let mut listed: Vec<String> = FILES.iter().map(|f| f.0.to_string()).collect();
    listed.sort();
    assert_eq!(found, listed, "the corpus differs from the recorded list");

    let mut wrong = Vec::new();
    for (name, _assimp, expect) in FILES {
        let bytes = std::fs::read(root.join(name)).expect("readable corpus file");
        match (load(name, bytes), expect) {
            (Ok(l), Triangles(n)) if triangles(&l) == *n => {}
            (Err(e), Refused(why)) => {
                let msg = e.to_string();
                let ok = msg.starts_with("c.scn:3:")
                    && msg.contains(&format!("'{name}'"))
                    && msg.contains(why)
                    && !msg.contains('\n');
                if !ok {
                    wrong.push(format!("{name}: refused with {msg:?}, expected {why:?}"));
                }
            }
            (Ok(l), _) => wrong.push(format!(
                "{name}: {} triangles, expected {expect:?}",
                triangles(&l)
            )),
            (Err(e), _) => wrong.push(format!("{name}: {e}, expected {expect:?}")),
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// What the loaders skip is said at verbose level (in `details`, not in `notes`).
#[test]
fn corpus_remarks_say_what_was_skipped() {
    let root = corpus();
    for (name, remark) in [
        (
            "OBJ/testmixed.obj",
            "skipped 6 'l' (line) and 6 'p' (point) elements, which are not surfaces",
        ),
        (
            "OBJ/empty_mat.obj",
            "ignored 2 'mtllib' / 'usemtl' statements",
        ),
        (
            "OBJ/regr01.obj",
            "ignored 39 'mtllib' / 'usemtl' statements",
        ),
        (
            "PLY/Wuson.ply",
            "line 3: 1 header line without a PLY keyword taken as comments",
        ),
    ] {
        let l = load(name, std::fs::read(root.join(name)).unwrap()).unwrap();
        let want = format!("c.scn:3: note: mesh '{name}'");
        assert!(
            l.details
                .iter()
                .any(|d| d.starts_with(&want) && d.contains(remark)),
            "{name}: {:?}",
            l.details
        );
        assert!(!l.notes.iter().any(|n| n.contains(remark)), "{:?}", l.notes);
    }
}

/// `concave_polygon.obj` is one face of 66 corners (a hole joined by a doubled edge) in
/// the plane x = −1.146: its triangles' areas add up to the polygon's, computed here by
/// the shoelace formula in (y, z) from the file's own numbers. A fan's triangles add up
/// to 13 times the area (they reach outside the polygon and overlap).
#[test]
fn concave_polygon_triangles_cover_its_area() {
    let bytes = std::fs::read(corpus().join("OBJ/concave_polygon.obj")).unwrap();
    let text = String::from_utf8(bytes.clone()).unwrap();
    let mut v: Vec<[f64; 3]> = Vec::new();
    let mut face: Vec<usize> = Vec::new();
    for line in text.lines() {
        let mut t = line.split_whitespace();
        match t.next() {
            Some("v") => v.push(std::array::from_fn(|_| t.next().unwrap().parse().unwrap())),
            Some("f") => {
                face = t
                    .map(|c| c.split('/').next().unwrap().parse::<usize>().unwrap() - 1)
                    .collect()
            }
            _ => {}
        }
    }
    assert_eq!(face.len(), 66);
    assert!(v.iter().all(|p| p[0] == -1.146));
    let shoelace = 0.5
        * (0..face.len())
            .map(|i| {
                let (a, b) = (v[face[i]], v[face[(i + 1) % face.len()]]);
                a[1] * b[2] - b[1] * a[2]
            })
            .sum::<f64>()
            .abs();

    let mesh = parse_mesh("concave_polygon.obj", &bytes).unwrap();
    let area: f64 = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|k| mesh.positions[k as usize].as_dvec3());
            0.5 * (b - a).cross(c - a).length()
        })
        .sum();
    // f32 coordinates of magnitude ~2.5: each triangle's area is off by ~1e-7 relative.
    assert!(
        (area - shoelace).abs() < 1e-5 * shoelace,
        "triangles {area}, polygon {shoelace}"
    );
}

/// FNV-1a over the bits of each triangle's corners (position, then normal or zero), in
/// order.
fn corner_hash(m: &MeshData) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for t in &m.triangles {
        for &k in t {
            let n = m.normals.get(k as usize).copied().unwrap_or_default();
            for x in m.positions[k as usize]
                .to_array()
                .into_iter()
                .chain(n.to_array())
            {
                for byte in x.to_bits().to_le_bytes() {
                    h = (h ^ u64::from(byte)).wrapping_mul(0x100_0000_01b3);
                }
            }
        }
    }
    h
}

/// The committed meshes and corpus files of triangles and convex quads, with and
/// without normals, give the triangles they gave through the earlier loaders (`tobj` for
/// OBJ, fans for PLY), bit for bit: the hashes were recorded with them.
#[test]
fn meshes_keep_their_triangles_bit_for_bit() {
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/meshes");
    let corpus = corpus();
    for (dir, file, triangles, hash) in [
        (&committed, "dwarf.obj", 1896, 6306008649829458913),
        (&committed, "bunny.obj", 3674, 5819236626211934881),
        (&committed, "bunny.ply", 3674, 3556022804923227338),
        (&corpus, "OBJ/WusonOBJ.obj", 3732, 843898770408404871),
        (&corpus, "OBJ/spider.obj", 1368, 16528853578852863054),
        (&corpus, "OBJ/box.obj", 12, 8459441386709390565),
        (&corpus, "OBJ/cube_usemtl.obj", 12, 10001844918882385253),
        (&corpus, "PLY/cube.ply", 12, 7599572330457777413),
    ] {
        let bytes = std::fs::read(dir.join(file)).unwrap();
        let m = parse_mesh(file, &bytes).unwrap();
        assert_eq!(m.triangles.len(), triangles, "{file}");
        assert_eq!(corner_hash(&m), hash, "{file}");
    }
}

/// A small scene around an OBJ or PLY file `m.EXT` (mesh on line 3).
fn load_small(ext: &str, bytes: &[u8]) -> Result<LoadedScene, SceneError> {
    load(&format!("m.{ext}"), bytes.to_vec())
}

const SQUARE: &[u8] = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

#[test]
fn obj_lines_and_points_are_skipped_not_filled() {
    let obj = [SQUARE, b"l 1 2 3 4 1\np 1 2\np 3\nf 1 2 3 4\n"].concat();
    let l = load_small("obj", &obj).unwrap();
    assert_eq!(triangles(&l), 2, "only the face");
    assert!(
        l.details
            .iter()
            .any(|d| d.contains("mesh 'm.obj': skipped 1 'l' (line) and 2 'p' (point) elements")),
        "{:?}",
        l.details
    );
}

/// Empty, missing and odd material statements, and bytes that are not UTF-8 in a
/// comment, an object name and a material name, are all accepted.
#[test]
fn obj_materials_names_and_comments_may_hold_anything() {
    let obj = [
        b"mtllib\nmtllib missing.mtl\n# caf\xe9 \xff\xfe\no M\xfcller\nusemtl \nusemtl \xe9t\xe9\n"
            .as_slice(),
        SQUARE,
        b"g \xc3\ns 1\nf 1 2 3 4 # \xff\n",
    ]
    .concat();
    let l = load_small("obj", &obj).unwrap();
    assert_eq!(triangles(&l), 2);
    assert!(
        l.details
            .iter()
            .any(|d| d.contains("mesh 'm.obj': ignored 4 'mtllib' / 'usemtl' statements")),
        "{:?}",
        l.details
    );
}

/// A vertex or face line that is not valid text is an error naming the scene line, the
/// mesh file and its line.
#[test]
fn obj_geometry_that_is_not_text_names_its_line() {
    for (obj, line) in [
        (b"v 0 0 0\nv 1 \xff 0\n".as_slice(), 2),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \xe93\n", 4),
    ] {
        let msg = load_small("obj", obj).unwrap_err().to_string();
        assert!(
            msg.starts_with(&format!(
                "c.scn:3: mesh 'm.obj' line {line}: the line is not UTF-8 text"
            )),
            "{msg}"
        );
    }
}

/// A PLY with a free-text header line (as Blender 2.4 wrote) and a comment that is not
/// UTF-8: both taken as comments. The same text after `end_header` is an error.
#[test]
fn ply_header_free_text_is_a_comment_but_the_data_stays_strict() {
    let ply = |extra_data: &str| {
        format!(
            "ply\nformat ascii 1.0\nCreated by Blender3D 247 - www.blender.org, source file: \n\
             comment \u{1}\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
             element face 1\nproperty list uchar int vertex_indices\nend_header\n\
             0 0 0\n1 0 0\n{extra_data}0 1 0\n3 0 1 2\n"
        )
        .into_bytes()
    };
    let mut good = ply("");
    // Latin-1 in the comment (the \u{1} placeholder becomes 0xe9).
    let at = good.iter().position(|&b| b == 1).unwrap();
    good[at] = 0xe9;
    let l = load_small("ply", &good).unwrap();
    assert_eq!(triangles(&l), 1);
    assert!(
        l.details.iter().any(|d| d.contains(
            "mesh 'm.ply' line 3: 1 header line without a PLY keyword taken as comments"
        )),
        "{:?}",
        l.details
    );
    let msg = load_small("ply", &ply("Created by Blender\n"))
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with("c.scn:3: mesh 'm.ply': corrupt PLY file"),
        "{msg}"
    );
}
