//! Invariants every parsed scene satisfies.

use crate::scene::{MAX_SCREEN_PIXELS, MAX_SCREEN_SIDE, Scene, Shape};

/// Panics unless `scene` is well formed: image size in range, material and vertex
/// indices in range, every primitive's bounds finite and ordered, lights that are the
/// emissive spheres, a finite camera.
pub fn check_scene(scene: &Scene) {
    let (w, h) = (scene.width as u64, scene.height as u64);
    assert!(
        (1..=MAX_SCREEN_SIDE).contains(&w)
            && (1..=MAX_SCREEN_SIDE).contains(&h)
            && w * h <= MAX_SCREEN_PIXELS,
        "image size {w}x{h}"
    );
    let cam = &scene.camera;
    assert!(cam.eye.is_finite(), "camera eye {:?}", cam.eye);
    assert!(cam.ry.is_finite() && cam.ry > 0.0, "camera ry {}", cam.ry);
    assert!(
        cam.orientation.is_finite() && (cam.orientation.length() - 1.0).abs() < 1e-4,
        "camera orientation {:?}",
        cam.orientation
    );
    for (i, shape) in scene.shapes.iter().enumerate() {
        assert!(
            (shape.material() as usize) < scene.materials.len(),
            "shape {i}: material {} of {}",
            shape.material(),
            scene.materials.len()
        );
        let (lo, hi) = shape.bounds();
        assert!(
            lo.is_finite() && hi.is_finite() && lo.cmple(hi).all(),
            "shape {i}: bounds {lo:?}..{hi:?} of {shape:?}"
        );
        match shape {
            Shape::Mesh(m) => {
                let n = m.positions.len();
                assert!(!m.triangles.is_empty(), "shape {i}: mesh without triangles");
                assert!(
                    m.normals.is_empty() || m.normals.len() == n,
                    "shape {i}: normals"
                );
                assert!(m.normals.iter().all(|v| v.is_finite()), "shape {i}: normal");
                for (t, tri) in m.triangles.iter().enumerate() {
                    assert!(tri.iter().all(|&k| (k as usize) < n), "shape {i}: tri {t}");
                    let [a, b, c] = tri.map(|k| m.positions[k as usize]);
                    let ng = (b - a).cross(c - a);
                    assert!(
                        ng.is_finite() && ng.length_squared() > 0.0,
                        "shape {i}: triangle {t} normal {ng:?}"
                    );
                }
            }
            Shape::Sphere(s) => {
                assert!(s.radius > 0.0, "shape {i}: radius {}", s.radius);
            }
            Shape::Cylinder(c) => {
                assert!(c.radius > 0.0, "shape {i}: radius {}", c.radius);
                let l2 = c.axis.length_squared();
                assert!(l2 > 0.0 && l2.is_finite(), "shape {i}: axis {:?}", c.axis);
            }
        }
        let emits = scene.materials[shape.material() as usize].is_light();
        let listed = scene.lights.iter().any(|l| l.shape as usize == i);
        assert_eq!(emits, listed, "shape {i}: emits {emits}, listed {listed}");
    }
    for l in &scene.lights {
        match scene.shapes.get(l.shape as usize) {
            Some(Shape::Sphere(s)) => {
                assert!(s.center == l.center && s.radius == l.radius, "light {l:?}");
            }
            other => panic!("light {l:?} is not a sphere: {other:?}"),
        }
        assert!(l.radiance.is_finite() && l.radiance.min_element() >= 0.0);
    }
}
