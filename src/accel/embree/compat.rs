//! The only place where Embree 3 and Embree 4 differ for this backend.
//!
//! | | Embree 3 | Embree 4 |
//! |---|---|---|
//! | closest hit | `rtcIntersect1(scene, context, rayhit)` | `rtcIntersect1(scene, rayhit, args)` |
//! | 8 coherent closest hits | `rtcIntersect8(valid, scene, context, rayhit8)`, coherent context flag | `rtcIntersect8(valid, scene, rayhit8, args)`, coherent query flag |
//! | any hit | `rtcOccluded1(scene, context, ray)` | `rtcOccluded1(scene, ray, args)` |
//! | 8 any hits | `rtcOccluded8(valid, scene, context, ray8)` | `rtcOccluded8(valid, scene, ray8, args)` |
//! | per-query state | `RTCIntersectContext` (`rtcInitIntersectContext`) | `RTCIntersectArguments` / `RTCOccludedArguments` pointing to an `RTCRayQueryContext` |
//! | user-geometry callback `context` | `*mut RTCIntersectContext` | `*mut RTCRayQueryContext` |
//! | user-geometry miss | leave `valid[i]` alone | clear `valid[i]` (Embree 4 reads the mask back as "hit found") |
//!
//! Everything else this backend uses (`RTCRay`/`RTCHit` fields, the callback argument
//! structs' other fields, geometry and scene set-up) has the same names and meaning in
//! both. The occluded callback marks a hit with `tfar = -inf` in both versions.

use embree_sys as sys;

/// The lane mask of an 8-wide query (-1: trace the lane, 0: leave it), aligned to 32
/// bytes as Embree requires of the `valid` pointer of `rtcIntersect8`/`rtcOccluded8`
/// (its AVX kernels load it with aligned loads).
#[repr(C, align(32))]
#[derive(Clone, Copy, Debug, Default)]
pub struct Valid8(pub [i32; 8]);

/// The ray-query context type a user-geometry callback receives in `args.context`.
#[cfg(embree3)]
pub type QueryContext = sys::RTCIntersectContext;
/// The ray-query context type a user-geometry callback receives in `args.context`.
#[cfg(embree4)]
pub type QueryContext = sys::RTCRayQueryContext;

/// `rtcIntersect1` with a default (incoherent) query context.
///
/// # Safety
/// `scene` must be a live, committed scene.
#[inline]
pub unsafe fn intersect1(scene: sys::RTCScene, rayhit: &mut sys::RTCRayHit) {
    #[cfg(embree3)]
    {
        let mut ctx = sys::RTCIntersectContext::default();
        // SAFETY: `ctx` is a live local; `scene` is committed (caller); `rayhit` is a
        // valid exclusive reference with the alignment bindgen gives `RTCRayHit`.
        unsafe {
            sys::rtcInitIntersectContext(&mut ctx);
            sys::rtcIntersect1(scene, &mut ctx, rayhit);
        }
    }
    #[cfg(embree4)]
    // SAFETY: `args` is live for the call; `scene` is committed (caller); `rayhit` is valid.
    with_intersect_args(None, |args| unsafe {
        sys::rtcIntersect1(scene, rayhit, args)
    });
}

/// Runs `query` with Embree 4 intersect arguments, initialised, their `context` a fresh
/// query context that lives as long as the call, and their flags `flags` (`None`: the
/// default, incoherent).
#[cfg(embree4)]
#[inline(always)]
fn with_intersect_args(
    flags: Option<sys::RTCRayQueryFlags>,
    query: impl FnOnce(&mut sys::RTCIntersectArguments),
) {
    let mut ctx = sys::RTCRayQueryContext::default();
    let mut args = sys::RTCIntersectArguments::default();
    // SAFETY: both are live, exclusively borrowed locals.
    unsafe {
        sys::rtcInitRayQueryContext(&mut ctx);
        sys::rtcInitIntersectArguments(&mut args);
    }
    args.context = &mut ctx;
    if let Some(f) = flags {
        args.flags = f;
    }
    query(&mut args);
}

/// `rtcIntersect8`: the closest hits of the lanes of `rayhit` whose `valid` entry is -1,
/// with a coherent query context when `coherent` (camera rays), else the default.
///
/// # Safety
/// `scene` must be a live, committed scene.
#[inline]
pub unsafe fn intersect8(
    scene: sys::RTCScene,
    valid: &Valid8,
    rayhit: &mut sys::RTCRayHit8,
    coherent: bool,
) {
    #[cfg(embree3)]
    {
        let mut ctx = sys::RTCIntersectContext::default();
        // SAFETY: `ctx` is a live local; `scene` is committed (caller); `valid` has the 8
        // lanes the call reads; `rayhit` is a valid exclusive reference with the 32-byte
        // alignment bindgen gives `RTCRayHit8`.
        unsafe {
            sys::rtcInitIntersectContext(&mut ctx);
            if coherent {
                ctx.flags = sys::RTCIntersectContextFlags::RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
            }
            sys::rtcIntersect8(valid.0.as_ptr(), scene, &mut ctx, rayhit);
        }
    }
    #[cfg(embree4)]
    with_intersect_args(
        coherent.then_some(sys::RTCRayQueryFlags::RTC_RAY_QUERY_FLAG_COHERENT),
        // SAFETY: as in `intersect1`; `valid` has the 8 lanes the call reads.
        |args| unsafe { sys::rtcIntersect8(valid.0.as_ptr(), scene, rayhit, args) },
    );
}

/// `rtcOccluded8` with a default (incoherent) query context: the lanes of `ray` whose
/// `valid` entry is -1 get `tfar = -inf` where something is hit.
///
/// # Safety
/// `scene` must be a live, committed scene.
#[inline]
pub unsafe fn occluded8(scene: sys::RTCScene, valid: &Valid8, ray: &mut sys::RTCRay8) {
    #[cfg(embree3)]
    // SAFETY: `ctx` is live for the call; `scene` is committed (caller); `valid` has the 8
    // lanes the call reads; `ray` is a valid exclusive reference, aligned as bindgen gives it.
    with_context3(|ctx| unsafe { sys::rtcOccluded8(valid.0.as_ptr(), scene, ctx, ray) });
    #[cfg(embree4)]
    // SAFETY: as above, with `args` live for the call.
    with_occluded_args(|args| unsafe { sys::rtcOccluded8(valid.0.as_ptr(), scene, ray, args) });
}

/// `rtcOccluded1` with a default (incoherent) query context.
///
/// # Safety
/// `scene` must be a live, committed scene.
#[inline]
pub unsafe fn occluded1(scene: sys::RTCScene, ray: &mut sys::RTCRay) {
    #[cfg(embree3)]
    // SAFETY: `ctx` is live for the call; `scene` is committed (caller); `ray` is valid.
    with_context3(|ctx| unsafe { sys::rtcOccluded1(scene, ctx, ray) });
    #[cfg(embree4)]
    // SAFETY: as above, with `args` live for the call.
    with_occluded_args(|args| unsafe { sys::rtcOccluded1(scene, ray, args) });
}

/// Runs `query` with a fresh, initialised Embree 3 intersect context (incoherent).
#[cfg(embree3)]
#[inline(always)]
fn with_context3(query: impl FnOnce(&mut sys::RTCIntersectContext)) {
    let mut ctx = sys::RTCIntersectContext::default();
    // SAFETY: `ctx` is a live, exclusively borrowed local.
    unsafe { sys::rtcInitIntersectContext(&mut ctx) };
    query(&mut ctx);
}

/// Runs `query` with Embree 4 occluded arguments, initialised, their `context` a fresh
/// query context that lives as long as the call.
#[cfg(embree4)]
#[inline(always)]
fn with_occluded_args(query: impl FnOnce(&mut sys::RTCOccludedArguments)) {
    let mut ctx = sys::RTCRayQueryContext::default();
    let mut args = sys::RTCOccludedArguments::default();
    // SAFETY: both are live, exclusively borrowed locals.
    unsafe {
        sys::rtcInitRayQueryContext(&mut ctx);
        sys::rtcInitOccludedArguments(&mut args);
    }
    args.context = &mut ctx;
    query(&mut args);
}

/// What a user-geometry callback does with lane `valid` of its mask when the ray
/// misses the primitive.
#[inline(always)]
pub fn on_miss(valid: &mut i32) {
    #[cfg(embree3)]
    {
        let _ = valid;
    }
    #[cfg(embree4)]
    {
        *valid = 0;
    }
}
