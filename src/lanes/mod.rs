//! The lane types the shading code is written over, as Mitsuba 3's is over its `Float`:
//! one function body serves the scalar path loop (`f32`, one lane) and the wavefront's
//! 8-lane stages ([`F8`]).
//!
//! [`Real`] is a floating-point lane type, [`Bits`] the 32-bit unsigned integers of the
//! same width (bit patterns, hashes, table indices), [`Mask`] its per-lane booleans;
//! [`V3`] is a 3-vector of lanes and [`Basis`] an orthonormal frame of them. Only the
//! operations IEEE 754 rounds exactly (+, −, ×, ÷, √, comparisons, min/max, integer
//! arithmetic) are offered and nothing is fused, so an expression gives the same bits in
//! every lane of an [`F8`] as in an `f32`, compiled for any x86-64 (or other) CPU. That
//! is what keeps the wavefront's image the scalar loop's, bit for bit, whatever the
//! instruction set.
//!
//! Why not `wide`: its `f32x8` and `u32x8` choose their instructions when the crate is
//! compiled, so a portable release binary (baseline x86-64, SSE2) gets pairs of 4-wide
//! float operations and, for `u32x8` multiplies (the Sobol hashes), one scalar multiply per
//! lane. The types here are plain arrays with element-wise loops that LLVM vectorises
//! for whatever features the enclosing function is compiled with, and
//! [`with_widest_isa`] compiles the wavefront's stages a second time for AVX2, chosen at
//! run time: 8-wide on machines that have it, SSE2 elsewhere, the same bits on both.
#![deny(unsafe_code)]

mod v3;
mod x8;

pub use v3::{Basis, V3};
pub use x8::{F8, M8, U8};

use std::ops::{Add, AddAssign, BitAnd, BitOr, BitXor, Div, Mul, MulAssign, Neg, Not, Sub};

/// Lanes of an [`F8`].
pub const LANES: usize = 8;

/// Per-lane booleans.
pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// Every lane `b`.
    fn splat(b: bool) -> Self;
    /// True when any lane is set.
    fn any(self) -> bool;
}

/// Lanes of 32-bit unsigned integers, arithmetic wrapping.
pub trait Bits:
    Copy + BitAnd<Output = Self> + BitOr<Output = Self> + BitXor<Output = Self>
{
    /// The mask type of the same width.
    type Mask: Mask;
    /// Every lane `x`.
    fn splat(x: u32) -> Self;
    /// `self + o`, wrapping.
    fn wrapping_add(self, o: Self) -> Self;
    /// `self − o`, wrapping.
    fn wrapping_sub(self, o: Self) -> Self;
    /// `self · o`, wrapping.
    fn wrapping_mul(self, o: Self) -> Self;
    /// `self << k`.
    fn shl(self, k: u32) -> Self;
    /// `self >> k` (logical).
    fn shr(self, k: u32) -> Self;
    /// The bits in reverse order.
    fn reverse_bits(self) -> Self;
    /// `self == o`.
    fn eq(self, o: Self) -> Self::Mask;
    /// `t` where `m`, else `f`.
    fn select(m: Self::Mask, t: Self, f: Self) -> Self;
}

/// A floating-point lane type: `f32` (one lane) or [`F8`].
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + MulAssign
{
    /// Its masks.
    type Mask: Mask;
    /// Its integer lanes.
    type Bits: Bits<Mask = Self::Mask>;
    /// Every lane `x`.
    fn splat(x: f32) -> Self;
    /// Square root (correctly rounded).
    fn sqrt(self) -> Self;
    /// `f32::max` per lane (a NaN loses to a number).
    fn max(self, o: Self) -> Self;
    /// `f32::min` per lane.
    fn min(self, o: Self) -> Self;
    /// `f32::clamp` per lane (`lo ≤ hi`, neither NaN; a NaN stays NaN).
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        let x = Self::select(self.lt(lo), lo, self);
        Self::select(x.gt(hi), hi, x)
    }
    /// Absolute value.
    fn abs(self) -> Self;
    /// `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self ≤ o`.
    fn le(self, o: Self) -> Self::Mask;
    /// `self > o`.
    fn gt(self, o: Self) -> Self::Mask;
    /// `self ≥ o`.
    fn ge(self, o: Self) -> Self::Mask;
    /// `self == o` (false where either is NaN).
    fn eq(self, o: Self) -> Self::Mask;
    /// Neither infinite nor NaN.
    fn is_finite(self) -> Self::Mask;
    /// `t` where `m`, else `f`.
    fn select(m: Self::Mask, t: Self, f: Self) -> Self;
    /// The IEEE bit pattern.
    fn to_bits(self) -> Self::Bits;
    /// The float of a bit pattern.
    fn from_bits(b: Self::Bits) -> Self;
    /// The nearest integer (ties to even) as the bit pattern of an `i32`, for
    /// `|self| < 2^22`: one float addition of 1.5 · 2^23 (whose ulp is 1) and one integer
    /// subtraction, cheap in one lane and vectorised in eight, where the saturating
    /// `as i32` is neither. Other inputs give some other number, the same in every lane
    /// type.
    #[inline(always)]
    fn round_small(self) -> Self::Bits {
        const MAGIC: f32 = 12_582_912.0;
        (self + Self::splat(MAGIC))
            .to_bits()
            .wrapping_sub(<Self::Bits as Bits>::splat(MAGIC.to_bits()))
    }
    /// `b as f32` for `b < 2^24` (exact).
    fn from_small_u32(b: Self::Bits) -> Self;
}

impl Mask for bool {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        b
    }
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
}

impl Bits for u32 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: u32) -> Self {
        x
    }
    #[inline(always)]
    fn wrapping_add(self, o: Self) -> Self {
        u32::wrapping_add(self, o)
    }
    #[inline(always)]
    fn wrapping_sub(self, o: Self) -> Self {
        u32::wrapping_sub(self, o)
    }
    #[inline(always)]
    fn wrapping_mul(self, o: Self) -> Self {
        u32::wrapping_mul(self, o)
    }
    #[inline(always)]
    fn shl(self, k: u32) -> Self {
        self << k
    }
    #[inline(always)]
    fn shr(self, k: u32) -> Self {
        self >> k
    }
    #[inline(always)]
    fn reverse_bits(self) -> Self {
        u32::reverse_bits(self)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn select(m: bool, t: Self, f: Self) -> Self {
        if m { t } else { f }
    }
}

impl Real for f32 {
    type Mask = bool;
    type Bits = u32;
    #[inline(always)]
    fn splat(x: f32) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f32::max(self, o)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        f32::min(self, o)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f32::abs(self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    #[inline(always)]
    fn select(m: bool, t: Self, f: Self) -> Self {
        if m { t } else { f }
    }
    #[inline(always)]
    fn to_bits(self) -> u32 {
        f32::to_bits(self)
    }
    #[inline(always)]
    fn from_bits(b: u32) -> Self {
        f32::from_bits(b)
    }

    #[inline(always)]
    fn from_small_u32(b: u32) -> Self {
        b as i32 as f32
    }
}

/// Runs `f` compiled for the widest instruction set this machine has that the lane
/// types use: AVX2 where the CPU reports it, the build's baseline otherwise. The result
/// is the same bits either way (the lane types round every operation as IEEE 754 does,
/// and nothing is fused); only the speed differs.
#[inline(always)]
pub fn with_widest_isa<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            #[target_feature(enable = "avx2")]
            fn avx2<R>(f: impl FnOnce() -> R) -> R {
                f()
            }
            // SAFETY: the CPU has AVX2, checked just above.
            #[allow(unsafe_code)]
            return unsafe { avx2(f) };
        }
    }
    f()
}

#[cfg(test)]
mod tests;
