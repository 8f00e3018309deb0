//! The lanes give the scalar bits: every operation of an [`F8`] lane equals the `f32`
//! one, on awkward inputs (signed zeros, subnormals, infinities, NaN, huge values).

use super::*;
use crate::math::{Vec3, offset_ray_origin_lanes, sin_cos_2pi};

/// Awkward and ordinary floats, eight at a time.
fn inputs() -> Vec<[f32; 8]> {
    let special = [
        0.0,
        -0.0,
        1e-40,
        -1e-40,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        3.0e38,
        -2.5,
        0.999_999_9,
        1.0,
        1.0 / 32.0,
        -1.0 / 32.0,
        0.031_25,
        123.456,
        -7e5,
    ];
    let mut state = 0x1234_5678u32;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        f32::from_bits((state & 0x3fff_ffff) | 0x3800_0000)
            * if state & 1 == 0 { 1.0 } else { -1.0 }
    };
    let mut out = vec![
        std::array::from_fn(|i| special[i]),
        std::array::from_fn(|i| special[i + 8]),
    ];
    for _ in 0..64 {
        out.push(std::array::from_fn(|_| next()));
    }
    out
}

/// A lane result and the scalar operation it must equal.
type Case = (F8, fn(f32, f32) -> f32);

fn same(a: f32, b: f32) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

#[test]
fn eight_lanes_round_as_one() {
    let all = inputs();
    for a in &all {
        for b in all.iter().take(8) {
            let (x, y) = (F8(*a), F8(*b));
            let ops: [Case; 7] = [
                (x + y, |a, b| a + b),
                (x - y, |a, b| a - b),
                (x * y, |a, b| a * b),
                (x / y, |a, b| a / b),
                (x.max(y), |a, b| Real::max(a, b)),
                (x.min(y), |a, b| Real::min(a, b)),
                (x.sqrt(), |a, _| a.sqrt()),
            ];
            for (k, (lanes, op)) in ops.iter().enumerate() {
                for i in 0..8 {
                    assert!(
                        same(lanes.0[i], op(a[i], b[i])),
                        "op {k} lane {i}: {} {}",
                        a[i],
                        b[i]
                    );
                }
            }
            for i in 0..8 {
                assert_eq!(x.lt(y).get(i), a[i] < b[i]);
                assert_eq!(x.ge(y).get(i), a[i] >= b[i]);
                assert_eq!(x.is_finite().get(i), a[i].is_finite());
                assert_eq!(x.round_small().0[i], a[i].round_small());
                if a[i].abs() < (1 << 22) as f32 {
                    let nearest = a[i].round_ties_even() as i32 as u32;
                    assert_eq!(x.round_small().0[i], nearest, "{}", a[i]);
                }
            }
        }
    }
}

#[test]
fn vector_helpers_give_the_scalar_bits() {
    let all = inputs();
    for w in all.windows(3).skip(2) {
        let v = V3::new(F8(w[0]), F8(w[1]), F8(w[2]));
        let u = V3::new(F8(w[2]), F8(w[0]), F8(w[1]));
        let unit = F8::from_fn(|i| w[0][i].abs().fract());
        let (s8, c8) = sin_cos_2pi(unit);
        let o8 = offset_ray_origin_lanes(v, u.normalize());
        let b8 = Basis::from_z(v.normalize());
        for i in 0..8 {
            let (vs, us) = (v.lane(i), u.lane(i));
            let (s, c) = sin_cos_2pi(unit.0[i]);
            assert!(same(s8.0[i], s) && same(c8.0[i], c));
            // Independent scalar references, written with glam: the offset (its ULP
            // count rounded to nearest) and Duff et al.'s frame.
            let o = reference_offset(vs, us.normalize());
            let (fx, fy) = reference_frame(vs.normalize());
            for (l, r) in [
                (o8.lane(i), o),
                (b8.x.lane(i), fx),
                (b8.y.lane(i), fy),
                ((v.cross(u)).lane(i), vs.cross(us)),
                (v.normalize().lane(i), vs.normalize()),
            ] {
                assert!(
                    same(l.x, r.x) && same(l.y, r.y) && same(l.z, r.z),
                    "{l} vs {r}"
                );
            }
            assert!(same(v.dot(u).0[i], vs.dot(us)));
            assert!(same(v.max_element().0[i], vs.max_element()));
        }
    }
}

/// The Wächter–Binder offset of `p` along unit `n`, the ULP count rounded to nearest.
fn reference_offset(p: Vec3, n: Vec3) -> Vec3 {
    let bump = |c: f32, n: f32| {
        let o = (256.0 * n).round_ties_even() as i32;
        let bits = c.to_bits() as i32;
        let moved = f32::from_bits(if c < 0.0 {
            bits.wrapping_sub(o)
        } else {
            bits.wrapping_add(o)
        } as u32);
        if c.abs() < 1.0 / 32.0 {
            c + n / 65536.0
        } else {
            moved
        }
    };
    Vec3::new(bump(p.x, n.x), bump(p.y, n.y), bump(p.z, n.z))
}

/// The x and y axes of Duff et al.'s frame about unit `n`.
fn reference_frame(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}
