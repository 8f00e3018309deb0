//! The queries: closest hit (single rays and coherent packets) and occlusion, with
//! Embree's closed `[tnear, tfar]` turned into the half-open `[tmin, tmax)` of [`Accel`].

use super::compat::Valid8;
use super::{BUILD_QUALITY, EmbreeAccel, light_shapes};
use crate::accel::{Accel, AccelError, COHERENT_BATCH, Hit};
use crate::lanes::with_widest_isa;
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

/// Up to 8 rays as Embree's packet lanes: their fields, row by row (origin x, y, z,
/// direction x, y, z, `tmin`, `tmax`; lane `j` is `rays[j]`, zeros past the batch), and
/// which lanes Embree may see (`-1`: a valid ray inside [`EMBREE_FLT_LARGE`], as
/// [`Ray::is_valid`] and [`in_embree_range`] decide; `0` otherwise and past the batch).
/// The fields are moved as a transposition and the checks run lane-wise, which the
/// compiler turns into vector instructions, rather than ray by ray.
/// The batch methods call it inside [`with_widest_isa`] (AVX2 where the CPU has it, no
/// FMA: the same bits), since a trait object's caller cannot lend them its own copy.
#[inline(always)]
fn packet_lanes(rays: &[Ray]) -> ([[f32; 8]; 8], Valid8) {
    let mut f = [[0.0f32; 8]; 8];
    if let Ok(r) = <&[Ray; 8]>::try_from(rays) {
        // A full packet, row by row in registers: eight lanes stored whole.
        let row = |field: fn(&Ray) -> f32| -> [f32; 8] { std::array::from_fn(|j| field(&r[j])) };
        f = [
            row(|r| r.origin.x),
            row(|r| r.origin.y),
            row(|r| r.origin.z),
            row(|r| r.dir.x),
            row(|r| r.dir.y),
            row(|r| r.dir.z),
            row(|r| r.tmin),
            row(|r| r.tmax),
        ];
    } else {
        for (j, r) in rays.iter().take(8).enumerate() {
            let v = [
                r.origin.x, r.origin.y, r.origin.z, r.dir.x, r.dir.y, r.dir.z, r.tmin, r.tmax,
            ];
            for (row, x) in f.iter_mut().zip(v) {
                row[j] = x;
            }
        }
    }
    // Lane-wise over the rows, without short cuts, so that it stays in vector registers:
    // every component within Embree's bound (which NaN and infinities fail), a direction
    // of non-zero length, `0 <= tmin < tmax`.
    let mut ok: [bool; 8] = std::array::from_fn(|j| j < rays.len());
    for row in &f[..6] {
        for (ok, x) in ok.iter_mut().zip(row) {
            *ok &= x.abs() <= EMBREE_FLT_LARGE;
        }
    }
    for (j, ok) in ok.iter_mut().enumerate() {
        let len2 = f[3][j] * f[3][j] + f[4][j] * f[4][j] + f[5][j] * f[5][j];
        let (tmin, tmax) = (f[6][j], f[7][j]);
        *ok &= (len2 > 0.0) & (tmin >= 0.0) & (tmin < tmax);
    }
    // The lanes Embree must not see hold zeros, as they did before it was told.
    for row in &mut f {
        for (x, &ok) in row.iter_mut().zip(&ok) {
            *x = if ok { *x } else { 0.0 };
        }
    }
    let valid = Valid8(ok.map(|ok| -i32::from(ok)));
    (f, valid)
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
        with_widest_isa(
            #[inline(always)]
            || self.intersect_packet(rays, hits, true),
        );
    }

    // Incoherent 8-wide packets: against one rtcIntersect1 per ray, the bundled scene's
    // render (80x60, 4 passes, wavefront loop) takes 9.3 M fewer instructions (callgrind),
    // and with the shadow packets below 12 % less CPU time at 400x300.
    fn intersect_batch(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), hits.len(), "one hit per ray");
        with_widest_isa(
            #[inline(always)]
            || {
                for (rays, hits) in rays.chunks(8).zip(hits.chunks_mut(8)) {
                    self.intersect_packet(rays, hits, false);
                }
            },
        );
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
        with_widest_isa(
            #[inline(always)]
            || {
                for ((rays, except), out) in rays
                    .chunks(8)
                    .zip(except.chunks(8))
                    .zip(occluded.chunks_mut(8))
                {
                    self.occluded_packet(rays, except, out);
                }
            },
        );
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
    #[inline(always)]
    fn intersect_packet(&self, rays: &[Ray], hits: &mut [Option<Hit>], coherent: bool) {
        if !self.packets {
            for (ray, hit) in rays.iter().zip(hits.iter_mut()) {
                *hit = self.intersect(ray);
            }
            return;
        }
        // Lanes past the batch, and rays Embree must not see, stay invalid (0); their
        // fields are never read.
        let (f, valid) = packet_lanes(rays);
        let mut rh = sys::RTCRayHit8::default();
        let r = &mut rh.ray;
        [
            r.org_x, r.org_y, r.org_z, r.dir_x, r.dir_y, r.dir_z, r.tnear, r.tfar,
        ] = f;
        r.mask = [u32::MAX; 8];
        rh.hit.geomID = [sys::RTC_INVALID_GEOMETRY_ID; 8];
        rh.hit.primID = [sys::RTC_INVALID_GEOMETRY_ID; 8];
        rh.hit.instID[0] = [sys::RTC_INVALID_GEOMETRY_ID; 8];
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
    #[inline(always)]
    fn occluded_packet(&self, rays: &[Ray], except: &[u32], occluded: &mut [bool]) {
        let (f, valid) = packet_lanes(rays);
        let mut r = sys::RTCRay8::default();
        [
            r.org_x, r.org_y, r.org_z, r.dir_x, r.dir_y, r.dir_z, r.tnear, r.tfar,
        ] = f;
        for (i, &shape) in except.iter().enumerate().take(8) {
            if valid.0[i] != 0 {
                let own = self.own_mask.get(shape as usize).copied().unwrap_or(0);
                r.mask[i] = !own;
                r.tfar[i] = occlusion_tfar(r.tfar[i]);
            }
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
        let mut r = embree_ray(ray, occlusion_tfar(ray.tmax), mask);
        self.scene.occluded1(&mut r);
        r.tfar == f32::NEG_INFINITY
    }
}

/// Embree's closed `[tnear, tfar]` for an occlusion query over the half-open
/// `[tmin, tmax)`: the float below a finite `tmax`.
#[inline]
fn occlusion_tfar(tmax: f32) -> f32 {
    if tmax.is_finite() {
        tmax.next_down()
    } else {
        tmax
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;

    /// The lane-wise checks of [`packet_lanes`] say what [`Ray::is_valid`] and
    /// [`in_embree_range`] say, ray by ray, for the edge cases of each (NaN and infinite
    /// components, a zero direction, a negative `tmin`, an empty interval, a component past
    /// Embree's bound), and lanes past the batch are off with zero fields.
    #[test]
    fn packet_lanes_check_what_single_rays_check() {
        let (o, d) = (Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.0, 0.5, -1.0));
        let big = 2.0 * EMBREE_FLT_LARGE;
        let rays = [
            Ray::new(o, d),
            Ray::new(o, Vec3::new(f32::NAN, 0.0, 1.0)),
            Ray::new(Vec3::new(f32::INFINITY, 0.0, 0.0), d),
            Ray::new(o, Vec3::ZERO),
            Ray::segment(o, d, -1.0, 2.0),
            Ray::segment(o, d, 2.0, 2.0),
            Ray::new(Vec3::new(0.0, big, 0.0), d),
            Ray::new(o, Vec3::new(0.0, 0.0, -big)),
            Ray::segment(o, d, 0.5, f32::INFINITY),
            Ray::segment(o, d, f32::NAN, 1.0),
        ];
        for batch in [&rays[..8], &rays[2..], &rays[..3]] {
            let (f, valid) = packet_lanes(batch);
            for j in 0..8 {
                let want = batch
                    .get(j)
                    .is_some_and(|r| r.is_valid() && in_embree_range(r));
                assert_eq!(valid.0[j] != 0, want, "lane {j} of {:?}", batch.get(j));
                if j >= batch.len() || !want {
                    assert!(f.iter().all(|row| row[j] == 0.0), "lane {j} not zeroed");
                }
            }
        }
        let (_, valid) = packet_lanes(&rays[..1]);
        assert_eq!(valid.0, [-1, 0, 0, 0, 0, 0, 0, 0]);
    }
}
