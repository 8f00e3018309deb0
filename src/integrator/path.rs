//! The path loop. It reads like the chapter's snippets — `SampleBRDF`, `EvalScattering`,
//! `pdfBrdf`, `SampleLight`, `PdfLight`, `GeometryFactor` — with one deliberate change,
//! needed for an unbiased estimate, and one change of convention:
//!
//! 1. Next-event estimation happens at a surface *before* the Russian-roulette decision
//!    of that surface's extension. (Placed inside the roulette loop, as in the chapter,
//!    each explicit connection would run with probability 0.8 without being divided by
//!    it, darkening direct light by 20 %.)
//! 2. The explicit contribution is `W · f · Le / p` with `f` the BRDF *without* the
//!    cosine and a two-cosine `GeometryFactor`, so that `p = PdfLight / GeometryFactor` is
//!    a density per projected solid angle. The chapter's `GeometryFactor` is the one-cosine
//!    change of variables from light area to direction, with which its `f = Kd ·
//!    EvalScattering` (cosine included) is right: the same estimate, another convention.
//!
//! Shading normals follow pbrt-v4 and Mitsuba 3 (see [`SurfacePoint`]): materials are
//! two-sided, the shading normal faces `wo`, and every cosine, BRDF and sampled lobe is
//! taken at it. A direction below the *geometric* surface neither ends a path nor refuses
//! a light connection; its ray starts on that side ([`SurfacePoint::spawn_origin`]). What
//! is still cut, and counted as `below_surface`, is a sampled direction below the
//! shading normal (a microfacet lobe's reflection past the horizon), where the BRDF is
//! zero.

use super::{RayCounts, Roulette, Strategy};
use crate::accel::Accel;
use crate::film::SurfaceSample;
use crate::light::{Light, geometry_factor};
use crate::material::{Brdf, Microfacet};
use crate::math::{Ray, Vec2, Vec3};
use crate::sampler::Sampler;
use crate::scene::{Hit, Scene, SphereLight, SurfacePoint};

/// Shadow rays stop this fraction short of the light point so that the light's own
/// surface, which the ray reaches at `t ≈ 1`, never counts as a blocker.
const SHADOW_RAY_SHRINK: f32 = 1e-4;

/// Estimates radiance along camera rays through one scene and one backend.
pub struct PathTracer<'a> {
    scene: &'a Scene,
    accel: &'a dyn Accel,
    strategy: Strategy,
    roulette: Roulette,
    /// First bounce of throughput roulette.
    rr_depth: u32,
    /// Most scattering events per path (`u32::MAX`: unlimited).
    max_depth: u32,
    /// The normal distribution of glossy materials.
    microfacet: Microfacet,
    /// For every shape, the index of its light in `scene.lights`, if it is one.
    light_of_shape: Vec<Option<u32>>,
}

impl<'a> PathTracer<'a> {
    /// A path tracer over `scene` traced through `accel`, ending paths by `roulette`.
    pub fn new(
        scene: &'a Scene,
        accel: &'a dyn Accel,
        strategy: Strategy,
        roulette: Roulette,
    ) -> Self {
        let mut light_of_shape = vec![None; scene.shapes.len()];
        for (i, l) in scene.lights.iter().enumerate() {
            light_of_shape[l.shape as usize] = Some(i as u32);
        }
        PathTracer {
            scene,
            accel,
            strategy,
            roulette,
            rr_depth: super::THROUGHPUT_RR_START,
            max_depth: u32::MAX,
            microfacet: Microfacet::default(),
            light_of_shape,
        }
    }

    /// The same tracer with throughput roulette starting at bounce `rr_depth` (the first
    /// visible surface is bounce 0); no effect on the chapter's roulette.
    pub fn with_rr_depth(mut self, rr_depth: u32) -> Self {
        self.rr_depth = rr_depth;
        self
    }

    /// The same tracer with paths that scatter at most `max_depth` times (pbrt's
    /// `maxdepth`: 0 leaves only lights seen directly, 1 direct lighting); `None`, the
    /// default, leaves Russian roulette alone to end them. A limit drops the light of
    /// longer paths, so it darkens the image: the estimate is no longer of the converged
    /// image.
    pub fn with_max_depth(mut self, max_depth: Option<u32>) -> Self {
        self.max_depth = max_depth.unwrap_or(u32::MAX);
        self
    }

    /// The same tracer with glossy materials using the normal distribution `microfacet`
    /// (GGX by default).
    pub fn with_microfacet(mut self, microfacet: Microfacet) -> Self {
        self.microfacet = microfacet;
        self
    }

    /// The strategy this tracer uses.
    pub fn strategy(&self) -> Strategy {
        self.strategy
    }

    /// One radiance sample along `ray`, drawing random numbers from `sampler`. When
    /// `visible` is given, the first surface the ray hits is recorded there (as pbrt's
    /// `VisibleSurface`: albedo, shading normal, distance); it is left alone on a miss.
    pub fn radiance<S: Sampler>(
        &self,
        ray: &Ray,
        sampler: &mut S,
        counts: &mut RayCounts,
        visible: Option<&mut SurfaceSample>,
    ) -> Vec3 {
        let hit = self.accel.intersect(ray);
        self.radiance_from(ray, hit, sampler, counts, visible)
    }

    /// [`Self::radiance`] along `ray` whose closest hit, `hit`, the caller has already
    /// asked the backend for (the camera rays of neighbouring pixels are traced
    /// together, [`Accel::intersect_coherent`]).
    pub fn radiance_from<S: Sampler>(
        &self,
        ray: &Ray,
        hit: Option<Hit>,
        sampler: &mut S,
        counts: &mut RayCounts,
        visible: Option<&mut SurfaceSample>,
    ) -> Vec3 {
        counts.primary += 1;
        let Some(hit) = hit else {
            return Vec3::ZERO;
        };
        let mut p = self.scene.surface(ray, &hit);
        let mut mat = *self.scene.material_of(hit.geom);
        if let Some(v) = visible {
            *v = SurfaceSample {
                albedo: mat.emission.map_or(mat.kd + mat.ks, |le| le.min(Vec3::ONE)),
                normal: p.ns,
                depth: hit.t * ray.dir.length(),
            };
        }
        if let Some(le) = mat.emission {
            return le;
        }
        let mut wo = -ray.dir.normalize();
        let mut w = Vec3::ONE;
        let mut c = Vec3::ZERO;
        let mut bounce = 0u32;
        loop {
            // The scattering at this vertex would be event `bounce + 1`.
            if bounce >= self.max_depth {
                break;
            }
            let brdf = mat.brdf(self.microfacet);
            // Explicit light connection.
            match self.strategy {
                Strategy::Implicit => {}
                Strategy::Explicit => {
                    c += w * 0.5 * self.sample_light_area(&p, wo, &brdf, sampler, counts)
                }
                Strategy::Mis => c += w * self.sample_light_mis(&p, wo, &brdf, sampler, counts),
            }
            // Russian roulette: continue with probability `survive`.
            let survive = self.roulette.survival(bounce, self.rr_depth, w);
            if sampler.next_1d() >= survive {
                break;
            }
            // Extend the path.
            let n = p.ns;
            let in_dir = brdf.sample(n, wo, sampler); // SampleBRDF
            let cos = n.dot(in_dir);
            if cos <= 0.0 {
                // Below the shading normal: a glossy lobe's mirrored microfacet direction,
                // where the BRDF is zero. The path ends, counted. (Below the geometric
                // surface alone is no reason: the ray goes on from that side.)
                counts.below_surface += 1;
                break;
            }
            let f = brdf.eval(n, wo, in_dir) * cos; // Kd · EvalScattering
            let pdf_brdf = brdf.pdf(n, wo, in_dir); // pdfBrdf
            if pdf_brdf <= 0.0 {
                break;
            }
            w *= f / (pdf_brdf * survive);
            let q = Ray::new(p.spawn_origin(in_dir), in_dir);
            counts.bounce += 1;
            let Some(next_hit) = self.accel.intersect(&q) else {
                break;
            };
            let next_mat = *self.scene.material_of(next_hit.geom);
            if let Some(le) = next_mat.emission {
                let weight = match self.strategy {
                    Strategy::Implicit => 1.0,
                    // Half, where next-event estimation could have found this light too.
                    Strategy::Explicit if self.nee_reaches(next_hit.geom, p.p) => 0.5,
                    Strategy::Explicit => 1.0,
                    Strategy::Mis => {
                        let pdf_light = self.pdf_light_solid_angle(next_hit.geom, p.p);
                        power_heuristic(pdf_brdf, pdf_light)
                    }
                };
                c += w * weight * le;
                break;
            }
            p = self.scene.surface(&q, &next_hit);
            mat = next_mat;
            wo = -in_dir;
            bounce += 1;
        }
        c
    }

    /// The chapter's explicit connection: `SampleLight` picks a light uniformly and a point
    /// uniformly on its area; `p = PdfLight / GeometryFactor`. Returns `f · Le / p`
    /// (unweighted) when the point is visible and facing, else zero.
    fn sample_light_area(
        &self,
        p: &SurfacePoint,
        wo: Vec3,
        brdf: &impl Brdf,
        sampler: &mut impl Sampler,
        counts: &mut RayCounts,
    ) -> Vec3 {
        let Some((light, pick_pdf, u)) = self.pick_light(sampler) else {
            return Vec3::ZERO;
        };
        let l = light.sample_area(u); // SampleLight
        let pdf_light = light.pdf_area() * pick_pdf; // PdfLight
        let prob = pdf_light / geometry_factor(p.p, p.ns, l.p, l.n);
        let in_dir = (l.p - p.p).normalize();
        let facing = l.n.dot(-in_dir) > 0.0 && p.ns.dot(in_dir) > 0.0;
        if !prob.is_finite() || prob <= 0.0 || !facing || !self.visible(p, light, l.p, counts) {
            return Vec3::ZERO;
        }
        brdf.eval(p.ns, wo, in_dir) * light.radiance / prob
    }

    /// MIS light sample: a direction uniform in the cone of a uniformly chosen light,
    /// weighted against BRDF sampling with the power heuristic.
    fn sample_light_mis(
        &self,
        p: &SurfacePoint,
        wo: Vec3,
        brdf: &impl Brdf,
        sampler: &mut impl Sampler,
        counts: &mut RayCounts,
    ) -> Vec3 {
        let Some((light, pick_pdf, u)) = self.pick_light(sampler) else {
            return Vec3::ZERO;
        };
        let Some(cone) = light.sample_solid_angle(p.p, u) else {
            return Vec3::ZERO;
        };
        let (in_dir, l) = (cone.wi, cone.light);
        let pdf_light = cone.pdf * pick_pdf;
        let cos = p.ns.dot(in_dir);
        if cos <= 0.0 || !pdf_light.is_finite() || pdf_light <= 0.0 {
            return Vec3::ZERO;
        }
        if !self.visible(p, light, l.p, counts) {
            return Vec3::ZERO;
        }
        // The roulette stays out of the weights: any pair summing to one is unbiased.
        let pdf_brdf = brdf.pdf(p.ns, wo, in_dir);
        let f = brdf.eval(p.ns, wo, in_dir) * cos;
        power_heuristic(pdf_light, pdf_brdf) * f * light.radiance / pdf_light
    }

    /// Chooses a light uniformly: the light, the probability of that choice, and two
    /// more uniform numbers for the point on it. Draws the same numbers whatever light is
    /// chosen, so random streams stay aligned; with a single light the choice takes no
    /// number. `None` without lights.
    fn pick_light(&self, sampler: &mut impl Sampler) -> Option<(&SphereLight, f32, Vec2)> {
        let lights = &self.scene.lights;
        if lights.is_empty() {
            return None;
        }
        let n = lights.len();
        let pick = if n > 1 { sampler.next_1d() } else { 0.0 };
        let u = sampler.next_2d();
        Some((
            &lights[((pick * n as f32) as usize).min(n - 1)],
            1.0 / n as f32,
            u,
        ))
    }

    /// Solid-angle density with which [`Self::sample_light_mis`] picks the direction
    /// towards light shape `geom` from `from`.
    fn pdf_light_solid_angle(&self, geom: u32, from: Vec3) -> f32 {
        match self.light_of_shape[geom as usize] {
            Some(i) => {
                self.scene.lights[i as usize].pdf_solid_angle(from) / self.scene.lights.len() as f32
            }
            None => 0.0,
        }
    }

    /// True when next-event estimation from `from` can produce a hit on shape `geom`: it is
    /// a light the light sampler knows and `from` lies outside it (from inside, no point of
    /// the sphere faces `from`).
    fn nee_reaches(&self, geom: u32, from: Vec3) -> bool {
        self.light_of_shape[geom as usize].is_some_and(|i| {
            let l = &self.scene.lights[i as usize];
            (l.center - from).length_squared() > l.radius * l.radius
        })
    }

    /// Shadow ray from `p` to the point `l` of `light` through the backend's occlusion
    /// query. The light itself need not be tested: `l` faces `p` (area sampling checks
    /// it; cone sampling picks the first point along the direction), so the segment
    /// short of `l` runs outside the sphere.
    fn visible(
        &self,
        p: &SurfacePoint,
        light: &SphereLight,
        l: Vec3,
        counts: &mut RayCounts,
    ) -> bool {
        counts.shadow += 1;
        let origin = p.spawn_origin(l - p.p);
        let shadow = Ray::segment(origin, l - origin, 0.0, 1.0 - SHADOW_RAY_SHRINK);
        !self.accel.occluded_except(&shadow, light.shape)
    }
}

/// Veach's power heuristic (β = 2) for the sample of density `a` against `b`.
#[inline]
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2.is_infinite() {
        return 1.0;
    }
    if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 }
}
