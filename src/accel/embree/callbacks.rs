//! Spheres and capped cylinders as Embree user geometries: the bounds, intersect and
//! occluded callbacks. They call the exact routines of [`crate::accel::shapes`], so
//! every backend resolves these shapes with the same arithmetic. An 8-wide packet is
//! tested in lanes, all eight rays at once ([`shapes::sphere_lanes`],
//! [`PreparedCylinder::hit_lanes`]: the same bits as one ray): Embree calls a callback
//! with about two valid lanes of eight on the bundled scene, but one 8-wide evaluation
//! costs less than two scalar ones (the bundled scene, 64 passes at 2 threads, CPU time
//! fastest of 4 interleaved: 5.16 s against 5.38 s; wall 2.95 s against 3.03 s).
//!
//! Each user geometry has one primitive; its user pointer points to a [`UserShape`]
//! owned (boxed) by the `EmbreeAccel`, which releases the Embree scene before it.

use super::compat;
use crate::accel::shapes::{self, PreparedCylinder, RayLanes};
use crate::lanes::{Bits, F8, Mask, Real, V3, with_widest_isa};
use crate::math::{Ray, Vec3};
use crate::scene::{Cylinder, Sphere};
use embree_sys as sys;
use std::ffi::c_void;

/// The data behind one user geometry.
#[derive(Clone, Copy, Debug)]
pub enum UserShape {
    Sphere(Sphere),
    /// The cylinder, and the same prepared for the ray tests.
    Cylinder(Cylinder, PreparedCylinder),
}

impl UserShape {
    /// Closest hit in `[ray.tmin, ray.tmax)`: `t` and the hit's `prim`.
    #[inline]
    fn intersect(&self, ray: &Ray) -> Option<(f32, u32)> {
        match self {
            UserShape::Sphere(s) => shapes::intersect_sphere(ray, s).map(|t| (t, 0)),
            UserShape::Cylinder(_, c) => c.intersect(ray).map(|(t, part)| (t, part as u32)),
        }
    }

    /// [`Self::intersect`] in lanes: where each lane's ray hits, its `t` and `prim`
    /// there (the same bits as one lane).
    #[inline(always)]
    fn hit_lanes<R: Real>(&self, ray: RayLanes<R>) -> (R::Mask, R, R::Bits) {
        match self {
            UserShape::Sphere(s) => {
                let (hit, t) = shapes::sphere_lanes(ray, s);
                (hit, t, R::Bits::splat(0))
            }
            UserShape::Cylinder(_, c) => c.hit_lanes(ray).unwrap_or((
                R::Mask::splat(false),
                R::splat(0.0),
                R::Bits::splat(0),
            )),
        }
    }

    /// Bounds padded by a relative 2⁻²⁰ so that rays the exact routine reports as
    /// (grazing) hits are never culled by a box that rounding made a hair too small.
    fn padded_bounds(&self) -> (Vec3, Vec3) {
        let (lo, hi) = match self {
            UserShape::Sphere(s) => (
                s.center - Vec3::splat(s.radius),
                s.center + Vec3::splat(s.radius),
            ),
            UserShape::Cylinder(c, _) => c.bounds(),
        };
        let pad = lo.abs().max(hi.abs()).max_element() * (1.0 / (1u32 << 20) as f32);
        (lo - Vec3::splat(pad), hi + Vec3::splat(pad))
    }
}

/// Float `k` of lane `i` in an SoA ray (or hit) packet of width `n`
/// (`RTCRayN_*` / `RTCHitN_*` accessors of `rtcore_ray.h`).
///
/// # Safety
/// `base` must point to a packet of width `n` with more than `k` fields, `i < n`.
#[inline(always)]
unsafe fn lane(base: *mut f32, n: usize, k: usize, i: usize) -> *mut f32 {
    // SAFETY: in bounds by the caller's guarantee.
    unsafe { base.add(k * n + i) }
}

// Field indices in `RTCRayN` and `RTCHitN` (see `rtcore_ray.h`).
const ORG_X: usize = 0;
const TNEAR: usize = 3;
const DIR_X: usize = 4;
const TFAR: usize = 8;
const NG_X: usize = 0;
const HIT_U: usize = 3;
const HIT_V: usize = 4;
const PRIM_ID: usize = 5;
const GEOM_ID: usize = 6;
const INST_ID: usize = 7;
/// `RTCRayHitN` holds the ray packet, then the hit packet after 12 ray fields.
const HIT_OFFSET: usize = 12;

/// Reads lane `i` of a ray packet as a [`Ray`] over `[tnear, tfar)`.
///
/// # Safety
/// `ray` points to an `RTCRayN` of width `n`, `i < n`.
#[inline(always)]
unsafe fn read_ray(ray: *mut f32, n: usize, i: usize) -> Ray {
    // SAFETY: every field index is below 12, the fields of `RTCRayN`.
    unsafe {
        let f = |k: usize| *lane(ray, n, k, i);
        Ray {
            origin: Vec3::new(f(ORG_X), f(ORG_X + 1), f(ORG_X + 2)),
            dir: Vec3::new(f(DIR_X), f(DIR_X + 1), f(DIR_X + 2)),
            tmin: f(TNEAR),
            tmax: f(TFAR),
        }
    }
}

/// The rays of an 8-wide packet in lanes, `tfar` through `tmax` (lanes that are not
/// valid hold whatever the packet holds there).
///
/// # Safety
/// `ray` points to an `RTCRay8` (or the ray part of an `RTCRayHit8`).
#[inline(always)]
unsafe fn read_rays8(ray: *const f32, tmax: impl Fn(f32) -> f32) -> RayLanes<F8> {
    // SAFETY: an `RTCRay8` holds 12 fields of 8 floats each; these are the first 9.
    let f = |k: usize| F8(unsafe { *(ray.add(k * 8) as *const [f32; 8]) });
    let v = |k: usize| V3::new(f(k), f(k + 1), f(k + 2));
    RayLanes {
        origin: v(ORG_X),
        dir: v(DIR_X),
        tmin: f(TNEAR),
        tmax: F8(f(TFAR).0.map(tmax)),
    }
}

/// The bounds callback (one primitive per geometry).
pub unsafe extern "C" fn bounds(args: *const sys::RTCBoundsFunctionArguments) {
    // SAFETY: Embree passes valid arguments; the user pointer is the `UserShape` set
    // with `rtcSetGeometryUserData`/`rtcSetGeometryBoundsFunction`, alive while the
    // scene exists; `bounds_o` is writable.
    unsafe {
        let args = &*args;
        let shape = &*(args.geometryUserPtr as *const UserShape);
        let (lo, hi) = shape.padded_bounds();
        let out = &mut *args.bounds_o;
        out.lower_x = lo.x;
        out.lower_y = lo.y;
        out.lower_z = lo.z;
        out.upper_x = hi.x;
        out.upper_y = hi.y;
        out.upper_z = hi.z;
    }
}

/// The intersect callback: on a hit closer than the current `tfar`, updates `tfar` and
/// the hit (`u = v = 0`, `primID` = the shape's `prim`, ids copied from the arguments
/// and the context's instance stack, as the Embree documentation asks). `Ng` is written
/// as zero: nothing reads Embree's normal ([`crate::scene::Scene::surface`] computes the
/// normals from the shape), and computing it at every candidate hit cost a cylinder's
/// `normal_at` per hit.
pub unsafe extern "C" fn intersect(args: *const sys::RTCIntersectFunctionNArguments) {
    // SAFETY: Embree passes valid arguments: `valid` has `N` lanes, `rayhit` is an
    // `RTCRayHitN` of width `N`, `context` is the query's context, and the user pointer
    // is our `UserShape` (see `bounds`).
    unsafe {
        let args = &*args;
        let n = args.N as usize;
        let shape = &*(args.geometryUserPtr as *const UserShape);
        let ctx = &*(args.context as *const compat::QueryContext);
        let rays = args.rayhit as *mut f32;
        let hits = rays.add(HIT_OFFSET * n);
        // Packets in lanes, all eight at once; other widths ray by ray.
        let packet = (n == 8).then(|| {
            let r = read_rays8(rays, |t| t);
            with_widest_isa(
                #[inline(always)]
                || shape.hit_lanes(r),
            )
        });
        for i in 0..n {
            let valid = &mut *args.valid.add(i);
            if *valid == 0 {
                continue;
            }
            let found = match packet {
                Some((hit, t, prim)) => hit.get(i).then(|| (t.0[i], prim.0[i])),
                None => shape.intersect(&read_ray(rays, n, i)),
            };
            let Some((t, prim)) = found else {
                compat::on_miss(valid);
                continue;
            };
            *lane(rays, n, TFAR, i) = t;
            *lane(hits, n, NG_X, i) = 0.0;
            *lane(hits, n, NG_X + 1, i) = 0.0;
            *lane(hits, n, NG_X + 2, i) = 0.0;
            *lane(hits, n, HIT_U, i) = 0.0;
            *lane(hits, n, HIT_V, i) = 0.0;
            let ids = hits as *mut u32;
            *ids.add(PRIM_ID * n + i) = prim;
            *ids.add(GEOM_ID * n + i) = args.geomID;
            for (l, &inst) in ctx.instID.iter().enumerate() {
                *ids.add((INST_ID + l) * n + i) = inst;
            }
        }
    }
}

/// The occluded callback: marks a hit in `[tnear, tfar)` with `tfar = -inf`.
pub unsafe extern "C" fn occluded(args: *const sys::RTCOccludedFunctionNArguments) {
    // SAFETY: as in `intersect`, with `ray` an `RTCRayN` of width `N`.
    unsafe {
        let args = &*args;
        let n = args.N as usize;
        let shape = &*(args.geometryUserPtr as *const UserShape);
        let rays = args.ray as *mut f32;
        // Occlusion rays are traced with `tfar = next_down(tmax)` so that Embree's
        // closed interval matches `[tmin, tmax)`; undo it for the half-open test.
        let packet = (n == 8).then(|| {
            let r = read_rays8(rays, f32::next_up);
            with_widest_isa(
                #[inline(always)]
                || shape.hit_lanes(r).0,
            )
        });
        for i in 0..n {
            let valid = &mut *args.valid.add(i);
            if *valid == 0 {
                continue;
            }
            let blocked = match packet {
                Some(hit) => hit.get(i),
                None => {
                    let mut ray = read_ray(rays, n, i);
                    ray.tmax = ray.tmax.next_up();
                    shape.intersect(&ray).is_some()
                }
            };
            if blocked {
                *lane(rays, n, TFAR, i) = f32::NEG_INFINITY;
            } else {
                compat::on_miss(valid);
            }
        }
    }
}

/// The user pointer for a boxed shape.
pub fn user_ptr(shape: &UserShape) -> *mut c_void {
    shape as *const UserShape as *mut c_void
}
