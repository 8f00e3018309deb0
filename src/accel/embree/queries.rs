//! The queries: closest hit (single rays and coherent packets) and occlusion, with
//! Embree's closed `[tnear, tfar]` turned into the half-open `[tmin, tmax)` of [`Accel`].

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
        if !self.packets {
            for (ray, hit) in rays.iter().zip(hits.iter_mut()) {
                *hit = self.intersect(ray);
            }
            return;
        }
        // Lanes past the batch, and rays Embree must not see, stay invalid (0); their
        // fields are never read.
        let mut valid = [0i32; 8];
        let mut rh = sys::RTCRayHit8::default();
        for (i, ray) in rays.iter().enumerate() {
            if !ray.is_valid() || !in_embree_range(ray) {
                continue;
            }
            valid[i] = -1;
            let r = &mut rh.ray;
            (r.org_x[i], r.org_y[i], r.org_z[i]) = (ray.origin.x, ray.origin.y, ray.origin.z);
            (r.dir_x[i], r.dir_y[i], r.dir_z[i]) = (ray.dir.x, ray.dir.y, ray.dir.z);
            (r.tnear[i], r.tfar[i], r.time[i]) = (ray.tmin, ray.tmax, 0.0);
            (r.mask[i], r.id[i], r.flags[i]) = (u32::MAX, 0, 0);
            rh.hit.geomID[i] = sys::RTC_INVALID_GEOMETRY_ID;
            rh.hit.primID[i] = sys::RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0][i] = sys::RTC_INVALID_GEOMETRY_ID;
        }
        if valid.iter().any(|&v| v != 0) {
            self.scene.intersect8(&valid, &mut rh);
        }
        for (i, (ray, hit)) in rays.iter().zip(hits.iter_mut()).enumerate() {
            let h = &rh.hit;
            *hit = (valid[i] != 0)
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

    fn occluded(&self, ray: &Ray) -> bool {
        self.occluded_masked(ray, u32::MAX)
    }

    fn occluded_except(&self, ray: &Ray, except: u32) -> bool {
        let own = self.own_mask.get(except as usize).copied().unwrap_or(0);
        self.occluded_masked(ray, !own)
    }
}

impl EmbreeAccel {
    /// Any hit on a geometry whose mask shares a bit with `mask`.
    #[inline]
    fn occluded_masked(&self, ray: &Ray, mask: u32) -> bool {
        if !ray.is_valid() || !in_embree_range(ray) {
            return false;
        }
        let tfar = if ray.tmax.is_finite() {
            ray.tmax.next_down()
        } else {
            ray.tmax
        };
        let mut r = embree_ray(ray, tfar, mask);
        self.scene.occluded1(&mut r);
        r.tfar == f32::NEG_INFINITY
    }
}
