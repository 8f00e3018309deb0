//! Tolerances and the verdict on one ray: agree, ambiguous (and why) or fail.

use glam::DVec3;
use pathlight::accel::testscene::RayKind;
use pathlight::math::Ray;
use pathlight::scene::{Hit, Scene, Shape};

/// Relative tolerance on `t`.
pub const T_REL: f32 = 1e-4;
/// Absolute tolerance on the hit distance, in world units (see the crate doc).
pub const T_ABS: f32 = 1e-5;
/// A triangle hit is ambiguous when the ray's line passes closer than this, relative to
/// the coordinate scale, to one of the triangle's edges (see [`TriGeom::clearance`]).
///
/// Why this number: every coordinate is an f32, rounded by 2⁻²⁴ ≈ 6e-8 of the scale;
/// the test rays are built with a handful of roundings (the aimed-at point, the origin,
/// the direction), and each triangle test adds its own (a few ULPs in the shear of the
/// watertight tests; Möller–Trumbore's barycentrics err by a few ULPs of `|o − a|` in
/// these terms). So where the two tests place the ray relative to an edge is uncertain
/// by ~1e-7–1e-6 of the scale; 1e-5 (~170 ULPs) covers that with margin. A real bug
/// lands far from any edge: a wrong id table names a triangle the ray does not come
/// near (clearance ~1e-2 of the scale), ignoring `tmax` reports hits that are clean.
pub const EDGE_REL: f64 = 1e-5;
/// |sin| of the angle between the ray and a triangle's plane (or |cos| to a sphere's or
/// cylinder's normal) below which a hit is reported as grazing rather than edge.
/// For triangles this only labels the hit: whether it is ambiguous is decided by
/// [`EDGE_REL`] alone. A ray at angle θ to the plane that crosses it at distance D from
/// an edge has clearance ≈ D·sin θ, so the edge rule already covers rays in the plane
/// (θ ≈ 1e-7, the rounding of their construction: clearance ≈ 0) and no separate
/// angle threshold is needed; a grazing ray that crosses well inside the triangle is
/// not ambiguous. For spheres and cylinders (the same exact routine in every backend)
/// it is the tangent rule: |cos| below 1e-3 is where the discriminant loses about half
/// of its digits.
pub const GRAZE_COS: f32 = 1e-3;
/// Relative distance to a cylinder rim (on both the side and the cap) that may tie.
pub const RIM_EPS: f32 = 1e-4;
/// Barycentric tolerance on the same triangle (different arithmetic, same point).
pub const UV_TOL: f32 = 1e-3;

/// Ambiguous rays allowed among the kinds that are not aimed at edges, planes or
/// tangents (Outside, Inside, Offset, BeyondFirst). A disagreement needs the ray within
/// the two tests' rounding (~1e-7 of the scale) of an edge of the hit triangle: for
/// triangles ~0.1 across that is a few in 1e5 of the hits, ~1 of these 70 000 rays
/// (measured: 0). The bound allows several times that (Embree's arithmetic may differ
/// with the CPU's vector width); a traversal bug shows up as a `Fail`.
pub const MAX_AMBIGUOUS_RANDOM: f64 = 1e-4;
/// Tangent rays (SphereTangent, CylinderGrazing). Spheres and cylinders use the same
/// exact routines in every backend, so only a tangent ray that happens to cross a
/// triangle next to an edge may differ: as rare as for random rays.
pub const MAX_AMBIGUOUS_TANGENT: f64 = 1e-3;
/// In-plane rays (InPlane). The group is constructed to be degenerate: every ray lies,
/// up to the rounding of its construction, in the plane of a triangle it crosses, so
/// whether that triangle is reported, where along the crossing, and which of the
/// neighbours whose edges it grazes wins, is rounding noise in any arithmetic (flat
/// meshes, the floor grid and the box faces, make the whole mesh coplanar with the
/// ray). A high fraction is honest here; every ambiguous ray is still justified one by
/// one by its clearance. The bound is a backstop against a backend that treats in-plane
/// rays systematically differently (e.g. loses the hits behind them): measured 0.1%
/// (obvhs) and ~12% (Embree 3 and 4) against the watertight reference.
pub const MAX_AMBIGUOUS_IN_PLANE: f64 = 0.3;
/// Rays aimed exactly at an edge point or a vertex: in exact arithmetic two (or up to
/// six) triangles are hit at the same t, so the choice is a tie that traversal order
/// and arithmetic break; every one of them may legitimately differ. The bound only
/// catches a backend that answers such rays by something other than a triangle next to
/// the aimed-at point.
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

/// Is the hit uncertain within rounding: a triangle hit whose ray passes next to one of
/// its edges (labelled grazing when the ray is also nearly in the plane), a tangent hit
/// on a sphere or cylinder, or a hit next to a cylinder's rim?
pub fn ambiguity(scene: &Scene, ray: &Ray, hit: &Hit) -> Option<Why> {
    match &scene.shapes[hit.geom as usize] {
        Shape::Mesh(_) => {
            let g = triangle_geometry(scene, ray, hit)?;
            (g.clearance < EDGE_REL).then_some(if g.sin_plane < GRAZE_COS {
                Why::Grazing
            } else {
                Why::Edge
            })
        }
        Shape::Sphere(_) => (cos_normal(scene, ray, hit) < GRAZE_COS).then_some(Why::Grazing),
        Shape::Cylinder(c) => {
            if c.near_rim(ray.at(hit.t), RIM_EPS) {
                Some(Why::Edge)
            } else if cos_normal(scene, ray, hit) < GRAZE_COS {
                Some(Why::Grazing)
            } else {
                None
            }
        }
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
            // Different primitives at the same t: a tie on a shared edge or vertex, so
            // both triangles must pass next to it (a wrong id names one that does not).
            if t_close(ray, hb.t, hx.t) {
                return match (ambiguity(scene, ray, &hb), ambiguity(scene, ray, &hx)) {
                    (Some(why), Some(_)) => Verdict::Ambiguous(why),
                    _ => Verdict::Fail(format!("tie: reference {hb:?}, backend {hx:?}")),
                };
            }
            // Different t: one answer skipped the nearer hit, which is only defensible
            // when that hit is itself uncertain.
            let near = if hb.t <= hx.t { hb } else { hx };
            match ambiguity(scene, ray, &near) {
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

/// The bound groups, with their bounds.
pub const GROUPS: [(&str, f64); 4] = [
    ("random", MAX_AMBIGUOUS_RANDOM),
    ("tangent", MAX_AMBIGUOUS_TANGENT),
    ("in-plane", MAX_AMBIGUOUS_IN_PLANE),
    ("edge-aimed", MAX_AMBIGUOUS_EDGE_AIMED),
];

/// The bound group of a ray kind (an index into [`GROUPS`]).
pub fn group(kind: RayKind) -> usize {
    match kind {
        RayKind::Outside | RayKind::Inside | RayKind::Offset | RayKind::BeyondFirst => 0,
        RayKind::SphereTangent | RayKind::CylinderGrazing => 1,
        RayKind::InPlane => 2,
        RayKind::EdgeAimed => 3,
    }
}

pub fn with_tmax(ray: &Ray, tmax: f32) -> Ray {
    Ray { tmax, ..*ray }
}

/// Where a triangle hit lies, in the terms the ambiguity rules use.
#[derive(Clone, Copy, Debug)]
pub struct TriGeom {
    /// The smallest distance between the ray's line and one of the triangle's edges
    /// (segments), divided by the largest coordinate magnitude of the triangle and the
    /// ray origin (the scale of their f32 rounding). It is the smallest displacement of
    /// the ray that changes whether it hits the triangle: 0 for a ray through an edge
    /// and for a ray in the triangle's plane that crosses it.
    pub clearance: f64,
    /// |sin| of the angle between the ray and the triangle's plane.
    pub sin_plane: f32,
}

/// The geometry of a triangle hit (`None` for spheres and cylinders).
pub fn triangle_geometry(scene: &Scene, ray: &Ray, hit: &Hit) -> Option<TriGeom> {
    let Shape::Mesh(m) = &scene.shapes[hit.geom as usize] else {
        return None;
    };
    let [a, b, c] = m.triangles[hit.prim as usize].map(|k| m.positions[k as usize]);
    let n = (b - a).cross(c - a).normalize();
    let scale = [a, b, c, ray.origin]
        .into_iter()
        .map(|p| p.abs().max_element())
        .fold(f32::MIN_POSITIVE, f32::max);
    let (o, d) = (ray.origin.as_dvec3(), ray.dir.as_dvec3());
    let clearance = [(a, b), (b, c), (c, a)]
        .into_iter()
        .map(|(p, q)| line_segment_distance(o, d, p.as_dvec3(), q.as_dvec3()))
        .fold(f64::INFINITY, f64::min);
    Some(TriGeom {
        clearance: clearance / scale as f64,
        sin_plane: n.dot(ray.dir.normalize()).abs(),
    })
}

/// Distance between the line `o + t·d` and the segment `[p, q]`.
fn line_segment_distance(o: DVec3, d: DVec3, p: DVec3, q: DVec3) -> f64 {
    let e = q - p;
    let w = p - o;
    let to_line = |x: DVec3| {
        let r = x - o;
        (r - (r.dot(d) / d.dot(d)) * d).length()
    };
    // The distance to the line is convex along the segment: its minimum is at the
    // clamped stationary point or at an end.
    let (a, b, c) = (d.dot(d), d.dot(e), e.dot(e));
    let den = a * c - b * b;
    let mut best = to_line(p).min(to_line(q));
    if den > 0.0 {
        let s = ((b * d.dot(w) - a * e.dot(w)) / den).clamp(0.0, 1.0);
        best = best.min(to_line(p + s * e));
    }
    best
}

/// |cos| between the ray and the geometric normal at a hit.
pub fn cos_normal(scene: &Scene, ray: &Ray, hit: &Hit) -> f32 {
    scene.surface(ray, hit).ng.dot(ray.dir.normalize()).abs()
}
