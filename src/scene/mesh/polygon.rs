//! Polygon triangulation for both loaders: triangles pass through, convex polygons become
//! fans `(v0, vi, vi+1)` (as they always were, so convex faces keep their triangles bit for
//! bit), and concave ones are ear-clipped by `earcut` in the plane they lie in, so the
//! triangles cover exactly the polygon. A hole joined to the outline by a doubled edge is
//! such a concave polygon (earcut joins holes that way itself).
//!
//! The plane is the dominant one of the polygon's Newell normal (the axis along which the
//! polygon's projected area is largest): projecting onto it keeps a planar polygon's shape
//! up to an affine map, which preserves convexity, containment and area ratios.

use crate::math::Vec3;

/// Concave faces of more corners than this count against [`MAX_CLIPPING_WORK`].
const SMALL_CONCAVE_CORNERS: usize = 64;

/// Ear clipping takes time quadratic in the corners in the worst case (a comb of 16384
/// corners takes 0.4 s): the squared corner counts of a file's concave faces of more than
/// [`SMALL_CONCAVE_CORNERS`] corners may add up to this much (about 1.6 s of clipping;
/// one face of 32768 corners, or a thousand of 1000). Convex faces of any size are fanned,
/// and smaller concave faces cost little per corner.
const MAX_CLIPPING_WORK: u64 = 1 << 30;

/// Reusable buffers for [`Triangulator::push`] (one per mesh file, so no allocation per
/// face), and the clipping work spent so far.
#[derive(Default)]
pub(crate) struct Triangulator {
    flat: Vec<[f64; 2]>,
    ear: Vec<u32>,
    earcut: earcut::Earcut<f64>,
    work: u64,
}

impl Triangulator {
    /// Appends the triangles of polygon `poly` (indices into `positions`, all in range,
    /// at least three) to `out`, wound like the polygon. Errors only for a concave polygon
    /// beyond the file's [`MAX_CLIPPING_WORK`] (the message says so, without a place).
    pub(crate) fn push(
        &mut self,
        poly: &[u32],
        positions: &[Vec3],
        out: &mut Vec<[u32; 3]>,
    ) -> Result<(), String> {
        if poly.len() == 3 {
            out.push([poly[0], poly[1], poly[2]]);
            return Ok(());
        }
        let p = |k: u32| positions[k as usize].as_dvec3();
        // Newell's normal: twice the vector area; its largest component picks the plane.
        let mut n = glam::DVec3::ZERO;
        let mut prev = p(poly[poly.len() - 1]);
        for &k in poly {
            let cur = p(k);
            n += (prev - cur).cross(prev + cur);
            prev = cur;
        }
        let a = n.abs();
        let (u, v, sign) = if a.z >= a.x && a.z >= a.y {
            (0, 1, n.z)
        } else if a.x >= a.y {
            (1, 2, n.x)
        } else {
            (2, 0, n.y)
        };
        if sign == 0.0 || !sign.is_finite() {
            // No area (collinear corners) or a figure whose parts cancel: nothing to clip.
            fan(poly, out);
            return Ok(());
        }
        let sign = sign.signum();
        // Projected; the polygon turns counter-clockwise there if `sign` is positive.
        self.flat.clear();
        self.flat.extend(poly.iter().map(|&k| {
            let q = p(k).to_array();
            [q[u], q[v]]
        }));
        if is_convex(&self.flat, sign) {
            fan(poly, out);
            return Ok(());
        }
        if poly.len() > SMALL_CONCAVE_CORNERS {
            self.work += (poly.len() as u64).pow(2);
            if self.work > MAX_CLIPPING_WORK {
                return Err(format!(
                    "a concave face of {} corners is past the file's budget for large concave faces (the squares of the corner counts of its concave faces of over {SMALL_CONCAVE_CORNERS} corners may add up to {MAX_CLIPPING_WORK}: one face of 32768 corners, or a thousand of 1000)",
                    poly.len()
                ));
            }
        }
        self.earcut
            .earcut(self.flat.iter().copied(), &[] as &[u32], &mut self.ear);
        for t in self.ear.chunks_exact(3) {
            let [i, j, k] = [t[0], t[1], t[2]].map(|x| x as usize);
            let (a, b, c) = (self.flat[i], self.flat[j], self.flat[k]);
            let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            // earcut picks its own winding; give every triangle the polygon's.
            if area * sign < 0.0 {
                out.push([poly[i], poly[k], poly[j]]);
            } else {
                out.push([poly[i], poly[j], poly[k]]);
            }
        }
        Ok(())
    }
}

/// Fan-triangulates a polygon `v0 v1 … vn` as `(v0, vi, vi+1)`.
fn fan(poly: &[u32], out: &mut Vec<[u32; 3]>) {
    for i in 1..poly.len().saturating_sub(1) {
        out.push([poly[0], poly[i], poly[i + 1]]);
    }
}

/// Whether a polygon turning the way `sign` says (counter-clockwise if positive) is
/// convex, so that a fan from its first corner covers it exactly: no turn goes the
/// other way or back along the last edge, and the edge
/// directions go round once (their x and y components each change sign at most twice;
/// a star polygon, turning left all the way, goes round more often). Repeated corners
/// are skipped. The test of Schorn and Fisher, Graphics Gems IV.
fn is_convex(pts: &[[f64; 2]], sign: f64) -> bool {
    let n = pts.len();
    let edge = |i: usize| {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        [b[0] - a[0], b[1] - a[1]]
    };
    let Some(mut prev) = (0..n).rev().map(edge).find(|e| *e != [0.0, 0.0]) else {
        return true;
    };
    let mut axes = [SignChanges::default(); 2];
    for e in (0..n).map(edge).filter(|e| *e != [0.0, 0.0]) {
        let cross = (prev[0] * e[1] - prev[1] * e[0]) * sign;
        let dot = prev[0] * e[0] + prev[1] * e[1];
        if cross < 0.0 || (cross == 0.0 && dot < 0.0) {
            return false;
        }
        axes[0].see(e[0]);
        axes[1].see(e[1]);
        prev = e;
    }
    axes.iter().all(|a| a.cyclic() <= 2)
}

/// Sign changes along a cyclic sequence of numbers, zeros skipped.
#[derive(Clone, Copy, Default)]
struct SignChanges {
    first: Option<bool>,
    last: Option<bool>,
    changes: u32,
}

impl SignChanges {
    fn see(&mut self, x: f64) {
        if x == 0.0 {
            return;
        }
        let s = x > 0.0;
        match self.last {
            Some(l) if l != s => self.changes += 1,
            None => self.first = Some(s),
            _ => {}
        }
        self.last = Some(s);
    }

    /// The changes, counting the one from the last number back to the first.
    fn cyclic(&self) -> u32 {
        self.changes + u32::from(self.first != self.last)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The polygon's corners at z = 0 (indices 0..n) and its triangles.
    fn triangulate_2d(pts: &[[f32; 2]]) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let positions: Vec<Vec3> = pts.iter().map(|p| Vec3::new(p[0], p[1], 0.0)).collect();
        let poly: Vec<u32> = (0..pts.len() as u32).collect();
        let mut out = Vec::new();
        Triangulator::default()
            .push(&poly, &positions, &mut out)
            .unwrap();
        (positions, out)
    }

    fn signed_area(a: Vec3, b: Vec3, c: Vec3) -> f64 {
        let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
        0.5 * ((b - a).x * (c - a).y - (b - a).y * (c - a).x)
    }

    /// The winding number of the closed polyline `pts` about `q` (crossings of the ray
    /// towards +x, signed by direction).
    fn winding(pts: &[Vec3], q: [f64; 2]) -> i32 {
        let mut w = 0;
        for i in 0..pts.len() {
            let (a, b) = (pts[i].as_dvec3(), pts[(i + 1) % pts.len()].as_dvec3());
            let side = (b.x - a.x) * (q[1] - a.y) - (b.y - a.y) * (q[0] - a.x);
            if a.y <= q[1] && b.y > q[1] && side > 0.0 {
                w += 1;
            } else if a.y > q[1] && b.y <= q[1] && side < 0.0 {
                w -= 1;
            }
        }
        w
    }

    /// Every triangle turns like the polygon (counter-clockwise), and at each point of a
    /// grid (offset so no point falls on an edge) the number of triangles containing it
    /// equals the polygon's winding number there: the triangles cover the polygon
    /// exactly, once, and nothing else. Also the areas add up to the shoelace area.
    fn assert_exact_cover(pts: &[[f32; 2]]) {
        let (p, tris) = triangulate_2d(pts);
        assert_eq!(tris.len(), pts.len() - 2, "{tris:?}");
        for t in &tris {
            let a = signed_area(p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
            assert!(a > 0.0, "triangle {t:?} turns the wrong way ({a})");
        }
        let (lo, hi) = p
            .iter()
            .fold((p[0], p[0]), |(l, h), &q| (l.min(q), h.max(q)));
        for i in 0..60 {
            for j in 0..60 {
                let q = [
                    lo.x as f64 + (hi.x - lo.x) as f64 * (i as f64 + 0.37) / 60.0,
                    lo.y as f64 + (hi.y - lo.y) as f64 * (j as f64 + 0.61) / 60.0,
                ];
                let inside = tris
                    .iter()
                    .filter(|t| {
                        let tri: Vec<Vec3> = t.iter().map(|&k| p[k as usize]).collect();
                        winding(&tri, q) != 0
                    })
                    .count() as i32;
                assert_eq!(inside, winding(&p, q), "at {q:?}");
            }
        }
        let shoelace: f64 = (0..p.len())
            .map(|i| {
                let (a, b) = (p[i].as_dvec3(), p[(i + 1) % p.len()].as_dvec3());
                0.5 * (a.x * b.y - b.x * a.y)
            })
            .sum();
        let sum: f64 = tris
            .iter()
            .map(|t| signed_area(p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]))
            .sum();
        assert!(
            (sum - shoelace).abs() < 1e-9 * shoelace,
            "{sum} vs {shoelace}"
        );
    }

    #[test]
    fn convex_polygons_are_fans() {
        // A square with a repeated corner and a corner in the middle of an edge.
        let (_, t) = triangulate_2d(&[
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 0.0],
            [2.0, 0.0],
            [2.0, 2.0],
            [0.0, 2.0],
        ]);
        assert_eq!(t, [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]]);
        // Clockwise works the same (the projection flips it).
        let (_, t) = triangulate_2d(&[[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]);
        assert_eq!(t, [[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn concave_polygons_are_covered_exactly() {
        // A dart whose reflex corner is next to the fan's apex (a fan covers 12, not 4).
        assert_exact_cover(&[[4.0, 0.0], [1.0, 1.0], [0.0, 4.0], [0.0, 0.0]]);
        // An L.
        assert_exact_cover(&[
            [0.0, 0.0],
            [3.0, 0.0],
            [3.0, 1.0],
            [1.0, 1.0],
            [1.0, 3.0],
            [0.0, 3.0],
        ]);
        // A ten-pointed star outline (simple, every other corner reflex).
        let star: Vec<[f32; 2]> = (0..20)
            .map(|i| {
                let (r, a) = (
                    if i % 2 == 0 { 1.0 } else { 0.4 },
                    i as f32 * std::f32::consts::PI / 10.0,
                );
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        assert_exact_cover(&star);
        // A square with a square hole, joined by a doubled edge (0,0)–(1,1).
        assert_exact_cover(&[
            [0.0, 0.0],
            [4.0, 0.0],
            [4.0, 4.0],
            [0.0, 4.0],
            [0.0, 0.0],
            [1.0, 1.0],
            [1.0, 3.0],
            [3.0, 3.0],
            [3.0, 1.0],
            [1.0, 1.0],
        ]);
    }

    #[test]
    fn a_star_that_turns_left_throughout_is_not_convex() {
        let pentagram: Vec<[f64; 2]> = (0..5)
            .map(|i| {
                let a = (i * 2) as f64 * std::f64::consts::TAU / 5.0;
                [a.cos(), a.sin()]
            })
            .collect();
        assert!(!is_convex(&pentagram, 1.0));
        let pentagon: Vec<[f64; 2]> = (0..5)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / 5.0;
                [a.cos(), a.sin()]
            })
            .collect();
        assert!(is_convex(&pentagon, 1.0));
    }

    /// A concave polygon in a tilted plane, wound clockwise seen along its dominant
    /// axis: the triangles keep the polygon's orientation and add up to its area (an L
    /// starting at a corner from which a fan leaves it: the fan's add up to 9, not 5).
    #[test]
    fn tilted_concave_polygon_keeps_its_winding_and_area() {
        let l = [
            [3.0, 0.0],
            [3.0, 1.0],
            [1.0, 1.0],
            [1.0, 3.0],
            [0.0, 3.0],
            [0.0, 0.0],
        ];
        let (e1, e2) = (Vec3::new(0.6, 0.0, -0.8), Vec3::new(0.0, -1.0, 0.0));
        let positions: Vec<Vec3> = l.iter().map(|p: &[f32; 2]| p[0] * e1 + p[1] * e2).collect();
        let poly: Vec<u32> = (0..6).collect();
        let mut out = Vec::new();
        Triangulator::default()
            .push(&poly, &positions, &mut out)
            .unwrap();
        let normal = e1.cross(e2);
        let mut area = 0.0;
        for t in &out {
            let [a, b, c] = t.map(|k| positions[k as usize]);
            let n = (b - a).cross(c - a);
            assert!(n.dot(normal) > 0.0, "{t:?} is wound against the polygon");
            area += 0.5 * n.length();
        }
        assert!((area - 5.0).abs() < 1e-5, "{area}");
    }

    /// An L with `n` corners, most of them on its long edge (cheap to clip).
    fn long_l(n: usize) -> Vec<Vec3> {
        let mut p: Vec<Vec3> = (0..n - 4)
            .map(|i| Vec3::new(3.0 * i as f32 / (n - 4) as f32, 0.0, 0.0))
            .collect();
        p.extend(
            [[3.0, 1.0], [1.0, 1.0], [1.0, 3.0], [0.0, 3.0]].map(|[x, y]| Vec3::new(x, y, 0.0)),
        );
        p
    }

    /// The clipping budget holds over a file: one face of 32769 corners is refused, and
    /// so is the second of two faces of 25000 (2 · 25000² > 2^30), but not the first.
    #[test]
    fn large_concave_faces_have_a_budget() {
        let mut t = Triangulator::default();
        let p = long_l(32769);
        let poly: Vec<u32> = (0..p.len() as u32).collect();
        let err = t.push(&poly, &p, &mut Vec::new()).unwrap_err();
        assert!(
            err.starts_with("a concave face of 32769 corners is past"),
            "{err}"
        );

        let mut t = Triangulator::default();
        let p = long_l(25000);
        let poly: Vec<u32> = (0..p.len() as u32).collect();
        let mut out = Vec::new();
        t.push(&poly, &p, &mut out).unwrap();
        assert!(!out.is_empty());
        assert!(t.push(&poly, &p, &mut out).is_err());
        // Small concave faces do not count.
        let mut t = Triangulator::default();
        let p = long_l(SMALL_CONCAVE_CORNERS);
        let poly: Vec<u32> = (0..p.len() as u32).collect();
        for _ in 0..1000 {
            t.push(&poly, &p, &mut out).unwrap();
        }
        assert_eq!(t.work, 0);
    }
}
