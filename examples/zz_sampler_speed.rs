use pathlight::sampler::{IndependentSampler, Sampler, SobolSampler};
use std::hint::black_box;
use std::time::Instant;
fn run<S: Sampler>(name: &str) {
    let t = Instant::now();
    let mut acc = 0.0f32;
    for px in 0..200_000u64 {
        let mut s = S::start(1, px, 7);
        for _ in 0..10 {
            let v = s.next_2d();
            acc += v.x + v.y + s.next_1d();
        }
    }
    black_box(acc);
    println!(
        "{name}: {:.2} ns per (2d+1d)",
        t.elapsed().as_secs_f64() * 1e9 / 2e6
    );
}
fn main() {
    for _ in 0..3 {
        run::<IndependentSampler>("independent");
        run::<SobolSampler>("sobol");
    }
}
