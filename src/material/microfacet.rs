//! Microfacet normal distributions: Phong, Beckmann and GGX, each with its Smith
//! shadowing term and a sampling routine, following Walter et al. 2007 ("Microfacet Models
//! for Refraction through Rough Surfaces") and, for GGX's visible normals, Heitz 2018
//! ("Sampling the GGX Distribution of Visible Normals").
//!
//! The `.scn` file's `alpha` is a Phong exponent; Beckmann and GGX use the width
//! `α = sqrt(2 / (alpha + 2))` (Walter et al.'s mapping), so the three have lobes of about
//! the same size for the same `alpha`. Angles are given as the cosine and the squared sine
//! with respect to the normal, so that world-space callers need no frame and that
//! `tan²θ = sin²θ / cos²θ` stays accurate near the normal.
#![forbid(unsafe_code)]

use super::phong_shadowing::PhongShadowing;
use crate::lanes::{F8, Real, V3};
use crate::math::{Vec2, Vec3};
use crate::math::{exp, ln};
use std::f32::consts::PI;
use std::fmt;
use std::str::FromStr;

/// Which normal distribution glossy materials use (`--microfacet`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Microfacet {
    /// Trowbridge–Reitz / GGX, sampled by its visible normals (the default).
    #[default]
    Ggx,
    /// Beckmann–Spizzichino.
    Beckmann,
    /// Phong (Blinn's normalised cosine power), `alpha` its exponent.
    Phong,
}

impl Microfacet {
    /// Every distribution.
    pub const ALL: [Microfacet; 3] = [Microfacet::Ggx, Microfacet::Beckmann, Microfacet::Phong];

    /// The name used on the command line and in output summaries.
    pub fn name(self) -> &'static str {
        match self {
            Microfacet::Ggx => "ggx",
            Microfacet::Beckmann => "beckmann",
            Microfacet::Phong => "phong",
        }
    }
}

impl fmt::Display for Microfacet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Microfacet {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Microfacet::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                format!("unknown microfacet distribution '{s}' (expected ggx, beckmann or phong)")
            })
    }
}

/// A normal distribution of one roughness: `D`, Smith's `G1` and a sampler of reflected
/// directions, all in a local frame whose +Z is the (shading) normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Distribution {
    kind: Microfacet,
    /// The Phong exponent (`alpha` of the `.scn` file).
    exponent: f32,
    /// Beckmann's and GGX's width, `sqrt(2 / (exponent + 2))`.
    width: f32,
    /// Phong's shadowing (its table rows); the default, unused, for the others.
    phong: PhongShadowing,
}

impl Distribution {
    /// The distribution `kind` for the Phong exponent `exponent ≥ 0`.
    pub fn new(kind: Microfacet, exponent: f32) -> Self {
        let width = (2.0 / (exponent + 2.0)).sqrt();
        Distribution {
            kind,
            exponent,
            width,
            phong: if kind == Microfacet::Phong {
                PhongShadowing::new(width)
            } else {
                PhongShadowing::default()
            },
        }
    }

    /// `D(m)` for a microfacet normal at `cos` (> 0 to be non-zero) and `sin2` (its squared
    /// sine) from the normal, per unit solid angle of `m` (`∫ D cos dω = 1`).
    pub fn d(&self, cos: f32, sin2: f32) -> f32 {
        if cos <= 0.0 {
            return 0.0;
        }
        match self.kind {
            Microfacet::Phong => phong_d(self.exponent, cos),
            Microfacet::Beckmann => beckmann_d(self.width, cos, sin2),
            Microfacet::Ggx => ggx_d(self.width, cos, sin2),
        }
    }

    /// Smith's shadowing `G1(v) = 1 / (1 + Λ(v))` for a direction at `cos` > 0 and `sin2`
    /// from the normal (the caller checks that `v` is on the front of the microfacet).
    /// Each distribution has its own exact Λ (Phong's interpolated in a table built once,
    /// see the `phong_shadowing` module).
    pub fn g1(&self, cos: f32, sin2: f32) -> f32 {
        if cos <= 0.0 {
            return 0.0;
        }
        match self.kind {
            Microfacet::Phong => self.phong.g1(cos, self.width * sin2.sqrt()),
            Microfacet::Ggx => ggx_g1(self.width, cos, sin2),
            Microfacet::Beckmann => beckmann_g1(self.width, cos, sin2),
        }
    }

    /// A reflected direction for the local outgoing direction `wo` (unit), from two uniform
    /// numbers: a microfacet normal `m` from [`Distribution::sample_normal`], and `wo`
    /// mirrored about it. The result may lie below the surface; [`Distribution::pdf`] is
    /// its density everywhere.
    pub fn sample(&self, wo: Vec3, u: Vec2) -> Vec3 {
        mirror(V3::from(wo), V3::from(self.sample_normal(wo, u))).into()
    }

    /// A microfacet normal for the local outgoing direction `wo` (unit), from two uniform
    /// numbers: drawn from `D(m) cos θm` (Phong, Beckmann) or from the normals visible from
    /// `wo` (GGX). Its density is [`Distribution::normal_pdf`].
    pub fn sample_normal(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let u = (u.x, u.y);
        match self.kind {
            Microfacet::Phong => phong_sample(self.exponent, u),
            Microfacet::Beckmann => beckmann_sample(self.width, u),
            Microfacet::Ggx => ggx_sample_visible(self.width, V3::from(wo), u),
        }
        .into()
    }

    /// The density (per solid angle of `m`) with which [`Distribution::sample_normal`]
    /// draws the unit microfacet normal `m` for `wo`: `D(m) cos θm` (Phong, Beckmann), or
    /// GGX's visible normals `G1(wo) max(wo·m, 0) D(m) / cos θo` (0 when `wo` is below).
    pub fn normal_pdf(&self, wo: Vec3, m: Vec3) -> f32 {
        let (cos, sin2) = (m.z, m.x * m.x + m.y * m.y);
        match self.kind {
            Microfacet::Ggx => {
                if wo.z <= 0.0 {
                    return 0.0;
                }
                self.g1(wo.z, wo.x * wo.x + wo.y * wo.y) * wo.dot(m).max(0.0) * self.d(cos, sin2)
                    / wo.z
            }
            _ => self.d(cos, sin2) * cos.max(0.0),
        }
    }

    /// True when the lobe is too narrow to sample as a density (width below 1e-3, as
    /// pbrt-v4's `EffectivelySmooth`; Phong exponents above about 2·10⁶): a glass
    /// interface of this roughness is taken as smooth (a delta).
    pub fn is_smooth(&self) -> bool {
        self.width < 1e-3
    }

    /// Solid-angle density with which [`Distribution::sample`] returns `wi` for `wo` (both
    /// local unit vectors; `wi` may be below the surface).
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let (wo, wi) = (V3::from(wo), V3::from(wi));
        match self.kind {
            Microfacet::Ggx => ggx_pdf(self.width, wo, wi),
            _ => mirrored_normal_pdf(|c, s2| self.d(c, s2), wo, wi),
        }
    }
}

/// Eight lanes' microfacet lobes of one kind, for [`super::BrdfLanes`]: [`Distribution`]'s
/// `D`, `G1`, sampling and density in lanes, each lane the bits of its scalar call.
pub trait LobeLanes: Copy {
    /// The lobes of eight lanes' distributions (`None` where a lane has none;
    /// placeholders there); `None` unless those there are all of this kind.
    fn gather(d: [Option<&Distribution>; 8]) -> Option<Self>;
    /// [`Distribution::d`].
    fn d(&self, cos: F8, sin2: F8) -> F8;
    /// [`Distribution::g1`].
    fn g1(&self, cos: F8, sin2: F8) -> F8;
    /// [`Distribution::sample_normal`].
    fn sample_normal(&self, wo: V3<F8>, u: (F8, F8)) -> V3<F8>;
    /// [`Distribution::pdf`].
    fn pdf(&self, wo: V3<F8>, wi: V3<F8>) -> F8;
}

/// GGX lobes in lanes: their widths (1 where a lane has none).
#[derive(Clone, Copy, Debug)]
pub struct GgxLanes {
    width: F8,
}

impl LobeLanes for GgxLanes {
    #[inline(always)]
    fn gather(d: [Option<&Distribution>; 8]) -> Option<Self> {
        d.iter()
            .flatten()
            .all(|d| d.kind == Microfacet::Ggx)
            .then(|| GgxLanes {
                width: F8::from_fn(|i| d[i].map_or(1.0, |d| d.width)),
            })
    }
    #[inline(always)]
    fn d(&self, cos: F8, sin2: F8) -> F8 {
        ggx_d(self.width, cos, sin2)
    }
    #[inline(always)]
    fn g1(&self, cos: F8, sin2: F8) -> F8 {
        ggx_g1(self.width, cos, sin2)
    }
    #[inline(always)]
    fn sample_normal(&self, wo: V3<F8>, u: (F8, F8)) -> V3<F8> {
        ggx_sample_visible(self.width, wo, u)
    }
    #[inline(always)]
    fn pdf(&self, wo: V3<F8>, wi: V3<F8>) -> F8 {
        ggx_pdf(self.width, wo, wi)
    }
}

/// Beckmann or Phong lobes in lanes (all of one kind; placeholders in lanes without one).
/// Phong's `G1` reads its table lane by lane.
// Phong's tables make its variant the larger; the lanes are built once per eight paths.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug)]
pub enum ExpLobeLanes {
    /// Beckmann's, of widths `width`.
    Beckmann {
        /// Per lane.
        width: F8,
    },
    /// Phong's, of exponents `exponent`.
    Phong {
        /// Per lane.
        exponent: F8,
        /// Per lane.
        width: F8,
        /// Per lane.
        shadowing: [PhongShadowing; 8],
    },
}

impl LobeLanes for ExpLobeLanes {
    fn gather(d: [Option<&Distribution>; 8]) -> Option<Self> {
        let kind = d.iter().flatten().next()?.kind;
        if !d.iter().flatten().all(|d| d.kind == kind) {
            return None;
        }
        let width = F8::from_fn(|i| d[i].map_or(1.0, |d| d.width));
        match kind {
            Microfacet::Ggx => None,
            Microfacet::Beckmann => Some(Self::Beckmann { width }),
            Microfacet::Phong => Some(Self::Phong {
                exponent: F8::from_fn(|i| d[i].map_or(0.0, |d| d.exponent)),
                width,
                shadowing: std::array::from_fn(|i| d[i].map_or_else(Default::default, |d| d.phong)),
            }),
        }
    }

    #[inline(always)]
    fn d(&self, cos: F8, sin2: F8) -> F8 {
        match *self {
            Self::Phong { exponent, .. } => phong_d(exponent, cos),
            Self::Beckmann { width } => beckmann_d(width, cos, sin2),
        }
    }

    #[inline(always)]
    fn g1(&self, cos: F8, sin2: F8) -> F8 {
        match self {
            Self::Phong {
                width, shadowing, ..
            } => F8::from_fn(|i| {
                let c = cos.0[i];
                if c <= 0.0 {
                    0.0
                } else {
                    shadowing[i].g1(c, width.0[i] * sin2.0[i].sqrt())
                }
            }),
            Self::Beckmann { width } => beckmann_g1(*width, cos, sin2),
        }
    }

    #[inline(always)]
    fn sample_normal(&self, _wo: V3<F8>, u: (F8, F8)) -> V3<F8> {
        match *self {
            Self::Phong { exponent, .. } => phong_sample(exponent, u),
            Self::Beckmann { width } => beckmann_sample(width, u),
        }
    }

    #[inline(always)]
    fn pdf(&self, wo: V3<F8>, wi: V3<F8>) -> F8 {
        mirrored_normal_pdf(|c, s2| self.d(c, s2), wo, wi)
    }
}

/// `x^y` for `x ≥ 0` as `e^{y ln x}` ([`exp`], [`ln`]), in lanes.
#[inline(always)]
fn pow<R: Real>(x: R, y: R) -> R {
    exp(y * ln(x))
}

/// Phong's `D(m) = (e + 2) / 2π · cos^e θm` of exponent `exponent`, 0 below the normal;
/// in lanes.
#[inline(always)]
pub fn phong_d<R: Real>(exponent: R, cos: R) -> R {
    let zero = R::splat(0.0);
    let d = (exponent + R::splat(2.0)) / R::splat(2.0 * PI) * pow(cos, exponent);
    R::select(cos.le(zero), zero, d)
}

/// Beckmann's `D(m) = e^{−tan²θ / α²} / (π α² cos⁴θ)` of width `width`, 0 below the
/// normal and where the exponential underflows; in lanes.
#[inline(always)]
pub fn beckmann_d<R: Real>(width: R, cos: R, sin2: R) -> R {
    let zero = R::splat(0.0);
    let a2 = width * width;
    let c2 = cos * cos;
    let e = exp(-sin2 / (c2 * a2));
    // e > 0 bounds tan²θ by ~100 α², so c2² cannot underflow where it is used.
    R::select(
        cos.le(zero) | e.eq(zero),
        zero,
        e / (R::splat(PI) * a2 * c2 * c2),
    )
}

/// Beckmann's Smith `G1 = 1 / (1 + Λ(1 / (α tan θ)))` of a direction at `cos`, `sin2`
/// from the normal (0 below it, 1 along it); in lanes.
#[inline(always)]
pub fn beckmann_g1<R: Real>(width: R, cos: R, sin2: R) -> R {
    let (zero, one) = (R::splat(0.0), R::splat(1.0));
    let tan2 = sin2 / (cos * cos);
    let g = one / (one + beckmann_lambda(one / (width * tan2.sqrt())));
    R::select(cos.le(zero), zero, R::select(tan2.eq(zero), one, g))
}

/// A microfacet normal drawn from Phong's `D(m) cos θm` (the CDF of `cos θm` is
/// `1 − cos^{e+2}`), from two uniform numbers; in lanes.
#[inline(always)]
pub fn phong_sample<R: Real>(exponent: R, u: (R, R)) -> V3<R> {
    let (sin_p, cos_p) = crate::math::sin_cos_2pi(u.1);
    let one = R::splat(1.0);
    let cos = pow(u.0, one / (exponent + R::splat(2.0)));
    let sin = (one - cos * cos).max(R::splat(0.0)).sqrt();
    V3::new(sin * cos_p, sin * sin_p, cos)
}

/// A microfacet normal drawn from Beckmann's `D(m) cos θm`, from two uniform numbers; in
/// lanes.
#[inline(always)]
pub fn beckmann_sample<R: Real>(width: R, u: (R, R)) -> V3<R> {
    let (sin_p, cos_p) = crate::math::sin_cos_2pi(u.1);
    let one = R::splat(1.0);
    let tan2 = -width * width * ln(one - u.0);
    let cos = one / (one + tan2).sqrt();
    let sin = (tan2 / (one + tan2)).sqrt();
    V3::new(sin * cos_p, sin * sin_p, cos)
}

/// The unit half vector of local directions `wo`, `wi`, on the upper side, and where it
/// exists (`Vec3::try_normalize`: not where the sum's length is 0 or not finite); in
/// lanes.
#[inline(always)]
fn upper_half_vector<R: Real>(wo: V3<R>, wi: V3<R>) -> (R::Mask, V3<R>) {
    let zero = R::splat(0.0);
    let sum = wo + wi;
    let rcp = R::splat(1.0) / sum.length_squared().sqrt();
    let some = rcp.is_finite() & rcp.gt(zero);
    let h = sum * rcp;
    (some, V3::select(h.z.lt(zero), -h, h))
}

/// The density of a normal drawn from `D(m) cos θm` (Phong, Beckmann; `d` its `D`) and
/// mirrored ([`mirror`]) at `wi`, local unit directions: `D(h) cos θh / (4 |wo·h|)` with
/// `h` the half vector on the upper side, 0 where there is none or `wo·h = 0`; in lanes.
#[inline(always)]
fn mirrored_normal_pdf<R: Real>(d: impl Fn(R, R) -> R, wo: V3<R>, wi: V3<R>) -> R {
    let zero = R::splat(0.0);
    let (some, h) = upper_half_vector(wo, wi);
    let (cos, sin2) = (h.z, h.x * h.x + h.y * h.y);
    let wo_h = wo.dot(h);
    let pdf = d(cos, sin2) * cos / (R::splat(4.0) * wo_h.abs());
    R::select(some & !wo_h.eq(zero), pdf, zero)
}

/// `wo` mirrored about the unit normal `m`: `2 (wo·m) m − wo`, in lanes.
#[inline(always)]
pub fn mirror<R: Real>(wo: V3<R>, m: V3<R>) -> V3<R> {
    m * (R::splat(2.0) * wo.dot(m)) - wo
}

/// GGX's `D(m) = α² / (π ((α² − 1) cos² + 1)²)` of width `width` at a microfacet normal
/// `cos`, `sin2` from the normal (0 below it), written without the cancellation near the
/// normal; in lanes.
#[inline(always)]
pub fn ggx_d<R: Real>(width: R, cos: R, sin2: R) -> R {
    let a2 = width * width;
    let t = a2 * cos * cos + sin2;
    R::select(
        cos.le(R::splat(0.0)),
        R::splat(0.0),
        a2 / (R::splat(PI) * t * t),
    )
}

/// GGX's Smith `G1 = 2 / (1 + √(1 + α² tan²θ))` of a direction at `cos`, `sin2` from the
/// normal (0 below it); in lanes.
#[inline(always)]
pub fn ggx_g1<R: Real>(width: R, cos: R, sin2: R) -> R {
    let tan2 = sin2 / (cos * cos);
    let g = R::splat(2.0) / (R::splat(1.0) + (R::splat(1.0) + width * width * tan2).sqrt());
    R::select(cos.le(R::splat(0.0)), R::splat(0.0), g)
}

/// A microfacet normal drawn from the GGX normals visible from the local direction `wo`
/// (Heitz 2018), from two uniform numbers `u`; in lanes.
#[inline(always)]
pub fn ggx_sample_visible<R: Real>(width: R, wo: V3<R>, u: (R, R)) -> V3<R> {
    let (zero, one) = (R::splat(0.0), R::splat(1.0));
    let a = width;
    let vh = V3::new(a * wo.x, a * wo.y, wo.z).normalize();
    let len2 = vh.x * vh.x + vh.y * vh.y;
    let t1 = V3::select(
        len2.gt(zero),
        V3::new(-vh.y, vh.x, zero) / len2.sqrt(),
        V3::new(one, zero, zero),
    );
    let t2 = vh.cross(t1);
    let r = u.0.sqrt();
    let (sin_p, cos_p) = crate::math::sin_cos_2pi(u.1);
    let p1 = r * cos_p;
    let s = R::splat(0.5) * (one + vh.z);
    let p2 = (one - s) * (one - p1 * p1).max(zero).sqrt() + s * r * sin_p;
    let nh = t1 * p1 + t2 * p2 + vh * (one - p1 * p1 - p2 * p2).max(zero).sqrt();
    V3::new(a * nh.x, a * nh.y, nh.z.max(zero)).normalize()
}

/// The density of [`ggx_sample_visible`] mirrored ([`mirror`]) at `wi`, local unit
/// directions: `G1(wo) D(m) / (4 wo.z)` with `m` the half vector, 0 where `wo` is below
/// the surface or faces the half vector's back; in lanes.
#[inline(always)]
pub fn ggx_pdf<R: Real>(width: R, wo: V3<R>, wi: V3<R>) -> R {
    let zero = R::splat(0.0);
    let (some, h) = upper_half_vector(wo, wi);
    let (cos, sin2) = (h.z, h.x * h.x + h.y * h.y);
    let wo_h = wo.dot(h);
    // D_wo(m) = G1(wo) (wo·m) D(m) / wo.z, times the mirror's 1 / (4 wo·m).
    let pdf = ggx_g1(width, wo.z, wo.x * wo.x + wo.y * wo.y) * ggx_d(width, cos, sin2)
        / (R::splat(4.0) * wo.z);
    R::select(some & !(wo.z.le(zero) | wo_h.le(zero)), pdf, zero)
}

/// Beckmann's Smith `Λ(a) = (erfc(a) e^{a²} · (−1) + 1 / (a √π)) · e^{−a²} / 2` with
/// `a = 1 / (α tan θ)`, `erfc` from Abramowitz & Stegun 7.1.26 (absolute error below
/// 1.5e-7), clamped at 0 where that error would make it negative.
fn beckmann_lambda<R: Real>(a: R) -> R {
    let c = |v: f32| R::splat(v);
    let t = c(1.0) / (c(1.0) + c(0.327_591_1) * a);
    // erfc(a) · e^{a²}.
    let erfc_scaled = t
        * (c(0.254_829_6)
            + t * (c(-0.284_496_74)
                + t * (c(1.421_413_8) + t * (c(-1.453_152) + t * c(1.061_405_4)))));
    let lambda = c(0.5) * exp(-a * a) * (c(1.0) / (a * c(PI.sqrt())) - erfc_scaled);
    // Λ < 1e-17 past 6.
    R::select(a.gt(c(6.0)), c(0.0), lambda.max(c(0.0)))
}
