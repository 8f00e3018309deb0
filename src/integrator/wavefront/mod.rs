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

mod clock;
mod lanes;
mod paths;

pub use clock::{Stage, StageClock, StageTimes};

use super::path::{Scatter, visible_surface};
use super::{PathTracer, RayCounts, Strategy, camera_sample};
use crate::accel::COHERENT_BATCH;
use crate::film::SurfaceSample;
use crate::lanes::{F8, LANES, Real, V3, with_widest_isa};
use crate::material::{Brdf, BrdfLanes, ExpLobeLanes, GgxLanes, LobeLanes, SurfaceBrdf};
use crate::math::{Ray, Vec3};
use crate::sampler::Sampler;
use paths::Paths;
use std::any::Any;
use std::cell::RefCell;

/// The shadow rays of one light stage, and what each adds when it is clear.
#[derive(Default)]
struct Shadows {
    ray: Vec<Ray>,
    except: Vec<u32>,
    /// The contribution, path weight included.
    value: Vec<Vec3>,
    pixel: Vec<u32>,
    occluded: Vec<bool>,
    /// The connections written by the last shading stage: entries `0..len` of `ray`,
    /// `except`, `value` and `pixel` (the arrays only grow; what lies past `len` is stale
    /// and never read).
    len: usize,
}

impl Shadows {
    /// Empties the list and makes room for the connections of `paths` paths (one at
    /// most each) and a run of [`LANES`] past them, which [`Shadows::push_lanes`] writes
    /// whole. The arrays grow to that and are never cut, so a stage writes no
    /// placeholders once they have grown.
    fn reserve(&mut self, paths: usize) {
        let n = paths + LANES;
        if self.ray.len() < n {
            self.ray.resize(n, Ray::new(Vec3::ZERO, Vec3::ZERO));
            self.except.resize(n, 0);
            self.value.resize(n, Vec3::ZERO);
            self.pixel.resize(n, 0);
        }
        self.len = 0;
    }

    /// Appends the valid lanes of `links`, made by paths of weights `w` adding to pixels
    /// `pixel`: every lane is written at the end, each valid one moving the end past it,
    /// so no branch depends on which lanes are valid.
    #[inline(always)]
    fn push_lanes(&mut self, links: &lanes::LinkLanes, w: V3<F8>, pixel: &[u32]) {
        let end = self.len;
        let (ray, except) = (
            &mut self.ray[end..end + LANES],
            &mut self.except[end..end + LANES],
        );
        let (value, px) = (
            &mut self.value[end..end + LANES],
            &mut self.pixel[end..end + LANES],
        );
        let v = w * links.value;
        let mut j = 0;
        for (k, &pixel) in pixel.iter().enumerate().take(LANES) {
            ray[j] = links.shadow(k);
            except[j] = links.light_shape.0[k];
            value[j] = v.lane(k);
            px[j] = pixel;
            j += (links.valid.0[k] & 1) as usize;
        }
        self.len += j;
    }

    /// Appends one connection.
    fn push(&mut self, ray: Ray, except: u32, value: Vec3, pixel: u32) {
        let end = self.len;
        self.ray[end] = ray;
        self.except[end] = except;
        self.value[end] = value;
        self.pixel[end] = pixel;
        self.len += 1;
    }

    /// No connections.
    fn clear(&mut self) {
        self.len = 0;
    }
}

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

/// The most paths a batch aims at: consecutive rows are grouped until they hold at least
/// this many pixels, or a 32nd of the pass's pixels where that is fewer ([`batches`]).
/// Batches of a few rows fill the lanes and packets better than one row does and spread
/// the per-batch cost. Against one row per batch, one thread, callgrind: the dwarf
/// close-up (`tests/peer/dwarf-closeup.scn`, rows of 120, 16 passes) 2667.9 M → 2610.3 M
/// instructions (−2.2 %), the bundled scene at 80×60 (4 passes) 226.1 M → 220.1 M
/// (−2.7 %); CPU time, fastest of 5 interleaved: the close-up's 128 passes 2.29 → 2.18 s,
/// the bundled scene's 16 at 400×300 1.71 → 1.67 s. 2048 saved 0.5 % more instructions
/// than 512.
pub const BATCH_PATHS: usize = 512;

/// The fewest batches a pass is cut into where it has the pixels: a pass ends when its
/// last batch does, so with at least this many the threads of a workstation wait little
/// for each other at the pass's end, and adaptive sampling's last active pixels still
/// spread over them. (The dwarf close-up, 120×120, gets batches of four rows. Its 128
/// passes at 2 threads, wall time, 5 runs interleaved: 0.91–0.92 s with batches of one
/// row, 0.89 s of two (a 64th of the pass), 0.87 s of four (a 32nd), 0.86–0.87 s of five
/// (512 alone).) It costs small images some of the wider batches' gain: the bundled scene
/// at 80×60, 4 passes, 223.3 M instructions with batches of two rows against 220.1 M with
/// seven (512 alone), callgrind.
pub const MIN_BATCHES: usize = 32;

/// The batches of one pass: `rows` (film row, its columns), in order, cut into runs of
/// consecutive entries holding at least `min(BATCH_PATHS, pixels / MIN_BATCHES)` columns
/// each (at least one; the last run may hold fewer). A function of `rows` alone — of the
/// image size and, under adaptive sampling, of the active pixels — never of the thread
/// count, so an image keeps its bits on any number of threads.
pub fn batches<T: AsRef<[u32]>>(rows: &[(u32, T)]) -> Vec<std::ops::Range<usize>> {
    let pixels: usize = rows.iter().map(|(_, c)| c.as_ref().len()).sum();
    let size = (pixels / MIN_BATCHES).clamp(1, BATCH_PATHS);
    let mut out = Vec::new();
    let (mut start, mut paths) = (0, 0);
    for (i, (_, columns)) in rows.iter().enumerate() {
        paths += columns.as_ref().len();
        if paths >= size {
            out.push(start..i + 1);
            (start, paths) = (i + 1, 0);
        }
    }
    if start < rows.len() {
        out.push(start..rows.len());
    }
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
            paths.brdf[k] = t.brdf_at(&p);
            let w = match t.medium(&p, hit.t * ray.dir.length()) {
                Some(a) => w * a,
                None => w,
            };
            paths.w.set(k, w);
            paths.bounce[k] = 0;
            paths.set_point(k, &p);
            paths.wo.set(k, -ray.dir.normalize());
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

    /// At every path's surface point, `SampleLight` and its shadow ray, then Russian
    /// roulette and `SampleBRDF`: the shadow rays to trace and the extension rays of the
    /// paths that go on. Eight paths at a time in lanes ([`lanes::connect_light`],
    /// [`lanes::scatter`]), loaded once for both (eight with Beckmann or Phong lobes in
    /// a copy of their own, [`Self::shade_exp_lobes`]); eight with glass among them, and
    /// the rest, path by path.
    #[inline(always)]
    fn shade<S: Sampler>(
        &self,
        paths: &mut Paths<S>,
        shadows: &mut Shadows,
        counts: &mut RayCounts,
    ) {
        shadows.reserve(paths.len());
        let mut done = 0;
        while done + LANES <= paths.len() {
            let r = done..done + LANES;
            let at = paths.surface_lanes(done);
            let w = paths.w.lanes(done);
            let surfaces: &[SurfaceBrdf; LANES] = paths.brdf[r.clone()].try_into().unwrap();
            let brdf = BrdfLanes::<GgxLanes>::gather(surfaces);
            let samplers: &mut [S; LANES] = (&mut paths.sampler[r.clone()]).try_into().unwrap();
            // Glass connects through its surface too, and not at all when smooth: path by
            // path.
            let glass = surfaces.iter().any(|b| b.transmits());
            if brdf.is_none()
                && !glass
                && let Some(other) = BrdfLanes::<ExpLobeLanes>::gather(surfaces)
            {
                self.shade_exp_lobes(paths, done, &other, shadows, counts);
                done += LANES;
                continue;
            }
            let links = if glass {
                None
            } else {
                self.connect_lanes(&at, surfaces, brdf.as_ref(), samplers)
            };
            match links {
                Some(links) => shadows.push_lanes(&links, w, &paths.pixel[r.clone()]),
                None => {
                    for i in r.clone() {
                        self.connect_one(paths, i, shadows);
                    }
                }
            }
            let Some(brdf) = brdf else {
                for i in r {
                    self.scatter_one(paths, i, counts);
                }
                done += LANES;
                continue;
            };
            let bounce = &paths.bounce[r.clone()];
            let samplers: &mut [S; LANES] = (&mut paths.sampler[r.clone()]).try_into().unwrap();
            let sc = lanes::scatter(self.tracer, &at, &brdf, bounce, w, samplers);
            paths.write_scatter(done, &at, w, &sc, counts);
            done += LANES;
        }
        for i in done..paths.len() {
            self.connect_one(paths, i, shadows);
            self.scatter_one(paths, i, counts);
        }
    }

    /// [`Self::shade`]'s eight paths from `i` whose glossy lobes are Beckmann's or
    /// Phong's (`brdf`), in lanes: `SampleLight`, roulette and `SampleBRDF` as for GGX's,
    /// out of line (compiled for AVX2 where the CPU has it), so that the GGX lanes'
    /// copy, the default's, stays as small as it was. (Inlined beside them, the two lobes
    /// cost the bundled scene 2 % of its instructions.)
    #[inline(never)]
    fn shade_exp_lobes<S: Sampler>(
        &self,
        paths: &mut Paths<S>,
        i: usize,
        brdf: &BrdfLanes<ExpLobeLanes>,
        shadows: &mut Shadows,
        counts: &mut RayCounts,
    ) {
        with_widest_isa(
            #[inline(always)]
            || {
                let r = i..i + LANES;
                let at = paths.surface_lanes(i);
                let w = paths.w.lanes(i);
                let surfaces: &[SurfaceBrdf; LANES] = paths.brdf[r.clone()].try_into().unwrap();
                let samplers: &mut [S; LANES] = (&mut paths.sampler[r.clone()]).try_into().unwrap();
                if let Some(links) = self.connect_lanes(&at, surfaces, Some(brdf), samplers) {
                    shadows.push_lanes(&links, w, &paths.pixel[r.clone()]);
                }
                let bounce = &paths.bounce[r.clone()];
                let samplers: &mut [S; LANES] = (&mut paths.sampler[r.clone()]).try_into().unwrap();
                let sc = lanes::scatter(self.tracer, &at, brdf, bounce, w, samplers);
                paths.write_scatter(i, &at, w, &sc, counts);
            },
        )
    }

    /// `SampleLight` for eight paths in lanes ([`lanes::connect_light`], of the
    /// strategy's kind); `None` where there is none to make (implicit paths, no lights),
    /// no number drawn.
    #[inline(always)]
    fn connect_lanes<S: Sampler, L: LobeLanes>(
        &self,
        at: &lanes::SurfaceLanes,
        surfaces: &[SurfaceBrdf; LANES],
        brdf: Option<&BrdfLanes<L>>,
        samplers: &mut [S; LANES],
    ) -> Option<lanes::LinkLanes> {
        let t = self.tracer;
        match t.strategy {
            Strategy::Mis => lanes::connect_light::<S, _, false>(t, at, surfaces, brdf, samplers),
            Strategy::Explicit => {
                lanes::connect_light::<S, _, true>(t, at, surfaces, brdf, samplers)
            }
            Strategy::Implicit => None,
        }
    }

    /// `SampleLight` for path `i` alone.
    #[inline(always)]
    fn connect_one<S: Sampler>(&self, paths: &mut Paths<S>, i: usize, shadows: &mut Shadows) {
        let link = self.tracer.connect_light(
            &paths.point(i),
            paths.wo.get(i),
            &paths.brdf[i],
            &mut paths.sampler[i],
        );
        if let Some(link) = link {
            shadows.push(
                link.shadow,
                link.light_shape,
                paths.w.get(i) * link.value,
                paths.pixel[i],
            );
        }
    }

    /// The shadow queries, and the light of the connections that are clear.
    #[inline(always)]
    fn trace_shadows(&self, shadows: &mut Shadows, radiance: &mut [Vec3], counts: &mut RayCounts) {
        let n = shadows.len;
        shadows.occluded.resize(n, false);
        self.tracer.accel.occluded_batch(
            &shadows.ray[..n],
            &shadows.except[..n],
            &mut shadows.occluded,
        );
        counts.shadow += n as u64;
        for i in 0..n {
            if !shadows.occluded[i] {
                radiance[shadows.pixel[i] as usize] += shadows.value[i];
            }
        }
    }

    /// Russian roulette and `SampleBRDF` for path `i` alone.
    #[inline(always)]
    fn scatter_one<S: Sampler>(&self, paths: &mut Paths<S>, i: usize, counts: &mut RayCounts) {
        {
            let p = paths.point(i);
            let w = paths.w.get(i);
            let scatter = self.tracer.scatter(
                &p,
                paths.wo.get(i),
                &paths.brdf[i],
                paths.bounce[i],
                w,
                &mut paths.sampler[i],
            );
            match scatter {
                Scatter::Absorbed => paths.alive[i] = false,
                Scatter::BelowSurface => {
                    counts.below_surface += 1;
                    paths.alive[i] = false;
                }
                Scatter::Extend {
                    ray,
                    weight,
                    pdf_brdf,
                } => {
                    paths.w.set(i, w * weight);
                    paths.from.set(i, p.p);
                    paths.ray[i] = ray;
                    paths.pdf_brdf[i] = pdf_brdf;
                }
            }
        }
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
            paths.brdf[k] = t.brdf_at(&p);
            let w = match t.medium(&p, hit.t * ray.dir.length()) {
                Some(a) => w * a,
                None => w,
            };
            paths.w.set(k, w);
            paths.set_point(k, &p);
            paths.wo.set(k, -ray.dir);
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

    /// Rows are grouped in order until a batch holds [`BATCH_PATHS`] columns (or a
    /// [`MIN_BATCHES`]th of the pass's, where that is fewer); the last batch takes what
    /// is left, and a row wider than that is a batch alone.
    #[test]
    fn batches_group_consecutive_rows_to_the_batch_size() {
        let rows = |widths: &[u32]| -> Vec<(u32, Vec<u32>)> {
            widths
                .iter()
                .enumerate()
                .map(|(y, &w)| (y as u32, (0..w).collect()))
                .collect()
        };
        assert_eq!((BATCH_PATHS, MIN_BATCHES), (512, 32));
        // A large pass: batches of 512.
        let mut widths = vec![120, 120, 120, 120, 600, 10, 502, 3];
        widths.resize(widths.len() + 32, 512);
        let b = batches(&rows(&widths));
        assert_eq!(b[..3], [0..5, 5..7, 7..9]);
        assert_eq!(b.len(), 3 + 31);
        // A small one (adaptive sampling's last pixels, say): 32 batches where it can.
        let small: Vec<_> = (0..33)
            .map(|i| 6 * i..6 * i + 6)
            .chain(std::iter::once(198..200))
            .collect();
        assert_eq!(batches(&rows(&[1; 200])), small);
        assert_eq!(batches(&rows(&[2, 0, 1])), vec![0..1, 1..3]);
        assert_eq!(
            batches::<Vec<u32>>(&[]),
            Vec::<std::ops::Range<usize>>::new()
        );
    }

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
