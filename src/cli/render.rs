//! `pathlight render`: a whole render, a pass range or shard of one, or a resumed one.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::outputs::{DENOISE_HELP, error_looked_at, error_summary, write_denoised, write_outputs};
use super::progress::{Goals, Progress, Status};
pub use super::render_args::RenderArgs;
pub(super) use super::resolve::check_flags;
use super::resolve::{BUNDLED, Chosen, Plan, backend_info, choose, pick, plan, scene_name};
use super::stats::{
    AdaptiveStats, ErrorStats, PassStats, RayStats, RenderStats, RoundStats, SCHEMA, STATS_VERSION,
    SceneStats, Seconds,
};
use super::{image_metadata, print_notes, report_dropped, scene_warnings};
use crate::accel;
use crate::film::{self, Film, StateHeader, StateReader};
use crate::render::{self, Control, PassReport, RenderSettings};
use crate::scene;
use anyhow::{Context, Result, bail};

/// Runs `pathlight render` (whose flags [`check_flags`] has checked).
pub fn run(args: &RenderArgs) -> Result<()> {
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
        max_depth,
        microfacet,
        path_loop,
        backend: backend_kind,
        isa,
        seed,
        layers,
        error_groups,
        adaptive,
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
            "{}×{} is {pixels} pixels, over the limit of {} (a film costs 48 bytes per pixel, 192 with the error groups, 120 more with the surface layers)",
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
        complete,
        round,
    } = plan(
        args,
        resumed,
        scene.width as usize,
        scene.height as usize,
        layers.needs_surface() || args.denoise,
        error_groups,
        adaptive,
    )?;
    if let Some(why) = complete {
        // A round asked of a finished adaptive render: nothing to do, and no error, so a
        // fixed chain of rounds can run past the end.
        if !args.quiet {
            eprintln!(
                "{}: the adaptive render is complete ({why}); nothing rendered or written",
                args.resume.as_deref().unwrap_or(Path::new("")).display()
            );
        }
        return Ok(());
    }
    if args.denoise && !film.has_surface_layers() {
        bail!(
            "--denoise needs the albedo and normal layers, and the resumed state was rendered without them"
        );
    }

    let partial = args.passes.is_some() || args.shard.is_some();
    let outputs: Vec<PathBuf> = if !args.outputs.is_empty() {
        args.outputs.clone()
    } else if partial {
        Vec::new()
    } else if let Some(h) = &saved {
        h.outputs.iter().map(PathBuf::from).collect()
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
        max_depth,
        microfacet,
        path_loop,
        first_pass: first,
        max_passes: target.as_ref().map(|t| t.end),
        seed,
        layers,
        error_groups: film.error_groups(),
        adaptive,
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
        stopped_pixels: 0,
        round: round.map(|r| [r.start, r.end]),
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
    let budget = args.time.map(Duration::from_secs_f64);
    let bar = Progress::new(
        args.quiet,
        Goals {
            passes: target.as_ref().map(|t| t.end - t.start),
            budget,
            target_error: args.target_error,
        },
    );
    let mut last_error = None;
    let state_every = args.state_every.map(Duration::from_secs_f64);
    let mut last_save = Instant::now();
    let mut write_error: Option<anyhow::Error> = None;
    let start_passes = film.passes();
    let mut pass_seconds = Vec::new();
    let mut observer = |film: &Film, report: &PassReport| {
        pass_seconds.push(report.pass_time.as_secs_f64());
        // --target-error looks at the estimate every few passes; the bar shows the latest.
        let mut reached = false;
        if let Some(goal) = args.target_error
            && error_looked_at(film)
        {
            let e = film.error_estimate().map(|e| e.relative);
            // A black image has no error to wait for.
            reached = e.is_none_or(|e| e <= goal);
            last_error = e.or(last_error);
        }
        bar.update(&Status {
            passes: report.passes - start_passes,
            elapsed: report.elapsed,
            error: last_error,
            mrays_per_second: report.rays.total() as f64
                / report.pass_time.as_secs_f64().max(1e-9)
                / 1e6,
        });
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
        if reached {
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
    // The state first: a denoiser failure must not lose the passes since the last save.
    save(&out.film, &mut header)?;
    let t_denoise = Instant::now();
    if args.denoise {
        written.extend(write_denoised(&out.film, &outputs, &meta)?);
    }
    let denoise_time = t_denoise.elapsed();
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
            version: STATS_VERSION,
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
            adaptive: adaptive.map(|a| AdaptiveStats {
                threshold: a.threshold,
                min_passes: a.min_passes,
                every: a.every,
                pixel_passes: out.film.pixel_passes_total(),
                uniform_pixel_passes: u64::from(passes) * pixels,
                active_pixels: out.film.active_count(),
                rounds: out
                    .rounds
                    .iter()
                    .map(|&(pass, active_pixels)| RoundStats {
                        pass,
                        active_pixels,
                    })
                    .collect(),
            }),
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
            "{strategy} ({sampler} sampler, {roulette} roulette, {microfacet} microfacet{}) · {backend_kind} · {} threads: {rendered} in {secs:.2} s (build {:.3} s); rays: {} primary, {} bounce, {} shadow; {:.2} Mray/s; {}; {} dropped samples; {} paths ended below the surface → {}",
            max_depth.map_or(String::new(), |d| format!(", at most {d} bounces")),
            pool.current_num_threads(),
            build_time.as_secs_f64(),
            rays.primary,
            rays.bounce,
            rays.shadow,
            rays.total() as f64 / secs.max(1e-9) / 1e6,
            match adaptive {
                Some(a) => format!(
                    "{}; adaptive {}: {} of {pixels} pixels active, {:.1} % of the uniform passes' pixel-passes",
                    error_summary(&out.film, error),
                    a.threshold,
                    out.film.active_count(),
                    100.0 * out.film.pixel_passes_total() as f64
                        / (u64::from(passes) * pixels).max(1) as f64
                ),
                None => error_summary(&out.film, error),
            },
            out.film.dropped(),
            rays.below_surface,
            if names.is_empty() {
                "nothing written".to_string()
            } else {
                names.join(", ")
            }
        );
    }
    if args.denoise && !args.quiet && !outputs.is_empty() {
        eprintln!(
            "denoised by Open Image Denoise in {:.2} s",
            denoise_time.as_secs_f64()
        );
    }
    report_dropped(&out.film, args.strict)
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
