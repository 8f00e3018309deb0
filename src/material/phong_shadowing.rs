//! Smith's shadowing for the Phong distribution `D = (e+2)/(2π) cos^e θm`, exact to the
//! interpolation error of a table built once.
//!
//! In slope space Phong's normals are a bivariate Student t: the slope density is
//! `P22(r) = (e+2)/(2π) (1 + r²)^{-(e+4)/2}`, whose marginal along any direction is
//! `P2(q) = c (1 + q²)^{-(e+3)/2}`, `c = Γ((e+3)/2) / (√π Γ((e+2)/2))`. Smith's
//! `Λ(ωo) = (1/μ) ∫_μ^∞ (q − μ) P2(q) dq` with `μ = cot θo`. Written with the width
//! `α = sqrt(2/(e+2))` (the one Beckmann and GGX use) and `a = μ / α`, `W = a Λ` is
//!
//! `W(x, a) = cα (1 + x a²)^{-(1/x − 1/2)} / (2 − x) − (a/2) I_{1/(1+x a²)}(1/x, 1/2)`,
//!
//! with `x = α² = 2/(e+2)` and `I` the regularised incomplete beta function (the tail of
//! the t distribution); as `e → ∞` (`x → 0`) it tends to Beckmann's
//! `W = e^{−a²}/(2√π) − (a/2) erfc(a)`. `W` is finite and continuous over `x ∈ [0, 1]`
//! (`e ≥ 0`) and `y = a / (1 + a) ∈ [0, 1]` (grazing to normal incidence; smooth but at
//! `y = 1`, where it vanishes), so it is computed in f64 once on a grid of that square
//! and interpolated (cubically in `x`, linearly in `y`), and
//! `G1 = 1 / (1 + Λ) = a / (a + W)`. The relative error of `G1` from interpolation is
//! `|δW| / (a + W)`, below 5e-6 over the whole square (measured 3.9e-6, near `a = 1` of
//! the Beckmann limit; checked by the tests against the formula and, independently,
//! against a brute-force integral of `D` over the microfacet normals).
#![forbid(unsafe_code)]

use std::f64::consts::PI;
use std::sync::OnceLock;

/// Table steps in `x = α²` (rows, `x = 0` the Beckmann limit, `x = 1` exponent 0).
const ROWS: usize = 32;
/// Table steps in `y = a / (1 + a)` (columns, `y = 0` grazing, `y = 1` the normal).
const COLS: usize = 256;

type Table = [[f32; COLS + 1]; ROWS + 1];

static TABLE: OnceLock<Box<Table>> = OnceLock::new();

/// The table of `W(x, y)`, built on first use (about 9 000 incomplete beta evaluations).
fn table() -> &'static Table {
    TABLE.get_or_init(|| {
        let mut t = Box::new([[0.0f32; COLS + 1]; ROWS + 1]);
        for (r, row) in t.iter_mut().enumerate() {
            let x = r as f64 / ROWS as f64;
            for (c, w) in row.iter_mut().enumerate() {
                let y = c as f64 / COLS as f64;
                // Below 1e-30 (far from grazing at high exponents) W is stored as 0: its
                // effect on G1, W / a, is nil, and f32 subnormals would slow every
                // interpolation that touches them by a hundred cycles.
                let v = w_exact(x, y);
                *w = if v < 1e-30 { 0.0 } else { v as f32 };
            }
        }
        t
    })
}

/// Phong's Smith `G1` for one exponent: the four table rows about its `x = α²` and their
/// cubic (four-point Lagrange) weights, so that a call interpolates only in `y`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhongShadowing {
    /// First of the four rows (shifted inwards at the table's edges).
    base: usize,
    weights: [f32; 4],
}

impl PhongShadowing {
    /// The shadowing of the Phong distribution of width `width = sqrt(2/(e+2))`.
    pub(super) fn new(width: f32) -> Self {
        let fx = (width * width).clamp(0.0, 1.0) * ROWS as f32;
        let base = (fx as usize).saturating_sub(1).min(ROWS - 3);
        let s = fx - base as f32;
        let (s1, s2, s3) = (s - 1.0, s - 2.0, s - 3.0);
        PhongShadowing {
            base,
            weights: [
                -s1 * s2 * s3 / 6.0,
                s * s2 * s3 / 2.0,
                -s * s1 * s3 / 2.0,
                s * s1 * s2 / 6.0,
            ],
        }
    }

    /// `G1` for a direction at `cos > 0` from the normal, `sin_alpha = width · sin θ`.
    #[inline]
    pub(super) fn g1(&self, cos: f32, sin_alpha: f32) -> f32 {
        if sin_alpha == 0.0 {
            return 1.0;
        }
        // y = a / (1 + a) with a = cos / (α sin); G1 = a / (a + W).
        let w = self.w(cos / (cos + sin_alpha));
        cos / (cos + sin_alpha * w)
    }

    /// `W` at this exponent and `y` (clamped to `[0, 1]`): cubic in `x` by the weights,
    /// linear in `y`.
    #[inline]
    fn w(&self, y: f32) -> f32 {
        let rows = &table()[self.base..self.base + 4];
        let fy = y.clamp(0.0, 1.0) * COLS as f32;
        let c = (fy as usize).min(COLS - 1);
        let ty = fy - c as f32;
        let mut w = 0.0;
        for (row, weight) in rows.iter().zip(self.weights) {
            w += weight * (row[c] + ty * (row[c + 1] - row[c]));
        }
        w
    }
}

/// `W(x, y)` interpolated in the table, `x` and `y` clamped to `[0, 1]`.
#[cfg(test)]
fn w_interpolated(x: f32, y: f32) -> f32 {
    PhongShadowing::new(x.sqrt()).w(y)
}

/// `W = a Λ` at `x = α² ∈ [0, 1]` and `y = a / (1 + a) ∈ [0, 1]`, in f64 from the formula in
/// the module's documentation.
fn w_exact(x: f64, y: f64) -> f64 {
    if y >= 1.0 {
        // The normal: nothing is shadowed (W → 0 as a → ∞ for every e ≥ 0).
        return 0.0;
    }
    let a = y / (1.0 - y);
    if x == 0.0 {
        return (-a * a).exp() / (2.0 * PI.sqrt()) - 0.5 * a * erfc(a);
    }
    let k = 1.0 / x; // (e + 2) / 2
    let c_alpha = (x / PI).sqrt() * (ln_gamma(k + 0.5) - ln_gamma(k)).exp();
    let u = 1.0 + x * a * a;
    let first = c_alpha * u.powf(-(k - 0.5)) / (2.0 - x);
    // The t distribution's tail beyond a: I_z(k, 1/2) with z = 1/u, 1 − z = x a² / u.
    let tail = 0.5 * beta_regularized(k, 0.5, 1.0 / u, x * a * a / u);
    (first - a * tail).max(0.0)
}

/// `ln Γ(z)` for `z ≥ 0.5`: Lanczos' approximation (g = 7, 9 terms), relative error ~1e-15.
fn ln_gamma(z: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let z = z - 1.0;
    let sum = C
        .iter()
        .enumerate()
        .skip(1)
        .fold(C[0], |s, (i, c)| s + c / (z + i as f64));
    let t = z + 7.5;
    0.5 * (2.0 * PI).ln() + (z + 0.5) * t.ln() - t + sum.ln()
}

/// The regularised incomplete beta function `I_z(a, b)`, `zc = 1 − z` given separately
/// to keep its precision; continued fraction (Numerical Recipes' `betai`).
fn beta_regularized(a: f64, b: f64, z: f64, zc: f64) -> f64 {
    if z <= 0.0 {
        return 0.0;
    }
    if zc <= 0.0 {
        return 1.0;
    }
    let front = (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * z.ln() + b * zc.ln()).exp();
    if z < (a + 1.0) / (a + b + 2.0) {
        front * beta_fraction(a, b, z) / a
    } else {
        1.0 - front * beta_fraction(b, a, zc) / b
    }
}

/// The continued fraction of [`beta_regularized`], by the modified Lentz method.
fn beta_fraction(a: f64, b: f64, z: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let nonzero = |v: f64| if v.abs() < TINY { TINY } else { v };
    let mut c = 1.0;
    let mut d = 1.0 / nonzero(1.0 - qab * z / qap);
    let mut h = d;
    for m in 1..=500 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * z / ((qam + m2) * (a + m2));
        d = 1.0 / nonzero(1.0 + aa * d);
        c = nonzero(1.0 + aa / c);
        h *= d * c;
        let aa = -(a + m) * (qab + m) * z / ((a + m2) * (qap + m2));
        d = 1.0 / nonzero(1.0 + aa * d);
        c = nonzero(1.0 + aa / c);
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// `erfc(a)` for `a ≥ 0`, to ~1e-13: the Taylor series of erf below 3, the continued
/// fraction of erfc above.
fn erfc(a: f64) -> f64 {
    if a < 3.0 {
        // erf(a) = 2/√π Σ (−1)^n a^{2n+1} / (n! (2n+1)).
        let (mut term, mut sum) = (a, a);
        for n in 1..200 {
            let n = n as f64;
            term *= -a * a / n;
            let add = term / (2.0 * n + 1.0);
            sum += add;
            if add.abs() < 1e-17 * sum.abs() {
                break;
            }
        }
        1.0 - 2.0 / PI.sqrt() * sum
    } else {
        // erfc(a) = e^{−a²}/√π · 1/(a + (1/2)/(a + 1/(a + (3/2)/(a + …)))).
        let mut f = a;
        for n in (1..=60).rev() {
            f = a + (n as f64 / 2.0) / f;
        }
        (-a * a).exp() / (PI.sqrt() * f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_functions_match_reference_values() {
        // ln Γ at known points; erfc against tabulated values; I_z(1, 1/2) = 1 − √(1−z).
        for (z, want) in [
            (0.5, 0.5 * PI.ln()),
            (1.0, 0.0),
            (3.5, (15.0 / 8.0 * PI.sqrt()).ln()),
            (30.0, 71.257_038_967_168_01),
        ] {
            assert!(
                (ln_gamma(z) - want).abs() < 1e-12,
                "ln Γ({z}) = {}",
                ln_gamma(z)
            );
        }
        for (a, want) in [
            (0.0, 1.0),
            (0.5, 0.479_500_122_186_953_5),
            (1.0, 0.157_299_207_050_285_13),
            (2.0, 0.004_677_734_981_047_266),
            (3.0, 2.209_049_699_858_544e-5),
            (4.0, 1.541_725_790_028_002e-8),
        ] {
            assert!(
                (erfc(a) - want).abs() < 1e-13 * want.max(1e-3),
                "erfc({a}) = {}",
                erfc(a)
            );
        }
        for z in [0.01f64, 0.3, 0.7, 0.99] {
            let want = 1.0 - (1.0 - z).sqrt();
            let got = beta_regularized(1.0, 0.5, z, 1.0 - z);
            assert!((got - want).abs() < 1e-13, "I_{z}(1, 1/2) = {got}");
        }
    }

    /// Relative error of `G1 = a / (a + W)` when `W` is off by `dw`.
    fn g1_relative_error(dw: f64, y: f64, w: f64) -> f64 {
        let a = y / (1.0 - y);
        dw.abs() / (a + w)
    }

    #[test]
    fn interpolation_error_is_within_its_bound() {
        // Bilinear interpolation errs most inside a cell: compare the table with the
        // formula at every cell's centre and at its edges' midpoints.
        let mut worst = (0.0f64, 0.0, 0.0);
        for r in 0..ROWS {
            for c in 0..COLS {
                for (dx, dy) in [(0.5, 0.5), (0.0, 0.5), (0.5, 0.0)] {
                    let x = (r as f64 + dx) / ROWS as f64;
                    let y = (c as f64 + dy) / COLS as f64;
                    let exact = w_exact(x, y);
                    let got = w_interpolated(x as f32, y as f32) as f64;
                    let err = g1_relative_error(got - exact, y, exact);
                    if err > worst.0 {
                        worst = (err, x, y);
                    }
                }
            }
        }
        println!(
            "worst relative G1 error {:.2e} at x = {:.4}, y = {:.4}",
            worst.0, worst.1, worst.2
        );
        assert!(worst.0 < 5e-6, "relative G1 error {worst:?}");
    }

    /// Λ(θo) of Phong exponent `e` by brute force: `(1/cos θo) ∫ max(0, −ωo·m) D(m) dωm`,
    /// the back-facing microfacets' projected area, by the midpoint rule on `n × n`
    /// (θm, φm) cells of the hemisphere (φm over [0, π], doubled by symmetry).
    fn lambda_brute_force(e: f64, theta_o: f64, n: usize) -> f64 {
        let (so, co) = theta_o.sin_cos();
        let (dt, dp) = (0.5 * PI / n as f64, PI / n as f64);
        let cos_phi: Vec<f64> = (0..n).map(|j| ((j as f64 + 0.5) * dp).cos()).collect();
        let mut sum = 0.0;
        for i in 0..n {
            let (s, c) = ((i as f64 + 0.5) * dt).sin_cos();
            let d = (e + 2.0) / (2.0 * PI) * c.powf(e);
            let row: f64 = cos_phi
                .iter()
                .map(|cp| (-(so * s * cp + co * c)).max(0.0))
                .sum();
            sum += d * s * row;
        }
        2.0 * sum * dt * dp / co
    }

    #[test]
    fn phong_lambda_matches_a_brute_force_integral() {
        // The table (formula and interpolation) against an integral of D itself over the
        // microfacet normals, which shares nothing with the slope-space derivation. The
        // 2000 × 2000 midpoint grid's G1 moves by at most 5e-6 from 1000 × 1000's on these
        // cases, so (error ∝ h²) it is within 2e-6 of the integral; interpolation adds
        // < 5e-6, so the two G1 must agree to 1e-5 relative.
        for e in [0.0f64, 0.5, 1.0, 2.0, 5.0, 10.0, 37.0, 100.0] {
            let width = (2.0 / (e + 2.0)).sqrt() as f32;
            for theta in [10.0f64, 45.0, 70.0, 80.0, 85.0, 89.0] {
                let t = theta.to_radians();
                let brute = 1.0 / (1.0 + lambda_brute_force(e, t, 2000));
                let (s, c) = t.sin_cos();
                let table = PhongShadowing::new(width).g1(c as f32, width * s as f32) as f64;
                let rel = (table / brute - 1.0).abs();
                println!(
                    "exponent {e} at {theta}°: G1 {table:.7} table, {brute:.7} brute force ({rel:.1e})"
                );
                assert!(
                    rel < 1e-5,
                    "exponent {e} at {theta}°: G1 {table} from the table, {brute} by brute force"
                );
            }
        }
    }

    #[test]
    fn large_exponents_tend_to_beckmann() {
        // x → 0 is the Beckmann limit: the row x = 0 is Beckmann's W (erfc), and e = 10^6
        // differs from it by O(1/e).
        let width = (2.0f64 / 1e6).sqrt();
        for a in [0.05f64, 0.3, 1.0, 2.0, 4.0] {
            let y = a / (1.0 + a);
            let phong = w_interpolated(width as f32 * width as f32, y as f32) as f64;
            let beckmann = (-a * a).exp() / (2.0 * PI.sqrt()) - 0.5 * a * erfc(a);
            assert!(
                g1_relative_error(phong - beckmann, y, beckmann) < 1e-5,
                "a = {a}: W {phong} against Beckmann's {beckmann}"
            );
        }
    }

    #[test]
    fn exponent_zero_is_ggx_of_width_one() {
        // Phong's D at exponent 0 is 1/π, GGX's at width 1 too, whose closed-form
        // Λ = (√(1 + tan²θ) − 1) / 2 the table must therefore reproduce.
        for theta in [5.0f64, 30.0, 60.0, 80.0, 88.0, 89.9] {
            let (s, c) = theta.to_radians().sin_cos();
            let ggx = 2.0 / (1.0 + (1.0 + (s / c).powi(2)).sqrt());
            let table = PhongShadowing::new(1.0).g1(c as f32, s as f32) as f64;
            assert!(
                (table / ggx - 1.0).abs() < 5e-6,
                "{theta}°: G1 {table} from the table, {ggx} in closed form"
            );
        }
    }
}
