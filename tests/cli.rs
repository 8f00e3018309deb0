//! The command line as a user meets it: bad flags and bad scenes exit non-zero with one
//! clear line, outputs and checkpoints are written, Ctrl-C leaves a valid image.

mod common;
use common::{pathlight, run};

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn tmpdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// A failed run: non-zero exit, exactly one line on stderr, containing `needle`.
fn assert_one_line_error(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "expected failure, got success; stderr: {err}"
    );
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert!(err.contains(needle), "stderr {err:?} lacks {needle:?}");
    // clap's usage errors add a usage hint; our own errors are exactly one line.
    if !err.contains("Usage:") {
        assert_eq!(lines.len(), 1, "more than one line: {err:?}");
    }
}

#[test]
fn bad_flags_are_refused() {
    let d = tmpdir();
    for (args, needle) in [
        (&["render", "--spp", "0"][..], "--spp"),
        (&["render", "--spp", "ten"][..], "--spp"),
        (
            &["render", "--integrator", "bidir"][..],
            "unknown integrator 'bidir'",
        ),
        (
            &["render", "--backend", "optix"][..],
            "unknown backend 'optix'",
        ),
        (
            &["render", "--time=-3"][..],
            "--time must be a positive number",
        ),
        (&["render", "--threads", "0"][..], "--threads"),
        (
            &["render", "--sampler", "halton"][..],
            "unknown sampler 'halton'",
        ),
        (
            &["render", "--rr", "always"][..],
            "unknown roulette 'always'",
        ),
        (
            &["render", "--integrator", "explicit", "--rr-depth", "3"][..],
            "--rr-depth applies to throughput roulette only",
        ),
        (&["render", "--rr-depth", "x"][..], "--rr-depth"),
        (&["render", "--max-file-size", "4X"][..], "unknown unit 'X'"),
        (
            &["check", "--max-file-size", "0"][..],
            "not a positive size",
        ),
        (&["render", "--width", "0"][..], "--width"),
        (&["render", "--checkpoints", "8,x"][..], "--checkpoints"),
        (&["render", "-o", "image.jpg"][..], "image.jpg"),
        (
            &["render", "-o", "no/such/dir/image.png"][..],
            "no/such/dir",
        ),
        (&["frobnicate"][..], "frobnicate"),
    ] {
        let out = run(args, d.path());
        assert_one_line_error(&out, needle);
    }
    // Without the `denoise` feature, asking for it says how to build it.
    if !cfg!(feature = "denoise") {
        for args in [
            &["render", "--denoise"][..],
            &["denoise-compare", "--reference", "r.exr"],
        ] {
            assert_one_line_error(&run(args, d.path()), "--features denoise");
        }
    }
    // Nothing was written by any of the refused runs.
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0);
}

#[test]
fn files_over_max_file_size_are_refused_with_the_line() {
    let d = tmpdir();
    let scene = repo("scenes/testscene.scn");
    let scene = scene.to_str().unwrap();
    // The scene file (1.7 kB) passes at 8 KiB; its first mesh over that does not.
    let out = run(&["check", scene, "--max-file-size", "8K"], d.path());
    assert_one_line_error(
        &out,
        "testscene.scn:51: cannot read mesh file 'meshes/dwarf.obj': 178022 bytes or more, over the limit of 8192 bytes",
    );
    let out = run(&["check", scene, "--max-file-size", "1K"], d.path());
    assert_one_line_error(&out, "cannot read the scene file");
    let out = run(&["check", scene, "--max-file-size", "1M"], d.path());
    assert!(out.status.success());
}

#[test]
fn bad_scenes_exit_with_file_and_line() {
    let d = tmpdir();
    let bad = repo("tests/bad_scenes/unknown_command.scn");
    let out = run(
        &["render", bad.to_str().unwrap(), "-o", "x.png", "--spp", "1"],
        d.path(),
    );
    assert_one_line_error(&out, "unknown_command.scn:3: unknown command 'spheer'");
    let out = run(&["check", "missing.scn"], d.path());
    assert_one_line_error(&out, "missing.scn");
    assert!(!d.path().join("x.png").exists());
}

#[test]
fn scene_warnings_are_errors_under_strict() {
    let d = tmpdir();
    let scene = d.path().join("bright.scn");
    std::fs::write(
        &scene,
        "screen 4 3\ncamera 0 0 5 0.5\nlight 1 1 1\nsphere 0 0 9 1\nbrdf 0.8 0.8 0.8 0.3 0.3 0.3 10\nsphere 0 0 0 1\n",
    )
    .unwrap();
    let s = scene.to_str().unwrap();
    // A warning with FILE:LINE, and the render goes on (even with --quiet).
    let out = run(&["render", s, "-o", "a.png", "--spp", "1", "-q"], d.path());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("bright.scn:5: warning: brdf albedo kd + ks"),
        "{err}"
    );
    assert!(d.path().join("a.png").exists());
    // --strict: one line, non-zero, nothing rendered; `check` alike.
    let out = run(
        &["render", s, "-o", "b.png", "--spp", "1", "--strict"],
        d.path(),
    );
    assert_one_line_error(&out, "bright.scn:5: brdf albedo kd + ks");
    assert!(!d.path().join("b.png").exists());
    assert!(run(&["check", s], d.path()).status.success());
    let out = run(&["check", s, "--strict"], d.path());
    assert_one_line_error(&out, "bright.scn:5: brdf albedo kd + ks");
}

#[test]
fn microfacet_is_chosen_and_reported() {
    let d = tmpdir();
    let scene = repo("scenes/glossy.scn");
    let out = run(
        &[
            "render",
            scene.to_str().unwrap(),
            "-o",
            "g.png",
            "--spp",
            "1",
            "--width",
            "16",
            "--height",
            "12",
            "--microfacet",
            "beckmann",
        ],
        d.path(),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("beckmann microfacet"), "{err}");
    assert!(err.contains("paths ended below the surface"), "{err}");
    let out = run(&["render", "--microfacet", "cook"], d.path());
    assert_one_line_error(&out, "unknown microfacet distribution 'cook'");
}

#[test]
fn both_path_loops_write_the_same_pixels_and_a_resume_keeps_its_loop() {
    // On obvhs both loops ask the same single-ray queries, so the pixels are the same
    // bits (Embree's packet kernels may round a rare ray differently: tests/wavefront.rs).
    let d = tmpdir();
    let small = ["--spp", "3", "--width", "23", "--height", "17", "-q"];
    for (path_loop, out) in [("scalar", "s.exr"), ("wavefront", "w.exr")] {
        let mut args = vec![
            "render",
            "--backend",
            "obvhs",
            "--loop",
            path_loop,
            "-o",
            out,
        ];
        args.extend(small);
        let o = run(&args, d.path());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let read = |f: &str| pathlight::film::read_image(&d.path().join(f)).unwrap();
    let (s, w) = (read("s.exr"), read("w.exr"));
    assert_eq!((s.width, s.height), (w.width, w.height));
    for y in 0..s.height {
        for x in 0..s.width {
            assert_eq!(s.get(x, y), w.get(x, y), "pixel ({x}, {y})");
        }
    }
    let out = run(&["render", "--loop", "megakernel"], d.path());
    assert_one_line_error(&out, "unknown path loop 'megakernel'");
    // The loop is a recorded setting: a resume keeps it and refuses another.
    let mut args = vec![
        "render",
        "--loop",
        "scalar",
        "--state",
        "a.plstate",
        "-o",
        "a.exr",
    ];
    args.extend(small);
    assert!(run(&args, d.path()).status.success());
    let out = run(
        &[
            "render",
            "--resume",
            "a.plstate",
            "--spp",
            "5",
            "--loop",
            "wavefront",
            "-q",
        ],
        d.path(),
    );
    assert_one_line_error(
        &out,
        "--loop wavefront differs from the resumed state's scalar",
    );
}

#[test]
fn renders_outputs_and_checkpoints() {
    let d = tmpdir();
    let out = run(
        &[
            "render",
            "--spp",
            "4",
            "--checkpoints",
            "1,2",
            "--width",
            "40",
            "--height",
            "30",
            "-o",
            "a.exr",
            "-o",
            "a.png",
            "-o",
            "a.hdr",
        ],
        d.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = String::from_utf8_lossy(&out.stderr);
    assert!(
        summary.contains("4 passes") && summary.contains("Mray/s"),
        "{summary}"
    );
    for name in [
        "a.exr", "a.png", "a.hdr", "a-1.exr", "a-2.exr", "a-1.png", "a-2.hdr",
    ] {
        let img = pathlight::film::read_image(&d.path().join(name))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((img.width, img.height), (40, 30), "{name}");
    }
    // The checkpoint after 2 passes is, byte for byte, a 2-pass render with the same seed;
    // the final image is not.
    let out = run(
        &[
            "render", "--spp", "2", "--width", "40", "--height", "30", "-o", "b.exr",
        ],
        d.path(),
    );
    assert!(out.status.success());
    let bytes = |n: &str| std::fs::read(d.path().join(n)).unwrap();
    assert!(
        bytes("a-2.exr") == bytes("b.exr"),
        "checkpoint 2 differs from --spp 2"
    );
    assert!(bytes("a.exr") != bytes("b.exr"));
    // diff of an image with itself: zero error.
    let out = run(&["diff", "a.exr", "a.exr"], d.path());
    assert!(out.status.success());
    let report = String::from_utf8_lossy(&out.stdout);
    let field = |name: &str| {
        report
            .lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_whitespace().last())
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or_else(|| panic!("no {name} in {report}"))
    };
    assert_eq!(field("RMSE"), 0.0, "{report}");
    assert_eq!(field("max |A-B|"), 0.0, "{report}");
    assert!(report.contains("differing pixels  0 "), "{report}");
    // check prints a summary.
    let out = run(
        &["check", repo("scenes/testscene.scn").to_str().unwrap()],
        d.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&out.stdout)
            .to_lowercase()
            .contains("triangles")
    );
}

#[test]
fn same_seed_same_file_other_seed_other_file() {
    let d = tmpdir();
    let base = [
        "render", "--spp", "2", "--width", "24", "--height", "18", "--quiet",
    ];
    let with = |extra: &[&'static str]| {
        let mut v = base.to_vec();
        v.extend_from_slice(extra);
        v
    };
    let runs = [
        with(&["-o", "s0.exr", "--seed", "3"]),
        with(&["-o", "s1.exr", "--seed", "3", "--threads", "1"]),
        with(&["-o", "s2.exr", "--seed", "3", "--backend", "obvhs"]),
        with(&["-o", "s3.exr", "--seed", "4"]),
    ];
    for args in &runs {
        assert!(run(args, d.path()).status.success());
    }
    let bytes = |n: &str| std::fs::read(d.path().join(n)).unwrap();
    let img = |n: &str| pathlight::film::read_image(&d.path().join(n)).unwrap();
    // Another thread count: the same file, byte for byte.
    assert!(
        bytes("s0.exr") == bytes("s1.exr"),
        "thread count changed the file"
    );
    // Another backend: the same random numbers, but a last-bit difference in a hit can
    // change a path (a throughput-roulette decision compares the path weight with a
    // random number), so the images agree but for the pixels of such paths. Counted in
    // pixels, not by RMSE, which one such path dominates: on the bundled scene at
    // 100×75, 4 passes, seeds 1–6, 45 of 45 000 pixels differ between the backends
    // (0.1 %); with another seed nearly all do.
    let differ = |a: &str, b: &str| {
        let d = pathlight::film::diff(&img(a), &img(b)).unwrap();
        d.differing_pixels as f64 / (d.width * d.height) as f64
    };
    let (d_backend, d_seed) = (differ("s0.exr", "s2.exr"), differ("s0.exr", "s3.exr"));
    assert!(
        d_backend < 0.05 && d_seed > 0.5,
        "same seed, other backend: {d_backend} of the pixels differ, another seed: {d_seed}"
    );
    assert!(d_seed > 0.0);
}

#[test]
fn interrupt_writes_the_image_so_far() {
    let d = tmpdir();
    let mut child = pathlight()
        .args([
            "render",
            "--spp",
            "1000000",
            "--width",
            "32",
            "--height",
            "24",
            "-o",
            "int.exr",
            "--checkpoints",
            "1",
            "--quiet",
        ])
        .current_dir(d.path())
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Evidence that the render loop runs (and so that the handler is installed): the
    // checkpoint after the first pass. A slow or loaded machine only makes this wait
    // longer; a fixed sleep could interrupt before the handler exists.
    let t0 = Instant::now();
    while !d.path().join("int-1.exr").exists() {
        if let Some(s) = child.try_wait().unwrap() {
            panic!("render ended ({s}) before its first checkpoint");
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no checkpoint after 60 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let t0 = Instant::now();
    let out = loop {
        if let Some(_s) = child.try_wait().unwrap() {
            break child.wait_with_output().unwrap();
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "render did not stop after SIGINT"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("interrupted: the image holds"), "{err}");
    let img = pathlight::film::read_image(&d.path().join("int.exr")).unwrap();
    assert_eq!((img.width, img.height), (32, 24));
    assert!(img.data.iter().any(|p| p[1] > 0.0));
    // No temporary files left beside it and the checkpoint.
    let mut names: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert_eq!(names, ["int-1.exr", "int.exr"], "{names:?}");
}

#[test]
fn check_verbose_names_the_embree_library_it_runs() {
    let out = run(&["check", "--verbose"], &repo(""));
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("Embree "))
        .unwrap_or_else(|| panic!("no Embree line in {text}"));
    let headers = pathlight::accel::embree::HEADERS_MAJOR;
    assert!(
        line.starts_with(&format!("Embree {headers}."))
            && line.ends_with(&format!("built with the Embree {headers} headers)")),
        "{line}"
    );
    // Without --verbose: no such line.
    let out = run(&["check"], &repo(""));
    assert!(!String::from_utf8_lossy(&out.stdout).contains("Embree "));
}

#[test]
fn obvhs_refuses_a_tree_too_deep_for_its_stack_naming_the_scene() {
    // 110 rings of 32 triangles, ring i at scale 1e8·0.7^i around the eye: obvhs's tree
    // would need more traversal stack than it has (see the obvhs unit tests).
    let d = tmpdir();
    let mut obj = String::new();
    for i in 0..110 {
        let s = 1e8 * 0.7f32.powi(i);
        for j in 0..32 {
            let a = std::f32::consts::TAU * j as f32 / 32.0;
            let (x, y) = (a.cos() * s, a.sin() * s);
            for (dx, dy) in [(0.0, 0.0), (0.2 * s, 0.0), (0.0, 0.2 * s)] {
                obj.push_str(&format!("v {:e} {:e} {:e}\n", x + dx, y + dy, s));
            }
            let k = 3 * (32 * i + j);
            obj.push_str(&format!("f {} {} {}\n", k + 1, k + 2, k + 3));
        }
    }
    std::fs::write(d.path().join("rings.obj"), obj).unwrap();
    std::fs::write(
        d.path().join("rings.scn"),
        "screen 8 8\ncamera 0 0 0 0.5\nbrdf 0.5 0.5 0.5  0 0 0  1\nmesh rings.obj 0 0 0 1 z 0\n",
    )
    .unwrap();
    let args = [
        "render",
        "rings.scn",
        "--spp",
        "1",
        "-o",
        "r.exr",
        "--quiet",
    ];
    let out = run(&[&args[..], &["--backend", "obvhs"]].concat(), d.path());
    assert_one_line_error(&out, "rings.scn: the obvhs backend: cannot build");
    assert_one_line_error(&out, "traversal stack entries");
    assert!(!d.path().join("r.exr").exists());
    // Embree has no such limit.
    let out = run(&args, d.path());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
