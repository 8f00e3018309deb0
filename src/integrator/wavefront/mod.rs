//! The wavefront path loop: the paths of one batch (the pixels of a few consecutive rows
//! in one pass, [`batches`]) advance together, one stage at a time, each stage a loop
//! over the batch's live paths:
//!
//! camera rays → closest hits → surface points → `SampleLight` and its shadow rays →
//! shadow queries → roulette and `SampleBRDF` → extension queries → MIS weights of the
//! lights they hit, and the film.
//!
//! The ray queries of a stage go to the backend as one batch
//! ([`Accel::intersect_batch`], [`Accel::occluded_batch`]; camera rays as coherent
//! packets), and the paths that ended are compacted away between stages, so the arrays
//! (structure of arrays, [`paths::Paths`]) hold live paths only.
//!
//! Every stage calls the scalar loop's own functions ([`PathTracer::connect_light`],
//! [`PathTracer::scatter`], [`PathTracer::light_hit_weight`]), and each path draws its
//! numbers from its own sampler in the scalar loop's order, so where the backend answers
//! a batch as it answers single rays (obvhs, brute) the two loops give the same image bit
//! for bit; Embree's packet kernels may round a rare ray at a triangle edge differently
//! (`tests/wavefront.rs` checks both, for every strategy, sampler, roulette and layer).
//! A batch is a function of (its rows, pass) alone — the rows grouped by the image width
//! and, under adaptive sampling, by their active columns, which the film decides at
//! fixed passes — never of the thread,
//! so shards, merges and resumes keep their bits; the loop is recorded in the state with
//! the other image settings.
//!
//! [`Accel::intersect_batch`]: crate::accel::Accel::intersect_batch
//! [`Accel::occluded_batch`]: crate::accel::Accel::occluded_batch
#![forbid(unsafe_code)]

mod batch;
mod clock;
mod lanes;
mod paths;
mod shade;
mod shadows;

pub use batch::batches;
pub use clock::{Stage, StageClock, StageTimes};

use super::path::visible_surface;
use super::{PathTracer, RayCounts, camera_sample};
use crate::accel::COHERENT_BATCH;
use crate::film::SurfaceSample;
use crate::lanes::{F8, LANES, Real, with_widest_isa};
use crate::math::{Ray, Vec3};
use crate::sampler::Sampler;
use paths::Paths;
use shadows::Shadows;
use std::any::Any;
use std::cell::RefCell;

/// The arrays of one batch: its paths and shadow rays.
struct Scratch<S> {
    paths: Paths<S>,
    shadows: Shadows,
}

thread_local! {
    /// Each worker thread's arrays, kept from batch to batch so that a batch allocates
    /// nothing once they have grown (they are emptied first: a batch stays a function of
    /// its rows and pass alone).
    static SCRATCH: RefCell<Option<Box<dyn Any>>> = const { RefCell::new(None) };
}

/// Runs `f` on this thread's [`Scratch`] for samplers `S`, emptied (new if the thread
/// has none for `S`).
#[inline(always)]
fn with_scratch<S: 'static, R>(f: impl FnOnce(&mut Scratch<S>) -> R) -> R {
    let mut scratch = SCRATCH
        .with(|c| c.borrow_mut().take())
        .and_then(|b| b.downcast::<Scratch<S>>().ok())
        .unwrap_or_else(|| {
            Box::new(Scratch {
                paths: Paths::with_capacity(0),
                shadows: Shadows::default(),
            })
        });
    scratch.paths.clear();
    scratch.shadows.clear();
    let out = f(&mut scratch);
    SCRATCH.with(|c| *c.borrow_mut() = Some(scratch));
    out
}

/// Renders batches of rows with the wavefront loop over one [`PathTracer`]'s scene,
/// backend and settings.
pub struct Wavefront<'t, 'a> {
    tracer: &'t PathTracer<'a>,
}

impl<'t, 'a> Wavefront<'t, 'a> {
    /// The wavefront loop of `tracer`.
    pub fn new(tracer: &'t PathTracer<'a>) -> Self {
        Wavefront { tracer }
    }

    /// One radiance sample for each pixel of a batch in `pass`: of `rows`, each a film
    /// row `y` (0 = bottom) and the columns to render in it (all of them, or the pixels
    /// adaptive sampling keeps active), into `radiance` (one slot per column, row after
    /// row, in order); with `surfaces`, each pixel's first visible surface too
    /// ([`SurfaceSample::MISS`] where the camera ray misses). Returns the rays traced.
    ///
    /// The stages run compiled for the widest instruction set the lanes use on this
    /// machine ([`with_widest_isa`]); the image is the same bits on any.
    pub fn render_batch<S: Sampler + 'static, C: AsRef<[u32]>>(
        &self,
        rows: &[(u32, C)],
        pass: u32,
        seed: u64,
        radiance: &mut [Vec3],
        surfaces: Option<&mut [SurfaceSample]>,
    ) -> RayCounts {
        with_widest_isa(
            #[inline(always)]
            || self.render_batch_stages::<S, C>(&mut (), rows, pass, seed, radiance, surfaces),
        )
    }

    /// [`Self::render_batch`] without layers, its stages timed into `times` (for
    /// `pathlight bench`; the image is the same).
    pub fn render_batch_timed<S: Sampler + 'static, C: AsRef<[u32]>>(
        &self,
        rows: &[(u32, C)],
        pass: u32,
        seed: u64,
        radiance: &mut [Vec3],
        times: &mut StageTimes,
    ) -> RayCounts {
        with_widest_isa(
            #[inline(always)]
            || self.render_batch_stages::<S, C>(times, rows, pass, seed, radiance, None),
        )
    }

    /// [`Self::render_batch`], the stages, reporting to `clock`, in this thread's arrays.
    #[inline(always)]
    fn render_batch_stages<S: Sampler + 'static, C: AsRef<[u32]>>(
        &self,
        clock: &mut impl StageClock,
        rows: &[(u32, C)],
        pass: u32,
        seed: u64,
        radiance: &mut [Vec3],
        surfaces: Option<&mut [SurfaceSample]>,
    ) -> RayCounts {
        with_scratch(
            #[inline(always)]
            |scratch: &mut Scratch<S>| {
                self.render_batch_in(scratch, clock, rows, pass, seed, radiance, surfaces)
            },
        )
    }

    /// [`Self::render_batch_stages`] in the arrays of `scratch` (empty).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn render_batch_in<S: Sampler, C: AsRef<[u32]>>(
        &self,
        scratch: &mut Scratch<S>,
        clock: &mut impl StageClock,
        rows: &[(u32, C)],
        pass: u32,
        seed: u64,
        radiance: &mut [Vec3],
        mut surfaces: Option<&mut [SurfaceSample]>,
    ) -> RayCounts {
        let t = self.tracer;
        let scene = t.scene;
        let mut counts = RayCounts::default();
        let n = radiance.len();
        let columns = rows.iter().map(|(_, c)| c.as_ref().len()).sum::<usize>();
        assert_eq!(columns, n, "a radiance slot per column");
        let Scratch { paths, shadows } = scratch;
        clock.start();

        // Camera rays, and their closest hits in coherent packets.
        let camera = scene.camera.raster(scene.width, scene.height);
        // Row by row, eight pixels at a time: their samplers' jitter and their rays in
        // lanes (the numbers and rays of `camera_sample`), the rest one at a time.
        for (y, columns) in rows {
            let (y, columns) = (*y, columns.as_ref());
            let full = columns.len() - columns.len() % LANES;
            for xs in columns[..full].chunks_exact(LANES) {
                let pixel = |j: usize| y as u64 * scene.width as u64 + xs[j] as u64;
                let mut samplers: [S; LANES] =
                    std::array::from_fn(|j| S::start(seed, pixel(j), pass as u64));
                let (u, v) = S::next_2d_x8(&mut samplers);
                let x = F8::from_fn(|j| xs[j] as f32);
                let dir = camera.dir_lanes(x, F8::splat(y as f32), u, v);
                paths.sampler.extend(samplers);
                for j in 0..LANES {
                    paths.pixel.push(paths.ray.len() as u32);
                    paths.ray.push(Ray::new(camera.eye(), dir.lane(j)));
                }
            }
            for &x in &columns[full..] {
                let (sampler, ray) = camera_sample::<S>(&camera, scene.width, seed, x, y, pass);
                paths.pixel.push(paths.ray.len() as u32);
                paths.sampler.push(sampler);
                paths.ray.push(ray);
            }
        }
        paths.fill_camera_paths();
        radiance.fill(Vec3::ZERO);
        for (rays, hits) in paths
            .ray
            .chunks(COHERENT_BATCH)
            .zip(paths.hit.chunks_mut(COHERENT_BATCH))
        {
            t.accel.intersect_coherent(rays, hits);
        }
        counts.primary += n as u64;
        clock.lap(Stage::Camera, n);

        // The first visible surfaces: lights seen directly, the surface layers. The paths
        // that go on are compacted as they are written (slot `k`, order kept).
        let mut k = 0;
        for i in 0..paths.len() {
            let (ray, x) = (paths.ray[i], paths.pixel[i] as usize);
            if let Some(s) = surfaces.as_deref_mut() {
                s[x] = SurfaceSample::MISS;
            }
            let Some(hit) = paths.hit[i] else {
                continue;
            };
            let p = scene.surface(&ray, &hit);
            let mat = scene.material_of(hit.geom);
            if let Some(s) = surfaces.as_deref_mut() {
                s[x] = visible_surface(mat, &p, &ray, hit.t);
            }
            if let Some(le) = mat.emission {
                radiance[x] = le;
                continue;
            }
            if t.max_depth == 0 {
                continue;
            }
            let w = paths.w.get(i);
            paths.keep_surface_path(i, k);
            let w = match t.medium(&p, hit.t * ray.dir.length()) {
                Some(a) => w * a,
                None => w,
            };
            paths.w.set(k, w);
            paths.bounce[k] = 0;
            paths.set_point(k, &p, -ray.dir.normalize());
            k += 1;
        }
        paths.truncate(k);
        clock.lap(Stage::FirstSurface, n);

        while paths.len() > 0 {
            let live = paths.len();
            self.shade(paths, shadows, &mut counts);
            clock.lap(Stage::Shade, live);
            self.trace_shadows(shadows, radiance, &mut counts);
            clock.lap(Stage::Shadows, shadows.len);
            paths.compact_rays();
            clock.lap(Stage::Compact, live);
            let rays = paths.len();
            t.accel.intersect_batch(&paths.ray, &mut paths.hit);
            counts.bounce += rays as u64;
            clock.lap(Stage::Extension, rays);
            self.next_surfaces(paths, radiance);
            clock.lap(Stage::NextSurface, rays);
        }
        counts
    }

    /// Where the extension rays landed: the MIS-weighted light of the emitters they hit
    /// (those paths end), and the next surface points of the others, compacted as they
    /// are written (slot `k`, order kept). A path at its last scattering event
    /// (`--max-depth`) ends without its surface point.
    #[inline(always)]
    fn next_surfaces<S: Sampler>(&self, paths: &mut Paths<S>, radiance: &mut [Vec3]) {
        let t = self.tracer;
        let mut k = 0;
        for i in 0..paths.len() {
            let Some(hit) = paths.hit[i] else {
                continue;
            };
            let mat = t.scene.material_of(hit.geom);
            if let Some(le) = mat.emission {
                let weight = t.light_hit_weight(hit.geom, paths.from.get(i), paths.pdf_brdf[i]);
                radiance[paths.pixel[i] as usize] += paths.w.get(i) * weight * le;
                continue;
            }
            // The scattering at this vertex would be event `bounce + 1`.
            let bounce = paths.bounce[i] + 1;
            if bounce >= t.max_depth {
                continue;
            }
            let (ray, w) = (paths.ray[i], paths.w.get(i));
            let p = t.scene.surface(&ray, &hit);
            paths.keep_surface_path(i, k);
            let w = match t.medium(&p, hit.t * ray.dir.length()) {
                Some(a) => w * a,
                None => w,
            };
            paths.w.set(k, w);
            paths.set_point(k, &p, -ray.dir);
            paths.bounce[k] = bounce;
            k += 1;
        }
        paths.truncate(k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::{self, BackendKind};
    use crate::integrator::{Roulette, Strategy};
    use crate::sampler::SobolSampler;
    use crate::scene::{bundled_test_scene, load_scene};

    /// The stages compiled for the build's baseline (SSE2 on x86-64) and as
    /// [`Wavefront::render_batch`] runs them ([`with_widest_isa`]: AVX2 where the CPU has
    /// it) give the same bits, batch by batch (three rows each, the last row's columns
    /// cut so that the lanes' remainder is taken), on a diffuse and a glossy scene.
    #[test]
    fn every_instruction_set_gives_the_same_rows() {
        let glossy = load_scene(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scenes/glossy.scn"
        )))
        .unwrap()
        .scene;
        for mut scene in [bundled_test_scene().scene, glossy] {
            (scene.width, scene.height) = (48, 36);
            let accel = accel::build(BackendKind::Obvhs, &scene).unwrap();
            for strategy in [Strategy::Mis, Strategy::Explicit] {
                let tracer =
                    PathTracer::new(&scene, accel.as_ref(), strategy, Roulette::Throughput);
                let wavefront = Wavefront::new(&tracer);
                let mut rays = 0;
                for pass in 0..2 {
                    for y in (0..scene.height - 2).step_by(5) {
                        let xs: Vec<u32> = (0..scene.width).collect();
                        let rows = [(y, &xs[..]), (y + 1, &xs[..]), (y + 2, &xs[3..])];
                        let w = 3 * xs.len() - 3;
                        let (mut a, mut b) = (vec![Vec3::ZERO; w], vec![Vec3::ZERO; w]);
                        let ca =
                            wavefront.render_batch::<SobolSampler, _>(&rows, pass, 3, &mut a, None);
                        let cb = wavefront.render_batch_stages::<SobolSampler, _>(
                            &mut (),
                            &rows,
                            pass,
                            3,
                            &mut b,
                            None,
                        );
                        let bits = |v: &[Vec3]| -> Vec<u32> {
                            v.iter()
                                .flat_map(|c| c.to_array().map(f32::to_bits))
                                .collect()
                        };
                        let differ = bits(&a).iter().zip(bits(&b)).position(|(p, q)| *p != q);
                        assert_eq!(differ, None, "row {y} pass {pass} {strategy:?}: channel");
                        assert_eq!(ca, cb);
                        rays += ca.bounce;
                    }
                }
                assert!(rays > 1000, "the rows traced paths ({rays} extension rays)");
            }
        }
    }
}
