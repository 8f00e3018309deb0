//! Independent random numbers: each (seed, pixel, pass) triple is hashed (SplitMix64
//! finaliser) into the state and stream of a PCG32 generator (O'Neill 2014,
//! `rand_pcg::Pcg32`).

use super::{Sampler, key, mix64, unit_f32};
use crate::math::Vec2;
use rand_core::Rng;
use rand_pcg::Pcg32;

/// The random stream of one pixel sample; its `k`-th number is the sample's dimension `k`.
pub struct IndependentSampler {
    rng: Pcg32,
}

impl IndependentSampler {
    /// The stream for `pixel` (row-major index) in `pass`, under a user `seed`.
    pub fn new(seed: u64, pixel: u64, pass: u64) -> Self {
        let state = mix64(key(seed, pixel) ^ pass.wrapping_mul(0xa076_1d64_78bd_642f));
        let stream = mix64(state ^ 0x2545_f491_4f6c_dd1d);
        IndependentSampler {
            rng: Pcg32::new(state, stream),
        }
    }
}

impl Sampler for IndependentSampler {
    fn start(seed: u64, pixel: u64, pass: u64) -> Self {
        Self::new(seed, pixel, pass)
    }

    #[inline]
    fn next_1d(&mut self) -> f32 {
        unit_f32(self.rng.next_u32())
    }

    #[inline]
    fn next_2d(&mut self) -> Vec2 {
        let x = self.next_1d();
        Vec2::new(x, self.next_1d())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let draw = |s: &mut IndependentSampler| (0..8).map(|_| s.next_1d()).collect::<Vec<_>>();
        let a = draw(&mut IndependentSampler::new(1, 2, 3));
        assert_eq!(a, draw(&mut IndependentSampler::new(1, 2, 3)));
        assert_ne!(a, draw(&mut IndependentSampler::new(1, 2, 4)));
        assert_ne!(a, draw(&mut IndependentSampler::new(1, 3, 3)));
        assert_ne!(a, draw(&mut IndependentSampler::new(2, 2, 3)));
        assert!(a.iter().all(|x| (0.0..1.0).contains(x)));
    }

    #[test]
    fn mean_and_variance_are_uniform() {
        // 1e5 draws: mean 1/2 with σ = sqrt(1/12/n) ≈ 9.1e-4; test at 5σ.
        let mut s = IndependentSampler::new(7, 0, 0);
        let n = 100_000;
        let xs: Vec<f64> = (0..n).map(|_| s.next_1d() as f64).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64;
        assert!(
            (mean - 0.5).abs() < 5.0 * (1.0f64 / 12.0 / n as f64).sqrt(),
            "{mean}"
        );
        assert!((var - 1.0 / 12.0).abs() < 2e-3, "{var}");
    }
}
