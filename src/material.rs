//! Materials and the BRDF interface (eval / sample / pdf), with the Lambertian BRDF.
//!
//! The integrator only talks to [`Brdf`]; glossy microfacet BRDFs plug in here.
#![forbid(unsafe_code)]

use crate::math::{Frame, Vec2, Vec3};
use std::f32::consts::PI;

/// A material as the `.scn` file describes it.
///
/// `brdf kd ks alpha [kt ior]` sets the diffuse and the (not yet used) glossy and
/// transmissive parameters; `light r g b` sets `emission`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Diffuse albedo.
    pub kd: Vec3,
    /// Specular colour (kept for the microfacet BRDF; unused by Lambertian).
    pub ks: Vec3,
    /// Phong-style shininess exponent (unused yet).
    pub alpha: f32,
    /// Transmission colour (unused yet).
    pub kt: Vec3,
    /// Index of refraction (unused yet).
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

    /// The BRDF of this material.
    pub fn brdf(&self) -> Lambertian {
        Lambertian { kd: self.kd }
    }
}

/// A BRDF seen from the integrator. Directions are unit vectors pointing away from the
/// surface; `n` is the unit shading normal.
pub trait Brdf {
    /// `f(wo, wi)`, the BRDF itself, *without* the cosine: the chapter's
    /// `Kd · EvalScattering(N, inDir)` (which includes `|N·inDir|`) divided by that cosine.
    fn eval(&self, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3;
    /// Draws `wi` from (approximately) `f·cos`, given two uniform numbers — `SampleBRDF`.
    fn sample(&self, n: Vec3, wo: Vec3, u: Vec2) -> Vec3;
    /// Solid-angle density of [`Brdf::sample`] — `pdfBrdf`.
    fn pdf(&self, n: Vec3, wo: Vec3, wi: Vec3) -> f32;
}

/// The Lambertian BRDF `Kd / π`, sampled cosine-weighted.
#[derive(Clone, Copy, Debug)]
pub struct Lambertian {
    pub kd: Vec3,
}

impl Brdf for Lambertian {
    fn eval(&self, n: Vec3, _wo: Vec3, wi: Vec3) -> Vec3 {
        if n.dot(wi) > 0.0 {
            self.kd / PI
        } else {
            Vec3::ZERO
        }
    }

    fn sample(&self, n: Vec3, _wo: Vec3, u: Vec2) -> Vec3 {
        Frame::from_z(n).to_world(sample_cosine_hemisphere(u))
    }

    fn pdf(&self, n: Vec3, _wo: Vec3, wi: Vec3) -> f32 {
        (n.dot(wi)).max(0.0) / PI
    }
}

/// Cosine-weighted direction about +Z, the chapter's `SampleLobe(N, sqrt(ξ1), 2πξ2)`:
/// `cos θ = sqrt(ξ1)`, `φ = 2πξ2`. Density `cos θ / π`.
pub fn sample_cosine_hemisphere(u: Vec2) -> Vec3 {
    let cos_t = u.x.sqrt();
    let sin_t = (1.0 - u.x).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chi2;
    use crate::sampler::Sampler;

    #[test]
    fn cosine_sampling_matches_its_pdf_chi2() {
        let n = Vec3::new(0.2, -0.4, 0.9).normalize();
        let brdf = Lambertian { kd: Vec3::ONE };
        chi2::assert_direction_density(
            |u| brdf.sample(n, n, u),
            |w| brdf.pdf(n, n, w),
            n,
            std::f64::consts::FRAC_PI_2,
            "cosine hemisphere",
        );
    }

    #[test]
    fn lambertian_is_energy_conserving() {
        // ∫ f cos dω = Kd: with cosine sampling every sample's weight f·cos/pdf is exactly Kd.
        let n = Vec3::Z;
        let brdf = Lambertian {
            kd: Vec3::splat(0.7),
        };
        let mut s = crate::sampler::IndependentSampler::new(3, 0, 0);
        for _ in 0..1000 {
            let wi = brdf.sample(n, n, s.next_2d());
            let pdf = brdf.pdf(n, n, wi);
            if pdf > 0.0 {
                let w = brdf.eval(n, n, wi) * n.dot(wi) / pdf;
                assert!((w - Vec3::splat(0.7)).abs().max_element() < 1e-4);
            }
        }
    }
}
