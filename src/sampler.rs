//! Deterministic random numbers: the stream of a sample depends only on
//! (seed, pixel, pass), and its `k`-th number is the sample's dimension `k`.
//!
//! Each (seed, pixel, pass) triple is hashed (SplitMix64 finaliser) into the state and
//! stream of a PCG32 generator (O'Neill 2014, `rand_pcg::Pcg32`). The image is therefore
//! bit-identical for any thread count and any schedule, and two backends consume
//! identical streams as long as the integrator draws in the same order — which it does,
//! because it draws the same dimensions whether or not a ray hits.
#![forbid(unsafe_code)]

use crate::math::Vec2;
use rand_core::Rng;
use rand_pcg::Pcg32;

/// SplitMix64's finaliser: a bijective 64-bit mixer.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The random stream of one pixel sample.
pub struct Sampler {
    rng: Pcg32,
}

impl Sampler {
    /// The stream for `pixel` (row-major index) in `pass`, under a user `seed`.
    pub fn new(seed: u64, pixel: u64, pass: u64) -> Self {
        let a = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
        let b = mix64(a ^ pixel.wrapping_mul(0xd6e8_feb8_6659_fd93));
        let state = mix64(b ^ pass.wrapping_mul(0xa076_1d64_78bd_642f));
        let stream = mix64(state ^ 0x2545_f491_4f6c_dd1d);
        Sampler {
            rng: Pcg32::new(state, stream),
        }
    }

    /// A uniform number in `[0, 1)` (24 random bits, so never rounds up to 1).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.rng.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// Two uniform numbers in `[0, 1)²`.
    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        let x = self.next_f32();
        Vec2::new(x, self.next_f32())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let draw = |s: &mut Sampler| (0..8).map(|_| s.next_f32()).collect::<Vec<_>>();
        let a = draw(&mut Sampler::new(1, 2, 3));
        assert_eq!(a, draw(&mut Sampler::new(1, 2, 3)));
        assert_ne!(a, draw(&mut Sampler::new(1, 2, 4)));
        assert_ne!(a, draw(&mut Sampler::new(1, 3, 3)));
        assert_ne!(a, draw(&mut Sampler::new(2, 2, 3)));
        assert!(a.iter().all(|x| (0.0..1.0).contains(x)));
    }

    #[test]
    fn mean_and_variance_are_uniform() {
        // 1e5 draws: mean 1/2 with σ = sqrt(1/12/n) ≈ 9.1e-4; test at 5σ.
        let mut s = Sampler::new(7, 0, 0);
        let n = 100_000;
        let xs: Vec<f64> = (0..n).map(|_| s.next_f32() as f64).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64;
        assert!(
            (mean - 0.5).abs() < 5.0 * (1.0f64 / 12.0 / n as f64).sqrt(),
            "{mean}"
        );
        assert!((var - 1.0 / 12.0).abs() < 2e-3, "{var}");
    }
}
