//! Tolerances and the verdict on one ray: agree, ambiguous (and why) or fail.

use pathlight::accel::testscene::RayKind;
use pathlight::math::Ray;
use pathlight::scene::{Hit, Scene, Shape};

/// Relative tolerance on `t`.
pub const T_REL: f32 = 1e-4;
/// Absolute tolerance on the hit distance, in world units (see the crate doc).
pub const T_ABS: f32 = 1e-5;
/// A hit this close to an edge (barycentric; relative on a cylinder rim) may tie.
pub const EDGE_EPS: f32 = 1e-4;
/// |cos(ray, normal)| below this is a grazing hit.
pub const GRAZE_COS: f32 = 1e-3;
/// Barycentric tolerance on the same triangle (different arithmetic, same point).
pub const UV_TOL: f32 = 1e-3;

/// Ambiguous rays allowed among the kinds that are not aimed at edges or tangents
/// (Outside, Inside, Offset, BeyondFirst). A uniformly random ray lands within float
/// precision (~1e-6 barycentric) of an edge with probability ~1e-5 per hit, so even with
/// different triangle arithmetic (Embree) this is a generous bound; a traversal bug
/// shows up as a `Fail` or as far more than this.
pub const MAX_AMBIGUOUS_RANDOM: f64 = 1e-3;
/// Tangent and in-plane rays (SphereTangent, CylinderGrazing, InPlane). Spheres and
/// cylinders use the same exact routines in every backend, so only a ray in a triangle's
/// plane (determinant ~0: any answer is rounding noise) may differ; those are a small
/// part of the in-plane rays, most of which go on to hit some other surface.
pub const MAX_AMBIGUOUS_GRAZING: f64 = 1e-2;
/// Rays aimed exactly at an edge point or a vertex: in exact arithmetic two (or up to
/// six) triangles are hit at the same t, so the choice is a tie that traversal order
/// breaks; every one of them may legitimately differ. The bound only catches a backend
/// that answers such rays by something other than a neighbouring triangle at the same t.
pub const MAX_AMBIGUOUS_EDGE_AIMED: f64 = 0.5;
/// Ambiguous occlusion answers (only counted on rays whose closest hit was ambiguous).
pub const MAX_AMBIGUOUS_OCCLUSION: f64 = 1e-2;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Why {
    Edge,
    Grazing,
}

#[derive(Debug)]
pub enum Verdict {
    Agree,
    Ambiguous(Why),
    Fail(String),
}

/// Is a hit on or next to an edge / vertex / cylinder rim?
pub fn near_edge(scene: &Scene, ray: &Ray, hit: &Hit) -> bool {
    match &scene.shapes[hit.geom as usize] {
        Shape::Mesh(_) => hit.u.min(hit.v).min(1.0 - hit.u - hit.v) < EDGE_EPS,
        Shape::Sphere(_) => false,
        Shape::Cylinder(c) => {
            let len = c.axis.length();
            let a = c.axis / len;
            let d = ray.at(hit.t) - c.base;
            let h = d.dot(a);
            let radial = (d - h * a).length();
            let eps = EDGE_EPS * len.max(c.radius);
            h.abs().min((h - len).abs()) < eps && (radial - c.radius).abs() < eps
        }
    }
}

/// Is the ray (nearly) tangent to the surface at the hit?
pub fn grazing(scene: &Scene, ray: &Ray, hit: &Hit) -> bool {
    let sp = scene.surface(ray, hit);
    sp.ng.dot(ray.dir.normalize()).abs() < GRAZE_COS
}

pub fn ambiguity(scene: &Scene, ray: &Ray, hit: &Hit) -> Option<Why> {
    if near_edge(scene, ray, hit) {
        Some(Why::Edge)
    } else if grazing(scene, ray, hit) {
        Some(Why::Grazing)
    } else {
        None
    }
}

pub fn t_close(ray: &Ray, a: f32, b: f32) -> bool {
    (a - b).abs() <= T_REL * a.abs().max(b.abs()) + T_ABS / ray.dir.length()
}

/// Compares a backend's answer `x` with the reference `b`.
pub fn compare(scene: &Scene, ray: &Ray, b: Option<Hit>, x: Option<Hit>) -> Verdict {
    match (b, x) {
        (None, None) => Verdict::Agree,
        (Some(h), None) | (None, Some(h)) => match ambiguity(scene, ray, &h) {
            Some(why) => Verdict::Ambiguous(why),
            None => Verdict::Fail(format!("hit/miss: reference {b:?}, backend {x:?}")),
        },
        (Some(hb), Some(hx)) => {
            let same = (hb.geom, hb.prim) == (hx.geom, hx.prim);
            if t_close(ray, hb.t, hx.t) && same {
                let is_tri = matches!(scene.shapes[hb.geom as usize], Shape::Mesh(_));
                let uv_ok = (hb.u - hx.u).abs() <= UV_TOL && (hb.v - hx.v).abs() <= UV_TOL;
                if !is_tri || uv_ok {
                    return Verdict::Agree;
                }
                return match ambiguity(scene, ray, &hb) {
                    Some(Why::Grazing) => Verdict::Ambiguous(Why::Grazing),
                    _ => Verdict::Fail(format!("barycentrics: reference {hb:?}, backend {hx:?}")),
                };
            }
            // Different primitive at the same t (a shared edge), or different t (one saw
            // a crack or a tangent the other did not): ambiguous only near an edge or
            // grazing, on either side.
            let near = if hb.t <= hx.t { hb } else { hx };
            let why = ambiguity(scene, ray, &near)
                .or_else(|| ambiguity(scene, ray, &hb))
                .or_else(|| ambiguity(scene, ray, &hx));
            match why {
                Some(why) => Verdict::Ambiguous(why),
                None => Verdict::Fail(format!("different hits: reference {hb:?}, backend {hx:?}")),
            }
        }
    }
}

#[derive(Default, Clone, Copy)]
pub struct Counts {
    pub rays: usize,
    pub agree: usize,
    pub edge: usize,
    pub grazing: usize,
    pub fail: usize,
}

impl Counts {
    pub fn ambiguous(&self) -> usize {
        self.edge + self.grazing
    }
    pub fn add(&mut self, o: &Counts) {
        self.rays += o.rays;
        self.agree += o.agree;
        self.edge += o.edge;
        self.grazing += o.grazing;
        self.fail += o.fail;
    }
}

/// The bound group of a ray kind: 0 random, 1 tangent / in-plane, 2 edge-aimed.
pub fn group(kind: RayKind) -> usize {
    match kind {
        RayKind::Outside | RayKind::Inside | RayKind::Offset | RayKind::BeyondFirst => 0,
        RayKind::SphereTangent | RayKind::CylinderGrazing | RayKind::InPlane => 1,
        RayKind::EdgeAimed => 2,
    }
}

pub fn with_tmax(ray: &Ray, tmax: f32) -> Ray {
    Ray { tmax, ..*ray }
}
