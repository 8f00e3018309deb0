//! Owen-scrambled Sobol points, padded in dimension pairs (Burley 2020, "Practical
//! Hash-based Owen Scrambling").
//!
//! Every dimension slot of a pixel sample (one [`Sampler::next_1d`] or
//! [`Sampler::next_2d`] call) takes a point of its own randomised copy of the first two
//! Sobol dimensions — with one error group (the default) point `pass` of the pixel's copy,
//! with `K` groups point `pass div K` of the copy of group `pass mod K` (see
//! [`SobolSampler`]):
//!
//! 1. the index is shuffled by a nested uniform scramble of its bits (each bit flipped
//!    by a hash of the bits above it), so any aligned block of 2^k passes maps to an
//!    aligned block of 2^k Sobol indices — the first 2^k passes still form a (0, k, 2)-net
//!    — while different slots visit the points in unrelated orders, which decorrelates
//!    the slots from each other;
//! 2. the point's coordinates (dimension 0 is the bit-reversed index, dimension 1 a
//!    product with the Pascal matrix over GF(2)) are each Owen-scrambled with their own
//!    seed, which keeps the net and makes every point uniform on `[0, 1)²`.
//!
//! Both scrambles are Laine–Karras style hashes (the constants of Vegdahl 2021, "Building
//! a better LK hash"); the seeds of a slot come from a hash of (seed, pixel) and a cheap
//! multiply-xorshift round with the slot number. A 1-D draw is the first coordinate of
//! its slot's 2-D point (a scrambled van der Corput sequence in shuffled order). The
//! index is bit-reversed once per sample and reversals that cancel are left out;
//! dimension 1 is five shift-mask-XOR steps (`sobol_dim1_reversed`). A 2-D draw costs one
//! 64-bit hash, three LK hashes and three bit reversals — no loops, no tables, no
//! allocation.

use super::{Sampler, key, unit_f32};
use crate::lanes::{Bits, F8, U8};
use crate::math::Vec2;

/// The Sobol sampler of one pixel sample, for a film whose passes are dealt to `GROUPS`
/// error groups ([`crate::film::ErrorGroups`]: 1, the default, or 4).
///
/// Pass `p` belongs to group `p mod GROUPS`, and each group is its own randomised point
/// set: its scrambles are keyed by (seed, pixel, group) and its `k`-th pass takes point
/// `k` (`p div GROUPS`; points past 2^32 wrap around). With four groups their means are
/// independent, which the film's error estimate needs, and each keeps the stratification
/// of its points; with one, all passes run through one point set, which stratifies them
/// best.
pub struct SobolSampler<const GROUPS: u64 = 1> {
    /// Hash of (seed, pixel).
    key: u64,
    /// The point's index (the pass), bit-reversed.
    rindex: u32,
    /// The next dimension slot.
    slot: u32,
}

impl SobolSampler {
    /// The sample for `pixel` (row-major index) in `pass`, under a user `seed`, in a film
    /// of one error group (for `K` groups: `SobolSampler::<K>::start`).
    pub fn new(seed: u64, pixel: u64, pass: u64) -> Self {
        Self::start(seed, pixel, pass)
    }
}

impl<const GROUPS: u64> SobolSampler<GROUPS> {
    /// The sample for `pixel` in `pass` under `seed`: group `pass mod GROUPS`'s scrambles,
    /// keyed by (seed, pixel · GROUPS + group), and its point `pass div GROUPS`.
    #[inline]
    fn keyed(seed: u64, pixel: u64, pass: u64) -> Self {
        const { assert!(GROUPS == 1 || GROUPS == 4, "a film has 1 or 4 error groups") };
        SobolSampler {
            key: key(seed, pixel.wrapping_mul(GROUPS) + pass % GROUPS),
            rindex: ((pass / GROUPS) as u32).reverse_bits(),
            slot: 0,
        }
    }

    /// The next slot's three 32-bit seeds: index shuffle, x scramble, y scramble.
    #[inline]
    fn next_seeds(&mut self) -> (u32, u32, u32) {
        // `key` is already a full hash of (seed, pixel); one multiply-xorshift round
        // spreads the slot number over all 64 bits, a second multiply gives the third seed.
        let mut h = self.key ^ u64::from(self.slot).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        h = (h ^ (h >> 32)).wrapping_mul(0xd6e8_feb8_6659_fd93);
        h ^= h >> 32;
        self.slot = self.slot.wrapping_add(1);
        let y = (h.wrapping_mul(0xa076_1d64_78bd_642f) >> 32) as u32;
        (h as u32, (h >> 32) as u32, y)
    }
}

impl<const GROUPS: u64> Sampler for SobolSampler<GROUPS> {
    fn start(seed: u64, pixel: u64, pass: u64) -> Self {
        Self::keyed(seed, pixel, pass)
    }

    #[inline]
    fn next_1d(&mut self) -> f32 {
        let (s_index, s_x, _) = self.next_seeds();
        point_1d(self.rindex, s_index, s_x)
    }

    #[inline]
    fn next_2d(&mut self) -> Vec2 {
        let (s_index, s_x, s_y) = self.next_seeds();
        let (x, y) = point_2d(self.rindex, s_index, s_x, s_y);
        Vec2::new(x, y)
    }

    #[inline(always)]
    fn next_1d_x8(s: &mut [Self; 8]) -> F8 {
        let seeds: [(u32, u32, u32); 8] = std::array::from_fn(|i| s[i].next_seeds());
        point_1d(
            U8::from_fn(|i| s[i].rindex),
            U8::from_fn(|i| seeds[i].0),
            U8::from_fn(|i| seeds[i].1),
        )
    }

    #[inline(always)]
    fn next_2d_x8(s: &mut [Self; 8]) -> (F8, F8) {
        let seeds: [(u32, u32, u32); 8] = std::array::from_fn(|i| s[i].next_seeds());
        point_2d(
            U8::from_fn(|i| s[i].rindex),
            U8::from_fn(|i| seeds[i].0),
            U8::from_fn(|i| seeds[i].1),
            U8::from_fn(|i| seeds[i].2),
        )
    }
}

/// The 1-D draw of the point whose reversed index is `rindex`, under a slot's index
/// shuffle and x scramble: in lanes, one per sampler.
#[inline(always)]
fn point_1d<B: Bits, R: crate::lanes::Real<Bits = B>>(rindex: B, s_index: B, s_x: B) -> R {
    let i = shuffle_reversed(rindex, s_index);
    unit_f32(owen_dim0(i, s_x))
}

/// The 2-D draw of the point whose reversed index is `rindex`, under a slot's seeds.
#[inline(always)]
fn point_2d<B: Bits, R: crate::lanes::Real<Bits = B>>(
    rindex: B,
    s_index: B,
    s_x: B,
    s_y: B,
) -> (R, R) {
    let i = shuffle_reversed(rindex, s_index);
    (
        unit_f32(owen_dim0(i, s_x)),
        unit_f32(laine_karras(sobol_dim1_reversed(i), s_y).reverse_bits()),
    )
}

/// Laine–Karras permutation: a bijection on `u32` in which bit `k` of the result depends
/// only on bits `0..=k` of `x` (and on the seed).
#[inline(always)]
fn laine_karras<B: Bits>(mut x: B, seed: B) -> B {
    x = x ^ x.wrapping_mul(B::splat(0x3d20_adea));
    x = x.wrapping_add(seed);
    x = x.wrapping_mul(seed.shr(16) | B::splat(1));
    x = x ^ x.wrapping_mul(B::splat(0x0552_6c56));
    x = x ^ x.wrapping_mul(B::splat(0x53a2_2864));
    x
}

/// Owen scramble of a 0.32 fixed-point coordinate: each digit flipped by a hash of the
/// digits before it.
#[cfg(test)]
fn owen(x: u32, seed: u32) -> u32 {
    laine_karras(x.reverse_bits(), seed).reverse_bits()
}

/// Nested uniform shuffle of an index: bit `k` flipped by a hash of bits `k+1..`, so
/// aligned blocks of 2^m indices map onto aligned blocks of 2^m indices.
#[cfg(test)]
fn shuffle(i: u32, seed: u32) -> u32 {
    owen(i, seed)
}

/// The nested uniform shuffle (`shuffle`, the tests' reference) of the index whose bit
/// reversal is `rindex` (precomputed once per sample).
#[inline(always)]
fn shuffle_reversed<B: Bits>(rindex: B, seed: B) -> B {
    laine_karras(rindex, seed).reverse_bits()
}

/// Owen-scrambled Sobol dimension 0 of index `i`: `owen(reverse(i))`, with the two
/// reversals cancelled.
#[inline(always)]
fn owen_dim0<B: Bits>(i: B, seed: B) -> B {
    laine_karras(i, seed).reverse_bits()
}

/// Generator matrix columns of Sobol dimension 1 (primitive polynomial x + 1): the
/// Pascal matrix mod 2, `v_0 = 2^31`, `v_k = v_{k−1} ^ (v_{k−1} >> 1)` (the tests'
/// definition of the dimension).
#[cfg(test)]
const fn dim1_directions() -> [u32; 32] {
    let mut v = [0u32; 32];
    v[0] = 1 << 31;
    let mut k = 1;
    while k < 32 {
        v[k] = v[k - 1] ^ (v[k - 1] >> 1);
        k += 1;
    }
    v
}

/// Sobol dimension 1 of point `i`, as 0.32 fixed point.
#[cfg(test)]
fn sobol_dim1(i: u32) -> u32 {
    sobol_dim1_reversed(i).reverse_bits()
}

/// Sobol dimension 1 of point `i`, bit-reversed (what the Owen scramble hashes).
///
/// Column `k` of the Pascal matrix has bit `31 − j` set where `C(k, j)` is odd, which by
/// Lucas's theorem is where the bits of `j` are a subset of those of `k`. So bit `j` of
/// the reversed result is the XOR of the index bits `i_k` over every `k` whose bits
/// contain `j`'s: a superset sum over the five bits of a bit position, done one position
/// bit at a time (bits whose position has bit `d` clear take the bit `2^d` above them).
/// Five shifts, masks and XORs, in lanes, instead of four table look-ups per lane.
#[inline(always)]
fn sobol_dim1_reversed<B: Bits>(i: B) -> B {
    let mut x = i;
    for (d, mask) in [
        0x5555_5555,
        0x3333_3333,
        0x0f0f_0f0f,
        0x00ff_00ff,
        0x0000_ffff,
    ]
    .into_iter()
    .enumerate()
    {
        x = x ^ (x.shr(1 << d) & B::splat(mask));
    }
    x
}

#[cfg(test)]
mod tests;
