//! Integrators: one path loop whose light-finding strategy is a parameter, as in pbrt's
//! `SimplePathIntegrator`.
//!
//! * [`Strategy::Implicit`] — extend the path by sampling the BRDF and add emission only
//!   when the path happens to hit a light;
//! * [`Strategy::Explicit`] — additionally connect every surface to a uniformly chosen
//!   point on a light (next-event estimation), weighting the explicit and implicit light
//!   contributions 0.5 each, as the chapter does;
//! * [`Strategy::Mis`] — solid-angle light sampling and BRDF sampling combined with the
//!   power heuristic.
//!
//! Integrators see the ray-query backend only through [`crate::accel::Accel`].
#![forbid(unsafe_code)]

mod path;

pub use path::PathTracer;

use std::fmt;
use std::ops::AddAssign;
use std::str::FromStr;

/// Continuation probability of Russian roulette; surviving paths are divided by it.
pub const RUSSIAN_ROULETTE_PROB: f32 = 0.8;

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

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    /// Camera rays.
    pub primary: u64,
    /// Path-extension rays (closest-hit queries after a BRDF sample).
    pub bounce: u64,
    /// Shadow rays (occlusion queries of next-event estimation).
    pub shadow: u64,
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
    }
}
