//! Small geometric vocabulary shared by every module: glam re-exports, [`Ray`],
//! an orthonormal [`Frame`] and a robust ray-origin offset.
#![forbid(unsafe_code)]

use crate::lanes::{Basis, Bits, Real, V3};
pub use glam::{Quat, Vec2, Vec3};

/// A ray `origin + t·dir`, valid for `t` in `[tmin, tmax)`.
///
/// `dir` need not be normalised; `t` is measured in units of `dir`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
    pub tmin: f32,
    pub tmax: f32,
}

impl Ray {
    /// A ray over `[0, ∞)`.
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Ray {
            origin,
            dir,
            tmin: 0.0,
            tmax: f32::INFINITY,
        }
    }

    /// A ray over `[tmin, tmax)`.
    pub fn segment(origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> Self {
        Ray {
            origin,
            dir,
            tmin,
            tmax,
        }
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.dir
    }

    /// True when the ray can be traced: finite origin, finite non-zero direction and an
    /// interval with `0 ≤ tmin < tmax` (`tmin` finite, `tmax` may be +∞). Backends return
    /// "no hit" for any other ray. (A negative `tmin` aborts Debian's Embree 3, which is
    /// built with assertions, and would make the backends disagree.)
    #[inline]
    pub fn is_valid(&self) -> bool {
        self.origin.is_finite()
            && self.dir.is_finite()
            && self.dir.length_squared() > 0.0
            && self.tmin >= 0.0
            && self.tmin < self.tmax
    }
}

/// An orthonormal basis whose `z` axis is a given unit vector.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub x: Vec3,
    pub y: Vec3,
    pub z: Vec3,
}

impl Frame {
    /// Builds a frame around the unit vector `n` ([`Basis::from_z`], one lane).
    pub fn from_z(n: Vec3) -> Self {
        let b = Basis::from_z(V3::from(n));
        Frame {
            x: b.x.into(),
            y: b.y.into(),
            z: n,
        }
    }

    /// Local coordinates → world.
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        v.x * self.x + v.y * self.y + v.z * self.z
    }

    /// World → local coordinates.
    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.x), v.dot(self.y), v.dot(self.z))
    }
}

/// Moves `p` off the surface with geometric normal `n` (unit, pointing to the side the
/// new ray leaves from), robustly at any coordinate scale.
///
/// This is Wächter and Binder's method ("A Fast and Robust Method for Avoiding
/// Self-Intersection", Ray Tracing Gems, ch. 6): near the origin it adds a small fixed
/// offset, elsewhere it moves each coordinate a fixed number of ULPs, so the offset grows
/// with the floating-point spacing of the coordinates instead of being a bare epsilon.
pub fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    offset_ray_origin_lanes(V3::from(p), V3::from(n)).into()
}

/// [`offset_ray_origin`] in lanes.
#[inline(always)]
pub fn offset_ray_origin_lanes<R: Real>(p: V3<R>, n: V3<R>) -> V3<R> {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let bump = |c: R, n: R| -> R {
        // Move the bit pattern by (256 n) ULPs, away from zero for a positive n.
        // |256 n| ≤ 256 for a unit normal. (Wächter and Binder truncate; the nearest
        // integer offsets as robustly and costs one addition.)
        let o = (R::splat(INT_SCALE) * n).round_small();
        let bits = c.to_bits();
        let moved = R::from_bits(<R::Bits as Bits>::select(
            c.lt(R::splat(0.0)),
            bits.wrapping_sub(o),
            bits.wrapping_add(o),
        ));
        R::select(
            c.abs().lt(R::splat(ORIGIN)),
            c + R::splat(FLOAT_SCALE) * n,
            moved,
        )
    };
    V3::new(bump(p.x, n.x), bump(p.y, n.y), bump(p.z, n.z))
}

/// `(sin 2πu, cos 2πu)` for `u` in `[0, 1)` — the azimuth of every direction sampler —
/// without a libm call: the angle is reduced to `[−π/4, π/4]` around the nearest quarter
/// turn and both are Taylor polynomials there (degree 7 and 8, absolute error below
/// 4e-7), the quarter turn applied by a swap and two sign flips, with no branch.
#[inline(always)]
pub fn sin_cos_2pi<R: Real>(u: R) -> (R, R) {
    // The nearest quarter turn.
    let q = (u * R::splat(4.0)).round_small();
    let t = (u - R::from_small_u32(q) * R::splat(0.25)) * R::splat(std::f32::consts::TAU);
    let t2 = t * t;
    let c = |x: f32| R::splat(x);
    let s = t * (c(1.0) + t2 * (c(-1.0 / 6.0) + t2 * (c(1.0 / 120.0) - t2 * c(1.0 / 5040.0))));
    let co = c(1.0)
        + t2 * (c(-0.5) + t2 * (c(1.0 / 24.0) + t2 * (c(-1.0 / 720.0) + t2 * c(1.0 / 40320.0))));
    // sin(t + qπ/2), cos(t + qπ/2): odd quarters swap the two; the sine is negative in
    // quarters 2 and 3, the cosine in 1 and 2.
    let odd = (q & <R::Bits as Bits>::splat(1)).eq(<R::Bits as Bits>::splat(1));
    let (a, b) = (R::select(odd, co, s), R::select(odd, s, co));
    let flip = |x: R, neg: R::Bits| {
        R::from_bits(x.to_bits() ^ (neg & <R::Bits as Bits>::splat(2)).shl(30))
    };
    (
        flip(a, q),
        flip(b, q.wrapping_add(<R::Bits as Bits>::splat(1))),
    )
}

/// `e^x` without a libm call, for the lobes that run in lanes (Beckmann's and Phong's):
/// Cephes' `expf` — `x = n ln 2 + r` with `|r| ≤ ln 2 / 2` (`ln 2` in two parts, so the
/// reduction is exact to the float), a degree-6 polynomial in `r`, and `2^n` put into
/// the exponent bits — with no branch. Relative error below 4 ulp (measured against
/// `f64` in the tests); 0 below `x = −87.34`, where the result would be subnormal,
/// `+∞` above `88.72`, NaN for NaN.
#[inline(always)]
pub fn exp<R: Real>(x: R) -> R {
    let c = |v: f32| R::splat(v);
    const MAGIC: f32 = 12_582_912.0;
    // Inside the range the result is a normal float; outside, x is clamped so the
    // arithmetic stays finite, and the ends are selected at the close.
    let xc = x.clamp(c(-87.336_55), c(88.722_83));
    let nf = (xc * c(std::f32::consts::LOG2_E) + c(MAGIC)) - c(MAGIC);
    let r = (xc - nf * c(0.693_359_4)) - nf * c(-2.121_944_4e-4);
    let r2 = r * r;
    let p = ((((c(1.987_569_1e-4) * r + c(1.398_199_9e-3)) * r + c(8.333_452e-3)) * r
        + c(4.166_579_6e-2))
        * r
        + c(1.666_666_5e-1))
        * r
        + c(0.5);
    let p = p * r2 + r + c(1.0);
    // 2^n as two factors, each a normal float, so that n = 128 (x near the top) and
    // n = −126 stay representable.
    let half = (nf * c(0.5) + c(MAGIC)) - c(MAGIC);
    let pow2 = |k: R| {
        R::from_bits(
            k.round_small()
                .wrapping_add(<R::Bits as Bits>::splat(127))
                .shl(23),
        )
    };
    let y = p * pow2(half) * pow2(nf - half);
    let y = R::select(x.lt(c(-87.336_55)), c(0.0), y);
    let y = R::select(x.gt(c(88.722_83)), c(f32::INFINITY), y);
    R::select(x.eq(x), y, x)
}

/// The natural logarithm without a libm call, for the lobes that run in lanes: Cephes'
/// `logf` — `x = m 2^e` with `m` in `[√½, √2)` read from the bits (subnormals scaled
/// first), a degree-9 polynomial in `m − 1`, and `e ln 2` in two parts — with no branch.
/// Error below 1 ulp for `x > 0` (0.71 at most, measured against `f64` in the tests); `−∞` at 0, `+∞`
/// at `+∞`, NaN below 0 and for NaN.
#[inline(always)]
pub fn ln<R: Real>(x: R) -> R {
    let c = |v: f32| R::splat(v);
    let b = |v: u32| <R::Bits as Bits>::splat(v);
    // Subnormals times 2^23 become normal; their exponent is corrected below.
    let tiny = x.lt(c(f32::MIN_POSITIVE));
    let xs = R::select(tiny, x * c(8_388_608.0), x);
    let bits = xs.to_bits();
    // m in [0.5, 1), e the matching exponent.
    let m = R::from_bits((bits & b(0x007f_ffff)) | b(0x3f00_0000));
    let e = R::from_small_u32(bits.shr(23) & b(0xff)) - R::select(tiny, c(149.0), c(126.0));
    let low = m.lt(c(std::f32::consts::FRAC_1_SQRT_2));
    let e = R::select(low, e - c(1.0), e);
    let m = R::select(low, m + m - c(1.0), m - c(1.0));
    let z = m * m;
    let poly = (((((((c(7.037_683_6e-2) * m - c(1.151_461e-1)) * m + c(1.167_699_9e-1)) * m
        - c(1.242_014_1e-1))
        * m
        + c(1.424_932_3e-1))
        * m
        - c(1.666_805_8e-1))
        * m
        + c(2.000_071_5e-1))
        * m
        - c(2.499_999_4e-1))
        * m
        + c(3.333_333e-1);
    let y = poly * m * z + e * c(-2.121_944_4e-4) - c(0.5) * z;
    let y = m + y + e * c(0.693_359_4);
    let y = R::select(x.eq(c(0.0)), c(f32::NEG_INFINITY), y);
    let y = R::select(x.eq(c(f32::INFINITY)), x, y);
    R::select(x.lt(c(0.0)) | !x.eq(x), c(f32::NAN), y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::F8;

    #[test]
    fn frame_is_orthonormal() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.5, 0.8).normalize(),
        ] {
            let f = Frame::from_z(n);
            assert!((f.x.length() - 1.0).abs() < 1e-5);
            assert!((f.y.length() - 1.0).abs() < 1e-5);
            assert!(f.x.dot(f.y).abs() < 1e-5 && f.x.dot(f.z).abs() < 1e-5);
            assert!((f.x.cross(f.y) - f.z).length() < 1e-5);
            let v = Vec3::new(0.1, 0.2, 0.3);
            assert!((f.to_local(f.to_world(v)) - v).length() < 1e-5);
        }
    }

    #[test]
    fn offset_moves_to_the_normal_side_at_every_scale() {
        for scale in [1e-3f32, 1.0, 1e3, 1e6] {
            let p = Vec3::new(1.0, -2.0, 3.0) * scale;
            let n = Vec3::new(0.0, 0.0, 1.0);
            let q = offset_ray_origin(p, n);
            assert!(q.z > p.z, "scale {scale}");
            assert_eq!(q.x, p.x);
            let q = offset_ray_origin(p, -n);
            assert!(q.z < p.z, "scale {scale}");
        }
    }

    #[test]
    fn sin_cos_2pi_matches_libm_over_the_unit_interval() {
        // Every 2^-20 step of [0, 1) and the last float below 1, against f64: the
        // documented bound (measured: 3.65e-7).
        let mut worst = 0.0f64;
        for u in (0..1u32 << 20)
            .map(|k| k as f32 / (1u32 << 20) as f32)
            .chain([1.0f32.next_down()])
        {
            let (s, c) = sin_cos_2pi(u);
            let (es, ec) = (std::f64::consts::TAU * u as f64).sin_cos();
            worst = worst.max((s as f64 - es).abs()).max((c as f64 - ec).abs());
        }
        assert!(worst < 4e-7, "largest error {worst:e}");
    }
    /// Relative error of `got` against `want`, in units of `want`'s float spacing.
    fn ulps(got: f32, want: f64) -> f64 {
        let w = want as f32;
        let spacing = (w.abs().next_up() - w.abs()) as f64;
        (got as f64 - want).abs() / spacing
    }

    /// The largest [`ulps`] error of `f` against `reference` over `xs`, and where.
    fn worst_ulps(
        xs: impl Iterator<Item = f32>,
        f: fn(f32) -> f32,
        reference: fn(f64) -> f64,
    ) -> (f64, f32) {
        xs.map(|x| (ulps(f(x), reference(x as f64)), x))
            .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
    }

    #[test]
    fn exp_matches_libm_over_its_range() {
        // Every 2^-10 step of [-87.3, 88.7]: the documented bound.
        let xs = (0..)
            .map(|i| -87.3f32 + i as f32 / 1024.0)
            .take_while(|&x| x < 88.7);
        let worst = worst_ulps(xs, exp, f64::exp);
        assert!(
            worst.0 < 1.0,
            "largest error {} ulp at {}",
            worst.0,
            worst.1
        );
        assert_eq!(exp(0.0f32), 1.0);
        assert_eq!(exp(-88.0f32), 0.0);
        assert_eq!(exp(f32::NEG_INFINITY), 0.0);
        assert_eq!(exp(89.0f32), f32::INFINITY);
        assert!(exp(f32::NAN).is_nan());
        assert!(exp(88.7f32).is_finite() && exp(88.7f32) > 3.0e38);
        // Eight lanes give each lane the bits of one.
        let x = F8([-87.0, -20.5, -1.0, -1e-7, 0.0, 0.3, 40.0, 88.5]);
        assert_eq!(exp(x).0.map(f32::to_bits), x.0.map(|v| exp(v).to_bits()));
    }

    #[test]
    fn ln_matches_libm_over_the_floats() {
        // Every 2^-10 step of the exponent from the smallest subnormal to the largest
        // float: the documented bound.
        let xs = (0..)
            .map(|i| -149.0f64 + f64::from(i) / 1024.0)
            .take_while(|&k| k < 128.0)
            .map(|k| 2f64.powf(k) as f32)
            .filter(|x| *x > 0.0 && x.is_finite());
        let worst = worst_ulps(xs, ln, f64::ln);
        assert!(
            worst.0 < 1.0,
            "largest error {} ulp at {:e}",
            worst.0,
            worst.1
        );
        assert_eq!(ln(1.0f32), 0.0);
        assert_eq!(ln(0.0f32), f32::NEG_INFINITY);
        assert_eq!(ln(f32::INFINITY), f32::INFINITY);
        assert!(ln(-1.0f32).is_nan() && ln(f32::NAN).is_nan());
        let x = F8([1e-40, 1e-20, 0.25, 0.7, 1.0, 1.5, 3.0e38, 0.0]);
        assert_eq!(ln(x).0.map(f32::to_bits), x.0.map(|v| ln(v).to_bits()));
    }
}
