//! The scene model: primitives, materials, sphere lights and the camera, and the one
//! backend-independent step that turns a backend's [`Hit`] into a shading point.
//!
//! `scene/` knows no backend: backends (`accel/`) build from [`Scene::shapes`] and report
//! hits in the vocabulary defined here.
#![forbid(unsafe_code)]

mod bundled;
mod emitters;
mod error;
mod hash;
pub(crate) mod icosahedron;
pub mod mesh;
mod scale;
mod scn;
mod shape;
mod source;
mod summary;

pub use bundled::{analytic_scene, bundled_test_scene, closed_sphere_scene};
pub use error::SceneError;
pub use mesh::box_mesh;
pub use scale::{scale_scene, write_scale_series};
pub use scn::{
    LoadedScene, MAX_SCREEN_PIXELS, MAX_SCREEN_SIDE, load_scene, load_scene_limited, parse_scene,
};
pub use shape::{Cylinder, CylinderPart, Mesh, Shape, Sphere};
pub use source::{DiskMeshes, MAX_FILE_SIZE, MemoryMeshes, MeshSource, read_file_bounded};

/// Loads the `.scn` file at `path` (scene and mesh files of at most `max_file_size` bytes),
/// or the bundled test scene when there is none.
pub fn load_or_bundled(
    path: Option<&std::path::Path>,
    max_file_size: u64,
) -> Result<LoadedScene, SceneError> {
    Ok(match path {
        Some(p) => load_scene_limited(p, max_file_size)?,
        None => bundled_test_scene(),
    })
}

use crate::camera::Camera;
use crate::lanes::{Real, V3};
use crate::material::Material;
use crate::math::{Ray, Vec3};

/// A closest hit as a backend reports it ("preliminary" hit in Mitsuba's terms).
///
/// * `geom` indexes [`Scene::shapes`].
/// * `prim` is the triangle index for meshes, 0 for spheres, and the
///   [`CylinderPart`] (`as u32`) for cylinders.
/// * `u, v` are the barycentrics of vertices 1 and 2 for triangles, 0 otherwise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub geom: u32,
    pub prim: u32,
    pub u: f32,
    pub v: f32,
}

/// A sphere light: the shape index and what sampling needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereLight {
    /// Index into [`Scene::shapes`].
    pub shape: u32,
    pub center: Vec3,
    pub radius: f32,
    /// Emitted radiance (the `.scn` file's `light r g b`).
    pub radiance: Vec3,
}

/// A loaded scene, ready to be handed to a backend.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    pub camera: Camera,
    pub materials: Vec<Material>,
    /// Every primitive; its index is the geometry id backends report.
    pub shapes: Vec<Shape>,
    /// The emissive spheres, sampled by next-event estimation.
    pub lights: Vec<SphereLight>,
}

/// Shading data at a hit point.
///
/// Both normals face the side the ray came from (`wo`), each on its own: every material
/// is two-sided, as pbrt-v4's and Mitsuba 3's are. Where an interpolated normal `ns`
/// and the geometric normal `ng` disagree, `ns` decides the shading (the BRDF's frame and
/// its cosines) and `ng` only which side of the surface a ray leaving the point starts
/// on ([`SurfacePoint::spawn_origin`]), so that a direction below the geometric surface
/// goes on from below it instead of ending the path (pbrt-v4, *Physically Based
/// Rendering*, 4th ed., §6.8.6 "Robust Spawned Ray Origins" and `BSDF`'s two-sided
/// diffuse `Sample_f` in `bxdfs.h`; Mitsuba 3's `SurfaceInteraction::spawn_ray` and
/// `twosided` BSDF).
#[derive(Clone, Copy, Debug, Default)]
pub struct SurfacePoint {
    /// The hit position.
    pub p: Vec3,
    /// Unit geometric normal, flipped to face the incoming ray.
    pub ng: Vec3,
    /// Unit shading normal (interpolated vertex normal for smooth meshes), flipped to
    /// face the incoming ray: it may lie on the other side of the surface than `ng`
    /// where the two disagree.
    pub ns: Vec3,
    /// Index into [`Scene::materials`].
    pub material: u32,
    /// Index into [`Scene::shapes`].
    pub geom: u32,
    /// True when the ray arrived on the outside of the shape: the side its outward normal
    /// points to (a sphere's or cylinder's outside; a mesh's by its interpolated normals
    /// where it has them, else by its triangles' winding, counter-clockwise seen from
    /// outside). Glass takes its index of refraction, and Beer's law its medium, from it.
    pub front: bool,
    /// Where rays leaving the surface on the side of `ng` start:
    /// [`crate::math::offset_ray_origin`] of `p`, computed once for the rays of the vertex
    /// that leave on that side (nearly all of them).
    pub origin: Vec3,
}

impl SurfacePoint {
    /// Where a ray leaving the point in direction `dir` starts: the Wächter–Binder offset
    /// of `p` along `+ng` or `-ng`, by the sign of `ng · dir`, so that extension and
    /// shadow rays alike never hit the surface they leave.
    #[inline]
    pub fn spawn_origin(&self, dir: Vec3) -> Vec3 {
        Self::spawn_origin_lanes(
            self.p.into(),
            self.ng.into(),
            self.origin.into(),
            dir.into(),
        )
        .into()
    }

    /// [`SurfacePoint::spawn_origin`] of points (`p`, `ng`, `origin`) in lanes.
    #[inline(always)]
    pub fn spawn_origin_lanes<R: Real>(p: V3<R>, ng: V3<R>, origin: V3<R>, dir: V3<R>) -> V3<R> {
        V3::select(
            ng.dot(dir).ge(R::splat(0.0)),
            origin,
            crate::math::offset_ray_origin_lanes(p, -ng),
        )
    }
}

impl Scene {
    /// Number of triangles over all meshes.
    pub fn triangle_count(&self) -> usize {
        self.shapes
            .iter()
            .map(|s| match s {
                Shape::Mesh(m) => m.triangles.len(),
                _ => 0,
            })
            .sum()
    }

    /// The material of a shape.
    pub fn material_of(&self, geom: u32) -> &Material {
        &self.materials[self.shapes[geom as usize].material() as usize]
    }

    /// Turns a backend's hit into shading data: position, normals, material.
    #[inline(always)]
    pub fn surface(&self, ray: &Ray, hit: &Hit) -> SurfacePoint {
        let shape = &self.shapes[hit.geom as usize];
        let (p, ng, ns) = match shape {
            Shape::Sphere(s) => {
                // Far from the origin the hit point may round onto the centre: face the ray.
                let n = (ray.at(hit.t) - s.center)
                    .try_normalize()
                    .unwrap_or(-ray.dir.normalize());
                // Re-project onto the sphere: the offset origin then starts exactly at the surface.
                (s.center + n * s.radius, n, n)
            }
            Shape::Cylinder(c) => {
                let p = ray.at(hit.t);
                let n = c.normal_at(p, CylinderPart::from_u32(hit.prim));
                (p, n, n)
            }
            Shape::Mesh(m) => {
                let [i0, i1, i2] = m.triangles[hit.prim as usize];
                let (a, b, c) = (
                    m.positions[i0 as usize],
                    m.positions[i1 as usize],
                    m.positions[i2 as usize],
                );
                let w = 1.0 - hit.u - hit.v;
                let p = w * a + hit.u * b + hit.v * c;
                let ng = (b - a).cross(c - a).normalize();
                let ns = if m.normals.is_empty() {
                    ng
                } else {
                    let n = w * m.normals[i0 as usize]
                        + hit.u * m.normals[i1 as usize]
                        + hit.v * m.normals[i2 as usize];
                    let n = n.normalize_or_zero();
                    if n == Vec3::ZERO { ng } else { n }
                };
                (p, ng, ns)
            }
        };
        // The outside is where the shading normal points for interpolated normals (as
        // pbrt-v4 turns `ng` toward them), else where the geometric one does.
        let front = ns.dot(ray.dir) <= 0.0;
        // Both normals face the incoming ray, each by itself (two-sided materials).
        let ng = if ng.dot(ray.dir) > 0.0 { -ng } else { ng };
        let ns = if ns.dot(ray.dir) > 0.0 { -ns } else { ns };
        SurfacePoint {
            p,
            ng,
            ns,
            origin: crate::math::offset_ray_origin(p, ng),
            material: shape.material(),
            geom: hit.geom,
            front,
        }
    }

    /// Axis-aligned bounds of everything in the scene, as (min, max).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for s in &self.shapes {
            let (a, b) = s.bounds();
            lo = lo.min(a);
            hi = hi.max(b);
        }
        (lo, hi)
    }
}
