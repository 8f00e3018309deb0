//! The film's error estimate: per pixel, the variance of its mean, from the spread of the
//! independent means of its pass groups ([`ErrorGroups::Four`](super::ErrorGroups::Four);
//! a film of one group has no estimate).
//!
//! Pass `p` belongs to group `p mod 4`. With the independent sampler passes are
//! independent anyway; the Sobol sampler gives each group its own scramble seed and runs
//! its points through the group's passes in order (group `g`'s `k`-th pass takes point
//! `k`), so the groups' means are independent randomised-QMC estimates of the pixel while
//! each group keeps its stratification. The spread of K independent means estimates the
//! variance of their average whatever the sampler does inside a group; the second moment
//! over passes would not (Sobol passes are not independent, and it overstates the error).
//!
//! For group means `m_g` over `n_g` samples (`N = Σ n_g`, `w_g = n_g/N`,
//! `m = Σ w_g m_g`, over the groups holding samples), the variance of the pixel's mean is
//! estimated by `Σ w_g² (m_g − m)² / (1 − Σ w_g²)`: unbiased for any group sizes (the
//! numerator's expectation is `σ²/N · (1 − Σ w_g²)`), and for `K'` equal groups the usual
//! `s²/K'` with `K' − 1` degrees of freedom (3 once four passes are in).

use super::{Film, Image, MAX_ERROR_GROUPS, QUANTUM};

/// Pixels whose mean luminance is below this fraction of the image's mean luminance are
/// left out of the relative error (their relative error is unbounded as the mean → 0).
pub const RELATIVE_ERROR_FLOOR: f64 = 0.01;

/// Rec. 709 luminance weights.
pub(super) const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// The image's error estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorEstimate {
    /// The mean relative standard error: the root mean square, over the pixels counted, of
    /// each pixel's estimated standard error of its mean luminance divided by that mean.
    pub relative: f64,
    /// Pixels counted: those whose mean luminance is at least [`RELATIVE_ERROR_FLOOR`] of
    /// the image's.
    pub pixels: u64,
    /// The luminance floor that was applied.
    pub floor: f64,
    /// The mean, over every pixel with an estimate and its three channels, of the
    /// estimated variance of the pixel's mean: the `variance` layer's average, the
    /// absolute counterpart of `relative` (what adds up over the parts of an image).
    pub mean_variance: f64,
}

/// `Σ w_g² (m_g − m)² / (1 − Σ w_g²)` of group sums `s` and counts `n` (one entry per
/// group), or `None` with fewer than two groups holding samples.
pub(super) fn variance_of_mean(s: &[f64], n: &[u64]) -> Option<f64> {
    let groups = n.iter().filter(|&&n| n > 0).count();
    if groups < 2 {
        return None;
    }
    let total: u64 = n.iter().sum();
    let total = total as f64;
    let mean = s.iter().sum::<f64>() / total;
    let (mut spread, mut w2) = (0.0, 0.0);
    for (&s, &n) in s.iter().zip(n).filter(|(_, n)| **n > 0) {
        let w = n as f64 / total;
        let d = s / n as f64 - mean;
        spread += w * w * d * d;
        w2 += w * w;
    }
    // E[spread] = σ²/N · (1 − Σ w²) for independent samples of variance σ².
    Some(spread / (1.0 - w2))
}

impl Film {
    /// Per pixel (top row first), the estimated variance of the mean of each channel and of
    /// the luminance, with the mean luminance: `None` where fewer than two error groups
    /// hold samples (everywhere in a film of one group).
    fn pixel_variances(&self) -> Vec<Option<([f64; 3], f64, f64)>> {
        let k = self.groups.count();
        self.top_row_first(|i, n| {
            let g = self.pixel_sums(i);
            let channel = |c: usize| -> [f64; MAX_ERROR_GROUPS] {
                std::array::from_fn(|j| g.get(j).map_or(0.0, |s| s[c] as f64 * QUANTUM))
            };
            let (r, gr, b) = (channel(0), channel(1), channel(2));
            let lum: [f64; MAX_ERROR_GROUPS] = std::array::from_fn(|j| {
                LUMINANCE[0] * r[j] + LUMINANCE[1] * gr[j] + LUMINANCE[2] * b[j]
            });
            let samples: u64 = n.iter().sum();
            let mean_y = lum.iter().sum::<f64>() / samples.max(1) as f64;
            Some((
                [
                    variance_of_mean(&r[..k], n)?,
                    variance_of_mean(&gr[..k], n)?,
                    variance_of_mean(&b[..k], n)?,
                ],
                variance_of_mean(&lum[..k], n)?,
                mean_y,
            ))
        })
    }

    /// True when the film's error groups give an error estimate (a film of
    /// [`ErrorGroups::Four`](super::ErrorGroups::Four); the estimate itself needs two
    /// passes too).
    pub fn estimates_error(&self) -> bool {
        self.groups.estimate_error()
    }

    /// The `variance` layer: per pixel and channel, the estimated variance of the pixel's
    /// mean (top row first); NaN where it cannot be estimated (fewer than two passes, or
    /// a film of one error group: see [`Film::estimates_error`]).
    pub fn variance_image(&self) -> Image {
        let data = self
            .pixel_variances()
            .into_iter()
            .map(|v| v.map_or([f32::NAN; 3], |(rgb, _, _)| rgb.map(|c| c as f32)))
            .collect();
        self.image(data)
    }

    /// Per pixel (top row first), the estimated variance of the pixel's mean luminance;
    /// NaN where it cannot be estimated (fewer than two passes, or one error group).
    pub fn luminance_variance_of_mean(&self) -> Vec<f64> {
        self.pixel_variances()
            .into_iter()
            .map(|v| v.map_or(f64::NAN, |(_, y, _)| y))
            .collect()
    }

    /// The image's mean relative standard error (see [`ErrorEstimate`]); `None` before two
    /// error groups hold samples (always with one group) or when no pixel is above the
    /// floor.
    pub fn error_estimate(&self) -> Option<ErrorEstimate> {
        // One walk over the film: each pixel's variances and mean luminance together.
        let known: Vec<([f64; 3], f64, f64)> =
            self.pixel_variances().into_iter().flatten().collect();
        if known.is_empty() {
            return None;
        }
        let mean_variance = known
            .iter()
            .map(|(rgb, _, _)| rgb.iter().sum::<f64>())
            .sum::<f64>()
            / (3 * known.len()) as f64;
        let image_mean = known.iter().map(|&(_, _, m)| m).sum::<f64>() / known.len() as f64;
        let floor = RELATIVE_ERROR_FLOOR * image_mean;
        let (mut sum, mut pixels) = (0.0, 0u64);
        for &(_, v, m) in &known {
            if m > 0.0 && m >= floor {
                sum += v / (m * m);
                pixels += 1;
            }
        }
        (pixels > 0).then(|| ErrorEstimate {
            relative: (sum / pixels as f64).sqrt(),
            pixels,
            floor,
            mean_variance,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::ErrorGroups;
    use crate::math::Vec3;

    #[test]
    fn equal_groups_give_the_sample_variance_over_k() {
        // Group means 1, 2, 3, 6 (one pass each): s² = 14/3, variance of the mean s²/4.
        let v = variance_of_mean(&[1.0, 2.0, 3.0, 6.0], &[1; 4]).unwrap();
        assert!((v - 14.0 / 12.0).abs() < 1e-12, "{v}");
        // Two passes per group, sums doubled: the same means, the same estimate.
        let v2 = variance_of_mean(&[2.0, 4.0, 6.0, 12.0], &[2; 4]).unwrap();
        assert!((v2 - v).abs() < 1e-12, "{v2}");
        assert_eq!(variance_of_mean(&[5.0, 0.0, 0.0, 0.0], &[1, 0, 0, 0]), None);
        assert_eq!(variance_of_mean(&[5.0], &[3]), None);
    }

    #[test]
    fn unequal_groups_are_estimated_without_bias() {
        // Standard normal samples in groups of 10, 10, 10 and 1 (and 5, 1, 0, 0): the true
        // variance of the mean is 1/N. Over 40 000 trials the mean estimate has a relative
        // standard error of about sqrt(2/df)/200 ≤ 0.005; allow 0.03. (K'/(K'−1) instead of
        // 1/(1 − Σw²) gives 0.92 and 0.56.)
        use rand_core::Rng;
        let mut rng = rand_pcg::Pcg32::new(7, 11);
        let mut normal = || {
            let u = (f64::from(rng.next_u32()) + 0.5) / 4_294_967_296.0;
            let v = f64::from(rng.next_u32()) / 4_294_967_296.0;
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        for n in [[10u64, 10, 10, 1], [5, 1, 0, 0]] {
            let total: u64 = n.iter().sum();
            let trials = 40_000;
            let mut sum = 0.0;
            for _ in 0..trials {
                let s: [f64; 4] = std::array::from_fn(|g| (0..n[g]).map(|_| normal()).sum());
                sum += variance_of_mean(&s, &n).unwrap();
            }
            let ratio = sum / trials as f64 * total as f64;
            assert!((ratio - 1.0).abs() < 0.03, "groups {n:?}: {ratio}");
        }
    }

    #[test]
    fn the_film_groups_passes_by_index() {
        // Pass p holds the value p: groups 0..3 hold passes {0,4}, {1,5}, {2,6}, {3,7},
        // means 2, 3, 4, 5; variance of the mean = (1/4)·s² = (1/4)·(5/3).
        let mut film = Film::with_layout(1, 1, false, ErrorGroups::Four);
        for p in 0..8 {
            film.add_pass(p, &[Vec3::splat(p as f32)], None);
        }
        let v = film.variance_image().data[0];
        for c in v {
            assert!((f64::from(c) - 5.0 / 12.0).abs() < 1e-6, "{c}");
        }
        let e = film.error_estimate().unwrap();
        // Mean luminance 3.5, standard error sqrt(5/12).
        assert!(
            (e.relative - (5.0f64 / 12.0).sqrt() / 3.5).abs() < 1e-9,
            "{e:?}"
        );
        assert_eq!(e.pixels, 1);
        assert!((e.mean_variance - 5.0 / 12.0).abs() < 1e-9, "{e:?}");
        let mut one = Film::with_layout(1, 1, false, ErrorGroups::Four);
        one.add_pass(0, &[Vec3::ONE], None);
        assert!(one.variance_image().data[0][0].is_nan());
        assert_eq!(one.error_estimate(), None);
    }

    #[test]
    fn a_film_of_one_group_has_no_estimate() {
        // The same passes as above in one group: the image is the same, the estimate none.
        let mut four = Film::with_layout(1, 1, false, ErrorGroups::Four);
        let mut one = Film::new(1, 1);
        for p in 0..8 {
            four.add_pass(p, &[Vec3::splat(p as f32)], None);
            one.add_pass(p, &[Vec3::splat(p as f32)], None);
        }
        assert_eq!(one.error_groups(), ErrorGroups::One);
        assert!(!one.estimates_error() && four.estimates_error());
        assert_eq!(one.mean(), four.mean());
        assert_eq!(one.sums(), &[[28i128 << 40; 3]]);
        assert_eq!(one.error_estimate(), None);
        assert!(one.variance_image().data[0].iter().all(|c| c.is_nan()));
        assert!(one.luminance_variance_of_mean()[0].is_nan());
    }
}
