//! Triangle meshes from OBJ (a parser of its own) and PLY (through `ply-rs-bw`) files,
//! polygons triangulated so that the triangles cover them exactly, and the checks and
//! placement that turn a file's triangles into a scene [`Mesh`].
//!
//! Loaders read from bytes, so meshes can come from disk or from memory (the bundled scene).
//! Errors are plain messages naming the mesh file; the `.scn` parser adds its `file:line`.

mod obj;
mod ply;
mod polygon;

use super::shape::Mesh;
use crate::math::{Quat, Vec3};

/// Triangles as a mesh file stores them, before placement.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Vertex positions in the file's own frame.
    pub positions: Vec<Vec3>,
    /// Empty, or one normal per position.
    pub normals: Vec<Vec3>,
    /// Indices into `positions`, all in range.
    pub triangles: Vec<[u32; 3]>,
    /// What the loader skipped or ignored (one line each, naming the file): worth
    /// showing at verbose level.
    pub remarks: Vec<String>,
}

/// A similarity transform `translate(t) · scale(s) · rotate(r)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Added last.
    pub translation: Vec3,
    /// Uniform scale factor, applied after the rotation.
    pub scale: f32,
    /// Applied first, about the file's origin.
    pub rotation: Quat,
}

impl Placement {
    /// The identity.
    pub const IDENTITY: Placement = Placement {
        translation: Vec3::ZERO,
        scale: 1.0,
        rotation: Quat::IDENTITY,
    };

    /// Where a mesh-space point lands.
    pub fn point(&self, p: Vec3) -> Vec3 {
        self.translation + self.scale * (self.rotation * p)
    }
}

/// Parses an OBJ or PLY file. `name` (the path as written in the scene) picks the format by
/// its extension (`.obj`, `.ply`, any case); without one, a file starting with `ply` is PLY.
pub fn parse_mesh(name: &str, bytes: &[u8]) -> Result<MeshData, String> {
    let ext = std::path::Path::new(name)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let data = match ext.as_deref() {
        Some("obj") => obj::parse(name, bytes)?,
        Some("ply") => ply::parse(name, bytes)?,
        _ if bytes.starts_with(b"ply") => ply::parse(name, bytes)?,
        _ => {
            return Err(format!(
                "mesh '{name}': unknown mesh format (expected a .obj or .ply file)"
            ));
        }
    };
    check_indices(name, &data)?;
    Ok(data)
}

/// Index and finiteness checks shared by both loaders (they also check as they read;
/// this is the last word, so a loader bug cannot produce an out-of-range index).
fn check_indices(name: &str, data: &MeshData) -> Result<(), String> {
    let n = data.positions.len();
    if let Some((i, _)) = data
        .positions
        .iter()
        .enumerate()
        .find(|(_, p)| !p.is_finite())
    {
        return Err(format!(
            "mesh '{name}': vertex {i} has a coordinate that is not finite (expected finite numbers)"
        ));
    }
    if !data.normals.is_empty() && data.normals.len() != n {
        return Err(format!(
            "mesh '{name}': {} normals for {n} vertices (expected one normal per vertex)",
            data.normals.len()
        ));
    }
    if let Some((i, _)) = data
        .normals
        .iter()
        .enumerate()
        .find(|(_, p)| !p.is_finite())
    {
        return Err(format!(
            "mesh '{name}': normal {i} is not finite (expected finite numbers)"
        ));
    }
    for (t, tri) in data.triangles.iter().enumerate() {
        if let Some(&k) = tri.iter().find(|&&k| k as usize >= n) {
            return Err(format!(
                "mesh '{name}': triangle {t} uses vertex {k}, out of range (the mesh has {n} vertices)"
            ));
        }
    }
    Ok(())
}

/// Places `data` in the scene: transforms positions and normals, drops zero-area
/// triangles. Returns the mesh and how many triangles were dropped.
///
/// Normals are rotated and renormalised (the scale is uniform, so no inverse transpose
/// is needed); a file without normals gives a mesh with empty `normals` (face normals,
/// flat shading).
pub fn place(
    name: &str,
    data: MeshData,
    placement: &Placement,
    material: u32,
) -> Result<(Mesh, usize), String> {
    let positions: Vec<Vec3> = data.positions.iter().map(|&p| placement.point(p)).collect();
    if positions.iter().any(|p| !p.is_finite()) {
        return Err(format!(
            "mesh '{name}': a vertex is not finite after translation and scaling (expected a smaller scale or translation)"
        ));
    }
    let normals = data
        .normals
        .iter()
        .map(|&n| (placement.rotation * n).normalize_or_zero())
        .collect();
    let before = data.triangles.len();
    let mut triangles = Vec::with_capacity(before);
    for t in data.triangles {
        let [a, b, c] = t.map(|k| positions[k as usize]);
        let n = (b - a).cross(c - a);
        if !n.is_finite() {
            return Err(format!(
                "mesh '{name}': a triangle is too large to compute its normal in single precision (expected a smaller scale)"
            ));
        }
        if has_area(n) {
            triangles.push(t);
        }
    }
    if triangles.is_empty() {
        return Err(format!(
            "mesh '{name}': no triangles{} (expected at least one triangle of non-zero area)",
            if before > 0 { " of non-zero area" } else { "" }
        ));
    }
    let dropped = before - triangles.len();
    Ok((
        Mesh {
            positions,
            normals,
            triangles,
            material,
        },
        dropped,
    ))
}

/// Whether a triangle whose edge cross product is `n` has an area shading can use: `n`
/// is finite and its squared length does not underflow (the normal can be normalised).
pub(crate) fn has_area(n: Vec3) -> bool {
    n.is_finite() && n.length_squared() > 0.0
}

/// The 12-triangle mesh of the axis-aligned box with opposite corners `a` and `b` (in any
/// order), wound counter-clockwise seen from outside (normals point out); no normals.
pub fn box_mesh(a: Vec3, b: Vec3, material: u32) -> Mesh {
    let (lo, hi) = (a.min(b), a.max(b));
    // Corner k has x from bit 0, y from bit 1, z from bit 2 (0 = lo, 1 = hi).
    let positions = (0..8)
        .map(|k| {
            Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();
    let triangles = vec![
        [0, 4, 6],
        [0, 6, 2], // -x
        [1, 3, 7],
        [1, 7, 5], // +x
        [0, 1, 5],
        [0, 5, 4], // -y
        [2, 6, 7],
        [2, 7, 3], // +y
        [0, 2, 3],
        [0, 3, 1], // -z
        [4, 5, 7],
        [4, 7, 6], // +z
    ];
    Mesh {
        positions,
        normals: Vec::new(),
        triangles,
        material,
    }
}
