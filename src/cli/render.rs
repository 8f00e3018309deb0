//! `pathlight render`: a whole render, a pass range or shard of one, or a resumed one.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use super::args::{file_size, image_side, positive};
use super::outputs::{DENOISE_HELP, error_summary, target_reached, write_denoised, write_outputs};
use super::plan::{ShardSpec, parse_pass_range, parse_shard};
use super::resolve::{BUNDLED, Chosen, Plan, backend_info, choose, pick, plan, scene_name};
use super::stats::{ErrorStats, PassStats, RayStats, RenderStats, SCHEMA, SceneStats, Seconds};
use super::{image_metadata, print_notes, report_dropped, scene_warnings};
use crate::accel::embree::Isa;
use crate::accel::{self, BackendKind};
use crate::film::{self, Film, LayerSet, StateHeader, StateReader};
use crate::integrator::{Roulette, Strategy};
use crate::material::Microfacet;
use crate::render::{self, Control, PassReport, RenderSettings};
use crate::sampler::SamplerKind;
use crate::scene;

/// Options of `pathlight render`.
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// The `.scn` file; the bundled test scene when omitted (with --resume: the state's).
    pub scene: Option<PathBuf>,
    /// Output image(s), format by extension: .exr (linear), .png (sRGB), .hdr. Repeatable.
    #[arg(short, long = "output", value_name = "OUT")]
    pub outputs: Vec<PathBuf>,
    /// Passes (samples per pixel) of the whole render. Default 256 when --time is not
    /// given either.
    #[arg(long, value_name = "N", value_parser = positive)]
    pub spp: Option<u32>,
    /// Stop after the pass that crosses this many seconds.
    #[arg(long, value_name = "SECONDS")]
    pub time: Option<f64>,
    /// Stop once the image's estimated mean relative standard error is at most E (e.g.
    /// 0.01 for 1 %), checked every 4 passes; with --spp or --time, whichever comes first.
    #[arg(long, value_name = "E", conflicts_with_all = ["passes", "shard"])]
    pub target_error: Option<f64>,
    /// Output layers beside the image: any of albedo, normal, depth (the first visible
    /// surface, as denoisers take them) and variance (of each pixel's mean), comma-separated.
    /// EXR outputs hold them as channels; PNG and HDR outputs get NAME.LAYER.EXT files.
    #[arg(long = "aov", value_name = "LIST", value_parser = parse_from_str::<LayerSet>)]
    pub layers: Option<LayerSet>,
    /// Also write each output denoised by Intel Open Image Denoise (guided by the albedo
    /// and normal of the first visible surface) as NAME.denoised.EXT; the noisy image
    /// stays the unbiased result. Needs a build with the `denoise` feature.
    #[arg(long)]
    pub denoise: bool,
    /// Also write the image (and the state) after these pass counts, as NAME-N.EXT beside
    /// each output.
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = positive)]
    pub checkpoints: Vec<u32>,
    /// How paths find light: mis (multiple importance sampling, the default), explicit
    /// (the chapter's next-event estimation, 0.5/0.5) or implicit (BRDF sampling only).
    #[arg(long, value_parser = parse_from_str::<Strategy>)]
    pub integrator: Option<Strategy>,
    /// The sample generator: sobol (Owen-scrambled Sobol points, the default) or
    /// independent.
    #[arg(long, value_parser = parse_from_str::<SamplerKind>)]
    pub sampler: Option<SamplerKind>,
    /// Russian roulette: throughput (pbrt's rule) or chapter (0.8 at every bounce).
    /// Default: throughput for mis, chapter for implicit and explicit.
    #[arg(long = "rr", value_name = "ROULETTE", value_parser = parse_from_str::<Roulette>)]
    pub roulette: Option<Roulette>,
    /// Throughput roulette: bounces that always continue before it starts (the first
    /// visible surface is bounce 0). Default 2.
    #[arg(long, value_name = "N")]
    pub rr_depth: Option<u32>,
    /// The normal distribution of glossy materials (brdf lines with ks > 0): ggx (the
    /// default), beckmann or phong.
    #[arg(long, value_parser = parse_from_str::<Microfacet>)]
    pub microfacet: Option<Microfacet>,
    /// The ray-query backend: embree (the default), obvhs (or brute, the slow test
    /// reference).
    #[arg(long, value_parser = parse_from_str::<BackendKind>)]
    pub backend: Option<BackendKind>,
    /// Pin Embree's instruction set (sse2, sse4.2, avx, avx2, avx512), so machines with
    /// different CPUs render the same bits; default: Embree's choice ("unpinned").
    #[arg(long, value_parser = parse_from_str::<Isa>)]
    pub isa: Option<Isa>,
    /// Seed of the random streams (the same seed gives the same image). Default 0.
    #[arg(long)]
    pub seed: Option<u64>,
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
    /// Keep the render's exact state in FILE, for `pathlight merge` and `--resume`:
    /// written at every checkpoint, every --state-every seconds and at exit.
    #[arg(long, value_name = "FILE")]
    pub state: Option<PathBuf>,
    /// Also write the state every SECONDS while rendering.
    #[arg(long, value_name = "SECONDS")]
    pub state_every: Option<f64>,
    /// Render only passes A..B (half-open) of the --spp passes (default B); needs --state.
    #[arg(long, value_name = "A..B", value_parser = parse_pass_range, requires = "state", conflicts_with_all = ["shard", "resume"])]
    pub passes: Option<Range<u32>>,
    /// Render shard I of K (I from 0) of the --spp passes; `auto` takes I and K from a
    /// Slurm job array or a Kubernetes Indexed Job. Needs --state.
    #[arg(long, value_name = "I/K|auto", value_parser = parse_shard, requires = "state", conflicts_with = "resume")]
    pub shard: Option<ShardSpec>,
    /// With --shard auto in a Kubernetes Indexed Job: the number of shards.
    #[arg(long, value_name = "K", value_parser = positive, requires = "shard")]
    pub shard_count: Option<u32>,
    /// Continue the render saved in STATE (its scene and settings); writes STATE again
    /// unless --state names another file. With --spp, a whole render goes on to N passes.
    #[arg(long, value_name = "STATE")]
    pub resume: Option<PathBuf>,
    /// Also write what the render did as JSON (scene, settings, per-pass times, rays,
    /// dropped samples, peak memory, files; schema in the README).
    #[arg(long, value_name = "FILE.json")]
    pub stats: Option<PathBuf>,
    /// Make the scene's warnings (an albedo above 1, transmission) errors (nothing is
    /// rendered), and dropped (NaN, infinite) samples too (the image is still written, the
    /// exit status is non-zero).
    #[arg(long)]
    pub strict: bool,
    /// No progress bar and no summary (warnings are still printed).
    #[arg(short, long)]
    pub quiet: bool,
    /// Also print the scene loader's minor remarks.
    #[arg(short, long)]
    pub verbose: bool,
}

impl Default for RenderArgs {
    fn default() -> Self {
        RenderArgs {
            scene: None,
            outputs: Vec::new(),
            spp: None,
            time: None,
            target_error: None,
            layers: None,
            denoise: false,
            checkpoints: Vec::new(),
            integrator: None,
            sampler: None,
            roulette: None,
            rr_depth: None,
            microfacet: None,
            backend: None,
            isa: None,
            seed: None,
            threads: None,
            width: None,
            height: None,
            max_file_size: scene::MAX_FILE_SIZE,
            state: None,
            state_every: None,
            passes: None,
            shard: None,
            shard_count: None,
            resume: None,
            stats: None,
            strict: false,
            quiet: false,
            verbose: false,
        }
    }
}

fn parse_from_str<T: FromStr<Err = String>>(s: &str) -> Result<T, String> {
    s.parse()
}

/// Runs `pathlight render`.
pub fn run(args: &RenderArgs) -> Result<()> {
    for (flag, v) in [("--time", args.time), ("--state-every", args.state_every)] {
        if let Some(t) = v
            && !(t.is_finite() && t > 0.0)
        {
            bail!("{flag} must be a positive number of seconds, got {t}");
        }
    }
    if let Some(e) = args.target_error
        && !(e.is_finite() && e > 0.0)
    {
        bail!("--target-error must be a positive relative error (e.g. 0.01 for 1 %), got {e}");
    }
    if args.denoise && !cfg!(feature = "denoise") {
        bail!("--denoise: {DENOISE_HELP}");
    }
    let resumed = match &args.resume {
        Some(p) => Some(StateReader::open(p)?),
        None => None,
    };
    let saved = resumed.as_ref().map(|r| r.header().clone());
    let Chosen {
        strategy,
        sampler,
        roulette,
        rr_depth,
        microfacet,
        backend: backend_kind,
        isa,
        seed,
        layers,
    } = choose(args, saved.as_ref())?;

    // The scene: the argument, or the one the resumed state names.
    let scene_path = match (&args.scene, &saved) {
        (Some(p), _) => Some(p.clone()),
        (None, Some(h)) if h.scene != BUNDLED => Some(PathBuf::from(&h.scene)),
        _ => None,
    };
    let mut loaded = scene::load_or_bundled(scene_path.as_deref(), args.max_file_size)?;
    scene_warnings(&loaded, args.strict)?;
    if !args.quiet {
        print_notes(&loaded, args.verbose);
    }
    let scene = &mut loaded.scene;
    let saved_w = saved.as_ref().map(|h| h.width.to_string());
    let saved_h = saved.as_ref().map(|h| h.height.to_string());
    scene.width = pick("--width", args.width, saved_w.as_deref(), || scene.width)?;
    scene.height = pick("--height", args.height, saved_h.as_deref(), || scene.height)?;
    let pixels = scene.width as u64 * scene.height as u64;
    if pixels > scene::MAX_SCREEN_PIXELS {
        bail!(
            "{}×{} is {pixels} pixels, over the limit of {} (a film costs 192 bytes per pixel, 312 with the surface layers)",
            scene.width,
            scene.height,
            scene::MAX_SCREEN_PIXELS
        );
    }
    let state_path = args.state.clone().or_else(|| args.resume.clone());
    // Hashing a large mesh takes a moment: only for renders that keep a state.
    let scene_hash = if state_path.is_some() {
        scene.content_hash()
    } else {
        String::new()
    };
    if let (Some(h), Some(r)) = (&saved, &resumed)
        && h.scene_hash != scene_hash
    {
        bail!(
            "{}: the scene {} has changed since the state was written (its content hash differs)",
            r.path().display(),
            scene_name(scene_path.as_deref())
        );
    }

    let Plan {
        film,
        first,
        target,
        total,
    } = plan(
        args,
        resumed,
        scene.width as usize,
        scene.height as usize,
        layers.needs_surface() || args.denoise,
    )?;
    if args.denoise && !film.has_surface_layers() {
        bail!(
            "--denoise needs the albedo and normal layers, and the resumed state was rendered without them"
        );
    }

    let partial = args.passes.is_some() || args.shard.is_some();
    let outputs: Vec<PathBuf> = if !args.outputs.is_empty() {
        args.outputs.clone()
    } else if let Some(h) = &saved {
        h.outputs.iter().map(PathBuf::from).collect()
    } else if partial {
        Vec::new()
    } else {
        vec![
            PathBuf::from("pathlight.exr"),
            PathBuf::from("pathlight.png"),
        ]
    };
    // Refuse a bad output before spending any time on the render.
    for o in &outputs {
        film::check_output_path(o)?;
    }
    if let Some(p) = &args.stats {
        film::check_writable(p)?;
    }
    if args.state_every.is_some() && state_path.is_none() {
        bail!("--state-every needs --state FILE (or --resume STATE)");
    }
    if let Some(p) = &state_path {
        if args.resume.as_deref() != Some(p.as_path()) && p.exists() {
            bail!(
                "{}: already exists (continue that render with --resume {}, or remove the file)",
                p.display(),
                p.display()
            );
        }
        film::check_state_path(p)?;
    }

    let settings = RenderSettings {
        strategy,
        sampler,
        roulette,
        rr_depth,
        microfacet,
        first_pass: first,
        max_passes: target.as_ref().map(|t| t.end),
        seed,
        layers,
    };
    let mut header = StateHeader {
        format_version: film::STATE_FORMAT_VERSION,
        pathlight_version: env!("CARGO_PKG_VERSION").into(),
        scene: scene_name(scene_path.as_deref()),
        scene_hash,
        width: scene.width,
        height: scene.height,
        seed,
        total_passes: total,
        target: target.as_ref().map_or([0, 0], |t| [t.start, t.end]),
        passes: Vec::new(),
        settings: settings.image_settings(),
        backend: backend_info(backend_kind, isa),
        outputs: outputs.iter().map(|o| o.display().to_string()).collect(),
        surface_layers: false,
        dropped_pixels: 0,
        first_dropped: None,
        data_blake3: String::new(),
    };
    // A --time-only render's length is what it has rendered when the state is written.
    let save = |film: &Film, header: &mut StateHeader| -> Result<()> {
        let Some(p) = &state_path else { return Ok(()) };
        if target.is_none() {
            let n = film.passes().max(1);
            header.total_passes = n;
            header.target = [0, n];
        }
        film::write_state(film, header, p).context("writing the render state")
    };

    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = args.threads {
            b = b.num_threads(n as usize);
        }
        b.build().context("cannot start the worker threads")?
    };
    let t_build = Instant::now();
    let backend: Box<dyn accel::Accel> = match isa {
        Some(_) => Box::new(accel::embree::build_pinned(scene, isa)?),
        None => accel::build(backend_kind, scene)
            .with_context(|| format!("{}: the {backend_kind} backend", loaded.source))?,
    };
    let build_time = t_build.elapsed();

    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        // A second Ctrl-C ends the program at once; images and states are written
        // atomically, so nothing half-written is left behind either way.
        let _ = ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
    }
    let bar = progress_bar(args.quiet, target.as_ref().map(|t| t.end - t.start));
    let budget = args.time.map(Duration::from_secs_f64);
    let state_every = args.state_every.map(Duration::from_secs_f64);
    let mut last_save = Instant::now();
    let mut write_error: Option<anyhow::Error> = None;
    let start_passes = film.passes();
    let mut pass_seconds = Vec::new();
    let mut observer = |film: &Film, report: &PassReport| {
        pass_seconds.push(report.pass_time.as_secs_f64());
        bar.set_position(u64::from(report.passes - start_passes));
        let mrays = report.rays.total() as f64 / report.pass_time.as_secs_f64().max(1e-9) / 1e6;
        bar.set_message(format!("{mrays:.1} Mray/s"));
        let checkpoint = args.checkpoints.contains(&report.passes);
        if checkpoint {
            let meta = image_metadata(&header, report.passes);
            let paths: Vec<PathBuf> = outputs
                .iter()
                .map(|o| checkpoint_path(o, report.passes))
                .collect();
            if let Err(e) = write_outputs(film, layers, &paths, &meta) {
                write_error = Some(e.context("writing a checkpoint image"));
                return Control::Stop;
            }
        }
        if checkpoint || state_every.is_some_and(|e| last_save.elapsed() >= e) {
            if let Err(e) = save(film, &mut header) {
                write_error = Some(e);
                return Control::Stop;
            }
            last_save = Instant::now();
        }
        if interrupted.load(Ordering::SeqCst) || budget.is_some_and(|b| report.elapsed >= b) {
            return Control::Stop;
        }
        if let Some(goal) = args.target_error
            && target_reached(film, goal)
        {
            return Control::Stop;
        }
        Control::Continue
    };
    let out = pool
        .install(|| render::render_into(scene, backend.as_ref(), &settings, film, &mut observer));
    bar.finish_and_clear();
    if let Some(e) = write_error {
        // Keep what was rendered before reporting the failed write.
        let _ = save(&out.film, &mut header);
        return Err(e);
    }
    let meta = image_metadata(&header, out.film.passes());
    let mut written = write_outputs(&out.film, layers, &outputs, &meta)?;
    let t_denoise = Instant::now();
    if args.denoise {
        written.extend(write_denoised(&out.film, &outputs, &meta)?);
    }
    let denoise_time = t_denoise.elapsed();
    save(&out.film, &mut header)?;
    let error = out.film.error_estimate();
    let passes = out.film.passes();
    if let Some(p) = &args.stats {
        let rays = &out.rays;
        let secs = out.elapsed.as_secs_f64();
        let mut settings_map = settings.image_settings();
        settings_map.extend(backend_info(backend_kind, isa));
        settings_map.insert("seed".into(), seed.to_string());
        settings_map.insert("threads".into(), pool.current_num_threads().to_string());
        RenderStats {
            schema: SCHEMA,
            version: 2,
            pathlight_version: env!("CARGO_PKG_VERSION"),
            scene: SceneStats {
                path: scene_name(scene_path.as_deref()),
                shapes: scene.shapes.len(),
                triangles: scene.triangle_count(),
                lights: scene.lights.len(),
                width: scene.width,
                height: scene.height,
            },
            settings: settings_map,
            passes: PassStats {
                first,
                rendered: passes - start_passes,
                in_film: passes,
                total: if target.is_none() { passes } else { total },
            },
            pass_seconds,
            seconds: Seconds {
                build: build_time.as_secs_f64(),
                render: secs,
                denoise: args.denoise.then_some(denoise_time.as_secs_f64()),
            },
            rays: RayStats {
                primary: rays.primary,
                bounce: rays.bounce,
                shadow: rays.shadow,
                total: rays.total(),
            },
            mrays_per_second: rays.total() as f64 / secs.max(1e-9) / 1e6,
            dropped_samples: out.film.dropped(),
            paths_below_surface: rays.below_surface,
            first_dropped: out
                .film
                .first_dropped()
                .map(|(x, row, pass)| [x as u64, row as u64, u64::from(pass)]),
            peak_memory_bytes: crate::procstat::status_bytes("VmHWM").ok(),
            error_estimate: error.map(ErrorStats::from),
            outputs: written.iter().map(|o| o.display().to_string()).collect(),
            state: state_path.as_ref().map(|p| p.display().to_string()),
        }
        .write(p)?;
    }
    if interrupted.load(Ordering::SeqCst) {
        eprintln!("interrupted: the image holds {passes} passes");
    }
    if !args.quiet {
        let names: Vec<String> = written
            .iter()
            .chain(&state_path)
            .map(|o| o.display().to_string())
            .collect();
        let secs = out.elapsed.as_secs_f64();
        let rays = &out.rays;
        let rendered = match &target {
            Some(t) if *t != (0..total) || first > t.start => format!(
                "passes {first}..{} of {total} ({passes} in the film)",
                first + (passes - start_passes)
            ),
            _ => format!("{passes} passes"),
        };
        eprintln!(
            "{strategy} ({sampler} sampler, {roulette} roulette, {microfacet} microfacet) · {backend_kind} · {} threads: {rendered} in {secs:.2} s (build {:.3} s); rays: {} primary, {} bounce, {} shadow; {:.2} Mray/s; {}; {} dropped samples; {} paths ended below the surface → {}",
            pool.current_num_threads(),
            build_time.as_secs_f64(),
            rays.primary,
            rays.bounce,
            rays.shadow,
            rays.total() as f64 / secs.max(1e-9) / 1e6,
            error_summary(error),
            out.film.dropped(),
            rays.below_surface,
            if names.is_empty() {
                "nothing written".to_string()
            } else {
                names.join(", ")
            }
        );
    }
    if args.denoise && !args.quiet {
        eprintln!(
            "denoised by Open Image Denoise in {:.2} s",
            denoise_time.as_secs_f64()
        );
    }
    report_dropped(&out.film, args.strict)
}

fn progress_bar(quiet: bool, passes: Option<u32>) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = match passes {
        Some(n) => ProgressBar::new(u64::from(n)),
        None => ProgressBar::new_spinner(),
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} pass {pos}/{len} [{wide_bar}] {elapsed}<{eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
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
