//! Single-thread ray throughput per backend (closest hit and occlusion) on the shared
//! test scene and ray set (`pathlight::accel::testscene`). Criterion reports rays/s via
//! `Throughput::Elements`; run `cargo bench --bench rays -- --quick` for a fast pass.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pathlight::accel::testscene;
use pathlight::accel::{BackendKind, build};
use pathlight::math::Ray;
use std::hint::black_box;
use std::time::Duration;

/// Rays per iteration: enough for a stable rate, few enough for quick mode.
const RAYS: usize = 20_000;

fn rays(c: &mut Criterion) {
    let scene = testscene::scene();
    // Secondary rays start from first hits; obvhs finds them fast (the test suite checks
    // it against brute force on the same generator).
    let reference = build(BackendKind::Obvhs, &scene).expect("obvhs builds");
    let rays: Vec<Ray> = testscene::rays(&scene, reference.as_ref(), RAYS, 0xbe7c_0001)
        .into_iter()
        .map(|r| r.ray)
        .collect();
    // Occlusion rays: the same rays as shadow segments ending at a fixed distance.
    let shadow: Vec<Ray> = rays
        .iter()
        .map(|r| Ray {
            tmax: 4.0 / r.dir.length(),
            ..*r
        })
        .collect();

    for (name, batch) in [("closest", &rays), ("occluded", &shadow)] {
        let mut group = c.benchmark_group(format!("rays/{name}"));
        group.throughput(Throughput::Elements(batch.len() as u64));
        group.sample_size(10);
        group.warm_up_time(Duration::from_millis(300));
        group.measurement_time(Duration::from_secs(2));
        for kind in [BackendKind::Embree, BackendKind::Obvhs] {
            let accel = match build(kind, &scene) {
                Ok(a) => a,
                Err(e) => {
                    eprintln!("skipping {kind}: {e}");
                    continue;
                }
            };
            group.bench_function(kind.name(), |b| {
                b.iter(|| {
                    let mut n = 0usize;
                    for r in batch.iter() {
                        n += if name == "closest" {
                            accel.intersect(black_box(r)).is_some() as usize
                        } else {
                            accel.occluded(black_box(r)) as usize
                        };
                    }
                    black_box(n)
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, rays);
criterion_main!(benches);
