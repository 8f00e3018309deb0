//! Progressive rendering: passes are the outer loop (so a checkpoint holds an exact pass
//! count), the rows of a pass are spread over rayon's threads, and each row is traced by
//! the wavefront loop or the scalar one ([`PathLoop`]), with no locks on the hot path.
//!
//! Every pixel sample draws from its own [`Sampler`] keyed by (seed, pixel, pass), and
//! the film sums samples as exact fixed-point integers, so the image is bit-identical for
//! any thread count, and for any split of the passes over processes, merged or resumed.
//! What to do after a pass — write a checkpoint, stop on a time budget, a target error or
//! Ctrl-C, update a progress bar — is the caller's, through [`PassObserver`].
#![forbid(unsafe_code)]

use crate::accel::{Accel, COHERENT_BATCH};
use crate::film::{AdaptiveRule, ERROR_GROUPS_KEY, ErrorGroups, Film, LayerSet, SurfaceSample};
use crate::integrator::{
    PathLoop, PathTracer, RayCounts, Roulette, Strategy, THROUGHPUT_RR_START, Wavefront, batches,
    camera_sample,
};
use crate::material::Microfacet;
use crate::math::{Ray, Vec3};
use crate::sampler::{IndependentSampler, Sampler, SamplerKind, SobolSampler};
use crate::scene::Scene;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// What to render.
#[derive(Clone, Debug)]
pub struct RenderSettings {
    /// The light-finding strategy.
    pub strategy: Strategy,
    /// The sample generator.
    pub sampler: SamplerKind,
    /// How Russian roulette ends paths.
    pub roulette: Roulette,
    /// First bounce of throughput roulette.
    pub rr_depth: u32,
    /// Most scattering events per path (`--max-depth`); `None`: unlimited, the default.
    pub max_depth: Option<u32>,
    /// The normal distribution of glossy materials.
    pub microfacet: Microfacet,
    /// The path loop (the same image but for rare pixels, see [`PathLoop`]).
    pub path_loop: PathLoop,
    /// The first pass to render (a shard or a resumed render starts later than 0).
    pub first_pass: u32,
    /// The pass to stop before (exclusive); `None` means until the observer stops it.
    pub max_passes: Option<u32>,
    /// Seed of every random stream.
    pub seed: u64,
    /// The output layers (`--aov`): the film records the surface layers when one of
    /// albedo, normal or depth is asked for.
    pub layers: LayerSet,
    /// How many error groups the passes are dealt to (the Sobol sampler's key and the
    /// film's layout): one, the default and the best image, or four for an error estimate
    /// (`--error-estimate`, `--target-error`, the variance layer).
    pub error_groups: ErrorGroups,
    /// Adaptive sampling (`--adaptive`): when pixels stop; `None` renders every pixel in
    /// every pass. Needs a film of four error groups.
    pub adaptive: Option<AdaptiveRule>,
}

impl RenderSettings {
    /// `strategy` with the default sampler (Sobol), the strategy's default roulette and
    /// GGX for glossy materials.
    pub fn new(strategy: Strategy, max_passes: Option<u32>, seed: u64) -> Self {
        RenderSettings {
            strategy,
            sampler: SamplerKind::default(),
            roulette: Roulette::default_for(strategy),
            rr_depth: THROUGHPUT_RR_START,
            max_depth: None,
            microfacet: Microfacet::default(),
            path_loop: PathLoop::default(),
            first_pass: 0,
            max_passes,
            seed,
            layers: LayerSet::NONE,
            error_groups: ErrorGroups::One,
            adaptive: None,
        }
    }

    /// Every setting that changes the image, by name, for render state headers (the seed
    /// and the pass range are recorded apart). `rr_depth` only when throughput roulette
    /// uses it, `max_depth` only when paths are limited (a state without it is unlimited).
    pub fn image_settings(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("integrator".into(), self.strategy.to_string());
        m.insert("sampler".into(), self.sampler.to_string());
        m.insert("roulette".into(), self.roulette.to_string());
        if self.roulette == Roulette::Throughput {
            m.insert("rr_depth".into(), self.rr_depth.to_string());
        }
        if let Some(d) = self.max_depth {
            m.insert("max_depth".into(), d.to_string());
        }
        m.insert("microfacet".into(), self.microfacet.to_string());
        m.insert("loop".into(), self.path_loop.to_string());
        m.insert("layers".into(), self.layers.to_string());
        m.insert(ERROR_GROUPS_KEY.into(), self.error_groups.to_string());
        if let Some(rule) = &self.adaptive {
            m.extend(rule.settings().map(|(k, v)| (k.to_string(), v)));
        }
        m
    }
}

/// What the observer is told after each pass.
#[derive(Clone, Copy, Debug)]
pub struct PassReport {
    /// Passes now in the film (from this render and any it resumed).
    pub passes: u32,
    /// Wall time of this pass.
    pub pass_time: Duration,
    /// Wall time since the render started.
    pub elapsed: Duration,
    /// Rays traced in this pass.
    pub rays: RayCounts,
    /// Pixels rendered in this pass (all of them but under adaptive sampling).
    pub active_pixels: usize,
}

/// Whether to go on after a pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Continue,
    Stop,
}

/// Called after every pass with the film so far.
pub trait PassObserver {
    /// Inspect the film after a pass; return [`Control::Stop`] to end the render.
    fn pass_done(&mut self, film: &Film, report: &PassReport) -> Control;
}

impl<F: FnMut(&Film, &PassReport) -> Control> PassObserver for F {
    fn pass_done(&mut self, film: &Film, report: &PassReport) -> Control {
        self(film, report)
    }
}

/// The outcome of a render.
#[derive(Debug)]
pub struct RenderOutput {
    /// The accumulated image.
    pub film: Film,
    /// Rays traced, by kind (and paths ended below the surface, which are not errors).
    pub rays: RayCounts,
    /// Samples of this render that came out NaN, infinite or too large: dropped (each pixel's mean is over its
    /// finite samples) and counted.
    pub dropped: u64,
    /// Total wall time.
    pub elapsed: Duration,
    /// Adaptive sampling's decisions in this render: (the pass boundary, pixels still
    /// active after it).
    pub rounds: Vec<(u32, usize)>,
}

/// Renders `scene` through `accel` pass after pass, from `settings.first_pass` until
/// `settings.max_passes` or until the observer says stop, into a new film.
pub fn render(
    scene: &Scene,
    accel: &dyn Accel,
    settings: &RenderSettings,
    observer: &mut dyn PassObserver,
) -> RenderOutput {
    let film = Film::with_layout(
        scene.width as usize,
        scene.height as usize,
        settings.layers.needs_surface(),
        settings.error_groups,
    );
    render_into(scene, accel, settings, film, observer)
}

/// [`render`] adding to `film`, which may already hold other passes (a resumed render):
/// the passes rendered must not be in it yet.
///
/// # Panics
/// If `film` is not the scene's size or already holds one of the passes (caller bugs).
pub fn render_into(
    scene: &Scene,
    accel: &dyn Accel,
    settings: &RenderSettings,
    mut film: Film,
    observer: &mut dyn PassObserver,
) -> RenderOutput {
    let (w, h) = (scene.width as usize, scene.height as usize);
    assert_eq!((film.width(), film.height()), (w, h), "film size");
    // The film's groups decide the sampler's (a resumed film keeps its own).
    let groups = film.error_groups();
    let tracer = PathTracer::new(scene, accel, settings.strategy, settings.roulette)
        .with_rr_depth(settings.rr_depth)
        .with_max_depth(settings.max_depth)
        .with_microfacet(settings.microfacet);
    let wavefront = Wavefront::new(&tracer);
    let mut work = ActiveRows::of(&film);
    let mut pass_buf = Vec::new();
    let mut surface_buf = Vec::new();
    let mut rays = RayCounts::default();
    let mut dropped = 0u64;
    let mut rounds = Vec::new();
    let start = Instant::now();
    let mut pass = settings.first_pass;
    while settings.max_passes.is_none_or(|m| pass < m) {
        // Adaptive sampling decides at its boundaries, from the film holding 0..pass (a
        // shard of a later round starts from a film whose stops were decided for it).
        if let Some(rule) = &settings.adaptive
            && rule.is_boundary(pass)
            && film.pass_set().prefix_end() == Some(pass)
        {
            if film.adaptive_stop(rule, pass) > 0 {
                work = ActiveRows::of(&film);
            }
            rounds.push((pass, film.active_count()));
        }
        // Every pixel stopped (here, or in the state this render resumes).
        if film.active_count() == 0 {
            break;
        }
        let t0 = Instant::now();
        let n = work.pixels.len();
        pass_buf.resize(n, Vec3::ZERO);
        if film.has_surface_layers() {
            surface_buf.resize(n, SurfaceSample::MISS);
        }
        // Each batch's slots in the pass buffers, the first visible surfaces beside the
        // radiance when recorded: a few rows for the wavefront, one row for the scalar
        // loop.
        let ranges = match settings.path_loop {
            PathLoop::Wavefront => batches(&work.rows),
            PathLoop::Scalar => (0..work.rows.len()).map(|i| i..i + 1).collect(),
        };
        let mut radiance_rest = pass_buf.as_mut_slice();
        let mut surface_rest =
            Some(surface_buf.as_mut_slice()).filter(|_| film.has_surface_layers());
        let mut work_items = Vec::with_capacity(ranges.len());
        for range in ranges {
            let rows = &work.rows[range];
            let len = rows.iter().map(|(_, c)| c.len()).sum();
            let (radiance, rest) = std::mem::take(&mut radiance_rest).split_at_mut(len);
            radiance_rest = rest;
            let surfaces = surface_rest.take().map(|s| {
                let (batch, rest) = s.split_at_mut(len);
                surface_rest = Some(rest);
                batch
            });
            work_items.push((rows, radiance, surfaces));
        }
        // One batch per job: rayon otherwise cuts the list into a few runs that only a
        // thief splits further, and at a pass's end one thread would wait while the other
        // ends a run alone (the bundled scene at 2 threads: 43 ms per pass, the second
        // thread idle for the last 10 ms of it; 38 ms with every batch its own job).
        let pass_rays = work_items
            .into_par_iter()
            .with_max_len(1)
            .map(|(rows, radiance, surfaces)| {
                let seed = settings.seed;
                match (settings.path_loop, settings.sampler, groups) {
                    (PathLoop::Wavefront, SamplerKind::Independent, _) => wavefront
                        .render_batch::<IndependentSampler, _>(
                        rows, pass, seed, radiance, surfaces,
                    ),
                    (PathLoop::Wavefront, SamplerKind::Sobol, ErrorGroups::One) => wavefront
                        .render_batch::<SobolSampler<1>, _>(
                        rows, pass, seed, radiance, surfaces,
                    ),
                    (PathLoop::Wavefront, SamplerKind::Sobol, ErrorGroups::Four) => wavefront
                        .render_batch::<SobolSampler<4>, _>(
                        rows, pass, seed, radiance, surfaces,
                    ),
                    (PathLoop::Scalar, sampler, groups) => {
                        let [(y, columns)] = rows else {
                            unreachable!("the scalar loop renders a row at a time")
                        };
                        let row = Row {
                            y: *y,
                            columns,
                            pass,
                            seed,
                            radiance,
                            surfaces,
                        };
                        match (sampler, groups) {
                            (SamplerKind::Independent, _) => {
                                render_row::<IndependentSampler>(&tracer, accel, scene, row)
                            }
                            (SamplerKind::Sobol, ErrorGroups::One) => {
                                render_row::<SobolSampler<1>>(&tracer, accel, scene, row)
                            }
                            (SamplerKind::Sobol, ErrorGroups::Four) => {
                                render_row::<SobolSampler<4>>(&tracer, accel, scene, row)
                            }
                        }
                    }
                }
            })
            .reduce(RayCounts::default, |mut a, b| {
                a += b;
                a
            });
        let surfaces = film.has_surface_layers().then_some(surface_buf.as_slice());
        let pass_dropped = film.add_active_pass(pass, &work.pixels, &pass_buf, surfaces);
        pass += 1;
        rays += pass_rays;
        dropped += pass_dropped;
        let report = PassReport {
            passes: film.passes(),
            pass_time: t0.elapsed(),
            elapsed: start.elapsed(),
            rays: pass_rays,
            active_pixels: n,
        };
        if observer.pass_done(&film, &report) == Control::Stop {
            break;
        }
    }
    RenderOutput {
        film,
        rays,
        dropped,
        elapsed: start.elapsed(),
        rounds,
    }
}

/// The pixels a pass renders, by row: every pixel, or the film's active ones under
/// adaptive sampling. Rows without an active pixel are left out, so the threads share
/// the work that is left.
struct ActiveRows {
    /// (film row, its active columns ascending), rows ascending.
    rows: Vec<(u32, Vec<u32>)>,
    /// The same pixels as film indices, ascending: the order of the pass buffers.
    pixels: Vec<u32>,
}

impl ActiveRows {
    fn of(film: &Film) -> ActiveRows {
        let (w, h) = (film.width(), film.height());
        let mut rows = Vec::with_capacity(h);
        let mut pixels = Vec::with_capacity(film.active_count());
        for y in 0..h {
            let columns: Vec<u32> = (0..w)
                .filter(|&x| film.is_active(y * w + x))
                .map(|x| x as u32)
                .collect();
            if !columns.is_empty() {
                pixels.extend(columns.iter().map(|&x| (y * w) as u32 + x));
                rows.push((y as u32, columns));
            }
        }
        ActiveRows { rows, pixels }
    }
}

/// One row of one pass to render.
struct Row<'a> {
    /// Film row (0 = bottom).
    y: u32,
    /// The columns to render (every one, or the active ones), one slot each below.
    columns: &'a [u32],
    pass: u32,
    seed: u64,
    /// One radiance sample per column.
    radiance: &'a mut [Vec3],
    /// One first visible surface per column, when the film records the surface layers.
    surfaces: Option<&'a mut [SurfaceSample]>,
}

/// One row of one pass: a jittered camera ray per column, one radiance sample each. The
/// camera rays of each run of [`COHERENT_BATCH`] columns are traced together (a packet
/// on Embree); runs start at the row's first column, whatever the thread.
fn render_row<S: Sampler>(
    tracer: &PathTracer<'_>,
    accel: &dyn Accel,
    scene: &Scene,
    row: Row<'_>,
) -> RayCounts {
    let mut rays = RayCounts::default();
    let camera = scene.camera.raster(scene.width, scene.height);
    let mut surfaces = row.surfaces;
    assert_eq!(row.columns.len(), row.radiance.len(), "a slot per column");
    // Each run fills the first `n` lanes of these before reading them.
    let mut hits = [None; COHERENT_BATCH];
    let mut samplers: [Option<S>; COHERENT_BATCH] = std::array::from_fn(|_| None);
    let mut camera_rays = [Ray::new(Vec3::ZERO, Vec3::Z); COHERENT_BATCH];
    let runs = row.radiance.chunks_mut(COHERENT_BATCH);
    for (run, (outs, xs)) in runs.zip(row.columns.chunks(COHERENT_BATCH)).enumerate() {
        let x0 = run * COHERENT_BATCH;
        let n = outs.len();
        let lanes = samplers.iter_mut().zip(&mut camera_rays).take(n);
        for ((sampler, ray), &x) in lanes.zip(xs) {
            let (s, r) = camera_sample::<S>(&camera, scene.width, row.seed, x, row.y, row.pass);
            (*sampler, *ray) = (Some(s), r);
        }
        accel.intersect_coherent(&camera_rays[..n], &mut hits[..n]);
        for (i, out) in outs.iter_mut().enumerate() {
            let slot = x0 + i;
            let sampler = samplers[i]
                .as_mut()
                .expect("a sampler per pixel of the run");
            let visible = surfaces.as_deref_mut().map(|s| {
                s[slot] = SurfaceSample::MISS;
                &mut s[slot]
            });
            // A non-finite sample is passed on as it is: the film drops and counts it.
            *out = tracer.radiance_from(&camera_rays[i], hits[i], sampler, &mut rays, visible);
        }
    }
    rays
}
