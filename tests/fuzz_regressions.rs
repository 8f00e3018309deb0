//! Replays what the fuzz targets found (`tests/fuzz_regressions/TARGET/*`, each input
//! that once crashed or broke an invariant) through the same entry points
//! (`pathlight::fuzzing`), and runs the bundled scenes through the scene targets, so the
//! round trip and backend agreement are checked on every test run, not only when fuzzing.

use pathlight::fuzzing;
use std::fs;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// Every file in `tests/fuzz_regressions/TARGET` through `entry`; returns how many.
fn replay(target: &str, entry: fn(&[u8])) -> usize {
    let dir = root().join("tests/fuzz_regressions").join(target);
    let mut n = 0;
    let mut files: Vec<_> = fs::read_dir(&dir)
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    files.sort();
    for path in files.iter().filter(|p| p.is_file()) {
        let bytes = fs::read(path).expect("readable regression input");
        let name = path.display().to_string();
        if std::panic::catch_unwind(|| entry(&bytes)).is_err() {
            panic!("{target}: regression input {name} fails again");
        }
        n += 1;
    }
    n
}

#[test]
fn scn_regressions() {
    replay("scn", fuzzing::scn);
}

#[test]
fn obj_regressions() {
    replay("obj", fuzzing::obj);
}

#[test]
fn ply_regressions() {
    replay("ply", fuzzing::ply);
}

#[test]
fn scene_build_regressions() {
    replay("scene_build", fuzzing::scene_build);
}

/// A `.scn` file and the mesh files it names, as a fuzz bundle.
fn bundle(scn: &Path) -> Vec<u8> {
    let text = fs::read_to_string(scn).expect("scene text");
    let dir = scn.parent().expect("scene folder");
    let mut files = Vec::new();
    for line in text.lines() {
        let mut tokens = line.split_whitespace();
        if let (Some("mesh"), Some(name)) = (tokens.next(), tokens.next())
            && let Ok(bytes) = fs::read(dir.join(name))
        {
            files.push((name.to_string(), bytes));
        }
    }
    fuzzing::join_bundle(&text, &files)
}

/// The bundled scenes parse, pass the invariants, survive the write/re-parse round trip,
/// and the backends agree on them; the bundle split is the inverse of the join.
#[test]
fn bundled_scenes_through_the_scene_targets() {
    let mut n = 0;
    for entry in fs::read_dir(root().join("scenes")).expect("scenes/") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "scn") {
            let data = bundle(&path);
            assert!(
                fuzzing::parse_bundle(&data).is_some(),
                "{} does not parse as a bundle",
                path.display()
            );
            fuzzing::scn(&data);
            fuzzing::scene_build(&data);
            n += 1;
        }
    }
    assert!(n >= 2, "expected the bundled scenes, found {n}");
}

#[test]
fn bundle_split_and_join() {
    let files = vec![
        ("a.obj".to_string(), b"v 0 0 0\n".to_vec()),
        ("b.ply".to_string(), b"ply\n\x00\x01".to_vec()),
    ];
    let data = fuzzing::join_bundle("screen 1 1", &files);
    let b = fuzzing::split_bundle(&data);
    assert_eq!(b.scene, b"screen 1 1\n");
    let got: Vec<_> = b
        .files
        .iter()
        .map(|(n, d)| (n.clone(), d.to_vec()))
        .collect();
    assert_eq!(got, files);
}
