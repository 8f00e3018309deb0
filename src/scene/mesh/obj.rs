//! OBJ meshes through `tobj`, after a line-by-line pre-check that gives errors a line
//! number (tobj reports what is wrong, not where).
//!
//! All objects and groups are merged into one mesh; `mtllib` / `usemtl` are ignored
//! (materials come from the scene file) and a missing `.mtl` file is not an error.

use super::MeshData;
use crate::math::Vec3;
use std::io::Cursor;

/// Parses OBJ text into one merged mesh.
pub(super) fn parse(name: &str, bytes: &[u8]) -> Result<MeshData, String> {
    precheck(name, bytes)?;
    // The struct update covers fields that exist only with some tobj features.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // Materials are never loaded: the loader refuses every .mtl, which tobj records in
    // the (ignored) material result without failing the geometry.
    let (models, _materials) = tobj::load_obj_buf(&mut Cursor::new(bytes), &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| format!("mesh '{name}': cannot read the OBJ file: {e}"))?;

    let with_normals = models
        .iter()
        .all(|m| !m.mesh.normals.is_empty() && m.mesh.normals.len() == m.mesh.positions.len());
    let mut data = MeshData::default();
    for m in &models {
        let mesh = &m.mesh;
        let base = data.positions.len();
        let count = mesh.positions.len() / 3;
        data.positions.extend(
            mesh.positions
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2])),
        );
        if with_normals {
            data.normals.extend(
                mesh.normals
                    .chunks_exact(3)
                    .map(|c| Vec3::new(c[0], c[1], c[2])),
            );
        }
        if base + count > u32::MAX as usize {
            return Err(format!(
                "mesh '{name}': too many vertices (expected at most {})",
                u32::MAX
            ));
        }
        for t in mesh.indices.chunks_exact(3) {
            if t.iter().any(|&k| k as usize >= count) {
                return Err(format!(
                    "mesh '{name}': object '{}' has a face index out of range (it has {count} vertices)",
                    m.name
                ));
            }
            data.triangles
                .push([t[0], t[1], t[2]].map(|k| k + base as u32));
        }
    }
    Ok(data)
}

/// Checks vertex, normal and face lines with line numbers: numbers that do not parse or
/// are not finite, face indices out of range (positive or negative, as counted so far),
/// faces with fewer than three vertices, text that is not UTF-8.
fn precheck(name: &str, bytes: &[u8]) -> Result<(), String> {
    let mut counts = [0i64; 3]; // v, vt, vn seen so far
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line_no = i + 1;
        let at = |what: String| format!("mesh '{name}' line {line_no}: {what}");
        let line = std::str::from_utf8(raw)
            .map_err(|_| at("the line is not UTF-8 text (expected an OBJ text file)".into()))?;
        let mut tokens = line.split_whitespace();
        let Some(kind) = tokens.next() else { continue };
        match kind {
            "v" | "vn" | "vt" => {
                let need = if kind == "vt" { 1 } else { 3 };
                let values: Vec<&str> = tokens.collect();
                if values.len() < need {
                    return Err(at(format!(
                        "'{kind}' has {} numbers (expected at least {need})",
                        values.len()
                    )));
                }
                for v in values.iter().take(3) {
                    let x: f32 = v.parse().map_err(|_| {
                        at(format!("'{v}' is not a number (expected a coordinate)"))
                    })?;
                    if !x.is_finite() {
                        return Err(at(format!(
                            "coordinate '{v}' is not finite (expected a finite number)"
                        )));
                    }
                }
                counts[match kind {
                    "v" => 0,
                    "vt" => 1,
                    _ => 2,
                }] += 1;
            }
            "f" => {
                let corners: Vec<&str> = tokens.collect();
                if corners.len() < 3 {
                    return Err(at(format!(
                        "a face with {} vertices (expected at least 3)",
                        corners.len()
                    )));
                }
                for c in corners {
                    for (slot, part) in c.split('/').enumerate().take(3) {
                        if part.is_empty() && slot > 0 {
                            continue;
                        }
                        let k: i64 = part
                            .parse()
                            .map_err(|_| at(format!("face index '{part}' is not an integer")))?;
                        let n = counts[slot];
                        if k == 0 || k > n || k < -n {
                            let what = ["vertex", "texture coordinate", "normal"][slot];
                            let many = ["vertices", "texture coordinates", "normals"][slot];
                            return Err(at(format!(
                                "face {what} index {k} is out of range (expected 1..={n} or -{n}..=-1: {n} {many} so far)"
                            )));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    if counts[0] == 0 {
        return Err(format!(
            "mesh '{name}': no vertices (expected 'v' lines in an OBJ file)"
        ));
    }
    Ok(())
}
