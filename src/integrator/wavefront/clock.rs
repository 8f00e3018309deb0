//! Where a row's time goes, stage by stage: the wavefront's stages report to a
//! [`StageClock`], which does nothing in a render (`()`) and keeps the time and the paths
//! of each stage for `pathlight bench` ([`StageTimes`]).

use std::time::Instant;

/// The wavefront's stages, in the order a bounce runs them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Camera rays and their closest hits (coherent packets).
    Camera,
    /// The first visible surfaces: lights seen directly, surface layers, surface points.
    FirstSurface,
    /// `SampleLight` and its shadow rays, then roulette and `SampleBRDF`.
    Shade,
    /// The shadow queries and the light of the clear connections.
    Shadows,
    /// Removing the paths that ended (both compactions of a bounce).
    Compact,
    /// The extension queries.
    Extension,
    /// The lights the extension rays hit (MIS weights) and the next surface points.
    NextSurface,
}

impl Stage {
    /// Every stage, in order.
    pub const ALL: [Stage; 7] = [
        Stage::Camera,
        Stage::FirstSurface,
        Stage::Shade,
        Stage::Shadows,
        Stage::Compact,
        Stage::Extension,
        Stage::NextSurface,
    ];

    /// The stage's name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Camera => "camera rays",
            Stage::FirstSurface => "first surfaces",
            Stage::Shade => "SampleLight + SampleBRDF",
            Stage::Shadows => "shadow queries",
            Stage::Compact => "compaction",
            Stage::Extension => "extension queries",
            Stage::NextSurface => "next surfaces",
        }
    }
}

/// What the stages of a row report to.
pub trait StageClock {
    /// The row starts now.
    fn start(&mut self);
    /// `stage` just ended, having run over `paths` paths (or rays).
    fn lap(&mut self, stage: Stage, paths: usize);
}

/// A render's clock: nothing is measured.
impl StageClock for () {
    #[inline(always)]
    fn start(&mut self) {}
    #[inline(always)]
    fn lap(&mut self, _: Stage, _: usize) {}
}

/// The time and the paths of each stage, summed over the rows rendered with it.
#[derive(Clone, Debug, Default)]
pub struct StageTimes {
    /// Nanoseconds per stage (order of [`Stage::ALL`]).
    pub ns: [u64; 7],
    /// Paths (or rays) per stage.
    pub paths: [u64; 7],
    last: Option<Instant>,
}

impl StageTimes {
    /// Nanoseconds per path of `stage` (0 when it ran over none).
    pub fn ns_per_path(&self, stage: Stage) -> f64 {
        let k = stage as usize;
        self.ns[k] as f64 / self.paths[k].max(1) as f64
    }

    /// Nanoseconds of all stages.
    pub fn total_ns(&self) -> u64 {
        self.ns.iter().sum()
    }
}

impl StageClock for StageTimes {
    fn start(&mut self) {
        self.last = Some(Instant::now());
    }

    fn lap(&mut self, stage: Stage, paths: usize) {
        let now = Instant::now();
        let k = stage as usize;
        if let Some(t) = self.last {
            self.ns[k] += now.duration_since(t).as_nanos() as u64;
        }
        self.paths[k] += paths as u64;
        self.last = Some(now);
    }
}
