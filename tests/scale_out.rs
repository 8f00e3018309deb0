//! Scale-out and resume from the command line: any split of the passes, merged in any
//! order, any thread count, a render stopped by Ctrl-C or `kill -9` and resumed — all give
//! the image one process makes, byte for byte. Bad state files and bad merges get one line
//! and write nothing.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{bytes, fails, ok, pathlight, run};

const SMALL: [&str; 6] = ["--width", "40", "--height", "30", "--spp", "64"];

fn render(dir: &Path, extra: &[&str]) -> String {
    let mut args = vec!["render", "-q"];
    args.extend(SMALL);
    args.extend(extra);
    ok(&args, dir)
}

#[test]
fn any_split_thread_count_and_merge_order_gives_the_same_bytes() {
    // One error group (the default) and four (--error-estimate): each its own image,
    // each the same bytes however it is split.
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let mut images = Vec::new();
    for groups in [&[][..], &["--error-estimate"]] {
        let render = |extra: &[&str]| render(dir, &[groups, extra].concat());
        render(&["--threads", "2", "-o", "one.exr"]);
        let one = bytes(dir.join("one.exr"));
        for t in ["1", "4"] {
            render(&["--threads", t, "-o", "t.exr"]);
            assert!(bytes(dir.join("t.exr")) == one, "{groups:?}: {t} threads");
        }
        // The scalar loop's image is its own (the loop is a recorded setting), and as
        // independent of the thread count.
        render(&["--loop", "scalar", "--threads", "1", "-o", "s1.exr"]);
        render(&["--loop", "scalar", "--threads", "3", "-o", "s3.exr"]);
        assert!(
            bytes(dir.join("s1.exr")) == bytes(dir.join("s3.exr")),
            "{groups:?}: the scalar loop"
        );
        for split in [&[0, 64][..], &[0, 1, 64], &[0, 13, 30, 64]] {
            let mut states = Vec::new();
            for w in split.windows(2) {
                let name = format!("p{}-{}.plstate", w[0], w[1]);
                let range = format!("{}..{}", w[0], w[1]);
                render(&["--threads", "1", "--passes", &range, "--state", &name]);
                states.push(name);
            }
            for reversed in [false, true] {
                if reversed {
                    states.reverse();
                }
                let mut args = vec!["merge", "-q", "-o", "m.exr"];
                args.extend(states.iter().map(String::as_str));
                ok(&args, dir);
                assert!(
                    bytes(dir.join("m.exr")) == one,
                    "{groups:?}: split {split:?}, reversed {reversed}"
                );
            }
            for s in &states {
                std::fs::remove_file(dir.join(s)).unwrap();
            }
        }
        // --shard I/K tiles the passes the same way.
        for i in 0..4 {
            render(&[
                "--shard",
                &format!("{i}/4"),
                "--state",
                &format!("s{i}.plstate"),
            ]);
        }
        ok(
            &[
                "merge",
                "-q",
                "s2.plstate",
                "s0.plstate",
                "s3.plstate",
                "s1.plstate",
                "-o",
                "m.exr",
                "--state",
                "all.plstate",
            ],
            dir,
        );
        assert!(bytes(dir.join("m.exr")) == one, "{groups:?}: 4 shards");
        // The merged state is a whole render: it merges and resumes like one.
        ok(&["merge", "-q", "all.plstate", "-o", "again.exr"], dir);
        assert!(bytes(dir.join("again.exr")) == one, "{groups:?}");
        for f in ["s0", "s1", "s2", "s3", "all"] {
            std::fs::remove_file(dir.join(format!("{f}.plstate"))).unwrap();
        }
        images.push(pathlight::film::read_image(&dir.join("one.exr")).unwrap());
    }
    // Compared by pixels: the files differ in their error_groups metadata anyway.
    assert!(
        images[0].data != images[1].data,
        "one and four groups render other samples"
    );
}

#[test]
fn resumes_keep_their_error_groups_and_merges_refuse_to_mix_them() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let groups_of = |p: &str| {
        pathlight::film::StateReader::open(&dir.join(p))
            .unwrap()
            .error_groups()
            .count()
    };
    // A four-group render resumed without the flag goes on in four groups, to the bytes
    // of the whole render (and the summary still has the estimate).
    render(dir, &["--error-estimate", "-o", "whole4.exr"]);
    let six = ["--width", "40", "--height", "30"];
    ok(
        &[
            &[
                "render",
                "-q",
                "--spp",
                "24",
                "--error-estimate",
                "--state",
                "e.plstate",
            ][..],
            &six,
        ]
        .concat(),
        dir,
    );
    assert_eq!(groups_of("e.plstate"), 4);
    let summary = ok(
        &[
            "render",
            "--resume",
            "e.plstate",
            "--spp",
            "64",
            "-o",
            "r4.exr",
        ],
        dir,
    );
    assert!(summary.contains("relative error"), "{summary}");
    assert!(bytes(dir.join("r4.exr")) == bytes(dir.join("whole4.exr")));
    assert_eq!(groups_of("e.plstate"), 4);
    // Giving the flag again is no contradiction.
    ok(
        &[
            "render",
            "-q",
            "--resume",
            "e.plstate",
            "--spp",
            "68",
            "--error-estimate",
        ],
        dir,
    );
    // A one-group state has no estimate to give: asking for one is refused, naming it.
    ok(
        &[
            &["render", "-q", "--spp", "16", "--state", "u.plstate"][..],
            &six,
        ]
        .concat(),
        dir,
    );
    assert_eq!(groups_of("u.plstate"), 1);
    for (flag, extra) in [
        ("--error-estimate", &["--error-estimate"][..]),
        ("--target-error", &["--target-error", "0.1"]),
    ] {
        fails(
            &[
                &["render", "--resume", "u.plstate", "--spp", "32"][..],
                extra,
            ]
            .concat(),
            dir,
            &format!(
                "u.plstate: rendered with one error group, so it has no error estimate for {flag}"
            ),
        );
    }
    let summary = ok(
        &[
            "render",
            "--resume",
            "u.plstate",
            "--spp",
            "32",
            "-o",
            "u.exr",
        ],
        dir,
    );
    assert!(
        summary.contains("error not estimated (--error-estimate)"),
        "{summary}"
    );
    assert_eq!(groups_of("u.plstate"), 1);
    // Shards of one render with and without the groups do not merge.
    render(
        dir,
        &[
            "--shard",
            "0/2",
            "--state",
            "a0.plstate",
            "--error-estimate",
        ],
    );
    render(dir, &["--shard", "1/2", "--state", "a1.plstate"]);
    fails(
        &["merge", "a0.plstate", "a1.plstate", "-o", "mixed.exr"],
        dir,
        "a1.plstate: 1 error group, but a0.plstate has 4 (renders with and without --error-estimate do not merge",
    );
    fails(
        &["merge", "a1.plstate", "a0.plstate", "-o", "mixed.exr"],
        dir,
        "a0.plstate: 4 error groups, but a1.plstate has 1",
    );
    // Four-group shards merge to the four-group image.
    render(
        dir,
        &[
            "--shard",
            "1/2",
            "--state",
            "b1.plstate",
            "--error-estimate",
        ],
    );
    let summary = ok(&["merge", "a0.plstate", "b1.plstate", "-o", "m4.exr"], dir);
    assert!(summary.contains("relative error"), "{summary}");
    assert!(bytes(dir.join("m4.exr")) == bytes(dir.join("whole4.exr")));
}

#[test]
fn shard_auto_reads_the_job_array() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    render(dir, &["--shard", "1/4", "--state", "fixed.plstate"]);
    let mut args = vec!["render", "-q", "--shard", "auto", "--state", "auto.plstate"];
    args.extend(SMALL);
    let status = pathlight()
        .args(&args)
        .current_dir(dir)
        .env("SLURM_ARRAY_TASK_ID", "11")
        .env("SLURM_ARRAY_TASK_MIN", "10")
        .env("SLURM_ARRAY_TASK_COUNT", "4")
        .status()
        .unwrap();
    assert!(status.success());
    let header = |p: &str| {
        pathlight::film::StateReader::open(&dir.join(p))
            .unwrap()
            .header()
            .clone()
    };
    assert_eq!(header("auto.plstate").passes, vec![[16, 32]]);
    assert_eq!(header("fixed.plstate").passes, vec![[16, 32]]);
    fails(
        &["render", "--shard", "auto", "--state", "x.plstate"],
        dir,
        "neither SLURM_ARRAY_TASK_ID",
    );
}

#[test]
fn bad_merges_name_the_problem_and_write_nothing() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    for i in 0..4 {
        render(
            dir,
            &[
                "--shard",
                &format!("{i}/4"),
                "--state",
                &format!("s{i}.plstate"),
            ],
        );
    }
    fails(
        &["merge", "s0.plstate", "s2.plstate", "-o", "out.exr"],
        dir,
        "passes 16..32, 48..64 of 64 are missing",
    );
    fails(
        &["merge", "s0.plstate", "s0.plstate", "-o", "out.exr"],
        dir,
        "overlap",
    );
    render(
        dir,
        &["--shard", "1/4", "--state", "seed.plstate", "--seed", "9"],
    );
    fails(
        &["merge", "s0.plstate", "seed.plstate", "-o", "out.exr"],
        dir,
        "seed is 9",
    );
    render(
        dir,
        &[
            "--shard",
            "1/4",
            "--state",
            "mis.plstate",
            "--integrator",
            "explicit",
        ],
    );
    fails(
        &["merge", "s0.plstate", "mis.plstate", "-o", "out.exr"],
        dir,
        "integrator is explicit",
    );
    render(
        dir,
        &[
            "--shard",
            "1/4",
            "--state",
            "obvhs.plstate",
            "--backend",
            "obvhs",
        ],
    );
    fails(
        &["merge", "s0.plstate", "obvhs.plstate", "-o", "out.exr"],
        dir,
        "backend is obvhs",
    );
    let s3 = bytes(dir.join("s3.plstate"));
    std::fs::write(dir.join("cut.plstate"), &s3[..s3.len() / 2]).unwrap();
    fails(
        &[
            "merge",
            "s0.plstate",
            "s1.plstate",
            "s2.plstate",
            "cut.plstate",
            "-o",
            "out.exr",
        ],
        dir,
        "cut.plstate: ",
    );
    let mut flipped = s3.clone();
    let n = flipped.len();
    // The lowest byte of the last pixel's last sum (before the 32-byte trailer): a small
    // change that only the checksum catches (a high byte gives a sum its passes cannot
    // reach, refused before the checksum is known).
    flipped[n - 48] ^= 4;
    std::fs::write(dir.join("flip.plstate"), &flipped).unwrap();
    fails(
        &[
            "merge",
            "s0.plstate",
            "s1.plstate",
            "s2.plstate",
            "flip.plstate",
            "-o",
            "out.exr",
        ],
        dir,
        "flip.plstate: damaged data: checksum mismatch",
    );
    std::fs::write(dir.join("img.plstate"), b"not a state").unwrap();
    fails(
        &["merge", "img.plstate", "-o", "out.exr"],
        dir,
        "img.plstate: not a pathlight render state",
    );
    // --partial writes what there is and says what is missing; --force merges backends.
    let err = ok(
        &[
            "merge",
            "s0.plstate",
            "s2.plstate",
            "-o",
            "part.exr",
            "--partial",
        ],
        dir,
    );
    assert!(
        err.contains("partial: passes 16..32, 48..64 of 64 are missing"),
        "{err}"
    );
    ok(
        &[
            "merge",
            "-q",
            "s0.plstate",
            "obvhs.plstate",
            "-o",
            "forced.exr",
            "--force",
            "--partial",
        ],
        dir,
    );
    // Re-running a shard completes the image.
    ok(
        &[
            "merge",
            "-q",
            "s0.plstate",
            "s1.plstate",
            "s2.plstate",
            "s3.plstate",
            "-o",
            "all.exr",
        ],
        dir,
    );
}

#[test]
fn state_flags_are_checked_before_rendering() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    fails(&["render", "--passes", "0..4"], dir, "--state");
    fails(
        &["render", "--passes", "4..4", "--state", "a"],
        dir,
        "not a pass range",
    );
    fails(
        &["render", "--passes", "0..70", "--spp", "64", "--state", "a"],
        dir,
        "goes past the render's 64 passes",
    );
    fails(
        &["render", "--shard", "4/4", "--state", "a"],
        dir,
        "not a shard",
    );
    fails(
        &["render", "--spp", "3", "--shard", "0/4", "--state", "a"],
        dir,
        "every shard needs at least one pass",
    );
    fails(
        &["render", "--state-every", "1"],
        dir,
        "--state-every needs --state",
    );
    fails(&["render", "--resume", "none.plstate"], dir, "none.plstate");
    render(dir, &["--state", "a.plstate"]);
    fails(
        &["render", "--state", "a.plstate"],
        dir,
        "a.plstate: already exists",
    );
    fails(
        &["render", "--resume", "a.plstate", "--seed", "3"],
        dir,
        "--seed 3 differs from the resumed state's 0",
    );
    fails(
        &["render", "--resume", "a.plstate", "--spp", "10"],
        dir,
        "already holds 64 passes",
    );
    render(dir, &["--shard", "0/4", "--state", "s.plstate"]);
    fails(
        &["render", "--resume", "s.plstate", "--spp", "100"],
        dir,
        "--spp changes the length of whole renders only",
    );
}

/// Waits (bounded) until `path` exists, i.e. the render has written its first state.
fn wait_for(path: &Path, child: &mut Child) {
    let t0 = Instant::now();
    while !path.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the render ended before writing its state"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no state after 60 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn start(dir: &Path, state: &str) -> Child {
    pathlight()
        .args([
            "render", "-q", "--width", "48", "--height", "36", "--spp", "400",
        ])
        .args([
            "--state",
            state,
            "--state-every",
            "0.05",
            "-o",
            "stopped.exr",
        ])
        .current_dir(dir)
        .stdin(Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn a_stopped_render_resumes_to_the_same_bytes() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    ok(
        &[
            "render",
            "-q",
            "--width",
            "48",
            "--height",
            "36",
            "--spp",
            "400",
            "-o",
            "whole.exr",
        ],
        dir,
    );
    let whole = bytes(dir.join("whole.exr"));
    for signal in ["-INT", "-KILL"] {
        let state = format!("r{signal}.plstate");
        let mut child = start(dir, &state);
        wait_for(&dir.join(&state), &mut child);
        assert!(
            Command::new("kill")
                .args([signal, &child.id().to_string()])
                .status()
                .unwrap()
                .success()
        );
        let status = child.wait().unwrap();
        let held = pathlight::film::StateReader::open(&dir.join(&state))
            .unwrap()
            .header()
            .passes
            .clone();
        assert!(
            held.len() == 1 && held[0][0] == 0 && held[0][1] < 400,
            "{signal}: {held:?}, {status}"
        );
        ok(
            &["render", "-q", "--resume", &state, "-o", "resumed.exr"],
            dir,
        );
        assert!(
            bytes(dir.join("resumed.exr")) == whole,
            "{signal}: resumed image differs"
        );
    }
    // A finished 64-pass render goes on to 400 passes, in two steps.
    ok(
        &[
            "render",
            "-q",
            "--width",
            "48",
            "--height",
            "36",
            "--spp",
            "64",
            "--state",
            "g.plstate",
        ],
        dir,
    );
    ok(
        &["render", "-q", "--resume", "g.plstate", "--spp", "100"],
        dir,
    );
    ok(
        &[
            "render",
            "-q",
            "--resume",
            "g.plstate",
            "--spp",
            "400",
            "-o",
            "grown.exr",
        ],
        dir,
    );
    assert!(
        bytes(dir.join("grown.exr")) == whole,
        "64 + 36 + 300 passes differ"
    );
}

#[test]
fn dropped_samples_are_loud_even_when_quiet() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    // A light so bright that what it lights is above the film's largest sample (2^55).
    std::fs::write(
        dir.join("bright.scn"),
        "screen 8 8\ncamera 0 0 1.5 0.01\nbrdf 0.5 0.5 0.5 0 0 0 1\nbox -400 -400 -1 800 800 1\nlight 1e19 1e19 1e19\nsphere 0 0 4 1\n",
    )
    .unwrap();
    let err = ok(
        &["render", "bright.scn", "-q", "--spp", "2", "-o", "b.exr"],
        dir,
    );
    assert!(
        err.starts_with("warning: ") && err.contains("were dropped") && err.contains("in pass 0"),
        "{err}"
    );
    std::fs::remove_file(dir.join("b.exr")).unwrap();
    let out = run(
        &[
            "render",
            "bright.scn",
            "-q",
            "--spp",
            "2",
            "-o",
            "b.exr",
            "--strict",
        ],
        dir,
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("(--strict)"));
    assert!(
        dir.join("b.exr").exists(),
        "--strict still writes the image"
    );
    // The analytic scene at its own brightness drops nothing and says nothing.
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/analytic.scn");
    let err = ok(
        &[
            "render",
            scene.to_str().unwrap(),
            "-q",
            "--spp",
            "2",
            "-o",
            "a.exr",
            "--strict",
        ],
        dir,
    );
    assert!(err.is_empty(), "{err}");
}

/// Embree's kernels of different widths may round differently: a pinned instruction set
/// repeats its bits, two sets agree within noise, and merge refuses to mix them.
#[test]
fn pinned_instruction_sets_repeat_and_agree_within_noise() {
    use pathlight::accel::embree::Isa;
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let wide = Isa::ALL
        .into_iter()
        .rev()
        .find(|i| i.supported() && *i != Isa::Sse2)
        .expect("a CPU with more than SSE2");
    let wide = wide.name();
    for (name, isa) in [("a", "sse2"), ("b", "sse2"), ("c", wide)] {
        render(
            dir,
            &[
                // The comparison below takes its σ from the error groups.
                "--error-estimate",
                "--isa",
                isa,
                "--state",
                &format!("{name}.plstate"),
                "-o",
                &format!("{name}.exr"),
            ],
        );
    }
    assert!(
        bytes(dir.join("a.exr")) == bytes(dir.join("b.exr")),
        "sse2 twice"
    );
    let film = |n: &str| {
        pathlight::film::StateReader::open(&dir.join(format!("{n}.plstate")))
            .unwrap()
            .into_film()
            .unwrap()
    };
    let (a, c) = (film("a"), film("c"));
    // Every 8×8 block's mean luminance within 4σ, σ² = the sum of the two blocks'
    // variances of the mean (the film's estimate from its 4 error groups, per pixel; it
    // fails on a difference of a few percent in a block).
    let lum = |p: &[f32; 3]| {
        0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2])
    };
    let (ia, ic) = (a.mean(), c.mean());
    let (va, vc) = (
        a.luminance_variance_of_mean(),
        c.luminance_variance_of_mean(),
    );
    let w = ia.width;
    let mut worst = 0.0f64;
    for by in (0..ia.height).step_by(8) {
        for bx in (0..w).step_by(8) {
            let (mut ma, mut mc, mut var, mut n) = (0.0, 0.0, 0.0, 0.0);
            for y in by..(by + 8).min(ia.height) {
                for x in bx..(bx + 8).min(w) {
                    let i = y * w + x;
                    ma += lum(&ia.data[i]);
                    mc += lum(&ic.data[i]);
                    var += va[i] + vc[i];
                    n += 1.0;
                }
            }
            let z = ((ma - mc) / n).abs() / (var.sqrt() / n).max(1e-12);
            worst = worst.max(z);
        }
    }
    assert!(
        worst < 4.0,
        "sse2 vs {wide}: a block differs by {worst:.1}σ"
    );
    fails(
        &[
            "merge",
            "a.plstate",
            "c.plstate",
            "-o",
            "x.exr",
            "--partial",
        ],
        dir,
        &format!("isa is {wide}"),
    );
}

#[test]
fn max_depth_is_kept_by_resume_and_merge() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    fails(&["render", "--max-depth", "x"], dir, "--max-depth");
    fails(&["render", "--max-depth=-1"], dir, "--max-depth");
    // A limited render's state resumes with its limit, and refuses another.
    let mut args = vec!["render", "-q", "--width", "40", "--height", "30"];
    args.extend(["--spp", "8", "--max-depth", "2", "--state", "d.plstate"]);
    ok(&args, dir);
    fails(
        &["render", "--resume", "d.plstate", "--max-depth", "3"],
        dir,
        "--max-depth 3 differs from the resumed state's 2",
    );
    ok(
        &[
            "render",
            "-q",
            "--resume",
            "d.plstate",
            "--spp",
            "16",
            "-o",
            "d.exr",
        ],
        dir,
    );
    // An unlimited one refuses a limit.
    render(dir, &["--state", "u.plstate"]);
    fails(
        &["render", "--resume", "u.plstate", "--max-depth", "2"],
        dir,
        "--max-depth 2 differs from the resumed state's unlimited",
    );
    // Shards rendered with different limits are not one render.
    render(
        dir,
        &[
            "--shard",
            "0/2",
            "--max-depth",
            "2",
            "--state",
            "s0.plstate",
        ],
    );
    render(dir, &["--shard", "1/2", "--state", "s1.plstate"]);
    fails(
        &["merge", "s0.plstate", "s1.plstate", "-o", "m.exr"],
        dir,
        "max_depth is (none), but s0.plstate has 2",
    );
    assert!(!dir.join("m.exr").exists());
}
