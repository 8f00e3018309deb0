//! OBJ meshes, read by a small parser of its own: `v`, `vn`, `vt` (counted, for index
//! checks) and `f` make the mesh; everything else is skipped.
//!
//! Why not `tobj` (used before): it turns `l` polylines into filled polygons even when
//! told to ignore lines, refuses a file whose `usemtl` is empty, stops at the first byte
//! that is not UTF-8 even in a comment or a material name, and reports what is wrong but
//! not on which line. The geometry part of OBJ is a few statements; reading them here
//! gives every error a line number in one pass.
//!
//! All objects and groups are merged into one mesh. `l` and `p` elements (polylines and
//! points, not surfaces) are skipped, `mtllib` / `usemtl` are ignored (materials come
//! from the scene file), and so are comments, names and statements of other kinds; those
//! may hold any bytes but control characters (binary data). Each is counted in a remark.
//! Only the corners that faces use become vertices, one per distinct (position, normal)
//! pair.

use super::MeshData;
use super::polygon::Triangulator;
use crate::math::Vec3;
use std::collections::HashMap;

/// No index yet.
const NONE: u32 = u32::MAX;

/// Parses OBJ text into one merged mesh.
pub(super) fn parse(name: &str, bytes: &[u8]) -> Result<MeshData, String> {
    if bytes.starts_with(&[0xfe, 0xff]) || bytes.starts_with(&[0xff, 0xfe]) {
        return Err(format!(
            "mesh '{name}': UTF-16 text (expected an OBJ file in UTF-8 or ASCII)"
        ));
    }
    let mut r = Reader::default();
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        r.line(raw)
            .map_err(|what| format!("mesh '{name}' line {}: {what}", i + 1))?;
    }
    r.finish(name)
}

/// The parser's state between lines.
#[derive(Default)]
struct Reader {
    /// `v` positions and `vn` normals as the file numbers them, and the `vt` count.
    file_positions: Vec<Vec3>,
    file_normals: Vec<Vec3>,
    texcoords: usize,
    /// Per file position: the normal index its first corner had and the vertex it became.
    first: Vec<(u32, u32)>,
    /// Vertices for (position, normal) pairs other than a position's first.
    other: HashMap<(u32, u32), u32>,
    data: MeshData,
    /// Whether every corner so far named a normal.
    all_normals: bool,
    faces: usize,
    poly: Vec<u32>,
    triangulator: Triangulator,
    lines: usize,
    points: usize,
    materials: usize,
    /// Statements of other kinds: how many, and the kinds seen (the first few).
    unknown: usize,
    unknown_kinds: Vec<String>,
}

/// Statements that only name or group things.
const NAMES: [&[u8]; 3] = [b"o", b"g", b"s"];

impl Reader {
    /// Reads one line (without its `\n`).
    fn line(&mut self, raw: &[u8]) -> Result<(), String> {
        // A comment runs from '#' to the end of the line.
        let raw = raw
            .iter()
            .position(|&b| b == b'#')
            .map_or(raw, |i| &raw[..i]);
        if raw
            .iter()
            .any(|&b| b < 0x20 && !matches!(b, b'\t' | b'\r' | 0x0b | 0x0c))
        {
            return Err("binary data, not text (expected an OBJ text file)".into());
        }
        let mut words = raw
            .split(|b| b.is_ascii_whitespace())
            .filter(|w| !w.is_empty());
        let Some(kind) = words.next() else {
            return Ok(());
        };
        match kind {
            b"v" | b"vn" | b"vt" | b"f" => {
                let line = std::str::from_utf8(raw).map_err(|_| {
                    "the line is not UTF-8 text (expected numbers in an OBJ text file)".to_string()
                })?;
                let mut tokens = line.split_ascii_whitespace();
                let kind = tokens.next().unwrap_or_default();
                if kind == "f" {
                    self.face(tokens)
                } else {
                    self.vertex(kind, tokens)
                }
            }
            b"l" => {
                self.lines += 1;
                Ok(())
            }
            b"p" => {
                self.points += 1;
                Ok(())
            }
            b"mtllib" | b"usemtl" => {
                self.materials += 1;
                Ok(())
            }
            _ if NAMES.contains(&kind) => Ok(()),
            _ => {
                self.unknown += 1;
                let kind = String::from_utf8_lossy(kind).into_owned();
                if self.unknown_kinds.len() < 4 && !self.unknown_kinds.contains(&kind) {
                    self.unknown_kinds.push(kind);
                }
                Ok(())
            }
        }
    }

    /// A `v`, `vn` or `vt` statement: its numbers parse and are finite.
    fn vertex<'a>(
        &mut self,
        kind: &str,
        tokens: impl Iterator<Item = &'a str>,
    ) -> Result<(), String> {
        let need = if kind == "vt" { 1 } else { 3 };
        let mut xyz = [0.0f32; 3];
        let mut count = 0;
        for v in tokens {
            if count < 3 {
                let x: f32 = v
                    .parse()
                    .map_err(|_| format!("'{v}' is not a number (expected a coordinate)"))?;
                if !x.is_finite() {
                    return Err(format!(
                        "coordinate '{v}' is not finite (expected a finite number)"
                    ));
                }
                xyz[count] = x;
            }
            count += 1;
        }
        if count < need {
            return Err(format!(
                "'{kind}' has {count} numbers (expected at least {need})"
            ));
        }
        match kind {
            "v" => self.file_positions.push(Vec3::from_array(xyz)),
            "vn" => self.file_normals.push(Vec3::from_array(xyz)),
            _ => self.texcoords += 1,
        }
        Ok(())
    }

    /// An `f` statement: at least three corners `v`, `v/vt`, `v/vt/vn` or `v//vn`, with
    /// indices in range (counting from 1, or back from -1, among those read so far).
    fn face<'a>(&mut self, corners: impl Iterator<Item = &'a str>) -> Result<(), String> {
        if self.faces == 0 {
            self.all_normals = true;
        }
        self.faces += 1;
        self.poly.clear();
        let counts = [
            self.file_positions.len(),
            self.texcoords,
            self.file_normals.len(),
        ];
        for c in corners {
            let mut refs = [NONE; 3];
            for (slot, part) in c.split('/').enumerate().take(3) {
                if part.is_empty() && slot > 0 {
                    continue;
                }
                let k: i64 = part
                    .parse()
                    .map_err(|_| format!("face index '{part}' is not an integer"))?;
                let n = counts[slot] as i64;
                if k == 0 || k > n || k < -n {
                    let what = ["vertex", "texture coordinate", "normal"][slot];
                    let many = ["vertices", "texture coordinates", "normals"][slot];
                    return Err(format!(
                        "face {what} index {k} is out of range (expected 1..={n} or -{n}..=-1: {n} {many} so far)"
                    ));
                }
                // In range of a count that fits in memory, so it fits in u32 once the
                // vertex count is checked below.
                refs[slot] = (if k > 0 { k - 1 } else { n + k }) as u32;
            }
            let vertex = self.vertex_for(refs[0], refs[2])?;
            self.poly.push(vertex);
        }
        if self.poly.len() < 3 {
            return Err(format!(
                "a face with {} vertices (expected at least 3)",
                self.poly.len()
            ));
        }
        self.triangulator
            .push(&self.poly, &self.data.positions, &mut self.data.triangles)
    }

    /// The mesh vertex of file position `v` with file normal `vn` (or [`NONE`]).
    fn vertex_for(&mut self, v: u32, vn: u32) -> Result<u32, String> {
        if vn == NONE {
            self.all_normals = false;
        }
        if self.first.len() < self.file_positions.len() {
            self.first.resize(self.file_positions.len(), (NONE, NONE));
        }
        let (first_vn, first_out) = self.first[v as usize];
        if first_out != NONE && first_vn == vn {
            return Ok(first_out);
        }
        if first_out != NONE
            && let Some(&k) = self.other.get(&(v, vn))
        {
            return Ok(k);
        }
        let k = u32::try_from(self.data.positions.len())
            .ok()
            .filter(|&k| k != NONE)
            .ok_or_else(|| format!("too many vertices (expected at most {})", NONE - 1))?;
        self.data.positions.push(self.file_positions[v as usize]);
        self.data.normals.push(match vn {
            NONE => Vec3::ZERO,
            n => self.file_normals[n as usize],
        });
        if first_out == NONE {
            self.first[v as usize] = (vn, k);
        } else {
            self.other.insert((v, vn), k);
        }
        Ok(k)
    }

    /// The mesh, with the remarks on what was skipped.
    fn finish(mut self, name: &str) -> Result<MeshData, String> {
        let skipped = format!(
            "{} 'l' (line) and {} 'p' (point) elements, which are not surfaces",
            self.lines, self.points
        );
        if self.file_positions.is_empty() {
            return Err(format!(
                "mesh '{name}': no vertices (expected 'v' lines in an OBJ file)"
            ));
        }
        if self.faces == 0 {
            let what = if self.lines + self.points > 0 {
                format!("skipped {skipped}")
            } else {
                format!("{} vertices only: a point cloud", self.file_positions.len())
            };
            return Err(format!(
                "mesh '{name}': no faces ({what}; expected 'f' lines)"
            ));
        }
        let remarks = &mut self.data.remarks;
        if self.lines + self.points > 0 {
            remarks.push(format!("mesh '{name}': skipped {skipped}"));
        }
        if self.materials > 0 {
            remarks.push(format!(
                "mesh '{name}': ignored {} 'mtllib' / 'usemtl' statements (the scene's 'brdf' line gives the material)",
                self.materials
            ));
        }
        if self.unknown > 0 {
            remarks.push(format!(
                "mesh '{name}': ignored {} statements of kinds it does not read ({})",
                self.unknown,
                self.unknown_kinds.join(", ")
            ));
        }
        if !self.all_normals {
            if !self.file_normals.is_empty() {
                remarks.push(format!(
                    "mesh '{name}': some faces have no normals, so the whole mesh is flat shaded"
                ));
            }
            self.data.normals.clear();
        }
        Ok(self.data)
    }
}
