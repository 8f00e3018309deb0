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
//!
//! Glass ([`crate::material::Dielectric`]) adds three things, as in pbrt-v4 and Mitsuba 3:
//! directions through the surface carry light (in `SampleBRDF` and in light
//! connections); a smooth interface is a delta, sampled only, whose light is weighed 1
//! (`pdfBrdf` is infinite) and from which no light connection is made when it has no
//! other lobe; and a segment that ends on the inside of a glass surface has crossed its
//! medium, so the path weight takes Beer's law `Kt^t` ([`PathTracer::medium`]). Shadow
//! rays treat glass as opaque: light reaching a surface through glass is found by
//! `SampleBRDF` alone (caustics are noisy, as in every path tracer of this kind).

use super::{RayCounts, Roulette, Strategy};
use crate::accel::Accel;
use crate::film::SurfaceSample;
use crate::lanes::Real;
use crate::light::{Light, geometry_factor};
use crate::material::{Brdf, Material, Microfacet, Sampled, SurfaceBrdf};
use crate::math::{Ray, Vec2, Vec3};
use crate::sampler::Sampler;
use crate::scene::{Hit, Scene, SphereLight, SurfacePoint};

/// Shadow rays stop this fraction short of the light point so that the light's own
/// surface, which the ray reaches at `t ≈ 1`, never counts as a blocker.
pub(super) const SHADOW_RAY_SHRINK: f32 = 1e-4;

/// Estimates radiance along camera rays through one scene and one backend.
pub struct PathTracer<'a> {
    pub(super) scene: &'a Scene,
    pub(super) accel: &'a dyn Accel,
    pub(super) strategy: Strategy,
    pub(super) roulette: Roulette,
    /// First bounce of throughput roulette.
    pub(super) rr_depth: u32,
    /// Most scattering events per path (`u32::MAX`: unlimited).
    pub(super) max_depth: u32,
    /// For every shape, the index of its light in `scene.lights`, if it is one.
    light_of_shape: Vec<Option<u32>>,
    /// Every material's BRDF under `microfacet`, made once rather than at every hit.
    brdfs: Vec<SurfaceBrdf>,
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
            light_of_shape,
            brdfs: brdfs(scene, Microfacet::default()),
        }
    }

    /// The BRDF at surface point `p`: its material's, seen from the side the ray came
    /// from ([`SurfaceBrdf::facing`]).
    #[inline]
    pub(super) fn brdf_at(&self, p: &SurfacePoint) -> SurfaceBrdf {
        self.brdf_of(p.material).facing(p.front)
    }

    /// Material `material`'s BRDF as seen from the outside (glass from the inside takes
    /// [`SurfaceBrdf::facing`]; the other BRDFs are two-sided).
    #[inline(always)]
    pub(super) fn brdf_of(&self, material: u32) -> &SurfaceBrdf {
        &self.brdfs[material as usize]
    }

    /// Beer's law for the segment of `length` that ended at `p`: `Kt^length` when `p` was
    /// reached from the inside of a glass surface (the segment crossed its medium), else
    /// `None` (nothing to multiply). The medium of a segment is that of the surface it
    /// ends on from inside: each glass shape's inside is its medium and the rest is vacuum,
    /// so a camera inside glass is attenuated too, and where media nest or touch a segment
    /// is attenuated by the medium whose boundary it reaches (see `scenes/README.md`).
    #[inline]
    pub(super) fn medium(&self, p: &SurfacePoint, length: f32) -> Option<Vec3> {
        if p.front {
            return None;
        }
        let mat = &self.scene.materials[p.material as usize];
        mat.transmits().then(|| mat.attenuation(length))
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
        self.brdfs = brdfs(self.scene, microfacet);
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
        let mat = self.scene.material_of(hit.geom);
        if let Some(v) = visible {
            *v = visible_surface(mat, &p, ray, hit.t);
        }
        if let Some(le) = mat.emission {
            return le;
        }
        let mut wo = -ray.dir.normalize();
        let mut w = Vec3::ONE;
        if let Some(a) = self.medium(&p, hit.t * ray.dir.length()) {
            w *= a;
        }
        let mut c = Vec3::ZERO;
        let mut bounce = 0u32;
        loop {
            // The scattering at this vertex would be event `bounce + 1`.
            if bounce >= self.max_depth {
                break;
            }
            let brdf = self.brdf_at(&p);
            // Explicit light connection: SampleLight, then its shadow ray.
            if let Some(link) = self.connect_light(&p, wo, &brdf, sampler) {
                counts.shadow += 1;
                if !self.accel.occluded_except(&link.shadow, link.light_shape) {
                    c += w * link.value;
                }
            }
            // Russian roulette, then SampleBRDF.
            let (q, weight, pdf_brdf) = match self.scatter(&p, wo, &brdf, bounce, w, sampler) {
                Scatter::Absorbed => break,
                Scatter::BelowSurface => {
                    counts.below_surface += 1;
                    break;
                }
                Scatter::Extend {
                    ray,
                    weight,
                    pdf_brdf,
                } => (ray, weight, pdf_brdf),
            };
            w *= weight;
            counts.bounce += 1;
            let Some(next_hit) = self.accel.intersect(&q) else {
                break;
            };
            let next_mat = *self.scene.material_of(next_hit.geom);
            if let Some(le) = next_mat.emission {
                c += w * self.light_hit_weight(next_hit.geom, p.p, pdf_brdf) * le;
                break;
            }
            p = self.scene.surface(&q, &next_hit);
            if let Some(a) = self.medium(&p, next_hit.t * q.dir.length()) {
                w *= a;
            }
            wo = -q.dir;
            bounce += 1;
        }
        c
    }

    /// The explicit light connection at `p` for the strategy (none for implicit): a light
    /// point chosen by `SampleLight`, the shadow ray to it and what it adds, unweighted by
    /// the path, if the ray is not blocked. `None` when the point cannot contribute
    /// (behind the surface, facing away, a zero density); the numbers are drawn either way.
    /// None, and no number drawn, at a surface whose every lobe is a delta.
    pub(super) fn connect_light(
        &self,
        p: &SurfacePoint,
        wo: Vec3,
        brdf: &impl Brdf,
        sampler: &mut impl Sampler,
    ) -> Option<LightLink> {
        if brdf.is_delta() {
            return None;
        }
        match self.strategy {
            Strategy::Implicit => None,
            Strategy::Explicit => self.sample_light_area(p, wo, brdf, sampler),
            Strategy::Mis => self.sample_light_mis(p, wo, brdf, sampler),
        }
    }

    /// Russian roulette at `bounce` for a path of weight `w`, then `SampleBRDF`: the ray
    /// that extends the path, the factor `f · cos / (pdfBrdf · survive)` it multiplies the
    /// path weight by, and `pdfBrdf` for the MIS weight of a light it hits.
    pub(super) fn scatter(
        &self,
        p: &SurfacePoint,
        wo: Vec3,
        brdf: &impl Brdf,
        bounce: u32,
        w: Vec3,
        sampler: &mut impl Sampler,
    ) -> Scatter {
        // Russian roulette: continue with probability `survive`.
        let survive = self.roulette.survival(bounce, self.rr_depth, w);
        if sampler.next_1d() >= survive {
            return Scatter::Absorbed;
        }
        let n = p.ns;
        let in_dir = match brdf.sample_lobe(n, wo, sampler) {
            Sampled::Direction(in_dir) => in_dir, // SampleBRDF
            Sampled::Delta { wi, weight } => {
                // Smooth glass: the weight is the lobe's, `pdfBrdf` a delta's.
                return Scatter::Extend {
                    ray: Ray::new(p.spawn_origin(wi), wi),
                    weight: weight / survive,
                    pdf_brdf: f32::INFINITY,
                };
            }
            Sampled::Failed => return Scatter::BelowSurface,
        };
        let cos = n.dot(in_dir);
        if cos <= 0.0 && !brdf.transmits() {
            // Below the shading normal: a glossy lobe's mirrored microfacet direction,
            // where the BRDF is zero. The path ends, counted. (Below the geometric
            // surface alone is no reason: the ray goes on from that side.)
            return Scatter::BelowSurface;
        }
        let f = brdf.eval(n, wo, in_dir) * cos.abs(); // Kd · EvalScattering
        let pdf_brdf = brdf.pdf(n, wo, in_dir); // pdfBrdf
        if pdf_brdf <= 0.0 {
            return Scatter::Absorbed;
        }
        Scatter::Extend {
            ray: Ray::new(p.spawn_origin(in_dir), in_dir),
            weight: f / (pdf_brdf * survive),
            pdf_brdf,
        }
    }

    /// The weight of the light that a BRDF-sampled ray from `from` (sampled with density
    /// `pdf_brdf`) finds on emitting shape `geom`: 1 for implicit, the chapter's 0.5 for
    /// explicit where next-event estimation could have found it too, the power heuristic
    /// against `PdfLight` for MIS.
    #[inline]
    pub(super) fn light_hit_weight(&self, geom: u32, from: Vec3, pdf_brdf: f32) -> f32 {
        match self.strategy {
            Strategy::Implicit => 1.0,
            // Half, where next-event estimation could have found this light too (not
            // after a delta bounce, whose direction no light sample draws).
            Strategy::Explicit if pdf_brdf.is_finite() && self.nee_reaches(geom, from) => 0.5,
            Strategy::Explicit => 1.0,
            Strategy::Mis => {
                let pdf_light = self.pdf_light_solid_angle(geom, from);
                power_heuristic(pdf_brdf, pdf_light)
            }
        }
    }

    /// The chapter's explicit connection: `SampleLight` picks a light uniformly and a point
    /// uniformly on its area; `p = PdfLight / GeometryFactor`. The link carries
    /// `0.5 · f · Le / p` (the chapter's weight) when the point faces `p`.
    fn sample_light_area(
        &self,
        p: &SurfacePoint,
        wo: Vec3,
        brdf: &impl Brdf,
        sampler: &mut impl Sampler,
    ) -> Option<LightLink> {
        let (light, pick_pdf, u) = self.pick_light(sampler)?;
        let l = light.sample_area(u); // SampleLight
        let pdf_light = light.pdf_area() * pick_pdf; // PdfLight
        let prob = pdf_light / geometry_factor(p.p, p.ns, l.p, l.n);
        let in_dir = (l.p - p.p).normalize();
        let facing = l.n.dot(-in_dir) > 0.0 && (p.ns.dot(in_dir) > 0.0 || brdf.transmits());
        if !prob.is_finite() || prob <= 0.0 || !facing {
            return None;
        }
        let value = 0.5 * (brdf.eval(p.ns, wo, in_dir) * light.radiance / prob);
        Some(self.link(p, light, l.p, value))
    }

    /// MIS light sample: a direction uniform in the cone of a uniformly chosen light,
    /// weighted against BRDF sampling with the power heuristic.
    fn sample_light_mis(
        &self,
        p: &SurfacePoint,
        wo: Vec3,
        brdf: &impl Brdf,
        sampler: &mut impl Sampler,
    ) -> Option<LightLink> {
        let (light, pick_pdf, u) = self.pick_light(sampler)?;
        let cone = light.sample_solid_angle(p.p, u)?;
        let (in_dir, l) = (cone.wi, cone.light);
        let pdf_light = cone.pdf * pick_pdf;
        let cos = p.ns.dot(in_dir);
        if cos <= 0.0 && !brdf.transmits() || !pdf_light.is_finite() || pdf_light <= 0.0 {
            return None;
        }
        // The roulette stays out of the weights: any pair summing to one is unbiased.
        let pdf_brdf = brdf.pdf(p.ns, wo, in_dir);
        let f = brdf.eval(p.ns, wo, in_dir) * cos.abs();
        let value = power_heuristic(pdf_light, pdf_brdf) * f * light.radiance / pdf_light;
        Some(self.link(p, light, l.p, value))
    }

    /// The shadow ray from `p` to the point `l` of `light`, carrying `value`. The light
    /// itself need not be tested: `l` faces `p` (area sampling checks it; cone sampling
    /// picks the first point along the direction), so the segment short of `l` runs
    /// outside the sphere.
    fn link(&self, p: &SurfacePoint, light: &SphereLight, l: Vec3, value: Vec3) -> LightLink {
        let origin = p.spawn_origin(l - p.p);
        LightLink {
            shadow: Ray::segment(origin, l - origin, 0.0, 1.0 - SHADOW_RAY_SHRINK),
            light_shape: light.shape,
            value,
        }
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
}

/// The BRDF of every material of `scene`, glossy lobes shaped by `microfacet`.
fn brdfs(scene: &Scene, microfacet: Microfacet) -> Vec<SurfaceBrdf> {
    scene.materials.iter().map(|m| m.brdf(microfacet)).collect()
}

/// The first visible surface as the film's surface layers record it (pbrt's
/// `VisibleSurface`): albedo (a light's radiance clamped to 1; glass's `Kd + Kt`
/// clamped to 1), shading normal, distance
/// along `ray` to the hit at `t`.
pub(super) fn visible_surface(
    mat: &Material,
    p: &SurfacePoint,
    ray: &Ray,
    t: f32,
) -> SurfaceSample {
    SurfaceSample {
        albedo: match mat.emission {
            Some(le) => le.min(Vec3::ONE),
            // Glass: what its interface lets through, tinted by its medium (OIDN asks 1 or
            // the transmission colour of a dielectric), plus its diffuse lobe.
            None if mat.transmits() => (mat.kd + mat.kt).min(Vec3::ONE),
            None => mat.kd + mat.ks,
        },
        normal: p.ns,
        depth: t * ray.dir.length(),
    }
}

/// A light connection waiting for its shadow ray ([`PathTracer::connect_light`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct LightLink {
    /// The segment from the surface to the light point, short of the point.
    pub shadow: Ray,
    /// The light's shape, which the shadow ray need not test.
    pub light_shape: u32,
    /// What the connection adds when the segment is clear, before the path weight.
    pub value: Vec3,
}

/// What [`PathTracer::scatter`] does with a path.
#[derive(Clone, Copy, Debug)]
pub(super) enum Scatter {
    /// Russian roulette ended it, or the sample had no density.
    Absorbed,
    /// The sampled direction is below the shading normal (counted).
    BelowSurface,
    /// The path goes on along `ray`, its weight multiplied by `weight`.
    Extend {
        ray: Ray,
        weight: Vec3,
        pdf_brdf: f32,
    },
}

/// Veach's power heuristic (β = 2) for the sample of density `a` against `b`.
#[inline(always)]
pub fn power_heuristic<R: Real>(a: R, b: R) -> R {
    let (a2, b2) = (a * a, b * b);
    let sum = a2 + b2;
    let ratio = R::select(sum.gt(R::splat(0.0)), a2 / sum, R::splat(0.0));
    // An infinite a² wins outright (a NaN one gives the ratio's 0, as `NaN > 0` fails).
    R::select(a2.ge(R::splat(f32::INFINITY)), R::splat(1.0), ratio)
}
