//! `pathlight converge`: the chapter's convergence comparison, measured.
//!
//! Each strategy is rendered once, progressively, to `--max-spp` passes; after 1, 2, 4, …
//! passes the film's mean is compared with a reference image (RMSE over all pixels and
//! channels). From the curves come the **equal-quality ratios** — how many passes (and
//! seconds) each strategy needs to reach the error implicit reaches at N — and the
//! chapter's own comparisons (explicit@16 vs implicit@32, explicit@256 vs implicit@4096).
//! The curves are also drawn as a log-log PNG plot.
//!
//! Without `--reference`, a reference is rendered first with MIS at 4N passes and a seed
//! independent of the curves' (the same seed would make the MIS curve's passes the
//! reference's first passes, hiding their error).

pub mod analysis;
pub mod config;
mod measure;
pub mod plot;
mod report;

use crate::accel::{self, BackendKind};
use crate::film::{self, Format, Image};
use crate::integrator::Strategy;
use analysis::{Curve, EqualQuality};
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

pub use report::format_report;

/// Passes of the rendered reference per pass of the curves (`--max-spp`).
pub const REFERENCE_FACTOR: u32 = 4;

/// Mixed into `--seed` for the rendered reference, so its streams are independent of the
/// curves'.
pub const REFERENCE_SEED_SALT: u64 = 0x5245_4645_5245_4e43;

/// The strategy whose final error the others are measured against, when it is listed.
pub const BASELINE: Strategy = Strategy::Implicit;

/// Options of `pathlight converge`.
#[derive(Args, Debug, Clone)]
pub struct ConvergeArgs {
    /// The `.scn` file; the bundled test scene when omitted.
    pub scene: Option<PathBuf>,
    /// Reference image (EXR, HDR or PNG) of the same size; rendered with MIS at 4 × max-spp
    /// passes when omitted.
    #[arg(long, value_name = "REF")]
    pub reference: Option<PathBuf>,
    /// Passes of MIS the --reference file holds, to estimate its own noise.
    #[arg(long, value_name = "N", requires = "reference", value_parser = clap::value_parser!(u32).range(1..))]
    pub reference_spp: Option<u32>,
    /// Also write the rendered reference to this file (e.g. to reuse it with --reference).
    #[arg(long, value_name = "OUT", conflicts_with = "reference")]
    pub save_reference: Option<PathBuf>,
    /// Strategies to compare, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "implicit,explicit,mis", value_parser = parse_strategy)]
    pub integrators: Vec<Strategy>,
    /// Passes of each strategy (N); RMSE is recorded at 1, 2, 4, … and N.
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

fn parse_strategy(s: &str) -> Result<Strategy, String> {
    s.trim().parse()
}

fn parse_backend(s: &str) -> Result<BackendKind, String> {
    s.parse()
}

/// Where the reference came from.
#[derive(Clone, Debug, PartialEq)]
pub enum ReferenceSource {
    /// Read from a file, holding `spp` passes of MIS if the user said so.
    File {
        /// The file.
        path: PathBuf,
        /// Its passes of MIS, from `--reference-spp`.
        spp: Option<u32>,
    },
    /// Rendered by the study with MIS.
    Rendered {
        /// Its passes.
        spp: u32,
        /// Its seed.
        seed: u64,
        /// Render time in seconds.
        seconds: f64,
    },
}

/// The outcome of a study.
#[derive(Clone, Debug)]
pub struct Study {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Passes of each strategy.
    pub max_spp: u32,
    /// Where the reference came from.
    pub reference: ReferenceSource,
    /// One curve per strategy, in the order asked for.
    pub curves: Vec<Curve>,
    /// The strategy whose final error the others are measured against (implicit when
    /// listed, else the first one).
    pub baseline: Strategy,
    /// Passes and seconds each strategy needs to reach the baseline's final error.
    pub equal_quality: Vec<EqualQuality>,
    /// Estimated RMSE of the reference itself, when its passes of MIS are known and MIS
    /// was measured.
    pub reference_rmse: Option<f64>,
    /// The plot written.
    pub plot: PathBuf,
}

impl Study {
    /// The curve of `s`, if it was measured.
    pub fn curve(&self, s: Strategy) -> Option<&Curve> {
        self.curves.iter().find(|c| c.strategy == s)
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
    let strategies = dedup(&args.integrators);
    if strategies.is_empty() {
        bail!("--integrators: give at least one of implicit, explicit, mis");
    }
    check_png_path(&args.output)?;
    if let Some(p) = &args.save_reference {
        film::check_output_path(p).context("--save-reference")?;
    }
    let mut loaded = crate::cli::load(args.scene.as_deref())?;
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
    let backend = accel::build(args.backend, scene)?;
    let scene = &*scene;

    let (reference_img, reference) = match (file_ref, &args.reference) {
        (Some(img), Some(path)) => (
            img,
            ReferenceSource::File {
                path: path.clone(),
                spp: args.reference_spp,
            },
        ),
        _ => {
            let spp = args.max_spp.saturating_mul(REFERENCE_FACTOR);
            let seed = args.seed ^ REFERENCE_SEED_SALT;
            eprintln!(
                "no --reference given: rendering one first with mis at {spp} passes ({REFERENCE_FACTOR} × --max-spp, {w}x{h})"
            );
            let t = Instant::now();
            let img = pool.install(|| {
                measure::render_image(
                    scene,
                    backend.as_ref(),
                    Strategy::Mis,
                    spp,
                    seed,
                    args.quiet,
                )
            });
            let seconds = t.elapsed().as_secs_f64();
            if let Some(p) = &args.save_reference {
                film::write_image(&img, p).context("--save-reference")?;
            }
            (img, ReferenceSource::Rendered { spp, seed, seconds })
        }
    };

    let curves: Vec<Curve> = strategies
        .iter()
        .map(|&s| {
            pool.install(|| {
                measure::measure_curve(
                    scene,
                    backend.as_ref(),
                    s,
                    args.max_spp,
                    args.seed,
                    &reference_img,
                    args.quiet,
                )
            })
        })
        .collect();

    let baseline = if strategies.contains(&BASELINE) {
        BASELINE
    } else {
        strategies[0]
    };
    let equal_quality = curves
        .iter()
        .find(|c| c.strategy == baseline)
        .map_or_else(Vec::new, |b| analysis::equal_quality(b, &curves));
    let ref_spp = match &reference {
        ReferenceSource::File { spp, .. } => *spp,
        ReferenceSource::Rendered { spp, .. } => Some(*spp),
    };
    let reference_rmse = match (ref_spp, curves.iter().find(|c| c.strategy == Strategy::Mis)) {
        (Some(r), Some(mis)) => mis
            .points
            .last()
            .map(|p| analysis::reference_rmse(p.rmse, p.spp, r)),
        _ => None,
    };
    let study = Study {
        width: w,
        height: h,
        max_spp: args.max_spp,
        reference,
        curves,
        baseline,
        equal_quality,
        reference_rmse,
        plot: args.output.clone(),
    };
    plot::write_plot(&study.curves, &report::plot_labels(&study), &args.output)?;
    Ok(study)
}

/// The strategies in the order given, each once.
fn dedup(list: &[Strategy]) -> Vec<Strategy> {
    let mut out: Vec<Strategy> = Vec::new();
    for &s in list {
        if !out.contains(&s) {
            out.push(s);
        }
    }
    out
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
