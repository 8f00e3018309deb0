//! Whole paths through a parsed scene: every strategy, on both backends.
//!
//! A 4×4 grid of camera paths, two passes each, is traced with every [`Strategy`] on
//! Embree and on obvhs. No radiance may be negative. In a *tame* scene — one whose
//! answers single precision determines (see [`super::rays`]), with albedos at most 1
//! and emission at most [`MAX_TAME_EMISSION`] — every radiance must also be finite: a
//! NaN or an infinity there is an integrator bug that the film would only hide (it drops
//! non-finite samples). Elsewhere an overflow to infinity is the scene's own doing.

use crate::accel::Accel;
use crate::integrator::{PathTracer, RayCounts, Roulette, Strategy};
use crate::math::Vec3;
use crate::sampler::{IndependentSampler, Sampler, SobolSampler};
use crate::scene::Scene;

/// Largest emitted radiance of a tame scene: weights stay far from overflow below it.
const MAX_TAME_EMISSION: f32 = 1e6;

/// Traces the paths described in the module doc and checks their radiance.
pub fn check_paths(scene: &Scene, backends: &[(&str, &dyn Accel)], comparable: bool) {
    let tame = comparable
        && scene.materials.iter().all(|m| {
            m.kd.max_element() <= 1.0
                && m.emission
                    .is_none_or(|le| le.max_element() <= MAX_TAME_EMISSION)
        });
    for &(name, accel) in backends {
        for strategy in Strategy::ALL {
            for roulette in Roulette::ALL {
                let tracer = PathTracer::new(scene, accel, strategy, roulette);
                let mut counts = RayCounts::default();
                // Pass 0 with independent numbers, pass 1 with the Sobol sampler.
                for pass in 0..2u64 {
                    for j in 0..4u32 {
                        for i in 0..4u32 {
                            let (x, y) = ((i * scene.width) / 4, (j * scene.height) / 4);
                            let pixel = u64::from(y) * u64::from(scene.width) + u64::from(x);
                            let l = if pass == 0 {
                                trace(
                                    &tracer,
                                    scene,
                                    x,
                                    y,
                                    &mut IndependentSampler::new(0, pixel, pass),
                                    &mut counts,
                                )
                            } else {
                                trace(
                                    &tracer,
                                    scene,
                                    x,
                                    y,
                                    &mut SobolSampler::new(0, pixel, pass),
                                    &mut counts,
                                )
                            };
                            check_radiance(l, tame, || {
                                format!("{name} {strategy} {roulette} pixel ({x}, {y}) pass {pass}")
                            });
                        }
                    }
                }
                assert_eq!(
                    counts.primary, 32,
                    "{name} {strategy} {roulette}: primary rays {counts:?}"
                );
            }
        }
    }
}

/// One camera ray through pixel (x, y), jittered by the sampler's first pair, traced.
fn trace(
    tracer: &PathTracer<'_>,
    scene: &Scene,
    x: u32,
    y: u32,
    sampler: &mut impl Sampler,
    counts: &mut RayCounts,
) -> Vec3 {
    let u = sampler.next_2d();
    let ray = scene.camera.ray(scene.width, scene.height, x, y, u.x, u.y);
    tracer.radiance(&ray, sampler, counts, None)
}

fn check_radiance(l: Vec3, tame: bool, at: impl Fn() -> String) {
    assert!(
        !l.cmplt(Vec3::ZERO).any(),
        "negative radiance {l} at {}",
        at()
    );
    assert!(
        !tame || l.is_finite(),
        "radiance {l} in a tame scene at {}",
        at()
    );
}
