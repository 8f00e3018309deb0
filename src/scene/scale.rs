//! Scenes of growing triangle count for benchmarks: the test scene's room, table, sphere
//! and light with one dense mesh on the table, a displaced geodesic sphere.
//!
//! The mesh is an icosahedron whose faces are each split into `ν²` triangles (frequency
//! `ν`), projected to the unit sphere and displaced radially by a fixed sum of sines, so
//! it has exactly `20·ν²` triangles and is bit-for-bit reproducible. Vertices on shared
//! icosahedron edges are computed by the same symmetric formula from both sides, so
//! they coincide exactly and the surface has no cracks.

use super::bundled::TEST_SCENE;
use super::mesh::{MeshData, Placement, place};
use super::scn::parse_scene;
use super::source::MemoryMeshes;
use super::{Scene, Shape};
use crate::material::Material;
use crate::math::{Quat, Vec3};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// The sizes `write_scale_series` writes, with their file stems.
pub const SCALE_SERIES: [(usize, &str); 4] = [
    (5_000, "scale-5k"),
    (100_000, "scale-100k"),
    (1_000_000, "scale-1m"),
    (4_000_000, "scale-4m"),
];

/// Where the dense mesh sits: on the table, in the middle of the view.
const PLACEMENT: Placement = Placement {
    translation: Vec3::new(0.4, 0.5, 0.94),
    scale: 0.45,
    rotation: Quat::IDENTITY,
};

/// The smallest icosphere frequency with at least `target` triangles.
fn frequency(target: usize) -> u32 {
    let mut nu = ((target as f64 / 20.0).sqrt().floor() as u32).max(1);
    while 20 * (nu as usize).pow(2) < target {
        nu += 1;
    }
    nu
}

/// The displaced geodesic sphere with at least `target` triangles (exactly `20·ν²`,
/// within a few percent of `target`), in its own unit-size frame: radius 1 ± 0.14.
pub fn dense_mesh(target: usize) -> MeshData {
    let nu = frequency(target);
    let ico = super::icosahedron::VERTICES;
    let faces = super::icosahedron::FACES;
    let n = nu as usize;
    let per_face = (n + 1) * (n + 2) / 2;
    let mut data = MeshData {
        positions: Vec::with_capacity(20 * per_face),
        normals: Vec::new(),
        triangles: Vec::with_capacity(20 * n * n),
        remarks: Vec::new(),
    };
    for f in faces {
        let [a, b, c] = f.map(|k| ico[k as usize]);
        let base = data.positions.len() as u32;
        // Vertex (i, j) of this face: weights (ν − i − j, i, j) on (a, b, c).
        for i in 0..=n {
            for j in 0..=n - i {
                let (wa, wb, wc) = ((n - i - j) as f64, i as f64, j as f64);
                let p: [f64; 3] =
                    std::array::from_fn(|k| (a[k] * wa + b[k] * wb + c[k] * wc) / n as f64);
                data.positions.push(displace(p));
            }
        }
        // Index of (i, j) within the face's vertex block (rows of shrinking length).
        let idx = |i: usize, j: usize| base + (i * (2 * n + 3 - i) / 2 + j) as u32;
        for i in 0..n {
            for j in 0..n - i {
                data.triangles
                    .push([idx(i, j), idx(i + 1, j), idx(i, j + 1)]);
                if j + 1 < n - i {
                    data.triangles
                        .push([idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)]);
                }
            }
        }
    }
    data
}

/// Projects to the unit sphere and displaces radially (a star-shaped surface, so it
/// cannot intersect itself).
fn displace(p: [f64; 3]) -> Vec3 {
    let len = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    let [x, y, z] = p.map(|v| v / len);
    let s =
        |a: f64, b: f64, c: f64| (a * x + 1.0).sin() * (b * y + 2.0).sin() * (c * z + 3.0).sin();
    let r = 1.0 + 0.1 * s(7.0, 6.0, 5.0) + 0.03 * s(19.0, 23.0, 17.0) + 0.01 * s(53.0, 47.0, 59.0);
    Vec3::new((x * r) as f32, (y * r) as f32, (z * r) as f32)
}

/// The test scene's text without its meshes (room, light, table, purple sphere).
fn room_text() -> String {
    TEST_SCENE
        .lines()
        .filter(|l| l.split_whitespace().next() != Some("mesh"))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// The room with a dense mesh of about `target_triangles` triangles (at least that many,
/// within a few percent; at least 20) on the table.
pub fn scale_scene(target_triangles: usize) -> Scene {
    // The room text is a fixed part of the binary and a test parses it: failure here is
    // a bug in this crate, not bad input.
    let mut scene = parse_scene(
        "scale.scn",
        &room_text(),
        Path::new(""),
        &MemoryMeshes::new(),
    )
    .expect("the room of the test scene parses")
    .scene;
    let material = scene.materials.len() as u32;
    scene.materials.push(mesh_material());
    let (mesh, _) = place("scale", dense_mesh(target_triangles), &PLACEMENT, material)
        .expect("the dense mesh is non-empty and finite");
    scene.shapes.push(Shape::Mesh(mesh));
    scene
}

fn mesh_material() -> Material {
    let mut m = Material::diffuse(Vec3::splat(0.9));
    m.alpha = 0.0;
    m
}

/// Writes `scale-5k`, `scale-100k`, `scale-1m` and `scale-4m` (`.scn` + binary
/// little-endian `.ply`, about 4k to 4M triangles) into `dir`, creating it if needed.
/// Returns the `.scn` paths. Loading one gives the same scene as [`scale_scene`].
pub fn write_scale_series(dir: &Path) -> io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::new();
    for (target, stem) in SCALE_SERIES {
        let data = dense_mesh(target);
        let ply = dir.join(format!("{stem}.ply"));
        write_ply(&ply, &data)?;
        let t = PLACEMENT.translation;
        let text = format!(
            "# Benchmark scene: the test scene's room with a displaced geodesic sphere of {} triangles.\n\
             # Generated by pathlight (scene::write_scale_series); safe to delete.\n{}\
             brdf 0.9 0.9 0.9  0 0 0  0\nmesh {stem}.ply {} {} {} {}\n",
            data.triangles.len(),
            room_text(),
            t.x,
            t.y,
            t.z,
            PLACEMENT.scale
        );
        let scn = dir.join(format!("{stem}.scn"));
        std::fs::write(&scn, text)?;
        out.push(scn);
    }
    Ok(out)
}

/// Writes a binary little-endian PLY (float x y z; uchar-count int vertex_indices).
fn write_ply(path: &Path, data: &MeshData) -> io::Result<()> {
    let mut w = io::BufWriter::new(std::fs::File::create(path)?);
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment pathlight scale series\n\
         element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        data.positions.len(),
        data.triangles.len()
    )?;
    for p in &data.positions {
        for c in p.to_array() {
            w.write_all(&c.to_le_bytes())?;
        }
    }
    for t in &data.triangles {
        w.write_all(&[3])?;
        for k in t {
            w.write_all(&(*k as i32).to_le_bytes())?;
        }
    }
    w.flush()
}
