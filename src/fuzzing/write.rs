//! A scene written back as `.scn` text (meshes as OBJ files placed at the identity), and
//! a comparison of two scenes up to what the format does not preserve (material list
//! order and duplicates, vertex numbering).
//!
//! Numbers are written with Rust's shortest round-trip formatting, so every value is
//! read back exactly; only unit vectors (the camera quaternion, normals) are
//! renormalised on the way back and compared with a tolerance.

use crate::material::Material;
use crate::math::Vec3;
use crate::scene::{Mesh, Scene, Shape};
use std::fmt::Write;

/// Relative tolerance on renormalised unit vectors.
const UNIT_TOL: f32 = 1e-5;

fn v3(v: Vec3) -> String {
    format!("{} {} {}", v.x, v.y, v.z)
}

fn material_line(m: &Material) -> String {
    match m.emission {
        Some(le) => format!("light {}", v3(le)),
        None => format!(
            "brdf {} {} {} {} {}",
            v3(m.kd),
            v3(m.ks),
            m.alpha,
            v3(m.kt),
            m.ior
        ),
    }
}

fn obj_text(m: &Mesh) -> Vec<u8> {
    let mut s = String::new();
    for p in &m.positions {
        let _ = writeln!(s, "v {}", v3(*p));
    }
    for n in &m.normals {
        let _ = writeln!(s, "vn {}", v3(*n));
    }
    let smooth = !m.normals.is_empty();
    for t in &m.triangles {
        let c = t.map(|k| k + 1);
        if smooth {
            let _ = writeln!(s, "f {0}//{0} {1}//{1} {2}//{2}", c[0], c[1], c[2]);
        } else {
            let _ = writeln!(s, "f {} {} {}", c[0], c[1], c[2]);
        }
    }
    s.into_bytes()
}

/// The scene as `.scn` text plus the OBJ files its `mesh` lines name.
pub fn scene_to_scn(scene: &Scene) -> (String, Vec<(String, Vec<u8>)>) {
    let mut s = String::new();
    let c = &scene.camera;
    let q = c.orientation;
    let _ = writeln!(s, "screen {} {}", scene.width, scene.height);
    let _ = writeln!(
        s,
        "camera {} {} q {} {} {} {}",
        v3(c.eye),
        c.ry,
        q.w,
        q.x,
        q.y,
        q.z
    );
    let mut files = Vec::new();
    let mut current: Option<u32> = None;
    for (i, shape) in scene.shapes.iter().enumerate() {
        if current != Some(shape.material()) {
            current = Some(shape.material());
            let _ = writeln!(s, "{}", material_line(scene.material_of(i as u32)));
        }
        match shape {
            Shape::Sphere(sp) => {
                let _ = writeln!(s, "sphere {} {}", v3(sp.center), sp.radius);
            }
            Shape::Cylinder(cy) => {
                let _ = writeln!(s, "cylinder {} {} {}", v3(cy.base), v3(cy.axis), cy.radius);
            }
            Shape::Mesh(m) => {
                let name = format!("m{i}.obj");
                let _ = writeln!(s, "mesh {name} 0 0 0 1");
                files.push((name, obj_text(m)));
            }
        }
    }
    (s, files)
}

fn unit_close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() <= UNIT_TOL * a.length().max(b.length()).max(1.0)
}

/// The corners (and corner normals) of each triangle, independent of vertex numbering.
fn corners(m: &Mesh) -> Vec<([Vec3; 3], Option<[Vec3; 3]>)> {
    m.triangles
        .iter()
        .map(|t| {
            let p = t.map(|k| m.positions[k as usize]);
            let n = (!m.normals.is_empty()).then(|| t.map(|k| m.normals[k as usize]));
            (p, n)
        })
        .collect()
}

fn meshes_match(a: &Mesh, b: &Mesh) -> Result<(), String> {
    let (ca, cb) = (corners(a), corners(b));
    if ca.len() != cb.len() {
        return Err(format!("{} vs {} triangles", ca.len(), cb.len()));
    }
    for (t, ((pa, na), (pb, nb))) in ca.iter().zip(&cb).enumerate() {
        if pa != pb {
            return Err(format!("triangle {t}: {pa:?} vs {pb:?}"));
        }
        let normals_ok = match (na, nb) {
            (None, None) => true,
            (Some(x), Some(y)) => x.iter().zip(y).all(|(&u, &v)| unit_close(u, v)),
            _ => false,
        };
        if !normals_ok {
            return Err(format!("triangle {t}: normals {na:?} vs {nb:?}"));
        }
    }
    Ok(())
}

/// `Ok` when `b` is `a` up to material numbering and vertex numbering.
pub fn scenes_match(a: &Scene, b: &Scene) -> Result<(), String> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err("image size".into());
    }
    let (ca, cb) = (&a.camera, &b.camera);
    let qa = glam::Vec4::from(ca.orientation);
    let qb = glam::Vec4::from(cb.orientation);
    if ca.eye != cb.eye || ca.ry != cb.ry || (qa - qb).length() > UNIT_TOL {
        return Err(format!("camera {ca:?} vs {cb:?}"));
    }
    if a.shapes.len() != b.shapes.len() || a.lights.len() != b.lights.len() {
        return Err(format!(
            "{} vs {} shapes, {} vs {} lights",
            a.shapes.len(),
            b.shapes.len(),
            a.lights.len(),
            b.lights.len()
        ));
    }
    for (i, (sa, sb)) in a.shapes.iter().zip(&b.shapes).enumerate() {
        if a.material_of(i as u32) != b.material_of(i as u32) {
            return Err(format!("shape {i}: material"));
        }
        let same = match (sa, sb) {
            (Shape::Sphere(x), Shape::Sphere(y)) => x.center == y.center && x.radius == y.radius,
            (Shape::Cylinder(x), Shape::Cylinder(y)) => {
                x.base == y.base && x.axis == y.axis && x.radius == y.radius
            }
            (Shape::Mesh(x), Shape::Mesh(y)) => {
                meshes_match(x, y).map_err(|e| format!("shape {i}: {e}"))?;
                true
            }
            _ => false,
        };
        if !same {
            return Err(format!("shape {i}: {sa:?} vs {sb:?}"));
        }
    }
    for (la, lb) in a.lights.iter().zip(&b.lights) {
        if la != lb {
            return Err(format!("light {la:?} vs {lb:?}"));
        }
    }
    Ok(())
}
