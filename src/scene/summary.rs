//! A human-readable description of a scene (`pathlight check SCENE`).

use super::{Scene, Shape};
use std::fmt::Write;

impl Scene {
    /// A multi-line summary: image size, camera, primitives by kind, triangles,
    /// materials, lights and bounds.
    pub fn summary(&self) -> String {
        let (mut meshes, mut spheres, mut cylinders, mut smooth) = (0, 0, 0, 0);
        for s in &self.shapes {
            match s {
                Shape::Mesh(m) => {
                    meshes += 1;
                    smooth += usize::from(!m.normals.is_empty());
                }
                Shape::Sphere(_) => spheres += 1,
                Shape::Cylinder(_) => cylinders += 1,
            }
        }
        let c = &self.camera;
        let fov = 2.0 * c.ry.atan().to_degrees();
        let forward = -(c.orientation * crate::math::Vec3::Z);
        let mut out = String::new();
        // Writing to a String cannot fail.
        let _ = writeln!(out, "image      {} x {} pixels", self.width, self.height);
        let _ = writeln!(
            out,
            "camera     eye ({:.3}, {:.3}, {:.3}), looking along ({:.3}, {:.3}, {:.3}), vertical fov {fov:.1} deg",
            c.eye.x, c.eye.y, c.eye.z, forward.x, forward.y, forward.z
        );
        let _ = writeln!(
            out,
            "primitives {} ({meshes} meshes of which {smooth} smooth, {spheres} spheres, {cylinders} cylinders)",
            self.shapes.len()
        );
        let _ = writeln!(out, "triangles  {}", self.triangle_count());
        let _ = writeln!(out, "materials  {}", self.materials.len());
        let _ = writeln!(out, "lights     {}", self.lights.len());
        for l in &self.lights {
            let _ = writeln!(
                out,
                "           sphere at ({:.3}, {:.3}, {:.3}), radius {:.3}, radiance ({}, {}, {})",
                l.center.x,
                l.center.y,
                l.center.z,
                l.radius,
                l.radiance.x,
                l.radiance.y,
                l.radiance.z
            );
        }
        if self.shapes.is_empty() {
            let _ = write!(out, "bounds     (empty scene)");
        } else {
            let (lo, hi) = self.bounds();
            let _ = write!(
                out,
                "bounds     ({:.3}, {:.3}, {:.3}) to ({:.3}, {:.3}, {:.3})",
                lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
            );
        }
        out
    }
}
