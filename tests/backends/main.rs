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
//!   hit in question is uncertain within rounding: on a triangle, the ray's line passes
//!   within `EDGE_REL` of one of its edges (this covers rays aimed at edges and rays in
//!   the triangle's plane alike, see `compare::TriGeom::clearance`); on a sphere or
//!   cylinder, the ray is tangent (|cos| below `GRAZE_COS`) or next to a rim. Those are
//!   counted per ray kind and bounded per group (`compare::GROUPS`); anything else fails.
//!
//! What the disagreements with Embree are (see `diagnose.rs` for the listing): Embree's
//! watertight triangle test and ours break exact ties differently. Rays aimed at an
//! edge or vertex hit either neighbour at the same `t`, or, on a silhouette edge of a
//! convex mesh, hit the edge or pass it (then hit whatever is behind). Rays in a
//! triangle's plane (sin of the angle ~1e-8) hit that triangle, or the edge of a
//! neighbour they enter through, or not. Measured over the 100k rays (Embree 3.13 and
//! 4.4, identical): every disagreement has a clearance below 1e-6, most 1e-10–1e-8,
//! against the 1e-5 the rule allows.

mod compare;
mod diagnose;
mod edge_cases;

use compare::*;
use pathlight::accel::testscene::{self, RayKind};
use pathlight::accel::{BackendKind, build};
use pathlight::scene::Hit;
use rayon::prelude::*;
use std::collections::HashMap;

/// Rays in the agreement test (the brief asks for at least 100k).
const N_RAYS: usize = 100_000;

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
        let mut groups = [Counts::default(); GROUPS.len()];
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
        let by_group: Vec<String> = GROUPS
            .iter()
            .zip(&groups)
            .map(|((name, _), c)| format!("{name} {:.3}%", 100.0 * frac(c)))
            .collect();
        println!(
            "{kind}: {} rays, {} agree, {} ambiguous ({:.3}%: {}), {} fail; occlusion {} \
             checks, {} ambiguous, {} fail; occluded with tmax = t exactly \
             (informational): {}",
            total.rays,
            total.agree,
            total.ambiguous(),
            100.0 * frac(&total),
            by_group.join(", "),
            total.fail,
            occ_checks,
            occ_ambiguous,
            occ_fail,
            at_tmax
        );
        for ((name, bound), c) in GROUPS.iter().zip(&groups) {
            assert!(
                frac(c) <= *bound,
                "{kind}: ambiguous fraction {} in the {name} rays exceeds {bound}",
                frac(c)
            );
        }
        assert!(
            occ_ambiguous as f64 <= MAX_AMBIGUOUS_OCCLUSION * occ_checks as f64,
            "{kind}: {occ_ambiguous} ambiguous occlusion answers of {occ_checks}"
        );
    }
    for f in failures.iter().take(20) {
        println!("FAIL {f}");
    }
    assert!(failures.is_empty(), "{} failures", failures.len());
}
