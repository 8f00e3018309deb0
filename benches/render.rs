//! Full render passes per second, per backend and per integrator, on the bundled test
//! scene at a small resolution, on rayon's default pool (all cores). Criterion reports
//! passes/s through `Throughput::Elements(1)`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pathlight::accel::build;
use pathlight::bench::BACKENDS;
use pathlight::film::Film;
use pathlight::integrator::Strategy;
use pathlight::render::{Control, PassReport, RenderSettings, render};
use pathlight::scene::bundled_test_scene;
use std::hint::black_box;
use std::time::Duration;

fn passes(c: &mut Criterion) {
    let mut scene = bundled_test_scene().scene;
    scene.width = 160;
    scene.height = 120;
    for kind in BACKENDS {
        let accel = build(kind, &scene).expect("backend builds");
        let mut group = c.benchmark_group(format!("render-pass/{kind}"));
        group.throughput(Throughput::Elements(1));
        group.sample_size(10);
        group.warm_up_time(Duration::from_millis(300));
        group.measurement_time(Duration::from_secs(2));
        for strategy in Strategy::ALL {
            let settings = RenderSettings::new(strategy, Some(1), 0);
            let mut seed = 0u64;
            group.bench_function(strategy.name(), |b| {
                b.iter(|| {
                    // A new seed per pass, as successive passes of a render would be.
                    seed += 1;
                    let s = RenderSettings {
                        seed,
                        ..settings.clone()
                    };
                    let mut observer = |_: &Film, _: &PassReport| Control::Continue;
                    black_box(render(&scene, accel.as_ref(), &s, &mut observer).rays)
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, passes);
criterion_main!(benches);
