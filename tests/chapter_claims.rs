//! The chapter's claims about its strategies, measured with its own sampling and
//! roulette (`--sampler independent --rr chapter`: `Config::CHAPTER_*` and
//! `mis/independent/chapter`) on the bundled test scene at 32×24, against a reference
//! rendered from two halves with `pathlight converge`'s reference configuration.
//!
//! * MIS reaches implicit@1024's error in at most 1/8 of the passes;
//! * explicit at 16 passes is comparable to implicit at 32 (compared by the median over
//!   seeds of an error that a single firefly cannot dominate).

use pathlight::accel::{self, BackendKind};
use pathlight::converge::{self, Config, analysis};
use pathlight::film::{self, Film, Image};
use pathlight::render::{self, Control, PassReport};
use std::sync::OnceLock;

const W: u32 = 32;
const H: u32 = 24;
/// Passes of each half of the reference: its RMSE (≈ 0.003, estimated from the halves)
/// is subtracted in quadrature; it is ~1/6 of MIS@128's error below, ~1/50 of the
/// explicit and implicit errors of the second test.
const REF_HALF_SPP: u32 = 1024;

/// `spp` passes of `config` with `seed` on the test scene at W×H: the pixel means.
fn render_mean(config: Config, spp: u32, seed: u64) -> Image {
    let mut scene = pathlight::scene::bundled_test_scene().scene;
    scene.width = W;
    scene.height = H;
    let accel = accel::build(BackendKind::Embree, &scene).unwrap();
    let mut go_on = |_: &Film, _: &PassReport| Control::Continue;
    let settings = config.settings(Some(spp), seed);
    let out = render::render(&scene, accel.as_ref(), &settings, &mut go_on);
    assert_eq!(out.film.dropped(), 0, "{config}: dropped samples");
    out.film.mean()
}

/// The reference (shared by the tests of this file) and its own estimated RMSE.
fn reference() -> &'static (Image, f64) {
    static REFERENCE: OnceLock<(Image, f64)> = OnceLock::new();
    REFERENCE.get_or_init(|| {
        let config = converge::reference_config();
        let [s1, s2] = converge::reference_seeds(0);
        let (a, b) = (
            render_mean(config, REF_HALF_SPP, s1),
            render_mean(config, REF_HALF_SPP, s2),
        );
        (
            analysis::average(&a, &b),
            analysis::reference_rmse_from_halves(&a, &b),
        )
    })
}

/// RMSE against the reference with the reference's own noise subtracted.
fn rmse_c(img: &Image) -> f64 {
    let (r, r_rmse) = reference();
    analysis::corrected_rmse(film::rmse(img, r), Some(*r_rmse))
}

/// RMSE against the reference after clamping each pixel's channels at ten times the
/// reference's: a firefly then adds at most (9·ref)² to its pixel instead of dominating
/// the image (the table in docs/sampling-and-efficiency.md has explicit@16 at 0.357 against implicit@32's 0.160
/// because of one sample of ~1100).
fn robust_rmse(img: &Image) -> f64 {
    let (r, _) = reference();
    let mut clamped = img.clone();
    for (p, q) in clamped.data.iter_mut().zip(&r.data) {
        for c in 0..3 {
            p[c] = p[c].min(10.0 * q[c]);
        }
    }
    film::rmse(&clamped, r)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn mis_reaches_implicit_at_1024_in_an_eighth_of_the_passes() {
    // Errors decrease with passes, so "reaches it in at most 128 passes" is "its error
    // at 128 is at most implicit's at 1024". Measured at 32×24 (seeds 1–4): MIS@128 /
    // implicit@1024 = 0.58–0.68 (mean 0.64, σ ≈ 0.045 between seeds), i.e. MIS reaches
    // it in about 1/20 of the passes (docs/sampling-and-efficiency.md's 200×150
    // measurement: ~1/21). The
    // claim's boundary, 1, is ~8σ away, so the claim itself is asserted; MIS without its
    // light sampling (implicit's error at 128: a ratio of √8 ≈ 2.8) fails.
    let mis: Config = "mis/independent/chapter".parse().unwrap();
    let implicit = rmse_c(&render_mean(Config::CHAPTER_IMPLICIT, 1024, 1));
    let mis = rmse_c(&render_mean(mis, 1024 / 8, 1));
    assert!(
        mis <= implicit,
        "MIS@128 {mis:.5} does not reach implicit@1024's {implicit:.5}"
    );
}

#[test]
fn explicit_at_16_is_comparable_to_implicit_at_32() {
    // The chapter: "explicit at 16 passes is comparable in quality to implicit at 32",
    // i.e. explicit needs at most half the passes: its robust error at 16 is at most
    // implicit's at 32, up to the noise of the comparison. Measured at 32×24 over seeds
    // 1–9: explicit@16 0.131–0.183 (σ ≈ 0.016 between seeds, median 0.143), implicit@32
    // 0.152–0.173 (σ ≈ 0.0065, median 0.159). The median of n = 7 has
    // σ ≈ 1.2533·σ_seed/√n: 0.0076 and 0.0031, so their difference has σ ≈ 0.0082; the
    // tolerance is 3σ = 0.025 (16 % of implicit@32's error). Explicit as bad as
    // implicit@16 (0.159·√2 = 0.225) fails by 8σ.
    const SEEDS: u64 = 7;
    const TOLERANCE: f64 = 0.025;
    let errors = |config, spp| {
        median(
            (1..=SEEDS)
                .map(|seed| robust_rmse(&render_mean(config, spp, seed)))
                .collect(),
        )
    };
    let explicit = errors(Config::CHAPTER_EXPLICIT, 16);
    let implicit = errors(Config::CHAPTER_IMPLICIT, 32);
    assert!(
        explicit <= implicit + TOLERANCE,
        "median robust RMSE: explicit@16 {explicit:.4}, implicit@32 {implicit:.4}"
    );
}
