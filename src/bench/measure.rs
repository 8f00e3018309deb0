//! Timing: replaying recorded rays against a backend, and timing render passes.
//!
//! Every measurement is repeated and the fastest repetition kept: on a shared machine
//! other work only ever makes a run slower, so the minimum is the best estimate of what
//! the code itself costs. Backends are measured alternately within each repetition so a
//! burst of outside load hits both alike.
//!
//! Single-thread measurements also read the thread's on-CPU time
//! (`CLOCK_THREAD_CPUTIME_ID`, through the `cpu-time` crate): when other processes
//! compete for the cores, wall time includes the time the thread waited for a core,
//! on-CPU time does not. On an idle machine the two agree. (`/proc/thread-self/schedstat`,
//! used before, is only brought up to date at scheduler ticks — 4 ms here — which
//! quantised the ~8–16 ms occlusion replays to 11.2 / 7.5 / 5.6 Mray/s.) The per-thread
//! totals of a parallel render still come from `/proc/self/task/*/schedstat`, with the
//! same 4 ms granularity per thread, over renders that last hundreds of milliseconds.

use super::record::{Batch, RecordedRays};
use crate::accel::Accel;
use crate::film::Film;
use crate::integrator::{PathLoop, PathTracer, RayCounts, StageTimes, Strategy, Wavefront};
use crate::math::Ray;
use crate::render::{self, Control, PassReport, RenderSettings};
use crate::sampler::{Sampler, SobolSampler};
use crate::scene::Scene;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Rays per second in millions.
pub fn mrays(rays: usize, time: Duration) -> f64 {
    rays as f64 / time.as_secs_f64().max(1e-12) / 1e6
}

/// Nanoseconds per ray.
pub fn ns_per_ray(rays: usize, time: Duration) -> f64 {
    time.as_secs_f64() * 1e9 / rays.max(1) as f64
}

/// Wall time and on-CPU time of one piece of work (or the fastest of several).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Times {
    /// Elapsed wall-clock time.
    pub wall: Duration,
    /// Time the thread was running; `None` when the kernel does not report it.
    pub cpu: Option<Duration>,
}

impl Times {
    /// Nothing measured yet: the identity of [`Times::min`].
    pub const NONE: Times = Times {
        wall: Duration::MAX,
        cpu: Some(Duration::MAX),
    };

    /// The faster of two measurements, per clock.
    pub fn min(self, o: Times) -> Times {
        Times {
            wall: self.wall.min(o.wall),
            cpu: self.cpu.zip(o.cpu).map(|(a, b)| a.min(b)),
        }
    }

    /// On-CPU time where known, else wall time.
    pub fn best(&self) -> Duration {
        self.cpu.unwrap_or(self.wall)
    }
}

/// The calling thread's on-CPU time so far, if the kernel reports it.
pub fn thread_cpu() -> Option<Duration> {
    cpu_time::ThreadTime::try_now()
        .ok()
        .map(|t| t.as_duration())
}

/// On-CPU nanoseconds of every live thread of this process, by thread id.
pub fn cpu_snapshot() -> Option<Vec<(u64, u64)>> {
    let mut out = Vec::new();
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let path = task.ok()?.path();
        let Some(tid) = path.file_name().and_then(|n| n.to_str()?.parse().ok()) else {
            continue;
        };
        // A thread may end between listing and reading: skip it.
        if let Ok(s) = std::fs::read_to_string(path.join("schedstat")) {
            out.push((tid, s.split_whitespace().next()?.parse().ok()?));
        }
    }
    Some(out)
}

/// On-CPU time the process's threads spent since `before` (a [`cpu_snapshot`]).
/// Threads that ended meanwhile (an earlier pool winding down) are left out rather
/// than subtracted; threads that started meanwhile count in full.
pub fn cpu_since(before: &[(u64, u64)]) -> Option<Duration> {
    let now = cpu_snapshot()?;
    let ns = now
        .iter()
        .map(|&(tid, t)| {
            let t0 = before.iter().find(|b| b.0 == tid).map_or(0, |b| b.1);
            t.saturating_sub(t0)
        })
        .sum();
    Some(Duration::from_nanos(ns))
}

/// Runs `f` on the calling thread and measures it.
pub fn timed<R>(f: impl FnOnce() -> R) -> (R, Times) {
    let (c0, t0) = (thread_cpu(), Instant::now());
    let r = f();
    let wall = t0.elapsed();
    let cpu = c0.zip(thread_cpu()).map(|(a, b)| b.saturating_sub(a));
    (r, Times { wall, cpu })
}

/// Traces every ray as a closest-hit query on the calling thread; returns the wall time.
pub fn time_closest(accel: &dyn Accel, rays: &[Ray]) -> Duration {
    let t0 = Instant::now();
    let mut hits = 0usize;
    for r in rays {
        hits += accel.intersect(black_box(r)).is_some() as usize;
    }
    black_box(hits);
    t0.elapsed()
}

/// Traces every ray as an occlusion query on the calling thread; returns the wall time.
pub fn time_occluded(accel: &dyn Accel, rays: &[Ray]) -> Duration {
    let t0 = Instant::now();
    let mut blocked = 0usize;
    for r in rays {
        blocked += accel.occluded(black_box(r)) as usize;
    }
    black_box(blocked);
    t0.elapsed()
}

/// Traces every ray as an occlusion query, skipping the shape recorded with it (as the
/// render did, [`Accel::occluded_except`]), on the calling thread; returns the wall time.
pub fn time_occluded_except(accel: &dyn Accel, rays: &[Ray], except: &[Option<u32>]) -> Duration {
    let t0 = Instant::now();
    let mut blocked = 0usize;
    for (r, e) in rays.iter().zip(except) {
        let r = black_box(r);
        blocked += match e {
            Some(g) => accel.occluded_except(r, *g),
            None => accel.occluded(r),
        } as usize;
    }
    black_box(blocked);
    t0.elapsed()
}

/// Replays the closest-hit queries as the render asked them (`batches`: camera packets,
/// batches of independent rays, single rays) on the calling thread; returns the wall
/// time.
pub fn time_closest_batched(accel: &dyn Accel, rays: &[Ray], batches: &[Batch]) -> Duration {
    let mut hits = vec![None; batches.iter().map(|b| b.len).max().unwrap_or(0)];
    let t0 = Instant::now();
    let mut start = 0;
    for b in batches {
        let (r, h) = (black_box(&rays[start..start + b.len]), &mut hits[..b.len]);
        match b {
            Batch { len: 1, .. } => h[0] = accel.intersect(&r[0]),
            Batch { coherent: true, .. } => accel.intersect_coherent(r, h),
            _ => accel.intersect_batch(r, h),
        }
        black_box(&hits);
        start += b.len;
    }
    t0.elapsed()
}

/// Replays the occlusion queries as the render asked them (`batches`), each skipping
/// the shape recorded with it, on the calling thread; returns the wall time.
pub fn time_occluded_batched(
    accel: &dyn Accel,
    rays: &[Ray],
    except: &[Option<u32>],
    batches: &[Batch],
) -> Duration {
    // A batched query always names its light (`Accel::occluded_batch`).
    let shapes: Vec<u32> = except.iter().map(|e| e.unwrap_or(u32::MAX)).collect();
    let mut out = vec![false; batches.iter().map(|b| b.len).max().unwrap_or(0)];
    let t0 = Instant::now();
    let mut start = 0;
    for b in batches {
        let r = black_box(&rays[start..start + b.len]);
        if b.len == 1 {
            out[0] = match except[start] {
                Some(g) => accel.occluded_except(&r[0], g),
                None => accel.occluded(&r[0]),
            };
        } else {
            accel.occluded_batch(r, &shapes[start..start + b.len], &mut out[..b.len]);
        }
        black_box(&out);
        start += b.len;
    }
    t0.elapsed()
}

/// The fastest replay of a recorded mix on one backend.
#[derive(Clone, Copy, Debug)]
pub struct Replay {
    /// Rays replayed as closest-hit queries.
    pub closest_rays: usize,
    /// Rays replayed as occlusion queries.
    pub occlusion_rays: usize,
    /// Fastest time for all closest-hit queries.
    pub closest: Times,
    /// Fastest time for all occlusion queries.
    pub occlusion: Times,
    /// Fastest time for all closest-hit queries asked in the render's batches.
    pub closest_batched: Times,
    /// Fastest time for all occlusion queries asked in the render's batches.
    pub occlusion_batched: Times,
}

impl Replay {
    /// Closest-hit Mray/s (on-CPU time where known).
    pub fn closest_mrays(&self) -> f64 {
        mrays(self.closest_rays, self.closest.best())
    }

    /// Occlusion Mray/s (on-CPU time where known).
    pub fn occlusion_mrays(&self) -> f64 {
        mrays(self.occlusion_rays, self.occlusion.best())
    }

    /// Mray/s over the whole mix (both kinds, in the proportion the render traced them),
    /// on-CPU time where known.
    pub fn mix_mrays(&self) -> f64 {
        mrays(self.rays(), self.closest.best() + self.occlusion.best())
    }

    /// Mray/s over the whole mix by wall time.
    pub fn mix_mrays_wall(&self) -> f64 {
        mrays(self.rays(), self.closest.wall + self.occlusion.wall)
    }

    /// Nanoseconds per ray over the whole mix (on-CPU time where known).
    pub fn mix_ns(&self) -> f64 {
        ns_per_ray(self.rays(), self.closest.best() + self.occlusion.best())
    }

    /// Mray/s over the whole mix asked in the render's batches, on-CPU time where known.
    pub fn batched_mrays(&self) -> f64 {
        mrays(
            self.rays(),
            self.closest_batched.best() + self.occlusion_batched.best(),
        )
    }

    fn rays(&self) -> usize {
        self.closest_rays + self.occlusion_rays
    }

    /// The faster of two replays of the same rays, per query kind and clock.
    pub fn min(self, o: Replay) -> Replay {
        Replay {
            closest: self.closest.min(o.closest),
            occlusion: self.occlusion.min(o.occlusion),
            closest_batched: self.closest_batched.min(o.closest_batched),
            occlusion_batched: self.occlusion_batched.min(o.occlusion_batched),
            ..self
        }
    }
}

/// Replays `rays` on every backend `reps` times (at least once), alternating backends,
/// and keeps each backend's fastest closest-hit and occlusion times.
pub fn replay(accels: &[&dyn Accel], rays: &RecordedRays, reps: u32) -> Vec<Replay> {
    let mut out: Vec<Replay> = accels
        .iter()
        .map(|_| Replay {
            closest_rays: rays.closest.len(),
            occlusion_rays: rays.occlusion.len(),
            closest: Times::NONE,
            occlusion: Times::NONE,
            closest_batched: Times::NONE,
            occlusion_batched: Times::NONE,
        })
        .collect();
    for _ in 0..reps.max(1) {
        for (accel, r) in accels.iter().zip(out.iter_mut()) {
            let (_, t) = timed(|| time_closest(*accel, &rays.closest));
            r.closest = r.closest.min(t);
            let (_, t) =
                timed(|| time_occluded_except(*accel, &rays.occlusion, &rays.occlusion_except));
            r.occlusion = r.occlusion.min(t);
            let (_, t) =
                timed(|| time_closest_batched(*accel, &rays.closest, &rays.closest_batches));
            r.closest_batched = r.closest_batched.min(t);
            let (_, t) = timed(|| {
                time_occluded_batched(
                    *accel,
                    &rays.occlusion,
                    &rays.occlusion_except,
                    &rays.occlusion_batches,
                )
            });
            r.occlusion_batched = r.occlusion_batched.min(t);
        }
    }
    out
}

/// The fastest of several renders of the same passes.
#[derive(Clone, Copy, Debug)]
pub struct RenderTiming {
    /// Passes per render.
    pub passes: u32,
    /// Worker threads.
    pub threads: usize,
    /// Rays one render traced.
    pub rays: RayCounts,
    /// Sum of the pass times of the fastest render (wall), and on one thread the
    /// worker's on-CPU time over the same passes.
    pub time: Times,
    /// The least on-CPU time of all the process's threads over one render (any thread
    /// count): the work, whatever the cores were doing otherwise.
    pub work: Option<Duration>,
}

impl RenderTiming {
    /// The render's own ray rate: rays traced ÷ time of its passes (on-CPU time where
    /// known, i.e. on one thread).
    pub fn mrays(&self) -> f64 {
        mrays(self.rays.total() as usize, self.time.best())
    }

    /// The render's own ray rate by wall time.
    pub fn mrays_wall(&self) -> f64 {
        mrays(self.rays.total() as usize, self.time.wall)
    }

    /// Passes per second by wall time.
    pub fn passes_per_sec(&self) -> f64 {
        self.passes as f64 / self.time.wall.as_secs_f64().max(1e-12)
    }
}

/// Renders `passes` passes of `scene` through each backend on a pool of `threads`
/// threads, `reps` times (at least once), alternating backends; keeps the fastest.
#[allow(clippy::too_many_arguments)]
pub fn time_renders(
    scene: &Scene,
    accels: &[&dyn Accel],
    strategy: Strategy,
    path_loop: PathLoop,
    passes: u32,
    seed: u64,
    threads: usize,
    reps: u32,
) -> Result<Vec<RenderTiming>, rayon::ThreadPoolBuildError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let settings = RenderSettings {
        path_loop,
        ..RenderSettings::new(strategy, Some(passes), seed)
    };
    let mut out: Vec<RenderTiming> = accels
        .iter()
        .map(|_| RenderTiming {
            passes,
            threads,
            rays: RayCounts::default(),
            time: Times::NONE,
            work: Some(Duration::MAX),
        })
        .collect();
    for _ in 0..reps.max(1) {
        for (accel, timing) in accels.iter().zip(out.iter_mut()) {
            let mut wall = Duration::ZERO;
            // With one thread every pass runs on the worker that runs the observer, so
            // its on-CPU clock read at the last pass covers the whole render.
            let mut cpu_end = None;
            let mut observer = |_: &Film, r: &PassReport| {
                wall += r.pass_time;
                cpu_end = thread_cpu();
                Control::Continue
            };
            let work0 = cpu_snapshot();
            let (result, cpu) = pool.install(|| {
                let start = thread_cpu();
                let out = render::render(scene, *accel, &settings, &mut observer);
                (out, start)
            });
            let work = work0.and_then(|w| cpu_since(&w));
            timing.work = timing.work.zip(work).map(|(a, b)| a.min(b));
            let cpu = match (threads, cpu, cpu_end) {
                (1, Some(a), Some(b)) => Some(b.saturating_sub(a)),
                _ => None,
            };
            let t = Times { wall, cpu };
            if t.best() < timing.time.best() {
                timing.rays = result.rays;
            }
            timing.time = timing.time.min(t);
        }
    }
    Ok(out)
}

/// The wavefront's stages, timed on the calling thread over `passes` passes of every row
/// of `scene` (the default settings for `strategy`, the Sobol sampler): what each stage
/// costs per path.
pub fn stage_profile(
    scene: &Scene,
    accel: &dyn Accel,
    strategy: Strategy,
    passes: u32,
    seed: u64,
) -> StageTimes {
    let s = RenderSettings::new(strategy, Some(passes), seed);
    let tracer = PathTracer::new(scene, accel, s.strategy, s.roulette)
        .with_rr_depth(s.rr_depth)
        .with_max_depth(s.max_depth)
        .with_microfacet(s.microfacet);
    let wavefront = Wavefront::new(&tracer);
    let mut times = StageTimes::default();
    let columns: Vec<u32> = (0..scene.width).collect();
    let rows: Vec<(u32, &[u32])> = (0..scene.height).map(|y| (y, &columns[..])).collect();
    let mut radiance = Vec::new();
    for pass in 0..passes {
        for batch in crate::integrator::batches(&rows) {
            let rows = &rows[batch];
            radiance.resize(rows.len() * columns.len(), crate::math::Vec3::ZERO);
            wavefront.render_batch_timed::<SobolSampler, _>(
                rows,
                pass,
                seed,
                &mut radiance,
                &mut times,
            );
        }
    }
    black_box(&radiance);
    times
}

/// A fixed amount of pure arithmetic (no memory traffic), for the scaling control.
fn spin(iterations: u64) -> u64 {
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    for _ in 0..iterations {
        // xorshift64
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
    }
    black_box(x)
}

/// Times for the scaling control: the same arithmetic loop once on one thread, then on
/// `threads` threads at once (each doing the full amount), fastest of `reps` each.
/// The speed-up the machine offers is `threads × one ÷ many` ([`control_speedup`]): an
/// idle machine gives about `threads`, other processes on the cores give less, and no
/// render can scale better than that.
pub fn control_scaling(threads: usize, reps: u32) -> (Duration, Duration) {
    const WORK: u64 = 20_000_000;
    let (mut one, mut many) = (Duration::MAX, Duration::MAX);
    for _ in 0..reps.max(1) {
        let t0 = Instant::now();
        spin(WORK);
        one = one.min(t0.elapsed());
        let t0 = Instant::now();
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| spin(WORK));
            }
        });
        many = many.min(t0.elapsed());
    }
    (one, many)
}

/// The speed-up from [`control_scaling`]'s times.
pub fn control_speedup(threads: usize, (one, many): (Duration, Duration)) -> f64 {
    threads as f64 * one.as_secs_f64() / many.as_secs_f64().max(1e-12)
}

/// One jittered camera ray per pixel of the scene's image, drawn from the same samples
/// as pass `pass` of a render with `seed` and the default (Sobol) sampler.
pub fn camera_rays(scene: &Scene, seed: u64, pass: u64) -> Vec<Ray> {
    let (w, h) = (scene.width, scene.height);
    let mut rays = Vec::with_capacity(w as usize * h as usize);
    for y in 0..h {
        for x in 0..w {
            let mut s = SobolSampler::new(seed, y as u64 * w as u64 + x as u64, pass);
            let j = s.next_2d();
            rays.push(scene.camera.ray(w, h, x, y, j.x, j.y));
        }
    }
    rays
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::{BackendKind, build};
    use crate::bench::record::record_render;

    #[test]
    fn the_render_traces_the_camera_rays_it_is_given() {
        let mut scene = crate::scene::bundled_test_scene().scene;
        scene.width = 24;
        scene.height = 18;
        let accel = build(BackendKind::Obvhs, &scene).unwrap();
        let rec = record_render(&scene, accel.as_ref(), Strategy::Implicit, 1, 3).unwrap();
        let cam = camera_rays(&scene, 3, 0);
        // Every camera ray is among the recorded closest-hit queries, in pixel order.
        let mut it = rec.closest.iter();
        for r in &cam {
            assert!(it.any(|q| q == r), "camera ray {r:?} was not traced");
        }
        let timings = time_renders(
            &scene,
            &[accel.as_ref()],
            Strategy::Implicit,
            PathLoop::default(),
            1,
            3,
            1,
            1,
        )
        .unwrap();
        assert_eq!(timings[0].rays, rec.counts);
        let replays = replay(&[accel.as_ref()], &rec, 1);
        assert_eq!(replays[0].closest_rays, rec.closest.len());
        assert!(replays[0].mix_mrays() > 0.0);
    }
}
