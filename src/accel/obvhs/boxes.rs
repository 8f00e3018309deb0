//! The primitive boxes obvhs builds from: padded for its node test, and made distinct.

use crate::math::Vec3;
use glam::Vec3A;
use obvhs::aabb::Aabb;

/// Primitive boxes grow by this fraction of their reach (see [`pad_boxes`]).
pub const BOX_PAD: f32 = 1.0 / (1 << 16) as f32;

/// Boxes also grow along their longest side by up to this fraction of it, by a hash of
/// their index: it breaks the exact ties that identical boxes give obvhs's PLOC builder
/// (see [`pad_boxes`]).
pub const TIE_BREAK: f32 = 1.0 / (1 << 10) as f32;

/// Grows the primitive boxes before the build, for two reasons.
///
/// **Rays in a box's boundary plane.** obvhs clamps reciprocal directions to
/// `±1/f32::EPSILON`, so a ray whose direction has a (near-)zero component and that runs
/// a distance `δ` inside a box's face leaves that box's slab at `t = δ·2^23`, however
/// far the box really reaches (an axis-aligned camera's centre row, a ray along a wall).
/// A pad `p` keeps the slab valid to `t ≥ p·2^23`. Box `i` gets
/// `p = BOX_PAD · max(mᵢ, |eye|, m_median)` (`m` = largest coordinate magnitude, `|eye|`
/// = the camera's): `p·2^23 = 128 × that`, beyond the length of any camera ray to the box
/// (at most √3·(mᵢ + |eye|)) and of any ray from within 128 × the median magnitude of the
/// origin. Padding every box by the scene's *largest* magnitude instead made one
/// far-away primitive (a sphere at 4e15) pad every small box near the origin into the
/// same huge box: the tree degenerated and its build took seconds for 1000 boxes and
/// overflowed the stack for 4000 (a `scene_build` fuzz finding).
///
/// **Identical boxes.** obvhs's PLOC merges mutual nearest neighbours and breaks cost
/// ties towards the right, so a run of identical boxes (a mesh with duplicated
/// triangles) merges one pair per sweep: quadratic time and a chain as deep as the run
/// (100,000 duplicates overflowed the stack). Each box also grows along its longest axis
/// by a pseudo-random fraction below [`TIE_BREAK`] of that length, which makes the pair
/// costs distinct. Only along the longest axis: growing every axis thickened large flat
/// boxes (a floor) by ~1/1000 of their width and cost obvhs 4–5 % of its ray rate on the
/// test scene.
pub fn pad_boxes(aabbs: &mut [Aabb], eye: Vec3) {
    let magnitude = |b: &Aabb| b.min.abs().max(b.max.abs()).max_element();
    // The median of at most 65,536 evenly spaced boxes: no n-sized buffer beside the boxes.
    let stride = aabbs.len().div_ceil(1 << 16);
    let mut m: Vec<f32> = aabbs.iter().step_by(stride).map(magnitude).collect();
    let mid = m.len() / 2;
    let median = *m.select_nth_unstable_by(mid, f32::total_cmp).1;
    drop(m);
    let eye = eye.abs().max_element();
    for (i, b) in aabbs.iter_mut().enumerate() {
        let reach = magnitude(b).max(eye).max(median);
        let extent = b.max - b.min;
        let longest = extent.max_element();
        let along = Vec3A::select(extent.cmpeq(Vec3A::splat(longest)), Vec3A::ONE, Vec3A::ZERO);
        // With ties (a cube), every longest axis grows: still distinct, still conservative.
        let grow = TIE_BREAK * longest * unit_hash(i as u32) * along;
        let pad = Vec3A::splat(BOX_PAD * reach) + grow;
        *b = Aabb::new(b.min - pad, b.max + pad);
    }
}

/// A deterministic value in `[0, 1)` for `i` (a 32-bit integer hash, Wellons' lowbias32).
fn unit_hash(i: u32) -> f32 {
    let mut x = i;
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    (x >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box(lo: Vec3) -> Aabb {
        Aabb::new(lo.into(), (lo + Vec3::ONE).into())
    }

    #[test]
    fn a_far_primitive_does_not_pad_the_others() {
        // 1000 unit boxes within 100 of the origin and one 4e15 away: padding by the
        // largest magnitude made every small box ~1e11 wide.
        let mut aabbs: Vec<Aabb> = (0..1000)
            .map(|i| {
                unit_box(Vec3::new((i % 10) as f32, (i / 10 % 10) as f32, (i / 100) as f32) * 10.0)
            })
            .collect();
        aabbs.push(unit_box(Vec3::new(0.0, 0.0, 4e15)));
        let before = aabbs.clone();
        pad_boxes(&mut aabbs, Vec3::new(0.0, 0.0, 5.0));
        for (b, a) in before.iter().zip(&aabbs).take(1000) {
            assert!(a.min.cmple(b.min).all() && a.max.cmpge(b.max).all());
            let grown = (a.max - a.min).max_element() - 1.0;
            assert!(grown < 0.01, "{b:?} → {a:?}");
        }
        // The far box itself is padded by its own reach.
        let far = aabbs[1000];
        assert!((far.max - far.min).max_element() >= 2.0 * BOX_PAD * 4e15);
    }

    #[test]
    fn identical_boxes_become_distinct() {
        let mut aabbs = vec![unit_box(Vec3::ZERO); 1000];
        pad_boxes(&mut aabbs, Vec3::splat(5.0));
        let mut widths: Vec<f32> = aabbs.iter().map(|b| b.max.x - b.min.x).collect();
        widths.sort_by(f32::total_cmp);
        widths.dedup();
        // Hash collisions in 2^24 buckets are rare; f32 rounding of the width merges more.
        assert!(widths.len() > 900, "{} distinct widths", widths.len());
        for b in &aabbs {
            assert!(b.min.cmple(Vec3A::ZERO).all() && b.max.cmpge(Vec3A::ONE).all());
            assert!((b.max - b.min).max_element() <= 1.0 + 2.0 * (TIE_BREAK + 6.0 * BOX_PAD));
        }
    }
}
