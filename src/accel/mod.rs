//! Ray queries: the one trait every integrator uses, and the backends behind it.
//!
//! In the spirit of pbrt's `Primitive`, a backend has three required methods: build it
//! from a scene's primitives, find the closest hit, and answer an occlusion query. The
//! provided methods take rays in groups: coherent packets of camera rays, and the
//! batches of independent rays that the wavefront integrator gathers at each stage
//! (extension rays, shadow rays). Their defaults ask one ray at a time; a backend
//! overrides them where it answers a group faster.

pub mod brute;
// The FFI layer: the only module allowed unsafe code (see the crate doc).
#[allow(unsafe_code)]
pub mod embree;
pub mod obvhs;
pub mod shapes;
/// Deterministic scenes and rays for backend tests and benchmarks (not a stable API).
#[doc(hidden)]
pub mod testscene;

pub use crate::scene::Hit;

use crate::math::Ray;
use crate::scene::Scene;
use std::fmt;
use std::str::FromStr;

/// Why a backend could not be built.
#[derive(Debug, thiserror::Error)]
pub enum AccelError {
    /// The Embree device reported an error.
    #[error("embree: {0}")]
    Embree(String),
    /// The scene's light list disagrees with its emitters.
    #[error("the scene's lights do not match its emitters: {0}")]
    Lights(String),
    /// The scene is not something the backend can represent.
    #[error("cannot build the acceleration structure: {0}")]
    Unsupported(String),
    /// The backend's tree for this scene would be deeper than its traversal can follow
    /// (obvhs's fixed traversal stack); another backend can still take the scene.
    #[error("cannot build the acceleration structure: {0}")]
    TooDeep(String),
}

/// The most rays [`Accel::intersect_coherent`] takes at once.
pub const COHERENT_BATCH: usize = 8;

/// A ray-query backend over one scene.
///
/// Rays that are not [`Ray::is_valid`] (NaN or zero direction, negative `tmin`, empty
/// interval) miss and are never occluded.
pub trait Accel: Send + Sync {
    /// Builds the backend over `scene.shapes` (geometry id = index in that list).
    fn build(scene: &Scene) -> Result<Self, AccelError>
    where
        Self: Sized;

    /// The closest hit with `t` in `[ray.tmin, ray.tmax)`.
    fn intersect(&self, ray: &Ray) -> Option<Hit>;

    /// [`Accel::intersect`] of each of up to [`COHERENT_BATCH`] rays that start close
    /// together and point in similar directions (the camera rays of neighbouring pixels):
    /// `hits[i]` for `rays[i]`. A backend may trace them as one packet (Embree does); the
    /// default asks one ray at a time. Results are a function of the batch alone, so a
    /// caller that batches the same rays the same way gets the same bits.
    fn intersect_coherent(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        for (ray, hit) in rays.iter().zip(hits) {
            *hit = self.intersect(ray);
        }
    }

    /// [`Accel::intersect`] of each of a batch of independent rays (a wavefront's
    /// extension rays: any origins and directions, any number): `hits[i]` for `rays[i]`.
    /// Results are a function of the batch alone, as for
    /// [`Accel::intersect_coherent`].
    ///
    /// # Panics
    /// If the slices differ in length (a caller bug).
    fn intersect_batch(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), hits.len(), "one hit per ray");
        for (ray, hit) in rays.iter().zip(hits) {
            *hit = self.intersect(ray);
        }
    }

    /// True when anything is hit with `t` in `[ray.tmin, ray.tmax)`.
    fn occluded(&self, ray: &Ray) -> bool;

    /// A shadow ray's occlusion query: true when anything but shape `except` is hit with
    /// `t` in `[ray.tmin, ray.tmax)`. Hits on `except` may or may not count (a backend
    /// skips the shape where that is cheap): callers pass the light the ray runs to, a
    /// convex shape that cannot block a segment ending short of a point of it that faces
    /// the origin, so either answer is the same up to rounding.
    fn occluded_except(&self, ray: &Ray, except: u32) -> bool;

    /// [`Accel::occluded_except`] of each of a batch of shadow rays (a wavefront's light
    /// connections): `occluded[i]` for `rays[i]` and the shape `except[i]`.
    ///
    /// # Panics
    /// If the slices differ in length (a caller bug).
    fn occluded_batch(&self, rays: &[Ray], except: &[u32], occluded: &mut [bool]) {
        assert!(
            rays.len() == except.len() && rays.len() == occluded.len(),
            "one shape and one answer per ray"
        );
        for ((ray, &shape), out) in rays.iter().zip(except).zip(occluded) {
            *out = self.occluded_except(ray, shape);
        }
    }
}

/// The backends selectable at run time (`--backend`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BackendKind {
    /// Intel Embree through `embree-sys`.
    Embree,
    /// The pure-Rust obvhs CWBVH.
    Obvhs,
    /// A loop over all primitives: the reference for tests.
    Brute,
}

impl BackendKind {
    /// Every backend, in display order.
    pub const ALL: [BackendKind; 3] = [BackendKind::Embree, BackendKind::Obvhs, BackendKind::Brute];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Embree => "embree",
            BackendKind::Obvhs => "obvhs",
            BackendKind::Brute => "brute",
        }
    }
}

impl fmt::Display for BackendKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for BackendKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        BackendKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown backend '{s}' (expected embree, obvhs or brute)"))
    }
}

/// Builds the backend `kind` over `scene`, after checking that the scene's light list
/// agrees with its emitters ([`Scene::check_lights`]).
pub fn build(kind: BackendKind, scene: &Scene) -> Result<Box<dyn Accel>, AccelError> {
    scene.check_lights().map_err(AccelError::Lights)?;
    Ok(match kind {
        BackendKind::Embree => Box::new(embree::EmbreeAccel::build(scene)?),
        BackendKind::Obvhs => Box::new(obvhs::ObvhsAccel::build(scene)?),
        BackendKind::Brute => Box::new(brute::BruteAccel::build(scene)?),
    })
}
