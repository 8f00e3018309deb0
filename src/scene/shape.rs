//! The primitives a scene is made of. Boxes become 12-triangle meshes when parsed.

use crate::math::Vec3;

/// A triangle mesh with optional per-vertex normals (for smooth shading).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    /// Either empty (flat shading with face normals) or one unit normal per position.
    pub normals: Vec<Vec3>,
    /// Vertex indices; every index is `< positions.len()` and no triangle has zero area.
    pub triangles: Vec<[u32; 3]>,
    pub material: u32,
}

/// A sphere (an object, or a light when its material emits).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
    pub material: u32,
}

/// A cylinder from `base` to `base + axis`, closed at both ends by flat disks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    pub base: Vec3,
    pub axis: Vec3,
    pub radius: f32,
    pub material: u32,
}

/// Which part of a [`Cylinder`] a hit is on (reported as the hit's `prim`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum CylinderPart {
    /// The curved side.
    Side = 0,
    /// The disk at `base` (normal `-axis`).
    Base = 1,
    /// The disk at `base + axis` (normal `+axis`).
    Top = 2,
}

impl CylinderPart {
    /// The part for a hit's `prim`; anything unknown is treated as the side.
    pub fn from_u32(v: u32) -> Self {
        match v {
            1 => CylinderPart::Base,
            2 => CylinderPart::Top,
            _ => CylinderPart::Side,
        }
    }
}

impl Cylinder {
    /// Outward unit normal at a point `p` on the given part.
    pub fn normal_at(&self, p: Vec3, part: CylinderPart) -> Vec3 {
        let a = self.axis.normalize();
        match part {
            CylinderPart::Base => -a,
            CylinderPart::Top => a,
            CylinderPart::Side => {
                let d = p - self.base;
                (d - d.dot(a) * a).normalize_or(crate::math::Frame::from_z(a).x)
            }
        }
    }
}

/// One primitive of the scene.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Mesh(Mesh),
    Sphere(Sphere),
    Cylinder(Cylinder),
}

impl Shape {
    /// Index of the shape's material.
    pub fn material(&self) -> u32 {
        match self {
            Shape::Mesh(m) => m.material,
            Shape::Sphere(s) => s.material,
            Shape::Cylinder(c) => c.material,
        }
    }

    /// Axis-aligned bounds as (min, max).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        match self {
            Shape::Sphere(s) => (
                s.center - Vec3::splat(s.radius),
                s.center + Vec3::splat(s.radius),
            ),
            Shape::Cylinder(c) => c.bounds(),
            Shape::Mesh(m) => m.positions.iter().fold(
                (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |(lo, hi), p| (lo.min(*p), hi.max(*p)),
            ),
        }
    }
}

impl Cylinder {
    /// True when `p` lies within `rel · max(length, radius)` of one of the two rims (the
    /// circles where the side meets a cap): where rounding decides which part is hit.
    pub fn near_rim(&self, p: Vec3, rel: f32) -> bool {
        let len = self.axis.length();
        let a = self.axis / len;
        let d = p - self.base;
        let h = d.dot(a);
        let radial = (d - h * a).length();
        let eps = rel * len.max(self.radius);
        h.abs().min((h - len).abs()) < eps && (radial - self.radius).abs() < eps
    }

    /// Tight bounds of the two end disks.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let a = self.axis.normalize();
        // Half-extent of a disk of radius r with normal a along each world axis.
        let e = self.radius * (Vec3::ONE - a * a).max(Vec3::ZERO).powf(0.5);
        let top = self.base + self.axis;
        ((self.base - e).min(top - e), (self.base + e).max(top + e))
    }
}

impl Mesh {
    /// Bounds of one triangle.
    pub fn triangle_bounds(&self, i: usize) -> (Vec3, Vec3) {
        let [a, b, c] = self.triangles[i].map(|k| self.positions[k as usize]);
        (a.min(b).min(c), a.max(b).max(c))
    }
}
