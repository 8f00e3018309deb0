//! `pathlight denoise-compare`: render a scene at a few passes, denoise it, and measure
//! both against a converged reference; optionally write the strip noisy | denoised |
//! reference as one PNG.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;

use super::args::positive;
use super::outputs::{DENOISE_HELP, denoised};
use crate::accel::{self, BackendKind};
use crate::film::{self, Film, Image, LayerSet};
use crate::integrator::Strategy;
use crate::render::{self, Control, PassReport, RenderSettings};
use crate::scene;

/// Options of `pathlight denoise-compare`.
#[derive(Args, Debug, Clone)]
pub struct DenoiseCompareArgs {
    /// The `.scn` file; the bundled test scene when omitted.
    pub scene: Option<PathBuf>,
    /// The converged image to compare with (its size is the render's).
    #[arg(long, value_name = "IMAGE")]
    pub reference: PathBuf,
    /// Passes of the noisy render.
    #[arg(long, value_name = "N", default_value = "16", value_parser = positive)]
    pub spp: u32,
    /// Seed of the noisy render.
    #[arg(long, default_value = "0")]
    pub seed: u64,
    /// Write the strip noisy | denoised | reference here (PNG, or any image format).
    #[arg(short, long = "output", value_name = "STRIP")]
    pub output: Option<PathBuf>,
}

/// Gap between the strip's images, in pixels (white).
const GAP: usize = 4;

/// Runs `pathlight denoise-compare`.
pub fn run(args: &DenoiseCompareArgs) -> Result<()> {
    if !cfg!(feature = "denoise") {
        bail!("denoise-compare: {DENOISE_HELP}");
    }
    if let Some(o) = &args.output {
        film::check_output_path(o)?;
    }
    let reference = film::read_image(&args.reference)?;
    let mut loaded = scene::load_or_bundled(args.scene.as_deref(), scene::MAX_FILE_SIZE)?;
    let scene = &mut loaded.scene;
    scene.width = u32::try_from(reference.width).context("reference width")?;
    scene.height = u32::try_from(reference.height).context("reference height")?;
    if u64::from(scene.width) * u64::from(scene.height) > scene::MAX_SCREEN_PIXELS {
        bail!("{}: too large a reference", args.reference.display());
    }
    let backend = accel::build(BackendKind::Embree, scene)
        .with_context(|| format!("{}: the embree backend", loaded.source))?;
    let mut settings = RenderSettings::new(Strategy::Mis, Some(args.spp), args.seed);
    settings.layers = "albedo,normal"
        .parse::<LayerSet>()
        .map_err(anyhow::Error::msg)?;
    let t0 = Instant::now();
    let out = render::render(
        scene,
        backend.as_ref(),
        &settings,
        &mut |_: &Film, _: &PassReport| Control::Continue,
    );
    let render_s = t0.elapsed().as_secs_f64();
    let noisy = out.film.mean();
    let t1 = Instant::now();
    let clean = denoised(&out.film)?;
    let denoise_s = t1.elapsed().as_secs_f64();
    let (e_noisy, e_clean) = (
        film::rmse(&noisy, &reference),
        film::rmse(&clean, &reference),
    );
    println!(
        "{} passes ({render_s:.2} s): RMSE noisy {e_noisy:.5}, denoised {e_clean:.5} ({:.2}x lower; denoise {denoise_s:.2} s)",
        args.spp,
        e_noisy / e_clean
    );
    if let Some(o) = &args.output {
        film::write_image(&strip(&[&noisy, &clean, &reference]), o)?;
        println!("strip (noisy | denoised | reference) → {}", o.display());
    }
    Ok(())
}

/// The images side by side, `GAP` white pixels apart.
fn strip(images: &[&Image]) -> Image {
    let (w, h) = (images[0].width, images[0].height);
    let n = images.len();
    Image::from_fn(n * w + (n - 1) * GAP, h, |x, row| {
        let (i, dx) = (x / (w + GAP), x % (w + GAP));
        if dx < w {
            images[i].get(dx, row)
        } else {
            [1.0; 3]
        }
    })
}
