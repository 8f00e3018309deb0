//! The command line: `render` (the default), `merge`, `check`, `diff`, `scale-series`,
//! `bench`, `converge`, `denoise-compare`. Only this module (with `bench` and `converge`)
//! names a backend, touches files or the terminal.
#![forbid(unsafe_code)]

mod args;
mod denoise_compare;
mod merge;
mod outputs;
mod plan;
mod progress;
mod render;
mod render_args;
mod resolve;
mod stats;

pub use denoise_compare::DenoiseCompareArgs;
pub use merge::MergeArgs;
pub use plan::ShardSpec;
pub use render::{RenderArgs, checkpoint_path};

use crate::film::{self, Film};
use crate::scene::{self, LoadedScene};
use anyhow::{Context, Result, bail};
use args::file_size;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// Passes rendered when neither `--spp` nor `--time` is given.
pub const DEFAULT_SPP: u32 = 256;

const EXAMPLES: &str = "\
Examples:
  pathlight                                   render the bundled test scene to pathlight.exr + pathlight.png
  pathlight render scenes/testscene.scn -o room.exr --spp 1024 --checkpoints 8,256
  pathlight render scene.scn -o quick.png --time 30 --integrator mis --backend obvhs
  pathlight render room.scn --spp 64 --shard 1/4 --state s1.plstate   one quarter of a 64-pass render
  pathlight merge s0.plstate s1.plstate s2.plstate s3.plstate -o room.exr
  pathlight render --resume room.plstate --spp 1024                   continue a render
  pathlight check scenes/testscene.scn        load a scene and print its summary
  pathlight diff a.exr b.exr                  compare two images (EXR, HDR or PNG)
  pathlight scale-series target/scale         write the 5k…4M-triangle benchmark scenes
  pathlight bench                             backend, render and scaling tables (markdown)
  pathlight converge --max-spp 1024           RMSE and efficiency per configuration, with a plot
  pathlight denoise-compare --reference ref.exr -o strip.png   noisy vs denoised vs reference";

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
    /// Merge render states (shards of one render) into its image and, optionally, one state.
    Merge(MergeArgs),
    /// Load a scene and print its summary without rendering.
    Check {
        /// The `.scn` file (the bundled test scene when omitted).
        scene: Option<PathBuf>,
        /// Refuse scene and mesh files larger than this (bytes, or with K, M, G, T).
        #[arg(long, value_name = "SIZE", default_value = "4G", value_parser = file_size)]
        max_file_size: u64,
        /// Also print the Embree library this binary runs (its version, from the
        /// device) and the headers it was built with.
        #[arg(short, long)]
        verbose: bool,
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
    /// Render a few passes, denoise them with Open Image Denoise, and compare both with a
    /// converged reference: RMSE of each, and a strip noisy | denoised | reference (needs
    /// a build with the `denoise` feature).
    DenoiseCompare(DenoiseCompareArgs),
}

/// The checks of a parsed command line that read no file: for `render` (the default),
/// every value and combination of flags that its settings and pass plan refuse (see
/// `resolve.rs`; a resumed render's flags are checked against its state later); for
/// `merge`, that it writes something. [`run`] makes them first; `tests/docs.rs` makes
/// them on every command line of the documentation.
pub fn check(cli: &Cli) -> Result<()> {
    match &cli.command {
        None => render::check_flags(&RenderArgs::default()),
        Some(Command::Render(args)) => render::check_flags(args),
        Some(Command::Merge(args)) => merge::check_flags(args),
        Some(_) => Ok(()),
    }
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    check(&cli)?;
    match cli
        .command
        .unwrap_or(Command::Render(RenderArgs::default()))
    {
        Command::Render(args) => render::run(&args),
        Command::Merge(args) => merge::run(&args),
        Command::Check {
            scene,
            max_file_size,
            verbose,
            strict,
        } => {
            let loaded = scene::load_or_bundled(scene.as_deref(), max_file_size)?;
            scene_warnings(&loaded, strict)?;
            print_notes(&loaded, true);
            println!("{}", loaded.scene.summary());
            if verbose {
                let (major, minor, patch) = crate::accel::embree::library_version()?;
                println!(
                    "Embree {major}.{minor}.{patch} (the library this binary runs; built with the Embree {} headers)",
                    crate::accel::embree::HEADERS_MAJOR
                );
            }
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
        Command::DenoiseCompare(args) => denoise_compare::run(&args),
    }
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

/// What an image file records of the render that made it: every setting of its state
/// header that changes the image, the backend, seed, scene and passes, as
/// `pathlight:KEY` entries (see [`film::write_image_with`]).
fn image_metadata(
    h: &film::StateHeader,
    passes: u32,
) -> std::collections::BTreeMap<String, String> {
    let mut m: std::collections::BTreeMap<String, String> = h
        .settings
        .iter()
        .chain(&h.backend)
        .map(|(k, v)| (format!("pathlight:{k}"), v.clone()))
        .collect();
    m.insert("pathlight:version".into(), h.pathlight_version.clone());
    m.insert("pathlight:scene".into(), h.scene.clone());
    m.insert("pathlight:seed".into(), h.seed.to_string());
    m.insert("pathlight:passes".into(), passes.to_string());
    m
}

/// Says on stderr, whatever `--quiet` says, that samples were dropped, with the count and
/// the first pixel and pass; with `strict` that is an error (the outputs are already written).
fn report_dropped(film: &Film, strict: bool) -> Result<()> {
    let n = film.dropped();
    let Some((x, row, pass)) = film.first_dropped() else {
        return Ok(());
    };
    let msg = format!(
        "{n} sample{} came out NaN, infinite or above {:e} and were dropped (each such pixel's mean is over its other samples); the first at pixel ({x}, {row}) (column, row from the top) in pass {pass}",
        if n == 1 { "" } else { "s" },
        film::MAX_SAMPLE
    );
    if strict {
        bail!("{msg} (--strict)");
    }
    eprintln!("warning: {msg}");
    Ok(())
}
