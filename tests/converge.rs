//! `pathlight converge` end to end, on the bundled test scene at 32×24: the MIS error
//! curve falls as 1/√spp, the plot is a real PNG, and bad inputs are refused.

use pathlight::accel::{self, BackendKind};
use pathlight::cli;
use pathlight::converge::{self, ConvergeArgs, plot::PLOT_SIZE};
use pathlight::film::{self, Film};
use pathlight::integrator::Strategy;
use pathlight::render::{self, Control, PassReport, RenderSettings};
use std::path::{Path, PathBuf};

const W: u32 = 32;
const H: u32 = 24;
/// Passes of the curves.
const N: u32 = 16;
/// Passes of the test's reference: 64 N, so its own noise adds only 1/64 ≈ 1.6 % to the
/// squared error of the MIS curve even at N, and less at fewer passes.
const REF_SPP: u32 = 64 * N;

/// Renders the reference with MIS (a seed unrelated to the study's) and writes it as EXR.
fn write_reference(dir: &Path) -> PathBuf {
    let mut scene = cli::load(None).unwrap().scene;
    scene.width = W;
    scene.height = H;
    let accel = accel::build(BackendKind::Embree, &scene).unwrap();
    let settings = RenderSettings::new(Strategy::Mis, Some(REF_SPP), 0xfeed);
    let mut go_on = |_: &Film, _: &PassReport| Control::Continue;
    let out = render::render(&scene, accel.as_ref(), &settings, &mut go_on);
    let path = dir.join("reference.exr");
    film::write_image(&out.film.mean(), &path).unwrap();
    path
}

fn args(dir: &Path, reference: Option<PathBuf>) -> ConvergeArgs {
    ConvergeArgs {
        scene: None,
        reference,
        reference_spp: Some(REF_SPP),
        save_reference: None,
        integrators: Strategy::ALL.to_vec(),
        max_spp: N,
        width: Some(W),
        height: Some(H),
        output: dir.join("plot.png"),
        backend: BackendKind::Embree,
        seed: 7,
        threads: None,
        quiet: true,
    }
}

#[test]
fn mis_converges_as_one_over_sqrt_spp_and_the_plot_is_a_png() {
    let dir = tempfile::tempdir().unwrap();
    let reference = write_reference(dir.path());
    let a = args(dir.path(), Some(reference));
    let study = converge::execute(&a).unwrap();

    let mis = study.curve(Strategy::Mis).unwrap();
    let spps: Vec<u32> = mis.points.iter().map(|p| p.spp).collect();
    assert_eq!(spps, vec![1, 2, 4, 8, 16]);
    // Unbiased and independent passes: E[RMSE²] = σ²/spp + σ_ref², a log-log slope of
    // −1/2 (the reference term flattens it by well under 0.01 here). The fit's own noise:
    // each RMSE pools 32·24·3 = 2304 heavy-tailed squared errors, a few per cent of
    // relative scatter, giving the slope over one 16× range a σ of a few hundredths.
    // ±0.2 is a wide margin for that, yet a biased image (error levelling off: slope
    // above −0.3) or a miscounted mean (slope far from −0.5) fails.
    let slope = mis.log_log_slope().unwrap();
    assert!(
        (-0.7..=-0.3).contains(&slope),
        "MIS log-log slope {slope:.3} (points {:?})",
        mis.points
    );
    for c in &study.curves {
        let (first, last) = (c.points[0].rmse, c.points.last().unwrap().rmse);
        // 1/√16 = 1/4 ideally; half of that drop is the least a converging curve gives.
        assert!(last < first / 2.0, "{}: {first} → {last}", c.strategy);
    }
    // Implicit is the baseline and reaches its own error at exactly N passes.
    assert_eq!(study.baseline, Strategy::Implicit);
    let own = study
        .equal_quality
        .iter()
        .find(|e| e.strategy == Strategy::Implicit)
        .unwrap();
    assert!((own.reach.spp - f64::from(N)).abs() < 1e-9);
    let r = study.reference_rmse.unwrap();
    assert!(r > 0.0 && r < mis.points.last().unwrap().rmse / 4.0);

    let bytes = std::fs::read(&a.output).unwrap();
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "not a PNG signature"
    );
    let png = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .unwrap()
        .to_rgb8();
    assert_eq!(png.dimensions(), PLOT_SIZE);
    // The MIS line is drawn in its own green.
    let green = png.pixels().filter(|p| p.0 == [44, 160, 44]).count();
    assert!(green > 200, "only {green} pixels of the MIS line");

    let report = converge::format_report(&study);
    assert!(report.contains("mis RMSE"), "{report}");
    // implicit@32 was not measured, so the chapter's first pair is left out.
    assert!(!report.contains("explicit@16 RMSE"), "{report}");
    assert!(
        report.contains("mis reaches implicit@16's error"),
        "{report}"
    );
}

#[test]
fn bad_inputs_are_refused_before_rendering() {
    let dir = tempfile::tempdir().unwrap();
    // A reference of the wrong size.
    let small = dir.path().join("small.exr");
    film::write_image(&film::Image::new(8, 8), &small).unwrap();
    let e = converge::execute(&args(dir.path(), Some(small))).unwrap_err();
    assert!(
        format!("{e:#}").contains("is 8x8 but the render is 32x24"),
        "{e:#}"
    );
    // A reference that does not exist.
    let missing = dir.path().join("missing.exr");
    let e = converge::execute(&args(dir.path(), Some(missing))).unwrap_err();
    assert!(
        format!("{e:#}").contains("cannot read the reference"),
        "{e:#}"
    );
    // A plot that is not a PNG.
    let mut a = args(dir.path(), None);
    a.output = dir.path().join("plot.exr");
    let e = converge::execute(&a).unwrap_err();
    assert!(format!("{e:#}").contains("give a .png file name"), "{e:#}");
    // No strategy.
    let mut a = args(dir.path(), None);
    a.integrators.clear();
    assert!(converge::execute(&a).is_err());
}
