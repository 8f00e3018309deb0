//! Entry points shared by the `cargo fuzz` targets (`fuzz/`) and the regression test that
//! replays their findings (`tests/fuzz_regressions.rs`). Not a stable API.
//!
//! Each entry takes arbitrary bytes, runs them through a public input path and panics
//! only when an invariant of the result is broken (an input the path rejects with an
//! error is fine). The scene entries read a *bundle*: the `.scn` text, then any number of
//! files, each introduced by a line `%%% NAME` and running to the next such line:
//!
//! ```text
//! screen 8 8
//! camera 0 0 5 1
//! mesh m.obj 0 0 0 1
//! %%% m.obj
//! v 0 0 0
//! v 1 0 0
//! v 0 1 0
//! f 1 2 3
//! ```
#![forbid(unsafe_code)]

mod check;
mod paths;
mod rays;
mod write;

use crate::accel::{self, AccelError, BackendKind};
use crate::scene::mesh::{Placement, parse_mesh, place};
use crate::scene::{MemoryMeshes, Scene, parse_scene};
use std::path::Path;

pub use check::check_scene;
pub use write::{scene_to_scn, scenes_match};

/// The line prefix that starts a file in a bundle.
pub const FILE_MARK: &[u8] = b"%%% ";

/// A bundle split into its scene text and files.
pub struct Bundle<'a> {
    /// The `.scn` text (everything before the first file line).
    pub scene: &'a [u8],
    /// `(name, bytes)` of each file, in order (a later file of the same name wins).
    pub files: Vec<(String, &'a [u8])>,
}

/// Splits a bundle (see the module doc).
pub fn split_bundle(data: &[u8]) -> Bundle<'_> {
    let mut marks = Vec::new(); // (line start, content start, name)
    let mut at = 0;
    for line in data.split_inclusive(|&b| b == b'\n') {
        if let Some(rest) = line.strip_prefix(FILE_MARK) {
            let name = String::from_utf8_lossy(rest).trim().to_string();
            marks.push((at, at + line.len(), name));
        }
        at += line.len();
    }
    let scene_end = marks.first().map_or(data.len(), |m| m.0);
    let files = marks
        .iter()
        .enumerate()
        .map(|(i, (_, start, name))| {
            let end = marks.get(i + 1).map_or(data.len(), |m| m.0);
            (name.clone(), &data[*start..end])
        })
        .collect();
    Bundle {
        scene: &data[..scene_end],
        files,
    }
}

/// Joins a scene text and files into a bundle (the inverse of [`split_bundle`] for
/// files that end with a newline and contain no file line).
pub fn join_bundle(scene: &str, files: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut out = scene.as_bytes().to_vec();
    if !out.is_empty() && !out.ends_with(b"\n") {
        out.push(b'\n');
    }
    for (name, bytes) in files {
        out.extend_from_slice(FILE_MARK);
        out.extend_from_slice(name.as_bytes());
        out.push(b'\n');
        out.extend_from_slice(bytes);
    }
    out
}

/// Parses a bundle's scene with its files in memory; `None` if it is not UTF-8 or the
/// parser rejects it (with an error, as it must).
pub fn parse_bundle(data: &[u8]) -> Option<Scene> {
    let bundle = split_bundle(data);
    let text = std::str::from_utf8(bundle.scene).ok()?;
    let mut meshes = MemoryMeshes::new();
    for (name, bytes) in bundle.files {
        meshes.insert(name, bytes.to_vec());
    }
    parse_scene("fuzz.scn", text, Path::new(""), &meshes)
        .ok()
        .map(|l| l.scene)
}

/// The `.scn` parser: a parsed scene satisfies [`check_scene`], and written back as
/// `.scn` (with its meshes as OBJ files) and parsed again it gives the same scene.
pub fn scn(data: &[u8]) {
    let Some(scene) = parse_bundle(data) else {
        return;
    };
    check_scene(&scene);
    let (text, files) = scene_to_scn(&scene);
    let again = join_bundle(&text, &files);
    let Some(back) = parse_bundle(&again) else {
        panic!("the re-written scene does not parse:\n{text}");
    };
    if let Err(why) = scenes_match(&scene, &back) {
        panic!("round trip changed the scene: {why}\n{text}");
    }
}

/// The OBJ loader (the bytes are one `.obj` file).
pub fn obj(data: &[u8]) {
    mesh_file("fuzz.obj", data);
}

/// The PLY loader (the bytes are one `.ply` file).
pub fn ply(data: &[u8]) {
    mesh_file("fuzz.ply", data);
}

/// Scene building and rendering: a parsed bundle is built into the Embree and obvhs
/// backends; a few rays through it get the same hit/miss answers from both wherever the
/// answer is not a tie (an edge or a grazing hit), and a few paths of every strategy on
/// both give radiance that is not negative (and finite in a tame scene). A scene obvhs
/// refuses as too deep for its traversal stack ([`AccelError::TooDeep`]) is not compared.
pub fn scene_build(data: &[u8]) {
    let Some(scene) = parse_bundle(data) else {
        return;
    };
    check_scene(&scene);
    let build = |kind| match accel::build(kind, &scene) {
        Ok(a) => Some(a),
        // A tree deeper than obvhs's traversal stack is refused, not a bug.
        Err(AccelError::TooDeep(_)) if kind == BackendKind::Obvhs => None,
        Err(e) => panic!("{kind:?} build failed on a parsed scene: {e}"),
    };
    let embree = build(BackendKind::Embree).expect("Embree has no depth limit");
    let Some(obvhs) = build(BackendKind::Obvhs) else {
        return;
    };
    let comparable = rays::comparable(&scene);
    rays::check_backends(&scene, &*embree, &*obvhs, comparable);
    paths::check_paths(
        &scene,
        &[("embree", &*embree), ("obvhs", &*obvhs)],
        comparable,
    );
}

/// The render state reader (the bytes are one state file, as a farm reads them from other
/// machines): a file it takes is a film of the header's size whose pass counts, stops and
/// means are sound, and written back and read again it is the same film; a file it
/// refuses gets one line naming the file. Memory stays bounded by the file's size, which
/// the reader checks against the header before it allocates anything of the header's.
pub fn state(data: &[u8]) {
    use crate::film::{StateReader, write_state};
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("fuzz.plstate");
    std::fs::write(&path, data).expect("write the input");
    let film = match StateReader::open(&path).and_then(|r| {
        let header = r.header().clone();
        r.into_film().map(|f| (f, header))
    }) {
        Ok(f) => f,
        Err(e) => {
            let line = e.to_string();
            assert!(
                line.starts_with(&path.display().to_string()) && !line.contains('\n'),
                "not one line naming the file: {line}"
            );
            return;
        }
    };
    let (film, header) = film;
    let pixels = film.width() * film.height();
    assert_eq!(
        (film.width(), film.height()),
        (header.width as usize, header.height as usize)
    );
    let active = (0..pixels).filter(|&i| film.is_active(i)).count();
    assert_eq!(active, film.active_count(), "active count");
    let passes = u64::from(film.passes());
    assert!((0..pixels).all(|i| film.pixel_passes(i) <= passes));
    assert!(film.pixel_passes_total() <= passes * pixels as u64);
    let _ = film.mean();
    let _ = film.samples_image();
    let again = dir.path().join("again.plstate");
    write_state(&film, &header, &again).expect("a film read is written back");
    let back = StateReader::open(&again)
        .and_then(StateReader::into_film)
        .expect("a film written is read back");
    assert_eq!(back.sums(), film.sums(), "sums round trip");
    assert_eq!(back.mean(), film.mean(), "means round trip");
}

/// A mesh file through the loader and placement: whatever comes out is in range and
/// finite.
fn mesh_file(name: &str, data: &[u8]) {
    let Ok(mesh) = parse_mesh(name, data) else {
        return;
    };
    let n = mesh.positions.len();
    assert!(
        mesh.positions.iter().all(|p| p.is_finite()),
        "position not finite"
    );
    assert!(
        mesh.normals.is_empty() || mesh.normals.len() == n,
        "normal count"
    );
    assert!(
        mesh.triangles.iter().flatten().all(|&k| (k as usize) < n),
        "index out of range"
    );
    let Ok((placed, dropped)) = place(name, mesh.clone(), &Placement::IDENTITY, 0) else {
        return;
    };
    assert_eq!(placed.triangles.len() + dropped, mesh.triangles.len());
    assert!(
        !placed.triangles.is_empty(),
        "placed mesh without triangles"
    );
    let (lo, hi) = crate::scene::Shape::Mesh(placed).bounds();
    assert!(
        lo.is_finite() && hi.is_finite() && lo.cmple(hi).all(),
        "bounds"
    );
}
