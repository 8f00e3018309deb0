//! Cross-backend agreement: every backend in `BackendKind::ALL` against the brute-force
//! reference, on random and deliberately awkward rays, plus edge cases and sharing a
//! built backend across threads.
//!
//! Tolerances:
//! * `t` agrees within `T_REL` relative plus `T_ABS` world units (a hit's `t` carries
//!   the rounding of the coordinates it is computed from: a few ULPs of values up to ~10,
//!   i.e. ~1e-6; secondary rays hit at tiny `t`, where a purely relative bound would be
//!   meaningless).
//! * Different primitives, or hit-vs-miss, are *ambiguous* (not wrong) only when the
//!   reference hit is within `EDGE_EPS` (barycentric, or relative on a cylinder rim) of
//!   an edge, or grazing (|cos| between ray and normal below `GRAZE_COS`). Those are
//!   counted per ray kind and bounded; anything else fails.

use pathlight::accel::testscene::{self, RayKind, SplitMix64, TestRay};
use pathlight::accel::{Accel, BackendKind, build};
use pathlight::math::{Ray, Vec3};
use pathlight::scene::{Hit, Mesh, Scene, Shape};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Arc;

const N_RAYS: usize = 100_000;
const T_REL: f32 = 1e-4;
const T_ABS: f32 = 1e-5;
const EDGE_EPS: f32 = 1e-4;
const GRAZE_COS: f32 = 1e-3;
const UV_TOL: f32 = 1e-3;

/// Ambiguous rays allowed among the kinds that are not aimed at edges or tangents
/// (Outside, Inside, Offset, BeyondFirst). A uniformly random ray lands within float
/// precision (~1e-6 barycentric) of an edge with probability ~1e-5 per hit, so even with
/// different triangle arithmetic (Embree) this is a generous bound; a traversal bug
/// shows up as a `Fail` or as far more than this.
const MAX_AMBIGUOUS_RANDOM: f64 = 1e-3;
/// Tangent and in-plane rays (SphereTangent, CylinderGrazing, InPlane). Spheres and
/// cylinders use the same exact routines in every backend, so only a ray in a triangle's
/// plane (determinant ~0: any answer is rounding noise) may differ; those are a small
/// part of the in-plane rays, most of which go on to hit some other surface.
const MAX_AMBIGUOUS_GRAZING: f64 = 1e-2;
/// Rays aimed exactly at an edge point or a vertex: in exact arithmetic two (or up to
/// six) triangles are hit at the same t, so the choice is a tie that traversal order
/// breaks; every one of them may legitimately differ. The bound only catches a backend
/// that answers such rays by something other than a neighbouring triangle at the same t.
const MAX_AMBIGUOUS_EDGE_AIMED: f64 = 0.5;
/// Ambiguous occlusion answers (only counted on rays whose closest hit was ambiguous).
const MAX_AMBIGUOUS_OCCLUSION: f64 = 1e-2;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Why {
    Edge,
    Grazing,
}

#[derive(Debug)]
enum Verdict {
    Agree,
    Ambiguous(Why),
    Fail(String),
}

/// Is a hit on or next to an edge / vertex / cylinder rim?
fn near_edge(scene: &Scene, ray: &Ray, hit: &Hit) -> bool {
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
fn grazing(scene: &Scene, ray: &Ray, hit: &Hit) -> bool {
    let sp = scene.surface(ray, hit);
    sp.ng.dot(ray.dir.normalize()).abs() < GRAZE_COS
}

fn ambiguity(scene: &Scene, ray: &Ray, hit: &Hit) -> Option<Why> {
    if near_edge(scene, ray, hit) {
        Some(Why::Edge)
    } else if grazing(scene, ray, hit) {
        Some(Why::Grazing)
    } else {
        None
    }
}

fn t_close(ray: &Ray, a: f32, b: f32) -> bool {
    (a - b).abs() <= T_REL * a.abs().max(b.abs()) + T_ABS / ray.dir.length()
}

/// Compares a backend's answer `x` with the reference `b`.
fn compare(scene: &Scene, ray: &Ray, b: Option<Hit>, x: Option<Hit>) -> Verdict {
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
struct Counts {
    rays: usize,
    agree: usize,
    edge: usize,
    grazing: usize,
    fail: usize,
}

impl Counts {
    fn ambiguous(&self) -> usize {
        self.edge + self.grazing
    }
    fn add(&mut self, o: &Counts) {
        self.rays += o.rays;
        self.agree += o.agree;
        self.edge += o.edge;
        self.grazing += o.grazing;
        self.fail += o.fail;
    }
}

/// The bound group of a ray kind: 0 random, 1 tangent / in-plane, 2 edge-aimed.
fn group(kind: RayKind) -> usize {
    match kind {
        RayKind::Outside | RayKind::Inside | RayKind::Offset | RayKind::BeyondFirst => 0,
        RayKind::SphereTangent | RayKind::CylinderGrazing | RayKind::InPlane => 1,
        RayKind::EdgeAimed => 2,
    }
}

fn with_tmax(ray: &Ray, tmax: f32) -> Ray {
    Ray { tmax, ..*ray }
}

#[test]
fn every_backend_agrees_with_brute_force() {
    let scene = testscene::scene();
    let brute = build(BackendKind::Brute, &scene).expect("brute builds");
    let rays = testscene::rays(&scene, brute.as_ref(), N_RAYS, 0x5eed_0001);
    assert!(rays.len() >= 100_000, "only {} rays", rays.len());
    let reference: Vec<Option<Hit>> = rays.par_iter().map(|r| brute.intersect(&r.ray)).collect();

    let mut failures = Vec::new();
    // Brute is the reference itself: comparing it with itself would only re-run it.
    for kind in BackendKind::ALL
        .into_iter()
        .filter(|k| *k != BackendKind::Brute)
    {
        let accel = build(kind, &scene).unwrap_or_else(|e| panic!("{kind}: {e}"));
        let results: Vec<(Option<Hit>, [bool; 3])> = rays
            .par_iter()
            .zip(&reference)
            .map(|(r, b)| {
                let x = accel.intersect(&r.ray);
                let occ = match b {
                    Some(h) => [
                        accel.occluded(&with_tmax(&r.ray, 0.999 * h.t)),
                        // next_up: a hit at t = 0 needs a non-empty interval.
                        accel.occluded(&with_tmax(&r.ray, (1.001 * h.t).next_up())),
                        accel.occluded(&with_tmax(&r.ray, h.t)),
                    ],
                    None => [accel.occluded(&r.ray), false, false],
                };
                (x, occ)
            })
            .collect();

        let mut per_kind: HashMap<RayKind, Counts> = HashMap::new();
        let (mut occ_checks, mut occ_ambiguous, mut occ_fail, mut at_tmax) = (0, 0, 0, 0);
        for ((r, b), (x, occ)) in rays.iter().zip(&reference).zip(&results) {
            let c = per_kind.entry(r.kind).or_default();
            c.rays += 1;
            let verdict = compare(&scene, &r.ray, *b, *x);
            let ambiguous = match &verdict {
                Verdict::Agree => {
                    c.agree += 1;
                    false
                }
                Verdict::Ambiguous(Why::Edge) => {
                    c.edge += 1;
                    true
                }
                Verdict::Ambiguous(Why::Grazing) => {
                    c.grazing += 1;
                    true
                }
                Verdict::Fail(msg) => {
                    c.fail += 1;
                    failures.push(format!("{kind} {:?} {:?}: {msg}", r.kind, r.ray));
                    false
                }
            };
            // Occlusion must match "the closest hit exists with t < tmax".
            let expected: &[bool] = if b.is_some() {
                &[false, true]
            } else {
                &[false]
            };
            let ambiguous = ambiguous || b.is_some_and(|h| ambiguity(&scene, &r.ray, &h).is_some());
            for (got, want) in occ.iter().zip(expected) {
                occ_checks += 1;
                if got != want {
                    if ambiguous {
                        occ_ambiguous += 1;
                    } else {
                        occ_fail += 1;
                        failures.push(format!(
                            "{kind} {:?} {:?}: occluded = {got}, reference hit {b:?}",
                            r.kind, r.ray
                        ));
                    }
                }
            }
            // tmax exactly at the reference t: either answer is defensible for a
            // backend whose arithmetic differs by an ULP; counted, not asserted.
            if b.is_some() && occ[2] {
                at_tmax += 1;
            }
        }

        let mut total = Counts::default();
        let mut groups = [Counts::default(); 3];
        for k in RayKind::ALL {
            let c = per_kind.get(&k).copied().unwrap_or_default();
            total.add(&c);
            groups[group(k)].add(&c);
            println!(
                "  {kind:>6} {:<16} rays {:>6}  agree {:>6}  edge {:>4}  grazing {:>4}  fail {}",
                format!("{k:?}"),
                c.rays,
                c.agree,
                c.edge,
                c.grazing,
                c.fail
            );
        }
        let frac = |c: &Counts| c.ambiguous() as f64 / c.rays.max(1) as f64;
        println!(
            "{kind}: {} rays, {} agree, {} ambiguous ({:.3}%: random {:.3}%, grazing {:.3}%, \
             edge-aimed {:.3}%), {} fail; occlusion {} checks, {} ambiguous, {} fail; \
             occluded with tmax = t exactly (informational): {}",
            total.rays,
            total.agree,
            total.ambiguous(),
            100.0 * frac(&total),
            100.0 * frac(&groups[0]),
            100.0 * frac(&groups[1]),
            100.0 * frac(&groups[2]),
            total.fail,
            occ_checks,
            occ_ambiguous,
            occ_fail,
            at_tmax
        );
        for (g, bound) in [
            MAX_AMBIGUOUS_RANDOM,
            MAX_AMBIGUOUS_GRAZING,
            MAX_AMBIGUOUS_EDGE_AIMED,
        ]
        .into_iter()
        .enumerate()
        {
            assert!(
                frac(&groups[g]) <= bound,
                "{kind}: ambiguous fraction {} in ray group {g} exceeds {bound}",
                frac(&groups[g])
            );
        }
        assert!(
            occ_ambiguous as f64 <= MAX_AMBIGUOUS_OCCLUSION * occ_checks as f64,
            "{kind}: {occ_ambiguous} ambiguous occlusion answers of {occ_checks}"
        );

        // The batched entry points answer like the scalar ones.
        let sample: Vec<Ray> = rays.iter().step_by(37).map(|r| r.ray).collect();
        let mut hits = vec![None; sample.len()];
        accel.intersect_batch(&sample, &mut hits);
        let mut occ = vec![false; sample.len()];
        accel.occluded_batch(&sample, &mut occ);
        for ((r, h), o) in sample.iter().zip(&hits).zip(&occ) {
            assert_eq!(*h, accel.intersect(r), "{kind}: batch intersect");
            assert_eq!(*o, accel.occluded(r), "{kind}: batch occluded");
        }
    }
    for f in failures.iter().take(20) {
        println!("FAIL {f}");
    }
    assert!(failures.is_empty(), "{} failures", failures.len());
}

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
    let mut hits = vec![
        Some(Hit {
            t: 0.0,
            geom: 0,
            prim: 0,
            u: 0.0,
            v: 0.0
        });
        rays.len()
    ];
    accel.intersect_batch(rays, &mut hits);
    assert!(hits.iter().all(Option::is_none), "{kind} {what}: batch");
    let mut occ = vec![true; rays.len()];
    accel.occluded_batch(rays, &mut occ);
    assert!(occ.iter().all(|o| !o), "{kind} {what}: batch occluded");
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
    ];
    for kind in BackendKind::ALL {
        let accel = build(kind, &scene).unwrap_or_else(|e| panic!("{kind}: {e}"));
        // The valid version of the ray does hit something.
        assert!(accel.intersect(&Ray::new(o, d)).is_some(), "{kind}");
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
