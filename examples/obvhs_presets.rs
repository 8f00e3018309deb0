//! Build time against trace speed for obvhs build presets on a ~1.3M-triangle mesh
//! (a subdivided icosphere), single-threaded tracing. Informs `accel::obvhs::BUILD_PARAMS`.
//!
//! `cargo run --release --example obvhs_presets`

use obvhs::BvhBuildParams;
use pathlight::accel::Accel;
use pathlight::accel::obvhs::ObvhsAccel;
use pathlight::accel::testscene::{self, SplitMix64};
use pathlight::math::{Ray, Vec3};
use pathlight::scene::Shape;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mesh = testscene::icosphere(Vec3::ZERO, 1.0, 8, 0, false);
    let scene = testscene::scene_with(vec![Shape::Mesh(mesh)]);
    println!("{} triangles", scene.triangle_count());

    let mut rng = SplitMix64::new(1);
    let rays: Vec<Ray> = (0..200_000)
        .map(|_| {
            let o = 3.0 * rng.unit_vector();
            let target = 0.9 * rng.unit_vector();
            Ray::new(o, target - o)
        })
        .collect();
    // Occlusion: segments ending in the middle of the sphere, so every one is blocked
    // and the query must find *a* hit, not the closest.
    let shadow: Vec<Ray> = rays.iter().map(|r| Ray { tmax: 0.9, ..*r }).collect();

    let presets = [
        ("fast_build", BvhBuildParams::fast_build()),
        ("medium_build", BvhBuildParams::medium_build()),
    ];
    // Twice, interleaved, so the first build's allocation warm-up does not favour either.
    for (name, params) in presets.iter().chain(presets.iter()).copied() {
        let start = Instant::now();
        let accel = ObvhsAccel::build_with(&scene, params)?;
        let build = start.elapsed().as_secs_f64();

        let start = Instant::now();
        let hits = rays.iter().filter(|r| accel.intersect(r).is_some()).count();
        let closest = rays.len() as f64 / start.elapsed().as_secs_f64() / 1e6;

        let start = Instant::now();
        let blocked = shadow.iter().filter(|r| accel.occluded(r)).count();
        let occluded = shadow.len() as f64 / start.elapsed().as_secs_f64() / 1e6;

        println!(
            "{name:<16} build {build:.2} s   closest {closest:.2} Mray/s ({hits} hits)   \
             occluded {occluded:.2} Mray/s ({blocked} blocked)"
        );
    }
    Ok(())
}
