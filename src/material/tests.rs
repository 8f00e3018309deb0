//! The BRDFs' tests: sampling against density (χ²), reciprocity, finiteness at extreme
//! exponents, and the white furnace (directional albedo by sampling against quadrature).

use super::*;
use crate::chi2;
use crate::math::Vec2;
use crate::sampler::{IndependentSampler, Sampler};
use std::f64::consts::PI as PI64;

/// A unit direction at `theta` degrees from +Z, in the x–z plane.
fn at_degrees(theta: f32) -> Vec3 {
    let t = theta.to_radians();
    Vec3::new(t.sin(), 0.0, t.cos())
}

#[test]
fn cosine_sampling_matches_its_pdf_chi2() {
    let n = Vec3::new(0.2, -0.4, 0.9).normalize();
    let brdf = Lambertian { kd: Vec3::ONE };
    chi2::assert_direction_density(
        |s| brdf.sample(n, n, s),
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
    let mut s = IndependentSampler::new(3, 0, 0);
    for _ in 0..1000 {
        let wi = brdf.sample(n, n, &mut s);
        let pdf = brdf.pdf(n, n, wi);
        if pdf > 0.0 {
            let w = brdf.eval(n, n, wi) * n.dot(wi) / pdf;
            assert!((w - Vec3::splat(0.7)).abs().max_element() < 1e-4);
        }
    }
}

#[test]
fn microfacet_sampling_matches_its_pdf_chi2() {
    // Every distribution, rough to sharp (GGX/Beckmann width 0.71, 0.25, 0.07), from normal
    // to grazing incidence. The upper hemisphere is binned and the mirrored directions
    // below the surface (which end a path) fall into the outside bin: below, near −wo, the
    // density of Phong's and Beckmann's mirrors has an integrable 1/|wo·m| peak that no
    // grid resolves, and none of those directions is used. The sharp lobe stops at 75°: at
    // 88° it is ~0.005 rad thick in θ, about two of the grid's quadrature sub-steps.
    for kind in Microfacet::ALL {
        for exponent in [2.0, 30.0, 400.0] {
            let d = Distribution::new(kind, exponent);
            let grazing: &[f32] = if exponent < 100.0 { &[88.0] } else { &[] };
            for &theta in [0.0, 45.0, 75.0].iter().chain(grazing) {
                let wo = at_degrees(theta);
                chi2::assert_direction_density(
                    |s| d.sample(wo, s.next_2d()),
                    |wi| d.pdf(wo, wi),
                    Vec3::Z,
                    std::f64::consts::FRAC_PI_2,
                    &format!("{kind} exponent {exponent} at {theta}°"),
                );
            }
        }
    }
}

#[test]
fn glossy_mixture_sampling_matches_its_pdf_chi2() {
    // Both lobes, the lobe choice included, about a tilted shading normal; the upper
    // hemisphere binned and the rest in the outside bin, as below.
    let n = Vec3::new(0.3, 0.2, 0.9).normalize();
    let wo = Frame::from_z(n).to_world(at_degrees(60.0));
    for kind in Microfacet::ALL {
        let brdf = Glossy::new(Vec3::splat(0.4), Vec3::splat(0.3), 20.0, kind);
        chi2::assert_direction_density(
            |s| brdf.sample(n, wo, s),
            |wi| brdf.pdf(n, wo, wi),
            n,
            std::f64::consts::FRAC_PI_2,
            &format!("{kind} mixture"),
        );
    }
}

/// Random unit vectors in the upper hemisphere, grazing ones included.
fn upper_directions(count: usize, seed: u64) -> Vec<Vec3> {
    let mut s = IndependentSampler::new(seed, 0, 0);
    let mut dirs: Vec<Vec3> = (0..count)
        .map(|_| {
            let u = s.next_2d();
            let z = u.x.max(1e-7);
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * std::f32::consts::PI * u.y;
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect();
    dirs.extend([
        Vec3::Z,
        at_degrees(89.99),
        Vec3::new(1.0, 0.0, 1e-7).normalize(),
    ]);
    dirs
}

#[test]
fn glossy_eval_is_reciprocal_and_non_negative() {
    let dirs = upper_directions(300, 5);
    for kind in Microfacet::ALL {
        for exponent in [0.0, 10.0, 1000.0] {
            let b = Glossy::new(
                Vec3::new(0.2, 0.3, 0.1),
                Vec3::new(0.5, 0.4, 0.7),
                exponent,
                kind,
            );
            for (i, &wo) in dirs.iter().enumerate() {
                for &wi in dirs.iter().skip(i) {
                    let (a, c) = (b.eval(Vec3::Z, wo, wi), b.eval(Vec3::Z, wi, wo));
                    assert!(a.cmpge(Vec3::ZERO).all(), "{kind} {exponent}: f = {a}");
                    let tol = 1e-5 * a.max_element().max(1.0);
                    assert!(
                        (a - c).abs().max_element() <= tol,
                        "{kind} {exponent}: f({wo}, {wi}) = {a} but f({wi}, {wo}) = {c}"
                    );
                }
            }
        }
    }
}

#[test]
fn extreme_exponents_give_finite_values() {
    let dirs = upper_directions(200, 7);
    let below = [-Vec3::Z, Vec3::new(0.5, 0.0, -0.01).normalize()];
    let mut s = IndependentSampler::new(9, 0, 0);
    for kind in Microfacet::ALL {
        for exponent in [0.0, 1e6] {
            let b = Glossy::new(Vec3::splat(0.3), Vec3::splat(0.6), exponent, kind);
            for &wo in &dirs {
                for &wi in dirs.iter().chain(&below) {
                    let (f, pdf) = (b.eval(Vec3::Z, wo, wi), b.pdf(Vec3::Z, wo, wi));
                    assert!(
                        f.is_finite() && f.cmpge(Vec3::ZERO).all(),
                        "{kind} {exponent}: f = {f}"
                    );
                    assert!(
                        pdf.is_finite() && pdf >= 0.0,
                        "{kind} {exponent}: pdf = {pdf}"
                    );
                }
                for _ in 0..20 {
                    let wi = b.sample(Vec3::Z, wo, &mut s);
                    assert!(
                        wi.is_finite() && (wi.length() - 1.0).abs() < 1e-3,
                        "{kind} {exponent}: sampled {wi} from {wo}"
                    );
                    let pdf = b.pdf(Vec3::Z, wo, wi);
                    assert!(
                        pdf.is_finite() && pdf >= 0.0,
                        "{kind} {exponent}: pdf {pdf}"
                    );
                }
            }
        }
    }
}

/// Directional albedo `∫ f cos dωi` (green channel) of `b` seen from `wo`, by sampling
/// `b` (`n` samples): mean and σ of the mean. Samples below the surface count zero.
fn albedo_sampled(b: &Glossy, wo: Vec3, n: usize) -> (f64, f64) {
    let mut s = IndependentSampler::new(21, 0, 0);
    let (mut sum, mut sum2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let wi = b.sample(Vec3::Z, wo, &mut s);
        let pdf = b.pdf(Vec3::Z, wo, wi);
        let x = if wi.z > 0.0 && pdf > 0.0 {
            (b.eval(Vec3::Z, wo, wi).y * wi.z / pdf) as f64
        } else {
            0.0
        };
        sum += x;
        sum2 += x * x;
    }
    let mean = sum / n as f64;
    let var = (sum2 / n as f64 - mean * mean).max(0.0);
    (mean, (var / n as f64).sqrt())
}

/// The same albedo by the midpoint rule on a (θ, φ) grid of `k × 4k` cells (uniform in θ,
/// so that a lobe about the normal spans many cells).
fn albedo_quadrature(b: &Glossy, wo: Vec3, k: usize) -> f64 {
    let (dt, dp) = (0.5 * PI64 / k as f64, 2.0 * PI64 / (4 * k) as f64);
    let mut sum = 0.0;
    for i in 0..k {
        let t = (i as f64 + 0.5) * dt;
        let (sin, cos) = t.sin_cos();
        for j in 0..4 * k {
            let phi = (j as f64 + 0.5) * dp;
            let wi = Vec3::new(
                (sin * phi.cos()) as f32,
                (sin * phi.sin()) as f32,
                cos as f32,
            );
            sum += b.eval(Vec3::Z, wo, wi).y as f64 * cos * sin;
        }
    }
    sum * dt * dp
}

#[test]
fn white_furnace_albedo_by_sampling_matches_quadrature() {
    // A pure specular lobe (Kd = 0, Ks = 1: Fresnel 1) from rough to sharp and from the
    // normal to 89°, and an even mix (Kd + Ks = 1) at two exponents: sampling, the lobe
    // choice and the mixture's pdf against quadrature of f·cos. 200 000 samples give σ of
    // 1e-3 to 1e-2 of the mean (the larger at 89°); the 400 × 1600 midpoint grid is within
    // 3e-5 of the integral for these lobes (it moves by < 2e-5 from 800 × 3200, error ∝
    // h²), so the two must agree within 4σ + 1e-4.
    //
    // With each D's exact Smith G1 the pure lobe's single-scattering albedo
    // ∫ D G1(ωo) G1(ωi) / (4 cos θo) dωi is at most 1 (G1(ωi) ≤ 1 and the visible normals
    // integrate to 1): both estimates must show it, the quadrature within its 1e-4 and the
    // sampled mean within 4σ, for every distribution and exponent, Phong's included.
    for kind in Microfacet::ALL {
        for exponent in [0.0, 1.0, 2.0, 5.0, 10.0, 100.0] {
            for (kd, ks) in [(0.0, 1.0), (0.5, 0.5)] {
                if kd > 0.0 && exponent != 1.0 && exponent != 100.0 {
                    continue;
                }
                let b = Glossy::new(Vec3::splat(kd), Vec3::splat(ks), exponent, kind);
                let angles: &[f32] = if kd > 0.0 {
                    &[0.0, 60.0, 85.0]
                } else {
                    &[0.0, 45.0, 75.0, 85.0, 89.0]
                };
                for &theta in angles {
                    let wo = at_degrees(theta);
                    let (mean, sigma) = albedo_sampled(&b, wo, 200_000);
                    let quad = albedo_quadrature(&b, wo, 400);
                    let what = format!("{kind} exponent {exponent} kd {kd} ks {ks} at {theta}°");
                    println!("{what}: sampled {mean:.4} ± {sigma:.4}, quadrature {quad:.4}");
                    assert!(
                        (mean - quad).abs() < 4.0 * sigma + 1e-4,
                        "{what}: sampled {mean} ± {sigma}, quadrature {quad}"
                    );
                    if kd == 0.0 {
                        assert!(quad <= 1.0 + 1e-4, "{what}: albedo {quad} by quadrature");
                        // (+1e-6: f32 rounding where every weight is 1 and σ = 0.)
                        assert!(
                            mean <= 1.0 + 4.0 * sigma + 1e-6,
                            "{what}: albedo {mean} ± {sigma} by sampling"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn zero_ks_is_the_lambertian_brdf() {
    // Ks = 0: the same numbers drawn and the same values, bit for bit.
    let m = Material::diffuse(Vec3::new(0.3, 0.5, 0.7));
    let SurfaceBrdf::Diffuse(l) = m.brdf(Microfacet::Ggx) else {
        panic!("Ks = 0 must give the Lambertian BRDF");
    };
    assert_eq!(l.kd, m.kd);
    let glossy = Material::glossy(m.kd, Vec3::splat(0.1), 10.0).brdf(Microfacet::Ggx);
    assert!(matches!(glossy, SurfaceBrdf::Glossy(_)));
}

#[test]
fn a_lobe_choice_is_drawn_only_with_two_lobes() {
    // Two lobes draw three numbers (choice, direction), one lobe two.
    struct Counting(IndependentSampler, usize);
    impl Sampler for Counting {
        fn start(seed: u64, pixel: u64, pass: u64) -> Self {
            Counting(IndependentSampler::start(seed, pixel, pass), 0)
        }
        fn next_1d(&mut self) -> f32 {
            self.1 += 1;
            self.0.next_1d()
        }
        fn next_2d(&mut self) -> Vec2 {
            self.1 += 2;
            self.0.next_2d()
        }
    }
    let wo = at_degrees(30.0);
    for (kd, ks, numbers) in [(0.5, 0.0, 2), (0.0, 0.5, 2), (0.4, 0.5, 3)] {
        let b = Material::glossy(Vec3::splat(kd), Vec3::splat(ks), 10.0).brdf(Microfacet::Ggx);
        let mut s = Counting::start(1, 2, 3);
        b.sample(Vec3::Z, wo, &mut s);
        assert_eq!(s.1, numbers, "kd {kd} ks {ks}");
    }
}
