//! The numbers of a convergence study: error curves, where a curve reaches a given error
//! (log-log interpolation), equal-quality ratios, efficiencies and the reference's own
//! noise.
//!
//! Everything here is pure arithmetic on measured points and images, so it is unit-tested
//! without rendering.

use super::config::Config;
use crate::film::{self, Image};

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

/// The error curve of one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// The configuration.
    pub config: Config,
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

    /// The point at exactly `spp` passes, if that count was recorded.
    pub fn point_at(&self, spp: u32) -> Option<&Point> {
        self.points.iter().find(|p| p.spp == spp)
    }

    /// The measured RMSE at exactly `spp` passes, if that count was recorded.
    pub fn rmse_at(&self, spp: u32) -> Option<f64> {
        self.point_at(spp).map(|p| p.rmse)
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

/// How one configuration compares with the baseline at the baseline's final error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EqualQuality {
    /// The configuration.
    pub config: Config,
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
                config: c.config,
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

/// The RMSE against the truth estimated from the RMSE against a noisy reference whose own
/// RMSE is `reference_rmse`: with the reference's noise independent of the measured
/// image's, the squared errors add, so `rmse_c = √max(0, rmse² − reference_rmse²)`.
/// Without a known reference noise, `rmse` itself (nothing subtracted).
pub fn corrected_rmse(rmse: f64, reference_rmse: Option<f64>) -> f64 {
    match reference_rmse {
        Some(r) => (rmse * rmse - r * r).max(0.0).sqrt(),
        None => rmse,
    }
}

/// Monte Carlo efficiency: `1 / (rmse² · seconds)`, the inverse of the work-normalised
/// variance. It does not depend on the pass count for an unbiased estimator with
/// independent passes (RMSE² ∝ 1/spp, seconds ∝ spp); it is infinite for a zero error or
/// time.
pub fn efficiency(rmse: f64, seconds: f64) -> f64 {
    1.0 / (rmse * rmse * seconds)
}

/// The efficiency of one configuration at one pass count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Efficiency {
    /// The configuration.
    pub config: Config,
    /// The pass count.
    pub spp: u32,
    /// RMSE against the reference.
    pub rmse: f64,
    /// RMSE with the reference's noise subtracted in quadrature ([`corrected_rmse`]);
    /// `None` when the reference's noise is unknown.
    pub rmse_c: Option<f64>,
    /// Render time of the passes, in seconds.
    pub seconds: f64,
    /// [`efficiency`] of `rmse_c` (of `rmse` when the reference's noise is unknown).
    pub efficiency: f64,
    /// `efficiency` divided by the first curve's at the same pass count; `None` when the
    /// first curve has no point there or the ratio is undefined (∞/∞, 0/0).
    pub vs_first: Option<f64>,
}

/// The efficiency of every curve measured at `spp` passes, in the curves' order, against a
/// reference whose own RMSE is `reference_rmse` (if known).
pub fn efficiency_at(curves: &[Curve], spp: u32, reference_rmse: Option<f64>) -> Vec<Efficiency> {
    let of = |c: &Curve| {
        c.point_at(spp).map(|p| {
            let rmse_c = reference_rmse.map(|_| corrected_rmse(p.rmse, reference_rmse));
            Efficiency {
                config: c.config,
                spp,
                rmse: p.rmse,
                rmse_c,
                seconds: p.seconds,
                efficiency: efficiency(rmse_c.unwrap_or(p.rmse), p.seconds),
                vs_first: None,
            }
        })
    };
    let first = curves.first().and_then(of).map(|e| e.efficiency);
    curves
        .iter()
        .filter_map(of)
        .map(|mut e| {
            e.vs_first = first.map(|f| e.efficiency / f).filter(|r| !r.is_nan());
            e
        })
        .collect()
}

/// The mean of two images of the same size (the reference from its two halves).
pub fn average(a: &Image, b: &Image) -> Image {
    assert!(
        a.width == b.width && a.height == b.height && a.data.len() == b.data.len(),
        "average of images of different sizes"
    );
    let data = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(p, q)| std::array::from_fn(|i| ((f64::from(p[i]) + f64::from(q[i])) / 2.0) as f32))
        .collect();
    Image {
        width: a.width,
        height: a.height,
        data,
    }
}

/// Estimated RMSE of [`average`]`(a, b)` against the truth, for two independent unbiased
/// renders `a` and `b` of the same variance: `RMSE(a, b) / 2`.
///
/// Per value, `Var((a + b)/2) = σ²/2` and `E[(a − b)²] = 2σ²`, so the average's expected
/// squared error is `E[(a − b)²] / 4`; averaged over all pixels and channels that is
/// `RMSE(a, b)² / 4`. The estimate pools every value, so its relative sampling error is
/// about `1/√(2M)` for M values with Gaussian noise (more with heavy-tailed noise).
pub fn reference_rmse_from_halves(a: &Image, b: &Image) -> f64 {
    film::rmse(a, b) / 2.0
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
    use crate::integrator::Strategy;

    /// An ideal curve: RMSE = c / √spp, one second per pass × `cost`.
    fn ideal(strategy: Strategy, c: f64, cost: f64, max: u32) -> Curve {
        Curve {
            config: Config::new(strategy),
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
    fn reference_noise_is_subtracted_in_quadrature() {
        // A 3-4-5 triangle: RMSE 0.05 against a reference of RMSE 0.03 is 0.04 against the
        // truth.
        assert!((corrected_rmse(0.05, Some(0.03)) - 0.04).abs() < 1e-15);
        assert_eq!(corrected_rmse(0.05, None), 0.05);
        assert_eq!(corrected_rmse(0.05, Some(0.0)), 0.05);
        // The reference noisier than the measured error: nothing is left, never NaN.
        assert_eq!(corrected_rmse(0.02, Some(0.03)), 0.0);
    }

    #[test]
    fn efficiency_is_the_inverse_of_squared_error_times_seconds() {
        // 1 / (0.04² · 2.5 s) = 1 / 0.004 = 250.
        assert!((efficiency(0.04, 2.5) - 250.0).abs() < 1e-9);
        assert_eq!(efficiency(0.0, 2.5), f64::INFINITY);

        // At 16 passes: A has RMSE 0.05 in 2.5 s, B has RMSE √(0.1² + 0.03²) in 0.5 s; the
        // reference's own RMSE is 0.03. Corrected: A √(0.05² − 0.03²) = 0.04, B 0.1;
        // efficiencies 1/(0.0016 · 2.5) = 250 and 1/(0.01 · 0.5) = 200, B/A = 0.8.
        let curve = |config: Config, rmse: f64, seconds: f64| Curve {
            config,
            points: vec![
                Point {
                    spp: 8,
                    rmse: 2.0 * rmse,
                    seconds: seconds / 2.0,
                },
                Point {
                    spp: 16,
                    rmse,
                    seconds,
                },
            ],
        };
        let a = curve(Config::CHAPTER_EXPLICIT, 0.05, 2.5);
        let b_rmse = (0.01f64 + 0.0009).sqrt();
        let b = curve(Config::new(Strategy::Mis), b_rmse, 0.5);
        let eff = efficiency_at(&[a.clone(), b.clone()], 16, Some(0.03));
        assert_eq!(eff.len(), 2);
        assert_eq!((eff[0].config, eff[1].config), (a.config, b.config));
        assert!((eff[0].rmse_c.unwrap() - 0.04).abs() < 1e-12);
        assert!((eff[1].rmse_c.unwrap() - 0.1).abs() < 1e-12);
        assert!((eff[0].efficiency - 250.0).abs() < 1e-9);
        assert!((eff[1].efficiency - 200.0).abs() < 1e-9);
        assert!((eff[0].vs_first.unwrap() - 1.0).abs() < 1e-12);
        assert!((eff[1].vs_first.unwrap() - 0.8).abs() < 1e-12);
        assert_eq!((eff[1].seconds, eff[1].rmse), (0.5, b_rmse));

        // Unknown reference noise: nothing subtracted, 1/(0.05² · 2.5) = 160.
        let eff = efficiency_at(&[a.clone(), b.clone()], 16, None);
        assert_eq!(eff[0].rmse_c, None);
        assert!((eff[0].efficiency - 160.0).abs() < 1e-9);
        // A pass count the curves did not record gives nothing; one the first curve lacks
        // gives no ratio.
        assert!(efficiency_at(&[a.clone(), b.clone()], 4, None).is_empty());
        let short = Curve {
            config: a.config,
            points: vec![a.points[0]],
        };
        let eff = efficiency_at(&[short, b], 16, None);
        assert_eq!(eff.len(), 1);
        assert_eq!(eff[0].vs_first, None);
    }

    /// SplitMix64, for the synthetic images' noise.
    fn splitmix(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A standard normal number (Box–Muller).
    fn gaussian(state: &mut u64) -> f64 {
        let u = |s: &mut u64| ((splitmix(s) >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
        let (u1, u2) = (u(state), u(state));
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    #[test]
    fn half_references_estimate_the_average_s_own_noise() {
        // Each half is the truth plus independent Gaussian noise of σ = 0.1 per value, so
        // their average has RMSE σ/√2 ≈ 0.0707 against the truth. The estimate pools
        // M = 64·48·3 = 9216 squared differences (each σ²·2·χ²₁): its relative standard
        // deviation is 1/√(2M) ≈ 0.74 %, so 4 of those (≈ 3 %) bounds it.
        const SIGMA: f64 = 0.1;
        let (w, h) = (64, 48);
        let truth = Image::from_fn(w, h, |x, y| {
            let v = 0.2 + (x * 7 + y * 3) as f32 * 0.01;
            [v, 0.5 * v, 2.0 * v]
        });
        let mut state = 0x1234_5678_9abc_def0u64;
        let noisy = |s: &mut u64| Image {
            width: w,
            height: h,
            data: truth
                .data
                .iter()
                .map(|p| std::array::from_fn(|i| p[i] + (SIGMA * gaussian(s)) as f32))
                .collect(),
        };
        let (a, b) = (noisy(&mut state), noisy(&mut state));
        let m = (w * h * 3) as f64;
        let expected = SIGMA / 2f64.sqrt();
        let tolerance = 4.0 * expected / (2.0 * m).sqrt();
        let estimate = reference_rmse_from_halves(&a, &b);
        assert!(
            (estimate - expected).abs() < tolerance,
            "estimate {estimate}, expected {expected} ± {tolerance}"
        );
        // And the average is what that estimate is of: its actual RMSE against the truth
        // (its own sampling error is the same size, so twice the tolerance).
        let avg = average(&a, &b);
        let actual = film::rmse(&avg, &truth);
        assert!(
            (actual - estimate).abs() < 2.0 * tolerance,
            "actual {actual}, estimate {estimate}"
        );
        assert_eq!(
            avg.data[5][1],
            ((a.data[5][1] as f64 + b.data[5][1] as f64) / 2.0) as f32
        );
    }
}
