//! Helpers the command-line tests share: run the binary, expect success or a one-line
//! failure that writes nothing.
#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// The binary under test.
pub fn pathlight() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pathlight"))
}

pub fn run(args: &[&str], cwd: &Path) -> Output {
    pathlight()
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .output()
        .expect("pathlight runs")
}

pub fn ok(args: &[&str], cwd: &Path) -> String {
    let out = run(args, cwd);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "pathlight {args:?} failed: {err}");
    err
}

/// Fails with one line naming `needle`, and writes no file whose name starts with `out`.
pub fn fails(args: &[&str], cwd: &Path, needle: &str) {
    let before = files(cwd);
    let out = run(args, cwd);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "pathlight {args:?} succeeded");
    assert!(
        err.contains(needle),
        "pathlight {args:?}: {err:?} lacks {needle:?}"
    );
    assert_eq!(err.trim().lines().count(), 1, "not one line: {err:?}");
    assert_eq!(files(cwd), before, "pathlight {args:?} wrote files");
}

pub fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

pub fn bytes(p: PathBuf) -> Vec<u8> {
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}
