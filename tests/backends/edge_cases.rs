//! Edge cases: empty scenes, degenerate triangles, invalid rays, `[tmin, tmax)`, and a
//! backend shared across threads.

use pathlight::accel::testscene::{self, SplitMix64, TestRay};
use pathlight::accel::{Accel, BackendKind, build};
use pathlight::math::{Ray, Vec3};
use pathlight::scene::{Hit, Mesh, Shape};
use rayon::prelude::*;
use std::sync::Arc;

/// Random rays from around and inside a box.
fn random_rays(n: usize, seed: u64, lo: Vec3, hi: Vec3) -> Vec<Ray> {
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| Ray::new(rng.in_box(lo, hi), rng.unit_vector() * rng.range(0.5, 2.0)))
        .collect()
}

fn assert_never_hit(kind: BackendKind, accel: &dyn Accel, rays: &[Ray], what: &str) {
    for r in rays {
        assert_eq!(accel.intersect(r), None, "{kind} {what}: {r:?}");
        assert!(!accel.occluded(r), "{kind} {what}: occluded {r:?}");
    }
}

#[test]
fn empty_scenes_miss_everything() {
    let rays = random_rays(2000, 7, Vec3::splat(-5.0), Vec3::splat(5.0));
    for scene in [
        testscene::scene_with(Vec::new()),
        testscene::scene_with(vec![Shape::Mesh(Mesh::default())]),
    ] {
        for kind in BackendKind::ALL {
            let accel = build(kind, &scene).unwrap_or_else(|e| panic!("{kind}: {e}"));
            assert_never_hit(kind, accel.as_ref(), &rays, "empty scene");
        }
    }
}

#[test]
fn degenerate_triangles_never_hit() {
    let (a, b, c, d) = (
        Vec3::ZERO,
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    );
    let mesh = Mesh {
        positions: vec![a, b, c, d],
        normals: Vec::new(),
        // Collinear, two repeated vertices, and all three equal.
        triangles: vec![[0, 1, 2], [0, 0, 3], [3, 0, 3], [1, 1, 1]],
        material: 0,
    };
    let scene = testscene::scene_with(vec![Shape::Mesh(mesh)]);
    let mut rng = SplitMix64::new(11);
    let rays: Vec<Ray> = (0..4000)
        .map(|i| {
            // Aim at a point of one of the segments, from anywhere.
            let target = if i % 2 == 0 {
                rng.f32() * c
            } else {
                rng.f32() * d
            };
            let o = target + rng.range(0.5, 3.0) * rng.unit_vector();
            Ray::new(o, target - o)
        })
        .collect();
    for kind in BackendKind::ALL {
        let accel = build(kind, &scene).unwrap_or_else(|e| panic!("{kind}: {e}"));
        assert_never_hit(kind, accel.as_ref(), &rays, "degenerate triangle");
    }
}

#[test]
fn invalid_rays_miss_and_are_not_occluded() {
    let scene = testscene::scene();
    let o = Vec3::new(0.0, 10.0, 0.0);
    let d = -Vec3::Y;
    let nan = f32::NAN;
    let rays = [
        Ray::new(o, Vec3::ZERO),
        Ray::new(o, Vec3::new(nan, -1.0, 0.0)),
        Ray::new(o, Vec3::splat(nan)),
        Ray::new(o, Vec3::new(0.0, f32::NEG_INFINITY, 0.0)),
        Ray::new(Vec3::new(nan, 10.0, 0.0), d),
        Ray::new(Vec3::new(0.0, 10.0, f32::INFINITY), d),
        Ray::segment(o, d, 5.0, 2.0),
        Ray::segment(o, d, 5.0, 5.0),
        Ray::segment(o, d, nan, f32::INFINITY),
        Ray::segment(o, d, 0.0, nan),
        // tmin must not be negative (Debian's Embree 3 asserts on it).
        Ray::segment(o, d, -1.0, f32::INFINITY),
        Ray::segment(o, d, -0.5, 20.0),
        Ray::segment(o, d, f32::NEG_INFINITY, 20.0),
        Ray::segment(o, d, -f32::MIN_POSITIVE, 20.0),
    ];
    for kind in BackendKind::ALL {
        let accel = build(kind, &scene).unwrap_or_else(|e| panic!("{kind}: {e}"));
        // The valid version of the ray does hit something, at the boundary tmin = 0 too.
        assert!(accel.intersect(&Ray::new(o, d)).is_some(), "{kind}");
        assert!(
            accel.intersect(&Ray::segment(o, d, 0.0, 20.0)).is_some(),
            "{kind}"
        );
        assert!(
            accel.intersect(&Ray::segment(o, d, -0.0, 20.0)).is_some(),
            "{kind}"
        );
        assert!(accel.occluded(&Ray::segment(o, d, 0.0, 20.0)), "{kind}");
        assert_never_hit(kind, accel.as_ref(), &rays, "invalid ray");
    }
}

#[test]
fn tmin_and_tmax_are_honoured() {
    // A unit sphere at z = 5 in front of a wall at z = 10.
    let scene = testscene::scene_with(vec![
        Shape::Sphere(pathlight::scene::Sphere {
            center: Vec3::new(0.0, 0.0, 5.0),
            radius: 1.0,
            material: 0,
        }),
        Shape::Mesh(testscene::quad(
            Vec3::new(-1.3, -1.1, 10.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 2.5, 0.0),
        )),
    ]);
    for kind in BackendKind::ALL {
        let accel = build(kind, &scene).unwrap_or_else(|e| panic!("{kind}: {e}"));
        for len in [1.0f32, 2.0, 0.25] {
            let seg = |tmin: f32, tmax: f32| Ray::segment(Vec3::ZERO, len * Vec3::Z, tmin, tmax);
            let hit = |tmin: f32, tmax: f32| accel.intersect(&seg(tmin, tmax));
            let occ = |tmin: f32, tmax: f32| accel.occluded(&seg(tmin, tmax));
            let inf = f32::INFINITY;
            let check = |h: Option<Hit>, geom: u32, t: f32| {
                let h = h.unwrap_or_else(|| panic!("{kind} len {len}: expected a hit at {t}"));
                assert_eq!(h.geom, geom, "{kind} len {len}: {h:?}");
                assert!(
                    (h.t - t / len).abs() < 1e-5,
                    "{kind} len {len}: {h:?}, want {t}"
                );
            };
            check(hit(0.0, inf), 0, 4.0);
            check(hit(4.5 / len, inf), 0, 6.0); // exit point from inside
            check(hit(6.5 / len, inf), 1, 10.0);
            check(hit(0.0, 4.01 / len), 0, 4.0);
            assert!(
                occ(0.0, 4.01 / len) && occ(6.5 / len, inf),
                "{kind} len {len}"
            );
            for (tmin, tmax) in [
                (0.0, 3.9),
                (0.0, 4.0),
                (4.5, 5.9),
                (10.01, inf),
                (12.0, 20.0),
            ] {
                let (tmin, tmax) = (tmin / len, tmax / len);
                assert_eq!(hit(tmin, tmax), None, "{kind} len {len}: [{tmin}, {tmax})");
                assert!(
                    !occ(tmin, tmax),
                    "{kind} len {len}: occluded [{tmin}, {tmax})"
                );
            }
        }
    }
}

#[test]
fn a_backend_can_be_shared_across_threads() {
    let scene = testscene::scene();
    let brute = build(BackendKind::Brute, &scene).expect("brute builds");
    let rays: Vec<TestRay> = testscene::rays(&scene, brute.as_ref(), 20_000, 99);
    for kind in BackendKind::ALL {
        let accel: Arc<dyn Accel> = Arc::from(build(kind, &scene).expect("builds"));
        let serial: Vec<(Option<Hit>, bool)> = rays
            .iter()
            .map(|r| (accel.intersect(&r.ray), accel.occluded(&r.ray)))
            .collect();
        let parallel: Vec<(Option<Hit>, bool)> = rays
            .par_chunks(512)
            .flat_map_iter(|chunk| {
                let accel = Arc::clone(&accel);
                chunk
                    .iter()
                    .map(move |r| (accel.intersect(&r.ray), accel.occluded(&r.ray)))
                    .collect::<Vec<_>>()
            })
            .collect();
        assert_eq!(serial, parallel, "{kind}");
        assert_eq!(Arc::strong_count(&accel), 1, "{kind}");
        drop(accel);
    }
}

#[test]
fn shadow_rays_skip_only_the_light_they_run_to() {
    // Shapes: a floor square at z = 1, light 1 above it, light 2 beside light 1, a
    // plain sphere (not a light) past light 2.
    let square = Shape::Mesh(Mesh {
        positions: vec![
            Vec3::new(-1.0, -1.0, 1.0),
            Vec3::new(1.0, -1.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(-1.0, 1.0, 1.0),
        ],
        normals: Vec::new(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material: 0,
    });
    let sphere = |x: f32, material: u32| {
        Shape::Sphere(pathlight::scene::Sphere {
            center: Vec3::new(x, 0.0, 5.0),
            radius: 1.0,
            material,
        })
    };
    let scene = testscene::scene_with(vec![square, sphere(0.0, 1), sphere(3.0, 1), sphere(6.0, 0)]);
    assert_eq!(scene.lights.len(), 2);
    // Straight up through the floor and light 1: the floor blocks whatever is skipped.
    let up = Ray::segment(Vec3::new(0.5, 0.0, 0.0), Vec3::Z, 0.0, 10.0);
    // Above the floor, along x through light 1, light 2 and the plain sphere.
    let along = |tmax: f32| Ray::segment(Vec3::new(-3.0, 0.0, 5.0), Vec3::X, 0.0, tmax);
    for kind in BackendKind::ALL {
        let accel = build(kind, &scene).unwrap_or_else(|e| panic!("{kind}: {e}"));
        for except in 0..4 {
            assert!(
                accel.occluded_except(&up, except),
                "{kind}: floor, skip {except}"
            );
        }
        // Through light 1 only (it ends before light 2, whose near side is at x = 2).
        let r = along(4.5);
        assert!(accel.occluded(&r), "{kind}");
        assert!(
            accel.occluded_except(&r, 2),
            "{kind}: light 2 skipped, light 1 blocks"
        );
        // Every backend skips the light it is told to (Embree through a mask bit of the
        // light's own; its ray masks are on in the libraries CI tests).
        assert!(!accel.occluded_except(&r, 1), "{kind}: light 1 not skipped");
        // Past light 2 and into the plain sphere: skipping one light leaves the other.
        assert!(
            accel.occluded_except(&along(7.0), 1),
            "{kind}: light 2 must block"
        );
        assert!(
            accel.occluded_except(&along(7.0), 2),
            "{kind}: light 1 must block"
        );
        // A shape that is not a light is never skipped by Embree's masks; brute force
        // and obvhs skip any shape, which the contract allows. Only the plain sphere
        // lies on this segment.
        let beyond = Ray::segment(Vec3::new(4.5, 0.0, 5.0), Vec3::X, 0.0, 3.0);
        assert!(accel.occluded(&beyond), "{kind}");
        if kind == BackendKind::Embree {
            assert!(
                accel.occluded_except(&beyond, 3),
                "{kind}: plain sphere skipped"
            );
        }
    }
}
