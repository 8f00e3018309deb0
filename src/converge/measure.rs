//! Rendering for a convergence study: one progressive run per configuration, with the
//! RMSE against the reference taken from the film at the checkpoint pass counts.

use super::analysis::{Curve, Point, checkpoints};
use super::config::Config;
use crate::accel::Accel;
use crate::film::{self, Image};
use crate::render::{self, Control, PassReport};
use crate::scene::Scene;
use indicatif::{ProgressBar, ProgressStyle};

/// A progress bar for `passes` passes labelled `what`, or a hidden one.
fn bar(passes: u32, what: &str, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(u64::from(passes));
    bar.set_style(
        ProgressStyle::with_template("{prefix} pass {pos}/{len} [{wide_bar}] {elapsed}<{eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(what.to_string());
    bar
}

/// Renders `passes` passes of `config` and returns the mean image; `what` labels the
/// progress bar.
pub fn render_image(
    scene: &Scene,
    accel: &dyn Accel,
    config: Config,
    passes: u32,
    seed: u64,
    what: &str,
    quiet: bool,
) -> Image {
    let pb = bar(passes, what, quiet);
    let settings = config.settings(Some(passes), seed);
    let mut observer = |_: &film::Film, r: &PassReport| {
        pb.set_position(u64::from(r.passes));
        Control::Continue
    };
    let out = render::render(scene, accel, &settings, &mut observer);
    pb.finish_and_clear();
    out.film.mean()
}

/// Renders `max_spp` passes of `config` and records its error curve against `reference`
/// (which must have the scene's size) at 1, 2, 4, … and `max_spp` passes.
pub fn measure_curve(
    scene: &Scene,
    accel: &dyn Accel,
    config: Config,
    max_spp: u32,
    seed: u64,
    reference: &Image,
    quiet: bool,
) -> Curve {
    let pb = bar(max_spp, &config.to_string(), quiet);
    let marks = checkpoints(max_spp);
    let settings = config.settings(Some(max_spp), seed);
    let mut points = Vec::with_capacity(marks.len());
    let mut seconds = 0.0;
    let mut observer = |f: &film::Film, r: &PassReport| {
        // Only the passes' own time counts; the RMSE bookkeeping below does not.
        seconds += r.pass_time.as_secs_f64();
        if marks.contains(&r.passes) {
            points.push(Point {
                spp: r.passes,
                rmse: film::rmse(&f.mean(), reference),
                seconds,
            });
        }
        pb.set_position(u64::from(r.passes));
        Control::Continue
    };
    render::render(scene, accel, &settings, &mut observer);
    pb.finish_and_clear();
    Curve { config, points }
}
