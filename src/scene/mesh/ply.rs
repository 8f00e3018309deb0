//! PLY meshes (ASCII, binary little and big endian) through `ply-rs-bw`.
//!
//! Reads the `vertex` element's `x y z` (any numeric type, usually float or double) and
//! optional `nx ny nz`, and the `face` element's `vertex_indices` (or `vertex_index`)
//! list of any integer type; polygons are triangulated (fans where convex, ear clipping
//! where not). Other elements and properties are skipped.
//!
//! The header is read leniently before `ply-rs-bw` sees it: a line that starts with no
//! PLY keyword (Blender 2.4 wrote its "Created by Blender" line without `comment`) and a
//! comment that is not UTF-8 are handed on as empty comments, with a remark; the data
//! after `end_header` stays strict.

use super::MeshData;
use super::polygon::Triangulator;
use crate::math::Vec3;
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    Encoding, Header, Property, PropertyAccess, PropertyAccessResult, PropertyType, ScalarType,
};
use std::io::{BufRead, Cursor, Read};

/// One `vertex` element.
#[derive(Default)]
struct Vertex {
    p: [f32; 3],
    n: [f32; 3],
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex::default()
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        let slot = match name {
            "x" => &mut self.p[0],
            "y" => &mut self.p[1],
            "z" => &mut self.p[2],
            "nx" => &mut self.n[0],
            "ny" => &mut self.n[1],
            "nz" => &mut self.n[2],
            _ => return PropertyAccessResult::Ignored,
        };
        match property.to_f32_lossy() {
            Some(v) => {
                *slot = v;
                PropertyAccessResult::Set
            }
            None => PropertyAccessResult::UnsupportedType,
        }
    }
}

/// One `face` element: up to four indices inline (no allocation kept per face), longer
/// polygons in `rest`.
#[derive(Default)]
struct Face {
    len: u32,
    inline: [u32; 4],
    rest: Vec<u32>,
    /// A negative or non-integer index was read.
    bad: bool,
}

impl Face {
    fn indices(&self) -> &[u32] {
        if self.rest.is_empty() {
            &self.inline[..self.len as usize]
        } else {
            &self.rest
        }
    }
}

impl PropertyAccess for Face {
    fn new() -> Self {
        Face::default()
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        if name != "vertex_indices" && name != "vertex_index" {
            return PropertyAccessResult::Ignored;
        }
        match property.to_u32_list() {
            Some(list) if list.len() <= 4 => {
                self.len = list.len() as u32;
                self.inline[..list.len()].copy_from_slice(&list);
            }
            Some(list) => {
                self.len = list.len().min(u32::MAX as usize) as u32;
                self.rest = list;
            }
            None => self.bad = true,
        }
        PropertyAccessResult::Set
    }
}

/// An element nobody reads (its bytes still have to be consumed).
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}

/// Parses a PLY file.
pub(super) fn parse(name: &str, bytes: &[u8]) -> Result<MeshData, String> {
    let lenient = lenient_header(name, bytes)?;
    let body = &bytes[lenient.len..];
    // The plain bytes unless the header was rewritten (a chained reader is slower).
    match &lenient.rewritten {
        None => read(
            name,
            Reader::new(Cursor::new(bytes)),
            body.len(),
            lenient.remarks,
        ),
        Some(head) => {
            let chained = Cursor::new(head.as_slice()).chain(Cursor::new(body));
            read(name, Reader::new(chained), body.len(), lenient.remarks)
        }
    }
}

/// Reads the header and payload from `reader` (`body` bytes follow the header).
fn read<R: BufRead>(
    name: &str,
    mut reader: Reader<R>,
    body: usize,
    remarks: Vec<String>,
) -> Result<MeshData, String> {
    let err = |e: ply_rs_bw::parser::ParseError| {
        format!(
            "mesh '{name}': corrupt PLY file: {}",
            shorten(&e.to_string())
        )
    };
    let header = Parser::<Skip>::new()
        .read_header(&mut reader)
        .map_err(err)?;

    let Some(vdef) = header.elements.get("vertex") else {
        return Err(format!(
            "mesh '{name}': no 'vertex' element (expected a PLY mesh with vertex and face elements)"
        ));
    };
    if !["x", "y", "z"]
        .iter()
        .all(|p| vdef.properties.contains_key(*p))
    {
        return Err(format!(
            "mesh '{name}': the vertex element lacks x, y or z (expected properties x y z)"
        ));
    }
    let has_normals = ["nx", "ny", "nz"]
        .iter()
        .all(|p| vdef.properties.contains_key(*p));
    let Some(fdef) = header.elements.get("face") else {
        return Err(format!(
            "mesh '{name}': no 'face' element, vertices only: a point cloud (expected a PLY mesh with vertex and face elements)"
        ));
    };
    if !fdef.properties.contains_key("vertex_indices")
        && !fdef.properties.contains_key("vertex_index")
    {
        return Err(format!(
            "mesh '{name}': the face element has no vertex_indices list (expected 'property list uchar int vertex_indices')"
        ));
    }
    check_declared_size(name, &header, body)?;
    if vdef.count > u32::MAX as usize {
        return Err(format!(
            "mesh '{name}': {} vertices (expected at most {})",
            vdef.count,
            u32::MAX
        ));
    }

    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for (key, def) in &header.elements {
        match key.as_str() {
            "vertex" => {
                vertices = Parser::<Vertex>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(err)?;
            }
            "face" => {
                faces = Parser::<Face>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(err)?;
            }
            _ => {
                Parser::<Skip>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(err)?;
            }
        }
    }

    let mut data = MeshData {
        positions: Vec::with_capacity(vertices.len()),
        normals: Vec::new(),
        triangles: Vec::with_capacity(faces.len()),
        remarks,
    };
    for (i, v) in vertices.iter().enumerate() {
        let p = Vec3::from_array(v.p);
        if !p.is_finite() {
            return Err(format!(
                "mesh '{name}': vertex {i} has a coordinate that is not finite (expected finite numbers)"
            ));
        }
        data.positions.push(p);
    }
    if has_normals {
        data.normals = vertices.iter().map(|v| Vec3::from_array(v.n)).collect();
    }
    let n = data.positions.len();
    let mut triangulator = Triangulator::default();
    for (i, f) in faces.iter().enumerate() {
        if f.bad {
            return Err(format!(
                "mesh '{name}': face {i} has a negative or non-integer vertex index (expected indices 0..{n})"
            ));
        }
        let idx = f.indices();
        if idx.len() < 3 {
            return Err(format!(
                "mesh '{name}': face {i} has {} vertices (expected at least 3)",
                idx.len()
            ));
        }
        if let Some(&k) = idx.iter().find(|&&k| k as usize >= n) {
            return Err(format!(
                "mesh '{name}': face {i} uses vertex {k}, out of range (the file has {n} vertices)"
            ));
        }
        triangulator
            .push(idx, &data.positions, &mut data.triangles)
            .map_err(|e| format!("mesh '{name}': face {i} is {}", e.trim_start_matches("a ")))?;
    }
    Ok(data)
}

/// Refuses a header that declares more elements than the payload can hold, before
/// anything is allocated for them: each element needs at least its fixed-size bytes
/// (binary) or one digit and a separator per property (ASCII). The message gives the
/// memory the declared counts would take.
fn check_declared_size(name: &str, header: &Header, body: usize) -> Result<(), String> {
    let size = |t: &ScalarType| match t {
        ScalarType::Char | ScalarType::UChar => 1u64,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    };
    let mut need = 0u64;
    for def in header.elements.values() {
        let per: u64 = def
            .properties
            .values()
            .map(|p| match (&header.encoding, &p.data_type) {
                (Encoding::Ascii, _) => 2,
                (_, PropertyType::Scalar(t)) => size(t),
                (_, PropertyType::List(count, _)) => size(count),
            })
            .sum();
        need = need.saturating_add((def.count as u64).saturating_mul(per));
    }
    if need <= body as u64 {
        return Ok(());
    }
    let count = |e: &str| header.elements.get(e).map_or(0, |d| d.count as u64);
    let (nv, nf) = (count("vertex"), count("face"));
    // Loader memory per element: a vertex record and its position and normal; a face
    // record and (at least) one triangle.
    let per_vertex = (std::mem::size_of::<Vertex>() + 2 * std::mem::size_of::<Vec3>()) as u64;
    let per_face = (std::mem::size_of::<Face>() + std::mem::size_of::<[u32; 3]>()) as u64;
    let estimate = nv
        .saturating_mul(per_vertex)
        .saturating_add(nf.saturating_mul(per_face));
    Err(format!(
        "mesh '{name}': the header declares {nv} vertices and {nf} faces (about {} MiB in memory, at least {need} bytes of data) but the file has {body} bytes after the header (expected a complete PLY file)",
        estimate.div_ceil(1 << 20)
    ))
}

/// The header as `ply-rs-bw` should see it.
struct LenientHeader {
    /// Bytes up to and including the `end_header` line (all of them if there is none).
    len: usize,
    /// Those bytes with the lines it would refuse replaced by `comment`, if there were any.
    rewritten: Option<Vec<u8>>,
    remarks: Vec<String>,
}

/// Finds the header's end and hands on the lines after the first that start with no PLY
/// keyword, or are comments that are not UTF-8 text, as empty comments (line numbers
/// stay). A keyword line that is not UTF-8 text is an error naming its line.
fn lenient_header(name: &str, bytes: &[u8]) -> Result<LenientHeader, String> {
    const KEYWORDS: [&[u8]; 4] = [b"format", b"element", b"property", b"end_header"];
    let mut rewritten: Option<Vec<u8>> = None;
    let (mut start, mut line_no) = (0, 0);
    let (mut free, mut first_free) = (0, 0);
    let len = loop {
        let Some(rel) = bytes[start..].iter().position(|&b| b == b'\n') else {
            if let Some(out) = &mut rewritten {
                out.extend_from_slice(&bytes[start..]);
            }
            break bytes.len();
        };
        let end = start + rel + 1;
        line_no += 1;
        let line = &bytes[start..end];
        let word = line
            .split(|b| b.is_ascii_whitespace())
            .find(|w| !w.is_empty())
            .unwrap_or_default();
        let keep = if line_no == 1 || KEYWORDS.contains(&word) {
            if std::str::from_utf8(line).is_err() {
                return Err(format!(
                    "mesh '{name}' line {line_no}: the header line is not UTF-8 text (expected a PLY header)"
                ));
            }
            true
        } else if word == b"comment" || word == b"obj_info" {
            std::str::from_utf8(line).is_ok()
        } else {
            free += 1;
            if first_free == 0 {
                first_free = line_no;
            }
            false
        };
        if !keep && rewritten.is_none() {
            rewritten = Some(bytes[..start].to_vec());
        }
        if let Some(out) = &mut rewritten {
            out.extend_from_slice(if keep { line } else { b"comment\n" });
        }
        start = end;
        if word == b"end_header" {
            break end;
        }
    };
    let mut remarks = Vec::new();
    if free > 0 {
        remarks.push(format!(
            "mesh '{name}' line {first_free}: {free} header line{} without a PLY keyword taken as comments",
            if free == 1 { "" } else { "s" }
        ));
    }
    Ok(LenientHeader {
        len,
        rewritten,
        remarks,
    })
}

/// The library's message on one line, cut to a readable length (its parser errors
/// repeat the offending line and list every expected token).
fn shorten(msg: &str) -> String {
    const MAX: usize = 160;
    let one = crate::scene::error::one_line(msg);
    match one.char_indices().nth(MAX) {
        Some((cut, _)) => format!("{}...", &one[..cut]),
        None => one,
    }
}
