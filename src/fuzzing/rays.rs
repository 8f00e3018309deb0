//! Backend agreement on a few rays through a parsed scene.
//!
//! Rays: a 4×4 grid of camera rays and one ray from the eye towards the centre of each of
//! the first 16 shapes. For each ray the Embree and obvhs answers must agree on hit or
//! miss, unless the hit that one of them reports is a tie that rounding decides: within
//! [`EDGE_EPS`] (barycentric) of a triangle edge, on a cylinder rim, or grazing
//! (|cos| < [`GRAZE_COS`]). Scenes with coordinates beyond [`MAX_COORD`], or with
//! primitives so small or so far that single precision cannot resolve them, only have to
//! build and answer without crashing.

use crate::accel::{Accel, Hit};
use crate::math::{Ray, Vec3};
use crate::scene::{Scene, Shape};

/// Barycentric distance to an edge within which either answer is right.
const EDGE_EPS: f32 = 1e-3;
/// Hits closer to the ray's origin than this fraction of the scene's size are ties: the
/// triangle test's conservative t-error bound is ~1e-6 of a triangle's extent.
const ORIGIN_EPS: f32 = 1e-5;
/// |cos(ray, normal)| below which a hit is grazing.
const GRAZE_COS: f32 = 1e-2;
/// Largest coordinate magnitude for which answers are compared.
const MAX_COORD: f32 = 1e4;
/// Smallest extent (relative to the scene's size) of a primitive whose answers are
/// compared: below it, the two backends' different triangle arithmetic may disagree.
const MIN_REL_EXTENT: f32 = 1e-3;

/// Compares the two built backends on a few rays (see the module doc); `compare` is
/// [`comparable`]`(scene)`: without it the answers only have to be well formed.
pub fn check_backends(scene: &Scene, embree: &dyn Accel, obvhs: &dyn Accel, compare: bool) {
    for ray in test_rays(scene) {
        let he = embree.intersect(&ray);
        let ho = obvhs.intersect(&ray);
        for h in he.iter().chain(ho.iter()) {
            check_hit(scene, &ray, h);
        }
        // Occlusion must be answerable too (its result is compared with the hit).
        let oe = embree.occluded(&ray);
        let oo = obvhs.occluded(&ray);
        if !compare {
            continue;
        }
        let tie = |h: &Option<Hit>| h.as_ref().is_some_and(|h| ambiguous(scene, &ray, h));
        if he.is_some() != ho.is_some() && !tie(&he) && !tie(&ho) {
            panic!("hit/miss: embree {he:?}, obvhs {ho:?} for {ray:?}");
        }
        if oe != he.is_some() && !tie(&he) {
            panic!("embree: occluded {oe} but intersect {he:?} for {ray:?}");
        }
        if oo != ho.is_some() && !tie(&ho) {
            panic!("obvhs: occluded {oo} but intersect {ho:?} for {ray:?}");
        }
    }
}

/// A reported hit is inside the ray's interval on an existing primitive, and shading it
/// gives finite data.
fn check_hit(scene: &Scene, ray: &Ray, h: &Hit) {
    assert!(
        h.t >= ray.tmin && h.t < ray.tmax,
        "t {} outside the ray: {h:?}",
        h.t
    );
    let prims = match scene.shapes.get(h.geom as usize) {
        Some(Shape::Mesh(m)) => m.triangles.len() as u32,
        Some(Shape::Sphere(_)) => 1,
        Some(Shape::Cylinder(_)) => 3,
        None => panic!("hit on a geometry that does not exist: {h:?}"),
    };
    assert!(
        h.prim < prims,
        "hit on a primitive that does not exist: {h:?}"
    );
    let sp = scene.surface(ray, h);
    assert!(
        sp.p.is_finite() && sp.ng.is_finite() && sp.ns.is_finite(),
        "shading point not finite: {sp:?} for {h:?}"
    );
}

/// Is the scene one whose answers single precision determines?
pub fn comparable(scene: &Scene) -> bool {
    let (lo, hi) = scene.bounds();
    let eye = scene.camera.eye;
    let far = lo.abs().max(hi.abs()).max(eye.abs()).max_element();
    if far.is_nan() || far > MAX_COORD {
        return false;
    }
    let size = (hi - lo).max(Vec3::splat(far)).max_element().max(1.0);
    scene.shapes.iter().all(|s| {
        let (a, b) = s.bounds();
        match s {
            Shape::Mesh(m) => (0..m.triangles.len()).all(|t| {
                let [p, q, r] = m.triangles[t].map(|k| m.positions[k as usize]);
                // Twice the area over the longest edge: the triangle's smallest height.
                let longest = (q - p).length().max((r - q).length()).max((p - r).length());
                (q - p).cross(r - p).length() / longest >= MIN_REL_EXTENT * size
            }),
            _ => (b - a).min_element() >= MIN_REL_EXTENT * size,
        }
    })
}

/// Is the hit a tie that rounding may decide either way?
fn ambiguous(scene: &Scene, ray: &Ray, hit: &Hit) -> bool {
    let edge = match &scene.shapes[hit.geom as usize] {
        Shape::Mesh(_) => hit.u.min(hit.v).min(1.0 - hit.u - hit.v) < EDGE_EPS,
        Shape::Sphere(_) => false,
        Shape::Cylinder(c) => c.near_rim(ray.at(hit.t), EDGE_EPS),
    };
    // A ray that starts on a surface may or may not report it at t ≈ 0: Embree accepts
    // it, the shared triangle test rejects hits within its rounding bound of the origin.
    let (lo, hi) = scene.bounds();
    let size = (hi - lo).max_element().max(1.0);
    let at_origin = hit.t * ray.dir.length() <= ORIGIN_EPS * size;
    let sp = scene.surface(ray, hit);
    edge || at_origin || sp.ng.dot(ray.dir.normalize()).abs() < GRAZE_COS
}

fn test_rays(scene: &Scene) -> Vec<Ray> {
    let cam = &scene.camera;
    let mut rays = Vec::new();
    for j in 0..4u32 {
        for i in 0..4u32 {
            let x = (i * scene.width) / 4;
            let y = (j * scene.height) / 4;
            rays.push(cam.ray(scene.width, scene.height, x, y, 0.37, 0.61));
        }
    }
    for s in scene.shapes.iter().take(16) {
        let (a, b) = s.bounds();
        let dir = 0.5 * (a + b) - cam.eye;
        if dir.is_finite() && dir.length_squared() > 0.0 {
            rays.push(Ray::new(cam.eye, dir.normalize()));
        }
    }
    rays
}
