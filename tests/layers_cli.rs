//! `--aov` and `--target-error` from the command line: layer channels and files, layers
//! carried exactly through shards, merges and resumes, and the error-driven stop.

mod common;
use common::{bytes, fails, ok};

use std::path::Path;

const SMALL: [&str; 4] = ["--width", "40", "--height", "30"];

fn render(dir: &Path, extra: &[&str]) -> String {
    let mut args = vec!["render"];
    args.extend(SMALL);
    args.extend(extra);
    ok(&args, dir)
}

/// The channel names of an EXR file.
fn channels(path: &Path) -> Vec<String> {
    let meta = exr::meta::MetaData::read_from_file(path, false).unwrap();
    meta.headers[0]
        .channels
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect()
}

#[test]
fn layers_are_exr_channels_and_survive_shards_merges_and_resumes() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let aov = ["--aov", "albedo,normal,depth,variance"];
    render(
        dir,
        &[&aov[..], &["-q", "--spp", "16", "-o", "one.exr"]].concat(),
    );
    let names = channels(&dir.join("one.exr"));
    let want = [
        "B",
        "G",
        "R",
        "albedo.B",
        "albedo.G",
        "albedo.R",
        "depth.Z",
        "normal.X",
        "normal.Y",
        "normal.Z",
        "variance.B",
        "variance.G",
        "variance.R",
    ];
    assert_eq!(names, want);
    let one = bytes(dir.join("one.exr"));
    // Two shards, merged: the same bytes, layers included.
    for i in 0..2 {
        let shard = format!("{i}/2");
        let state = format!("s{i}.plstate");
        render(
            dir,
            &[
                &aov[..],
                &["-q", "--spp", "16", "--shard", &shard, "--state", &state],
            ]
            .concat(),
        );
    }
    ok(
        &[
            "merge",
            "-q",
            "s0.plstate",
            "s1.plstate",
            "-o",
            "merged.exr",
        ],
        dir,
    );
    assert!(bytes(dir.join("merged.exr")) == one, "merged shards differ");
    // Half the passes, resumed to all of them: the layers come from the state.
    render(
        dir,
        &[
            &aov[..],
            &["-q", "--spp", "8", "--state", "r.plstate", "-o", "r.exr"],
        ]
        .concat(),
    );
    ok(
        &["render", "-q", "--resume", "r.plstate", "--spp", "16"],
        dir,
    );
    assert!(bytes(dir.join("r.exr")) == one, "resumed render differs");
    // A resume that asks for other layers is refused.
    fails(
        &[
            "render",
            "--resume",
            "r.plstate",
            "--spp",
            "20",
            "--aov",
            "albedo",
        ],
        dir,
        "--aov albedo differs from the resumed state's albedo,normal,depth,variance",
    );
    // A shard without the surface layers does not merge with one that has them.
    render(
        dir,
        &[
            "-q",
            "--spp",
            "16",
            "--shard",
            "1/2",
            "--state",
            "plain.plstate",
        ],
    );
    fails(
        &["merge", "s0.plstate", "plain.plstate", "-o", "bad.exr"],
        dir,
        "plain.plstate: layers is none, but s0.plstate has albedo,normal,depth,variance",
    );
}

#[test]
fn png_and_hdr_outputs_get_a_file_per_layer() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let err = render(
        dir,
        &[
            "--spp",
            "4",
            "--aov",
            "normal,depth,variance",
            "-o",
            "a.png",
            "-o",
            "b.hdr",
        ],
    );
    for f in [
        "a.png",
        "a.normal.png",
        "a.depth.png",
        "a.variance.png",
        "b.hdr",
        "b.normal.hdr",
        "b.depth.hdr",
        "b.variance.hdr",
    ] {
        let img = pathlight::film::read_image(&dir.join(f)).unwrap();
        assert_eq!((img.width, img.height), (40, 30), "{f}");
        assert!(err.contains(f), "the summary names {f}: {err}");
    }
    assert!(
        !dir.join("a.albedo.png").exists(),
        "albedo was not asked for"
    );
    // Normals are stored as (n + 1) / 2, so 2v − 1 is a unit vector wherever a pixel's
    // samples all see one flat surface — most of the room (edges average to shorter
    // vectors). RGBE keeps ~1 % of the largest channel: allow 0.03 in the length.
    let n = pathlight::film::read_image(&dir.join("b.normal.hdr")).unwrap();
    let unit = n
        .data
        .iter()
        .filter(|p| {
            let len = p
                .iter()
                .map(|c| (2.0 * c - 1.0).powi(2))
                .sum::<f32>()
                .sqrt();
            (len - 1.0).abs() < 0.03
        })
        .count();
    assert!(
        unit * 10 > n.data.len() * 8,
        "{unit} of {} pixels hold unit normals",
        n.data.len()
    );
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn target_error_stops_the_render_when_the_estimate_is_reached() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let err = render(
        dir,
        &["--target-error", "0.2", "--stats", "s.json", "-o", "a.exr"],
    );
    let v = json(&dir.join("s.json"));
    assert_eq!(
        v["settings"]["error_groups"], "4",
        "--target-error renders four groups"
    );
    let passes = v["passes"]["in_film"].as_u64().unwrap();
    let rel = v["error_estimate"]["relative_standard_error"]
        .as_f64()
        .unwrap();
    assert!(rel <= 0.2, "stopped at {rel}: {err}");
    assert!(passes >= 8 && passes.is_multiple_of(4), "{passes} passes");
    // A tighter target needs more passes; --spp caps it.
    let err = render(
        dir,
        &["--target-error", "0.05", "--stats", "t.json", "-o", "b.exr"],
    );
    let t = json(&dir.join("t.json"));
    let more = t["passes"]["in_film"].as_u64().unwrap();
    assert!(more > passes, "{more} vs {passes} passes: {err}");
    assert!(
        t["error_estimate"]["relative_standard_error"]
            .as_f64()
            .unwrap()
            <= 0.05
    );
    render(
        dir,
        &[
            "--target-error",
            "0.0001",
            "--spp",
            "12",
            "--stats",
            "u.json",
            "-o",
            "c.exr",
        ],
    );
    let u = json(&dir.join("u.json"));
    assert_eq!(u["passes"]["in_film"], 12);
    // A black image (no light) has no error to wait for: --target-error alone stops.
    std::fs::write(
        dir.join("dark.scn"),
        "screen 20 15\ncamera 0 0 5 0.5\nbrdf 0.5 0.5 0.5 0 0 0 1\nsphere 0 0 0 1\n",
    )
    .unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_pathlight"))
        .args([
            "render",
            "-q",
            "dark.scn",
            "--target-error",
            "0.01",
            "-o",
            "dark.exr",
        ])
        .current_dir(dir)
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed().as_secs() > 60 {
            child.kill().unwrap();
            panic!("--target-error on a black image did not stop");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(child.wait().unwrap().success());
    // The resume of a part of a render has no error of its own to stop on (even with the
    // error groups).
    render(
        dir,
        &[
            "-q",
            "--spp",
            "16",
            "--passes",
            "0..8",
            "--error-estimate",
            "--state",
            "part.plstate",
        ],
    );
    fails(
        &[
            "render",
            "--resume",
            "part.plstate",
            "--target-error",
            "0.1",
        ],
        dir,
        "holds part of a render (passes 0..8 of 16)",
    );
    for (args, needle) in [
        (
            &["--target-error", "0", "-o", "x.exr"][..],
            "--target-error must be a positive",
        ),
        (
            &["--target-error", "nan", "-o", "x.exr"],
            "--target-error must be a positive",
        ),
        (
            &[
                "--target-error",
                "0.1",
                "--shard",
                "0/2",
                "--state",
                "x.plstate",
            ],
            "cannot be used with",
        ),
        (
            &["--aov", "albedo,glow", "-o", "x.exr"],
            "unknown layer 'glow'",
        ),
        (
            &["--denoise", "--shard", "0/2", "--state", "x.plstate"],
            "cannot be used with",
        ),
    ] {
        fails(&[&["render"][..], args].concat(), dir, needle);
    }
}

#[test]
fn the_stats_mean_variance_is_the_variance_layers_mean() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    render(
        dir,
        &["--aov", "variance", "--stats", "s.json", "-o", "v.exr"],
    );
    let v = json(&dir.join("s.json"));
    assert_eq!(
        v["settings"]["error_groups"], "4",
        "--aov variance renders four groups"
    );
    let stated = v["error_estimate"]["mean_variance"].as_f64().unwrap();
    let image = exr::prelude::read_all_flat_layers_from_file(dir.join("v.exr")).unwrap();
    let (mut sum, mut n) = (0.0f64, 0usize);
    for ch in &image.layer_data[0].channel_data.list {
        if ch.name.to_string().starts_with("variance.") {
            for v in ch.sample_data.values_as_f32() {
                sum += f64::from(v);
                n += 1;
            }
        }
    }
    assert_eq!(n, 3 * 40 * 30);
    let mean = sum / n as f64;
    // The layer holds f32s of the same per-pixel values the stats average.
    assert!(
        stated > 0.0 && (mean - stated).abs() <= 1e-6 * stated,
        "{mean} vs {stated}"
    );
}
