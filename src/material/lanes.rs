//! Eight surfaces' BRDFs in lanes: Lambertian, or glossy with a microfacet lobe (GGX's,
//! or Beckmann's or Phong's, [`super::LobeLanes`]). Every formula is the scalar BRDF's
//! own ([`lambertian_eval`], [`glossy_eval`], [`glossy_pdf`], the distributions' `D`,
//! `G1`, sampling and density), so each lane gives the bits [`Brdf`](super::Brdf) gives
//! that surface; what differs is only that the lanes evaluate both lobes and select.
//! Glass is not in lanes ([`BrdfLanes::gather`] refuses it; the caller takes
//! [`Brdf`](super::Brdf) path by path).

use super::microfacet::{GgxLanes, LobeLanes, mirror};
use super::{
    Distribution, SurfaceBrdf, cosine_hemisphere, glossy_eval, glossy_pdf, lambertian_eval,
    lambertian_pdf, lambertian_sample,
};
use crate::lanes::{Basis, F8, M8, Mask, Real, V3};
use crate::math::Vec3;
use crate::sampler::Sampler;

/// The BRDFs of eight surfaces, in lanes, their microfacet lobes `L` (GGX's by default;
/// [`super::ExpLobeLanes`] for Beckmann's and Phong's).
#[derive(Clone, Copy, Debug)]
pub struct BrdfLanes<L = GgxLanes> {
    kd: V3<F8>,
    ks: V3<F8>,
    /// The microfacet lobes (placeholders in Lambertian lanes, unused there).
    lobe: L,
    /// The probability of sampling the microfacet lobe (0 in Lambertian lanes).
    p_specular: F8,
    /// The lanes with a microfacet lobe.
    glossy: M8,
}

impl<L: LobeLanes> BrdfLanes<L> {
    /// The lanes of eight BRDFs; `None` if a glossy one has a lobe of another kind than
    /// `L`'s, or one is glass.
    #[inline(always)]
    pub fn gather(brdf: &[&SurfaceBrdf; 8]) -> Option<Self> {
        let mut kd = [Vec3::ZERO; 8];
        let mut ks = [Vec3::ZERO; 8];
        let mut dist: [Option<&Distribution>; 8] = [None; 8];
        let mut p = [0.0f32; 8];
        for i in 0..8 {
            match brdf[i] {
                SurfaceBrdf::Diffuse(l) => kd[i] = l.kd,
                SurfaceBrdf::Glossy(g) => {
                    (kd[i], ks[i], p[i]) = (g.kd, g.ks, g.p_specular);
                    dist[i] = Some(&g.distribution);
                }
                // Glass takes the scalar BSDF, lane by lane.
                SurfaceBrdf::Dielectric(_) => return None,
            }
        }
        let glossy = M8::from_fn(|i| dist[i].is_some());
        let lobe = L::gather(dist)?;
        Some(BrdfLanes {
            kd: V3::from_fn(|i| kd[i]),
            ks: V3::from_fn(|i| ks[i]),
            lobe,
            p_specular: F8(p),
            glossy,
        })
    }

    /// `EvalScattering` and `pdfBrdf`: the BRDF (without the cosine) and the sampling
    /// density at unit normals `n` for directions `wo`, `wi`.
    #[inline(always)]
    pub fn eval_pdf(&self, n: V3<F8>, wo: V3<F8>, wi: V3<F8>) -> (V3<F8>, F8) {
        let f_diffuse = lambertian_eval(self.kd, n, wi);
        let pdf_diffuse = lambertian_pdf(n, wi);
        if !self.glossy.any() {
            return (f_diffuse, pdf_diffuse);
        }
        let lobe = self.lobe;
        let f_glossy = glossy_eval(
            self.kd,
            self.ks,
            |c, s2| lobe.d(c, s2),
            |c, s2| lobe.g1(c, s2),
            n,
            wo,
            wi,
        );
        let pdf_glossy = glossy_pdf(self.p_specular, |o, i| lobe.pdf(o, i), n, wo, wi);
        (
            V3::select(self.glossy, f_glossy, f_diffuse),
            F8::select(self.glossy, pdf_glossy, pdf_diffuse),
        )
    }

    /// `SampleBRDF`: a direction for each lane, drawing the scalar BRDF's numbers from
    /// its sampler in its order (the lobe choice only in glossy lanes with two lobes, then
    /// the direction).
    #[inline(always)]
    pub fn sample<S: Sampler>(&self, n: V3<F8>, wo: V3<F8>, samplers: &mut [S; 8]) -> V3<F8> {
        if !self.glossy.any() {
            return lambertian_sample(n, S::next_2d_x8(samplers));
        }
        let frame = Basis::from_z(n);
        let one = F8::splat(1.0);
        let two_lobes = self.glossy & !self.p_specular.ge(one);
        let choice = S::next_1d_x8_where(samplers, two_lobes);
        let specular =
            self.glossy & (self.p_specular.ge(one) | (two_lobes & choice.lt(self.p_specular)));
        let u = S::next_2d_x8(samplers);
        let diffuse = frame.to_world(cosine_hemisphere(u));
        let wo_local = frame.to_local(wo);
        let m = self.lobe.sample_normal(wo_local, u);
        let reflected = frame.to_world(mirror(wo_local, m));
        // A grazing `wo` below the lobe reflects nothing: `-n` ends the path.
        let reflected = V3::select(wo_local.z.le(F8::splat(0.0)), -n, reflected);
        V3::select(specular, reflected, diffuse)
    }
}
