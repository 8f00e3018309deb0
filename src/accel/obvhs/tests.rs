//! Unit tests of the obvhs backend.

use super::*;
use crate::accel::testscene;

#[test]
fn hits_geometry_closer_than_the_node_clamp() {
    // A wall 1e-5 in front of the origin: obvhs's node test alone would cull it.
    let wall = testscene::quad(
        Vec3::new(1e-5, -1.0, -1.0),
        Vec3::new(0.0, 2.0, 0.0),
        Vec3::new(0.0, 0.0, 2.0),
    );
    let scene = testscene::scene_with(vec![Shape::Mesh(wall)]);
    let accel = ObvhsAccel::build(&scene).unwrap();
    let hit = accel.intersect(&Ray::new(Vec3::ZERO, Vec3::X)).unwrap();
    assert!((hit.t - 1e-5).abs() < 1e-9, "{hit:?}");
    // Non-unit direction: t in units of dir.
    let hit = accel
        .intersect(&Ray::new(Vec3::ZERO, Vec3::new(1e3, 0.0, 0.0)))
        .unwrap();
    assert!((hit.t - 1e-8).abs() < 1e-12, "{hit:?}");
    assert!(accel.occluded(&Ray::new(Vec3::ZERO, Vec3::X)));
    assert!(!accel.occluded(&Ray::segment(Vec3::ZERO, Vec3::X, 0.0, 0.5e-5)));
}

#[test]
fn reports_ids_and_cylinder_parts() {
    let scene = testscene::scene();
    let accel = ObvhsAccel::build(&scene).unwrap();
    assert_eq!(
        accel.primitive_count(),
        scene.triangle_count() + scene.shapes.len()
            - scene
                .shapes
                .iter()
                .filter(|s| matches!(s, Shape::Mesh(_)))
                .count()
    );
    for (g, shape) in scene.shapes.iter().enumerate() {
        if let Shape::Cylinder(c) = shape {
            // Straight down the axis onto the top cap.
            let top = c.base + c.axis;
            let ray = Ray::new(top + c.axis, -c.axis);
            let hit = accel.intersect(&ray).unwrap();
            assert_eq!((hit.geom, hit.prim), (g as u32, 2), "{hit:?}");
            assert!((hit.t - 1.0).abs() < 1e-5);
            // The same with +0.0 and −0.0 in every zero component.
            for sign in [1.0f32, -1.0] {
                let d = Vec3::select(c.axis.cmpeq(Vec3::ZERO), Vec3::splat(0.0 * sign), -c.axis);
                let hit = accel.intersect(&Ray::new(top + c.axis, d)).unwrap();
                assert_eq!((hit.geom, hit.prim), (g as u32, 2), "{hit:?}");
                assert!(accel.occluded(&Ray::new(top + c.axis, d)));
            }
        }
    }
}

#[test]
fn duplicated_triangles_build_and_agree_with_brute_force() {
    // 100,000 copies of one triangle: obvhs's builder went quadratic on the identical
    // boxes and overflowed the stack before the boxes were made distinct.
    let mut mesh = testscene::quad(Vec3::ZERO, Vec3::X, Vec3::Y);
    mesh.triangles.truncate(1);
    let tri = mesh.triangles[0];
    mesh.triangles = vec![tri; 100_000];
    let scene = testscene::scene_with(vec![Shape::Mesh(mesh)]);
    let accel = ObvhsAccel::build(&scene).unwrap();
    let brute = crate::accel::brute::BruteAccel::build(&scene).unwrap();
    for i in 0..40 {
        let ray = Ray::new(Vec3::new(0.013 + 0.031 * i as f32, 0.37, 2.0), -Vec3::Z);
        let (a, b) = (accel.intersect(&ray), brute.intersect(&ray));
        assert_eq!(a.map(|h| h.t), b.map(|h| h.t), "ray {i}");
        assert_eq!(accel.occluded(&ray), b.is_some(), "ray {i}");
    }
}

#[test]
fn a_chain_of_nested_boxes_does_not_overflow_the_stack() {
    // PLOC makes nested spheres a chain, one tree level per sphere (radii 0.3 % apart:
    // wider than the tie-breaking growth of the boxes), and obvhs recurses once per
    // level, ~93 bytes a level. On this 256 KB stack the build overflowed before it
    // moved to a thread of its own.
    const N: usize = 5_000;
    let run = || {
        let shapes = (0..N)
            .map(|i| {
                Shape::Sphere(Sphere {
                    center: Vec3::ZERO,
                    radius: 1.003f32.powi(i as i32),
                    material: 0,
                })
            })
            .collect();
        let scene = testscene::scene_with(shapes);
        let accel = ObvhsAccel::build(&scene).unwrap();
        let far = Vec3::new(0.0, 0.0, 1e8);
        let hit = accel.intersect(&Ray::new(far, -Vec3::Z)).unwrap();
        assert_eq!(hit.geom as usize, N - 1, "{hit:?}");
        let inside = accel.intersect(&Ray::new(Vec3::ZERO, Vec3::X)).unwrap();
        assert_eq!(inside.geom, 0, "{inside:?}");
    };
    std::thread::Builder::new()
        .stack_size(256 << 10)
        .spawn(run)
        .unwrap()
        .join()
        .unwrap();
}

/// 110 rings of 32 triangles, ring `i` at scale `s = 10^8·0.7^i` on the cone
/// `(cos a, sin a, 1)·s` around the eye (at the origin): detail nested over 17 orders of
/// magnitude, all of it kept by the scene loader (`tests/cli.rs` renders the same as a
/// `.scn`). Returns the scene and, per triangle of a ring, the direction from the eye
/// through the interior of that triangle in every ring.
fn nested_rings() -> (Scene, Vec<Vec3>) {
    const RINGS: i32 = 110;
    const PER_RING: usize = 32;
    let angle = |j: usize| std::f32::consts::TAU * j as f32 / PER_RING as f32;
    let mut positions = Vec::new();
    for i in 0..RINGS {
        let s = 1e8 * 0.7f32.powi(i);
        for j in 0..PER_RING {
            let c = Vec3::new(angle(j).cos(), angle(j).sin(), 1.0) * s;
            positions.extend([c, c + Vec3::X * (0.2 * s), c + Vec3::Y * (0.2 * s)]);
        }
    }
    let mut mesh = testscene::quad(Vec3::ZERO, Vec3::X, Vec3::Y);
    mesh.triangles = (0..positions.len() as u32 / 3)
        .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
        .collect();
    mesh.positions = positions;
    let mut scene = testscene::scene_with(vec![Shape::Mesh(mesh)]);
    scene.camera.eye = Vec3::ZERO;
    let dirs = (0..PER_RING)
        .map(|j| Vec3::new(angle(j).cos() + 0.05, angle(j).sin() + 0.05, 1.0))
        .collect();
    (scene, dirs)
}

#[test]
fn a_tree_deeper_than_the_traversal_stack_is_refused() {
    // Each ring is a subtree beside the chain of smaller rings, so a ray through all of
    // them keeps about one stack entry per level: 42 here, over obvhs's 31. Traversed
    // anyway, rays from the eye through a triangle of every ring missed the nearest
    // rings (lost subtrees) and reported a farther hit than brute force.
    let (scene, dirs) = nested_rings();
    match ObvhsAccel::build(&scene) {
        Err(AccelError::TooDeep(msg)) => {
            assert!(
                msg.contains("traversal stack entries, more than the 31"),
                "{msg}"
            );
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(accel) => {
            let brute = crate::accel::brute::BruteAccel::build(&scene).unwrap();
            for (j, d) in dirs.iter().enumerate() {
                let ray = Ray::new(Vec3::ZERO, *d);
                let (a, b) = (accel.intersect(&ray), brute.intersect(&ray));
                assert_eq!(a.map(|h| h.t), b.map(|h| h.t), "ray {j}");
            }
            panic!(
                "a tree needing {} stack entries was built",
                stack_need(&accel.bvh)
            );
        }
    }
}

#[test]
fn a_deep_chain_needs_no_stack() {
    // Nested spheres make a chain one level per sphere: far deeper than 31 (obvhs's
    // `validate()` asserts depth < 32), yet no ray ever pushes an entry.
    let shapes = (0..1000)
        .map(|i| {
            Shape::Sphere(Sphere {
                center: Vec3::ZERO,
                radius: 1.003f32.powi(i),
                material: 0,
            })
        })
        .collect();
    let accel = ObvhsAccel::build(&testscene::scene_with(shapes)).unwrap();
    let mut depth = 0;
    let mut todo = vec![(0u32, 0u32)];
    while let Some((i, d)) = todo.pop() {
        depth = depth.max(d);
        let node = &accel.bvh.nodes[i as usize];
        todo.extend((0..node.imask.count_ones()).map(|k| (node.child_base_idx + k, d + 1)));
    }
    assert!(depth > TRAVERSAL_STACK, "depth {depth}");
    assert_eq!(stack_need(&accel.bvh), 0);
}
