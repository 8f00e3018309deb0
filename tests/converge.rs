//! `pathlight converge` end to end, on the bundled test scene at 32×24: the MIS error
//! curve falls as 1/√spp, every config's efficiency is reported with the reference's
//! noise subtracted, the rendered reference is the average of two halves, the plot is a
//! real PNG, and bad inputs are refused. The chapter's claims about the strategies are in
//! `tests/chapter_claims.rs`.

use clap::Parser;
use pathlight::accel::{self, BackendKind};
use pathlight::cli::{Cli, Command};
use pathlight::converge::analysis::{self, efficiency};
use pathlight::converge::{self, Config, ConvergeArgs, ReferenceSource, plot::PLOT_SIZE};
use pathlight::film::{self, Film, Image};
use pathlight::integrator::{PathLoop, Roulette, Strategy};
use pathlight::render::{self, Control, PassReport, RenderSettings};
use pathlight::sampler::SamplerKind;
use std::path::{Path, PathBuf};

const W: u32 = 32;
const H: u32 = 24;
/// Passes of the curves.
const N: u32 = 16;
/// Passes of each half of the test's reference: 32 N, so the reference (64 N in all) adds
/// only about 1/64 ≈ 1.6 % to the squared error of the independent MIS curve even at N,
/// and less at fewer passes.
const REF_HALF_SPP: u32 = 32 * N;

/// Renders `passes` passes of `settings` on the test scene at W×H.
fn render_mean(settings: &RenderSettings) -> Image {
    let mut scene = pathlight::scene::bundled_test_scene().scene;
    scene.width = W;
    scene.height = H;
    let accel = accel::build(BackendKind::Embree, &scene).unwrap();
    let mut go_on = |_: &Film, _: &PassReport| Control::Continue;
    let out = render::render(&scene, accel.as_ref(), settings, &mut go_on);
    assert_eq!(out.film.dropped(), 0, "dropped samples");
    out.film.mean()
}

/// Renders the reference as two halves with MIS's render defaults (seeds unrelated to the
/// study's), writes their average as EXR and returns it with its estimated own RMSE.
fn write_reference(dir: &Path) -> (PathBuf, f64) {
    let half = |seed| {
        render_mean(&RenderSettings::new(
            Strategy::Mis,
            Some(REF_HALF_SPP),
            seed,
        ))
    };
    let (a, b) = (half(0xfeed), half(0xbeef));
    let path = dir.join("reference.exr");
    film::write_image(&analysis::average(&a, &b), &path).unwrap();
    (path, analysis::reference_rmse_from_halves(&a, &b))
}

fn args(dir: &Path, reference: Option<PathBuf>) -> ConvergeArgs {
    ConvergeArgs {
        scene: None,
        reference,
        reference_rmse: None,
        save_reference: None,
        configs: default_configs(),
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

/// The default `--configs`, as clap parses it.
fn default_configs() -> Vec<Config> {
    converge::DEFAULT_CONFIGS
        .split(',')
        .map(|c| c.parse().unwrap())
        .collect()
}

/// `pathlight converge ARGS…` through the real argument parser.
fn parse(extra: &[&str]) -> Result<ConvergeArgs, clap::Error> {
    let argv = ["pathlight", "converge"].iter().chain(extra);
    match Cli::try_parse_from(argv)?.command {
        Some(Command::Converge(a)) => Ok(a),
        other => panic!("not converge: {other:?}"),
    }
}

#[test]
fn configs_on_the_command_line() {
    // The default list: the chapter's comparison, the previous MIS default, the new one.
    let a = parse(&[]).unwrap();
    let labels: Vec<String> = a.configs.iter().map(Config::to_string).collect();
    assert_eq!(
        labels,
        [
            "implicit/independent/chapter",
            "explicit/independent/chapter",
            "mis/independent/chapter",
            "mis/sobol/throughput"
        ]
    );
    assert_eq!(a.reference_rmse, None);
    // Omitted parts take the render defaults.
    let a = parse(&[
        "--configs",
        "mis,explicit/independent,implicit/sobol/throughput",
    ])
    .unwrap();
    assert_eq!(
        a.configs,
        [
            Config {
                strategy: Strategy::Mis,
                sampler: SamplerKind::Sobol,
                roulette: Roulette::Throughput,
                path_loop: PathLoop::Wavefront,
            },
            Config::CHAPTER_EXPLICIT,
            Config {
                strategy: Strategy::Implicit,
                sampler: SamplerKind::Sobol,
                roulette: Roulette::Throughput,
                path_loop: PathLoop::Wavefront,
            },
        ]
    );
    // A bad entry: one line naming the entry and the accepted values.
    for (list, entry, accepted) in [
        (
            "mis,mis/halton",
            "mis/halton",
            "expected sobol or independent",
        ),
        (
            "bdpt/sobol",
            "bdpt/sobol",
            "expected implicit, explicit or mis",
        ),
        (
            "mis/sobol/often",
            "mis/sobol/often",
            "expected throughput or chapter",
        ),
        (
            "mis/sobol/chapter/x",
            "mis/sobol/chapter/x",
            "expected wavefront or scalar",
        ),
        (
            "mis/sobol/chapter/scalar/x",
            "mis/sobol/chapter/scalar/x",
            "STRATEGY[/SAMPLER[/ROULETTE[/LOOP]]]",
        ),
    ] {
        let e = parse(&["--configs", list]).unwrap_err().to_string();
        let first = e.lines().next().unwrap();
        assert!(
            first.contains(&format!("'{entry}'")) && first.contains(accepted),
            "{list}: {e}"
        );
    }
    // The reference's own RMSE: a number ≥ 0, only with a reference file.
    let a = parse(&["--reference", "r.exr", "--reference-rmse", "0.0031"]).unwrap();
    assert_eq!(a.reference_rmse, Some(0.0031));
    assert!(parse(&["--reference-rmse", "0.0031"]).is_err());
    assert!(parse(&["--reference", "r.exr", "--reference-rmse", "-1"]).is_err());
    assert!(parse(&["--reference", "r.exr", "--reference-rmse", "nan"]).is_err());
    // The options it replaces are gone.
    assert!(parse(&["--integrators", "mis"]).is_err());
    assert!(parse(&["--reference", "r.exr", "--reference-spp", "64"]).is_err());
}

#[test]
fn mis_converges_as_one_over_sqrt_spp_and_the_plot_is_a_png() {
    let dir = tempfile::tempdir().unwrap();
    let (reference, reference_rmse) = write_reference(dir.path());
    let mut a = args(dir.path(), Some(reference));
    a.reference_rmse = Some(reference_rmse);
    // A duplicate (the render default spelled short) is measured once.
    a.configs.push("mis".parse().unwrap());
    let study = converge::execute(&a).unwrap();
    let configs: Vec<Config> = study.curves.iter().map(|c| c.config).collect();
    assert_eq!(configs, default_configs());

    let mis = study
        .curve("mis/independent/chapter".parse().unwrap())
        .unwrap();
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
        assert!(last < first / 2.0, "{}: {first} → {last}", c.config);
    }
    // The chapter's implicit is the baseline when it is measured. (The chapter's claims
    // about the strategies are tested in tests/chapter_claims.rs.)
    assert_eq!(study.baseline, Config::CHAPTER_IMPLICIT);
    assert_eq!(study.reference_rmse, Some(reference_rmse));

    // Efficiency at N: every config, the reference's noise subtracted in quadrature.
    let eff = study.efficiency_at(N);
    assert_eq!(eff.len(), study.curves.len());
    for (e, c) in eff.iter().zip(&study.curves) {
        let p = c.points.last().unwrap();
        assert_eq!(
            (e.config, e.spp, e.rmse, e.seconds),
            (c.config, N, p.rmse, p.seconds)
        );
        let rmse_c = e.rmse_c.unwrap();
        assert!((rmse_c * rmse_c - (p.rmse.powi(2) - reference_rmse.powi(2))).abs() < 1e-12);
        assert!(
            rmse_c < p.rmse && rmse_c > 0.9 * p.rmse,
            "{rmse_c} vs {}",
            p.rmse
        );
        assert!(p.seconds > 0.0);
        assert!((e.efficiency / efficiency(rmse_c, p.seconds) - 1.0).abs() < 1e-12);
        let ratio = e.efficiency / eff[0].efficiency;
        assert!((e.vs_first.unwrap() / ratio - 1.0).abs() < 1e-12);
    }

    let bytes = std::fs::read(&a.output).unwrap();
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "not a PNG signature"
    );
    let png = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .unwrap()
        .to_rgb8();
    assert_eq!(png.dimensions(), PLOT_SIZE);
    // The third line (mis/independent/chapter) is green, the fourth orange.
    for (colour, what) in [([44, 160, 44], "third"), ([255, 127, 14], "fourth")] {
        let n = png.pixels().filter(|p| p.0 == colour).count();
        assert!(n > 200, "only {n} pixels of the {what} line");
    }

    let report = converge::format_report(&study);
    assert!(report.contains("RMSE against the reference:"), "{report}");
    assert!(report.contains("efficiency at N = 16"), "{report}");
    let row = report
        .lines()
        .find(|l| l.trim_start().starts_with("mis/sobol/throughput "))
        .unwrap_or_else(|| panic!("no efficiency row for mis/sobol/throughput:\n{report}"));
    // RMSE, RMSE−ref, seconds, efficiency, × first.
    assert_eq!(row.split_whitespace().count(), 6, "{row}");
    assert!(report.contains("(× first: efficiency / implicit/independent/chapter's)"));
    assert!(report.contains("from --reference-rmse"), "{report}");
    // implicit@32 was not measured, so the chapter's pairs are left out.
    assert!(!report.contains("the chapter's comparisons"), "{report}");
    assert!(
        report.contains("mis/independent/chapter reaches implicit/independent/chapter@16's error"),
        "{report}"
    );
}

#[test]
fn the_rendered_reference_is_the_average_of_two_halves() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = args(dir.path(), None);
    a.max_spp = 4;
    a.configs = vec!["explicit/sobol".parse().unwrap()];
    let saved = dir.path().join("ref.exr");
    a.save_reference = Some(saved.clone());
    let study = converge::execute(&a).unwrap();
    let ReferenceSource::Rendered {
        config,
        spp_per_half,
        seeds,
        rmse,
        saved: Some(written),
        ..
    } = &study.reference
    else {
        panic!("{:?}", study.reference);
    };
    assert_eq!(*config, converge::reference_config());
    assert_eq!(config.to_string(), "mis/sobol/throughput");
    // 2N passes per half, 4N in all as before.
    assert_eq!(*spp_per_half, 2 * a.max_spp);
    assert_eq!(*seeds, converge::reference_seeds(a.seed));
    assert!(seeds[0] != seeds[1] && !seeds.contains(&a.seed));
    assert_eq!(written, &saved);
    // The saved file is the halves' average; the estimate is RMSE(half 1, half 2)/2.
    let half = |seed| render_mean(&config.settings(Some(*spp_per_half), seed));
    let (h1, h2) = (half(seeds[0]), half(seeds[1]));
    assert_eq!(
        film::read_image(&saved).unwrap(),
        analysis::average(&h1, &h2)
    );
    assert_eq!(*rmse, film::rmse(&h1, &h2) / 2.0);
    assert_eq!(study.reference_rmse, Some(*rmse));
    // The baseline is the first config when the chapter's implicit is not measured; with
    // a single config there are no chapter pairs.
    assert_eq!(study.baseline, a.configs[0]);
    let report = converge::format_report(&study);
    assert!(report.contains("RMSE between the halves / 2"), "{report}");
    assert!(
        report.contains(&format!("--reference {}", saved.display())),
        "{report}"
    );
    assert!(report.contains("explicit/sobol/chapter"), "{report}");
}

#[test]
fn without_the_reference_s_noise_nothing_is_subtracted() {
    let dir = tempfile::tempdir().unwrap();
    // Any image of the right size will do: the errors are large but well defined.
    let flat = dir.path().join("flat.exr");
    film::write_image(&Image::new(W as usize, H as usize), &flat).unwrap();
    let mut a = args(dir.path(), Some(flat));
    a.max_spp = 2;
    a.configs = vec![Config::CHAPTER_EXPLICIT, Config::CHAPTER_IMPLICIT];
    let study = converge::execute(&a).unwrap();
    assert_eq!(study.reference_rmse, None);
    assert_eq!(study.baseline, Config::CHAPTER_IMPLICIT);
    for e in study.efficiency_at(2) {
        assert_eq!(e.rmse_c, None);
        assert!((e.efficiency / efficiency(e.rmse, e.seconds) - 1.0).abs() < 1e-12);
    }
    let report = converge::format_report(&study);
    assert!(
        report.contains("nothing is subtracted (give --reference-rmse)"),
        "{report}"
    );
    assert!(
        report.contains("reference noise: unknown, not subtracted"),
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
    // No config.
    let mut a = args(dir.path(), None);
    a.configs.clear();
    assert!(converge::execute(&a).is_err());
    // A negative reference noise (the parser refuses it too).
    let mut a = args(dir.path(), None);
    a.reference_rmse = Some(-0.1);
    assert!(converge::execute(&a).is_err());
}
