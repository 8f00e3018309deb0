//! `pathlight converge`: the chapter's convergence comparison, measured, for render
//! configurations (strategy × sampler × roulette) side by side.
//!
//! Each configuration is rendered once, progressively, to `--max-spp` passes; after 1, 2,
//! 4, … passes the film's mean is compared with a reference image (RMSE over all pixels
//! and channels). From the curves come the **efficiency** of each configuration at N —
//! `1/(RMSE_c² · seconds)`, with the reference's own noise taken out of the RMSE — the
//! **equal-quality ratios** (how many passes and seconds each one needs to reach the error
//! the baseline reaches at N) and the chapter's own comparisons (explicit@16 vs
//! implicit@32, explicit@256 vs implicit@4096). The curves are also drawn as a log-log PNG
//! plot.
//!
//! Without `--reference`, a reference is rendered first: two halves of 2N passes each with
//! the render default for MIS, with two seeds independent of each other and of the curves'
//! (the curves' seed would make that curve's passes the reference's first passes, hiding
//! their error). Their average is the reference, and RMSE(half 1, half 2)/2 estimates its
//! own RMSE ([`analysis::reference_rmse_from_halves`]).

pub mod analysis;
pub mod config;
mod measure;
pub mod plot;
mod report;

use crate::accel::{self, BackendKind};
use crate::film::{self, Format, Image};
use crate::integrator::Strategy;
use analysis::{Curve, Efficiency, EqualQuality};
use anyhow::{Context, Result, bail};
use clap::Args;
pub use config::Config;
use std::path::PathBuf;
use std::time::Instant;

pub use report::format_report;

/// Passes of the rendered reference, both halves together, per pass of the curves
/// (`--max-spp`).
pub const REFERENCE_FACTOR: u32 = 4;

/// Mixed into `--seed` for the rendered reference's two halves, so their streams are
/// independent of each other and of the curves'.
pub const REFERENCE_SEED_SALTS: [u64; 2] = [0x5245_4645_5245_4e43, 0x5245_4648_414c_4632];

/// `--configs` when not given: the chapter's comparison, the previous MIS default and the
/// current render default.
pub const DEFAULT_CONFIGS: &str = "implicit/independent/chapter,explicit/independent/chapter,mis/independent/chapter,mis/sobol/throughput";

/// Options of `pathlight converge`.
#[derive(Args, Debug, Clone)]
pub struct ConvergeArgs {
    /// The `.scn` file; the bundled test scene when omitted.
    pub scene: Option<PathBuf>,
    /// Reference image (EXR, HDR or PNG) of the same size; rendered as two halves of
    /// 2 × max-spp passes (mis with its render defaults) when omitted.
    #[arg(long, value_name = "REF")]
    pub reference: Option<PathBuf>,
    /// The --reference file's own RMSE against the truth (as printed by --save-reference),
    /// subtracted in quadrature from the measured errors; without it nothing is subtracted.
    #[arg(long, value_name = "E", requires = "reference", value_parser = parse_reference_rmse)]
    pub reference_rmse: Option<f64>,
    /// Also write the rendered reference (the halves' average) to this file and print its
    /// estimated RMSE (to reuse it with --reference and --reference-rmse).
    #[arg(long, value_name = "OUT", conflicts_with = "reference")]
    pub save_reference: Option<PathBuf>,
    /// Configurations to compare, comma-separated, each
    /// STRATEGY[/SAMPLER[/ROULETTE[/LOOP]]] (strategy implicit|explicit|mis, sampler
    /// sobol|independent, roulette chapter|throughput, loop wavefront|scalar; omitted
    /// parts take the render defaults).
    #[arg(long, value_name = "LIST", value_delimiter = ',', default_value = DEFAULT_CONFIGS, value_parser = parse_config)]
    pub configs: Vec<Config>,
    /// Passes of each configuration (N); RMSE is recorded at 1, 2, 4, … and N.
    #[arg(long, default_value_t = 256, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub max_spp: u32,
    /// Override the scene's image width (keeps the camera's vertical field of view).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub width: Option<u32>,
    /// Override the scene's image height.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub height: Option<u32>,
    /// The plot (PNG).
    #[arg(
        short,
        long = "output",
        value_name = "PLOT.png",
        default_value = "converge.png"
    )]
    pub output: PathBuf,
    /// The ray-query backend.
    #[arg(long, default_value = "embree", value_parser = parse_backend)]
    pub backend: BackendKind,
    /// Seed of the curves' random streams.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub threads: Option<u32>,
    /// No progress bars or scene notes (the report is still printed).
    #[arg(short, long)]
    pub quiet: bool,
}

fn parse_config(s: &str) -> Result<Config, String> {
    s.parse()
}

fn parse_reference_rmse(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(e) if e.is_finite() && e >= 0.0 => Ok(e),
        _ => Err(format!(
            "'{s}': give the reference's RMSE as a number ≥ 0 (e.g. 0.0031)"
        )),
    }
}

fn parse_backend(s: &str) -> Result<BackendKind, String> {
    s.parse()
}

/// The configuration of the rendered reference: MIS with its render defaults.
pub fn reference_config() -> Config {
    Config::new(Strategy::Mis)
}

/// Seeds of the rendered reference's two halves for the curves' `seed`.
pub fn reference_seeds(seed: u64) -> [u64; 2] {
    REFERENCE_SEED_SALTS.map(|salt| seed ^ salt)
}

/// Where the reference came from.
#[derive(Clone, Debug, PartialEq)]
pub enum ReferenceSource {
    /// Read from a file.
    File {
        /// The file.
        path: PathBuf,
        /// Its own RMSE, from `--reference-rmse`.
        rmse: Option<f64>,
    },
    /// Rendered by the study as the average of two independent halves.
    Rendered {
        /// The configuration of both halves.
        config: Config,
        /// Passes of each half.
        spp_per_half: u32,
        /// The halves' seeds.
        seeds: [u64; 2],
        /// Render time of both halves in seconds.
        seconds: f64,
        /// Its estimated own RMSE: RMSE(half 1, half 2) / 2.
        rmse: f64,
        /// Where it was written (`--save-reference`).
        saved: Option<PathBuf>,
    },
}

impl ReferenceSource {
    /// The reference's own RMSE against the truth, when known.
    pub fn rmse(&self) -> Option<f64> {
        match self {
            ReferenceSource::File { rmse, .. } => *rmse,
            ReferenceSource::Rendered { rmse, .. } => Some(*rmse),
        }
    }
}

/// The outcome of a study.
#[derive(Clone, Debug)]
pub struct Study {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Passes of each configuration.
    pub max_spp: u32,
    /// Where the reference came from.
    pub reference: ReferenceSource,
    /// One curve per configuration, in the order asked for (duplicates removed).
    pub curves: Vec<Curve>,
    /// The configuration whose final error the others are measured against (the chapter's
    /// implicit/independent/chapter when listed, else the first one).
    pub baseline: Config,
    /// Passes and seconds each configuration needs to reach the baseline's final error.
    pub equal_quality: Vec<EqualQuality>,
    /// The reference's own RMSE, when known (estimated from the halves for a rendered
    /// reference, `--reference-rmse` for a file).
    pub reference_rmse: Option<f64>,
    /// The plot written.
    pub plot: PathBuf,
}

impl Study {
    /// The curve of `c`, if it was measured.
    pub fn curve(&self, c: Config) -> Option<&Curve> {
        self.curves.iter().find(|k| k.config == c)
    }

    /// Every curve's efficiency at `spp` passes (those that recorded it), in the curves'
    /// order, with the reference's noise subtracted when it is known.
    pub fn efficiency_at(&self, spp: u32) -> Vec<Efficiency> {
        analysis::efficiency_at(&self.curves, spp, self.reference_rmse)
    }
}

/// Runs `pathlight converge`: measures, writes the plot and prints the report.
pub fn run(args: &ConvergeArgs) -> Result<()> {
    let study = execute(args)?;
    print!("{}", format_report(&study));
    Ok(())
}

/// Measures the curves, writes the plot and returns the numbers (prints only progress and
/// notes, to stderr, unless `quiet`).
pub fn execute(args: &ConvergeArgs) -> Result<Study> {
    let configs = config::dedup(&args.configs);
    if configs.is_empty() {
        bail!("--configs: give at least one STRATEGY[/SAMPLER[/ROULETTE[/LOOP]]]");
    }
    if let Some(e) = args.reference_rmse
        && !(e.is_finite() && e >= 0.0)
    {
        bail!("--reference-rmse: {e} is not a number ≥ 0");
    }
    check_png_path(&args.output)?;
    if let Some(p) = &args.save_reference {
        film::check_output_path(p).context("--save-reference")?;
    }
    let mut loaded =
        crate::scene::load_or_bundled(args.scene.as_deref(), crate::scene::MAX_FILE_SIZE)?;
    if !args.quiet {
        for n in &loaded.notes {
            eprintln!("{n}");
        }
    }
    let scene = &mut loaded.scene;
    if let Some(w) = args.width {
        scene.width = w;
    }
    if let Some(h) = args.height {
        scene.height = h;
    }
    let (w, h) = (scene.width, scene.height);
    let file_ref = match &args.reference {
        Some(path) => Some(read_reference(path, w, h)?),
        None => None,
    };
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = args.threads {
            b = b.num_threads(n as usize);
        }
        b.build().context("cannot start the worker threads")?
    };
    let backend = accel::build(args.backend, scene)
        .with_context(|| format!("{}: the {} backend", loaded.source, args.backend))?;
    let scene = &*scene;

    let (reference_img, reference) = match (file_ref, &args.reference) {
        (Some(img), Some(path)) => (
            img,
            ReferenceSource::File {
                path: path.clone(),
                rmse: args.reference_rmse,
            },
        ),
        _ => {
            let config = reference_config();
            let spp_per_half = args.max_spp.saturating_mul(REFERENCE_FACTOR / 2);
            let seeds = reference_seeds(args.seed);
            eprintln!(
                "no --reference given: rendering one first with {config}, two halves of {spp_per_half} passes \
                 with independent seeds ({REFERENCE_FACTOR} × --max-spp in all, {w}x{h})"
            );
            let t = Instant::now();
            let halves = [0, 1].map(|i| {
                pool.install(|| {
                    measure::render_image(
                        scene,
                        backend.as_ref(),
                        config,
                        spp_per_half,
                        seeds[i],
                        &format!("reference half {}/2", i + 1),
                        args.quiet,
                    )
                })
            });
            let seconds = t.elapsed().as_secs_f64();
            let rmse = analysis::reference_rmse_from_halves(&halves[0], &halves[1]);
            let img = analysis::average(&halves[0], &halves[1]);
            if let Some(p) = &args.save_reference {
                film::write_image(&img, p).context("--save-reference")?;
                let e = significant(rmse, 4);
                eprintln!(
                    "reference written to {}; its estimated RMSE is {e} (reuse it with --reference {} --reference-rmse {e})",
                    p.display(),
                    p.display()
                );
            }
            (
                img,
                ReferenceSource::Rendered {
                    config,
                    spp_per_half,
                    seeds,
                    seconds,
                    rmse,
                    saved: args.save_reference.clone(),
                },
            )
        }
    };

    let curves: Vec<Curve> = configs
        .iter()
        .map(|&c| {
            pool.install(|| {
                measure::measure_curve(
                    scene,
                    backend.as_ref(),
                    c,
                    args.max_spp,
                    args.seed,
                    &reference_img,
                    args.quiet,
                )
            })
        })
        .collect();

    let baseline = if configs.contains(&Config::CHAPTER_IMPLICIT) {
        Config::CHAPTER_IMPLICIT
    } else {
        configs[0]
    };
    let equal_quality = curves
        .iter()
        .find(|c| c.config == baseline)
        .map_or_else(Vec::new, |b| analysis::equal_quality(b, &curves));
    let study = Study {
        width: w,
        height: h,
        max_spp: args.max_spp,
        reference_rmse: reference.rmse(),
        reference,
        curves,
        baseline,
        equal_quality,
        plot: args.output.clone(),
    };
    plot::write_plot(&study.curves, &report::plot_labels(&study), &args.output)?;
    Ok(study)
}

/// `v` with `digits` significant digits, in plain decimals down to 1e-4 (so it can be
/// pasted back as `--reference-rmse`).
pub(crate) fn significant(v: f64, digits: i32) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    if v.abs() < 1e-4 {
        return format!("{:.*e}", (digits - 1).max(0) as usize, v);
    }
    let decimals = (digits - 1 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.decimals$}")
}

/// The plot must be a `.png` file name in a writable, existing directory.
fn check_png_path(path: &std::path::Path) -> Result<()> {
    let format = film::check_output_path(path).context("the plot (-o)")?;
    if format != Format::Png {
        bail!(
            "the plot (-o): {}: the plot is written as PNG; give a .png file name",
            path.display()
        );
    }
    Ok(())
}

/// Reads the reference and checks its size against the render's.
fn read_reference(path: &std::path::Path, w: u32, h: u32) -> Result<Image> {
    // Opening first gives a one-line message for the common case (missing or unreadable).
    std::fs::File::open(path)
        .with_context(|| format!("cannot read the reference {}", path.display()))?;
    let img = film::read_image(path).context("cannot read the reference")?;
    if img.width != w as usize || img.height != h as usize {
        bail!(
            "reference {} is {}x{} but the render is {w}x{h} (match it with --width/--height)",
            path.display(),
            img.width,
            img.height
        );
    }
    Ok(img)
}
