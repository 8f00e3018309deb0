//! The test ray set: random rays plus rays aimed at tangents, planes, edges and
//! secondary rays leaving surfaces.

use super::SplitMix64;
use crate::accel::Accel;
use crate::math::{Ray, Vec3, offset_ray_origin};
use crate::scene::{Cylinder, Scene, Shape, Sphere};

/// What a test ray was made to probe.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RayKind {
    /// From a sphere around the scene towards a random point in it.
    Outside,
    /// From a random point in the scene bounds (often inside a closed shape).
    Inside,
    /// Tangent to a sphere.
    SphereTangent,
    /// Tangent to a cylinder's side, along it, or aimed at a rim.
    CylinderGrazing,
    /// In the plane of a mesh triangle.
    InPlane,
    /// Aimed exactly at a point on a triangle edge or a vertex.
    EdgeAimed,
    /// Leaving a surface hit by an `Outside`/`Inside` ray, origin offset as integrators do.
    Offset,
    /// An `Outside`/`Inside` ray with `tmin` just past its first hit.
    BeyondFirst,
}

impl RayKind {
    /// Every kind, in generation order.
    pub const ALL: [RayKind; 8] = [
        RayKind::Outside,
        RayKind::Inside,
        RayKind::SphereTangent,
        RayKind::CylinderGrazing,
        RayKind::InPlane,
        RayKind::EdgeAimed,
        RayKind::Offset,
        RayKind::BeyondFirst,
    ];
}

/// A ray and what it was made to probe.
#[derive(Clone, Copy, Debug)]
pub struct TestRay {
    pub kind: RayKind,
    pub ray: Ray,
}

/// About `n` deterministic test rays over `scene`; `reference` supplies the first hits
/// that `Offset` and `BeyondFirst` rays start from.
pub fn rays(scene: &Scene, reference: &dyn Accel, n: usize, seed: u64) -> Vec<TestRay> {
    let mut rng = SplitMix64::new(seed);
    let (lo, hi) = scene.bounds();
    let center = 0.5 * (lo + hi);
    let reach = (hi - lo).length();
    let count = |f: f64| (n as f64 * f).round() as usize;
    let mut out = Vec::with_capacity(n + 16);
    let push = |out: &mut Vec<TestRay>, kind, ray| out.push(TestRay { kind, ray });
    // Random direction lengths: t must be reported in units of `dir`.
    let scale = |rng: &mut SplitMix64| rng.range(0.25, 4.0);

    for _ in 0..count(0.22) {
        let o = center + reach * rng.unit_vector();
        let d = (rng.in_box(lo, hi) - o).normalize() * scale(&mut rng);
        push(&mut out, RayKind::Outside, Ray::new(o, d));
    }
    for _ in 0..count(0.18) {
        let o = rng.in_box(lo, hi);
        let d = rng.unit_vector() * scale(&mut rng);
        push(&mut out, RayKind::Inside, Ray::new(o, d));
    }
    let primaries = out.len();

    let spheres: Vec<Sphere> = shapes_of(scene, |s| match s {
        Shape::Sphere(s) => Some(*s),
        _ => None,
    });
    let cylinders: Vec<Cylinder> = shapes_of(scene, |s| match s {
        Shape::Cylinder(c) => Some(*c),
        _ => None,
    });
    let triangles: Vec<[Vec3; 3]> = scene
        .shapes
        .iter()
        .filter_map(|s| match s {
            Shape::Mesh(m) => Some(m),
            _ => None,
        })
        .flat_map(|m| {
            m.triangles
                .iter()
                .map(|t| t.map(|k| m.positions[k as usize]))
        })
        .collect();

    if !spheres.is_empty() {
        for _ in 0..count(0.08) {
            let s = spheres[rng.below(spheres.len())];
            let nrm = rng.unit_vector();
            let p = s.center + s.radius * nrm;
            let t = nrm.cross(rng.unit_vector()).normalize();
            let o = p - rng.range(1.0, 4.0) * s.radius * t;
            push(
                &mut out,
                RayKind::SphereTangent,
                Ray::new(o, t * scale(&mut rng)),
            );
        }
    }
    if !cylinders.is_empty() {
        for _ in 0..count(0.08) {
            let c = cylinders[rng.below(cylinders.len())];
            let len = c.axis.length();
            let a = c.axis / len;
            let f = crate::math::Frame::from_z(a);
            let phi = rng.range(0.0, std::f32::consts::TAU);
            let rho = phi.cos() * f.x + phi.sin() * f.y;
            let (p, d) = match rng.below(3) {
                0 => {
                    // Tangent to the side, with some slope along the axis.
                    let p = c.base + rng.range(0.0, len) * a + c.radius * rho;
                    (p, (a.cross(rho) + rng.range(-1.0, 1.0) * a).normalize())
                }
                1 => {
                    // Along the side surface, parallel to the axis.
                    let p = c.base + rng.range(0.0, len) * a + c.radius * rho;
                    (p, if rng.f32() < 0.5 { a } else { -a })
                }
                _ => {
                    // At a rim point, from anywhere.
                    let end = if rng.f32() < 0.5 {
                        c.base
                    } else {
                        c.base + c.axis
                    };
                    (end + c.radius * rho, rng.unit_vector())
                }
            };
            let o = p - rng.range(0.5, 3.0) * len.max(c.radius) * d;
            push(
                &mut out,
                RayKind::CylinderGrazing,
                Ray::new(o, d * scale(&mut rng)),
            );
        }
    }
    if !triangles.is_empty() {
        for _ in 0..count(0.08) {
            let [a, b, c] = triangles[rng.below(triangles.len())];
            let (u, v) = (rng.f32(), rng.f32());
            let (u, v) = if u + v > 1.0 {
                (1.0 - u, 1.0 - v)
            } else {
                (u, v)
            };
            let p = a + u * (b - a) + v * (c - a);
            let d = (rng.range(-1.0, 1.0) * (b - a) + rng.range(-1.0, 1.0) * (c - a))
                .normalize_or(b - a);
            let o = p - rng.range(0.5, 3.0) * d;
            push(&mut out, RayKind::InPlane, Ray::new(o, d * scale(&mut rng)));
        }
        for _ in 0..count(0.06) {
            let tri = triangles[rng.below(triangles.len())];
            let i = rng.below(3);
            let (p, q) = (tri[i], tri[(i + 1) % 3]);
            // A vertex one time in five, otherwise a point on the edge.
            let w = if rng.below(5) == 0 { 0.0 } else { rng.f32() };
            let target = p + w * (q - p);
            let o = target + rng.range(0.5, 4.0) * rng.unit_vector();
            push(
                &mut out,
                RayKind::EdgeAimed,
                Ray::new(o, (target - o) * rng.range(0.5, 2.0)),
            );
        }
    }

    // Secondary rays from the reference's first hits.
    let firsts: Vec<(Ray, crate::scene::Hit)> = out[..primaries]
        .iter()
        .filter_map(|r| reference.intersect(&r.ray).map(|h| (r.ray, h)))
        .collect();
    if !firsts.is_empty() {
        for k in 0..count(0.22) {
            let (ray, hit) = firsts[k % firsts.len()];
            let sp = scene.surface(&ray, &hit);
            let d = rng.unit_vector();
            let n = if d.dot(sp.ng) >= 0.0 { sp.ng } else { -sp.ng };
            let o = offset_ray_origin(sp.p, n);
            push(&mut out, RayKind::Offset, Ray::new(o, d * scale(&mut rng)));
        }
        for k in 0..count(0.08) {
            let (ray, hit) = firsts[(k * 7 + 3) % firsts.len()];
            let tmin = hit.t * 1.001 + 1e-4 / ray.dir.length();
            push(
                &mut out,
                RayKind::BeyondFirst,
                Ray::segment(ray.origin, ray.dir, tmin, f32::INFINITY),
            );
        }
    }
    out
}

fn shapes_of<T>(scene: &Scene, f: impl Fn(&Shape) -> Option<T>) -> Vec<T> {
    scene.shapes.iter().filter_map(f).collect()
}
