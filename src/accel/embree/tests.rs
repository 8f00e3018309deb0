use super::*;
use crate::accel::brute::BruteAccel;
use crate::accel::{Accel, COHERENT_BATCH};
use crate::math::{Ray, Vec3};
use crate::scene::{Cylinder, CylinderPart, Hit, Sphere};

fn build(shapes: &[Shape]) -> EmbreeAccel {
    match EmbreeAccel::with_config(shapes, &[], None, BUILD_QUALITY) {
        Ok(a) => a,
        Err(e) => panic!("build failed: {e}"),
    }
}

fn sphere(center: Vec3, radius: f32) -> Shape {
    Shape::Sphere(Sphere {
        center,
        radius,
        material: 0,
    })
}

fn cylinder(base: Vec3, axis: Vec3, radius: f32) -> Shape {
    Shape::Cylinder(Cylinder {
        base,
        axis,
        radius,
        material: 0,
    })
}

/// The unit square `[0,1]²` at height `z`, two triangles, normal +z.
fn square(z: f32) -> Shape {
    Shape::Mesh(Mesh {
        positions: vec![
            Vec3::new(0.0, 0.0, z),
            Vec3::new(1.0, 0.0, z),
            Vec3::new(1.0, 1.0, z),
            Vec3::new(0.0, 1.0, z),
        ],
        normals: vec![],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material: 0,
    })
}

/// A small deterministic generator (SplitMix64) for the random-ray tests.
struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    }
    fn vec(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(self.next(), self.next(), self.next()) * (hi - lo) + Vec3::splat(lo)
    }
}

#[test]
fn is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<EmbreeAccel>();
}

#[test]
fn empty_scene_misses_everything() {
    let a = build(&[]);
    let mut rng = SplitMix(1);
    for _ in 0..100 {
        let r = Ray::new(rng.vec(-5.0, 5.0), rng.vec(-1.0, 1.0));
        assert_eq!(a.intersect(&r), None);
        assert!(!a.occluded(&r));
    }
    // An empty mesh contributes nothing either.
    let a = build(&[Shape::Mesh(Mesh::default())]);
    assert_eq!(a.intersect(&Ray::new(Vec3::ZERO, Vec3::Z)), None);
}

#[test]
fn sphere_hit_has_known_t() {
    let a = build(&[square(-10.0), sphere(Vec3::new(0.0, 0.0, 5.0), 1.0)]);
    let h = a.intersect(&Ray::new(Vec3::ZERO, Vec3::Z)).expect("hit");
    assert!((h.t - 4.0).abs() < 1e-5, "{h:?}");
    assert_eq!((h.geom, h.prim, h.u, h.v), (1, 0, 0.0, 0.0));
    assert!(a.occluded(&Ray::new(Vec3::ZERO, Vec3::Z)));
    // From inside: the far side.
    let h = a
        .intersect(&Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::Z))
        .expect("hit");
    assert!((h.t - 1.0).abs() < 1e-5, "{h:?}");
    assert!(
        a.intersect(&Ray::new(Vec3::new(2.0, 0.0, 0.0), Vec3::Z))
            .is_none()
    );
}

#[test]
fn cylinder_hits_report_the_part() {
    let a = build(&[cylinder(Vec3::ZERO, Vec3::new(0.0, 0.0, 2.0), 0.5)]);
    let h = a
        .intersect(&Ray::new(Vec3::new(-3.0, 0.0, 1.0), Vec3::X))
        .expect("side");
    assert!((h.t - 2.5).abs() < 1e-5, "{h:?}");
    assert_eq!((h.geom, h.prim), (0, CylinderPart::Side as u32));
    let h = a
        .intersect(&Ray::new(Vec3::new(0.1, 0.0, 5.0), -Vec3::Z))
        .expect("top");
    assert!((h.t - 3.0).abs() < 1e-5, "{h:?}");
    assert_eq!(h.prim, CylinderPart::Top as u32);
    let h = a
        .intersect(&Ray::new(Vec3::new(0.1, 0.0, -1.0), Vec3::Z))
        .expect("base");
    assert!((h.t - 1.0).abs() < 1e-5, "{h:?}");
    assert_eq!(h.prim, CylinderPart::Base as u32);
    assert!(!a.occluded(&Ray::new(Vec3::new(-3.0, 0.0, 2.5), Vec3::X)));
}

#[test]
fn triangle_hit_uses_the_documented_barycentrics() {
    let a = build(&[square(1.0)]);
    let Shape::Mesh(m) = square(1.0) else {
        unreachable!()
    };
    let mut rng = SplitMix(7);
    for _ in 0..200 {
        let p = rng.vec(0.02, 0.98);
        let r = Ray::new(Vec3::new(p.x, p.y, 0.0), Vec3::Z);
        let h = a.intersect(&r).expect("hit");
        assert!((h.t - 1.0).abs() < 1e-6, "{h:?}");
        let [v0, v1, v2] = m.triangles[h.prim as usize].map(|k| m.positions[k as usize]);
        let q = (1.0 - h.u - h.v) * v0 + h.u * v1 + h.v * v2;
        assert!((q - r.at(h.t)).length() < 1e-5, "{q} vs {}", r.at(h.t));
    }
}

#[test]
fn invalid_rays_miss() {
    let a = build(&[square(1.0), sphere(Vec3::new(0.5, 0.5, 5.0), 1.0)]);
    let o = Vec3::new(0.5, 0.5, 0.0);
    let nan = Vec3::new(f32::NAN, 0.0, 1.0);
    for r in [
        Ray::new(o, Vec3::ZERO),
        Ray::new(o, nan),
        Ray::new(nan, Vec3::Z),
        Ray::segment(o, Vec3::Z, f32::NAN, 10.0),
        Ray::segment(o, Vec3::Z, 2.0, 2.0),
    ] {
        assert_eq!(a.intersect(&r), None, "{r:?}");
        assert!(!a.occluded(&r), "{r:?}");
    }
}

#[test]
fn interval_is_half_open() {
    let a = build(&[square(1.0), sphere(Vec3::new(0.5, 0.5, 5.0), 1.0)]);
    let o = Vec3::new(0.5, 0.25, 0.0);
    // The triangle at t = 1. Embree's kernels round t by an ULP or so, differently per
    // machine and instruction set (0.99999994 on some AVX2 machines, 1.0 on others), so
    // the interval is checked at the t Embree reports, as for the sphere below.
    let seg = |tmin: f32, tmax: f32| Ray::segment(o, Vec3::Z, tmin, tmax);
    let t0 = a.intersect(&seg(0.0, 2.0)).expect("triangle").t;
    assert!((t0 - 1.0).abs() <= 2.0 * f32::EPSILON, "t {t0}");
    assert_eq!(a.intersect(&seg(0.0, t0)), None);
    assert!(!a.occluded(&seg(0.0, t0)));
    assert_eq!(
        a.intersect(&seg(0.0, t0.next_up())).map(|h| h.geom),
        Some(0)
    );
    assert!(a.occluded(&seg(0.0, t0.next_up())));
    assert_eq!(a.intersect(&seg(t0, 2.0)).map(|h| h.t), Some(t0));
    assert!(a.occluded(&seg(t0, 2.0)));
    // Past the triangle, the sphere (t ≈ 4.03), then its far side.
    let h = a.intersect(&seg(t0.next_up(), 100.0)).expect("sphere");
    assert_eq!(h.geom, 1);
    let near = h.t;
    assert!(a.intersect(&seg(1.5, near)).is_none());
    assert!(!a.occluded(&seg(1.5, near)));
    assert!(a.occluded(&seg(1.5, near.next_up())));
    let far = a.intersect(&seg(near.next_up(), 100.0)).expect("far side");
    assert!((far.t - near - 2.0 * (1.0f32 - 0.0625).sqrt()).abs() < 1e-4);
}

#[test]
fn embree_errors_surface_as_accel_errors() {
    let device = Device::new(None).expect("device");
    // An out-of-range geometry type is rejected by Embree through the error callback.
    match Geometry::new(&device, 12345) {
        Err(AccelError::Embree(msg)) => assert!(msg.contains("invalid"), "{msg}"),
        Err(e) => panic!("wrong error kind: {e}"),
        Ok(_) => panic!("bogus geometry type accepted"),
    }
    // The error was consumed: the device is clean again.
    assert!(device.check("after").is_ok());
    // A configuration string Embree does not accept.
    match EmbreeAccel::with_config(&[], &[], Some("verbose=foo"), BUILD_QUALITY) {
        Err(AccelError::Embree(_)) => {}
        Err(e) => panic!("wrong error kind: {e}"),
        Ok(_) => panic!("bogus configuration accepted"),
    }
}

#[test]
fn out_of_range_mesh_index_is_an_error() {
    let m = Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        triangles: vec![[0, 1, 3]],
        ..Default::default()
    };
    assert!(matches!(
        EmbreeAccel::with_config(&[Shape::Mesh(m)], &[], None, BUILD_QUALITY),
        Err(AccelError::Unsupported(_))
    ));
}

/// A mixed scene: a floor, a tessellated box, spheres and cylinders of various sizes.
fn mixed_scene(rng: &mut SplitMix) -> Vec<Shape> {
    let mut shapes = vec![];
    let mut floor = square(-2.0);
    if let Shape::Mesh(m) = &mut floor {
        for p in &mut m.positions {
            *p = Vec3::new(p.x * 20.0 - 10.0, p.y * 20.0 - 10.0, p.z);
        }
    }
    shapes.push(floor);
    for _ in 0..12 {
        shapes.push(sphere(rng.vec(-6.0, 6.0), 0.2 + 1.5 * rng.next()));
    }
    for _ in 0..8 {
        let axis = rng.vec(-2.0, 2.0);
        shapes.push(cylinder(rng.vec(-6.0, 6.0), axis, 0.1 + 0.8 * rng.next()));
    }
    // A randomly jittered height field: 32×32 quads.
    let n = 32;
    let mut m = Mesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
            m.positions.push(Vec3::new(
                8.0 * x - 4.0,
                8.0 * y - 4.0,
                3.0 + 0.5 * rng.next(),
            ));
        }
    }
    for j in 0..n {
        for i in 0..n {
            let k = (j * (n + 1) + i) as u32;
            let w = n as u32 + 1;
            m.triangles.push([k, k + 1, k + w + 1]);
            m.triangles.push([k, k + w + 1, k + w]);
        }
    }
    shapes.push(Shape::Mesh(m));
    shapes
}

#[test]
fn agrees_with_brute_force_on_random_rays() {
    let mut rng = SplitMix(42);
    let shapes = mixed_scene(&mut rng);
    let embree = build(&shapes);
    let brute = BruteAccel::build(&crate::scene::Scene {
        width: 1,
        height: 1,
        camera: crate::camera::Camera {
            eye: Vec3::ZERO,
            orientation: crate::math::Quat::IDENTITY,
            ry: 1.0,
        },
        materials: vec![],
        shapes: shapes.clone(),
        lights: vec![],
    })
    .expect("brute");
    let n = 4000;
    let (mut hits, mut mismatches) = (0, 0);
    for k in 0..n {
        let o = rng.vec(-9.0, 9.0);
        let target = rng.vec(-6.0, 6.0);
        let tmax = if k % 3 == 0 {
            0.5 + 2.0 * rng.next()
        } else {
            f32::INFINITY
        };
        let r = Ray::segment(o, target - o, 0.0, tmax);
        let (e, b) = (embree.intersect(&r), brute.intersect(&r));
        assert_eq!(
            embree.occluded(&r),
            e.is_some(),
            "occluded vs intersect: {r:?}"
        );
        match (e, b) {
            (Some(e), Some(b)) => {
                hits += 1;
                // Both backends compute t with different (watertight vs Möller–Trumbore)
                // triangle tests: a few ulps of t apart, relative 1e-4 is ample.
                let tol = 1e-4 * b.t.abs().max(1.0);
                if (e.t - b.t).abs() > tol || e.geom != b.geom {
                    mismatches += 1;
                } else if !matches!(shapes[b.geom as usize], Shape::Mesh(_)) {
                    // User geometry uses the very same routine: identical results.
                    assert_eq!(e, b, "{r:?}");
                }
            }
            (None, None) => {}
            _ => mismatches += 1,
        }
    }
    // Disagreements can only come from rays grazing a triangle edge, where the two
    // triangle tests round differently; with random rays these are a handful at most.
    assert!(hits > n / 4, "too few hits to be a test: {hits}");
    assert!(mismatches <= n / 1000, "{mismatches} of {n} rays disagree");
}

/// Build time and single-thread trace rate for MEDIUM vs HIGH build quality
/// (`cargo test --release -- --ignored build_quality --nocapture`).
#[test]
#[ignore = "timing measurement, run by hand"]
fn build_quality_timing() {
    use std::time::Instant;
    let mut rng = SplitMix(3);
    let mut shapes = mixed_scene(&mut rng);
    // A 700×700-quad wavy height field (980 k triangles) and 200 k random small triangles.
    let n = 700;
    let mut m = Mesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
            let h = (x * 40.0).sin() * (y * 30.0).cos() * 0.3 + 0.05 * rng.next();
            m.positions
                .push(Vec3::new(20.0 * x - 10.0, 20.0 * y - 10.0, h - 1.0));
        }
    }
    let w = n as u32 + 1;
    for j in 0..n as u32 {
        for i in 0..n as u32 {
            let k = j * w + i;
            m.triangles.push([k, k + 1, k + w + 1]);
            m.triangles.push([k, k + w + 1, k + w]);
        }
    }
    shapes.push(Shape::Mesh(m));
    let mut soup = Mesh::default();
    for t in 0..200_000u32 {
        let c = rng.vec(-8.0, 8.0);
        for _ in 0..3 {
            soup.positions.push(c + rng.vec(-0.05, 0.05));
        }
        soup.triangles.push([3 * t, 3 * t + 1, 3 * t + 2]);
    }
    shapes.push(Shape::Mesh(soup));
    let rays: Vec<Ray> = (0..1_000_000)
        .map(|_| {
            let o = rng.vec(-9.0, 9.0) + Vec3::new(0.0, 0.0, 6.0);
            Ray::new(o, rng.vec(-8.0, 8.0) - o)
        })
        .collect();
    // One warm-up build (thread pool start-up, page faults), then alternate the two.
    drop(EmbreeAccel::with_config(&shapes, &[], None, BUILD_QUALITY).expect("build"));
    let qualities = [
        ("MEDIUM", sys::RTC_BUILD_QUALITY_MEDIUM),
        ("HIGH", sys::RTC_BUILD_QUALITY_HIGH),
    ];
    for round in 0..6 {
        let (name, q) = qualities[round % 2];
        let t0 = Instant::now();
        let a = EmbreeAccel::with_config(&shapes, &[], None, q).expect("build");
        let build = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let hits = rays.iter().filter(|r| a.intersect(r).is_some()).count();
        let trace = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let occ = rays.iter().filter(|r| a.occluded(r)).count();
        let occl = t0.elapsed().as_secs_f64();
        assert_eq!(hits, occ);
        println!(
            "{name}: build {:.0} ms, intersect {:.2} Mrays/s, occluded {:.2} Mrays/s ({hits} hits)",
            build * 1e3,
            rays.len() as f64 / trace / 1e6,
            rays.len() as f64 / occl / 1e6,
        );
    }
}

#[test]
fn a_geometry_keeps_its_device_and_error_sink_alive() {
    // The order safe code could once get wrong: the device dropped before a geometry
    // of it, then an error on the geometry. Embree reports it through the device's
    // callback into the error sink, which must still be there (memcheck: no invalid
    // read of a freed sink).
    let device = Device::new(None).expect("device");
    let geometry = Geometry::new(&device, sys::RTC_GEOMETRY_TYPE_TRIANGLE).expect("geometry");
    drop(device);
    // A user-geometry call on a triangle geometry: an invalid operation.
    // SAFETY: the geometry is live; Embree rejects the call with an error.
    unsafe { sys::rtcSetGeometryUserPrimitiveCount(geometry.raw(), 1) };
    match geometry.commit() {
        Err(AccelError::Embree(msg)) => assert!(msg.contains("invalid operation"), "{msg}"),
        other => panic!("expected the invalid operation, got {other:?}"),
    }
    drop(geometry);
}

#[test]
fn a_geometry_attaches_only_to_its_own_device() {
    let (a, b) = (Device::new(None).expect("a"), Device::new(None).expect("b"));
    let geometry = Geometry::new(&a, sys::RTC_GEOMETRY_TYPE_USER).expect("geometry");
    let flags = sys::RTCSceneFlags::RTC_SCENE_FLAG_NONE;
    let mut builder = SceneBuilder::new(&b, flags, BUILD_QUALITY).expect("builder");
    match builder.attach(&geometry, 0) {
        Err(AccelError::Embree(msg)) => assert!(msg.contains("another device"), "{msg}"),
        other => panic!("attached across devices: {other:?}"),
    }
}

#[test]
fn a_handle_created_before_a_failed_check_is_released() {
    // An error left on the device (an unknown property) makes the check after
    // rtcNewGeometry / rtcNewScene fail although the handle was created: the handle must
    // be released (memcheck: no definite leak).
    let device = Device::new(None).expect("device");
    let stale_error = || {
        // SAFETY: the device is live; an unknown property is reported as an error.
        unsafe { sys::rtcGetDeviceProperty(device.raw(), 0x7fff_0000) };
    };
    stale_error();
    assert!(Geometry::new(&device, sys::RTC_GEOMETRY_TYPE_TRIANGLE).is_err());
    stale_error();
    let flags = sys::RTCSceneFlags::RTC_SCENE_FLAG_NONE;
    assert!(SceneBuilder::new(&device, flags, BUILD_QUALITY).is_err());
    assert!(device.check("after").is_ok());
}

#[test]
fn the_library_runs_the_major_version_of_the_headers() {
    let (major, minor, _) = library_version().expect("device");
    assert_eq!(
        major,
        sys::EMBREE_MAJOR,
        "Embree {major}.{minor} at run time"
    );
}

#[test]
fn coherent_batches_find_what_single_rays_find() {
    // The bundled scene's camera rays, run by run of 8 pixels along each row as the
    // renderer traces them, with a short last run and rays Embree must not see mixed in.
    let scene = crate::scene::bundled_test_scene().scene;
    let accel = EmbreeAccel::build(&scene).expect("build");
    assert!(accel.packets || !Device::new(None).unwrap().native_ray8());
    let (w, h) = (61u32, 45u32);
    let camera = scene.camera.raster(w, h);
    let (mut rays_seen, mut same_hit, mut worst_t, mut worst_uv) = (0, 0, 0.0f32, 0.0f32);
    let mut jitter = SplitMix(7);
    for y in (0..h).flat_map(|y| [y; 4]) {
        let row: Vec<Ray> = (0..w)
            .map(|x| camera.ray(x, y, jitter.next(), jitter.next()))
            .collect();
        for (k, run) in row.chunks(COHERENT_BATCH).enumerate() {
            let mut run = run.to_vec();
            if k == 2 {
                run[3].dir = Vec3::new(f32::NAN, 0.0, 1.0);
                run[5].origin.x = 1e30;
            }
            let mut hits = vec![None; run.len()];
            accel.intersect_coherent(&run, &mut hits);
            for (ray, hit) in run.iter().zip(&hits) {
                let single = accel.intersect(ray);
                rays_seen += 1;
                assert_eq!(
                    hit.is_some(),
                    single.is_some(),
                    "hit or miss differs: {ray:?}"
                );
                if let (Some(a), Some(b)) = (hit, single) {
                    if (a.geom, a.prim) == (b.geom, b.prim) {
                        same_hit += 1;
                        worst_t = worst_t.max((a.t - b.t).abs() / b.t);
                        worst_uv = worst_uv.max((a.u - b.u).abs()).max((a.v - b.v).abs());
                    }
                } else {
                    same_hit += 1;
                }
            }
        }
    }
    // Packet and single-ray kernels may round differently, so a ray through a shared edge
    // could name the neighbouring triangle (none of these does; a render's 16 passes at
    // 400×300 differ in 4 pixels); anything else is the same primitive at the same
    // distance to a few ULPs (measured: the same bits).
    println!(
        "{same_hit} of {rays_seen} rays hit the same primitive; t differs by ≤ {worst_t:e}, u and v by ≤ {worst_uv:e}"
    );
    assert!(
        same_hit as f64 >= 0.999 * rays_seen as f64,
        "{same_hit} of {rays_seen}"
    );
    assert!(worst_t < 1e-5, "relative t difference {worst_t}");
    assert!(worst_uv < 1e-5, "u or v difference {worst_uv}");
}

#[test]
fn incoherent_batches_answer_as_single_rays() {
    // The backend test rays over the bundled scene (from outside, from surfaces, beyond
    // first hits, grazing; every direction), in batches of 13 so packets are partial, with
    // rays Embree must not see mixed in; shadow rays are those rays cut to half or 1.5
    // times their hit distance (or to 1), every other one except a light.
    let scene = crate::scene::bundled_test_scene().scene;
    let accel = EmbreeAccel::build(&scene).expect("build");
    let mut rays: Vec<Ray> = crate::accel::testscene::rays(&scene, &accel, 20_000, 3)
        .into_iter()
        .map(|r| r.ray)
        .collect();
    rays[5].dir = Vec3::new(f32::NAN, 0.0, 1.0);
    rays[17].origin.x = 1e30;
    rays[30].tmin = rays[30].tmax;
    let light = scene.lights[0].shape;
    let (mut hits_same, mut occlusion_same, mut n, mut blocked) = (0usize, 0usize, 0usize, 0);
    for batch in rays.chunks(13) {
        let mut hits = vec![None; batch.len()];
        accel.intersect_batch(batch, &mut hits);
        let shadows: Vec<Ray> = batch
            .iter()
            .zip(&hits)
            .enumerate()
            .map(|(i, (r, h))| {
                let cut = if i % 3 == 0 { 0.5 } else { 1.5 };
                Ray {
                    tmax: h.map_or(1.0, |h| cut * h.t),
                    ..*r
                }
            })
            .collect();
        let except: Vec<u32> = (0..batch.len() as u32)
            .map(|i| if i % 2 == 0 { light } else { u32::MAX })
            .collect();
        let mut occluded = vec![false; batch.len()];
        accel.occluded_batch(&shadows, &except, &mut occluded);
        for i in 0..batch.len() {
            n += 1;
            let single = accel.intersect(&batch[i]);
            assert_eq!(
                hits[i].is_some(),
                single.is_some(),
                "hit or miss differs: {:?}",
                batch[i]
            );
            if hits[i].map(|h| (h.geom, h.prim, h.t)) == single.map(|h| (h.geom, h.prim, h.t)) {
                hits_same += 1;
            }
            blocked += usize::from(occluded[i]);
            if occluded[i] == accel.occluded_except(&shadows[i], except[i]) {
                occlusion_same += 1;
            }
        }
    }
    // As for coherent packets, packet and single-ray kernels may round differently at a
    // shared edge; measured: 19 999 of 20 000 rays the same primitive at the same t (the
    // other hits a neighbour), every occlusion the same answer.
    println!(
        "{hits_same} / {occlusion_same} of {n} rays: same hit / same occlusion ({blocked} occluded)"
    );
    assert!(
        blocked > n / 4 && blocked < 3 * n / 4,
        "{blocked} of {n} occluded"
    );
    assert!(
        hits_same as f64 >= 0.999 * n as f64,
        "{hits_same} of {n} hits"
    );
    assert!(
        occlusion_same as f64 >= 0.999 * n as f64,
        "{occlusion_same} of {n} occlusions"
    );
}

/// Spheres and cylinders answer 8-wide packets in lanes: every closest hit (shape, part,
/// `t` bit for bit) and every occlusion is what the same ray finds alone, in a scene of
/// user geometries only (no triangle whose edges packet kernels may round differently).
/// Batches of 13, so that packets are partial; shadow rays end at half the hit distance,
/// just past it and at it (the interval is half-open), every other one masking out the
/// shape it hit.
#[test]
fn user_geometry_packets_answer_as_single_rays() {
    let mut rng = SplitMix(7);
    let shapes: Vec<Shape> = mixed_scene(&mut rng)
        .into_iter()
        .filter(|s| !matches!(s, Shape::Mesh(_)))
        .collect();
    let accel = build(&shapes);
    let rays: Vec<Ray> = (0..6000)
        .map(|_| {
            let o = rng.vec(-9.0, 9.0);
            Ray::new(o, rng.vec(-6.0, 6.0) - o)
        })
        .collect();
    let (mut n, mut hit, mut blocked) = (0, 0, 0);
    for batch in rays.chunks(13) {
        let mut hits = vec![None; batch.len()];
        accel.intersect_batch(batch, &mut hits);
        let single: Vec<Option<Hit>> = batch.iter().map(|r| accel.intersect(r)).collect();
        assert_eq!(hits, single, "closest hits of a batch");
        let shadows: Vec<Ray> = batch
            .iter()
            .zip(&hits)
            .enumerate()
            .map(|(i, (r, h))| Ray {
                tmax: h.map_or(1.0, |h| match i % 3 {
                    0 => 0.5 * h.t,
                    1 => h.t.next_up(),
                    _ => h.t,
                }),
                ..*r
            })
            .collect();
        let except: Vec<u32> = (0..batch.len())
            .map(|i| match hits[i] {
                Some(h) if i % 2 == 0 => h.geom,
                _ => u32::MAX,
            })
            .collect();
        let mut occluded = vec![false; batch.len()];
        accel.occluded_batch(&shadows, &except, &mut occluded);
        for i in 0..batch.len() {
            let one = accel.occluded_except(&shadows[i], except[i]);
            assert_eq!(occluded[i], one, "occlusion of {:?}", shadows[i]);
            n += 1;
            hit += usize::from(hits[i].is_some());
            blocked += usize::from(occluded[i]);
        }
    }
    assert!(
        hit > n / 5 && blocked > hit / 5,
        "{hit} hits, {blocked} blocked of {n}"
    );
    assert!(blocked < hit, "{blocked} blocked of {hit} hits");
}
