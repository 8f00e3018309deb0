//! The Embree backend (placeholder until the safe layer lands).
use super::{Accel, AccelError, Hit};
use crate::math::Ray;
use crate::scene::Scene;

/// Embree-backed ray queries.
pub struct EmbreeAccel {
    inner: super::brute::BruteAccel,
}

impl Accel for EmbreeAccel {
    fn build(scene: &Scene) -> Result<Self, AccelError> {
        Ok(EmbreeAccel {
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
