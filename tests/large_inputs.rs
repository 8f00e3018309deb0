//! Inputs that would need more memory than a machine has are refused cleanly, before
//! anything is allocated for them.

use clap::Parser;
use pathlight::cli::{Cli, run};
use pathlight::scene::{MAX_SCREEN_PIXELS, MemoryMeshes, mesh::parse_mesh, parse_scene};
use std::path::Path;

fn huge_ply(vertices: u64, faces: u64) -> Vec<u8> {
    format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {vertices}\nproperty float x\n\
         property float y\nproperty float z\nelement face {faces}\n\
         property list uchar int vertex_indices\nend_header\n"
    )
    .into_bytes()
}

/// 10^10 vertices (120 GB of floats) declared in a header-only file: refused with the
/// file's name and a memory estimate, before the loader allocates anything.
#[test]
fn ply_header_declaring_ten_billion_vertices() {
    let bytes = huge_ply(10_000_000_000, 1);
    let err = parse_mesh("huge.ply", &bytes).expect_err("must be refused");
    assert!(err.contains("'huge.ply'"), "{err}");
    assert!(err.contains("10000000000 vertices"), "{err}");
    assert!(err.contains("MiB in memory"), "{err}");

    // Through the scene parser, the error names the scene line too.
    let meshes = MemoryMeshes::new().with("huge.ply", bytes);
    let text = "screen 4 4\ncamera 0 0 5 1\nmesh huge.ply 0 0 0 1\n";
    let err = parse_scene("s.scn", text, Path::new(""), &meshes).expect_err("refused");
    let msg = err.to_string();
    assert!(msg.starts_with("s.scn:3:"), "{msg}");
    assert!(msg.contains("MiB in memory"), "{msg}");
}

/// A count that fits in the payload-size check's arithmetic only by saturating.
#[test]
fn ply_counts_near_the_integer_limits() {
    let bytes = huge_ply(u64::MAX / 2, u64::MAX / 2);
    let err = parse_mesh("max.ply", &bytes).expect_err("must be refused");
    assert!(err.contains("'max.ply'"), "{err}");
}

/// 16384×16384 (2^28 pixels, 4× the bound) through the `--width/--height` overrides is
/// refused before the film is allocated or anything is rendered.
#[test]
fn cli_refuses_an_image_beyond_the_pixel_bound() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("big.png");
    let cli = Cli::try_parse_from([
        "pathlight",
        "render",
        "--width",
        "16384",
        "--height",
        "16384",
        "--spp",
        "1",
        "--quiet",
        "-o",
        out.to_str().expect("utf-8 temp path"),
    ])
    .expect("arguments in range one by one");
    let err = run(cli).expect_err("must be refused").to_string();
    assert!(err.contains(&MAX_SCREEN_PIXELS.to_string()), "{err}");
    assert!(!out.exists());
}

/// One side beyond the side bound is refused by the argument parser itself.
#[test]
fn cli_refuses_a_side_beyond_the_side_bound() {
    assert!(Cli::try_parse_from(["pathlight", "render", "--width", "16385"]).is_err());
}
