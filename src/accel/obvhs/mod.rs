//! The obvhs backend: one compressed 8-wide BVH (CWBVH, Ylitie et al. 2017) over every
//! primitive of the scene — each triangle of each mesh, each sphere and each cylinder —
//! built from their bounding boxes, with exact intersection in the traversal loop.
//!
//! Primitive tests use [`super::shapes`], the same arithmetic as the brute-force
//! reference, so this backend and `brute` differ only in which candidates they visit and
//! in what order; any disagreement is a traversal bug or an exact tie.
//!
//! Two details of obvhs's node test shape the traversal ray:
//! * the node test clamps the entry distance to a fixed `1e-4` (in units of the
//!   traversal direction), which would cull boxes that end closer than that to the origin
//!   (a wall right next to a floor point in a corner). The traversal ray therefore uses a
//!   unit direction and starts `NODE_T_MIN` (plus a few ULPs of the origin) *behind*
//!   the real origin, so the clamp lands at or before `t = 0` of the real ray;
//! * a `-0.0` direction component makes its slab test fail (the reciprocal is negative
//!   but the slab order is that of a positive direction), so zeros are made positive;
//! * reciprocal directions are clamped to `±1/f32::EPSILON`, and the slab test rounds:
//!   a ray lying exactly in a box's boundary plane can be culled. Primitive boxes are
//!   therefore padded before building (see `boxes::pad_boxes`, which also breaks the cost
//!   ties that make obvhs's builder quadratic on identical boxes).
//!
//! obvhs's traversal stack has a fixed size, so a tree that could overflow it is refused
//! after the build ([`AccelError::TooDeep`], see `stack_need`), never traversed.
//!
//! Hits are still computed on the caller's ray, so `t` is in units of `ray.dir` and
//! `[tmin, tmax)` is honoured exactly.
#![forbid(unsafe_code)]

mod boxes;

use super::shapes::{self, PreparedCylinder, TriangleRay};
use super::{Accel, AccelError, Hit};
use crate::math::{Ray, Vec3};
use crate::scene::{Scene, Shape, Sphere};
use glam::{UVec2, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh;
use obvhs::ray::Ray as BvhRay;
use std::time::Duration;

/// obvhs's node-test lower bound on `t` (`cwbvh::node::EPSILON`, crate-private there).
const NODE_T_MIN: f32 = 1.0e-4;

/// Relative slack added to the traversal ray's `tmax` so rounding in the conversion
/// never culls a box that holds a hit the exact test would accept.
const TMAX_SLACK: f32 = 1.0 / (1 << 18) as f32;

/// The build preset.
///
/// Measured with `examples/obvhs_presets.rs`: a 1.31M-triangle icosphere, 200k
/// incoherent rays traced on one thread, two runs per preset on a shared 2-core machine
/// (so ranges, not single numbers):
///
/// | preset         | build       | closest hit      | occlusion        |
/// |----------------|-------------|------------------|------------------|
/// | `fast_build`   | 0.90–1.15 s | 0.33–0.43 Mray/s | 0.63–0.94 Mray/s |
/// | `medium_build` | 1.04–1.27 s | 0.35–0.40 Mray/s | 0.63–0.76 Mray/s |
///
/// Trace speed is the same within noise (incoherent rays over a 60 MB tree are bound by
/// memory latency, not by tree quality), while the medium preset builds ~15–20% slower,
/// so the fast preset it is. obvhs's `parallel` feature gave no measurable build gain
/// on that machine and is left off.
pub const BUILD_PARAMS: BvhBuildParams = BvhBuildParams::fast_build();

/// One primitive, stored in BVH leaf order so traversal reads them sequentially.
#[derive(Clone, Copy, Debug)]
enum Prim {
    Triangle([Vec3; 3]),
    Sphere(Sphere),
    Cylinder(PreparedCylinder),
}

impl Prim {
    /// Exact intersection on the caller's ray (`pre` prepared from it):
    /// `(t, cylinder part, u, v)`.
    #[inline(always)]
    fn intersect(&self, pre: &TriangleRay, ray: &Ray) -> Option<(f32, u32, f32, f32)> {
        match self {
            // Zero-area triangles were left out at build time.
            Prim::Triangle([a, b, c]) => shapes::intersect_triangle_prepared(pre, ray, *a, *b, *c)
                .map(|(t, u, v)| (t, 0, u, v)),
            Prim::Sphere(s) => shapes::intersect_sphere(ray, s).map(|t| (t, 0, 0.0, 0.0)),
            Prim::Cylinder(c) => c.intersect(ray).map(|(t, part)| (t, part as u32, 0.0, 0.0)),
        }
    }
}

/// The ray obvhs traverses with: unit direction, origin moved back past the node-test
/// clamp, and a map from the caller's `t` to traversal `t`.
struct TraversalRay {
    ray: BvhRay,
    /// `|ray.dir|`: caller `t` × `len` = distance.
    len: f32,
    /// How far behind the caller's origin the traversal origin is.
    shift: f32,
}

impl TraversalRay {
    #[inline(always)]
    fn new(ray: &Ray) -> Self {
        // Scale first so the length neither overflows nor underflows.
        let m = ray.dir.abs().max_element();
        let scaled = ray.dir / m;
        let l = scaled.length();
        // obvhs picks the slab order from `dir < 0` but the reciprocal's sign from the
        // sign bit, so a −0.0 component would empty every slab: make zeros positive.
        let dir = scaled / l;
        let dir = Vec3::select(dir.cmpeq(Vec3::ZERO), Vec3::ZERO, dir);
        let len = m * l;
        // A few ULPs of the origin's magnitude on top, so rounding of `origin − shift·dir`
        // cannot eat into the margin.
        let shift = NODE_T_MIN * 1.01 + ray.origin.abs().max_element() * (4.0 * f32::EPSILON);
        let origin = ray.origin - shift * dir;
        let mut tr = TraversalRay {
            ray: BvhRay::new(Vec3A::from(origin), Vec3A::from(dir), 0.0, f32::INFINITY),
            len,
            shift,
        };
        tr.set_tmax(ray.tmax);
        tr
    }

    /// Limits traversal to boxes that can hold a hit before the caller's `t`.
    #[inline(always)]
    fn set_tmax(&mut self, t: f32) {
        self.ray.tmax = (t * self.len + self.shift) * (1.0 + TMAX_SLACK);
    }
}

/// obvhs-backed ray queries.
pub struct ObvhsAccel {
    bvh: CwBvh,
    /// Primitives in BVH order (`bvh.primitive_indices` already applied).
    prims: Vec<Prim>,
    /// `(geom, prim)` for each entry of `prims`; for cylinders `prim` is filled at hit time.
    ids: Vec<(u32, u32)>,
}

impl ObvhsAccel {
    /// Builds with explicit obvhs build parameters (the trait's `build` uses
    /// [`BUILD_PARAMS`]).
    ///
    /// Primitives that can never be hit are left out: zero-area triangles and shapes
    /// with non-finite bounds (e.g. a cylinder with a zero axis).
    pub fn build_with(scene: &Scene, params: BvhBuildParams) -> Result<Self, AccelError> {
        // Only ids and boxes exist while obvhs builds (its builder's own temporaries are
        // the bulk of the peak); the primitives are copied out afterwards, already in
        // leaf order, so they are never held twice.
        let capacity = scene.triangle_count() + scene.shapes.len();
        let mut ids: Vec<(u32, u32)> = Vec::with_capacity(capacity);
        let mut aabbs = Vec::with_capacity(capacity);
        let mut push = |id: (u32, u32), (lo, hi): (Vec3, Vec3)| {
            if lo.is_finite() && hi.is_finite() {
                ids.push(id);
                aabbs.push(Aabb::new(lo.into(), hi.into()));
            }
        };
        for (g, shape) in scene.shapes.iter().enumerate() {
            let g = u32::try_from(g)
                .map_err(|_| AccelError::Unsupported("more than 2^32 shapes".into()))?;
            match shape {
                Shape::Mesh(m) => {
                    for (i, tri) in m.triangles.iter().enumerate() {
                        let get = |k: u32| m.positions.get(k as usize).copied();
                        let (Some(a), Some(b), Some(c)) = (get(tri[0]), get(tri[1]), get(tri[2]))
                        else {
                            return Err(AccelError::Unsupported(format!(
                                "shape {g}: triangle {i} has a vertex index out of range"
                            )));
                        };
                        if (b - a).cross(c - a) == Vec3::ZERO {
                            continue;
                        }
                        let i = u32::try_from(i).map_err(|_| {
                            AccelError::Unsupported("more than 2^32 triangles in a mesh".into())
                        })?;
                        push((g, i), (a.min(b).min(c), a.max(b).max(c)));
                    }
                }
                Shape::Sphere(_) | Shape::Cylinder(_) => push((g, 0), shape.bounds()),
            }
        }
        if ids.len() >= u32::MAX as usize {
            return Err(AccelError::Unsupported("more than 2^32 primitives".into()));
        }
        if ids.is_empty() {
            return Ok(ObvhsAccel {
                bvh: CwBvh::default(),
                prims: Vec::new(),
                ids,
            });
        }
        boxes::pad_boxes(&mut aabbs, scene.camera.eye);
        // The tree builder needs finite box extents (it panics on infinite areas).
        let (lo, hi) = aabbs
            .iter()
            .fold((Vec3A::INFINITY, Vec3A::NEG_INFINITY), |(l, h), b| {
                (l.min(b.min), h.max(b.max))
            });
        if !(hi - lo).is_finite() {
            return Err(AccelError::Unsupported(
                "the scene spans more than single precision can represent".into(),
            ));
        }
        let bvh = build_tree(&aabbs, params)?;
        drop(aabbs);
        let need = stack_need(&bvh);
        if need > TRAVERSAL_STACK {
            return Err(AccelError::TooDeep(format!(
                "the tree would need {need} traversal stack entries, more than the {TRAVERSAL_STACK} obvhs has (geometry nested over many scales); the embree backend has no such limit"
            )));
        }
        let ids: Vec<(u32, u32)> = bvh
            .primitive_indices
            .iter()
            .map(|&i| ids[i as usize])
            .collect();
        let prims = ids
            .iter()
            .map(|&(g, i)| match &scene.shapes[g as usize] {
                // Indices were checked in range above, while collecting the boxes.
                Shape::Mesh(m) => {
                    Prim::Triangle(m.triangles[i as usize].map(|k| m.positions[k as usize]))
                }
                Shape::Sphere(s) => Prim::Sphere(*s),
                Shape::Cylinder(c) => Prim::Cylinder(PreparedCylinder::new(c)),
            })
            .collect();
        Ok(ObvhsAccel { bvh, prims, ids })
    }

    /// Number of primitives in the tree.
    pub fn primitive_count(&self) -> usize {
        self.prims.len()
    }
}

/// The traversal stack entries obvhs's CWBVH traversal holds safely: its stack is a
/// fixed array of 32 (`TRAVERSAL_STACK_SIZE`, crate-private there) whose index is
/// clamped at 31, so a push beyond 31 entries overwrites the top and a subtree is lost.
const TRAVERSAL_STACK: u32 = 31;

/// The most entries obvhs's traversal stack can hold at once, over every ray.
///
/// The traversal (`traverse!` and `ray_traverse_miss` alike) keeps one group per node:
/// descending into one hit inner child of a node, it pushes the node's remaining hit
/// inner children as one entry, which is popped before the traversal leaves the node's
/// subtree. Inside a node's subtree the stack therefore holds at most one entry per
/// ancestor with two or more inner children, and a ray that hits every box reaches that
/// bound. This is not the tree's depth: a chain (nested spheres, one inner child per
/// node) is as deep as it is long but needs no stack at all, and traverses correctly.
/// obvhs's own `validate()` asserts the plain depth, so it would reject such chains
/// (and panics rather than reporting): the measure is ours.
fn stack_need(bvh: &CwBvh) -> u32 {
    if bvh.nodes.is_empty() {
        return 0;
    }
    let mut deepest = 0;
    // (node, entries its ancestors can have on the stack), depth first without recursion.
    let mut todo = vec![(0u32, 0u32)];
    while let Some((i, above)) = todo.pop() {
        deepest = deepest.max(above);
        let node = &bvh.nodes[i as usize];
        let inner = node.imask.count_ones();
        let below = above + u32::from(inner >= 2);
        // Inner children are stored contiguously from `child_base_idx`.
        for k in 0..inner {
            todo.push((node.child_base_idx + k, below));
        }
    }
    deepest
}

/// Stack bytes reserved per primitive for [`build_tree`] (obvhs's recursion uses ~93 per
/// tree level).
const STACK_PER_PRIM: usize = 256;

/// Runs obvhs's builder on a thread whose stack can hold a tree as deep as there are
/// primitives.
///
/// The builder and its BVH2 → CWBVH conversion recurse once per tree level, and PLOC
/// makes a chain of nested boxes (concentric spheres, say) one level per box: a 2 MB
/// stack (a test thread's) overflowed between 20,000 and 25,000 concentric spheres, so
/// the main thread's 8 MB holds ~90,000. The stack is only reserved address space; pages
/// are touched as deep as the tree is. The reservation stops growing at 2^20 primitives
/// (264 MB): a 4M-triangle scene does not reserve a gigabyte for a tree that is ~30
/// levels deep, and a chain of more than ~2.8 million nested boxes would take PLOC days.
/// Such chains cost PLOC quadratic time (10,000 concentric spheres: 0.45–0.66 s against
/// Embree's 5–19 ms); that is left to the builder.
fn build_tree(aabbs: &[Aabb], params: BvhBuildParams) -> Result<CwBvh, AccelError> {
    let stack = (8 << 20) + aabbs.len().min(1 << 20) * STACK_PER_PRIM;
    std::thread::scope(|s| {
        let worker = std::thread::Builder::new()
            .name("obvhs-build".into())
            .stack_size(stack)
            .spawn_scoped(s, || build_cwbvh(aabbs, params, &mut Duration::default()))
            .map_err(|e| {
                AccelError::Unsupported(format!(
                    "cannot start the build thread with a {} MB stack: {e}",
                    stack >> 20
                ))
            })?;
        // A panic in the builder is a bug in it: pass it on unchanged.
        match worker.join() {
            Ok(bvh) => Ok(bvh),
            Err(panic) => std::panic::resume_unwind(panic),
        }
    })
}

impl Accel for ObvhsAccel {
    fn build(scene: &Scene) -> Result<Self, AccelError> {
        Self::build_with(scene, BUILD_PARAMS)
    }

    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if !ray.is_valid() || self.prims.is_empty() {
            return None;
        }
        let pre = TriangleRay::new(ray)?;
        let mut r = *ray;
        let mut tr = TraversalRay::new(ray);
        let mut best: Option<(usize, f32, u32, f32, f32)> = None;
        let mut state = self.bvh.new_traversal(tr.ray.direction);
        let mut node;
        obvhs::traverse!(
            self.bvh,
            node,
            state,
            node.intersect_ray(&tr.ray, state.oct_inv4),
            {
                let i = state.primitive_id as usize;
                if let Some((t, part, u, v)) = self.prims[i].intersect(&pre, &r) {
                    r.tmax = t;
                    tr.set_tmax(t);
                    best = Some((i, t, part, u, v));
                }
            }
        );
        best.map(|(i, t, part, u, v)| {
            let (geom, prim) = self.ids[i];
            let prim = match self.prims[i] {
                Prim::Cylinder(_) => part,
                _ => prim,
            };
            Hit {
                t,
                geom,
                prim,
                u,
                v,
            }
        })
    }

    fn occluded(&self, ray: &Ray) -> bool {
        self.occluded_skipping(ray, u32::MAX)
    }

    fn occluded_except(&self, ray: &Ray, except: u32) -> bool {
        self.occluded_skipping(ray, except)
    }
}

impl ObvhsAccel {
    /// Any hit on a primitive of a shape other than `skip` (`u32::MAX`: none skipped;
    /// geometry ids are below it, see `build_with`).
    #[inline]
    fn occluded_skipping(&self, ray: &Ray, skip: u32) -> bool {
        if !ray.is_valid() || self.prims.is_empty() {
            return false;
        }
        let Some(pre) = TriangleRay::new(ray) else {
            return false;
        };
        let tr = TraversalRay::new(ray);
        // `ray_traverse_miss` stops at the first primitive whose returned t is below the
        // traversal tmax; 0 means "hit", infinity "keep going".
        !self.bvh.ray_traverse_miss(tr.ray, |_, i| {
            if self.ids[i].0 != skip && self.prims[i].intersect(&pre, ray).is_some() {
                0.0
            } else {
                f32::INFINITY
            }
        })
    }
}

#[cfg(test)]
mod tests;
