//! Recording the rays a real render traces, so benchmarks replay the realistic mix
//! (camera and bounce rays as closest-hit queries, shadow rays as occlusion queries)
//! instead of random rays.
//!
//! [`Recorder`] wraps a built backend and implements [`Accel`] itself, so the integrator
//! runs its ordinary code path and never knows it is being watched.

use crate::accel::{Accel, AccelError, Hit};
use crate::integrator::{RayCounts, Strategy};
use crate::math::Ray;
use crate::render::{self, Control, RenderSettings};
use crate::scene::Scene;
use std::sync::Mutex;

/// Rays recorded from a render, in the order they were traced.
#[derive(Clone, Debug, Default)]
pub struct RecordedRays {
    /// Closest-hit queries (camera rays and path extensions).
    pub closest: Vec<Ray>,
    /// Occlusion queries (shadow rays).
    pub occlusion: Vec<Ray>,
    /// For each occlusion query, the shape it was allowed to skip
    /// ([`Accel::occluded_except`]), if any.
    pub occlusion_except: Vec<Option<u32>>,
    /// The batches the closest-hit queries came in, in order (a single query is a batch
    /// of one; camera packets and wavefront batches are larger).
    pub closest_batches: Vec<Batch>,
    /// The same for the occlusion queries.
    pub occlusion_batches: Vec<Batch>,
    /// What the render itself counted, for a consistency check.
    pub counts: RayCounts,
}

impl RecordedRays {
    /// All recorded queries.
    pub fn len(&self) -> usize {
        self.closest.len() + self.occlusion.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The share of 8-wide packet lanes the batches of `sizes` fill (batches of one, the
    /// single-ray queries, left out); `None` without such batches.
    pub fn lane_occupancy(batches: &[Batch]) -> Option<f64> {
        let (rays, lanes) = batches
            .iter()
            .map(|b| b.len)
            .filter(|&n| n > 1)
            .fold((0, 0), |(r, l), n| (r + n, l + n.div_ceil(8) * 8));
        (lanes > 0).then(|| rays as f64 / lanes as f64)
    }
}

/// A run of consecutive queries the render asked in one call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Batch {
    /// Queries in it.
    pub len: usize,
    /// Asked as [`Accel::intersect_coherent`] (camera rays), not as a batch of
    /// independent rays.
    pub coherent: bool,
}

impl Batch {
    fn of(len: usize) -> Self {
        Batch {
            len,
            coherent: false,
        }
    }
}

/// An [`Accel`] that forwards every query to `inner` and keeps a copy of the ray.
///
/// Meant for one thread: the lock is uncontended there. With several threads the rays
/// are still all recorded, in an interleaved order.
pub struct Recorder<'a> {
    inner: &'a dyn Accel,
    closest: Mutex<Vec<Ray>>,
    occlusion: Mutex<Vec<(Ray, Option<u32>)>>,
    closest_batches: Mutex<Vec<Batch>>,
    occlusion_batches: Mutex<Vec<Batch>>,
}

/// What a [`Recorder`] saw: `(closest, occlusion)` queries, each occlusion query with
/// the shape it was allowed to skip, and the batch sizes of each kind.
pub type Recording = (Vec<Ray>, Vec<(Ray, Option<u32>)>, Vec<Batch>, Vec<Batch>);

impl<'a> Recorder<'a> {
    /// A recorder in front of `inner`, with nothing recorded yet.
    pub fn new(inner: &'a dyn Accel) -> Self {
        Recorder {
            inner,
            closest: Mutex::new(Vec::new()),
            occlusion: Mutex::new(Vec::new()),
            closest_batches: Mutex::new(Vec::new()),
            occlusion_batches: Mutex::new(Vec::new()),
        }
    }

    /// The rays recorded so far, and their batches.
    pub fn into_rays(self) -> Recording {
        // A poisoned lock only means another recording thread panicked; the list is intact.
        fn take<T>(m: Mutex<Vec<T>>) -> Vec<T> {
            m.into_inner().unwrap_or_else(|e| e.into_inner())
        }
        (
            take(self.closest),
            take(self.occlusion),
            take(self.closest_batches),
            take(self.occlusion_batches),
        )
    }
}

fn push<T>(list: &Mutex<Vec<T>>, item: T) {
    // A poisoned lock only means another recording thread panicked; the list is intact.
    list.lock().unwrap_or_else(|e| e.into_inner()).push(item);
}

impl Accel for Recorder<'_> {
    fn build(_scene: &Scene) -> Result<Self, AccelError>
    where
        Self: Sized,
    {
        Err(AccelError::Unsupported(
            "a recorder wraps an already built backend (Recorder::new)".into(),
        ))
    }

    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        push(&self.closest, *ray);
        push(&self.closest_batches, Batch::of(1));
        self.inner.intersect(ray)
    }

    fn intersect_coherent(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.closest
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend_from_slice(rays);
        push(
            &self.closest_batches,
            Batch {
                len: rays.len(),
                coherent: true,
            },
        );
        self.inner.intersect_coherent(rays, hits)
    }

    fn intersect_batch(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.closest
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend_from_slice(rays);
        push(&self.closest_batches, Batch::of(rays.len()));
        self.inner.intersect_batch(rays, hits)
    }

    fn occluded(&self, ray: &Ray) -> bool {
        push(&self.occlusion, (*ray, None));
        push(&self.occlusion_batches, Batch::of(1));
        self.inner.occluded(ray)
    }

    fn occluded_except(&self, ray: &Ray, except: u32) -> bool {
        push(&self.occlusion, (*ray, Some(except)));
        push(&self.occlusion_batches, Batch::of(1));
        self.inner.occluded_except(ray, except)
    }

    fn occluded_batch(&self, rays: &[Ray], except: &[u32], occluded: &mut [bool]) {
        self.occlusion
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend(rays.iter().zip(except).map(|(r, &e)| (*r, Some(e))));
        push(&self.occlusion_batches, Batch::of(rays.len()));
        self.inner.occluded_batch(rays, except, occluded)
    }
}

/// Renders `passes` passes of `scene` (at the scene's own resolution) through `accel`
/// on a single worker thread and returns every ray traced.
pub fn record_render(
    scene: &Scene,
    accel: &dyn Accel,
    strategy: Strategy,
    passes: u32,
    seed: u64,
) -> Result<RecordedRays, rayon::ThreadPoolBuildError> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let recorder = Recorder::new(accel);
    let settings = RenderSettings::new(strategy, Some(passes), seed);
    let mut observer = |_: &crate::film::Film, _: &render::PassReport| Control::Continue;
    let out = pool.install(|| render::render(scene, &recorder, &settings, &mut observer));
    let (closest, occlusion, closest_batches, occlusion_batches) = recorder.into_rays();
    let (occlusion, occlusion_except) = occlusion.into_iter().unzip();
    Ok(RecordedRays {
        closest,
        occlusion,
        occlusion_except,
        closest_batches,
        occlusion_batches,
        counts: out.rays,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::{BackendKind, build};

    #[test]
    fn records_exactly_the_rays_the_render_counts() {
        let mut scene = crate::scene::bundled_test_scene().scene;
        scene.width = 40;
        scene.height = 30;
        let accel = build(BackendKind::Obvhs, &scene).unwrap();
        for strategy in Strategy::ALL {
            let rec = record_render(&scene, accel.as_ref(), strategy, 2, 7).unwrap();
            let c = rec.counts;
            assert_eq!(rec.closest.len() as u64, c.primary + c.bounce, "{strategy}");
            assert_eq!(rec.occlusion.len() as u64, c.shadow, "{strategy}");
            assert_eq!(c.primary, 2 * 40 * 30);
            match strategy {
                Strategy::Implicit => assert!(rec.occlusion.is_empty()),
                _ => assert!(!rec.occlusion.is_empty()),
            }
            // Deterministic: the same settings record the same rays.
            let again = record_render(&scene, accel.as_ref(), strategy, 2, 7).unwrap();
            assert_eq!(again.closest, rec.closest);
            assert_eq!(again.occlusion, rec.occlusion);
            assert_eq!(again.occlusion_except, rec.occlusion_except);
            // The batches cover the queries, and the wavefront's are packets.
            let total = |b: &[Batch]| b.iter().map(|b| b.len).sum::<usize>();
            assert_eq!(total(&rec.closest_batches), rec.closest.len());
            assert_eq!(total(&rec.occlusion_batches), rec.occlusion.len());
            assert!(rec.closest_batches.iter().any(|b| b.len > 8), "{strategy}");
            // Occupancy: the packet lanes batches of 1, 8, 9 and 16 rays would fill.
            let b = |len| Batch::of(len);
            assert_eq!(RecordedRays::lane_occupancy(&[b(1)]), None);
            let filled = RecordedRays::lane_occupancy(&[b(1), b(8), b(9), b(16)]).unwrap();
            assert!((filled - 33.0 / 40.0).abs() < 1e-12);
            // Shadow rays name the light they run to.
            let lights: Vec<u32> = scene.lights.iter().map(|l| l.shape).collect();
            assert!(
                rec.occlusion_except
                    .iter()
                    .all(|e| e.is_some_and(|g| lights.contains(&g))),
                "{strategy}"
            );
        }
    }
}
