//! The command line: `render` (the default), `check`, `diff`. Only this module (and the
//! benchmarks) names a backend, touches files or the terminal.
#![forbid(unsafe_code)]

use crate::accel::{self, BackendKind};
use crate::film::{self, Film};
use crate::integrator::{RayCounts, Roulette, Strategy, THROUGHPUT_RR_START};
use crate::material::Microfacet;
use crate::render::{self, Control, PassReport, RenderSettings};
use crate::sampler::SamplerKind;
use crate::scene::{self, LoadedScene};
use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Passes rendered when neither `--spp` nor `--time` is given.
pub const DEFAULT_SPP: u32 = 256;

const EXAMPLES: &str = "\
Examples:
  pathlight                                   render the bundled test scene to pathlight.exr + pathlight.png
  pathlight render scenes/testscene.scn -o room.exr --spp 1024 --checkpoints 8,256
  pathlight render scene.scn -o quick.png --time 30 --integrator mis --backend obvhs
  pathlight check scenes/testscene.scn        load a scene and print its summary
  pathlight diff a.exr b.exr                  compare two images (EXR, HDR or PNG)
  pathlight scale-series target/scale         write the 5k…4M-triangle benchmark scenes
  pathlight bench                             backend, render and scaling tables (markdown)
  pathlight converge --max-spp 1024           RMSE and efficiency per configuration, with a plot";

/// pathlight: a physically based path tracer (implicit, explicit and MIS path tracing
/// on Embree or obvhs).
#[derive(Parser, Debug)]
#[command(name = "pathlight", version, about, after_help = EXAMPLES)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene (the default command).
    #[command(after_help = EXAMPLES)]
    Render(RenderArgs),
    /// Load a scene and print its summary without rendering.
    Check {
        /// The `.scn` file (the bundled test scene when omitted).
        scene: Option<PathBuf>,
        /// Refuse scene and mesh files larger than this (bytes, or with K, M, G, T).
        #[arg(long, value_name = "SIZE", default_value = "4G", value_parser = file_size)]
        max_file_size: u64,
        /// Make the scene's warnings (an albedo above 1, transmission) errors.
        #[arg(long)]
        strict: bool,
    },
    /// Write the benchmark scale series (the test room with a dense mesh of about 5k,
    /// 100k, 1M and 4M triangles) as `.scn` + binary PLY files.
    ScaleSeries {
        /// Output folder.
        #[arg(default_value = "target/scale")]
        dir: PathBuf,
    },
    /// Compare two images: per-channel means, relative mean difference, RMSE.
    Diff {
        /// First image (EXR, HDR or PNG).
        a: PathBuf,
        /// Second image, the reference.
        b: PathBuf,
    },
    /// Measure the backends, the render and the scale series; print markdown tables.
    Bench(crate::bench::BenchArgs),
    /// Compare configurations (strategy × sampler × roulette): RMSE against a reference
    /// per spp, efficiency, a plot.
    Converge(crate::converge::ConvergeArgs),
}

/// Options of `pathlight render`.
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// The `.scn` file; the bundled test scene when omitted.
    pub scene: Option<PathBuf>,
    /// Output image(s), format by extension: .exr (linear), .png (sRGB), .hdr. Repeatable.
    #[arg(short, long = "output", value_name = "OUT")]
    pub outputs: Vec<PathBuf>,
    /// Passes (samples per pixel). Default 256 when --time is not given either.
    #[arg(long, value_name = "N", value_parser = positive)]
    pub spp: Option<u32>,
    /// Stop after the pass that crosses this many seconds.
    #[arg(long, value_name = "SECONDS")]
    pub time: Option<f64>,
    /// Also write the image after these pass counts, as NAME-N.EXT beside each output.
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = positive)]
    pub checkpoints: Vec<u32>,
    /// How paths find light: mis (multiple importance sampling), explicit (the chapter's
    /// next-event estimation, 0.5/0.5) or implicit (BRDF sampling only).
    #[arg(long, default_value = "mis", value_parser = parse_strategy)]
    pub integrator: Strategy,
    /// The sample generator: sobol (Owen-scrambled Sobol points) or independent.
    #[arg(long, default_value = "sobol", value_parser = parse_sampler)]
    pub sampler: SamplerKind,
    /// Russian roulette: throughput (pbrt's rule) or chapter (0.8 at every bounce).
    /// Default: throughput for mis, chapter for implicit and explicit.
    #[arg(long = "rr", value_name = "ROULETTE", value_parser = parse_roulette)]
    pub roulette: Option<Roulette>,
    /// Throughput roulette: bounces that always continue before it starts (the first
    /// visible surface is bounce 0). Default 2.
    #[arg(long, value_name = "N")]
    pub rr_depth: Option<u32>,
    /// The normal distribution of glossy materials (brdf lines with ks > 0): ggx, beckmann
    /// or phong.
    #[arg(long, default_value = "ggx", value_parser = parse_microfacet)]
    pub microfacet: Microfacet,
    /// The ray-query backend: embree, obvhs (or brute, the slow test reference).
    #[arg(long, default_value = "embree", value_parser = parse_backend)]
    pub backend: BackendKind,
    /// Seed of the random streams (the same seed gives the same image).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = positive)]
    pub threads: Option<u32>,
    /// Override the scene's image width (keeps the camera's vertical field of view).
    #[arg(long, value_parser = image_side)]
    pub width: Option<u32>,
    /// Override the scene's image height.
    #[arg(long, value_parser = image_side)]
    pub height: Option<u32>,
    /// Refuse scene and mesh files larger than this (bytes, or with K, M, G, T).
    #[arg(long, value_name = "SIZE", default_value = "4G", value_parser = file_size)]
    pub max_file_size: u64,
    /// No progress bar and no summary (warnings are still printed).
    #[arg(short, long)]
    pub quiet: bool,
    /// Make the scene's warnings (an albedo above 1, transmission) errors: nothing is
    /// rendered.
    #[arg(long)]
    pub strict: bool,
    /// Also print the scene loader's minor remarks.
    #[arg(short, long)]
    pub verbose: bool,
}

fn positive(s: &str) -> Result<u32, String> {
    match s.parse::<u32>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(_) => Err(format!("'{s}' is not a whole number")),
    }
}

fn image_side(s: &str) -> Result<u32, String> {
    let n = positive(s)?;
    if n as u64 > scene::MAX_SCREEN_SIDE {
        return Err(format!(
            "{n} is over the largest image side, {}",
            scene::MAX_SCREEN_SIDE
        ));
    }
    Ok(n)
}

fn parse_strategy(s: &str) -> Result<Strategy, String> {
    s.parse()
}

fn parse_backend(s: &str) -> Result<BackendKind, String> {
    s.parse()
}

fn parse_sampler(s: &str) -> Result<SamplerKind, String> {
    s.parse()
}

fn parse_roulette(s: &str) -> Result<Roulette, String> {
    s.parse()
}

fn parse_microfacet(s: &str) -> Result<Microfacet, String> {
    s.parse()
}

impl RenderArgs {
    /// The roulette the render uses: `--rr`, or the strategy's default.
    pub fn roulette(&self) -> Roulette {
        self.roulette
            .unwrap_or_else(|| Roulette::default_for(self.integrator))
    }
}

impl Default for RenderArgs {
    fn default() -> Self {
        RenderArgs {
            scene: None,
            outputs: Vec::new(),
            spp: None,
            time: None,
            checkpoints: Vec::new(),
            integrator: Strategy::Mis,
            sampler: SamplerKind::Sobol,
            roulette: None,
            rr_depth: None,
            microfacet: Microfacet::Ggx,
            backend: BackendKind::Embree,
            seed: 0,
            threads: None,
            width: None,
            height: None,
            max_file_size: scene::MAX_FILE_SIZE,
            quiet: false,
            strict: false,
            verbose: false,
        }
    }
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli
        .command
        .unwrap_or(Command::Render(RenderArgs::default()))
    {
        Command::Render(args) => run_render(&args),
        Command::Check {
            scene,
            max_file_size,
            strict,
        } => {
            let loaded = scene::load_or_bundled(scene.as_deref(), max_file_size)?;
            scene_warnings(&loaded, strict)?;
            print_notes(&loaded, true);
            println!("{}", loaded.scene.summary());
            Ok(())
        }
        Command::ScaleSeries { dir } => {
            let files = scene::write_scale_series(&dir)
                .with_context(|| format!("cannot write the scale series into {}", dir.display()))?;
            for f in files {
                println!("{}", f.display());
            }
            Ok(())
        }
        Command::Diff { a, b } => {
            let ia = film::read_image(&a)?;
            let ib = film::read_image(&b)?;
            let stats = film::diff(&ia, &ib)?;
            println!("{stats}");
            Ok(())
        }
        Command::Bench(args) => crate::bench::run(&args),
        Command::Converge(args) => crate::converge::run(&args),
    }
}

/// `--max-file-size`: bytes, with an optional binary suffix K, M, G or T (e.g. `512M`).
fn file_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let (digits, shift) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let shift = match c.to_ascii_uppercase() {
                'K' => 10,
                'M' => 20,
                'G' => 30,
                'T' => 40,
                _ => return Err(format!("'{s}': unknown unit '{c}' (expected K, M, G or T)")),
            };
            (&t[..i], shift)
        }
        _ => (t, 0),
    };
    let n: u64 = digits
        .parse()
        .map_err(|_| format!("'{s}' is not a size (expected bytes, e.g. 4096 or 512M)"))?;
    n.checked_mul(1u64 << shift)
        .filter(|&b| b > 0)
        .ok_or_else(|| format!("'{s}' is not a positive size that fits in 64 bits"))
}

/// Prints the scene's warnings; under `--strict` the first one is the error instead.
fn scene_warnings(loaded: &LoadedScene, strict: bool) -> Result<()> {
    if strict && let Some(w) = loaded.warnings.first() {
        bail!("{w} (refused under --strict)");
    }
    for w in &loaded.warnings {
        eprintln!("{}:{}: warning: {}", w.file, w.line, w.message);
    }
    Ok(())
}

fn print_notes(loaded: &LoadedScene, verbose: bool) {
    for n in &loaded.notes {
        eprintln!("{n}");
    }
    if verbose {
        for n in &loaded.details {
            eprintln!("{n}");
        }
    }
}

/// `NAME.EXT` → `NAME-N.EXT`.
pub fn checkpoint_path(out: &Path, passes: u32) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match out.extension() {
        Some(ext) => format!("{stem}-{passes}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{passes}"),
    };
    out.with_file_name(name)
}

fn run_render(args: &RenderArgs) -> Result<()> {
    if let Some(t) = args.time
        && !(t.is_finite() && t > 0.0)
    {
        bail!("--time must be a positive number of seconds, got {t}");
    }
    if args.rr_depth.is_some() && args.roulette() != Roulette::Throughput {
        bail!(
            "--rr-depth applies to throughput roulette only (this render uses {} roulette)",
            args.roulette()
        );
    }
    let outputs = if args.outputs.is_empty() {
        vec![
            PathBuf::from("pathlight.exr"),
            PathBuf::from("pathlight.png"),
        ]
    } else {
        args.outputs.clone()
    };
    // Refuse a bad output before spending any time on the render.
    for o in &outputs {
        film::check_output_path(o)?;
    }
    let mut loaded = scene::load_or_bundled(args.scene.as_deref(), args.max_file_size)?;
    scene_warnings(&loaded, args.strict)?;
    if !args.quiet {
        print_notes(&loaded, args.verbose);
    }
    let scene = &mut loaded.scene;
    if let Some(w) = args.width {
        scene.width = w;
    }
    if let Some(h) = args.height {
        scene.height = h;
    }
    let pixels = scene.width as u64 * scene.height as u64;
    if pixels > scene::MAX_SCREEN_PIXELS {
        bail!(
            "{}×{} is {pixels} pixels, over the limit of {} (a film costs 24 bytes per pixel)",
            scene.width,
            scene.height,
            scene::MAX_SCREEN_PIXELS
        );
    }
    let max_passes = match (args.spp, args.time) {
        (Some(n), _) => Some(n),
        (None, Some(_)) => None,
        (None, None) => Some(DEFAULT_SPP),
    };
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = args.threads {
            b = b.num_threads(n as usize);
        }
        b.build().context("cannot start the worker threads")?
    };

    let t_build = Instant::now();
    let backend = accel::build(args.backend, scene)?;
    let build_time = t_build.elapsed();

    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        // A second Ctrl-C ends the program at once; images are written atomically, so
        // nothing half-written is left behind either way.
        let _ = ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
    }

    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let bar = match max_passes {
            Some(n) => ProgressBar::new(n as u64),
            None => ProgressBar::new_spinner(),
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} pass {pos}/{len} [{wide_bar}] {elapsed}<{eta} {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar
    };
    let budget = args.time.map(Duration::from_secs_f64);
    let mut checkpoint_error: Option<anyhow::Error> = None;
    let settings = RenderSettings {
        strategy: args.integrator,
        sampler: args.sampler,
        roulette: args.roulette(),
        rr_depth: args.rr_depth.unwrap_or(THROUGHPUT_RR_START),
        microfacet: args.microfacet,
        max_passes,
        seed: args.seed,
    };
    let mut observer = |film: &Film, report: &PassReport| {
        bar.set_position(report.passes as u64);
        let mrays = report.rays.total() as f64 / report.pass_time.as_secs_f64().max(1e-9) / 1e6;
        bar.set_message(format!("{mrays:.1} Mray/s"));
        if args.checkpoints.contains(&report.passes) && checkpoint_error.is_none() {
            let img = film.mean();
            for o in &outputs {
                if let Err(e) = film::write_image(&img, &checkpoint_path(o, report.passes)) {
                    checkpoint_error = Some(e.into());
                    return Control::Stop;
                }
            }
        }
        if interrupted.load(Ordering::SeqCst) || budget.is_some_and(|b| report.elapsed >= b) {
            return Control::Stop;
        }
        Control::Continue
    };
    let out = pool.install(|| render::render(scene, backend.as_ref(), &settings, &mut observer));
    bar.finish_and_clear();
    if let Some(e) = checkpoint_error {
        return Err(e.context("writing a checkpoint image"));
    }
    let img = out.film.mean();
    for o in &outputs {
        film::write_image(&img, o)?;
    }
    let passes = out.film.passes();
    if interrupted.load(Ordering::SeqCst) {
        eprintln!("interrupted: the image holds {passes} passes");
    }
    if !args.quiet {
        print_summary(
            args,
            &outputs,
            passes,
            &out.rays,
            out.dropped,
            out.elapsed,
            build_time,
            pool.current_num_threads(),
        );
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn print_summary(
    args: &RenderArgs,
    outputs: &[PathBuf],
    passes: u32,
    rays: &RayCounts,
    dropped: u64,
    elapsed: Duration,
    build_time: Duration,
    threads: usize,
) {
    let secs = elapsed.as_secs_f64();
    let names: Vec<String> = outputs.iter().map(|o| o.display().to_string()).collect();
    eprintln!(
        "{} ({} sampler, {} roulette, {} microfacet) · {} · {} threads: {passes} passes in {secs:.2} s (build {:.3} s); rays: {} primary, {} bounce, {} shadow; {:.2} Mray/s; {dropped} dropped samples; {} paths ended below the surface → {}",
        args.integrator,
        args.sampler,
        args.roulette(),
        args.microfacet,
        args.backend,
        threads,
        build_time.as_secs_f64(),
        rays.primary,
        rays.bounce,
        rays.shadow,
        rays.total() as f64 / secs.max(1e-9) / 1e6,
        rays.below_surface,
        names.join(", ")
    );
}
