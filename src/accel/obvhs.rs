//! The obvhs backend (placeholder until the CWBVH lands).
use super::{Accel, AccelError, Hit};
use crate::math::Ray;
use crate::scene::Scene;

/// obvhs-backed ray queries.
pub struct ObvhsAccel {
    inner: super::brute::BruteAccel,
}

impl Accel for ObvhsAccel {
    fn build(scene: &Scene) -> Result<Self, AccelError> {
        Ok(ObvhsAccel {
            inner: super::brute::BruteAccel::build(scene)?,
        })
    }
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.inner.intersect(ray)
    }
    fn occluded(&self, ray: &Ray) -> bool {
        self.inner.occluded(ray)
    }
}
