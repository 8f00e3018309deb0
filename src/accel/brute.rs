//! The brute-force reference backend: every ray tests every primitive. Slow and simple,
//! it is the ground truth the other backends are tested against.
#![forbid(unsafe_code)]

use super::{Accel, AccelError, Hit, shapes};
use crate::math::Ray;
use crate::scene::{Scene, Shape};

/// A backend that loops over all primitives.
pub struct BruteAccel {
    shapes: Vec<Shape>,
}

impl Accel for BruteAccel {
    fn build(scene: &Scene) -> Result<Self, AccelError> {
        Ok(BruteAccel {
            shapes: scene.shapes.clone(),
        })
    }

    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.closest_except(ray, None)
    }

    fn occluded(&self, ray: &Ray) -> bool {
        self.intersect(ray).is_some()
    }

    fn occluded_except(&self, ray: &Ray, except: u32) -> bool {
        self.closest_except(ray, Some(except)).is_some()
    }
}

impl BruteAccel {
    /// The closest hit on any shape but `except`.
    fn closest_except(&self, ray: &Ray, except: Option<u32>) -> Option<Hit> {
        if !ray.is_valid() {
            return None;
        }
        let mut r = *ray;
        let mut best = None;
        for (g, shape) in self.shapes.iter().enumerate() {
            let g = g as u32;
            if Some(g) == except {
                continue;
            }
            match shape {
                Shape::Sphere(s) => {
                    if let Some(t) = shapes::intersect_sphere(&r, s) {
                        r.tmax = t;
                        best = Some(Hit {
                            t,
                            geom: g,
                            prim: 0,
                            u: 0.0,
                            v: 0.0,
                        });
                    }
                }
                Shape::Cylinder(c) => {
                    if let Some((t, part)) = shapes::intersect_cylinder(&r, c) {
                        r.tmax = t;
                        best = Some(Hit {
                            t,
                            geom: g,
                            prim: part as u32,
                            u: 0.0,
                            v: 0.0,
                        });
                    }
                }
                Shape::Mesh(m) => {
                    for (i, tri) in m.triangles.iter().enumerate() {
                        let [a, b, c] = tri.map(|k| m.positions[k as usize]);
                        if let Some((t, u, v)) = shapes::intersect_triangle(&r, a, b, c) {
                            r.tmax = t;
                            best = Some(Hit {
                                t,
                                geom: g,
                                prim: i as u32,
                                u,
                                v,
                            });
                        }
                    }
                }
            }
        }
        best
    }
}
