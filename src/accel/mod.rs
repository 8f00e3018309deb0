//! Ray queries: the one trait every integrator uses, and the backends behind it.
//!
//! In the spirit of pbrt's `Primitive`, a backend has three required methods: build it
//! from a scene's primitives, find the closest hit, and answer an occlusion query.
//! (Batched queries were removed: nothing but tests called them. Packets of camera rays
//! are a small share of a path's rays — 1 of about 7 with MIS — so they were not added.)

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

    /// True when anything is hit with `t` in `[ray.tmin, ray.tmax)`.
    fn occluded(&self, ray: &Ray) -> bool;

    /// A shadow ray's occlusion query: true when anything but shape `except` is hit with
    /// `t` in `[ray.tmin, ray.tmax)`. Hits on `except` may or may not count (a backend
    /// skips the shape where that is cheap): callers pass the light the ray runs to, a
    /// convex shape that cannot block a segment ending short of a point of it that faces
    /// the origin, so either answer is the same up to rounding.
    fn occluded_except(&self, ray: &Ray, except: u32) -> bool;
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
