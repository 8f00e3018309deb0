//! The shading stage's light connections and the batch of shadow queries that tests them.

use super::super::RayCounts;
use super::{Wavefront, lanes};
use crate::lanes::{F8, LANES, V3};
use crate::math::{Ray, Vec3};

/// The shadow rays of one light stage, and what each adds when it is clear.
#[derive(Default)]
pub(super) struct Shadows {
    pub ray: Vec<Ray>,
    pub except: Vec<u32>,
    /// The contribution, path weight included.
    pub value: Vec<Vec3>,
    pub pixel: Vec<u32>,
    pub occluded: Vec<bool>,
    /// The connections written by the last shading stage: entries `0..len` of `ray`,
    /// `except`, `value` and `pixel` (the arrays only grow; what lies past `len` is stale
    /// and never read).
    pub len: usize,
}

impl Shadows {
    /// Empties the list and makes room for the connections of `paths` paths (one at
    /// most each) and a run of [`LANES`] past them, which [`Shadows::push_lanes`] writes
    /// whole. The arrays grow to that and are never cut, so a stage writes no
    /// placeholders once they have grown.
    pub(super) fn reserve(&mut self, paths: usize) {
        let n = paths + LANES;
        if self.ray.len() < n {
            self.ray.resize(n, Ray::new(Vec3::ZERO, Vec3::ZERO));
            self.except.resize(n, 0);
            self.value.resize(n, Vec3::ZERO);
            self.pixel.resize(n, 0);
        }
        self.len = 0;
    }

    /// Appends the valid lanes of `links`, made by paths of weights `w` adding to pixels
    /// `pixel`: every lane is written at the end, each valid one moving the end past it,
    /// so no branch depends on which lanes are valid.
    #[inline(always)]
    pub(super) fn push_lanes(&mut self, links: &lanes::LinkLanes, w: V3<F8>, pixel: &[u32]) {
        let end = self.len;
        let (ray, except) = (
            &mut self.ray[end..end + LANES],
            &mut self.except[end..end + LANES],
        );
        let (value, px) = (
            &mut self.value[end..end + LANES],
            &mut self.pixel[end..end + LANES],
        );
        let v = w * links.value;
        let mut j = 0;
        for (k, &pixel) in pixel.iter().enumerate().take(LANES) {
            ray[j] = links.shadow(k);
            except[j] = links.light_shape.0[k];
            value[j] = v.lane(k);
            px[j] = pixel;
            j += (links.valid.0[k] & 1) as usize;
        }
        self.len += j;
    }

    /// Appends one connection.
    pub(super) fn push(&mut self, ray: Ray, except: u32, value: Vec3, pixel: u32) {
        let end = self.len;
        self.ray[end] = ray;
        self.except[end] = except;
        self.value[end] = value;
        self.pixel[end] = pixel;
        self.len += 1;
    }

    /// No connections.
    pub(super) fn clear(&mut self) {
        self.len = 0;
    }
}

impl Wavefront<'_, '_> {
    /// The shadow queries, and the light of the connections that are clear.
    #[inline(always)]
    pub(super) fn trace_shadows(
        &self,
        shadows: &mut Shadows,
        radiance: &mut [Vec3],
        counts: &mut RayCounts,
    ) {
        let n = shadows.len;
        shadows.occluded.resize(n, false);
        self.tracer.accel.occluded_batch(
            &shadows.ray[..n],
            &shadows.except[..n],
            &mut shadows.occluded,
        );
        counts.shadow += n as u64;
        for i in 0..n {
            if !shadows.occluded[i] {
                radiance[shadows.pixel[i] as usize] += shadows.value[i];
            }
        }
    }
}
