//! Adaptive sampling's stopping rule (`render --adaptive T`): at fixed pass boundaries,
//! pixels stop once the passes they hold are their share of an allocation `n ∝ s` (`s`
//! a pixel's per-pass relative error), the one that minimises the image's relative
//! squared error for its cost, as a pure function of the film, so a render, its shards,
//! merges and resumes decide alike.
//!
//! - **Schedule.** Every pixel first gets [`AdaptiveRule::min_passes`] passes (Cycles'
//!   rule `max(4, ⌈16 / T^0.3⌉)`, rounded up to a whole round); after that a decision
//!   falls every [`ADAPTIVE_EVERY`] passes (16: four passes of each of the 4 error groups,
//!   so the groups stay equal). A pixel's passes stay consecutive (`0..stop`), so the
//!   Sobol sampler keeps its stratification per pixel.
//! - **Equal gain.** A pixel of per-pass relative variance `s²` holding `n` passes has a
//!   relative squared error `s²/n`, and one more pass takes `s²/n²` off it. Stopping each
//!   pixel at the same error `T` (`n = s²/T²`, the earlier rule, and Cycles') gives, at
//!   its cost, the uniform render's squared error at best, and measured 1.07–1.36× with the
//!   true variances (docs/adaptive.md). The allocation whose image error is `T` at the
//!   least cost is `n = s · s̄ / T²` (`s̄` the image's mean `s`): there every pixel's next
//!   pass gains the same, `T⁴/s̄²`, and the image's mean relative squared error is `T²`.
//!   So a pixel stops at pass `p` once `ŝ ≤ p·T²/s̄`: `T` is the image's relative error
//!   the render aims at, the noisiest pixels ending above it and the quiet ones below.
//! - **Statistic.** One pixel's estimate (the spread of its 4 group means) has 3 degrees of
//!   freedom: stopping on it alone stops pixels whose estimate is low by chance, and those
//!   are the pixels whose rare bright samples have not come yet — a dark bias. The rule
//!   pools the 7×7 window around the pixel ([`ADAPTIVE_POOL_RADIUS`]):
//!   `ŝ² = mean_j n_j v_j / (L_j² + f²)`, `n_j` pixel `j`'s samples, `v_j` the estimated
//!   variance of its mean luminance, `L_j` that mean, over the window (clipped at the
//!   image's edge), about 144 degrees of freedom. A 3×3 pool (the rule before,
//!   `equal-gain`) lost 1.6–1.9× uniform's error on a room lit through glass, whose noise
//!   is all fireflies: pixels whose 3×3 had not caught one yet estimated almost no
//!   variance and stopped at the minimum (docs/adaptive.md). The
//!   mean of the pixels' relative variances, not the ratio of their sums: in the ratio a
//!   light seen directly (no variance, a huge `L²`) swamps its noisy edge pixels, which
//!   then stop at the minimum with the largest absolute errors of the image. `s̄` is the
//!   mean of every pixel's own `ŝ`.
//! - **Leaving the pixel out.** Pixel `i`'s stop is decided on its neighbours' windows
//!   *without `i`*, and on `s̄` without `i`, so it depends on the other pixels' samples,
//!   not on its own: with `i` in, the pixels whose samples happen to be low (their spread
//!   is low too) stop first, a bias of −2.3e-4 relative on the analytic scene (7.6σ, with
//!   the equal-error rule; docs/adaptive.md). The price: a lone noisy pixel among quiet
//!   ones is not seen.
//! - **Dark pixels.** `f` is 0.1 in luminance ([`ADAPTIVE_FLOOR`], 1 being the display's
//!   white): a pixel much darker than that is held to an absolute error rather than a
//!   relative one, which would spend the most passes where the error is least visible —
//!   a dark pixel's error is seen against the display's black, not against its own
//!   value. `ŝ²/n` is then, pixel by pixel, the term of the relative error the renders
//!   are judged by, `mean((a − r)² / (r² + 0.01))`. Cycles divides by `sqrt(I)` (an
//!   absolute floor too, in between relative and absolute for every pixel). A floor
//!   relative to the image's mean luminance was tried first and dropped: on a lit object
//!   on black the background drags the mean down, the floor with it, and the render
//!   spends its passes on the shadows the metric (and the eye) hardly sees (at equal
//!   cost 1.06× uniform's error against 0.57× with this floor, both with the
//!   equal-error rule).
//! - **Neighbours.** A pixel stays active while a pixel of its 3×3 window is active and
//!   unconverged (Cycles' filter). A stopped pixel never starts again (its passes would no
//!   longer be consecutive).

use super::estimate::LUMINANCE;
use super::{Film, MAX_ERROR_GROUPS, QUANTUM};

/// Passes between two decisions (four of each error group).
pub const ADAPTIVE_EVERY: u32 = 16;

/// The floor `f` of the denominator `L² + f²`, in luminance (1: the display's white).
pub const ADAPTIVE_FLOOR: f64 = 0.1;

/// The pooled per-pass error of a pixel is over the `(2·r + 1)²` window around it: 7×7.
pub const ADAPTIVE_POOL_RADIUS: usize = 3;

/// The settings keys that record the schedule in a state header.
pub const ADAPTIVE_KEY: &str = "adaptive";
/// The settings key of the minimum passes.
pub const ADAPTIVE_MIN_KEY: &str = "adaptive_min";
/// The settings key of the passes between decisions.
pub const ADAPTIVE_EVERY_KEY: &str = "adaptive_every";
/// The settings key of the rule's name ([`ADAPTIVE_RULE`]). A state without it was
/// decided by the equal-error rule of earlier versions, one with `equal-gain` by
/// the equal-gain rule pooled over 3×3; neither resumes here.
pub const ADAPTIVE_RULE_KEY: &str = "adaptive_rule";
/// The name of the rule [`Film::adaptive_stop`] decides by: equal gain, pooled over 7×7.
pub const ADAPTIVE_RULE: &str = "equal-gain-7x7";
/// The name the equal-gain rule pooled over 3×3 (earlier versions) recorded.
pub const ADAPTIVE_RULE_3X3: &str = "equal-gain";

/// When and on what adaptive sampling stops pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveRule {
    /// The image's relative error the allocation aims at (`T`: a pixel stops once its
    /// pooled per-pass relative error is at most `passes · T² / s̄`).
    pub threshold: f64,
    /// Passes every pixel gets before the first decision (a multiple of `every`).
    pub min_passes: u32,
    /// Passes between decisions.
    pub every: u32,
}

impl AdaptiveRule {
    /// The rule for `threshold` with `min_passes` (default: Cycles' rule), rounded up to
    /// a whole number of rounds of [`ADAPTIVE_EVERY`] passes.
    pub fn new(threshold: f64, min_passes: Option<u32>) -> AdaptiveRule {
        let every = ADAPTIVE_EVERY;
        let min = min_passes.unwrap_or_else(|| Self::cycles_min(threshold));
        AdaptiveRule {
            threshold,
            min_passes: min.max(1).div_ceil(every).saturating_mul(every),
            every,
        }
    }

    /// Cycles' minimum: `max(4, ⌈16 / T^0.3⌉)`.
    pub fn cycles_min(threshold: f64) -> u32 {
        let m = (16.0 / threshold.powf(0.3)).ceil();
        (m.min(f64::from(u32::MAX / 2)) as u32).max(4)
    }

    /// True if a decision falls before pass `pass`.
    pub fn is_boundary(&self, pass: u32) -> bool {
        pass >= self.min_passes && (pass - self.min_passes).is_multiple_of(self.every)
    }

    /// The first decision after pass `pass` (the end of the round `pass` is in).
    pub fn next_boundary(&self, pass: u32) -> u32 {
        if pass < self.min_passes {
            self.min_passes
        } else {
            pass.saturating_add(self.every - (pass - self.min_passes) % self.every)
        }
    }

    /// The state header's settings of the rule.
    pub fn settings(&self) -> [(&'static str, String); 4] {
        [
            (ADAPTIVE_RULE_KEY, ADAPTIVE_RULE.to_string()),
            (ADAPTIVE_KEY, self.threshold.to_string()),
            (ADAPTIVE_MIN_KEY, self.min_passes.to_string()),
            (ADAPTIVE_EVERY_KEY, self.every.to_string()),
        ]
    }

    /// The rule a state header's settings record, `Ok(None)` for a uniform render.
    pub fn from_settings(
        get: impl Fn(&str) -> Option<String>,
    ) -> Result<Option<AdaptiveRule>, String> {
        let Some(t) = get(ADAPTIVE_KEY) else {
            return Ok(None);
        };
        match get(ADAPTIVE_RULE_KEY) {
            Some(r) if r == ADAPTIVE_RULE => {}
            Some(r) if r == ADAPTIVE_RULE_3X3 => {
                return Err(format!(
                    "its adaptive passes were decided by the {ADAPTIVE_RULE_3X3} rule pooled over 3×3 of an earlier pathlight, and this one pools over 7×7 ({ADAPTIVE_RULE}); it merges and writes outputs, but render it again to go on"
                ));
            }
            Some(r) => {
                return Err(format!(
                    "adaptive rule '{r}' is not one this pathlight renders ({ADAPTIVE_RULE})"
                ));
            }
            None => {
                return Err(format!(
                    "its adaptive passes were decided by the equal-error rule of an earlier pathlight, and this one decides by the {ADAPTIVE_RULE} rule; it merges and writes outputs, but render it again to go on"
                ));
            }
        }
        let threshold: f64 = t
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite() && *t > 0.0)
            .ok_or_else(|| format!("adaptive threshold '{t}' is not a positive number"))?;
        let num = |k: &str| -> Result<u32, String> {
            let v = get(k).ok_or_else(|| format!("{ADAPTIVE_KEY} without {k}"))?;
            v.parse()
                .ok()
                .filter(|&n: &u32| n > 0)
                .ok_or_else(|| format!("{k} '{v}' is not a positive pass count"))
        };
        let (min_passes, every) = (num(ADAPTIVE_MIN_KEY)?, num(ADAPTIVE_EVERY_KEY)?);
        if every != ADAPTIVE_EVERY || !min_passes.is_multiple_of(every) {
            return Err(format!(
                "adaptive schedule {min_passes} + every {every} passes is not one this pathlight renders (every {ADAPTIVE_EVERY}, from a multiple of it)"
            ));
        }
        Ok(Some(AdaptiveRule {
            threshold,
            min_passes,
            every,
        }))
    }
}

impl Film {
    /// Per pixel, film order (row 0 first): the estimated relative variance of one pass,
    /// `n · v / (L² + f²)` (`n` the pixel's samples, `v` the estimated variance of its
    /// mean luminance, `L` that mean; `None` before two groups hold samples).
    fn per_pass_relative_variances(&self) -> Vec<Option<f64>> {
        let (w, h) = (self.width(), self.height());
        let k = self.groups.count();
        let f2 = ADAPTIVE_FLOOR * ADAPTIVE_FLOOR;
        // Top row first, as the film's walks go.
        let top: Vec<Option<f64>> = self.top_row_first(|i, n| {
            let g = self.pixel_sums(i);
            let lum: [f64; MAX_ERROR_GROUPS] = std::array::from_fn(|j| {
                g.get(j).map_or(0.0, |s| {
                    (0..3).map(|c| LUMINANCE[c] * s[c] as f64).sum::<f64>() * QUANTUM
                })
            });
            let samples: u64 = n.iter().sum();
            let mean = lum.iter().sum::<f64>() / samples.max(1) as f64;
            super::estimate::variance_of_mean(&lum[..k], n)
                .map(|v| samples as f64 * v / (mean * mean + f2))
        });
        let mut out = vec![None; w * h];
        for row in 0..h {
            for x in 0..w {
                out[(h - 1 - row) * w + x] = top[row * w + x];
            }
        }
        out
    }

    /// The decision of `rule` before pass `pass` (a boundary, with the film holding passes
    /// `0..pass`, so every active pixel has `pass` of them): stops every active pixel `i`
    /// none of whose 3×3 window is an open pixel `j`, one that is active and whose pooled
    /// per-pass error `ŝ`, over `j`'s 7×7 window without `i`, is above `pass · T² / s̄`, with
    /// `s̄` the image's mean per-pass error without `i` (see the module doc). Returns how
    /// many pixels stopped; deciding twice at one boundary stops no more.
    pub fn adaptive_stop(&mut self, rule: &AdaptiveRule, pass: u32) -> usize {
        self.adaptive_stop_pooled(rule, pass, ADAPTIVE_POOL_RADIUS)
    }

    /// [`Film::adaptive_stop`] with the per-pass error pooled over the
    /// `(2·radius + 1)²` window (clipped at the image's edge) instead of
    /// [`ADAPTIVE_POOL_RADIUS`]'s; the neighbours that keep a pixel active stay those
    /// within one pixel. For measuring the pooling (`tests/adaptive_causes.rs`); renders
    /// decide by `adaptive_stop`. `radius` is at least 1.
    #[doc(hidden)]
    pub fn adaptive_stop_pooled(&mut self, rule: &AdaptiveRule, pass: u32, radius: usize) -> usize {
        let (w, h) = (self.width(), self.height());
        let q = self.per_pass_relative_variances();
        let square = move |i: usize, k: usize| {
            let (x, y) = (i % w, i / w);
            (y.saturating_sub(k)..(y + k + 1).min(h)).flat_map(move |r| {
                (x.saturating_sub(k)..(x + k + 1).min(w)).map(move |c| r * w + c)
            })
        };
        let radius = radius.max(1);
        let window = |i: usize| square(i, 1);
        let pool = |i: usize| square(i, radius);
        // The image's sum of per-pass errors `ŝ = sqrt(q)` and how many pixels have one
        // (summed in film order, so every process gets the same bits).
        let (s_sum, s_known) = q
            .iter()
            .flatten()
            .fold((0.0, 0u64), |(s, n), v| (s + v.sqrt(), n + 1));
        // Each window's sum of `q`, with how many pixels it has and how many of them have
        // no estimate.
        let sums: Vec<(f64, u32, u32)> = (0..w * h)
            .map(|j| {
                pool(j).fold((0.0, 0, 0), |(s, n, u), r| match q[r] {
                    Some(v) => (s + v, n + 1, u),
                    None => (s, n + 1, u + 1),
                })
            })
            .collect();
        let t2 = rule.threshold * rule.threshold;
        // The per-pass error at which pixel `i`'s windows count as converged: the image
        // mean `s̄` without `i`. No variance anywhere else: everything has converged.
        let level = |i: usize| -> f64 {
            let (s, n) = match q[i] {
                Some(v) => (s_sum - v.sqrt(), s_known - 1),
                None => (s_sum, s_known),
            };
            let s_bar = s.max(0.0) / n.max(1) as f64;
            if s_bar > 0.0 {
                f64::from(pass) * t2 / s_bar
            } else {
                f64::INFINITY
            }
        };
        let open = |j: usize, i: usize, level: f64| -> bool {
            if !self.is_active(j) {
                return false;
            }
            let (mut s, mut n, mut u) = sums[j];
            n -= 1;
            match q[i] {
                Some(v) => s -= v,
                None => u -= 1,
            }
            // Rounding can leave a hair below 0 of a window whose variance is i's.
            let s = s.max(0.0);
            // A window with no estimate, or only i, is not known to have converged; one
            // whose other pixels have no variance (black, or a light seen) has.
            u > 0 || n == 0 || (s / f64::from(n)).sqrt() > level
        };
        let stop: Vec<usize> = (0..w * h)
            .filter(|&i| {
                let l = level(i);
                self.is_active(i) && !window(i).any(|j| open(j, i, l))
            })
            .collect();
        self.stop_pixels(pass, stop)
    }

    /// The `samples` layer: each pixel's passes (top row first, the count in every
    /// channel).
    pub fn samples_image(&self) -> super::Image {
        let data = self.top_row_first(|i, _| [self.pixel_passes(i) as f32; 3]);
        self.image(data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::ErrorGroups;
    use crate::math::Vec3;

    #[test]
    fn the_schedule_follows_cycles_and_whole_rounds() {
        // 16 / 0.01^0.3 = 63.7 → 64; 16 / 0.1^0.3 = 31.9 → 32.
        assert_eq!(AdaptiveRule::cycles_min(0.01), 64);
        assert_eq!(AdaptiveRule::cycles_min(0.1), 32);
        assert_eq!(AdaptiveRule::cycles_min(1e9), 4);
        let r = AdaptiveRule::new(0.05, None);
        // 16 / 0.05^0.3 = 39.3 → 40 → 48.
        assert_eq!((r.min_passes, r.every), (48, 16));
        assert!(!r.is_boundary(32) && r.is_boundary(48) && r.is_boundary(64));
        assert!(!r.is_boundary(56));
        assert_eq!(r.next_boundary(0), 48);
        assert_eq!(r.next_boundary(48), 64);
        assert_eq!(r.next_boundary(50), 64);
        assert_eq!(AdaptiveRule::new(0.05, Some(1)).min_passes, 16);
        let get = |k: &str| {
            r.settings()
                .into_iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v)
        };
        assert_eq!(AdaptiveRule::from_settings(get), Ok(Some(r)));
        assert_eq!(AdaptiveRule::from_settings(|_| None), Ok(None));
        let bad = |k: &str| (k == ADAPTIVE_KEY).then(|| "-1".to_string());
        assert!(AdaptiveRule::from_settings(bad).is_err());
        // A state of the equal-error rule (no rule key) does not resume under this one.
        let old = |k: &str| get(k).filter(|_| k != ADAPTIVE_RULE_KEY);
        let err = AdaptiveRule::from_settings(old).unwrap_err();
        assert!(err.contains("equal-error rule"), "{err}");
        // Nor does one of the equal-gain rule pooled over 3×3 (its decisions differ).
        assert_eq!(ADAPTIVE_RULE, "equal-gain-7x7");
        let pooled_3x3 = |k: &str| match k {
            ADAPTIVE_RULE_KEY => Some(ADAPTIVE_RULE_3X3.to_string()),
            _ => get(k),
        };
        let err = AdaptiveRule::from_settings(pooled_3x3).unwrap_err();
        assert!(
            err.contains("pooled over 3×3") && !err.contains('\n'),
            "{err}"
        );
    }

    /// A `width`×1 film whose pixels in `noisy` alternate 0, 2 over the passes and the
    /// rest are constant.
    fn film_with_noisy(width: usize, noisy: &[usize], passes: u32) -> Film {
        let mut film = Film::with_layout(width, 1, false, ErrorGroups::Four);
        for p in 0..passes {
            let row: Vec<Vec3> = (0..width)
                .map(|i| match noisy.contains(&i) {
                    true => Vec3::splat(if p % 2 == 0 { 0.0 } else { 2.0 }),
                    false => Vec3::ONE,
                })
                .collect();
            film.add_pass(p, &row, None);
        }
        film
    }

    fn active(film: &Film) -> Vec<bool> {
        (0..film.width()).map(|i| film.is_active(i)).collect()
    }

    /// `n` trues, then falses, `width` in all.
    fn first(n: usize, width: usize) -> Vec<bool> {
        (0..width).map(|i| i < n).collect()
    }

    #[test]
    fn converged_pixels_stop_and_the_neighbours_of_noisy_ones_stay() {
        // A 12×1 film: pixels 0 and 1 alternate 0, 2 (groups 0, 2 see 0 and 1, 3 see 2:
        // an estimate far from 0); 2..11 have no variance. Pixel 0's pooled error without
        // itself is pixel 1's, and the other way round: both stay. Pooled over 7×7 (3
        // pixels either side here), pixel j's window holds the noisy 1 for j ≤ 4, so a
        // pixel stays beside such a j: 2..5 stay (5 beside 4, whose window without 5
        // holds 1), 6..11 stop. (Over 3×3, 4..11 would stop.)
        let mut film = film_with_noisy(12, &[0, 1], 16);
        let rule = AdaptiveRule::new(0.01, Some(16));
        assert_eq!(film.adaptive_stop(&rule, 16), 6);
        assert_eq!(active(&film), first(6, 12));
        assert_eq!(film.active_count(), 6);
        // The same decision again stops nothing more.
        assert_eq!(film.adaptive_stop(&rule, 16), 0);
        let pixels = [0, 1, 2, 3, 4, 5];
        film.add_active_pass(16, &pixels, &[Vec3::splat(1.0); 6], None);
        assert_eq!(
            (0..12).map(|i| film.pixel_passes(i)).collect::<Vec<_>>(),
            [17, 17, 17, 17, 17, 17, 16, 16, 16, 16, 16, 16]
        );
        assert_eq!(film.pixel_passes_total(), 17 * 6 + 16 * 6);
        // Each pixel's mean is over its own passes.
        let mean = film.mean();
        assert_eq!(mean.data[11], [1.0; 3]);
        assert!((mean.data[0][0] - 17.0 / 17.0).abs() < 1e-6);
        assert_eq!(film.samples_image().data[1], [17.0; 3]);
        // The price of leaving a pixel out of its own statistic: a lone noisy pixel among
        // quiet ones is not seen, and stops with them, while its neighbours up to 4 away
        // (beside a window that holds it) stay.
        let mut lone = film_with_noisy(12, &[0], 16);
        lone.adaptive_stop(&rule, 16);
        let mut expect = first(5, 12);
        expect[0] = false;
        assert_eq!(active(&lone), expect);
    }

    #[test]
    fn the_rule_pools_over_7x7_and_other_pools_reach_less_far() {
        let rule = AdaptiveRule::new(0.01, Some(16));
        let base = film_with_noisy(12, &[0, 1], 16);
        let pooled = |radius: usize| {
            let mut f = base.clone();
            f.adaptive_stop_pooled(&rule, 16, radius);
            active(&f)
        };
        let mut a = base.clone();
        a.adaptive_stop(&rule, 16);
        assert_eq!(active(&a), pooled(3));
        // Pixel j's window holds the noisy 1 for j ≤ 1 + radius, so pixels up to
        // 2 + radius stay: 3×3 keeps 0..3, 5×5 0..4, 7×7 0..5.
        assert_eq!(pooled(1), first(4, 12));
        assert_eq!(pooled(2), first(5, 12));
        assert_eq!(pooled(3), first(6, 12));
    }

    #[test]
    fn a_threshold_that_stops_nothing_keeps_the_uniform_film() {
        // Every pixel noisy: at a threshold of 1e-300 none converges, and the film stays
        // the uniform one, with no per-pixel stops at all.
        let mut film = Film::with_layout(3, 2, false, ErrorGroups::Four);
        for p in 0..16 {
            film.add_pass(p, &[Vec3::splat((p % 3) as f32); 6], None);
        }
        let before = film.clone();
        assert_eq!(
            film.adaptive_stop(&AdaptiveRule::new(1e-300, Some(16)), 16),
            0
        );
        assert!(!film.has_stops() && film.active_count() == 6);
        assert_eq!(film.mean(), before.mean());
        // A threshold of 1e300 stops all of them.
        assert_eq!(
            film.adaptive_stop(&AdaptiveRule::new(1e300, Some(16)), 16),
            6
        );
        assert_eq!(film.active_count(), 0);
    }
}
