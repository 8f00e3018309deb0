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

/// Every file in `tests/fuzz_regressions/TARGET` through `entry`.
fn replay(target: &str, entry: fn(&[u8])) {
    replay_dir(&root().join("tests/fuzz_regressions").join(target), entry);
}

/// Every file in `dir` through `entry`. A missing or empty folder is a failure: a
/// replay of nothing would pass forever.
fn replay_dir(dir: &Path, entry: fn(&[u8])) {
    let mut files: Vec<PathBuf> = match fs::read_dir(dir) {
        Ok(d) => d.map(|e| e.expect("folder entry").path()).collect(),
        Err(e) => panic!("cannot read {}: {e}", dir.display()),
    };
    files.retain(|p| p.is_file());
    files.sort();
    assert!(
        !files.is_empty(),
        "no regression inputs in {}",
        dir.display()
    );
    for path in &files {
        let bytes = fs::read(path).expect("readable regression input");
        if std::panic::catch_unwind(|| entry(&bytes)).is_err() {
            panic!("regression input {} fails again", path.display());
        }
    }
}

#[test]
#[should_panic(expected = "cannot read")]
fn a_missing_regression_folder_fails() {
    replay("no_such_target", fuzzing::obj);
}

#[test]
#[should_panic(expected = "no regression inputs")]
fn an_empty_regression_folder_fails() {
    let empty = tempfile::tempdir().expect("temp dir");
    replay_dir(empty.path(), fuzzing::obj);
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
fn state_regressions() {
    replay("state", fuzzing::state);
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

/// `scripts/fuzz` run on a copy of itself in a scratch tree whose `cargo` is the shell
/// script `fake_cargo`: its exit status and output.
fn fuzz_script_with(fake_cargo: &str) -> std::process::Output {
    use std::os::unix::fs::PermissionsExt;
    let tree = tempfile::tempdir().expect("temp dir");
    let t = tree.path();
    for dir in [
        "scripts",
        "fuzz",
        "scenes/meshes",
        "tests/bad_scenes/meshes",
        "bin",
    ] {
        fs::create_dir_all(t.join(dir)).expect("scratch folder");
    }
    fs::copy(root().join("scripts/fuzz"), t.join("scripts/fuzz")).expect("copy scripts/fuzz");
    fs::write(t.join("scenes/meshes/a.obj"), "v 0 0 0\n").expect("seed");
    fs::write(t.join("tests/bad_scenes/meshes/b.obj"), "v 0 0 0\n").expect("seed");
    let cargo = t.join("bin/cargo");
    fs::write(&cargo, format!("#!/bin/sh\n{fake_cargo}\n")).expect("fake cargo");
    fs::set_permissions(&cargo, fs::Permissions::from_mode(0o755)).expect("chmod");
    let path = format!(
        "{}:{}",
        t.join("bin").display(),
        std::env::var("PATH").unwrap_or_default()
    );
    std::process::Command::new("bash")
        .arg(t.join("scripts/fuzz"))
        .arg("obj")
        .env("PATH", path)
        .env("FUZZ_SECONDS", "1")
        .output()
        .expect("bash runs scripts/fuzz")
}

#[test]
fn the_fuzz_script_fails_when_cargo_fuzz_does() {
    // cargo-fuzz not installed: cargo's own message and status.
    let out = fuzz_script_with("echo 'error: no such command: `fuzz`' >&2; exit 101");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "exit 0 without cargo-fuzz:\n{text}");
    assert!(text.contains("exited with status 101"), "{text}");
    // Exit 0 but the fuzzer never ran to its end.
    let out = fuzz_script_with("echo 'Compiling pathlight'; exit 0");
    assert!(!out.status.success(), "exit 0 without a fuzzing run");
    // A clean run passes, and a crash fails.
    let out = fuzz_script_with("echo 'Done 1234 runs in 1 second(s)'; exit 0");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "a clean run failed:\n{text}");
    let out = fuzz_script_with("echo '==1== ERROR: libFuzzer: deadly signal'; exit 77");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success() && text.contains("crash"), "{text}");
}
