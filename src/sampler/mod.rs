//! Deterministic sample generators: the numbers of a pixel sample depend only on
//! (seed, pixel, pass) and on the order in which the integrator asks for them, never on
//! the thread or the schedule, so images are bit-identical for any thread count and any
//! split of the passes.
//!
//! One interface, [`Sampler`], with two implementations chosen by name
//! ([`SamplerKind`]):
//!
//! * [`IndependentSampler`] (`independent`) — a PCG32 stream per (seed, pixel, pass):
//!   every number independent of every other, passes independent of each other;
//! * [`SobolSampler`] (`sobol`, the default) — Owen-scrambled Sobol points, padded in
//!   dimension pairs, with the pass as the point's index (in a film of four error groups,
//!   each group's passes index a point set of their own): the passes of a pixel are
//!   stratified against each other, so the error falls faster than with independent
//!   numbers. Any prefix of the passes is a good point set (powers of two the best), so
//!   progressive rendering, `--time`, and resuming to more passes all keep working.
//!
//! Integrators draw their numbers in a fixed order per path vertex (after the pixel
//! jitter: light choice, light point, roulette, lobe choice — only at a surface with both a
//! diffuse and a glossy lobe —, BRDF direction), each
//! [`Sampler::next_1d`] / [`Sampler::next_2d`] call taking the next *dimension slot*. The
//! Sobol sampler gives every slot its own scramble, so the first vertices get well
//! stratified numbers and no two slots are correlated.
#![forbid(unsafe_code)]

mod independent;
mod sobol;

pub use independent::IndependentSampler;
pub use sobol::SobolSampler;

use crate::lanes::{Bits, F8, M8, Real};
use crate::math::Vec2;
use std::fmt;
use std::str::FromStr;

/// The numbers of one pixel sample, drawn in order.
pub trait Sampler {
    /// The sampler of sample `pass` of `pixel` (row-major index) under a user `seed`.
    fn start(seed: u64, pixel: u64, pass: u64) -> Self
    where
        Self: Sized;
    /// The next dimension: a uniform number in `[0, 1)`.
    fn next_1d(&mut self) -> f32;
    /// The next dimension pair: a uniform point in `[0, 1)²`.
    fn next_2d(&mut self) -> Vec2;
    /// [`Sampler::next_1d`] of eight samplers at once, lane `i` from `s[i]` (the same
    /// numbers, computed in lanes where the sampler can).
    #[inline(always)]
    fn next_1d_x8(s: &mut [Self; 8]) -> F8
    where
        Self: Sized,
    {
        F8::from_fn(|i| s[i].next_1d())
    }
    /// [`Sampler::next_1d`] of the samplers `s[i]` where `mask` is set (the others draw
    /// nothing; their lanes are 0).
    #[inline(always)]
    fn next_1d_x8_where(s: &mut [Self; 8], mask: M8) -> F8
    where
        Self: Sized,
    {
        F8::from_fn(|i| if mask.get(i) { s[i].next_1d() } else { 0.0 })
    }
    /// [`Sampler::next_2d`] of eight samplers at once, as [`Sampler::next_1d_x8`].
    #[inline(always)]
    fn next_2d_x8(s: &mut [Self; 8]) -> (F8, F8)
    where
        Self: Sized,
    {
        let u: [Vec2; 8] = std::array::from_fn(|i| s[i].next_2d());
        (F8::from_fn(|i| u[i].x), F8::from_fn(|i| u[i].y))
    }
}

/// Which sampler a render uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SamplerKind {
    /// Independent PCG32 streams.
    Independent,
    /// Owen-scrambled Sobol points (the default).
    #[default]
    Sobol,
}

impl SamplerKind {
    /// Every sampler.
    pub const ALL: [SamplerKind; 2] = [SamplerKind::Independent, SamplerKind::Sobol];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Independent => "independent",
            SamplerKind::Sobol => "sobol",
        }
    }
}

impl fmt::Display for SamplerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SamplerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        SamplerKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown sampler '{s}' (expected sobol or independent)"))
    }
}

/// SplitMix64's finaliser: a bijective 64-bit mixer.
#[inline]
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A 64-bit key of (seed, pixel, pass) for the independent streams, of (seed, pixel) for
/// the Sobol scrambles.
#[inline]
pub(crate) fn key(seed: u64, pixel: u64) -> u64 {
    let a = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
    mix64(a ^ pixel.wrapping_mul(0xd6e8_feb8_6659_fd93))
}

/// `u32` → `[0, 1)` from its 24 high bits (so it never rounds up to 1).
#[inline(always)]
pub(crate) fn unit_f32<B: Bits, R: Real<Bits = B>>(x: B) -> R {
    R::from_small_u32(x.shr(8)) * R::splat(1.0 / (1u32 << 24) as f32)
}
