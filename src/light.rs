//! Sampling sphere lights: the chapter's `SampleLight`, `PdfLight` and `GeometryFactor`
//! (uniform points on the sphere's area), and the solid-angle ("visible cone") sampling
//! that multiple importance sampling uses.
#![forbid(unsafe_code)]

use crate::lanes::{Basis, Real, V3};
use crate::math::{Vec2, Vec3};
use crate::scene::SphereLight;
use std::f32::consts::PI;

/// A point chosen on a light.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// The point on the light's surface.
    pub p: Vec3,
    /// The light's outward unit normal at `p`.
    pub n: Vec3,
}

/// A direction chosen towards a light by [`Light::sample_solid_angle`].
#[derive(Clone, Copy, Debug)]
pub struct ConeSample {
    /// The unit direction from the shading point.
    pub wi: Vec3,
    /// The point it reaches on the light.
    pub light: LightSample,
    /// Its density per unit solid angle.
    pub pdf: f32,
}

/// What an integrator needs from a light.
pub trait Light {
    /// Area sampling — `SampleLight`: a point uniform on the surface.
    fn sample_area(&self, u: Vec2) -> LightSample;
    /// Density of [`Light::sample_area`] per unit area — `PdfLight` for one light.
    fn pdf_area(&self) -> f32;
    /// Solid-angle sampling seen from `p`: a direction uniform in the cone the light
    /// subtends, the point it reaches and the density of the direction (the value
    /// [`Light::pdf_solid_angle`] gives). `None` when `p` is inside the light.
    fn sample_solid_angle(&self, p: Vec3, u: Vec2) -> Option<ConeSample>;
    /// Density of [`Light::sample_solid_angle`] per unit solid angle, for any direction
    /// inside the cone (0 when `p` is inside the light).
    fn pdf_solid_angle(&self, p: Vec3) -> f32;
}

impl Light for SphereLight {
    fn sample_area(&self, u: Vec2) -> LightSample {
        let (p, n) = sample_sphere_area(V3::from(self.center), self.radius, (u.x, u.y));
        LightSample {
            p: p.into(),
            n: n.into(),
        }
    }

    fn pdf_area(&self) -> f32 {
        1.0 / (4.0 * PI * self.radius * self.radius)
    }

    fn sample_solid_angle(&self, p: Vec3, u: Vec2) -> Option<ConeSample> {
        let c = sample_cone(V3::from(self.center), self.radius, V3::from(p), (u.x, u.y));
        c.valid.then(|| ConeSample {
            wi: c.wi.into(),
            light: LightSample {
                p: c.point.into(),
                n: c.normal.into(),
            },
            pdf: c.pdf,
        })
    }

    fn pdf_solid_angle(&self, p: Vec3) -> f32 {
        let dc2 = (self.center - p).length_squared();
        let r2 = self.radius * self.radius;
        if dc2 <= r2 {
            return 0.0;
        }
        cone_pdf(one_minus_cos_max(r2, dc2))
    }
}

/// [`Light::sample_area`] of the sphere (`center`, `radius`) in lanes, from the numbers
/// `u`: the point and the outward unit normal there.
#[inline(always)]
pub fn sample_sphere_area<R: Real>(center: V3<R>, radius: R, u: (R, R)) -> (V3<R>, V3<R>) {
    let n = uniform_sphere_lanes(u);
    (center + n * radius, n)
}

/// A direction towards a sphere light, in lanes ([`sample_cone`]).
#[derive(Clone, Copy, Debug)]
pub struct ConeLanes<R: Real> {
    /// False where the shading point is inside the sphere (the rest is then meaningless).
    pub valid: R::Mask,
    /// The unit direction from the shading point.
    pub wi: V3<R>,
    /// The point it reaches on the sphere.
    pub point: V3<R>,
    /// The sphere's outward unit normal there.
    pub normal: V3<R>,
    /// The density of the direction per unit solid angle.
    pub pdf: R,
}

/// [`Light::sample_solid_angle`] of the sphere (`center`, `radius`) from `p`, in lanes: a
/// direction uniform in the cone the sphere subtends, from the numbers `u`.
#[inline(always)]
pub fn sample_cone<R: Real>(center: V3<R>, radius: R, p: V3<R>, u: (R, R)) -> ConeLanes<R> {
    let one = R::splat(1.0);
    let to_c = center - p;
    let dc2 = to_c.length_squared();
    let r2 = radius * radius;
    let dc = dc2.sqrt();
    let wc = to_c / dc;
    // 1 − cosθ uniform in [0, 1 − cosθmax].
    let one_minus_cos_max = one_minus_cos_max(r2, dc2);
    let one_minus_cos = u.0 * one_minus_cos_max;
    let cos_t = one - one_minus_cos;
    let sin2_t = (one_minus_cos * (R::splat(2.0) - one_minus_cos)).max(R::splat(0.0));
    let sin_t = sin2_t.sqrt();
    let (sin_p, cos_p) = crate::math::sin_cos_2pi(u.1);
    let wi = Basis::from_z(wc).to_world(V3::new(sin_t * cos_p, sin_t * sin_p, cos_t));
    // Distance to the near intersection along wi (pbrt's formulation, clamped at the
    // silhouette where the discriminant rounds below zero).
    let ds = dc * cos_t - (r2 - dc2 * sin2_t).max(R::splat(0.0)).sqrt();
    let q = p + wi * ds;
    let n = (q - center).normalize();
    ConeLanes {
        valid: !dc2.le(r2),
        wi,
        point: center + n * radius,
        normal: n,
        pdf: cone_pdf(one_minus_cos_max),
    }
}

/// `1 − cosθmax` of the cone a sphere of squared radius `r2` subtends from squared
/// distance `dc2 > r2`, written to stay accurate for small cones.
#[inline(always)]
fn one_minus_cos_max<R: Real>(r2: R, dc2: R) -> R {
    let sin2_max = r2 / dc2;
    let cos_max = (R::splat(1.0) - sin2_max).max(R::splat(0.0)).sqrt();
    sin2_max / (R::splat(1.0) + cos_max)
}

/// The uniform density over a cone of `1 − cosθmax` = `one_minus_cos_max`, per steradian.
#[inline(always)]
fn cone_pdf<R: Real>(one_minus_cos_max: R) -> R {
    R::splat(1.0) / (R::splat(2.0 * PI) * one_minus_cos_max)
}

/// `GeometryFactor(P, L) = |N_P·D · N_L·D| / |D|⁴` with `D = L − P`: the Jacobian
/// `cosθ_P cosθ_L / |D|²` between light area and projected solid angle at `P`.
pub fn geometry_factor(p: Vec3, n_p: Vec3, l: Vec3, n_l: Vec3) -> f32 {
    geometry_factor_lanes(p.into(), n_p.into(), l.into(), n_l.into())
}

/// [`geometry_factor`] in lanes.
#[inline(always)]
pub fn geometry_factor_lanes<R: Real>(p: V3<R>, n_p: V3<R>, l: V3<R>, n_l: V3<R>) -> R {
    let d = l - p;
    let d2 = d.length_squared();
    (n_p.dot(d) * n_l.dot(d)).abs() / (d2 * d2)
}

/// A direction uniform on the unit sphere.
pub fn uniform_sphere(u: Vec2) -> Vec3 {
    uniform_sphere_lanes((u.x, u.y)).into()
}

/// [`uniform_sphere`] in lanes: `z = 1 − 2u₀` and the azimuth `2π u₁`.
#[inline(always)]
pub fn uniform_sphere_lanes<R: Real>(u: (R, R)) -> V3<R> {
    let one = R::splat(1.0);
    let z = one - R::splat(2.0) * u.0;
    let r = (one - z * z).max(R::splat(0.0)).sqrt();
    let (sin_p, cos_p) = crate::math::sin_cos_2pi(u.1);
    V3::new(r * cos_p, r * sin_p, z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chi2;
    use crate::sampler::Sampler;

    fn light() -> SphereLight {
        SphereLight {
            shape: 0,
            center: Vec3::new(0.3, -0.2, 3.0),
            radius: 1.2,
            radiance: Vec3::ONE,
        }
    }

    #[test]
    fn area_sampling_matches_its_pdf_chi2() {
        // Directions n of the sampled point: uniform on the sphere, density 1/(4π) per sr.
        let l = light();
        chi2::assert_direction_density(
            |s| (l.sample_area(s.next_2d()).p - l.center) / l.radius,
            |_| 1.0 / (4.0 * PI),
            Vec3::Z,
            std::f64::consts::PI,
            "sphere area",
        );
    }

    #[test]
    fn cone_sampling_matches_its_pdf_chi2() {
        let l = light();
        let p = Vec3::new(0.0, 0.0, 0.0);
        let pdf = l.pdf_solid_angle(p);
        let wc = (l.center - p).normalize();
        let cos_max = (1.0 - l.radius * l.radius / (l.center - p).length_squared()).sqrt();
        chi2::assert_direction_density(
            |s| l.sample_solid_angle(p, s.next_2d()).unwrap().wi,
            |w| if w.dot(wc) >= cos_max { pdf } else { 0.0 },
            wc,
            (cos_max as f64).acos(),
            "sphere cone",
        );
    }

    #[test]
    fn cone_samples_land_on_the_visible_cap() {
        let l = light();
        let p = Vec3::new(0.0, 0.0, -1.0);
        let mut s = crate::sampler::IndependentSampler::new(1, 2, 3);
        for _ in 0..10_000 {
            let c = l.sample_solid_angle(p, s.next_2d()).unwrap();
            let (wi, ls) = (c.wi, c.light);
            assert_eq!(c.pdf, l.pdf_solid_angle(p));
            assert!(((ls.p - l.center).length() - l.radius).abs() < 1e-4);
            // The point is along wi and faces p.
            let d = ls.p - p;
            assert!((d.normalize() - wi).length() < 2e-3, "{wi} {d}");
            assert!(ls.n.dot(-wi) >= -1e-3);
        }
    }

    #[test]
    fn solid_angle_pdf_integrates_to_one_over_the_cone() {
        let l = light();
        let p = Vec3::ZERO;
        let cos_max = (1.0 - l.radius * l.radius / (l.center - p).length_squared()).sqrt() as f64;
        let cone = 2.0 * std::f64::consts::PI * (1.0 - cos_max);
        assert!((l.pdf_solid_angle(p) as f64 * cone - 1.0).abs() < 1e-4);
        assert_eq!(l.pdf_solid_angle(l.center), 0.0);
    }

    #[test]
    fn geometry_factor_is_the_area_to_solid_angle_jacobian() {
        let g = geometry_factor(Vec3::ZERO, Vec3::Z, Vec3::new(0.0, 0.0, 2.0), -Vec3::Z);
        assert!((g - 0.25).abs() < 1e-6);
        let g = geometry_factor(Vec3::ZERO, Vec3::Z, Vec3::new(2.0, 0.0, 2.0), -Vec3::Z);
        // cosθ_P = cosθ_L = 1/√2, |D|² = 8.
        assert!((g - 0.5 / 8.0).abs() < 1e-6);
    }
}
