//! Procedural meshes: geodesic spheres, grids, quads and boxes.

use crate::math::Vec3;
use crate::scene::{Mesh, icosahedron};
use std::collections::HashMap;

/// A geodesic sphere: the icosahedron with each face split `subdivisions` times
/// (`20·4^subdivisions` triangles). With `smooth`, vertex normals are stored.
pub fn icosphere(
    center: Vec3,
    radius: f32,
    subdivisions: u32,
    material: u32,
    smooth: bool,
) -> Mesh {
    let mut dirs: Vec<Vec3> = icosahedron::VERTICES
        .iter()
        .map(|v| Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32).normalize())
        .collect();
    let mut tris: Vec<[u32; 3]> = icosahedron::FACES.to_vec();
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
