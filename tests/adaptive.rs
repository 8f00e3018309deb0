//! Adaptive sampling (`render --adaptive T`, issue 25): stopped pixels cost nothing, a
//! threshold that stops nothing is the uniform render, the analytic scenes stay unbiased,
//! the passes go to the noisy region, and at equal cost the image is closer to a reference
//! than uniform passes; rounds of shards merge, and renders resume, to the one-process
//! bytes.

mod common;

use common::{bytes, ok};
use pathlight::accel::{self, BackendKind};
use pathlight::film::{AdaptiveRule, ErrorGroups, Film, Image};
use pathlight::integrator::Strategy;
use pathlight::render::{self, Control, PassReport, RenderOutput, RenderSettings};
use pathlight::scene::{Scene, analytic_scene, closed_sphere_scene, load_scene};

fn render_with(scene: &Scene, settings: &RenderSettings) -> RenderOutput {
    let accel = accel::build(BackendKind::Obvhs, scene).unwrap();
    render::render(
        scene,
        accel.as_ref(),
        settings,
        &mut |_: &Film, _: &PassReport| Control::Continue,
    )
}

/// MIS in four error groups, `passes` at most, adaptive with `rule` if given.
fn settings(passes: u32, seed: u64, rule: Option<AdaptiveRule>) -> RenderSettings {
    let mut s = RenderSettings::new(Strategy::Mis, Some(passes), seed);
    s.error_groups = ErrorGroups::Four;
    s.adaptive = rule;
    s
}

fn doorway(w: u32, h: u32) -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/doorway.scn");
    let mut scene = load_scene(std::path::Path::new(path)).unwrap().scene;
    (scene.width, scene.height) = (w, h);
    scene
}

fn bits(img: &Image) -> Vec<u32> {
    img.data.iter().flatten().map(|c| c.to_bits()).collect()
}

#[test]
fn a_threshold_that_stops_nothing_gives_the_uniform_bits() {
    let scene = doorway(24, 18);
    let uniform = render_with(&scene, &settings(64, 1, None));
    let never = render_with(
        &scene,
        &settings(64, 1, Some(AdaptiveRule::new(1e-12, Some(16)))),
    );
    assert!(!never.film.has_stops());
    assert_eq!(never.rounds.len(), 3, "decisions at 16, 32, 48");
    assert_eq!(never.film.sums(), uniform.film.sums());
    assert_eq!(bits(&never.film.mean()), bits(&uniform.film.mean()));
    assert_eq!(never.rays.total(), uniform.rays.total());
}

#[test]
fn stopped_pixels_trace_no_rays() {
    // A render whose pixels stop at different rounds: every camera ray is one pixel-pass
    // of the film, so a stopped pixel traced none; fewer rays than uniform passes.
    let scene = doorway(32, 24);
    let rule = AdaptiveRule::new(0.2, Some(16));
    let out = render_with(&scene, &settings(256, 0, Some(rule)));
    let film = &out.film;
    let pixels = 32 * 24;
    let spent = film.pixel_passes_total();
    assert_eq!(out.rays.primary, spent, "a camera ray per pixel-pass");
    assert!(film.has_stops() && film.active_count() < pixels as usize);
    let uniform = u64::from(film.passes()) * pixels;
    assert!(
        spent * 10 < uniform * 9,
        "{spent} of {uniform} pixel-passes: most pixels stopped before the end"
    );
    // Every round's stops are recorded, and the counts fall.
    assert!(out.rounds.windows(2).all(|w| w[0].1 >= w[1].1));
    let uniform_rays = render_with(&scene, &settings(film.passes(), 0, None)).rays;
    assert!(out.rays.total() < uniform_rays.total());
}

#[test]
fn the_noisy_region_gets_the_passes() {
    // The doorway: what is seen through the door (the light, the ground it lights) and
    // the floor it lights through the door are bright and lit directly, so quiet; the rest
    // of the room is lit after a bounce, dimmer and noisy. Directly lit pixels are told
    // apart by their converged luminance (above 1, where the room is below 0.5).
    let scene = doorway(48, 36);
    let rule = AdaptiveRule::new(0.15, Some(32));
    let out = render_with(&scene, &settings(512, 0, Some(rule)));
    let mean = out.film.mean();
    let counts = out.film.samples_image();
    let lum = |p: [f32; 3]| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
    let (mut bright, mut dim) = ((0.0, 0), (0.0, 0));
    for (p, n) in mean.data.iter().zip(&counts.data) {
        let slot = if lum(*p) > 1.0 { &mut bright } else { &mut dim };
        slot.0 += f64::from(n[0]);
        slot.1 += 1;
    }
    let (b, d) = (bright.0 / bright.1 as f64, dim.0 / dim.1 as f64);
    println!(
        "bright {} pixels: {b:.0} passes; dim {} pixels: {d:.0} passes",
        bright.1, dim.1
    );
    assert!(bright.1 >= 20 && dim.1 >= 500, "both regions are there");
    // The rule gives a pixel passes in proportion to its per-pass error (not its
    // square): measured 193 against 91 passes (2.1×).
    assert!(
        d > 1.5 * b,
        "the noisy room gets {d:.0} passes, the door {b:.0}"
    );
}

/// `sqrt(mean((a − r)² / (r² + 0.01)))` over pixels and channels.
fn relative_error(a: &Image, r: &Image) -> f64 {
    let mut sum = 0.0;
    for (p, q) in a.data.iter().zip(&r.data) {
        for c in 0..3 {
            let (x, y) = (f64::from(p[c]), f64::from(q[c]));
            sum += (x - y).powi(2) / (y * y + 0.01);
        }
    }
    (sum / (3 * a.data.len()) as f64).sqrt()
}

/// A lit sphere on a small floor on black (most of the image is background, which has
/// no noise), at `w`×`h`.
fn lit_object(w: u32, h: u32) -> Scene {
    let text = "screen 64 48\ncamera 0 -7 0.5 0.5 x 90\n\
                brdf 0.8 0.8 0.8 0 0 0 0\nsphere 0 0 0 1\n\
                brdf 0.6 0.6 0.6 0 0 0 0\nbox -2.5 -2.5 -1.1 5 5 0.1\n\
                light 60 60 60\nsphere 0 0.5 5 0.5\n";
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("object.scn");
    std::fs::write(&path, text).unwrap();
    let mut scene = load_scene(&path).unwrap().scene;
    (scene.width, scene.height) = (w, h);
    scene
}

/// Relative errors against a 2048-pass reference of adaptive renders (threshold `t`,
/// --spp 1024) and of uniform ones at the same cost: the adaptive render's pixel-passes
/// (its camera rays, as counted above), rounded up to whole passes. Summed over two
/// seeds, so one lucky image does not decide.
fn equal_cost(scene: &Scene, t: f64) -> (f64, f64) {
    equal_cost_with(scene, AdaptiveRule::new(t, None))
}

/// [`equal_cost`] with any rule.
fn equal_cost_with(scene: &Scene, rule: AdaptiveRule) -> (f64, f64) {
    let reference = render_with(scene, &settings(2048, 99, None)).film.mean();
    let pixels = u64::from(scene.width * scene.height);
    let (mut adaptive, mut uniform) = (0.0, 0.0);
    for seed in 0..2 {
        let a = render_with(scene, &settings(1024, seed, Some(rule)));
        let spent = a.film.pixel_passes_total();
        let passes = spent.div_ceil(pixels) as u32;
        let u = render_with(scene, &settings(passes, seed, None));
        let (ea, eu) = (
            relative_error(&a.film.mean(), &reference),
            relative_error(&u.film.mean(), &reference),
        );
        println!(
            "seed {seed}: adaptive {ea:.4} ({spent} pixel-passes), uniform {eu:.4} ({passes} passes)"
        );
        adaptive += ea;
        uniform += eu;
    }
    (adaptive, uniform)
}

#[test]
fn adaptive_beats_uniform_passes_at_equal_cost_where_the_noise_is_uneven() {
    // A lit object on black: the background stops at the minimum, its passes go to the
    // object. A rule that never stops is the uniform render and fails the 0.85.
    let (a, u) = equal_cost(&lit_object(48, 36), 0.01);
    assert!(
        a < 0.85 * u,
        "lit object: adaptive {a:.4} against uniform {u:.4}"
    );
}

#[test]
fn adaptive_is_no_worse_than_uniform_passes_where_the_noise_is_even() {
    // The doorway: every pixel of the room is lit after a bounce, and the noise is spread
    // evenly enough that no allocation of passes gains much (docs/adaptive.md); an
    // equal-error rule is then at best as good as uniform passes. Within 10 %.
    let (a, u) = equal_cost(&doorway(40, 30), 0.1);
    assert!(
        a < 1.1 * u,
        "doorway: adaptive {a:.4} against uniform {u:.4}"
    );
}

/// The image mean (green; every pixel of these scenes has nearly the same expectation)
/// and the pixel-passes per pixel, of `settings`.
fn image_mean(scene: &Scene, settings: &RenderSettings) -> (f64, f64) {
    let out = render_with(scene, settings);
    let img = out.film.mean();
    let n = img.data.len() as f64;
    let g = img.data.iter().map(|p| f64::from(p[1])).sum::<f64>() / n;
    (g, out.film.pixel_passes_total() as f64 / n)
}

/// Mean and σ of the mean of `xs`.
fn mean_sigma(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

#[test]
fn the_analytic_scenes_stay_unbiased_under_adaptive_sampling() {
    // 16×16 images, 32 seeds, thresholds that stop pixels over several rounds. The bias
    // of the stopping rule is the mean over seeds of (adaptive − uniform 256 passes) of
    // the same seed's image mean, σ from the spread of the 32 differences; it must be
    // within 3σ of 0. The closed sphere's every pixel has the closed form, so its
    // adaptive mean is checked against that too (the analytic scene's off-centre pixels
    // are darker than its closed form by up to 1.5e-4 relative, the pixel footprint).
    let mut analytic = analytic_scene(16.0, 1.0, 4.0, 0.5);
    let (mut closed, closed_expected) = closed_sphere_scene(2.0, 1.0, 4.0, 0.8);
    for s in [&mut analytic, &mut closed] {
        (s.width, s.height) = (16, 16);
    }
    for (name, scene, expected, threshold) in [
        ("analytic", &analytic, None, 0.003),
        ("closed sphere", &closed, Some(closed_expected), 0.05),
    ] {
        let rule = AdaptiveRule::new(threshold, Some(16));
        let (mut diffs, mut means, mut spent) = (Vec::new(), Vec::new(), 0.0);
        for seed in 0..32 {
            let (a, n) = image_mean(scene, &settings(256, seed, Some(rule)));
            let (u, _) = image_mean(scene, &settings(256, seed, None));
            diffs.push(a - u);
            means.push(a);
            spent += n / 32.0;
        }
        let (bias, sigma) = mean_sigma(&diffs);
        let (m, sm) = mean_sigma(&means);
        println!(
            "{name}: adaptive {m:.6} ± {sm:.6}; bias against uniform {bias:.2e} ± {sigma:.2e} (z = {:.2}); {spent:.1} passes per pixel of 256",
            bias / sigma
        );
        assert!(
            spent < 200.0 && spent > 20.0,
            "{name}: pixels stopped, over more than one round ({spent:.1} passes of 256, from 16)"
        );
        assert!(sigma < 0.01 * m, "{name}: σ {sigma} is not a sharp test");
        assert!(
            bias.abs() < 3.0 * sigma,
            "{name}: the stopping rule's bias {bias} is {:.1}σ",
            bias / sigma
        );
        if let Some(e) = expected {
            let z = (m - e) / sm;
            assert!(z.abs() < 3.0, "{name}: {m} ± {sm} is {z:.1}σ from {e}");
        }
    }
}

#[test]
fn rounds_of_shards_merge_and_resume_to_the_one_process_bytes() {
    // The bundled scene at 48×36, --adaptive 0.1: Cycles' minimum 16/0.1^0.3 → 32, so
    // rounds 0..32 and 32..48 of --spp 48. Two rounds of three shards each, merged
    // round by round; a render stopped after the first round and resumed; one and two
    // threads: the same bytes (image and samples layer).
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let common = [
        "--width",
        "48",
        "--height",
        "36",
        "--adaptive",
        "0.1",
        "--aov",
        "samples",
        "-q",
    ];
    let with = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = vec!["render".into()];
        v.extend(common.iter().map(|s| s.to_string()));
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let run = |args: Vec<String>| {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        ok(&a, d)
    };
    run(with(&[
        "--spp",
        "48",
        "--threads",
        "1",
        "-o",
        "one.exr",
        "--stats",
        "one.json",
    ]));
    run(with(&["--spp", "48", "--threads", "2", "-o", "two.exr"]));
    assert!(
        bytes(d.join("one.exr")) == bytes(d.join("two.exr")),
        "thread counts"
    );
    let stats: serde_json::Value = serde_json::from_slice(&bytes(d.join("one.json"))).unwrap();
    let active = stats["adaptive"]["active_pixels"].as_u64().unwrap();
    assert!(active < 48 * 36, "some pixels stopped ({active} active)");
    for i in 0..3 {
        let shard = format!("{i}/3");
        let state = format!("r0-{i}.plstate");
        run(with(&["--spp", "48", "--shard", &shard, "--state", &state]));
    }
    ok(
        &[
            "merge",
            "r0-0.plstate",
            "r0-1.plstate",
            "r0-2.plstate",
            "--state",
            "m0.plstate",
            "-q",
        ],
        d,
    );
    for i in 0..3 {
        let shard = format!("{i}/3");
        let state = format!("r1-{i}.plstate");
        ok(
            &[
                "render",
                "--resume",
                "m0.plstate",
                "--adaptive",
                "0.1",
                "--shard",
                &shard,
                "--state",
                &state,
                "-q",
            ],
            d,
        );
    }
    ok(
        &[
            "merge",
            "m0.plstate",
            "r1-0.plstate",
            "r1-1.plstate",
            "r1-2.plstate",
            "-o",
            "merged.exr",
            "--state",
            "m1.plstate",
            "-q",
        ],
        d,
    );
    assert!(
        bytes(d.join("merged.exr")) == bytes(d.join("one.exr")),
        "2 rounds × 3 shards"
    );
    // A round past the end renders and writes nothing, successfully.
    let said = ok(
        &[
            "render",
            "--resume",
            "m1.plstate",
            "--adaptive",
            "0.1",
            "--shard",
            "0/3",
            "--state",
            "r2-0.plstate",
        ],
        d,
    );
    assert!(said.contains("the adaptive render is complete"), "{said}");
    assert!(!d.join("r2-0.plstate").exists());
    // Stopped after the first round (and mid-round), resumed to the end.
    run(with(&[
        "--spp",
        "32",
        "--state",
        "half.plstate",
        "-o",
        "half.exr",
    ]));
    ok(
        &["render", "--resume", "half.plstate", "--spp", "40", "-q"],
        d,
    );
    ok(
        &[
            "render",
            "--resume",
            "half.plstate",
            "--spp",
            "48",
            "-o",
            "resumed.exr",
            "-q",
        ],
        d,
    );
    assert!(
        bytes(d.join("resumed.exr")) == bytes(d.join("one.exr")),
        "resumed"
    );
    // The samples layer beside it as a heat map.
    assert!(d.join("one.samples.png").exists());
}

/// The figures of docs/adaptive.md: `cargo test --release --test adaptive closing_note --
/// --ignored --nocapture` (about 6 minutes on 2 cores; the images go to
/// `target/tmp/adaptive-figures/`). Per scene, against a 4096-pass reference (32768 for
/// the caustic scene; four groups, seed 99, its variance layer ranking the pixels by
/// noise, its own estimated relative error printed): an adaptive
/// render to its end (or 15 s), then uniform passes (the default, one group) for the
/// same wall time; the relative error, the RMSE and the share of the pixel-passes spent
/// in the 10 % noisiest pixels; and the render time until the relative error is 2 % and
/// 1 %.
#[test]
#[ignore]
fn closing_note_numbers() {
    use std::time::{Duration, Instant};
    let mut bundled = pathlight::scene::bundled_test_scene().scene;
    (bundled.width, bundled.height) = (100, 75);
    let mut glossy = {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/glossy.scn");
        load_scene(std::path::Path::new(path)).unwrap().scene
    };
    (glossy.width, glossy.height) = (100, 75);
    let mut caustic = {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/caustic.scn");
        load_scene(std::path::Path::new(path)).unwrap().scene
    };
    (caustic.width, caustic.height) = (64, 48);
    // (name, scene, threshold, budget in seconds, reference passes): the caustic's
    // reference is longer, its fireflies being what the comparison is about.
    for (name, scene, t, budget, reference_passes) in [
        ("bundled", bundled, 0.015, 15.0, 4096),
        ("doorway", doorway(80, 60), 0.05, 15.0, 4096),
        ("glossy", glossy, 0.02, 15.0, 4096),
        ("caustic", caustic, 0.03, 15.0, 32768),
    ] {
        let accel = accel::build(BackendKind::Embree, &scene).unwrap();
        let mut reference = settings(reference_passes, 99, None);
        reference.error_groups = ErrorGroups::Four;
        let ref_film = render::render(
            &scene,
            accel.as_ref(),
            &reference,
            &mut |_: &Film, _: &PassReport| Control::Continue,
        )
        .film;
        let r = ref_film.mean();
        let var = ref_film.variance_image();
        let mut noise: Vec<(f64, usize)> = r
            .data
            .iter()
            .zip(&var.data)
            .enumerate()
            .map(|(i, (m, v))| {
                let s: f64 = (0..3)
                    .map(|c| f64::from(v[c]) / (f64::from(m[c]).powi(2) + 0.01))
                    .sum();
                (s, i)
            })
            .collect();
        // The reference's own relative error, from its variance layer (each pixel's
        // mean's variance), over the same pixels and channels as `relative_error`.
        let own = noise.iter().map(|x| x.0).sum::<f64>() / (3 * noise.len()) as f64;
        println!(
            "{name} reference: {reference_passes} passes, own relative error {:.4}",
            own.sqrt()
        );
        noise.sort_by(|a, b| b.0.total_cmp(&a.0));
        let noisiest: Vec<usize> = noise[..noise.len() / 10].iter().map(|x| x.1).collect();
        let rmse = |a: &Image| {
            let s: f64 = a
                .data
                .iter()
                .zip(&r.data)
                .flat_map(|(p, q)| (0..3).map(move |c| (f64::from(p[c]) - f64::from(q[c])).powi(2)))
                .sum();
            (s / (3 * a.data.len()) as f64).sqrt()
        };
        // The adaptive render first, to its end or the budget; then uniform passes for
        // as long as it took.
        let mut budget = budget;
        for (label, rule) in [
            ("adaptive", Some(AdaptiveRule::new(t, None))),
            ("uniform", None),
        ] {
            let mut s = settings(1 << 20, 0, rule);
            if rule.is_none() {
                s.error_groups = ErrorGroups::One;
            }
            // The render's own time (the observer's measuring taken out), and the times
            // the relative error first falls to 2 % and 1 %.
            let (mut own, mut spent_observing) = (Duration::ZERO, Duration::ZERO);
            let (mut at2, mut at1) = (None, None);
            let out = render::render(
                &scene,
                accel.as_ref(),
                &s,
                &mut |film: &Film, rep: &PassReport| {
                    let t0 = Instant::now();
                    own = rep.elapsed - spent_observing;
                    let e = relative_error(&film.mean(), &r);
                    if e <= 0.02 && at2.is_none() {
                        at2 = Some(own.as_secs_f64());
                    }
                    if e <= 0.01 && at1.is_none() {
                        at1 = Some(own.as_secs_f64());
                    }
                    spent_observing += t0.elapsed();
                    if own.as_secs_f64() >= budget {
                        Control::Stop
                    } else {
                        Control::Continue
                    }
                },
            );
            if rule.is_some() {
                budget = own.as_secs_f64();
            }
            let img = out.film.mean();
            let figures =
                std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("adaptive-figures");
            std::fs::create_dir_all(&figures).unwrap();
            let samples = pathlight::film::LayerImage {
                layer: pathlight::film::Layer::Samples,
                image: out.film.samples_image(),
            };
            let file = figures.join(format!("{name}-{label}.png"));
            pathlight::film::write_layered(&img, &[samples], &file, &Default::default()).unwrap();
            let total = out.film.pixel_passes_total() as f64;
            let top: f64 = noisiest
                .iter()
                .map(|&i| {
                    // Image order is top row first; the film's is bottom row first.
                    let (w, h) = (img.width, img.height);
                    let (x, row) = (i % w, i / w);
                    out.film.pixel_passes((h - 1 - row) * w + x) as f64
                })
                .sum();
            let show =
                |t: Option<f64>| t.map_or(format!("> {budget:.1} s"), |t| format!("{t:.2} s"));
            println!(
                "{name} {label}{}: {:.2} s, {} passes, relative error {:.4}, RMSE {:.5}, {:.1} % of the pixel-passes in the 10 % noisiest pixels; 2 % at {}, 1 % at {}",
                rule.map_or(String::new(), |a| format!(" {}", a.threshold)),
                own.as_secs_f64(),
                out.film.passes(),
                relative_error(&img, &r),
                rmse(&img),
                100.0 * top / total,
                show(at2),
                show(at1),
            );
        }
    }
}

#[test]
fn bad_adaptive_input_gets_one_line_and_writes_nothing() {
    use common::fails;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let small = ["--width", "8", "--height", "6", "-q"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut v = vec!["render"];
        v.extend_from_slice(&small);
        v.extend_from_slice(extra);
        v
    };
    let refuse = |extra: &[&'static str], needle: &str| fails(&with(extra), d, needle);
    refuse(
        &["--adaptive", "0"],
        "--adaptive must be a positive relative error",
    );
    refuse(
        &["--adaptive", "nan"],
        "--adaptive must be a positive relative error",
    );
    refuse(&["--adaptive-min", "16"], "--adaptive");
    refuse(
        &[
            "--adaptive",
            "0.1",
            "--passes",
            "0..8",
            "--state",
            "p.plstate",
        ],
        "--passes splits a uniform render",
    );
    ok(
        &with(&["--spp", "8", "--state", "u.plstate", "-o", "u.exr"]),
        d,
    );
    ok(
        &with(&[
            "--spp",
            "48",
            "--adaptive",
            "0.1",
            "--state",
            "a.plstate",
            "-o",
            "a.exr",
        ]),
        d,
    );
    ok(
        &with(&[
            "--spp",
            "48",
            "--adaptive",
            "0.1",
            "--shard",
            "0/2",
            "--state",
            "s0.plstate",
        ]),
        d,
    );
    let resume = |extra: &[&str], needle: &str| {
        let mut a = vec!["render", "-q"];
        a.extend_from_slice(extra);
        fails(&a, d, needle);
    };
    resume(
        &[
            "--resume",
            "u.plstate",
            "--shard",
            "0/2",
            "--state",
            "x.plstate",
        ],
        "--shard with --resume renders a round of an adaptive render",
    );
    resume(
        &[
            "--resume",
            "u.plstate",
            "--adaptive",
            "0.1",
            "--shard",
            "0/2",
            "--state",
            "x.plstate",
        ],
        "was rendered without adaptive sampling",
    );
    resume(
        &["--resume", "a.plstate", "--adaptive", "0.2"],
        "--adaptive 0.2 differs from the resumed state's 0.1",
    );
    resume(
        &[
            "--resume",
            "a.plstate",
            "--adaptive",
            "0.1",
            "--adaptive-min",
            "64",
        ],
        "--adaptive-min 64 differs from the resumed state's 32",
    );
    resume(
        &[
            "--resume",
            "s0.plstate",
            "--adaptive",
            "0.1",
            "--shard",
            "0/2",
            "--state",
            "x.plstate",
        ],
        "needs the merged state of the rounds so far",
    );
    // Parts of different adaptive renders do not merge.
    ok(
        &with(&[
            "--spp",
            "48",
            "--adaptive",
            "0.2",
            "--shard",
            "1/2",
            "--state",
            "t1.plstate",
        ]),
        d,
    );
    fails(
        &["merge", "s0.plstate", "t1.plstate", "-o", "m.exr"],
        d,
        "adaptive is 0.2, but s0.plstate has 0.1",
    );
    // A state of the equal-gain rule pooled over 3×3 (an earlier pathlight's: the same
    // header with its rule's name, trailer rehashed) neither resumes nor merges with one
    // of this rule, each refused in one line naming the file.
    let new = std::fs::read(d.join("a.plstate")).unwrap();
    let (from, to) = (&b"\"equal-gain-7x7\""[..], &b"\"equal-gain\"    "[..]);
    let at = new
        .windows(from.len())
        .position(|w| w == from)
        .expect("the rule's name in the header");
    let mut old = new.clone();
    old[at..at + from.len()].copy_from_slice(to);
    let body = old.len() - 32;
    let trailer = *blake3::hash(&old[..body]).as_bytes();
    old[body..].copy_from_slice(&trailer);
    std::fs::write(d.join("old.plstate"), &old).unwrap();
    resume(
        &["--resume", "old.plstate"],
        "old.plstate: its adaptive passes were decided by the equal-gain rule pooled over 3×3",
    );
    fails(
        &["merge", "a.plstate", "old.plstate", "-o", "m.exr"],
        d,
        "old.plstate: adaptive_rule is equal-gain, but a.plstate has equal-gain-7x7",
    );
    // It still merges alone and writes its outputs.
    ok(&["merge", "old.plstate", "-o", "old.exr", "-q"], d);
}

/// The minimum passes, Cycles' rule against others: `cargo test --release --test adaptive
/// min_passes -- --ignored --nocapture` (docs/adaptive.md).
#[test]
#[ignore]
fn min_passes_rules() {
    for (name, scene, t) in [
        ("lit object 48x36", lit_object(48, 36), 0.01),
        ("doorway 40x30", doorway(40, 30), 0.1),
    ] {
        let cycles = AdaptiveRule::cycles_min(t);
        for min in [16, 32, 64, 128] {
            let (a, u) = equal_cost_with(&scene, AdaptiveRule::new(t, Some(min)));
            let tag = if AdaptiveRule::new(t, Some(cycles)).min_passes == min {
                " (Cycles' rule)"
            } else {
                ""
            };
            println!(
                "{name} T {t} min {min}{tag}: adaptive / uniform at equal cost {:.3}",
                a / u
            );
        }
    }
}
