//! Eight lanes as arrays: [`F8`] (`f32`), [`U8`] (`u32`), [`M8`] (masks, all ones or
//! all zeros per lane). Every operation is an element-wise loop over the array, the
//! scalar operation per element, which LLVM turns into one vector instruction (or two
//! for SSE2) for the instruction set the caller is compiled with.

use super::{Bits, Mask, Real};
use std::array::from_fn;
use std::ops::{Add, AddAssign, BitAnd, BitOr, BitXor, Div, Mul, MulAssign, Neg, Not, Sub};

/// Eight `f32` lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct F8(pub [f32; 8]);

/// Eight `u32` lanes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct U8(pub [u32; 8]);

/// Eight lane masks: `!0` where true, `0` where false.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct M8(pub [u32; 8]);

impl M8 {
    /// Lane `i`.
    #[inline(always)]
    pub fn get(self, i: usize) -> bool {
        self.0[i] != 0
    }

    /// The lanes set.
    #[inline(always)]
    pub fn count(self) -> u32 {
        self.0.iter().map(|&m| m & 1).sum()
    }

    /// The mask of `f(i)` for each lane `i`.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> bool) -> Self {
        let mut f = f;
        M8(from_fn(|i| if f(i) { !0 } else { 0 }))
    }
}

impl F8 {
    /// The lanes `f(i)`.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f32) -> Self {
        F8(from_fn(f))
    }
}

impl U8 {
    /// The lanes `f(i)`.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> u32) -> Self {
        U8(from_fn(f))
    }
}

macro_rules! lanewise {
    ($t:ident, $tr:ident, $f:ident, $op:tt) => {
        impl $tr for $t {
            type Output = $t;
            #[inline(always)]
            fn $f(self, o: $t) -> $t {
                $t(from_fn(|i| self.0[i] $op o.0[i]))
            }
        }
    };
}

lanewise!(F8, Add, add, +);
lanewise!(F8, Sub, sub, -);
lanewise!(F8, Mul, mul, *);
lanewise!(F8, Div, div, /);
lanewise!(U8, BitAnd, bitand, &);
lanewise!(U8, BitOr, bitor, |);
lanewise!(U8, BitXor, bitxor, ^);
lanewise!(M8, BitAnd, bitand, &);
lanewise!(M8, BitOr, bitor, |);

impl Neg for F8 {
    type Output = F8;
    #[inline(always)]
    fn neg(self) -> F8 {
        F8(from_fn(|i| -self.0[i]))
    }
}

impl AddAssign for F8 {
    #[inline(always)]
    fn add_assign(&mut self, o: F8) {
        *self = *self + o;
    }
}

impl MulAssign for F8 {
    #[inline(always)]
    fn mul_assign(&mut self, o: F8) {
        *self = *self * o;
    }
}

impl Not for M8 {
    type Output = M8;
    #[inline(always)]
    fn not(self) -> M8 {
        M8(from_fn(|i| !self.0[i]))
    }
}

impl Mask for M8 {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        M8([if b { !0 } else { 0 }; 8])
    }
    #[inline(always)]
    fn any(self) -> bool {
        self.0.iter().fold(0, |a, &m| a | m) != 0
    }
}

/// The mask of `f(a_i, b_i)` per lane.
#[inline(always)]
fn compare(a: F8, b: F8, f: impl Fn(f32, f32) -> bool) -> M8 {
    M8(from_fn(|i| if f(a.0[i], b.0[i]) { !0 } else { 0 }))
}

impl Bits for U8 {
    type Mask = M8;
    #[inline(always)]
    fn splat(x: u32) -> Self {
        U8([x; 8])
    }
    #[inline(always)]
    fn wrapping_add(self, o: Self) -> Self {
        U8(from_fn(|i| self.0[i].wrapping_add(o.0[i])))
    }
    #[inline(always)]
    fn wrapping_sub(self, o: Self) -> Self {
        U8(from_fn(|i| self.0[i].wrapping_sub(o.0[i])))
    }
    #[inline(always)]
    fn wrapping_mul(self, o: Self) -> Self {
        U8(from_fn(|i| self.0[i].wrapping_mul(o.0[i])))
    }
    #[inline(always)]
    fn shl(self, k: u32) -> Self {
        U8(from_fn(|i| self.0[i] << k))
    }
    #[inline(always)]
    fn shr(self, k: u32) -> Self {
        U8(from_fn(|i| self.0[i] >> k))
    }
    #[inline(always)]
    fn reverse_bits(self) -> Self {
        U8(from_fn(|i| self.0[i].reverse_bits()))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> M8 {
        M8(from_fn(|i| if self.0[i] == o.0[i] { !0 } else { 0 }))
    }
    #[inline(always)]
    fn select(m: M8, t: Self, f: Self) -> Self {
        U8(from_fn(|i| (t.0[i] & m.0[i]) | (f.0[i] & !m.0[i])))
    }
}

impl Real for F8 {
    type Mask = M8;
    type Bits = U8;
    #[inline(always)]
    fn splat(x: f32) -> Self {
        F8([x; 8])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F8(from_fn(|i| self.0[i].sqrt()))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F8(from_fn(|i| self.0[i].max(o.0[i])))
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        F8(from_fn(|i| self.0[i].min(o.0[i])))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F8(from_fn(|i| self.0[i].abs()))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M8 {
        compare(self, o, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> M8 {
        compare(self, o, |a, b| a <= b)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M8 {
        compare(self, o, |a, b| a > b)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> M8 {
        compare(self, o, |a, b| a >= b)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> M8 {
        compare(self, o, |a, b| a == b)
    }
    #[inline(always)]
    fn is_finite(self) -> M8 {
        // Finite: the exponent is not all ones.
        M8(from_fn(|i| {
            if self.0[i].to_bits() & 0x7f80_0000 != 0x7f80_0000 {
                !0
            } else {
                0
            }
        }))
    }
    #[inline(always)]
    fn select(m: M8, t: Self, f: Self) -> Self {
        F8::from_bits(U8::select(m, t.to_bits(), f.to_bits()))
    }
    #[inline(always)]
    fn to_bits(self) -> U8 {
        U8(from_fn(|i| self.0[i].to_bits()))
    }
    #[inline(always)]
    fn from_bits(b: U8) -> Self {
        F8(from_fn(|i| f32::from_bits(b.0[i])))
    }

    #[inline(always)]
    fn from_small_u32(b: U8) -> Self {
        F8(from_fn(|i| b.0[i] as i32 as f32))
    }
}
