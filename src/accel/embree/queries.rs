//! The queries: closest hit (single rays and coherent packets) and occlusion, with
//! Embree's closed `[tnear, tfar]` turned into the half-open `[tmin, tmax)` of [`Accel`].

use super::compat::Valid8;
use super::{BUILD_QUALITY, EmbreeAccel, light_shapes};
use crate::accel::{Accel, AccelError, COHERENT_BATCH, Hit};
use crate::math::Ray;
use embree_sys as sys;

/// Embree's bound on ray origin and direction components (`FLT_LARGE`): a ray beyond it
/// fails Embree's `ray.valid()` assertion, which aborts the process in builds with
/// assertions on (Debian's). Such rays miss; `.scn` scenes stay far inside the bound.
const EMBREE_FLT_LARGE: f32 = 1.844e18;

fn in_embree_range(ray: &Ray) -> bool {
    ray.origin.abs().max(ray.dir.abs()).max_element() <= EMBREE_FLT_LARGE
}

/// An Embree ray over `[tmin, tfar]` that tests the geometries with a bit of `mask`.
fn embree_ray(ray: &Ray, tfar: f32, mask: u32) -> sys::RTCRay {
    sys::RTCRay {
        org_x: ray.origin.x,
        org_y: ray.origin.y,
        org_z: ray.origin.z,
        tnear: ray.tmin,
        dir_x: ray.dir.x,
        dir_y: ray.dir.y,
        dir_z: ray.dir.z,
        time: 0.0,
        tfar,
        mask,
        id: 0,
        flags: 0,
    }
}

/// The hit Embree reported for `ray` (geometry `geom`, or none), kept when its `t` is
/// inside the ray's half-open interval (Embree's own is closed at `tfar`).
#[inline]
fn hit_in(ray: &Ray, t: f32, geom: u32, prim: u32, u: f32, v: f32) -> Option<Hit> {
    (geom != sys::RTC_INVALID_GEOMETRY_ID && t < ray.tmax).then_some(Hit {
        t,
        geom,
        prim,
        u,
        v,
    })
}

impl Accel for EmbreeAccel {
    fn build(scene: &crate::scene::Scene) -> Result<Self, AccelError> {
        EmbreeAccel::with_config(&scene.shapes, &light_shapes(scene), None, BUILD_QUALITY)
    }

    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if !ray.is_valid() || !in_embree_range(ray) {
            return None;
        }
        let mut rayhit = sys::RTCRayHit {
            ray: embree_ray(ray, ray.tmax, u32::MAX),
            hit: sys::RTCHit {
                geomID: sys::RTC_INVALID_GEOMETRY_ID,
                primID: sys::RTC_INVALID_GEOMETRY_ID,
                ..Default::default()
            },
        };
        rayhit.hit.instID.fill(sys::RTC_INVALID_GEOMETRY_ID);
        self.scene.intersect1(&mut rayhit);
        let h = &rayhit.hit;
        hit_in(ray, rayhit.ray.tfar, h.geomID, h.primID, h.u, h.v)
    }

    fn intersect_coherent(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert!(
            rays.len() <= COHERENT_BATCH && hits.len() == rays.len(),
            "batch size"
        );
        self.intersect_packet(rays, hits, true);
    }

    // Incoherent 8-wide packets: against one rtcIntersect1 per ray, the bundled scene's
    // render (80x60, 4 passes, wavefront loop) takes 9.3 M fewer instructions (callgrind),
    // and with the shadow packets below 12 % less CPU time at 400x300.
    fn intersect_batch(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), hits.len(), "one hit per ray");
        for (rays, hits) in rays.chunks(8).zip(hits.chunks_mut(8)) {
            self.intersect_packet(rays, hits, false);
        }
    }

    // Incoherent 8-wide packets: 15.5 M fewer instructions than one rtcOccluded1 per ray
    // in the same render.
    fn occluded_batch(&self, rays: &[Ray], except: &[u32], occluded: &mut [bool]) {
        assert!(
            rays.len() == except.len() && rays.len() == occluded.len(),
            "one shape and one answer per ray"
        );
        if !self.packets {
            for ((ray, &shape), out) in rays.iter().zip(except).zip(occluded.iter_mut()) {
                *out = self.occluded_except(ray, shape);
            }
            return;
        }
        for ((rays, except), out) in rays
            .chunks(8)
            .zip(except.chunks(8))
            .zip(occluded.chunks_mut(8))
        {
            self.occluded_packet(rays, except, out);
        }
    }

    fn occluded(&self, ray: &Ray) -> bool {
        self.occluded_masked(ray, u32::MAX)
    }

    fn occluded_except(&self, ray: &Ray, except: u32) -> bool {
        let own = self.own_mask.get(except as usize).copied().unwrap_or(0);
        self.occluded_masked(ray, !own)
    }
}

impl EmbreeAccel {
    /// The closest hits of up to 8 rays as one `rtcIntersect8` packet (coherent or not),
    /// or one at a time where the library has no native 8-wide kernels.
    fn intersect_packet(&self, rays: &[Ray], hits: &mut [Option<Hit>], coherent: bool) {
        if !self.packets {
            for (ray, hit) in rays.iter().zip(hits.iter_mut()) {
                *hit = self.intersect(ray);
            }
            return;
        }
        // Lanes past the batch, and rays Embree must not see, stay invalid (0); their
        // fields are never read.
        let mut valid = Valid8::default();
        let mut rh = sys::RTCRayHit8::default();
        for (i, ray) in rays.iter().enumerate() {
            if !ray.is_valid() || !in_embree_range(ray) {
                continue;
            }
            valid.0[i] = -1;
            let r = &mut rh.ray;
            (r.org_x[i], r.org_y[i], r.org_z[i]) = (ray.origin.x, ray.origin.y, ray.origin.z);
            (r.dir_x[i], r.dir_y[i], r.dir_z[i]) = (ray.dir.x, ray.dir.y, ray.dir.z);
            (r.tnear[i], r.tfar[i], r.time[i]) = (ray.tmin, ray.tmax, 0.0);
            (r.mask[i], r.id[i], r.flags[i]) = (u32::MAX, 0, 0);
            rh.hit.geomID[i] = sys::RTC_INVALID_GEOMETRY_ID;
            rh.hit.primID[i] = sys::RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0][i] = sys::RTC_INVALID_GEOMETRY_ID;
        }
        if valid.0.iter().any(|&v| v != 0) {
            self.scene.intersect8(&valid, &mut rh, coherent);
        }
        for (i, (ray, hit)) in rays.iter().zip(hits.iter_mut()).enumerate() {
            let h = &rh.hit;
            *hit = (valid.0[i] != 0)
                .then(|| {
                    hit_in(
                        ray,
                        rh.ray.tfar[i],
                        h.geomID[i],
                        h.primID[i],
                        h.u[i],
                        h.v[i],
                    )
                })
                .flatten();
        }
    }

    /// [`Accel::occluded_except`] of up to 8 shadow rays as one `rtcOccluded8` packet.
    fn occluded_packet(&self, rays: &[Ray], except: &[u32], occluded: &mut [bool]) {
        let mut valid = Valid8::default();
        let mut r = sys::RTCRay8::default();
        for (i, (ray, &shape)) in rays.iter().zip(except).enumerate() {
            if !ray.is_valid() || !in_embree_range(ray) {
                continue;
            }
            valid.0[i] = -1;
            let own = self.own_mask.get(shape as usize).copied().unwrap_or(0);
            (r.org_x[i], r.org_y[i], r.org_z[i]) = (ray.origin.x, ray.origin.y, ray.origin.z);
            (r.dir_x[i], r.dir_y[i], r.dir_z[i]) = (ray.dir.x, ray.dir.y, ray.dir.z);
            (r.tnear[i], r.tfar[i], r.time[i]) = (ray.tmin, occlusion_tfar(ray), 0.0);
            (r.mask[i], r.id[i], r.flags[i]) = (!own, 0, 0);
        }
        if valid.0.iter().any(|&v| v != 0) {
            self.scene.occluded8(&valid, &mut r);
        }
        for (i, out) in occluded.iter_mut().enumerate() {
            *out = valid.0[i] != 0 && r.tfar[i] == f32::NEG_INFINITY;
        }
    }

    /// Any hit on a geometry whose mask shares a bit with `mask`.
    #[inline]
    fn occluded_masked(&self, ray: &Ray, mask: u32) -> bool {
        if !ray.is_valid() || !in_embree_range(ray) {
            return false;
        }
        let mut r = embree_ray(ray, occlusion_tfar(ray), mask);
        self.scene.occluded1(&mut r);
        r.tfar == f32::NEG_INFINITY
    }
}

/// Embree's closed `[tnear, tfar]` for an occlusion query over the half-open
/// `[tmin, tmax)`: the float below a finite `tmax`.
#[inline]
fn occlusion_tfar(ray: &Ray) -> f32 {
    if ray.tmax.is_finite() {
        ray.tmax.next_down()
    } else {
        ray.tmax
    }
}
