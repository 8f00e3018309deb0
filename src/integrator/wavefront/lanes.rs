//! The wavefront's stages eight paths at a time: `SampleLight` (MIS or explicit) and
//! roulette with `SampleBRDF`, in [`F8`] lanes.
//!
//! The arithmetic is the scalar loop's own, written once over the lane type: the
//! sampler's draws ([`Sampler::next_2d_x8`]), the cone sampling of a sphere light
//! ([`sample_cone`]), the BRDFs ([`BrdfLanes`]: Lambertian and glossy), the power
//! heuristic, the area sampling of a sphere light and its geometry factor, and the
//! ray-origin offset. Each lane
//! rounds as the scalar operation does, and the decisions (a light sample refused, a
//! path absorbed) are the scalar loop's comparisons, NaN cases included, so a lane ends
//! with the bits the scalar loop gives that path. What stays scalar per lane: the light
//! picked (a table look-up), Phong's shadowing term (another), and glass, which takes
//! the scalar loop's functions path by path. Beckmann and Phong lobes run in lanes of
//! their own ([`crate::material::ExpLobeLanes`]), out of line from the GGX ones.

use super::super::PathTracer;
use super::super::path::{SHADOW_RAY_SHRINK, power_heuristic};
use crate::lanes::{Bits, F8, M8, Mask, Real, U8, V3};
use crate::light::{Light, geometry_factor_lanes, sample_cone, sample_sphere_area};
use crate::material::{Brdf, BrdfLanes, LobeLanes, SurfaceBrdf};
use crate::math::{Ray, Vec3};
use crate::sampler::Sampler;
use crate::scene::{SphereLight, SurfacePoint};

/// Eight surface points and their `wo`, in lanes ([`super::paths::Paths::surface_lanes`]).
pub(super) struct SurfaceLanes {
    pub p: V3<F8>,
    pub ns: V3<F8>,
    pub ng: V3<F8>,
    pub origin: V3<F8>,
    pub wo: V3<F8>,
}

impl SurfaceLanes {
    /// Where a ray leaving in `dir` starts ([`SurfacePoint::spawn_origin`]).
    #[inline(always)]
    fn spawn_origin(&self, dir: V3<F8>) -> V3<F8> {
        SurfacePoint::spawn_origin_lanes(self.p, self.ng, self.origin, dir)
    }
}

/// Eight light connections: where `valid`, the shadow segment from `origin` along `dir`
/// (to `t = 1 − shrink`), the light's shape and the contribution before the path weight.
pub(super) struct LinkLanes {
    pub valid: M8,
    pub origin: V3<F8>,
    pub dir: V3<F8>,
    pub light_shape: U8,
    pub value: V3<F8>,
}

impl LinkLanes {
    /// Lane `i`'s shadow ray.
    #[inline(always)]
    pub fn shadow(&self, i: usize) -> Ray {
        Ray::segment(
            self.origin.at(i),
            self.dir.at(i),
            0.0,
            1.0 - SHADOW_RAY_SHRINK,
        )
    }
}

/// Eight scatterings ([`PathTracer::scatter`] in lanes): a lane goes on where neither
/// `absorbed` nor `below` is set.
pub(super) struct ScatterLanes {
    pub absorbed: M8,
    pub below: M8,
    pub origin: V3<F8>,
    pub dir: V3<F8>,
    pub weight: V3<F8>,
    pub pdf_brdf: F8,
}

/// The eight BRDFs' `(eval, pdf)` for directions `wi`: in lanes where [`BrdfLanes`]
/// takes them (`lanes`), else lane by lane through [`Brdf`].
#[inline(always)]
fn eval_pdf<L: LobeLanes>(
    brdf: &[&SurfaceBrdf; 8],
    lanes: Option<&BrdfLanes<L>>,
    at: &SurfaceLanes,
    wi: V3<F8>,
) -> (V3<F8>, F8) {
    match lanes {
        Some(b) => b.eval_pdf(at.ns, at.wo, wi),
        None => {
            let f: [Vec3; 8] =
                std::array::from_fn(|i| brdf[i].eval(at.ns.lane(i), at.wo.lane(i), wi.lane(i)));
            let pdf = F8::from_fn(|i| brdf[i].pdf(at.ns.lane(i), at.wo.lane(i), wi.lane(i)));
            (V3::from_fn(|i| f[i]), pdf)
        }
    }
}

/// The lights of eight paths, in lanes.
struct LightLanes {
    center: V3<F8>,
    radius: F8,
    radiance: V3<F8>,
    shape: U8,
    /// `PdfLight` per unit area ([`Light::pdf_area`]).
    pdf_area: F8,
}

impl LightLanes {
    /// `light` in every lane (a scene with one light): no gathers.
    #[inline(always)]
    fn splat(l: &SphereLight) -> Self {
        LightLanes {
            center: V3::splat(l.center),
            radius: F8::splat(l.radius),
            radiance: V3::splat(l.radiance),
            shape: U8::splat(l.shape),
            pdf_area: F8::splat(l.pdf_area()),
        }
    }

    /// Light `index[i]` of `lights` in lane `i`.
    #[inline(always)]
    fn gather(lights: &[SphereLight], index: [usize; 8]) -> Self {
        let light: [&SphereLight; 8] = std::array::from_fn(|i| &lights[index[i]]);
        LightLanes {
            center: V3::from_fn(|i| light[i].center),
            radius: F8::from_fn(|i| light[i].radius),
            radiance: V3::from_fn(|i| light[i].radiance),
            shape: U8::from_fn(|i| light[i].shape),
            pdf_area: F8::from_fn(|i| light[i].pdf_area()),
        }
    }
}

/// The lights eight paths connect to (`pick_light` in lanes: uniformly, no number with
/// one light) and the two numbers for the point on each; `None` without lights (no
/// number drawn, as in the scalar loop).
#[inline(always)]
fn pick_lights<S: Sampler>(
    t: &PathTracer<'_>,
    samplers: &mut [S; 8],
) -> Option<(LightLanes, (F8, F8))> {
    let lights = &t.scene.lights;
    match lights.len() {
        0 => None,
        1 => Some((LightLanes::splat(&lights[0]), S::next_2d_x8(samplers))),
        n => {
            let pick = S::next_1d_x8(samplers);
            let u = S::next_2d_x8(samplers);
            let index = std::array::from_fn(|i| ((pick.0[i] * n as f32) as usize).min(n - 1));
            Some((LightLanes::gather(lights, index), u))
        }
    }
}

/// No light connection in any lane.
#[inline(always)]
fn no_links(v: V3<F8>) -> LinkLanes {
    LinkLanes {
        valid: M8::splat(false),
        origin: v,
        dir: v,
        light_shape: U8::from_fn(|_| 0),
        value: v,
    }
}

/// The shadow segments from eight surface points to the points `point` on their lights,
/// carrying `value` where `valid`.
#[inline(always)]
fn links(
    at: &SurfaceLanes,
    light: &LightLanes,
    valid: M8,
    point: V3<F8>,
    value: V3<F8>,
) -> LinkLanes {
    let origin = at.spawn_origin(point - at.p);
    LinkLanes {
        valid,
        origin,
        dir: point - origin,
        light_shape: light.shape,
        value,
    }
}

/// `SampleLight` for eight paths ([`PathTracer::connect_light`] in lanes, the BRDFs
/// `brdf` in `lanes` where they are): with `AREA` false, MIS's direction in the cone of
/// the light weighted by the power heuristic; with `AREA`, the chapter's explicit point
/// uniform on the light's area (`PdfLight`, `GeometryFactor`) at the weight 0.5. `None`
/// for a scene without lights (the caller takes the scalar stage, which draws no number
/// either). One copy per strategy (a strategy matched inside cost MIS 4 %).
#[inline(always)]
pub(super) fn connect_light<S: Sampler, L: LobeLanes, const AREA: bool>(
    t: &PathTracer<'_>,
    at: &SurfaceLanes,
    brdf: &[&SurfaceBrdf; 8],
    lanes: Option<&BrdfLanes<L>>,
    samplers: &mut [S; 8],
) -> Option<LinkLanes> {
    let (light, u) = pick_lights(t, samplers)?;
    let (center, radius, radiance) = (light.center, light.radius, light.radiance);
    let pick_pdf = F8::splat(1.0 / t.scene.lights.len() as f32);
    let zero = F8::splat(0.0);
    let (valid, point, value) = if AREA {
        // SampleLight, PdfLight, GeometryFactor.
        let (point, normal) = sample_sphere_area(center, radius, u);
        let pdf_light = light.pdf_area * pick_pdf;
        let prob = pdf_light / geometry_factor_lanes(at.p, at.ns, point, normal);
        let wi = (point - at.p).normalize();
        let facing = normal.dot(-wi).gt(zero) & at.ns.dot(wi).gt(zero);
        let valid = prob.is_finite() & prob.gt(zero) & facing;
        if !valid.any() {
            return Some(no_links(wi));
        }
        let f = match lanes {
            Some(b) => b.eval_pdf(at.ns, at.wo, wi).0,
            // BRDFs the lanes do not take (glossy lobes of two kinds, which `--microfacet`
            // rules out) lane by lane: `EvalScattering` alone, as the scalar loop.
            None => V3::from_fn(|i| brdf[i].eval(at.ns.lane(i), at.wo.lane(i), wi.lane(i))),
        };
        (valid, point, f * radiance / prob * F8::splat(0.5))
    } else {
        let cone = sample_cone(center, radius, at.p, u);
        let wi = cone.wi;
        let pdf_light = cone.pdf * pick_pdf;
        let cos = at.ns.dot(wi);
        let valid = cone.valid & !cos.le(zero) & pdf_light.is_finite() & !pdf_light.le(zero);
        if !valid.any() {
            return Some(no_links(wi));
        }
        let (f, pdf_brdf) = eval_pdf(brdf, lanes, at, wi);
        let f = f * cos;
        let value = f * power_heuristic(pdf_light, pdf_brdf) * radiance / pdf_light;
        (valid, cone.point, value)
    };
    Some(links(at, &light, valid, point, value))
}

/// Russian roulette, then `SampleBRDF` of eight surfaces whose BRDFs are `brdf`
/// ([`PathTracer::scatter`] in lanes), for paths at `bounce` of weights `w`.
#[inline(always)]
pub(super) fn scatter<S: Sampler, L: LobeLanes>(
    t: &PathTracer<'_>,
    at: &SurfaceLanes,
    brdf: &BrdfLanes<L>,
    bounce: &[u32],
    w: V3<F8>,
    samplers: &mut [S; 8],
) -> ScatterLanes {
    let survive = F8::from_fn(|i| t.roulette.survival(bounce[i], t.rr_depth, w.lane(i)));
    let roulette = S::next_1d_x8(samplers).ge(survive);
    let n = at.ns;
    let in_dir = brdf.sample(n, at.wo, samplers); // SampleBRDF
    let cos = n.dot(in_dir);
    let zero = F8::splat(0.0);
    let below = !roulette & cos.le(zero);
    let (f, pdf_brdf) = brdf.eval_pdf(n, at.wo, in_dir); // EvalScattering, pdfBrdf
    let f = f * cos;
    let absorbed = roulette | (!below & pdf_brdf.le(zero));
    ScatterLanes {
        absorbed,
        below,
        origin: at.spawn_origin(in_dir),
        dir: in_dir,
        weight: f / (pdf_brdf * survive),
        pdf_brdf,
    }
}
