//! Where adaptive sampling's loss against uniform passes comes from (docs/adaptive.md,
//! "Where the loss comes from"): `cargo test --release --test adaptive_causes --
//! --ignored --nocapture` (about 8 minutes on 2 cores). `ADAPTIVE_CAUSES=caustic,doorway`
//! runs only the scenes named; `ADAPTIVE_CAUSES_SEEDS` and `ADAPTIVE_CAUSES_REFERENCE` set
//! the seeds (default 2) and the reference's passes (4096): the caustic scene's figures in
//! docs/adaptive.md are of 8 and 16384; `ADAPTIVE_CAUSES_ROWS=pool` runs only the rule
//! pooled over 3×3, 5×5 and 7×7 (not the oracles and the other minimums).
//!
//! Per scene, against a 4096-pass reference of four error groups whose own variance is
//! taken out of the error (its variance layer, so the figures are of the renders, not of
//! the reference), at equal cost (pixel-passes, the camera rays): uniform passes of one
//! group against four, the renderer's rule ([`Film::adaptive_stop`]), and oracle rules
//! that know each pixel's variance (the reference's, itself an estimate of 3 degrees of
//! freedom per pixel): stopping each pixel at the same error `T`, and the allocation
//! `n ∝ s` at the renderer's cost.

use pathlight::accel::{self, Accel, BackendKind};
use pathlight::film::{ADAPTIVE_POOL_RADIUS, AdaptiveRule, ErrorGroups, Film, Image};
use pathlight::integrator::Strategy;
use pathlight::render::{self, Control, PassReport, RenderSettings};
use pathlight::scene::{Scene, load_scene};

const REFERENCE_PASSES: u32 = 4096;
const MAX_PASSES: u32 = 1024;
const SEEDS: u64 = 2;

/// A count from the environment (`ADAPTIVE_CAUSES_SEEDS`, `ADAPTIVE_CAUSES_REFERENCE`),
/// or `default`: a heavy-tailed scene (caustics) needs more seeds and a longer reference
/// than the defaults the doc's table was measured with.
fn env_count(name: &str, default: u32) -> u32 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn load(name: &str, w: u32, h: u32) -> Scene {
    let path = format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    let mut scene = load_scene(std::path::Path::new(&path)).unwrap().scene;
    (scene.width, scene.height) = (w, h);
    scene
}

fn settings(groups: ErrorGroups, seed: u64, first: u32, last: u32) -> RenderSettings {
    let mut s = RenderSettings::new(Strategy::Mis, Some(last), seed);
    s.first_pass = first;
    s.error_groups = groups;
    s
}

/// The reference: its mean, and per pixel (top row first) the per-pass relative variance
/// `s² = N · mean_c v_c / (r_c² + 0.01)` (the variance of one pass, taken as N times that
/// of the N-pass mean) and the reference's own relative variance.
struct Reference {
    mean: Image,
    per_pass: Vec<f64>,
    own: f64,
}

fn reference(scene: &Scene, accel: &dyn Accel, passes: u32) -> Reference {
    let s = settings(ErrorGroups::Four, 99, 0, passes);
    let film = render::render(scene, accel, &s, &mut |_: &Film, _: &PassReport| {
        Control::Continue
    })
    .film;
    let (mean, var) = (film.mean(), film.variance_image());
    let rel: Vec<f64> = mean
        .data
        .iter()
        .zip(&var.data)
        .map(|(m, v)| {
            (0..3)
                .map(|c| f64::from(v[c]) / (f64::from(m[c]).powi(2) + 0.01))
                .sum::<f64>()
                / 3.0
        })
        .collect();
    let own = rel.iter().sum::<f64>() / rel.len() as f64;
    let per_pass = rel.iter().map(|r| r * f64::from(passes)).collect();
    Reference {
        mean,
        per_pass,
        own,
    }
}

/// `sqrt(mean((a − r)² / (r² + 0.01)) − the reference's own share)`.
fn relative_error(a: &Image, r: &Reference) -> f64 {
    let mut sum = 0.0;
    for (p, q) in a.data.iter().zip(&r.mean.data) {
        for c in 0..3 {
            let (x, y) = (f64::from(p[c]), f64::from(q[c]));
            sum += (x - y).powi(2) / (y * y + 0.01);
        }
    }
    (sum / (3 * a.data.len()) as f64 - r.own).max(0.0).sqrt()
}

/// The relative error of uniform passes after each pass (index p: p + 1 passes).
fn uniform_curve(
    scene: &Scene,
    accel: &dyn Accel,
    groups: ErrorGroups,
    seed: u64,
    r: &Reference,
) -> Vec<f64> {
    let mut curve = Vec::new();
    render::render(
        scene,
        accel,
        &settings(groups, seed, 0, MAX_PASSES),
        &mut |film: &Film, _: &PassReport| {
            curve.push(relative_error(&film.mean(), r));
            Control::Continue
        },
    );
    curve
}

/// The curve at `passes` (fractional), log-log between whole passes.
fn at(curve: &[f64], passes: f64) -> f64 {
    let lo = (passes.floor() as usize).clamp(1, curve.len());
    let hi = (lo + 1).min(curve.len());
    if hi == lo {
        return curve[lo - 1];
    }
    let t = ((passes / lo as f64).ln() / (hi as f64 / lo as f64).ln()).clamp(0.0, 1.0);
    (curve[lo - 1].ln() * (1.0 - t) + curve[hi - 1].ln() * t).exp()
}

/// Film index of image pixel `k` (top row first).
fn film_index(k: usize, w: usize, h: usize) -> usize {
    (h - 1 - k / w) * w + k % w
}

/// A render in rounds: `min` passes, then `decide` (which stops pixels of the film) every
/// 16 passes, to [`MAX_PASSES`].
fn in_rounds(
    scene: &Scene,
    accel: &dyn Accel,
    seed: u64,
    min: u32,
    decide: &mut dyn FnMut(&mut Film, u32),
) -> Film {
    let (w, h) = (scene.width as usize, scene.height as usize);
    let mut film = Film::with_layout(w, h, false, ErrorGroups::Four);
    let (mut pass, mut next) = (0, min);
    loop {
        let s = settings(ErrorGroups::Four, seed, pass, next);
        film = render::render_into(scene, accel, &s, film, &mut |_: &Film, _: &PassReport| {
            Control::Continue
        })
        .film;
        pass = next;
        if pass >= MAX_PASSES {
            return film;
        }
        decide(&mut film, pass);
        if film.active_count() == 0 {
            return film;
        }
        next = pass + 16;
    }
}

/// The first decision at or after `n` passes, from `min` every 16, within MAX_PASSES.
fn boundary_at(n: f64, min: u32) -> u32 {
    if n <= f64::from(min) {
        return min;
    }
    let k = ((n - f64::from(min)) / 16.0)
        .ceil()
        .min(f64::from(MAX_PASSES));
    (min + 16 * k as u32).min(MAX_PASSES)
}

/// Stops pixels whose oracle target (passes, per image pixel) is reached.
fn stop_at_targets(film: &mut Film, pass: u32, targets: &[u32]) {
    let (w, h) = (film.width(), film.height());
    let stop: Vec<usize> = (0..w * h)
        .filter(|&k| targets[k] <= pass)
        .map(|k| film_index(k, w, h))
        .collect();
    film.stop_pixels(pass, stop);
}

struct Row {
    rule: String,
    /// Per seed: passes per pixel and relative error.
    per_seed: Vec<(f64, f64)>,
}

/// Mean and standard error of the mean.
fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, (var / n).sqrt())
}

/// Per row: the mean passes and error over the seeds, their ratios ÷ the mean uniform
/// error (one group, four) at those passes, and the ratio ÷ uniform four groups of the
/// same seed, seed by seed (mean ± its standard error: how noisy the ratio is).
fn report(name: &str, rows: &[Row], u1: &[Vec<f64>], u4: &[Vec<f64>]) {
    for row in rows {
        let passes: Vec<f64> = row.per_seed.iter().map(|p| p.0).collect();
        let errors: Vec<f64> = row.per_seed.iter().map(|p| p.1).collect();
        let (passes, _) = mean_se(&passes);
        let (error, _) = mean_se(&errors);
        let e1: f64 = u1.iter().map(|c| at(c, passes)).sum::<f64>() / u1.len() as f64;
        let e4: f64 = u4.iter().map(|c| at(c, passes)).sum::<f64>() / u4.len() as f64;
        let paired: Vec<f64> = row
            .per_seed
            .iter()
            .zip(u4)
            .map(|(&(p, e), c)| e / at(c, p))
            .collect();
        let (pm, pse) = mean_se(&paired);
        println!(
            "{name:8} {:34} {:7.1} passes/pixel  error {:.5}  ÷ uniform 1 group {:.3}  ÷ uniform 4 groups {:.3}  (seed by seed {pm:.3} ± {pse:.3})",
            row.rule,
            passes,
            error,
            error / e1,
            error / e4
        );
    }
}

#[test]
#[ignore]
fn where_the_loss_comes_from() {
    let mut bundled = pathlight::scene::bundled_test_scene().scene;
    (bundled.width, bundled.height) = (64, 48);
    // `ADAPTIVE_CAUSES=caustic,doorway` runs only the scenes named.
    let only = std::env::var("ADAPTIVE_CAUSES").ok();
    let seeds = u64::from(env_count("ADAPTIVE_CAUSES_SEEDS", SEEDS as u32));
    let reference_passes = env_count("ADAPTIVE_CAUSES_REFERENCE", REFERENCE_PASSES);
    // `ADAPTIVE_CAUSES_ROWS=pool` runs only the pooling rows (3×3, 5×5, 7×7), not the
    // oracles and the other minimums.
    let pool_only = std::env::var("ADAPTIVE_CAUSES_ROWS").is_ok_and(|v| v == "pool");
    for (name, scene, thresholds) in [
        ("bundled", bundled, [0.02, 0.04]),
        ("doorway", load("doorway.scn", 64, 48), [0.05, 0.1]),
        ("glossy", load("glossy.scn", 64, 48), [0.02, 0.04]),
        ("caustic", load("caustic.scn", 64, 48), [0.05, 0.1]),
        ("window", load("window.scn", 64, 48), [0.05, 0.1]),
    ] {
        if only
            .as_deref()
            .is_some_and(|o| !o.split(',').any(|n| n == name))
        {
            continue;
        }
        let accel = accel::build(BackendKind::Embree, &scene).unwrap();
        let r = reference(&scene, accel.as_ref(), reference_passes);
        let (w, h) = (scene.width as usize, scene.height as usize);
        let pixels = (w * h) as f64;
        let s: Vec<f64> = r.per_pass.iter().map(|v| v.sqrt()).collect();
        let spread = {
            let m = s.iter().sum::<f64>() / pixels;
            let m2 = r.per_pass.iter().sum::<f64>() / pixels;
            m * m / m2
        };
        println!(
            "{name}: (mean s)² / mean s² = {spread:.3} (the best allocation's error ÷ uniform's: {:.3})",
            spread.sqrt()
        );
        // The same bound with each pixel's s² the mean over its (2k+1)² window: the
        // reference's per-pixel s² has 3 degrees of freedom, and where the variance is
        // rare bright paths (caustics) the pixels that happened to catch one spread the
        // raw bound wider than the truth; smoothing narrows it (and blurs true edges, so it
        // errs the other way).
        let smoothed = |k: usize| -> Vec<f64> {
            (0..w * h)
                .map(|i| {
                    let (x, y) = (i % w, i / w);
                    let (mut sum, mut n) = (0.0, 0.0);
                    for yy in y.saturating_sub(k)..(y + k + 1).min(h) {
                        for xx in x.saturating_sub(k)..(x + k + 1).min(w) {
                            sum += r.per_pass[yy * w + xx];
                            n += 1.0;
                        }
                    }
                    sum / n
                })
                .collect()
        };
        // The floor: the share of pixels darker than it in luminance.
        let dark = r
            .mean
            .data
            .iter()
            .filter(|p| {
                let l =
                    0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2]);
                l < pathlight::film::ADAPTIVE_FLOOR
            })
            .count() as f64
            / pixels;
        println!(
            "{name}: {:.1} % of the pixels are darker than the floor ({})",
            100.0 * dark,
            pathlight::film::ADAPTIVE_FLOOR
        );
        let s_smooth: Vec<f64> = smoothed(2).iter().map(|v| v.sqrt()).collect();
        for k in [1, 2] {
            let v = smoothed(k);
            let m = v.iter().map(|v| v.sqrt()).sum::<f64>() / pixels;
            let m2 = v.iter().sum::<f64>() / pixels;
            let mut sorted = v.clone();
            sorted.sort_by(|a, b| b.total_cmp(a));
            let top = sorted[..sorted.len() / 10].iter().sum::<f64>() / (m2 * pixels);
            println!(
                "{name}: s² over {0}×{0} windows: (mean s)² / mean s² = {1:.3} (error ÷ uniform's: {2:.3}); the 10 % noisiest pixels hold {3:.0} % of s²",
                2 * k + 1,
                m * m / m2,
                (m * m / m2).sqrt(),
                100.0 * top
            );
        }
        let u1: Vec<Vec<f64>> = (0..seeds)
            .map(|seed| uniform_curve(&scene, accel.as_ref(), ErrorGroups::One, seed, &r))
            .collect();
        let u4: Vec<Vec<f64>> = (0..seeds)
            .map(|seed| uniform_curve(&scene, accel.as_ref(), ErrorGroups::Four, seed, &r))
            .collect();
        let mut rows = Vec::new();
        for p in [64.0, 256.0, 1024.0] {
            rows.push(Row {
                rule: "uniform, 4 groups".into(),
                per_seed: u4.iter().map(|c| (p, at(c, p))).collect(),
            });
        }
        for &t in &thresholds {
            let rule = AdaptiveRule::new(t, None);
            let min = rule.min_passes;
            let mut run = |label: String, decide: &mut dyn FnMut(&mut Film, u32)| -> f64 {
                let per_seed: Vec<(f64, f64)> = (0..seeds)
                    .map(|seed| {
                        let film = in_rounds(&scene, accel.as_ref(), seed, min, decide);
                        (
                            film.pixel_passes_total() as f64 / pixels,
                            relative_error(&film.mean(), &r),
                        )
                    })
                    .collect();
                let passes = per_seed.iter().map(|p| p.0).sum::<f64>() / seeds as f64;
                rows.push(Row {
                    rule: label,
                    per_seed,
                });
                passes
            };
            let side = 2 * ADAPTIVE_POOL_RADIUS + 1;
            let cost = run(
                format!("the renderer's rule ({side}×{side}), T {t}"),
                &mut |f, p| {
                    f.adaptive_stop(&rule, p);
                },
            );
            for radius in [1, 2, 3] {
                if radius == ADAPTIVE_POOL_RADIUS {
                    continue;
                }
                let side = 2 * radius + 1;
                run(
                    format!("the rule pooled {side}×{side}, T {t}"),
                    &mut |f, p| {
                        f.adaptive_stop_pooled(&rule, p, radius);
                    },
                );
            }
            if pool_only {
                continue;
            }
            // Oracle equal error: each pixel stops once its true error is at most T.
            let equal: Vec<u32> = r
                .per_pass
                .iter()
                .map(|v| boundary_at(v / (t * t), min))
                .collect();
            run(format!("oracle equal error, T {t}"), &mut |f, p| {
                stop_at_targets(f, p, &equal)
            });
            // Oracle n ∝ s at the renderer's rule's cost (the bound, with Sobol's real
            // convergence and the schedule's rounding): each pixel's stopping pass for
            // `n = c·s`, with `c` bisected until the passes spent match the rule's.
            let proportional = |s: &[f64]| -> Vec<u32> {
                let targets =
                    |c: f64| -> Vec<u32> { s.iter().map(|s| boundary_at(c * s, min)).collect() };
                let (mut lo, mut hi): (f64, f64) = (1e-6, 1e9);
                for _ in 0..200 {
                    let c = (lo * hi).sqrt();
                    let spent = targets(c).iter().map(|&n| f64::from(n)).sum::<f64>() / pixels;
                    if spent < cost {
                        lo = c;
                    } else {
                        hi = c;
                    }
                }
                targets(hi)
            };
            let best = proportional(&s);
            run("oracle n ∝ s, at the rule's cost".into(), &mut |f, p| {
                stop_at_targets(f, p, &best)
            });
            // The same with s from the 5×5-smoothed reference variance.
            let best = proportional(&s_smooth);
            run(
                "oracle n ∝ s 5×5, at the rule's cost".into(),
                &mut |f, p| stop_at_targets(f, p, &best),
            );
            // The minimum passes: the same rule from 16 and from 128 (Cycles': `min`).
            for m in [16, 128] {
                let other = AdaptiveRule::new(t, Some(m));
                let label = format!("the rule from {m} passes, T {t}");
                let per_seed: Vec<(f64, f64)> = (0..seeds)
                    .map(|seed| {
                        let film = in_rounds(&scene, accel.as_ref(), seed, m, &mut |f, p| {
                            f.adaptive_stop(&other, p);
                        });
                        (
                            film.pixel_passes_total() as f64 / pixels,
                            relative_error(&film.mean(), &r),
                        )
                    })
                    .collect();
                rows.push(Row {
                    rule: label,
                    per_seed,
                });
            }
        }
        report(name, &rows, &u1, &u4);
    }
}
