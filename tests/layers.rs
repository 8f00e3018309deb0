//! Output layers (albedo, normal, depth, variance) and the error estimate, on scenes whose
//! answers are known.

use pathlight::accel::{self, BackendKind};
use pathlight::camera::Camera;
use pathlight::film::{ErrorGroups, Film, Layer, LayerSet};
use pathlight::integrator::Strategy;
use pathlight::material::Material;
use pathlight::math::{Quat, Vec3};
use pathlight::render::{self, Control, PassReport, RenderSettings};
use pathlight::sampler::SamplerKind;
use pathlight::scene::{Scene, Shape, Sphere, SphereLight, analytic_scene, closed_sphere_scene};

const ALL: &str = "albedo,normal,depth,variance";

fn render_film(scene: &Scene, settings: &RenderSettings) -> Film {
    let accel = accel::build(BackendKind::Embree, scene).unwrap();
    let out = render::render(
        scene,
        accel.as_ref(),
        settings,
        &mut |_: &Film, _: &PassReport| Control::Continue,
    );
    assert_eq!(out.film.dropped(), 0, "dropped samples");
    out.film
}

/// MIS with `layers`, in four error groups when they hold the variance layer (as the
/// command line does).
fn with_layers(passes: u32, seed: u64, layers: &str) -> RenderSettings {
    let mut s = RenderSettings::new(Strategy::Mis, Some(passes), seed);
    s.layers = layers.parse().unwrap();
    if s.layers.contains(Layer::Variance) {
        s.error_groups = ErrorGroups::Four;
    }
    s
}

#[test]
fn the_analytic_scene_has_its_known_layers() {
    // Every pixel sees the floor (albedo 0.5, normal +z) at a distance of 1.5 from a camera
    // looking straight down (tan(fov/2) = 0.01: off-centre rays are at most 1.0001× longer).
    let scene = analytic_scene(16.0, 1.0, 4.0, 0.5);
    let film = render_film(&scene, &with_layers(8, 1, ALL));
    let albedo = film.layer_image(Layer::Albedo).unwrap();
    let normal = film.layer_image(Layer::Normal).unwrap();
    let depth = film.layer_image(Layer::Depth).unwrap();
    for i in 0..albedo.data.len() {
        assert_eq!(albedo.data[i], [0.5; 3], "albedo of pixel {i}");
        let [x, y, z] = normal.data[i];
        assert!(
            x.abs() < 1e-6 && y.abs() < 1e-6 && (z - 1.0).abs() < 1e-6,
            "normal of pixel {i}: {:?}",
            normal.data[i]
        );
        let d = depth.data[i][0];
        assert!((1.5..=1.5 * 1.0001).contains(&d), "depth of pixel {i}: {d}");
    }
}

/// A diffuse sphere of radius 1 at the origin and a small light beside it, seen from
/// (0, 0, 3) looking down −z; much of the image is background.
fn sphere_scene() -> Scene {
    let light = Sphere {
        center: Vec3::new(1.3, 0.0, 0.0),
        radius: 0.2,
        material: 1,
    };
    Scene {
        width: 48,
        height: 40,
        camera: Camera {
            eye: Vec3::new(0.0, 0.0, 3.0),
            orientation: Quat::IDENTITY,
            ry: 0.5,
        },
        materials: vec![
            Material::diffuse(Vec3::new(0.25, 0.5, 0.75)),
            Material::light(Vec3::splat(4.0)),
        ],
        shapes: vec![
            Shape::Sphere(Sphere {
                center: Vec3::ZERO,
                radius: 1.0,
                material: 0,
            }),
            Shape::Sphere(light),
        ],
        lights: vec![SphereLight {
            shape: 1,
            center: light.center,
            radius: light.radius,
            radiance: Vec3::splat(4.0),
        }],
    }
}

/// The nearest hit of a unit-direction ray with a sphere: distance, shape index.
fn nearest(scene: &Scene, o: Vec3, d: Vec3) -> Option<(f32, usize)> {
    let mut best: Option<(f32, usize)> = None;
    for (i, s) in scene.shapes.iter().enumerate() {
        let Shape::Sphere(s) = s else { continue };
        let oc = o - s.center;
        let b = oc.dot(d);
        let disc = b * b - (oc.length_squared() - s.radius * s.radius);
        if disc < 0.0 {
            continue;
        }
        let t = -b - disc.sqrt();
        if t > 0.0 && best.is_none_or(|(bt, _)| t < bt) {
            best = Some((t, i));
        }
    }
    best
}

#[test]
fn the_normal_layer_of_a_sphere_is_the_spheres_normal() {
    let scene = sphere_scene();
    let film = render_film(&scene, &with_layers(16, 2, "albedo,normal,depth"));
    let albedo = film.layer_image(Layer::Albedo).unwrap();
    let normal = film.layer_image(Layer::Normal).unwrap();
    let depth = film.layer_image(Layer::Depth).unwrap();
    // Without the variance layer the film has one error group, which gives none.
    assert!(film.layer_image(Layer::Variance).is_none());
    let cam = scene.camera.raster(scene.width, scene.height);
    let (mut sphere_px, mut light_px, mut miss_px) = (0, 0, 0);
    for y in 0..scene.height {
        for x in 0..scene.width {
            // What the pixel's four corners see; a pixel whose corners all see the same
            // thing sees it over its whole footprint (both shapes are convex).
            let corners: Vec<(Vec3, Option<(f32, usize)>)> =
                [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
                    .iter()
                    .map(|&(u, v)| {
                        let r = cam.ray(x, y, u, v);
                        (r.dir, nearest(&scene, r.origin, r.dir))
                    })
                    .collect();
            let i = ((scene.height - 1 - y) * scene.width + x) as usize;
            let what = corners[0].1.map(|h| h.1);
            if !corners.iter().all(|c| c.1.map(|h| h.1) == what) {
                continue;
            }
            match what {
                None => {
                    miss_px += 1;
                    assert_eq!(albedo.data[i], [0.0; 3], "albedo of a miss at {x},{y}");
                    assert_eq!(normal.data[i], [0.0; 3], "normal of a miss at {x},{y}");
                    assert_eq!(
                        depth.data[i][0],
                        f32::INFINITY,
                        "depth of a miss at {x},{y}"
                    );
                }
                Some(1) => {
                    light_px += 1;
                    assert_eq!(albedo.data[i], [1.0; 3], "a light's albedo at {x},{y}");
                }
                Some(_) => {
                    sphere_px += 1;
                    let a = albedo.data[i];
                    assert!(
                        (a[0] - 0.25).abs() < 1e-6
                            && (a[1] - 0.5).abs() < 1e-6
                            && (a[2] - 0.75).abs() < 1e-6,
                        "albedo {a:?} at {x},{y}"
                    );
                    // The mean over the footprint lies within the corners' range of each
                    // component (up to the curvature term, ~(footprint)² ≈ 1e-3).
                    let ns: Vec<Vec3> = corners
                        .iter()
                        .map(|(d, h)| (scene.camera.eye + *d * h.unwrap().0).normalize())
                        .collect();
                    for c in 0..3 {
                        let lo = ns.iter().map(|n| n[c]).fold(f32::INFINITY, f32::min);
                        let hi = ns.iter().map(|n| n[c]).fold(f32::NEG_INFINITY, f32::max);
                        let got = normal.data[i][c];
                        assert!(
                            got >= lo - 1e-3 && got <= hi + 1e-3,
                            "normal[{c}] {got} outside {lo}..{hi} at {x},{y}"
                        );
                    }
                    let ts: Vec<f32> = corners.iter().map(|c| c.1.unwrap().0).collect();
                    let (lo, hi) = (
                        ts.iter().cloned().fold(f32::INFINITY, f32::min),
                        ts.iter().cloned().fold(0.0, f32::max),
                    );
                    let d = depth.data[i][0];
                    assert!(
                        d >= lo - 1e-3 && d <= hi + 1e-3,
                        "depth {d} outside {lo}..{hi} at {x},{y}"
                    );
                }
            }
        }
    }
    assert!(
        sphere_px > 300 && light_px > 5 && miss_px > 300,
        "{sphere_px} sphere, {light_px} light, {miss_px} background pixels"
    );
}

/// Per pixel, the mean luminance and the estimated variance of the mean of `seeds`
/// renders of `passes` passes each, in four error groups.
fn per_seed(
    scene: &Scene,
    sampler: SamplerKind,
    passes: u32,
    seeds: u64,
) -> Vec<(Vec<f64>, Vec<f64>)> {
    (0..seeds)
        .map(|seed| {
            let mut s = RenderSettings::new(Strategy::Mis, Some(passes), 1000 + seed);
            s.sampler = sampler;
            s.error_groups = ErrorGroups::Four;
            let film = render_film(scene, &s);
            let lum: Vec<f64> = film
                .mean()
                .data
                .iter()
                .map(|p| {
                    0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2])
                })
                .collect();
            (lum, film.luminance_variance_of_mean())
        })
        .collect()
}

/// The ratio of the mean estimated variance to the variance measured over the seeds, and
/// that ratio's standard error. Pixels are independent (each has its own random streams and
/// scrambles), so the standard error comes from the spread over pixels (delta method):
/// `R = Σ e_i / Σ m_i`, `se² = Var_i(e_i − R m_i) / (P · mean(m)²)`, which carries both the
/// noise of the 32-seed measurement and that of the estimates.
fn calibration(runs: &[(Vec<f64>, Vec<f64>)]) -> (f64, f64) {
    let seeds = runs.len() as f64;
    let pixels = runs[0].0.len();
    let (mut est, mut meas) = (Vec::new(), Vec::new());
    for i in 0..pixels {
        let mean = runs.iter().map(|r| r.0[i]).sum::<f64>() / seeds;
        meas.push(runs.iter().map(|r| (r.0[i] - mean).powi(2)).sum::<f64>() / (seeds - 1.0));
        est.push(runs.iter().map(|r| r.1[i]).sum::<f64>() / seeds);
    }
    let p = pixels as f64;
    let r = est.iter().sum::<f64>() / meas.iter().sum::<f64>();
    let m_bar = meas.iter().sum::<f64>() / p;
    let resid: Vec<f64> = est.iter().zip(&meas).map(|(e, m)| e - r * m).collect();
    let rbar = resid.iter().sum::<f64>() / p;
    let var = resid.iter().map(|x| (x - rbar).powi(2)).sum::<f64>() / (p - 1.0);
    (r, (var / p).sqrt() / m_bar)
}

#[test]
fn the_error_estimate_matches_the_error_over_seeds() {
    // 32 seeds × 16 passes (4 per error group) of 16 × 16 pixels, per scene and sampler:
    // the estimated variance of each pixel's mean, averaged over the seeds, against the
    // variance of the pixel over the seeds. Within 4 standard errors of 1 (se ≈ 3–6 %).
    let mut analytic = analytic_scene(16.0, 1.0, 4.0, 0.5);
    let (mut closed, _) = closed_sphere_scene(2.0, 1.0, 4.0, 0.8);
    for s in [&mut analytic, &mut closed] {
        s.width = 16;
        s.height = 16;
    }
    for (name, scene) in [("analytic", &analytic), ("closed sphere", &closed)] {
        for sampler in [SamplerKind::Independent, SamplerKind::Sobol] {
            let (r, se) = calibration(&per_seed(scene, sampler, 16, 32));
            println!("{name}, {sampler}: estimated / measured variance {r:.3} ± {se:.3}");
            assert!(
                se < 0.15,
                "{name}, {sampler}: the check is too weak (se {se:.3})"
            );
            assert!(
                (r - 1.0).abs() < 4.0 * se,
                "{name}, {sampler}: estimated / measured variance {r:.3} ± {se:.3}"
            );
        }
    }
}

#[test]
fn layers_need_no_surface_record_for_the_variance_alone() {
    let s: LayerSet = "variance".parse().unwrap();
    assert!(!s.needs_surface());
    let scene = analytic_scene(16.0, 1.0, 4.0, 0.5);
    let film = render_film(&scene, &with_layers(4, 0, "variance"));
    assert!(!film.has_surface_layers());
    assert_eq!(film.error_groups(), ErrorGroups::Four);
    assert!(film.layer_image(Layer::Albedo).is_none());
    assert!(film.layer_image(Layer::Variance).is_some());
}

#[test]
fn one_error_group_renders_the_default_film_without_an_estimate() {
    let mut scene = analytic_scene(16.0, 1.0, 4.0, 0.5);
    scene.width = 16;
    scene.height = 16;
    let settings = RenderSettings::new(Strategy::Mis, Some(8), 3);
    assert_eq!(settings.error_groups, ErrorGroups::One, "the default");
    assert_eq!(settings.image_settings()["error_groups"], "1");
    let film = render_film(&scene, &settings);
    assert_eq!(film.error_groups(), ErrorGroups::One);
    assert!(film.layer_image(Layer::Variance).is_none());
    assert_eq!(film.error_estimate(), None);
    // With the Sobol sampler the groups are other points: another image of the same mean.
    let four = render_film(
        &scene,
        &RenderSettings {
            error_groups: ErrorGroups::Four,
            ..settings.clone()
        },
    );
    assert!(four.error_estimate().is_some());
    assert_ne!(film.mean(), four.mean());
    // The independent sampler's numbers do not depend on the groups: the same bits.
    let by_groups = ErrorGroups::ALL.map(|error_groups| {
        render_film(
            &scene,
            &RenderSettings {
                sampler: SamplerKind::Independent,
                error_groups,
                ..settings.clone()
            },
        )
        .mean()
    });
    let bits = |i: &pathlight::film::Image| -> Vec<u32> {
        i.data.iter().flatten().map(|c| c.to_bits()).collect()
    };
    assert_eq!(bits(&by_groups[0]), bits(&by_groups[1]), "independent");
}
