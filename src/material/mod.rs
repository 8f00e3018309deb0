//! Materials and the BRDF interface (eval / sample / pdf): the Lambertian BRDF, the
//! glossy BRDF `Kd/π + D·G·F / (4 |N·ωi| |N·ωo|)` of a material with `Ks > 0`, and glass
//! ([`Dielectric`]) for a material with `Kt > 0`.
//!
//! The integrator only talks to [`Brdf`]; [`Material::brdf`] picks the BRDF of a material.
#![forbid(unsafe_code)]

mod dielectric;
#[cfg(test)]
mod glass_tests;
mod lanes;
mod microfacet;
mod phong_shadowing;
#[cfg(test)]
mod tests;

pub use dielectric::Dielectric;
pub use lanes::BrdfLanes;
pub use microfacet::{Distribution, ExpLobeLanes, GgxLanes, LobeLanes, Microfacet};

use crate::lanes::{Basis, Real, V3};
use crate::math::{Frame, Vec3};
use crate::sampler::Sampler;
use std::f32::consts::PI;

/// A material as the `.scn` file describes it.
///
/// `brdf kd ks alpha [kt ior]` sets the diffuse colour, the glossy colour and Phong
/// exponent, and for glass the medium's colour and the index of refraction; `light r g b`
/// sets `emission`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Diffuse albedo.
    pub kd: Vec3,
    /// Specular colour: the Fresnel reflectance at normal incidence (Schlick's `F0`).
    pub ks: Vec3,
    /// Phong exponent of the glossy lobe (mapped to a width for Beckmann and GGX).
    pub alpha: f32,
    /// The medium's colour: what remains of light after one unit of travel inside (Beer's
    /// law). Non-zero makes the surface glass ([`Dielectric`]).
    pub kt: Vec3,
    /// Index of refraction of the inside (the outside is vacuum, 1).
    pub ior: f32,
    /// Emitted radiance; `Some` makes this a light.
    pub emission: Option<Vec3>,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            kd: Vec3::splat(0.5),
            ks: Vec3::ZERO,
            alpha: 1.0,
            kt: Vec3::ZERO,
            ior: 1.0,
            emission: None,
        }
    }
}

impl Material {
    /// A Lambertian material of albedo `kd`.
    pub fn diffuse(kd: Vec3) -> Self {
        Material {
            kd,
            ..Material::default()
        }
    }

    /// A glossy material: diffuse `kd`, specular `ks`, Phong exponent `alpha`.
    pub fn glossy(kd: Vec3, ks: Vec3, alpha: f32) -> Self {
        Material {
            kd,
            ks,
            alpha,
            ..Material::default()
        }
    }

    /// An emitter of radiance `le`.
    pub fn light(le: Vec3) -> Self {
        Material {
            kd: Vec3::ZERO,
            emission: Some(le),
            ..Material::default()
        }
    }

    /// True when the material emits.
    pub fn is_light(&self) -> bool {
        self.emission.is_some()
    }

    /// True when the material is glass: some `Kt` above 0.
    pub fn transmits(&self) -> bool {
        self.kt.max_element() > 0.0
    }

    /// What is left of light after `t` units of travel inside the material's medium:
    /// `Kt^t` per channel (Beer's law).
    pub fn attenuation(&self, t: f32) -> Vec3 {
        Vec3::new(self.kt.x.powf(t), self.kt.y.powf(t), self.kt.z.powf(t))
    }

    /// The BRDF of this material, its glossy lobe shaped by `microfacet`: glass when it
    /// transmits, else Lambertian when `Ks = 0` (exactly the Lambertian path: same numbers
    /// drawn, same values), else glossy.
    pub fn brdf(&self, microfacet: Microfacet) -> SurfaceBrdf {
        if self.transmits() {
            SurfaceBrdf::Dielectric(Dielectric::new(self.kd, self.alpha, self.ior, microfacet))
        } else if self.ks == Vec3::ZERO {
            SurfaceBrdf::Diffuse(Lambertian { kd: self.kd })
        } else {
            SurfaceBrdf::Glossy(Glossy::new(self.kd, self.ks, self.alpha, microfacet))
        }
    }
}

/// What `SampleBRDF` drew ([`Brdf::sample_lobe`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampled {
    /// A direction of a lobe with a density: its value and density are [`Brdf::eval`] and
    /// [`Brdf::pdf`] there.
    Direction(Vec3),
    /// A direction of a delta lobe (smooth glass), whose value no other direction shares:
    /// `weight` is `f · |cos| / pdf` (the lobe choice included).
    Delta { wi: Vec3, weight: Vec3 },
    /// A microfacet lobe drew a direction on the wrong side for it: no path.
    Failed,
}

/// A BRDF (a BSDF for glass) seen from the integrator. Directions are unit vectors
/// pointing away from the surface; `n` is the unit shading normal, on the side of `wo`
/// (materials are two-sided: the caller flips the normal toward `wo`, as pbrt-v4's and
/// Mitsuba 3's two-sided materials do; glass knows its side from [`Dielectric::facing`]).
pub trait Brdf {
    /// `f(wo, wi)`, the BRDF itself, *without* the cosine: the chapter's
    /// `Kd · EvalScattering(N, inDir)` (which includes `|N·inDir|`) divided by that cosine.
    fn eval(&self, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3;
    /// Draws `wi` from (approximately) `f·cos` — `SampleBRDF` — taking its numbers from
    /// `sampler` in a fixed order: the lobe choice (only when there are two lobes), then
    /// the direction. The direction may lie below `n` (a microfacet reflection past the
    /// horizon, where the BRDF is zero: the path then ends).
    fn sample(&self, n: Vec3, wo: Vec3, sampler: &mut impl Sampler) -> Vec3;
    /// Solid-angle density of [`Brdf::sample`] — `pdfBrdf`.
    fn pdf(&self, n: Vec3, wo: Vec3, wi: Vec3) -> f32;
    /// [`Brdf::sample`] as the path loop takes it: a delta lobe's direction comes with its
    /// weight. The same numbers, in the same order.
    #[inline]
    fn sample_lobe(&self, n: Vec3, wo: Vec3, sampler: &mut impl Sampler) -> Sampled {
        Sampled::Direction(self.sample(n, wo, sampler))
    }
    /// True when directions below `n` (through the surface) carry light: glass.
    fn transmits(&self) -> bool {
        false
    }
    /// True when every lobe is a delta (smooth glass without a diffuse lobe): no light
    /// connection can reach the surface's value.
    fn is_delta(&self) -> bool {
        false
    }
}

/// The Lambertian BRDF `Kd / π`, sampled cosine-weighted.
#[derive(Clone, Copy, Debug)]
pub struct Lambertian {
    pub kd: Vec3,
}

impl Brdf for Lambertian {
    fn eval(&self, n: Vec3, _wo: Vec3, wi: Vec3) -> Vec3 {
        lambertian_eval(V3::from(self.kd), V3::from(n), V3::from(wi)).into()
    }

    fn sample(&self, n: Vec3, _wo: Vec3, sampler: &mut impl Sampler) -> Vec3 {
        let u = sampler.next_2d();
        lambertian_sample(V3::from(n), (u.x, u.y)).into()
    }

    fn pdf(&self, n: Vec3, _wo: Vec3, wi: Vec3) -> f32 {
        lambertian_pdf(V3::from(n), V3::from(wi))
    }
}

/// The Lambertian BRDF `Kd / π` of albedo `kd` at unit normal `n` for direction `wi`
/// (zero below `n`), in lanes.
#[inline(always)]
pub fn lambertian_eval<R: Real>(kd: V3<R>, n: V3<R>, wi: V3<R>) -> V3<R> {
    let above = n.dot(wi).gt(R::splat(0.0));
    let zero = R::splat(0.0);
    V3::select(above, kd / R::splat(PI), V3::new(zero, zero, zero))
}

/// The density of [`lambertian_sample`]: `max(n·wi, 0) / π`, in lanes.
#[inline(always)]
pub fn lambertian_pdf<R: Real>(n: V3<R>, wi: V3<R>) -> R {
    n.dot(wi).max(R::splat(0.0)) / R::splat(PI)
}

/// A cosine-weighted direction about the unit normal `n` from the numbers `u`, in lanes.
#[inline(always)]
pub fn lambertian_sample<R: Real>(n: V3<R>, u: (R, R)) -> V3<R> {
    Basis::from_z(n).to_world(cosine_hemisphere(u))
}

/// Relative luminance (Rec. 709 weights) of a colour.
fn luminance(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

/// A diffuse lobe `Kd/π` plus a microfacet lobe `D·G·F / (4 |N·ωi| |N·ωo|)` with Schlick's
/// Fresnel (`F0 = Ks`) and separable Smith shadowing `G = G1(ωi) G1(ωo)`, in the shading
/// normal's frame.
///
/// Sampling picks a lobe with probabilities proportional to the luminances of `Kd` and
/// `Ks` and [`Brdf::pdf`] is the density of that mixture, so every strategy and MIS weight
/// sees the density actually sampled.
#[derive(Clone, Copy, Debug)]
pub struct Glossy {
    kd: Vec3,
    ks: Vec3,
    distribution: Distribution,
    /// Probability of sampling the microfacet lobe (1 when `Kd = 0`).
    p_specular: f32,
}

impl Glossy {
    /// The BRDF of diffuse colour `kd`, specular colour `ks` (not zero) and Phong
    /// exponent `alpha`, with the normal distribution `microfacet`.
    pub fn new(kd: Vec3, ks: Vec3, alpha: f32, microfacet: Microfacet) -> Self {
        let (ld, ls) = (luminance(kd), luminance(ks));
        Glossy {
            kd,
            ks,
            distribution: Distribution::new(microfacet, alpha),
            p_specular: ls / (ld + ls),
        }
    }
}

impl Brdf for Glossy {
    fn eval(&self, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
        let d = &self.distribution;
        glossy_eval(
            V3::from(self.kd),
            V3::from(self.ks),
            |c, s2| d.d(c, s2),
            |c, s2| d.g1(c, s2),
            V3::from(n),
            V3::from(wo),
            V3::from(wi),
        )
        .into()
    }

    fn sample(&self, n: Vec3, wo: Vec3, sampler: &mut impl Sampler) -> Vec3 {
        let specular = self.p_specular >= 1.0 || sampler.next_1d() < self.p_specular;
        let frame = Frame::from_z(n);
        let u = sampler.next_2d();
        if !specular {
            return frame.to_world(sample_cosine_hemisphere(u));
        }
        let wo = frame.to_local(wo);
        if wo.z <= 0.0 {
            // `n` faces `wo`, so only a grazing `wo` gets here: the lobe reflects
            // nothing, end the path.
            return -n;
        }
        frame.to_world(self.distribution.sample(wo, u))
    }

    fn pdf(&self, n: Vec3, wo: Vec3, wi: Vec3) -> f32 {
        let d = &self.distribution;
        glossy_pdf(
            self.p_specular,
            |wo, wi| d.pdf(wo.into(), wi.into()),
            V3::from(n),
            V3::from(wo),
            V3::from(wi),
        )
    }
}

/// [`Glossy`]'s BRDF for a distribution's `d` and `g1` at unit normal `n`, in lanes: the
/// diffuse lobe plus [`microfacet_reflection`] in `n`'s frame.
#[inline(always)]
pub fn glossy_eval<R: Real>(
    kd: V3<R>,
    ks: V3<R>,
    d: impl Fn(R, R) -> R,
    g1: impl Fn(R, R) -> R,
    n: V3<R>,
    wo: V3<R>,
    wi: V3<R>,
) -> V3<R> {
    let frame = Basis::from_z(n);
    lambertian_eval(kd, n, wi)
        + microfacet_reflection(ks, d, g1, frame.to_local(wo), frame.to_local(wi))
}

/// [`Glossy`]'s sampling density: the mixture of the cosine lobe (probability
/// `1 − p_specular`) and the microfacet lobe of local density `specular_pdf`, in lanes.
#[inline(always)]
pub fn glossy_pdf<R: Real>(
    p_specular: R,
    specular_pdf: impl Fn(V3<R>, V3<R>) -> R,
    n: V3<R>,
    wo: V3<R>,
    wi: V3<R>,
) -> R {
    let frame = Basis::from_z(n);
    let wo_local = frame.to_local(wo);
    let specular = R::select(
        wo_local.z.le(R::splat(0.0)),
        R::splat(0.0),
        specular_pdf(wo_local, frame.to_local(wi)),
    );
    (R::splat(1.0) - p_specular) * lambertian_pdf(n, wi) + p_specular * specular
}

/// The microfacet reflection `F D G / (4 cos θo cos θi)` with Schlick's Fresnel of
/// `F0 = ks`, for a distribution's `d` and `g1` (as [`Distribution::d`] and
/// [`Distribution::g1`]), local directions (+Z the normal); zero unless both are above the
/// surface. In lanes.
#[inline(always)]
pub fn microfacet_reflection<R: Real>(
    ks: V3<R>,
    d: impl Fn(R, R) -> R,
    g1: impl Fn(R, R) -> R,
    wo: V3<R>,
    wi: V3<R>,
) -> V3<R> {
    let (zero, one) = (R::splat(0.0), R::splat(1.0));
    let h = (wo + wi).normalize();
    let dh = d(h.z, h.x * h.x + h.y * h.y);
    let g = g1(wo.z, wo.x * wo.x + wo.y * wo.y) * g1(wi.z, wi.x * wi.x + wi.y * wi.y);
    let denom = R::splat(4.0) * wo.z * wi.z;
    // Schlick: F0 + (1 − F0)(1 − cos)^5.
    let c = one - wi.dot(h).clamp(zero, one);
    let c2 = c * c;
    let f = ks + (V3::new(one, one, one) - ks) * (c2 * c2 * c);
    let value = f * (dh * g / denom);
    let none = wo.z.le(zero) | wi.z.le(zero) | denom.ge(zero) & denom.le(zero);
    V3::select(none, V3::new(zero, zero, zero), value)
}

/// The BRDF of a material: Lambertian, glossy when `Ks > 0`, glass when `Kt > 0`. The
/// default is black Lambertian (a placeholder for arrays filled later).
#[derive(Clone, Copy, Debug)]
pub enum SurfaceBrdf {
    /// `Ks = 0`.
    Diffuse(Lambertian),
    /// `Ks > 0`.
    Glossy(Glossy),
    /// `Kt > 0`.
    Dielectric(Dielectric),
}

impl SurfaceBrdf {
    /// The BRDF as seen from the outside of its surface (`front`) or from inside: glass
    /// takes the relative index of that side ([`Dielectric::facing`]); the others are
    /// two-sided.
    #[inline]
    pub fn facing(self, front: bool) -> Self {
        match self {
            SurfaceBrdf::Dielectric(d) => SurfaceBrdf::Dielectric(d.facing(front)),
            other => other,
        }
    }
}

impl Default for SurfaceBrdf {
    fn default() -> Self {
        SurfaceBrdf::Diffuse(Lambertian { kd: Vec3::ZERO })
    }
}

impl Brdf for SurfaceBrdf {
    #[inline]
    fn eval(&self, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
        match self {
            SurfaceBrdf::Diffuse(b) => b.eval(n, wo, wi),
            SurfaceBrdf::Glossy(b) => b.eval(n, wo, wi),
            SurfaceBrdf::Dielectric(b) => b.eval(n, wo, wi),
        }
    }

    #[inline]
    fn sample(&self, n: Vec3, wo: Vec3, sampler: &mut impl Sampler) -> Vec3 {
        match self {
            SurfaceBrdf::Diffuse(b) => b.sample(n, wo, sampler),
            SurfaceBrdf::Glossy(b) => b.sample(n, wo, sampler),
            SurfaceBrdf::Dielectric(b) => b.sample(n, wo, sampler),
        }
    }

    #[inline]
    fn sample_lobe(&self, n: Vec3, wo: Vec3, sampler: &mut impl Sampler) -> Sampled {
        match self {
            SurfaceBrdf::Dielectric(b) => b.sample_lobe(n, wo, sampler),
            other => Sampled::Direction(other.sample(n, wo, sampler)),
        }
    }

    #[inline]
    fn transmits(&self) -> bool {
        matches!(self, SurfaceBrdf::Dielectric(_))
    }

    #[inline]
    fn is_delta(&self) -> bool {
        match self {
            SurfaceBrdf::Dielectric(b) => b.is_delta(),
            _ => false,
        }
    }

    #[inline]
    fn pdf(&self, n: Vec3, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            SurfaceBrdf::Diffuse(b) => b.pdf(n, wo, wi),
            SurfaceBrdf::Glossy(b) => b.pdf(n, wo, wi),
            SurfaceBrdf::Dielectric(b) => b.pdf(n, wo, wi),
        }
    }
}

/// Cosine-weighted direction about +Z, the chapter's `SampleLobe(N, sqrt(ξ1), 2πξ2)`:
/// `cos θ = sqrt(ξ1)`, `φ = 2πξ2`. Density `cos θ / π`.
pub fn sample_cosine_hemisphere(u: crate::math::Vec2) -> Vec3 {
    cosine_hemisphere((u.x, u.y)).into()
}

/// [`sample_cosine_hemisphere`] in lanes.
#[inline(always)]
pub fn cosine_hemisphere<R: Real>(u: (R, R)) -> V3<R> {
    let cos_t = u.0.sqrt();
    let sin_t = (R::splat(1.0) - u.0).max(R::splat(0.0)).sqrt();
    let (sin_p, cos_p) = crate::math::sin_cos_2pi(u.1);
    V3::new(sin_t * cos_p, sin_t * sin_p, cos_t)
}
