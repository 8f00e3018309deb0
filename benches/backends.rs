//! Per backend and per scene (the bundled test scene and the scale series of about 5k,
//! 100k, 1M and 4M triangles): BVH build time, and single-thread closest-hit and
//! occlusion throughput on (a) camera rays and (b) the rays recorded from a real render
//! of that scene (bounce and shadow rays, replayed in the order the render traced them).
//!
//! `cargo bench --bench backends -- --quick` skips the 4M scene; the full run includes it.

use criterion::measurement::WallTime;
use criterion::{
    BenchmarkGroup, Criterion, SamplingMode, Throughput, criterion_group, criterion_main,
};
use pathlight::accel::{Accel, BackendKind, build};
use pathlight::bench::{BACKENDS, SCALE_STEPS, measure, record};
use pathlight::integrator::Strategy;
use pathlight::math::Ray;
use pathlight::scene::{Scene, bundled_test_scene, scale_scene};
use std::hint::black_box;
use std::time::Duration;

/// Resolution of the camera rays and of the recorded render.
const WIDTH: u32 = 160;
const HEIGHT: u32 = 120;

fn quick() -> bool {
    std::env::args().any(|a| a == "--quick")
}

fn at_bench_size(mut scene: Scene) -> Scene {
    scene.width = WIDTH;
    scene.height = HEIGHT;
    scene
}

/// The scenes of the suite, as (name, scene).
fn scenes() -> Vec<(String, Scene)> {
    let mut out = vec![("test".to_string(), bundled_test_scene().scene)];
    for n in SCALE_STEPS {
        if quick() && n > 1_000_000 {
            continue;
        }
        out.push((format!("scale-{}k", n / 1000), scale_scene(n)));
    }
    out.into_iter()
        .map(|(n, s)| (n, at_bench_size(s)))
        .collect()
}

fn configure(group: &mut BenchmarkGroup<'_, WallTime>, heavy: bool) {
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(if heavy { 500 } else { 300 }));
    group.measurement_time(Duration::from_secs(if heavy { 4 } else { 2 }));
}

fn trace(
    group: &mut BenchmarkGroup<'_, WallTime>,
    id: &str,
    accel: &dyn Accel,
    rays: &[Ray],
    occlusion: bool,
) {
    if rays.is_empty() {
        return;
    }
    group.throughput(Throughput::Elements(rays.len() as u64));
    group.bench_function(id, |b| {
        b.iter(|| {
            if occlusion {
                measure::time_occluded(accel, black_box(rays))
            } else {
                measure::time_closest(accel, black_box(rays))
            }
        })
    });
}

fn backends(c: &mut Criterion) {
    for (name, scene) in scenes() {
        let heavy = scene.triangle_count() > 500_000;
        {
            let mut group = c.benchmark_group(format!("build/{name}"));
            configure(&mut group, heavy);
            // Builds of the large scenes take seconds: one build per iteration, not the
            // linear ramp of 1 + 2 + … + 10 iterations.
            group.sampling_mode(SamplingMode::Flat);
            for kind in BACKENDS {
                group.bench_function(kind.name(), |b| {
                    b.iter(|| build(kind, black_box(&scene)).expect("backend builds"))
                });
            }
            group.finish();
        }
        let accels: Vec<(BackendKind, Box<dyn Accel>)> = BACKENDS
            .iter()
            .map(|&k| (k, build(k, &scene).expect("backend builds")))
            .collect();
        let camera = measure::camera_rays(&scene, 0, 0);
        // The recorded mix: one pass of the default integrator (MIS) through Embree.
        let rec = record::record_render(&scene, accels[0].1.as_ref(), Strategy::Mis, 1, 0)
            .expect("a one-thread pool starts");
        let sets: [(&str, &[Ray], bool); 4] = [
            ("camera-closest", &camera, false),
            ("camera-occluded", &camera, true),
            ("recorded-closest", &rec.closest, false),
            ("recorded-occluded", &rec.occlusion, true),
        ];
        for (set, rays, occlusion) in sets {
            let mut group = c.benchmark_group(format!("{set}/{name}"));
            configure(&mut group, heavy);
            for (kind, accel) in &accels {
                trace(&mut group, kind.name(), accel.as_ref(), rays, occlusion);
            }
            group.finish();
        }
    }
}

criterion_group!(benches, backends);
criterion_main!(benches);
