//! The scene-build check that the light sampler knows every emitter.

use super::{Scene, Shape};
use crate::material::Material;

impl Scene {
    /// Checks that the light sampler knows every emitter: each shape whose material emits
    /// is a sphere listed once in [`Scene::lights`], with the sphere's centre and radius and
    /// the material's radiance, and every light is such a shape. Next-event estimation
    /// would otherwise miss light that BRDF sampling finds, or find light that is not there.
    pub fn check_lights(&self) -> Result<(), String> {
        let mut listed = vec![false; self.shapes.len()];
        for (i, l) in self.lights.iter().enumerate() {
            let Some(shape) = self.shapes.get(l.shape as usize) else {
                return Err(format!(
                    "light {i} names shape {}, which does not exist",
                    l.shape
                ));
            };
            if std::mem::replace(&mut listed[l.shape as usize], true) {
                return Err(format!("shape {} is listed as a light twice", l.shape));
            }
            let emission = self
                .materials
                .get(shape.material() as usize)
                .and_then(|m| m.emission);
            match (shape, emission) {
                (Shape::Sphere(s), Some(le)) => {
                    if s.center != l.center || s.radius != l.radius {
                        return Err(format!(
                            "light {i} does not match the sphere (shape {}) it names",
                            l.shape
                        ));
                    }
                    if le != l.radiance {
                        return Err(format!(
                            "light {i} has radiance {} but its sphere's material emits {le}",
                            l.radiance
                        ));
                    }
                }
                _ => {
                    return Err(format!(
                        "light {i} names shape {}, which is not an emitting sphere",
                        l.shape
                    ));
                }
            }
        }
        for (k, shape) in self.shapes.iter().enumerate() {
            let emits = self
                .materials
                .get(shape.material() as usize)
                .is_some_and(Material::is_light);
            if emits && !listed[k] {
                return Err(format!(
                    "shape {k} emits light but is not in the scene's light list (only listed spheres can be sampled as lights)"
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::analytic_scene;

    #[test]
    fn a_consistent_scene_passes() {
        assert_eq!(analytic_scene(4.0, 1.0, 3.0, 0.5).check_lights(), Ok(()));
        assert_eq!(
            crate::scene::bundled_test_scene().scene.check_lights(),
            Ok(())
        );
    }

    #[test]
    fn an_emitter_the_sampler_does_not_know_is_refused() {
        let mut s = analytic_scene(4.0, 1.0, 3.0, 0.5);
        s.lights.clear();
        let e = s.check_lights().unwrap_err();
        assert!(e.contains("shape 1 emits light but is not in"), "{e}");
    }

    #[test]
    fn a_light_whose_radiance_or_sphere_disagrees_is_refused() {
        let mut s = analytic_scene(4.0, 1.0, 3.0, 0.5);
        s.lights[0].radiance *= 2.0;
        assert!(s.check_lights().unwrap_err().contains("radiance"));
        let mut s = analytic_scene(4.0, 1.0, 3.0, 0.5);
        s.lights[0].radius = 0.5;
        assert!(s.check_lights().unwrap_err().contains("does not match"));
        let mut s = analytic_scene(4.0, 1.0, 3.0, 0.5);
        s.lights[0].shape = 0;
        assert!(
            s.check_lights()
                .unwrap_err()
                .contains("not an emitting sphere")
        );
        let mut s = analytic_scene(4.0, 1.0, 3.0, 0.5);
        s.lights.push(s.lights[0]);
        assert!(s.check_lights().unwrap_err().contains("twice"));
        let mut s = analytic_scene(4.0, 1.0, 3.0, 0.5);
        s.lights[0].shape = 7;
        assert!(s.check_lights().unwrap_err().contains("does not exist"));
    }

    #[test]
    fn building_a_backend_runs_the_check() {
        let mut s = analytic_scene(4.0, 1.0, 3.0, 0.5);
        s.lights.clear();
        let e = crate::accel::build(crate::accel::BackendKind::Brute, &s)
            .err()
            .expect("refused");
        assert!(e.to_string().contains("lights do not match"), "{e}");
    }
}
