//! Exact ray intersection with the analytic primitives (spheres, capped cylinders) and
//! with triangles. Shared by the obvhs backend, the brute-force reference and Embree's
//! user geometries, so every backend resolves these shapes with the same arithmetic.
//!
//! Every function returns the smallest `t` in `[tmin, tmax)`.
#![forbid(unsafe_code)]

use crate::math::{Ray, Vec3};
use crate::scene::{Cylinder, CylinderPart, Sphere};

/// Ray–sphere intersection.
///
/// Uses the numerically robust form of "Precision Improvements for Ray/Sphere
/// Intersection" (Haines et al., Ray Tracing Gems, ch. 7): the discriminant is computed
/// from the perpendicular distance to the centre, and the far root from the near one, so
/// tiny spheres far from the origin and rays starting on the surface stay accurate.
pub fn intersect_sphere(ray: &Ray, s: &Sphere) -> Option<f32> {
    let d = ray.dir;
    let a = d.dot(d);
    let f = ray.origin - s.center;
    let b = -f.dot(d); // half of −b in the usual notation
    let r2 = s.radius * s.radius;
    // |f − (f·d/a) d|² without cancellation.
    let perp = f + (b / a) * d;
    let disc = r2 - perp.dot(perp);
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let c = f.dot(f) - r2;
    let q = b + b.signum() * (a * disc).sqrt();
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q / a) };
    let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
    first_in(ray, t0, t1)
}

/// Ray–capped-cylinder intersection: the side and the two end disks.
/// Returns `t` and the part hit.
pub fn intersect_cylinder(ray: &Ray, c: &Cylinder) -> Option<(f32, CylinderPart)> {
    let len = c.axis.length();
    if len.is_nan() || len <= 0.0 {
        return None;
    }
    let a = c.axis / len;
    let o = ray.origin - c.base;
    let d = ray.dir;
    let mut best: Option<(f32, CylinderPart)> = None;
    let mut take = |t: f32, part: CylinderPart| {
        if t >= ray.tmin && t < ray.tmax && best.is_none_or(|(bt, _)| t < bt) {
            best = Some((t, part));
        }
    };
    // Side: |(o + t d) − ((o + t d)·a) a|² = r², for 0 ≤ h ≤ len.
    let od = o - o.dot(a) * a;
    let dd = d - d.dot(a) * a;
    let qa = dd.dot(dd);
    if qa > 0.0 {
        let qb = -od.dot(dd);
        let perp = od + (qb / qa) * dd;
        let disc = c.radius * c.radius - perp.dot(perp);
        if disc >= 0.0 {
            let qc = od.dot(od) - c.radius * c.radius;
            let q = qb + qb.signum() * (qa * disc).sqrt();
            if q != 0.0 {
                for t in [qc / q, q / qa] {
                    let h = (o + t * d).dot(a);
                    if (0.0..=len).contains(&h) {
                        take(t, CylinderPart::Side);
                    }
                }
            }
        }
    }
    // Caps: the planes h = 0 and h = len, inside radius r.
    let dn = d.dot(a);
    if dn != 0.0 {
        for (h, part) in [(0.0, CylinderPart::Base), (len, CylinderPart::Top)] {
            let t = (h - o.dot(a)) / dn;
            let p = o + t * d - h * a;
            if p.length_squared() <= c.radius * c.radius {
                take(t, part);
            }
        }
    }
    best
}

/// Ray–triangle intersection (Möller–Trumbore, double-sided). Returns `(t, u, v)` with
/// the hit point `(1−u−v)·a + u·b + v·c`.
pub fn intersect_triangle(ray: &Ray, a: Vec3, b: Vec3, c: Vec3) -> Option<(f32, f32, f32)> {
    let e1 = b - a;
    let e2 = c - a;
    let pv = ray.dir.cross(e2);
    let det = e1.dot(pv);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let tv = ray.origin - a;
    let u = tv.dot(pv) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = tv.cross(e1);
    let v = ray.dir.dot(qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(qv) * inv;
    (t >= ray.tmin && t < ray.tmax).then_some((t, u, v))
}

fn first_in(ray: &Ray, t0: f32, t1: f32) -> Option<f32> {
    if t0 >= ray.tmin && t0 < ray.tmax {
        Some(t0)
    } else if t1 >= ray.tmin && t1 < ray.tmax {
        Some(t1)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere() -> Sphere {
        Sphere {
            center: Vec3::new(0.0, 0.0, 5.0),
            radius: 1.0,
            material: 0,
        }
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
}
