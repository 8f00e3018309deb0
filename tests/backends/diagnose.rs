//! Diagnostics (ignored by default): every disagreement between a backend and the
//! reference, with the geometry that decides whether it is ambiguous.
//!
//! `cargo test --release --test backends -- --ignored diagnose --nocapture`

use crate::compare::*;
use pathlight::accel::testscene::{self, RayKind};
use pathlight::accel::{BackendKind, build};
use pathlight::math::Ray;
use pathlight::scene::{Hit, Scene};
use rayon::prelude::*;
use std::collections::HashMap;

fn describe(scene: &Scene, ray: &Ray, h: Option<Hit>) -> String {
    let Some(h) = h else {
        return "miss".into();
    };
    let mut s = format!(
        "g{} p{} t={:.7} u={:.3e} v={:.3e}",
        h.geom, h.prim, h.t, h.u, h.v
    );
    if let Some(g) = triangle_geometry(scene, ray, &h) {
        s += &format!(
            " clearance={:.2e} sin_plane={:.2e}",
            g.clearance, g.sin_plane
        );
    } else {
        s += &format!(" cos={:.2e}", cos_normal(scene, ray, &h));
    }
    s
}

#[test]
#[ignore]
fn diagnose() {
    let scene = testscene::scene();
    let brute = build(BackendKind::Brute, &scene).expect("brute builds");
    let rays = testscene::rays(&scene, brute.as_ref(), crate::N_RAYS, 0x5eed_0001);
    let reference: Vec<Option<Hit>> = rays.par_iter().map(|r| brute.intersect(&r.ray)).collect();
    let only = std::env::var("DIAGNOSE_BACKEND").ok();
    for kind in [BackendKind::Embree, BackendKind::Obvhs] {
        if only.as_deref().is_some_and(|o| o != kind.name()) {
            continue;
        }
        let accel = build(kind, &scene).expect("builds");
        let mut shown: HashMap<(RayKind, String), usize> = HashMap::new();
        // Decades of the deciding hit's clearance over the ambiguous triangle cases.
        let mut decades: HashMap<i32, usize> = HashMap::new();
        for (r, b) in rays.iter().zip(&reference) {
            let x = accel.intersect(&r.ray);
            let v = compare(&scene, &r.ray, *b, x);
            let class = match &v {
                Verdict::Agree => continue,
                Verdict::Ambiguous(w) => {
                    let near = match (*b, x) {
                        (Some(hb), Some(hx)) if hx.t < hb.t => Some(hx),
                        (Some(h), _) | (None, Some(h)) => Some(h),
                        (None, None) => None,
                    };
                    if let Some(g) = near.and_then(|h| triangle_geometry(&scene, &r.ray, &h)) {
                        *decades
                            .entry(g.clearance.log10().floor() as i32)
                            .or_default() += 1;
                    }
                    format!("{w:?}")
                }
                Verdict::Fail(_) => "FAIL".into(),
            };
            let n = shown.entry((r.kind, class.clone())).or_default();
            *n += 1;
            if *n <= 6 || class == "FAIL" {
                println!(
                    "{kind} {:?} {class}: {:?}\n    ref {}\n    got {}",
                    r.kind,
                    r.ray,
                    describe(&scene, &r.ray, *b),
                    describe(&scene, &r.ray, x)
                );
            }
        }
        let mut d: Vec<_> = decades.into_iter().collect();
        d.sort();
        println!("{kind}: clearance decades of ambiguous triangle hits: {d:?}");
        let mut keys: Vec<_> = shown.into_iter().collect();
        keys.sort_by_key(|((k, c), _)| (format!("{k:?}"), c.clone()));
        for ((k, c), n) in keys {
            println!("{kind} {k:?} {c}: {n}");
        }
    }
}
