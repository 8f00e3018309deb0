//! A deterministic scene and ray set for backend tests and the ray benchmark: a few
//! thousand triangles (smooth and flat icospheres, a floor grid, a box), spheres and
//! capped cylinders, and rays chosen to stress the awkward cases — grazing, in-plane,
//! edge-aimed, and secondary rays leaving surfaces through [`offset_ray_origin`].

use super::Accel;
use crate::camera::Camera;
use crate::material::Material;
use crate::math::{Quat, Ray, Vec3, offset_ray_origin};
use crate::scene::{Cylinder, Mesh, Scene, Shape, Sphere, SphereLight};
use std::collections::HashMap;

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

/// A geodesic sphere: the icosahedron with each face split `subdivisions` times
/// (`20·4^subdivisions` triangles). With `smooth`, vertex normals are stored.
pub fn icosphere(
    center: Vec3,
    radius: f32,
    subdivisions: u32,
    material: u32,
    smooth: bool,
) -> Mesh {
    let p = (1.0 + 5f32.sqrt()) / 2.0;
    let mut dirs: Vec<Vec3> = [
        (-1.0, p, 0.0),
        (1.0, p, 0.0),
        (-1.0, -p, 0.0),
        (1.0, -p, 0.0),
        (0.0, -1.0, p),
        (0.0, 1.0, p),
        (0.0, -1.0, -p),
        (0.0, 1.0, -p),
        (p, 0.0, -1.0),
        (p, 0.0, 1.0),
        (-p, 0.0, -1.0),
        (-p, 0.0, 1.0),
    ]
    .into_iter()
    .map(|(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(tris.len() * 2);
        let mut midpoint = |a: u32, b: u32, dirs: &mut Vec<Vec3>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                dirs.push((dirs[a as usize] + dirs[b as usize]).normalize());
                (dirs.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(tris.len() * 4);
        for [a, b, c] in tris {
            let ab = midpoint(a, b, &mut dirs);
            let bc = midpoint(b, c, &mut dirs);
            let ca = midpoint(c, a, &mut dirs);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    Mesh {
        positions: dirs.iter().map(|d| center + radius * *d).collect(),
        normals: if smooth { dirs } else { Vec::new() },
        triangles: tris,
        material,
    }
}

/// A planar `nu × nv` grid of quads (two triangles each) spanning `origin + [0,1]·du + [0,1]·dv`.
pub fn grid(origin: Vec3, du: Vec3, dv: Vec3, nu: u32, nv: u32, material: u32) -> Mesh {
    let mut positions = Vec::with_capacity(((nu + 1) * (nv + 1)) as usize);
    for j in 0..=nv {
        for i in 0..=nu {
            positions.push(origin + (i as f32 / nu as f32) * du + (j as f32 / nv as f32) * dv);
        }
    }
    let mut triangles = Vec::with_capacity((2 * nu * nv) as usize);
    for j in 0..nv {
        for i in 0..nu {
            let k = j * (nu + 1) + i;
            let (a, b, c, d) = (k, k + 1, k + nu + 2, k + nu + 1);
            triangles.extend([[a, b, c], [a, c, d]]);
        }
    }
    Mesh {
        positions,
        normals: Vec::new(),
        triangles,
        material,
    }
}

/// One quad (two triangles) spanning `origin + [0,1]·du + [0,1]·dv`, material 0.
pub fn quad(origin: Vec3, du: Vec3, dv: Vec3) -> Mesh {
    grid(origin, du, dv, 1, 1, 0)
}

/// An axis-aligned box as 12 triangles.
pub fn box_mesh(lo: Vec3, hi: Vec3, material: u32) -> Mesh {
    let corner = |i: u32| {
        Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let faces = [
        [0, 2, 6, 4],
        [1, 5, 7, 3],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 1, 3, 2],
        [4, 6, 7, 5],
    ];
    Mesh {
        positions: (0..8).map(corner).collect(),
        normals: Vec::new(),
        triangles: faces
            .iter()
            .flat_map(|[a, b, c, d]| [[*a, *b, *c], [*a, *c, *d]])
            .collect(),
        material,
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

/// What a test ray was made to probe.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RayKind {
    /// From a sphere around the scene towards a random point in it.
    Outside,
    /// From a random point in the scene bounds (often inside a closed shape).
    Inside,
    /// Tangent to a sphere.
    SphereTangent,
    /// Tangent to a cylinder's side, along it, or aimed at a rim.
    CylinderGrazing,
    /// In the plane of a mesh triangle.
    InPlane,
    /// Aimed exactly at a point on a triangle edge or a vertex.
    EdgeAimed,
    /// Leaving a surface hit by an `Outside`/`Inside` ray, origin offset as integrators do.
    Offset,
    /// An `Outside`/`Inside` ray with `tmin` just past its first hit.
    BeyondFirst,
}

impl RayKind {
    /// Every kind, in generation order.
    pub const ALL: [RayKind; 8] = [
        RayKind::Outside,
        RayKind::Inside,
        RayKind::SphereTangent,
        RayKind::CylinderGrazing,
        RayKind::InPlane,
        RayKind::EdgeAimed,
        RayKind::Offset,
        RayKind::BeyondFirst,
    ];
}

/// A ray and what it was made to probe.
#[derive(Clone, Copy, Debug)]
pub struct TestRay {
    pub kind: RayKind,
    pub ray: Ray,
}

/// About `n` deterministic test rays over `scene`; `reference` supplies the first hits
/// that `Offset` and `BeyondFirst` rays start from.
pub fn rays(scene: &Scene, reference: &dyn Accel, n: usize, seed: u64) -> Vec<TestRay> {
    let mut rng = SplitMix64::new(seed);
    let (lo, hi) = scene.bounds();
    let center = 0.5 * (lo + hi);
    let reach = (hi - lo).length();
    let count = |f: f64| (n as f64 * f).round() as usize;
    let mut out = Vec::with_capacity(n + 16);
    let push = |out: &mut Vec<TestRay>, kind, ray| out.push(TestRay { kind, ray });
    // Random direction lengths: t must be reported in units of `dir`.
    let scale = |rng: &mut SplitMix64| rng.range(0.25, 4.0);

    for _ in 0..count(0.22) {
        let o = center + reach * rng.unit_vector();
        let d = (rng.in_box(lo, hi) - o).normalize() * scale(&mut rng);
        push(&mut out, RayKind::Outside, Ray::new(o, d));
    }
    for _ in 0..count(0.18) {
        let o = rng.in_box(lo, hi);
        let d = rng.unit_vector() * scale(&mut rng);
        push(&mut out, RayKind::Inside, Ray::new(o, d));
    }
    let primaries = out.len();

    let spheres: Vec<Sphere> = shapes_of(scene, |s| match s {
        Shape::Sphere(s) => Some(*s),
        _ => None,
    });
    let cylinders: Vec<Cylinder> = shapes_of(scene, |s| match s {
        Shape::Cylinder(c) => Some(*c),
        _ => None,
    });
    let triangles: Vec<[Vec3; 3]> = scene
        .shapes
        .iter()
        .filter_map(|s| match s {
            Shape::Mesh(m) => Some(m),
            _ => None,
        })
        .flat_map(|m| {
            m.triangles
                .iter()
                .map(|t| t.map(|k| m.positions[k as usize]))
        })
        .collect();

    if !spheres.is_empty() {
        for _ in 0..count(0.08) {
            let s = spheres[rng.below(spheres.len())];
            let nrm = rng.unit_vector();
            let p = s.center + s.radius * nrm;
            let t = nrm.cross(rng.unit_vector()).normalize();
            let o = p - rng.range(1.0, 4.0) * s.radius * t;
            push(
                &mut out,
                RayKind::SphereTangent,
                Ray::new(o, t * scale(&mut rng)),
            );
        }
    }
    if !cylinders.is_empty() {
        for _ in 0..count(0.08) {
            let c = cylinders[rng.below(cylinders.len())];
            let len = c.axis.length();
            let a = c.axis / len;
            let f = crate::math::Frame::from_z(a);
            let phi = rng.range(0.0, std::f32::consts::TAU);
            let rho = phi.cos() * f.x + phi.sin() * f.y;
            let (p, d) = match rng.below(3) {
                0 => {
                    // Tangent to the side, with some slope along the axis.
                    let p = c.base + rng.range(0.0, len) * a + c.radius * rho;
                    (p, (a.cross(rho) + rng.range(-1.0, 1.0) * a).normalize())
                }
                1 => {
                    // Along the side surface, parallel to the axis.
                    let p = c.base + rng.range(0.0, len) * a + c.radius * rho;
                    (p, if rng.f32() < 0.5 { a } else { -a })
                }
                _ => {
                    // At a rim point, from anywhere.
                    let end = if rng.f32() < 0.5 {
                        c.base
                    } else {
                        c.base + c.axis
                    };
                    (end + c.radius * rho, rng.unit_vector())
                }
            };
            let o = p - rng.range(0.5, 3.0) * len.max(c.radius) * d;
            push(
                &mut out,
                RayKind::CylinderGrazing,
                Ray::new(o, d * scale(&mut rng)),
            );
        }
    }
    if !triangles.is_empty() {
        for _ in 0..count(0.08) {
            let [a, b, c] = triangles[rng.below(triangles.len())];
            let (u, v) = (rng.f32(), rng.f32());
            let (u, v) = if u + v > 1.0 {
                (1.0 - u, 1.0 - v)
            } else {
                (u, v)
            };
            let p = a + u * (b - a) + v * (c - a);
            let d = (rng.range(-1.0, 1.0) * (b - a) + rng.range(-1.0, 1.0) * (c - a))
                .normalize_or(b - a);
            let o = p - rng.range(0.5, 3.0) * d;
            push(&mut out, RayKind::InPlane, Ray::new(o, d * scale(&mut rng)));
        }
        for _ in 0..count(0.06) {
            let tri = triangles[rng.below(triangles.len())];
            let i = rng.below(3);
            let (p, q) = (tri[i], tri[(i + 1) % 3]);
            // A vertex one time in five, otherwise a point on the edge.
            let w = if rng.below(5) == 0 { 0.0 } else { rng.f32() };
            let target = p + w * (q - p);
            let o = target + rng.range(0.5, 4.0) * rng.unit_vector();
            push(
                &mut out,
                RayKind::EdgeAimed,
                Ray::new(o, (target - o) * rng.range(0.5, 2.0)),
            );
        }
    }

    // Secondary rays from the reference's first hits.
    let firsts: Vec<(Ray, crate::scene::Hit)> = out[..primaries]
        .iter()
        .filter_map(|r| reference.intersect(&r.ray).map(|h| (r.ray, h)))
        .collect();
    if !firsts.is_empty() {
        for k in 0..count(0.22) {
            let (ray, hit) = firsts[k % firsts.len()];
            let sp = scene.surface(&ray, &hit);
            let d = rng.unit_vector();
            let n = if d.dot(sp.ng) >= 0.0 { sp.ng } else { -sp.ng };
            let o = offset_ray_origin(sp.p, n);
            push(&mut out, RayKind::Offset, Ray::new(o, d * scale(&mut rng)));
        }
        for k in 0..count(0.08) {
            let (ray, hit) = firsts[(k * 7 + 3) % firsts.len()];
            let tmin = hit.t * 1.001 + 1e-4 / ray.dir.length();
            push(
                &mut out,
                RayKind::BeyondFirst,
                Ray::segment(ray.origin, ray.dir, tmin, f32::INFINITY),
            );
        }
    }
    out
}

fn shapes_of<T>(scene: &Scene, f: impl Fn(&Shape) -> Option<T>) -> Vec<T> {
    scene.shapes.iter().filter_map(f).collect()
}
