//! 3-vectors and orthonormal frames of lanes. The operations round as `glam::Vec3`'s do
//! (the same operations in the same order), so `V3<f32>` and `Vec3` give the same bits.

use super::{F8, Real};
use crate::math::Vec3;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A 3-vector whose components are lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<R> {
    pub x: R,
    pub y: R,
    pub z: R,
}

impl<R: Real> V3<R> {
    /// `(x, y, z)`.
    #[inline(always)]
    pub fn new(x: R, y: R, z: R) -> Self {
        V3 { x, y, z }
    }

    /// Every lane `v`.
    #[inline(always)]
    pub fn splat(v: Vec3) -> Self {
        V3::new(R::splat(v.x), R::splat(v.y), R::splat(v.z))
    }

    /// `x·x' + y·y' + z·z'`, summed left to right.
    #[inline(always)]
    pub fn dot(self, o: Self) -> R {
        (self.x * o.x) + (self.y * o.y) + (self.z * o.z)
    }

    /// The squared length.
    #[inline(always)]
    pub fn length_squared(self) -> R {
        self.dot(self)
    }

    /// The vector times the reciprocal of its length (as `Vec3::normalize`).
    #[inline(always)]
    pub fn normalize(self) -> Self {
        self * (R::splat(1.0) / self.dot(self).sqrt())
    }

    /// The cross product.
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        V3::new(
            self.y * o.z - o.y * self.z,
            self.z * o.x - o.z * self.x,
            self.x * o.y - o.x * self.y,
        )
    }

    /// The largest component (as `Vec3::max_element`: a NaN loses only in the first
    /// comparison's second place).
    #[inline(always)]
    pub fn max_element(self) -> R {
        let max = |a: R, b: R| R::select(a.gt(b), a, b);
        max(max(self.x, self.y), self.z)
    }

    /// `t` where `m`, else `f`, per lane.
    #[inline(always)]
    pub fn select(m: R::Mask, t: Self, f: Self) -> Self {
        V3::new(
            R::select(m, t.x, f.x),
            R::select(m, t.y, f.y),
            R::select(m, t.z, f.z),
        )
    }
}

impl V3<F8> {
    /// The lanes `f(i)`.
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> Vec3) -> Self {
        let v: [Vec3; 8] = std::array::from_fn(&mut f);
        V3::new(
            F8::from_fn(|i| v[i].x),
            F8::from_fn(|i| v[i].y),
            F8::from_fn(|i| v[i].z),
        )
    }

    /// Lane `i`.
    #[inline(always)]
    pub fn lane(self, i: usize) -> Vec3 {
        Vec3::new(self.x.0[i], self.y.0[i], self.z.0[i])
    }

    /// Lane `i` of lanes held in memory (a path array's block, a stage's results),
    /// read in place. [`V3::lane`] takes the lanes by value, which for lanes in
    /// memory copies all 24 floats before reading three (callgrind, the bundled scene:
    /// 0.6 % of its instructions where the surface stages read path weights, 1.2 %
    /// where the shadow rays are read out of the light connections); for lanes in
    /// registers it is the cheaper one (reading the extension rays out of the
    /// scattering's lanes this way cost 3.6 %, every lane by reference 2.8 %).
    #[inline(always)]
    pub fn at(&self, i: usize) -> Vec3 {
        Vec3::new(self.x.0[i], self.y.0[i], self.z.0[i])
    }
}

impl From<Vec3> for V3<f32> {
    #[inline(always)]
    fn from(v: Vec3) -> Self {
        V3::new(v.x, v.y, v.z)
    }
}

impl From<V3<f32>> for Vec3 {
    #[inline(always)]
    fn from(v: V3<f32>) -> Self {
        Vec3::new(v.x, v.y, v.z)
    }
}

impl<R: Real> Add for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        V3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl<R: Real> Sub for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl<R: Real> Mul for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        V3::new(self.x * o.x, self.y * o.y, self.z * o.z)
    }
}

impl<R: Real> Mul<R> for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: R) -> Self {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
}

impl<R: Real> Div<R> for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn div(self, s: R) -> Self {
        V3::new(self.x / s, self.y / s, self.z / s)
    }
}

impl<R: Real> Neg for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        V3::new(-self.x, -self.y, -self.z)
    }
}

/// An orthonormal basis whose `z` axis is a given unit vector, in lanes.
#[derive(Clone, Copy, Debug)]
pub struct Basis<R> {
    pub x: V3<R>,
    pub y: V3<R>,
    pub z: V3<R>,
}

impl<R: Real> Basis<R> {
    /// The frame around the unit vector `n` (Duff et al., "Building an Orthonormal Basis,
    /// Revisited", 2017: branchless and continuous except at one sign flip).
    #[inline(always)]
    pub fn from_z(n: V3<R>) -> Self {
        // copysign(1, n.z): the sign bit of n.z on 1.0.
        let sign = R::from_bits(
            R::splat(1.0).to_bits() | (n.z.to_bits() & <R::Bits as super::Bits>::splat(1 << 31)),
        );
        let a = R::splat(-1.0) / (sign + n.z);
        let b = n.x * n.y * a;
        let x = V3::new(R::splat(1.0) + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let y = V3::new(b, sign + n.y * n.y * a, -n.y);
        Basis { x, y, z: n }
    }

    /// Local coordinates → world.
    #[inline(always)]
    pub fn to_world(&self, v: V3<R>) -> V3<R> {
        self.x * v.x + self.y * v.y + self.z * v.z
    }

    /// World → local coordinates.
    #[inline(always)]
    pub fn to_local(&self, v: V3<R>) -> V3<R> {
        V3::new(v.dot(self.x), v.dot(self.y), v.dot(self.z))
    }
}
