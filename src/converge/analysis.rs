//! The numbers of a convergence study: error curves, where a curve reaches a given error
//! (log-log interpolation), equal-quality ratios and the reference's own noise.
//!
//! Everything here is pure arithmetic on measured points, so it is unit-tested without
//! rendering.

use crate::integrator::Strategy;

/// Slope of RMSE against spp on log-log axes for an unbiased Monte Carlo estimator:
/// RMSE ∝ spp^(−1/2). Used only to extrapolate beyond the measured range.
pub const MONTE_CARLO_SLOPE: f64 = -0.5;

/// One measured point of an error curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Passes (samples per pixel) in the film.
    pub spp: u32,
    /// RMSE of the film's mean against the reference (all pixels and channels).
    pub rmse: f64,
    /// Render time of the passes so far, in seconds (pass times only, no RMSE bookkeeping).
    pub seconds: f64,
}

/// The error curve of one strategy.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// The strategy.
    pub strategy: Strategy,
    /// Points at increasing spp (1, 2, 4, …, and the last pass count).
    pub points: Vec<Point>,
}

impl Curve {
    /// Passes rendered (the last point's spp; 0 for an empty curve).
    pub fn max_spp(&self) -> u32 {
        self.points.last().map_or(0, |p| p.spp)
    }

    /// Mean wall time of one pass, in seconds.
    pub fn seconds_per_pass(&self) -> f64 {
        self.points
            .last()
            .map_or(0.0, |p| p.seconds / f64::from(p.spp.max(1)))
    }

    /// The measured RMSE at exactly `spp` passes, if that count was recorded.
    pub fn rmse_at(&self, spp: u32) -> Option<f64> {
        self.points.iter().find(|p| p.spp == spp).map(|p| p.rmse)
    }

    /// Least-squares slope of log RMSE against log spp (−0.5 for ideal Monte Carlo
    /// convergence); `None` with fewer than two points.
    pub fn log_log_slope(&self) -> Option<f64> {
        let pts: Vec<(f64, f64)> = self
            .points
            .iter()
            .filter(|p| p.rmse > 0.0)
            .map(|p| (f64::from(p.spp).ln(), p.rmse.ln()))
            .collect();
        if pts.len() < 2 {
            return None;
        }
        let n = pts.len() as f64;
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        (sxx > 0.0).then(|| sxy / sxx)
    }

    /// The spp at which this curve reaches `target` RMSE: the first measured segment that
    /// crosses it, interpolated linearly in log-log space. Outside the measured range the
    /// curve is extended with the Monte Carlo slope −1/2 from its first or last point.
    pub fn spp_reaching(&self, target: f64) -> Option<Reach> {
        if target.is_nan() || target <= 0.0 {
            return None;
        }
        let pts: Vec<&Point> = self.points.iter().filter(|p| p.rmse > 0.0).collect();
        let (first, last) = (*pts.first()?, *pts.last()?);
        if first.rmse <= target {
            return Some(Reach {
                spp: extrapolate(first, target),
                extrapolated: first.rmse < target,
            });
        }
        for w in pts.windows(2) {
            let (a, b) = (w[0], w[1]);
            if b.rmse <= target {
                let (xa, xb) = (f64::from(a.spp).ln(), f64::from(b.spp).ln());
                let (ya, yb) = (a.rmse.ln(), b.rmse.ln());
                let t = (target.ln() - ya) / (yb - ya);
                return Some(Reach {
                    spp: (xa + t * (xb - xa)).exp(),
                    extrapolated: false,
                });
            }
        }
        Some(Reach {
            spp: extrapolate(last, target),
            extrapolated: true,
        })
    }
}

/// RMSE ∝ spp^(−1/2) through `p`: the spp at which it reaches `target`.
fn extrapolate(p: &Point, target: f64) -> f64 {
    f64::from(p.spp) * (target / p.rmse).powf(1.0 / MONTE_CARLO_SLOPE)
}

/// Where a curve reaches an error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reach {
    /// The (fractional) pass count.
    pub spp: f64,
    /// Whether it lies outside the measured points (extended with slope −1/2).
    pub extrapolated: bool,
}

/// How one strategy compares with the baseline at the baseline's final error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EqualQuality {
    /// The strategy.
    pub strategy: Strategy,
    /// Passes it needs to reach the baseline's error at the baseline's final spp.
    pub reach: Reach,
    /// Baseline spp divided by `reach.spp`: the saving in passes.
    pub pass_ratio: f64,
    /// Seconds it needs for that (its mean pass time × `reach.spp`).
    pub seconds: f64,
    /// Baseline seconds divided by `seconds`: the saving in time.
    pub time_ratio: f64,
}

/// For every curve, how many passes and seconds it needs to reach `baseline`'s error at
/// its last point.
pub fn equal_quality(baseline: &Curve, curves: &[Curve]) -> Vec<EqualQuality> {
    let Some(last) = baseline.points.last() else {
        return Vec::new();
    };
    curves
        .iter()
        .filter_map(|c| {
            let reach = c.spp_reaching(last.rmse)?;
            let seconds = reach.spp * c.seconds_per_pass();
            Some(EqualQuality {
                strategy: c.strategy,
                reach,
                pass_ratio: f64::from(last.spp) / reach.spp,
                seconds,
                time_ratio: if seconds > 0.0 {
                    last.seconds / seconds
                } else {
                    f64::INFINITY
                },
            })
        })
        .collect()
}

/// Estimated RMSE of a reference rendered with `ref_spp` passes of the same strategy as a
/// curve that measured `measured` RMSE at `spp` passes against it.
///
/// With independent seeds the squared errors add: `measured² = σ²/spp + σ²/ref_spp`, so
/// `σ²/ref_spp = measured² · spp / (spp + ref_spp)`.
pub fn reference_rmse(measured: f64, spp: u32, ref_spp: u32) -> f64 {
    let (n, r) = (f64::from(spp), f64::from(ref_spp));
    measured * (n / (n + r)).sqrt()
}

/// Pass counts recorded by a study up to `max_spp`: 1, 2, 4, … and `max_spp` itself.
pub fn checkpoints(max_spp: u32) -> Vec<u32> {
    let mut v: Vec<u32> = std::iter::successors(Some(1u32), |&s| s.checked_mul(2))
        .take_while(|&s| s <= max_spp)
        .collect();
    if v.last() != Some(&max_spp) && max_spp > 0 {
        v.push(max_spp);
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An ideal curve: RMSE = c / √spp, one second per pass × `cost`.
    fn ideal(strategy: Strategy, c: f64, cost: f64, max: u32) -> Curve {
        Curve {
            strategy,
            points: checkpoints(max)
                .into_iter()
                .map(|spp| Point {
                    spp,
                    rmse: c / f64::from(spp).sqrt(),
                    seconds: cost * f64::from(spp),
                })
                .collect(),
        }
    }

    #[test]
    fn checkpoints_are_powers_of_two_and_the_end() {
        assert_eq!(checkpoints(1), vec![1]);
        assert_eq!(checkpoints(16), vec![1, 2, 4, 8, 16]);
        assert_eq!(checkpoints(20), vec![1, 2, 4, 8, 16, 20]);
        assert!(checkpoints(0).is_empty());
    }

    #[test]
    fn ideal_curve_has_slope_minus_half() {
        let c = ideal(Strategy::Mis, 0.3, 1.0, 1024);
        assert!((c.log_log_slope().unwrap() + 0.5).abs() < 1e-12);
    }

    #[test]
    fn reach_interpolates_and_extrapolates() {
        let c = ideal(Strategy::Explicit, 1.0, 1.0, 64);
        // Inside: 1/√spp = 0.25 at spp 16 exactly; 0.2 at 25 (log-log linear is exact here).
        let r = c.spp_reaching(0.25).unwrap();
        assert!((r.spp - 16.0).abs() < 1e-9 && !r.extrapolated);
        let r = c.spp_reaching(0.2).unwrap();
        assert!((r.spp - 25.0).abs() < 1e-9 && !r.extrapolated);
        // Beyond the end: 0.0625 → 256 passes, flagged.
        let r = c.spp_reaching(0.0625).unwrap();
        assert!((r.spp - 256.0).abs() < 1e-9 && r.extrapolated);
        // Before the start: 2.0 → 0.25 passes, flagged.
        let r = c.spp_reaching(2.0).unwrap();
        assert!((r.spp - 0.25).abs() < 1e-9 && r.extrapolated);
    }

    #[test]
    fn equal_quality_of_a_four_times_better_strategy() {
        // Variance 16× lower (RMSE 4× lower) at twice the cost per pass: it reaches the
        // baseline's error at N/16 passes, an 8× saving in time.
        let base = ideal(Strategy::Implicit, 1.0, 1.0, 256);
        let better = ideal(Strategy::Mis, 0.25, 2.0, 256);
        let eq = equal_quality(&base, &[base.clone(), better]);
        assert!((eq[0].pass_ratio - 1.0).abs() < 1e-9);
        assert!((eq[1].reach.spp - 16.0).abs() < 1e-9);
        assert!((eq[1].pass_ratio - 16.0).abs() < 1e-9);
        assert!((eq[1].time_ratio - 8.0).abs() < 1e-9);
    }

    #[test]
    fn reference_noise_from_the_measured_error() {
        // σ = 1: at spp 4 against a 16-pass reference, measured² = 1/4 + 1/16.
        let measured = (0.25f64 + 0.0625).sqrt();
        assert!((reference_rmse(measured, 4, 16) - 0.25).abs() < 1e-12);
    }
}
