//! Exact ray intersection with the analytic primitives (spheres, capped cylinders) and
//! with triangles. Spheres and cylinders are shared by every backend (Embree calls them
//! from its user geometries), so they resolve with the same arithmetic everywhere;
//! triangles use the watertight test of Woop, Benthin and Wald here (brute force and
//! obvhs), and Embree's own watertight test there.
//!
//! Every function returns the smallest `t` in `[tmin, tmax)`. Spheres and cylinders are
//! written once over the lane types ([`sphere_lanes`], [`PreparedCylinder::hit_lanes`]):
//! one ray is the one-lane case, and a packet's eight rays in lanes round as one does.
#![forbid(unsafe_code)]

use crate::lanes::{Bits, Mask, Real, V3};
use crate::math::{Ray, Vec3};
use crate::scene::{Cylinder, CylinderPart, Sphere};

/// Ray–sphere intersection.
///
/// Uses the numerically robust form of "Precision Improvements for Ray/Sphere
/// Intersection" (Haines et al., Ray Tracing Gems, ch. 7): the discriminant is computed
/// from the perpendicular distance to the centre, and the far root from the near one, so
/// tiny spheres far from the origin and rays starting on the surface stay accurate.
pub fn intersect_sphere(ray: &Ray, s: &Sphere) -> Option<f32> {
    let (hit, t) = sphere_lanes(RayLanes::from(ray), s);
    hit.then_some(t)
}

/// Rays in lanes (one per lane, `f32` for one): origin, direction and `[tmin, tmax)`.
#[derive(Clone, Copy, Debug)]
pub struct RayLanes<R> {
    pub origin: V3<R>,
    pub dir: V3<R>,
    pub tmin: R,
    pub tmax: R,
}

impl From<&Ray> for RayLanes<f32> {
    #[inline(always)]
    fn from(r: &Ray) -> Self {
        RayLanes {
            origin: r.origin.into(),
            dir: r.dir.into(),
            tmin: r.tmin,
            tmax: r.tmax,
        }
    }
}

/// [`intersect_sphere`] in lanes: where each lane's ray hits, and its `t` there (any
/// value elsewhere). Every lane rounds as the one-lane case does (the same operations in
/// the same order), so a ray gets the same bits whichever lanes it is traced in.
#[inline(always)]
pub fn sphere_lanes<R: Real>(ray: RayLanes<R>, s: &Sphere) -> (R::Mask, R) {
    let d = ray.dir;
    let a = d.dot(d);
    let f = ray.origin - V3::splat(s.center);
    let b = -f.dot(d); // half of −b in the usual notation
    let r2 = R::splat(s.radius * s.radius);
    // |f − (f·d/a) d|² without cancellation.
    let perp = f + d * (b / a);
    let disc = r2 - perp.dot(perp);
    // A NaN discriminant is no hit.
    let real = disc.ge(R::splat(0.0));
    let c = f.dot(f) - r2;
    let q = b + signum(b) * (a * disc).sqrt();
    let zero = q.eq(R::splat(0.0));
    let t0 = R::select(zero, R::splat(0.0), c / q);
    let t1 = R::select(zero, R::splat(0.0), q / a);
    let ordered = t0.le(t1);
    let (t0, t1) = (R::select(ordered, t0, t1), R::select(ordered, t1, t0));
    let in0 = t0.ge(ray.tmin) & t0.lt(ray.tmax);
    let in1 = t1.ge(ray.tmin) & t1.lt(ray.tmax);
    (real & (in0 | in1), R::select(in0, t0, t1))
}

/// `f32::signum` per lane: ±1 with the sign of `x` (of a zero too), NaN for NaN.
#[inline(always)]
fn signum<R: Real>(x: R) -> R {
    let one =
        R::from_bits((x.to_bits() & R::Bits::splat(0x8000_0000)) | R::Bits::splat(1f32.to_bits()));
    R::select(x.eq(x), one, x)
}

/// Ray–capped-cylinder intersection: the side and the two end disks.
/// Returns `t` and the part hit.
pub fn intersect_cylinder(ray: &Ray, c: &Cylinder) -> Option<(f32, CylinderPart)> {
    PreparedCylinder::new(c).intersect(ray)
}

/// A cylinder with its unit axis and length computed once, for backends that test it
/// against many rays: [`PreparedCylinder::intersect`] is [`intersect_cylinder`] without
/// the square root and divisions of the axis (the same values, so the same bits).
#[derive(Clone, Copy, Debug)]
pub struct PreparedCylinder {
    base: Vec3,
    radius: f32,
    /// `|axis|`.
    len: f32,
    /// `axis / |axis|`.
    a: Vec3,
}

impl PreparedCylinder {
    /// `c` with its axis length and direction.
    pub fn new(c: &Cylinder) -> Self {
        let len = c.axis.length();
        PreparedCylinder {
            base: c.base,
            radius: c.radius,
            len,
            a: c.axis / len,
        }
    }

    /// [`intersect_cylinder`] of this cylinder.
    pub fn intersect(&self, ray: &Ray) -> Option<(f32, CylinderPart)> {
        let (hit, t, part) = self.hit_lanes(RayLanes::from(ray))?;
        hit.then(|| (t, CylinderPart::from_u32(part)))
    }

    /// [`Self::intersect`] in lanes: where each lane's ray hits, its `t` and the part
    /// hit (as `u32`) there; `None` for a degenerate cylinder (no lane hits). Every lane
    /// rounds as the one-lane case does.
    #[inline(always)]
    pub fn hit_lanes<R: Real>(&self, ray: RayLanes<R>) -> Option<(R::Mask, R, R::Bits)> {
        let (c, len, a) = (self, self.len, self.a);
        if len.is_nan() || len <= 0.0 {
            return None;
        }
        let s = R::splat;
        let av = V3::<R>::splat(a);
        let o = ray.origin - V3::splat(c.base);
        let d = ray.dir;
        let r2 = c.radius * c.radius;
        // The closest so far: where one is, its t and part.
        let mut hit = R::Mask::splat(false);
        let mut best = s(0.0);
        let mut part = R::Bits::splat(0);
        let mut take = |ok: R::Mask, t: R, p: CylinderPart| {
            let closer = ok & t.ge(ray.tmin) & t.lt(ray.tmax) & (!hit | t.lt(best));
            best = R::select(closer, t, best);
            part = R::Bits::select(closer, R::Bits::splat(p as u32), part);
            hit = hit | closer;
        };
        // Side: |(o + t d) − ((o + t d)·a) a|² = r², for 0 ≤ h ≤ len.
        let od = o - av * o.dot(av);
        let dd = d - av * d.dot(av);
        let qa = dd.dot(dd);
        let qb = -od.dot(dd);
        let perp = od + dd * (qb / qa);
        let disc = s(r2) - perp.dot(perp);
        let qc = od.dot(od) - s(r2);
        let q = qb + signum(qb) * (qa * disc).sqrt();
        let side = qa.gt(s(0.0)) & disc.ge(s(0.0)) & !q.eq(s(0.0));
        for t in [qc / q, q / qa] {
            let h = (o + d * t).dot(av);
            take(side & h.ge(s(0.0)) & h.le(s(len)), t, CylinderPart::Side);
        }
        // Caps: the planes h = 0 and h = len, inside radius r.
        let dn = d.dot(av);
        let caps = !dn.eq(s(0.0));
        for (h, p) in [(0.0, CylinderPart::Base), (len, CylinderPart::Top)] {
            let t = (s(h) - o.dot(av)) / dn;
            let q = o + d * t - V3::splat(h * a);
            take(caps & q.length_squared().le(s(r2)), t, p);
        }
        Some((hit, best, part))
    }
}

/// A ray prepared for [`intersect_triangle_prepared`]: the shear that maps the ray
/// direction onto the +z axis of a permuted coordinate frame (Woop, Benthin and Wald
/// 2013, "Watertight Ray/Triangle Intersection", JCGT 2(1)).
///
/// The permutation and shear are stored as the three rows of a matrix with one or two
/// non-zero entries each; the products with the zero entries are exact zeros, so
/// `row · p` rounds exactly like the paper's `p[kx] − Sx·p[kz]`.
#[derive(Clone, Copy, Debug)]
pub struct TriangleRay {
    origin: Vec3,
    /// `e_kx − Sx·e_kz`, `e_ky − Sy·e_kz`, `Sz·e_kz`.
    rows: [Vec3; 3],
}

impl TriangleRay {
    /// Prepares `ray`; `None` when its direction has no finite, non-zero component to
    /// shear along (such a ray hits no triangle).
    #[inline]
    pub fn new(ray: &Ray) -> Option<Self> {
        let d = ray.dir;
        let ad = d.abs();
        // The dominant axis; ties go to the later axis, as in the paper.
        let kz = if ad.x > ad.y {
            if ad.x > ad.z { 0 } else { 2 }
        } else if ad.y > ad.z {
            1
        } else {
            2
        };
        let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
        // Keep the winding (the sign of U, V, W) independent of the direction's sign.
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let dz = d[kz];
        if dz == 0.0 || !dz.is_finite() {
            return None;
        }
        let (sx, sy, sz) = (d[kx] / dz, d[ky] / dz, 1.0 / dz);
        let unit = |k: usize| Vec3::AXES[k];
        Some(TriangleRay {
            origin: ray.origin,
            rows: [
                unit(kx) - sx * unit(kz),
                unit(ky) - sy * unit(kz),
                sz * unit(kz),
            ],
        })
    }

    /// A vertex in the ray's sheared frame: `(x, y)` on the plane through the origin
    /// perpendicular to the ray, and the depth `z` in units of `ray.dir`.
    #[inline(always)]
    fn project(&self, p: Vec3) -> Vec3 {
        let q = p - self.origin;
        Vec3::new(
            self.rows[0].dot(q),
            self.rows[1].dot(q),
            self.rows[2].dot(q),
        )
    }
}

/// Ray–triangle intersection, watertight and double-sided (Woop, Benthin and Wald 2013).
/// Returns `(t, u, v)` with the hit point `(1−u−v)·a + u·b + v·c`.
///
/// Watertight: a ray through a shared edge or vertex hits at least one of the triangles
/// around it (the edge functions of a shared edge are computed from the same projected
/// vertices, so they are exact negations of each other, and an exact zero is re-checked
/// in `f64`). `t` is a convex combination of the vertex depths, so it always lies within
/// the triangle's extent along the ray, even for a ray in the triangle's plane.
/// Zero-area triangles never hit.
pub fn intersect_triangle(ray: &Ray, a: Vec3, b: Vec3, c: Vec3) -> Option<(f32, f32, f32)> {
    if (b - a).cross(c - a) == Vec3::ZERO {
        return None;
    }
    intersect_triangle_prepared(&TriangleRay::new(ray)?, ray, a, b, c)
}

/// [`intersect_triangle`] with the per-ray set-up done once in `pre` (built from a ray
/// with the same origin and direction as `ray`; `ray` supplies `[tmin, tmax)`). Does
/// not reject zero-area triangles (their edge functions are rounding noise): callers
/// leave them out.
#[inline(always)]
pub fn intersect_triangle_prepared(
    pre: &TriangleRay,
    ray: &Ray,
    a: Vec3,
    b: Vec3,
    c: Vec3,
) -> Option<(f32, f32, f32)> {
    let (pa, pb, pc) = (pre.project(a), pre.project(b), pre.project(c));
    // Edge functions: U for edge bc (the weight of a), V for ca, W for ab.
    let mut eu = pc.x * pb.y - pc.y * pb.x;
    let mut ev = pa.x * pc.y - pa.y * pc.x;
    let mut ew = pb.x * pa.y - pb.y * pa.x;
    if eu == 0.0 || ev == 0.0 || ew == 0.0 {
        // The products of two f32 are exact in f64, so the sign of each difference is.
        let e = |p: Vec3, q: Vec3| (p.x as f64 * q.y as f64 - p.y as f64 * q.x as f64) as f32;
        (eu, ev, ew) = (e(pc, pb), e(pa, pc), e(pb, pa));
    }
    if (eu < 0.0 || ev < 0.0 || ew < 0.0) && (eu > 0.0 || ev > 0.0 || ew > 0.0) {
        return None;
    }
    let det = eu + ev + ew;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let t = (eu * pa.z + ev * pb.z + ew * pc.z) * inv;
    if !(t >= ray.tmin && t < ray.tmax) || t <= t_error_bound(pa, pb, pc, eu, ev, ew, inv) {
        return None;
    }
    Some((t, ev * inv, ew * inv))
}

/// A conservative bound on the rounding error of the watertight test's `t` (pbrt-v4,
/// `Triangle::Intersect`, "ensure that computed triangle t is conservatively greater
/// than zero"). The error grows with the triangle's extent in the ray's frame, not with
/// the hit point's coordinates: a ray leaving a large floor a few ULPs above it could
/// otherwise "hit" the floor again at a tiny positive `t`, behind its true origin.
#[inline(always)]
fn t_error_bound(pa: Vec3, pb: Vec3, pc: Vec3, eu: f32, ev: f32, ew: f32, inv_det: f32) -> f32 {
    // γ(n) = nε / (1 − nε) with ε = 2⁻²⁴, the unit roundoff of f32.
    let gamma = |n: f32| {
        let ne = n * (f32::EPSILON * 0.5);
        ne / (1.0 - ne)
    };
    let max_z = pa.z.abs().max(pb.z.abs()).max(pc.z.abs());
    let max_x = pa.x.abs().max(pb.x.abs()).max(pc.x.abs());
    let max_y = pa.y.abs().max(pb.y.abs()).max(pc.y.abs());
    let delta_z = gamma(3.0) * max_z;
    let delta_x = gamma(5.0) * (max_x + max_z);
    let delta_y = gamma(5.0) * (max_y + max_z);
    let delta_e = 2.0 * (gamma(2.0) * max_x * max_y + delta_y * max_x + delta_x * max_y);
    let max_e = eu.abs().max(ev.abs()).max(ew.abs());
    3.0 * (gamma(3.0) * max_e * max_z + delta_e * max_z + delta_z * max_e) * inv_det.abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;

    fn sphere() -> Sphere {
        Sphere {
            center: Vec3::new(0.0, 0.0, 5.0),
            radius: 1.0,
            material: 0,
        }
    }

    #[test]
    fn leaving_a_large_triangle_does_not_hit_it_again() {
        // A 800-unit floor: the depth error of its vertices (~400·ε) exceeds the robust
        // origin offset (1.5e-5 near the origin); the t error bound must reject the self-hit.
        let (a, b, c) = (
            Vec3::new(-400.0, -400.0, 0.0),
            Vec3::new(400.0, -400.0, 0.0),
            Vec3::new(400.0, 400.0, 0.0),
        );
        let mut s = crate::sampler::IndependentSampler::new(4, 0, 0);
        for _ in 0..20_000 {
            let p = Vec3::new(s.next_1d() * 2.0 - 1.0 + 1.0, s.next_1d() * 2.0 - 1.5, 0.0);
            let o = crate::math::offset_ray_origin(p, Vec3::Z);
            let d = crate::material::sample_cosine_hemisphere(s.next_2d());
            assert!(
                intersect_triangle(&Ray::new(o, d), a, b, c).is_none(),
                "{o} {d}"
            );
        }
        // And a ray coming down still hits it.
        assert!(
            intersect_triangle(&Ray::new(Vec3::new(100.0, -50.0, 1.0), -Vec3::Z), a, b, c)
                .is_some()
        );
    }

    #[test]
    fn sphere_from_outside_inside_and_behind() {
        let s = sphere();
        let t = intersect_sphere(&Ray::new(Vec3::ZERO, Vec3::Z), &s).unwrap();
        assert!((t - 4.0).abs() < 1e-5);
        let t = intersect_sphere(&Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::Z), &s).unwrap();
        assert!((t - 1.0).abs() < 1e-5);
        assert!(intersect_sphere(&Ray::new(Vec3::ZERO, -Vec3::Z), &s).is_none());
        assert!(intersect_sphere(&Ray::new(Vec3::new(2.0, 0.0, 0.0), Vec3::Z), &s).is_none());
        // tmax honoured
        assert!(intersect_sphere(&Ray::segment(Vec3::ZERO, Vec3::Z, 0.0, 4.0), &s).is_none());
        // non-unit direction: t in units of dir
        let t = intersect_sphere(&Ray::new(Vec3::ZERO, 2.0 * Vec3::Z), &s).unwrap();
        assert!((t - 2.0).abs() < 1e-5);
    }

    #[test]
    fn tiny_far_sphere_is_accurate() {
        let s = Sphere {
            center: Vec3::new(0.0, 0.0, 1.0e4),
            radius: 1e-2,
            material: 0,
        };
        let t = intersect_sphere(&Ray::new(Vec3::ZERO, Vec3::Z), &s).unwrap();
        assert!((t - (1.0e4 - 1e-2)).abs() < 1e-3, "{t}");
    }

    #[test]
    fn cylinder_side_and_caps() {
        let c = Cylinder {
            base: Vec3::ZERO,
            axis: Vec3::new(0.0, 0.0, 2.0),
            radius: 0.5,
            material: 0,
        };
        let (t, part) =
            intersect_cylinder(&Ray::new(Vec3::new(-3.0, 0.0, 1.0), Vec3::X), &c).unwrap();
        assert!((t - 2.5).abs() < 1e-5);
        assert_eq!(part, CylinderPart::Side);
        let (t, part) =
            intersect_cylinder(&Ray::new(Vec3::new(0.1, 0.0, 5.0), -Vec3::Z), &c).unwrap();
        assert!((t - 3.0).abs() < 1e-5);
        assert_eq!(part, CylinderPart::Top);
        let (t, part) =
            intersect_cylinder(&Ray::new(Vec3::new(0.1, 0.0, -1.0), Vec3::Z), &c).unwrap();
        assert!((t - 1.0).abs() < 1e-5);
        assert_eq!(part, CylinderPart::Base);
        // From inside, going out through the side.
        let (t, part) =
            intersect_cylinder(&Ray::new(Vec3::new(0.0, 0.0, 1.0), Vec3::Y), &c).unwrap();
        assert!((t - 0.5).abs() < 1e-5);
        assert_eq!(part, CylinderPart::Side);
        // Past the end: misses.
        assert!(intersect_cylinder(&Ray::new(Vec3::new(-3.0, 0.0, 2.5), Vec3::X), &c).is_none());
    }

    /// Eight rays in lanes find what each finds alone, bit for bit (hit or miss, `t`, the
    /// cylinder's part), for random rays and the edge cases of the branches the one-ray
    /// code takes (no real root, a zero root, a ray along the axis or across it, NaN
    /// and zero directions, an empty interval), compiled for the baseline and for the
    /// widest instruction set.
    #[test]
    fn lanes_hit_what_one_ray_hits() {
        use crate::lanes::{F8, LANES, with_widest_isa};
        let s = Sphere {
            center: Vec3::new(0.5, -1.0, 3.0),
            radius: 1.25,
            material: 0,
        };
        let c = Cylinder {
            base: Vec3::new(-0.5, 0.2, 2.0),
            axis: Vec3::new(0.3, 0.4, 2.0),
            radius: 0.75,
            material: 0,
        };
        let pc = PreparedCylinder::new(&c);
        let a = c.axis.normalize();
        let mut rays = vec![
            Ray::new(s.center + Vec3::new(0.0, 0.0, s.radius), Vec3::Z),
            Ray::new(s.center - Vec3::new(0.0, 0.0, 3.0), Vec3::Z),
            Ray::new(s.center + Vec3::new(s.radius, 0.0, -3.0), Vec3::Z),
            Ray::new(c.base - a, a),
            Ray::new(c.base + 0.5 * c.axis - 2.0 * Vec3::X, a.cross(Vec3::Z)),
            Ray::new(c.base + 0.5 * c.axis, a.cross(Vec3::X)),
            Ray::new(Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 1.0)),
            Ray::new(Vec3::ZERO, Vec3::ZERO),
            Ray::segment(Vec3::ZERO, Vec3::Z, 3.0, 3.0),
            Ray::segment(s.center, Vec3::X, 0.0, s.radius),
        ];
        let mut rng = crate::sampler::IndependentSampler::new(9, 0, 0);
        let mut v = |k: f32| {
            Vec3::new(rng.next_1d(), rng.next_1d(), rng.next_1d()) * 2.0 * k - Vec3::splat(k)
        };
        for _ in 0..4000 {
            let o = v(4.0) + Vec3::new(0.0, 0.0, 2.5);
            let target = v(1.5) + Vec3::new(0.0, -0.4, 3.0);
            rays.push(Ray::new(o, (target - o) * (0.5 + v(1.0).x.abs())));
        }
        let (mut hits, mut n) = (0, 0);
        for group in rays.chunks_exact(LANES) {
            let lane = |f: &dyn Fn(&Ray) -> f32| F8::from_fn(|i| f(&group[i]));
            let r = RayLanes {
                origin: V3::new(
                    lane(&|r| r.origin.x),
                    lane(&|r| r.origin.y),
                    lane(&|r| r.origin.z),
                ),
                dir: V3::new(lane(&|r| r.dir.x), lane(&|r| r.dir.y), lane(&|r| r.dir.z)),
                tmin: lane(&|r| r.tmin),
                tmax: lane(&|r| r.tmax),
            };
            let plain = (sphere_lanes(r, &s), pc.hit_lanes(r).unwrap());
            let widest = with_widest_isa(|| (sphere_lanes(r, &s), pc.hit_lanes(r).unwrap()));
            for ((sh, st), (ch, ct, cp)) in [plain, widest] {
                for (i, ray) in group.iter().enumerate() {
                    let one = intersect_sphere(ray, &s);
                    assert_eq!(
                        sh.get(i).then(|| st.0[i].to_bits()),
                        one.map(f32::to_bits),
                        "{ray:?}"
                    );
                    let one = pc.intersect(ray);
                    let lanes = ch
                        .get(i)
                        .then(|| (ct.0[i].to_bits(), CylinderPart::from_u32(cp.0[i])));
                    assert_eq!(lanes, one.map(|(t, p)| (t.to_bits(), p)), "{ray:?}");
                    hits += usize::from(sh.get(i)) + usize::from(ch.get(i));
                    n += 2;
                }
            }
        }
        assert!(hits > n / 5 && hits < 4 * n / 5, "{hits} hits of {n}");
    }

    #[test]
    fn triangle_hits_inside_and_misses_outside() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let (t, u, v) =
            intersect_triangle(&Ray::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z), a, b, c).unwrap();
        assert!((t - 1.0).abs() < 1e-6 && (u - 0.25).abs() < 1e-6 && (v - 0.25).abs() < 1e-6);
        assert!(
            intersect_triangle(&Ray::new(Vec3::new(0.75, 0.75, 1.0), -Vec3::Z), a, b, c).is_none()
        );
        // Degenerate triangle never hits.
        assert!(
            intersect_triangle(&Ray::new(Vec3::new(0.5, 0.0, 1.0), -Vec3::Z), a, b, 2.0 * b)
                .is_none()
        );
    }
    #[test]
    fn triangle_test_is_watertight_on_shared_edges_and_vertices() {
        // A fan of six triangles around a vertex, off-axis and not axis-aligned, so the
        // edges are not representable exactly in the ray's frame. It is gently curved
        // and the rays are steep, so the fan never folds over itself as seen from a ray
        // (a ray through a silhouette edge may rightly miss both of its triangles).
        let centre = Vec3::new(0.3, -0.2, 0.7);
        let ring: Vec<Vec3> = (0..6)
            .map(|k| {
                let phi = k as f32 * std::f32::consts::TAU / 6.0 + 0.1;
                centre + Vec3::new(phi.cos(), phi.sin(), 0.1 * (2.0 * phi).sin())
            })
            .collect();
        let tris: Vec<[Vec3; 3]> = (0..6)
            .map(|k| [centre, ring[k], ring[(k + 1) % 6]])
            .collect();
        let mut seed = 0x1234_5678_u32;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed as f32 / u32::MAX as f32
        };
        for i in 0..20_000 {
            // Aim at the centre vertex or at a point of a spoke (a shared edge).
            let k = i % 6;
            let target = if i % 7 == 0 {
                centre
            } else {
                centre + rnd() * (ring[k] - centre)
            };
            let o = target + Vec3::new(rnd() - 0.5, rnd() - 0.5, 1.0 + rnd()) * 4.0;
            let ray = Ray::new(o, target - o);
            let hits = tris
                .iter()
                .filter(|[a, b, c]| intersect_triangle(&ray, *a, *b, *c).is_some())
                .count();
            assert!(hits >= 1, "ray {ray:?} leaks through the fan");
        }
    }

    #[test]
    fn in_plane_ray_reports_t_inside_the_triangle() {
        let (a, b, c) = (
            Vec3::new(-1.5, -0.65, 0.83),
            Vec3::new(-1.34, -0.64, 0.82),
            Vec3::new(-1.42, -0.58, 0.92),
        );
        let p = (a + b + c) / 3.0;
        for k in 0..1000 {
            let s = k as f32 / 1000.0;
            let d = (s * (b - a) + (1.0 - s) * (c - a)).normalize();
            let o = p - 2.5 * d;
            if let Some((t, u, v)) = intersect_triangle(&Ray::new(o, d), a, b, c) {
                // Within the triangle's extent along the ray (2.5 ± its size).
                assert!((t - 2.5).abs() < 0.2, "t = {t}");
                assert!(u >= 0.0 && v >= 0.0 && u + v <= 1.0 + 1e-6, "{u} {v}");
            }
        }
    }

    #[test]
    fn triangle_barycentrics_follow_the_hit_convention() {
        let (a, b, c) = (
            Vec3::new(1.0, 0.2, -0.3),
            Vec3::new(-0.4, 1.1, 0.5),
            Vec3::new(0.3, -0.8, 1.2),
        );
        for (u, v) in [(0.1, 0.2), (0.7, 0.1), (0.3, 0.6), (0.25, 0.25)] {
            let p = (1.0 - u - v) * a + u * b + v * c;
            for dir in [
                Vec3::new(0.2, 0.1, -1.0),
                Vec3::new(-1.0, 0.3, 0.2),
                -Vec3::Y,
            ] {
                let o = p - 3.0 * dir;
                let (t, hu, hv) = intersect_triangle(&Ray::new(o, dir), a, b, c).unwrap();
                assert!((t - 3.0).abs() < 1e-5, "{t}");
                assert!((hu - u).abs() < 1e-5 && (hv - v).abs() < 1e-5, "{hu} {hv}");
                // The prepared form answers the same.
                let pre = TriangleRay::new(&Ray::new(o, dir)).unwrap();
                let r = Ray::new(o, dir);
                assert_eq!(
                    intersect_triangle_prepared(&pre, &r, a, b, c),
                    Some((t, hu, hv))
                );
            }
        }
        assert!(TriangleRay::new(&Ray::new(a, Vec3::ZERO)).is_none());
    }
}
