//! A deterministic scene and ray set for backend tests and the ray benchmark: a few
//! thousand triangles (smooth and flat icospheres, a floor grid, a box), spheres and
//! capped cylinders, and rays chosen to stress the awkward cases — grazing, in-plane,
//! edge-aimed, and secondary rays leaving surfaces through [`offset_ray_origin`](crate::math::offset_ray_origin).
#![forbid(unsafe_code)]

mod meshes;
mod rays;

pub use meshes::{box_mesh, grid, icosphere, quad};
pub use rays::{RayKind, TestRay, rays};

use crate::camera::Camera;
use crate::material::Material;
use crate::math::{Quat, Vec3};
use crate::scene::{Cylinder, Scene, Shape, Sphere, SphereLight};

/// SplitMix64 (Steele, Lea and Flood 2014): tiny, fast and good enough for test data.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (((self.next_u64() >> 32) * n as u64) >> 32) as usize
    }

    /// Uniform on the unit sphere.
    pub fn unit_vector(&mut self) -> Vec3 {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, std::f32::consts::TAU);
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    /// Uniform in the box `[lo, hi)`.
    pub fn in_box(&mut self, lo: Vec3, hi: Vec3) -> Vec3 {
        Vec3::new(
            self.range(lo.x, hi.x),
            self.range(lo.y, hi.y),
            self.range(lo.z, hi.z),
        )
    }
}

/// A scene holding `shapes` (material 0 diffuse, material 1 emissive) and a fixed camera.
/// Spheres with material 1 are registered as lights.
pub fn scene_with(shapes: Vec<Shape>) -> Scene {
    let lights = shapes
        .iter()
        .enumerate()
        .filter_map(|(i, s)| match s {
            Shape::Sphere(sp) if sp.material == 1 => Some(SphereLight {
                shape: i as u32,
                center: sp.center,
                radius: sp.radius,
                radiance: Vec3::splat(5.0),
            }),
            _ => None,
        })
        .collect();
    Scene {
        width: 64,
        height: 64,
        camera: Camera {
            eye: Vec3::new(0.0, 0.0, 10.0),
            orientation: Quat::IDENTITY,
            ry: 0.5,
        },
        materials: vec![
            Material::diffuse(Vec3::splat(0.5)),
            Material::light(Vec3::splat(5.0)),
        ],
        shapes,
        lights,
    }
}

/// The standard test scene: 2764 triangles in four meshes, three spheres (one a
/// light) and two cylinders (one axis-aligned, one tilted), inside roughly `[-4, 4]³`.
pub fn scene() -> Scene {
    scene_with(vec![
        Shape::Mesh(icosphere(Vec3::new(-1.5, 0.2, 0.3), 1.0, 3, 0, true)),
        Shape::Mesh(grid(
            Vec3::new(-4.0, -1.5, -4.0),
            Vec3::new(8.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 8.0),
            24,
            24,
            0,
        )),
        Shape::Mesh(box_mesh(
            Vec3::new(1.0, -1.0, -3.0),
            Vec3::new(2.5, 0.5, -1.5),
            0,
        )),
        Shape::Mesh(icosphere(Vec3::new(2.0, 1.5, 1.0), 0.7, 2, 0, false)),
        Shape::Sphere(Sphere {
            center: Vec3::new(0.5, 1.0, -0.5),
            radius: 0.8,
            material: 0,
        }),
        Shape::Sphere(Sphere {
            center: Vec3::new(-2.5, -1.0, 2.5),
            radius: 0.3,
            material: 0,
        }),
        Shape::Sphere(Sphere {
            center: Vec3::new(0.0, 3.5, 0.0),
            radius: 0.5,
            material: 1,
        }),
        Shape::Cylinder(Cylinder {
            base: Vec3::new(1.5, -1.2, 2.2),
            axis: Vec3::new(0.0, 2.0, 0.0),
            radius: 0.4,
            material: 0,
        }),
        Shape::Cylinder(Cylinder {
            base: Vec3::new(-2.8, -1.0, -2.5),
            axis: Vec3::new(1.0, 1.5, 0.8),
            radius: 0.35,
            material: 0,
        }),
    ])
}
