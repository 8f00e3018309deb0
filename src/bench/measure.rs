//! Timing: replaying recorded rays against a backend, and timing render passes.
//!
//! Every measurement is repeated and the fastest repetition kept: on a shared machine
//! other work only ever makes a run slower, so the minimum is the best estimate of what
//! the code itself costs. Backends are measured alternately within each repetition so a
//! burst of outside load hits both alike.

use super::record::RecordedRays;
use crate::accel::Accel;
use crate::film::Film;
use crate::integrator::{RayCounts, Strategy};
use crate::math::Ray;
use crate::render::{self, Control, PassReport, RenderSettings};
use crate::sampler::Sampler;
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

/// The fastest replay of a recorded mix on one backend.
#[derive(Clone, Copy, Debug)]
pub struct Replay {
    /// Rays replayed as closest-hit queries.
    pub closest_rays: usize,
    /// Rays replayed as occlusion queries.
    pub occlusion_rays: usize,
    /// Fastest time for all closest-hit queries.
    pub closest: Duration,
    /// Fastest time for all occlusion queries.
    pub occlusion: Duration,
}

impl Replay {
    /// Closest-hit Mray/s.
    pub fn closest_mrays(&self) -> f64 {
        mrays(self.closest_rays, self.closest)
    }

    /// Occlusion Mray/s.
    pub fn occlusion_mrays(&self) -> f64 {
        mrays(self.occlusion_rays, self.occlusion)
    }

    /// Mray/s over the whole mix (both kinds, in the proportion the render traced them).
    pub fn mix_mrays(&self) -> f64 {
        mrays(
            self.closest_rays + self.occlusion_rays,
            self.closest + self.occlusion,
        )
    }

    /// Nanoseconds per ray over the whole mix.
    pub fn mix_ns(&self) -> f64 {
        ns_per_ray(
            self.closest_rays + self.occlusion_rays,
            self.closest + self.occlusion,
        )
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
            closest: Duration::MAX,
            occlusion: Duration::MAX,
        })
        .collect();
    for _ in 0..reps.max(1) {
        for (accel, r) in accels.iter().zip(out.iter_mut()) {
            r.closest = r.closest.min(time_closest(*accel, &rays.closest));
            r.occlusion = r.occlusion.min(time_occluded(*accel, &rays.occlusion));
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
    /// Sum of the pass times of the fastest render.
    pub time: Duration,
}

impl RenderTiming {
    /// The render's own ray rate: rays traced ÷ wall time of its passes.
    pub fn mrays(&self) -> f64 {
        mrays(self.rays.total() as usize, self.time)
    }

    /// Passes per second.
    pub fn passes_per_sec(&self) -> f64 {
        self.passes as f64 / self.time.as_secs_f64().max(1e-12)
    }
}

/// Renders `passes` passes of `scene` through each backend on a pool of `threads`
/// threads, `reps` times (at least once), alternating backends; keeps the fastest.
pub fn time_renders(
    scene: &Scene,
    accels: &[&dyn Accel],
    strategy: Strategy,
    passes: u32,
    seed: u64,
    threads: usize,
    reps: u32,
) -> Result<Vec<RenderTiming>, rayon::ThreadPoolBuildError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let settings = RenderSettings {
        strategy,
        max_passes: Some(passes),
        seed,
    };
    let mut out: Vec<RenderTiming> = accels
        .iter()
        .map(|_| RenderTiming {
            passes,
            threads,
            rays: RayCounts::default(),
            time: Duration::MAX,
        })
        .collect();
    for _ in 0..reps.max(1) {
        for (accel, timing) in accels.iter().zip(out.iter_mut()) {
            let mut pass_time = Duration::ZERO;
            let mut observer = |_: &Film, r: &PassReport| {
                pass_time += r.pass_time;
                Control::Continue
            };
            let result = pool.install(|| render::render(scene, *accel, &settings, &mut observer));
            if pass_time < timing.time {
                timing.time = pass_time;
                timing.rays = result.rays;
            }
        }
    }
    Ok(out)
}

/// One jittered camera ray per pixel of the scene's image, drawn from the same random
/// streams as pass `pass` of a render with `seed`.
pub fn camera_rays(scene: &Scene, seed: u64, pass: u64) -> Vec<Ray> {
    let (w, h) = (scene.width, scene.height);
    let mut rays = Vec::with_capacity(w as usize * h as usize);
    for y in 0..h {
        for x in 0..w {
            let mut s = Sampler::new(seed, y as u64 * w as u64 + x as u64, pass);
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
        let timings =
            time_renders(&scene, &[accel.as_ref()], Strategy::Implicit, 1, 3, 1, 1).unwrap();
        assert_eq!(timings[0].rays, rec.counts);
        let replays = replay(&[accel.as_ref()], &rec, 1);
        assert_eq!(replays[0].closest_rays, rec.closest.len());
        assert!(replays[0].mix_mrays() > 0.0);
    }
}
