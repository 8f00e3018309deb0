//! Scenes that need no files: the course's test scene compiled into the binary, and an
//! analytic scene whose centre pixel has a known radiance.

use super::mesh::box_mesh;
use super::scn::{LoadedScene, parse_scene};
use super::source::MemoryMeshes;
use super::{Scene, Shape, Sphere, SphereLight};
use crate::camera::Camera;
use crate::material::Material;
use crate::math::{Quat, Vec3};
use std::path::Path;

/// The test scene's text (`scenes/testscene.scn`).
pub(crate) const TEST_SCENE: &str = include_str!("../../scenes/testscene.scn");
const DWARF_OBJ: &[u8] = include_bytes!("../../scenes/meshes/dwarf.obj");
const BUNNY_PLY: &[u8] = include_bytes!("../../scenes/meshes/bunny.ply");

/// The course's test scene (room, table, sphere, dwarf, bunny), parsed from the copy of
/// `scenes/testscene.scn` and its meshes embedded in the binary.
pub fn bundled_test_scene() -> LoadedScene {
    let files = MemoryMeshes::new()
        .with("meshes/dwarf.obj", DWARF_OBJ)
        .with("meshes/bunny.ply", BUNNY_PLY);
    // The text and meshes are fixed at compile time and a test parses them, so failure
    // here can only be a bug in this crate, not bad input.
    let mut loaded = parse_scene("testscene.scn", TEST_SCENE, Path::new(""), &files)
        .expect("the bundled test scene parses");
    loaded.source = "testscene.scn (bundled)".to_string();
    loaded
}

/// A scene with a closed-form answer: one sphere light of radiance `le` and radius
/// `radius`, centred at height `d` over a large Lambertian floor (the plane z = 0) of
/// albedo `rho`, seen by a camera at height `(d − radius) / 2`, looking straight down
/// (−z) with a narrow field of view (tan(fov/2) = 0.01) on a 64 × 64 image.
///
/// The floor point below the light sees only the sphere (the camera is a point and
/// blocks nothing; there is no other geometry), which subtends a cone of half-angle
/// `asin(radius / d)` around the normal, so its irradiance is `π·le·radius²/d²` and the
/// radiance toward the camera, seen by the centre pixel, is exactly
/// `rho · le · radius² / d²` (per channel). Over the centre pixel's footprint the value
/// varies by a relative ~1.5·(x/d)² with x ≤ 0.01·h: below 1e-4 for any sensible input.
///
/// Expects finite inputs with `le ≥ 0`, `radius > 0`, `d > radius`, `0 ≤ rho ≤ 1`;
/// `scenes/analytic.scn` is the same scene with `le = 16, radius = 1, d = 4, rho = 0.5`
/// (centre radiance 0.5).
pub fn analytic_scene(le: f32, radius: f32, d: f32, rho: f32) -> Scene {
    let half = 100.0 * d.max(1.0);
    let floor = box_mesh(Vec3::new(-half, -half, -1.0), Vec3::new(half, half, 0.0), 0);
    let center = Vec3::new(0.0, 0.0, d);
    Scene {
        width: 64,
        height: 64,
        camera: Camera {
            eye: Vec3::new(0.0, 0.0, 0.5 * (d - radius)),
            // The identity orientation looks along −z with +y up.
            orientation: Quat::IDENTITY,
            ry: 0.01,
        },
        materials: vec![
            Material::diffuse(Vec3::splat(rho)),
            Material::light(Vec3::splat(le)),
        ],
        shapes: vec![
            Shape::Mesh(floor),
            Shape::Sphere(Sphere {
                center,
                radius,
                material: 1,
            }),
        ],
        lights: vec![SphereLight {
            shape: 1,
            center,
            radius,
            radiance: Vec3::splat(le),
        }],
    }
}

/// A closed diffuse sphere (radius `big`, albedo `rho`) around a sphere light (radiance
/// `le`, radius `r`) at its centre; the camera, between the two, looks at the wall.
///
/// Every wall point sees the light over the projected solid angle `π s`, `s = (r/big)²`,
/// and the (uniformly lit) wall over the rest, so the wall's radiance solves
/// `L = ρ (Le s + L (1 − s))`: `L = ρ Le s / (1 − ρ (1 − s))`, a sum over every bounce,
/// returned beside the scene (a 1 × 1 image; every pixel of a larger one sees the same).
pub fn closed_sphere_scene(le: f32, r: f32, big: f32, rho: f32) -> (Scene, f64) {
    let light = Sphere {
        center: Vec3::ZERO,
        radius: r,
        material: 1,
    };
    let wall = Sphere {
        center: Vec3::ZERO,
        radius: big,
        material: 0,
    };
    let scene = Scene {
        width: 1,
        height: 1,
        camera: Camera {
            eye: Vec3::new(0.0, 0.0, 0.5 * (r + big)),
            orientation: Quat::from_rotation_x(std::f32::consts::PI),
            ry: 1e-4,
        },
        materials: vec![
            Material::diffuse(Vec3::splat(rho)),
            Material::light(Vec3::splat(le)),
        ],
        shapes: vec![Shape::Sphere(wall), Shape::Sphere(light)],
        lights: vec![SphereLight {
            shape: 1,
            center: light.center,
            radius: r,
            radiance: Vec3::splat(le),
        }],
    };
    let (rho, le, s) = (rho as f64, le as f64, (r as f64 / big as f64).powi(2));
    (scene, rho * le * s / (1.0 - rho * (1.0 - s)))
}
