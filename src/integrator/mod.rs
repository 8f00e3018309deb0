//! Integrators: one path loop whose light-finding strategy is a parameter, as in pbrt's
//! `SimplePathIntegrator`.
//!
//! * [`Strategy::Implicit`] — extend the path by sampling the BRDF and add emission only
//!   when the path happens to hit a light;
//! * [`Strategy::Explicit`] — additionally connect every surface to a uniformly chosen
//!   point on a light (next-event estimation), weighting the explicit and implicit light
//!   contributions 0.5 each, as the chapter does (a light hit that next-event estimation
//!   could not have produced — from inside the light — keeps weight 1);
//! * [`Strategy::Mis`] — solid-angle light sampling and BRDF sampling combined with the
//!   power heuristic.
//!
//! Integrators see the ray-query backend only through [`crate::accel::Accel`].
#![forbid(unsafe_code)]

mod path;
mod wavefront;

pub use path::PathTracer;
pub use wavefront::{Stage, StageClock, StageTimes, Wavefront, batches};

use crate::camera::RasterCamera;
use crate::math::Ray;
use crate::sampler::Sampler;

/// The sampler of sample `pass` of pixel (`x`, `y`) of an image `width` pixels wide, and
/// the pixel's jittered camera ray, which takes the sampler's first two numbers. Both
/// path loops start their paths with these numbers and rays (the wavefront eight
/// pixels at a time, in lanes: [`crate::camera::RasterCamera::dir_lanes`]).
#[inline]
pub fn camera_sample<S: Sampler>(
    camera: &RasterCamera,
    width: u32,
    seed: u64,
    x: u32,
    y: u32,
    pass: u32,
) -> (S, Ray) {
    let pixel = y as u64 * width as u64 + x as u64;
    let mut s = S::start(seed, pixel, pass as u64);
    let jitter = s.next_2d();
    (s, camera.ray(x, y, jitter.x, jitter.y))
}

use std::fmt;
use std::ops::AddAssign;
use std::str::FromStr;

/// Continuation probability of the chapter's Russian roulette; surviving paths are
/// divided by it.
pub const RUSSIAN_ROULETTE_PROB: f32 = 0.8;

/// Throughput roulette, by default: surfaces before this many bounces always extend the
/// path (the first visible surface is bounce 0), so paths are never cut before the third
/// vertex (`--rr-depth`, Mitsuba's `rr_depth`).
pub const THROUGHPUT_RR_START: u32 = 2;

/// Throughput roulette: the highest survival probability, so that every path ends even
/// in a closed room whose albedo is 1 or more.
pub const THROUGHPUT_RR_MAX: f32 = 0.95;

/// How Russian roulette ends paths.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Roulette {
    /// The chapter's: every extension survives with probability 0.8.
    Chapter,
    /// From bounce `rr_depth` ([`THROUGHPUT_RR_START`] by default) on, survive with probability
    /// `min(0.95, largest component of the path weight)`: bright paths go on, dark ones
    /// end early. The weight is the one the path reached the surface with; pbrt and
    /// Mitsuba decide on the weight past the BRDF sample, which ends paths sooner and
    /// measured less efficient (`docs/wavefront.md`, "Rays per sample").
    Throughput,
}

impl Roulette {
    /// Every roulette.
    pub const ALL: [Roulette; 2] = [Roulette::Chapter, Roulette::Throughput];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Roulette::Chapter => "chapter",
            Roulette::Throughput => "throughput",
        }
    }

    /// The default of a strategy: the chapter's for implicit and explicit (they reproduce
    /// the chapter), throughput for MIS.
    pub fn default_for(strategy: Strategy) -> Roulette {
        match strategy {
            Strategy::Implicit | Strategy::Explicit => Roulette::Chapter,
            Strategy::Mis => Roulette::Throughput,
        }
    }

    /// Survival probability at `bounce` for a path of weight `w`, throughput roulette
    /// starting at bounce `rr_depth`.
    #[inline]
    pub fn survival(self, bounce: u32, rr_depth: u32, w: crate::math::Vec3) -> f32 {
        match self {
            Roulette::Chapter => RUSSIAN_ROULETTE_PROB,
            Roulette::Throughput if bounce < rr_depth => 1.0,
            Roulette::Throughput => w.max_element().min(THROUGHPUT_RR_MAX),
        }
    }
}

impl fmt::Display for Roulette {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Roulette {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Roulette::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown roulette '{s}' (expected throughput or chapter)"))
    }
}

/// Which path loop renders a pass (`--loop`). Both draw the same numbers and give the
/// same image bit for bit where the backend answers batches as single rays (obvhs,
/// brute); on Embree the wavefront's 8-wide packets may round a rare ray at a triangle
/// edge differently, so the loop is an image setting recorded in render states.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum PathLoop {
    /// [`Wavefront`]: the paths of a row advance stage by stage, queries in batches.
    #[default]
    Wavefront,
    /// [`PathTracer::radiance`]: one path at a time, the chapter's loop as written.
    Scalar,
}

impl PathLoop {
    /// Every loop.
    pub const ALL: [PathLoop; 2] = [PathLoop::Wavefront, PathLoop::Scalar];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PathLoop::Wavefront => "wavefront",
            PathLoop::Scalar => "scalar",
        }
    }
}

impl fmt::Display for PathLoop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PathLoop {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        PathLoop::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown path loop '{s}' (expected wavefront or scalar)"))
    }
}

/// How a path finds light.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Strategy {
    /// BRDF sampling only.
    Implicit,
    /// BRDF sampling plus area light sampling, each light contribution weighted 0.5.
    Explicit,
    /// BRDF sampling plus solid-angle light sampling, power-heuristic weights.
    Mis,
}

impl Strategy {
    /// Every strategy, in the chapter's order.
    pub const ALL: [Strategy; 3] = [Strategy::Implicit, Strategy::Explicit, Strategy::Mis];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Implicit => "implicit",
            Strategy::Explicit => "explicit",
            Strategy::Mis => "mis",
        }
    }
}

impl fmt::Display for Strategy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Strategy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Strategy::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown integrator '{s}' (expected implicit, explicit or mis)"))
    }
}

/// Rays traced, by kind, and paths ended by a direction below the shading normal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    /// Camera rays.
    pub primary: u64,
    /// Path-extension rays (closest-hit queries after a BRDF sample).
    pub bounce: u64,
    /// Shadow rays (occlusion queries of next-event estimation).
    pub shadow: u64,
    /// Not rays: BRDF samples that pointed below the shading normal and ended their path
    /// (a glossy lobe's mirrored microfacet direction, where the BRDF is zero). A
    /// direction below only the geometric surface goes on. Not an error.
    pub below_surface: u64,
}

impl RayCounts {
    /// All rays.
    pub fn total(&self) -> u64 {
        self.primary + self.bounce + self.shadow
    }
}

impl AddAssign for RayCounts {
    fn add_assign(&mut self, o: Self) {
        self.primary += o.primary;
        self.bounce += o.bounce;
        self.shadow += o.shadow;
        self.below_surface += o.below_surface;
    }
}
