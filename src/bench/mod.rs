//! `pathlight bench`: the backends, the render and the scale series measured in one run,
//! printed as markdown tables next to the targets of the project.
//!
//! 1. For each scene: render a few passes at a small resolution on one thread through a
//!    [`record::Recorder`] in front of Embree, which keeps every ray the integrator traced
//!    (camera and bounce rays as closest-hit queries, shadow rays as occlusion queries).
//! 2. Replay those rays on every backend (single thread, fastest of `--reps`).
//! 3. Time the same render without the recorder on 1 thread and on all threads.
//! 4. Over the scale series (the room with a dense mesh of 5k … 4M triangles): build
//!    time, per-ray cost on each scene's own recorded mix, and peak memory per triangle
//!    (one child process per step, see [`memory`]).
//!
//! Like the CLI, this module names backends and touches the terminal.

pub mod measure;
pub mod memory;
pub mod record;
mod report;

use crate::accel::{self, Accel, BackendKind};
use crate::integrator::{PathLoop, StageTimes, Strategy};
use crate::scene::{self, Scene};
use anyhow::{Context, Result, bail};
use clap::Args;
use measure::{RenderTiming, Replay};
use memory::MemoryProbe;
use record::RecordedRays;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The backends compared, in table order (brute force is a test reference only).
pub const BACKENDS: [BackendKind; 2] = [BackendKind::Embree, BackendKind::Obvhs];

/// Triangle targets of the scale series (those of `scene::write_scale_series`).
pub const SCALE_STEPS: [usize; 4] = [5_000, 100_000, 1_000_000, 4_000_000];

/// Options of `pathlight bench`.
#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    /// `.scn` files to measure; the bundled test scene when none is given.
    pub scenes: Vec<PathBuf>,
    /// Image width of the recorded and timed renders.
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub width: u32,
    /// Image height (default: from the width and the scene's aspect ratio).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub height: Option<u32>,
    /// Passes recorded and timed per render.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub passes: u32,
    /// The integrator whose rays are recorded and whose passes are timed (with the
    /// render's default sampler and roulette).
    #[arg(long, default_value = "mis", value_parser = parse_strategy)]
    pub integrator: Strategy,
    /// Repetitions of every timing; the fastest is kept.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub reps: u32,
    /// Threads of the "all cores" side of the scaling measurement (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub threads: Option<u32>,
    /// Largest step of the scale series to run (0 skips the series).
    #[arg(long, default_value_t = 1_000_000, value_name = "N")]
    pub max_triangles: usize,
    /// Run the whole scale series, up to about 4M triangles.
    #[arg(long)]
    pub full: bool,
    /// Skip the memory probes of the scale series.
    #[arg(long)]
    pub no_memory: bool,
    /// Seed of the recorded render.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Internal: measure one build's memory in this process and print it.
    #[arg(long, hide = true, value_parser = parse_backend, requires = "probe_triangles")]
    pub probe_memory: Option<BackendKind>,
    /// Internal: triangles of the probed scale scene.
    #[arg(long, hide = true)]
    pub probe_triangles: Option<usize>,
}

fn parse_strategy(s: &str) -> Result<Strategy, String> {
    s.parse()
}

fn parse_backend(s: &str) -> Result<BackendKind, String> {
    s.parse()
}

/// Everything measured on one scene.
#[derive(Debug)]
pub struct SceneResult {
    /// How the scene is named in the tables.
    pub name: String,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Resolution of the recorded and timed renders.
    pub size: (u32, u32),
    /// Build time per backend (order of [`BACKENDS`]).
    pub build: Vec<Duration>,
    /// Recorded closest-hit and occlusion queries.
    pub recorded: (usize, usize),
    /// Replay of the recorded rays per backend.
    pub replay: Vec<Replay>,
    /// The render on one thread, per backend (the wavefront loop, the default).
    pub render_1: Vec<RenderTiming>,
    /// The scalar loop's render on one thread, per backend.
    pub render_1_scalar: Vec<RenderTiming>,
    /// The wavefront's stages on one thread, per backend (the fastest run).
    pub stages: Vec<StageTimes>,
    /// The share of 8-wide packet lanes the recorded render's closest-hit batches fill.
    pub closest_occupancy: Option<f64>,
    /// The same for its occlusion batches.
    pub occlusion_occupancy: Option<f64>,
    /// The render on all threads, per backend.
    pub render_n: Vec<RenderTiming>,
    /// The speed-up a trivially parallel loop got on the same threads (fastest times on
    /// each side), measured in turn with the renders ([`measure::control_scaling`]).
    pub control_scaling: f64,
}

/// Everything measured on one step of the scale series.
#[derive(Debug)]
pub struct ScaleResult {
    /// Triangles in the scene.
    pub triangles: usize,
    /// Build time per backend.
    pub build: Vec<Duration>,
    /// Replay of the scene's own recorded rays per backend.
    pub replay: Vec<Replay>,
    /// Memory per backend, or why it was not measured.
    pub memory: Vec<Result<MemoryProbe, String>>,
}

/// Runs `pathlight bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    if let Some(kind) = args.probe_memory {
        let n = args
            .probe_triangles
            .context("--probe-triangles is missing")?;
        return memory::probe_child(kind, n);
    }
    let threads = match args.threads {
        Some(n) => n as usize,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let started = Instant::now();
    let load_start = report::load_average();
    let mut scenes = Vec::new();
    if args.scenes.is_empty() {
        let loaded = scene::bundled_test_scene();
        scenes.push(measure_scene("test scene", loaded.scene, args, threads)?);
    }
    for path in &args.scenes {
        let loaded = scene::load_scene(path)?;
        for n in &loaded.notes {
            eprintln!("{n}");
        }
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |s| s.to_string_lossy().into(),
        );
        scenes.push(measure_scene(&name, loaded.scene, args, threads)?);
    }
    let max = if args.full {
        usize::MAX
    } else {
        args.max_triangles
    };
    let mut scale = Vec::new();
    for &target in SCALE_STEPS.iter().filter(|&&t| t <= max) {
        scale.push(measure_scale_step(target, args)?);
    }
    let report = report::Report {
        args,
        threads,
        scenes: &scenes,
        scale: &scale,
        elapsed: started.elapsed(),
        load_start,
    };
    print!("{}", report.markdown());
    Ok(())
}

/// Built backends (order of [`BACKENDS`]) and their build times.
type Built = (Vec<Box<dyn Accel>>, Vec<Duration>);

/// Builds every backend over `scene`, timing each build.
fn build_all(scene: &Scene) -> Result<Built> {
    let mut accels = Vec::new();
    let mut times = Vec::new();
    for kind in BACKENDS {
        let t0 = Instant::now();
        let accel = accel::build(kind, scene).with_context(|| format!("building {kind}"))?;
        times.push(t0.elapsed());
        accels.push(accel);
    }
    Ok((accels, times))
}

/// The scene at the bench resolution (the height follows the aspect ratio unless given).
fn resized(mut scene: Scene, args: &BenchArgs) -> Scene {
    let aspect = scene.height as f64 / scene.width.max(1) as f64;
    scene.height = args
        .height
        .unwrap_or_else(|| ((args.width as f64 * aspect).round() as u32).max(1));
    scene.width = args.width;
    scene
}

fn measure_scene(
    name: &str,
    scene: Scene,
    args: &BenchArgs,
    threads: usize,
) -> Result<SceneResult> {
    let scene = resized(scene, args);
    eprintln!("bench: {name}: building backends");
    let (accels, build) = build_all(&scene)?;
    let refs: Vec<&dyn Accel> = accels.iter().map(|a| a.as_ref()).collect();
    eprintln!("bench: {name}: recording {} passes", args.passes);
    let rays = record::record_render(&scene, refs[0], args.integrator, args.passes, args.seed)?;
    if rays.is_empty() {
        bail!("{name}: the render traced no rays");
    }
    eprintln!(
        "bench: {name}: replaying {} + {} rays",
        rays.closest.len(),
        rays.occlusion.len()
    );
    eprintln!("bench: {name}: timing replays and renders on 1 and {threads} threads");
    let time_loop = |t, path_loop| {
        measure::time_renders(
            &scene,
            &refs,
            args.integrator,
            path_loop,
            args.passes,
            args.seed,
            t,
            1,
        )
    };
    let time = |t| time_loop(t, PathLoop::Wavefront);
    // Replays, renders and the scaling control take turns within each repetition, so a
    // change of outside load between phases cannot skew their ratios.
    let mut replay = measure::replay(&refs, &rays, 1);
    let mut render_1 = time(1)?;
    let mut render_1_scalar = time_loop(1, PathLoop::Scalar)?;
    let profile = || -> Vec<StageTimes> {
        refs.iter()
            .map(|a| measure::stage_profile(&scene, *a, args.integrator, args.passes, args.seed))
            .collect()
    };
    let mut stages = profile();
    let mut control = measure::control_scaling(threads, 1);
    let mut render_n = time(threads)?;
    for _ in 1..args.reps {
        let faster = |a: &mut Vec<RenderTiming>, b: Vec<RenderTiming>| {
            for (x, y) in a.iter_mut().zip(b) {
                x.time = x.time.min(y.time);
                x.work = x.work.zip(y.work).map(|(p, q)| p.min(q));
            }
        };
        for (x, y) in replay.iter_mut().zip(measure::replay(&refs, &rays, 1)) {
            *x = x.min(y);
        }
        faster(&mut render_1, time(1)?);
        faster(&mut render_1_scalar, time_loop(1, PathLoop::Scalar)?);
        for (x, y) in stages.iter_mut().zip(profile()) {
            if y.total_ns() < x.total_ns() {
                *x = y;
            }
        }
        let (one, many) = measure::control_scaling(threads, 1);
        control = (control.0.min(one), control.1.min(many));
        faster(&mut render_n, time(threads)?);
    }
    Ok(SceneResult {
        name: name.to_string(),
        triangles: scene.triangle_count(),
        size: (scene.width, scene.height),
        build,
        recorded: (rays.closest.len(), rays.occlusion.len()),
        replay,
        render_1,
        render_1_scalar,
        stages,
        closest_occupancy: RecordedRays::lane_occupancy(&rays.closest_batches),
        occlusion_occupancy: RecordedRays::lane_occupancy(&rays.occlusion_batches),
        render_n,
        control_scaling: measure::control_speedup(threads, control),
    })
}

fn measure_scale_step(target: usize, args: &BenchArgs) -> Result<ScaleResult> {
    let (triangles, build, replay) = {
        eprintln!("bench: scale {target}: generating and building");
        let scene = resized(scene::scale_scene(target), args);
        let (accels, build) = build_all(&scene)?;
        let refs: Vec<&dyn Accel> = accels.iter().map(|a| a.as_ref()).collect();
        let rays = record::record_render(&scene, refs[0], args.integrator, 1, args.seed)?;
        eprintln!("bench: scale {target}: replaying {} rays", rays.len());
        let replay = measure::replay(&refs, &rays, args.reps);
        (scene.triangle_count(), build, replay)
        // Scene, backends and rays are freed here, before the memory probes run.
    };
    let memory = BACKENDS
        .iter()
        .map(|&kind| {
            if args.no_memory {
                return Err("skipped".to_string());
            }
            eprintln!("bench: scale {target}: memory probe for {kind}");
            memory::probe(kind, target).map_err(|e| format!("{e:#}"))
        })
        .collect();
    Ok(ScaleResult {
        triangles,
        build,
        replay,
        memory,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        bench: BenchArgs,
    }

    #[test]
    fn one_run_fills_every_table() {
        let args = Cli::parse_from([
            "bench",
            "--width",
            "32",
            "--passes",
            "1",
            "--reps",
            "1",
            "--max-triangles",
            "5000",
            "--no-memory",
        ])
        .bench;
        let scene =
            measure_scene("test scene", scene::bundled_test_scene().scene, &args, 2).unwrap();
        assert_eq!(scene.size, (32, 24));
        assert_eq!(scene.replay.len(), BACKENDS.len());
        // The wavefront's batches were recorded and replayed as batches.
        let filled = scene.closest_occupancy.unwrap();
        assert!(filled > 0.5 && filled <= 1.0, "{filled}");
        assert!(scene.replay.iter().all(|r| r.batched_mrays() > 0.0));
        // Every stage ran and was timed.
        for s in &scene.stages {
            assert!(s.paths.iter().all(|&p| p > 0), "{s:?}");
            assert!(s.total_ns() > 0);
        }
        let step = measure_scale_step(5_000, &args).unwrap();
        assert!(step.triangles >= 5_000);
        assert!(step.memory.iter().all(|m| m.is_err()));
        let report = report::Report {
            args: &args,
            threads: 2,
            scenes: &[scene],
            scale: &[step],
            elapsed: Duration::from_secs(1),
            load_start: None,
        };
        let md = report.markdown();
        for heading in [
            "### Ray throughput",
            "### Render ray rate",
            "### The wavefront loop",
            "### Wavefront stages",
            "### Thread scaling",
            "### Scale series",
            "### Targets",
        ] {
            assert!(md.contains(heading), "{heading} missing in\n{md}");
        }
        // Four scene targets plus the note that the 1M+ steps were not run.
        let targets = md.split("### Targets").nth(1).unwrap();
        assert_eq!(
            targets.matches("met |").count() + targets.matches("**missed**").count(),
            4
        );
        assert!(targets.contains("not measured"));
    }
}
