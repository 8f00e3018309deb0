//! The BRDF work of one path vertex with MIS, per material: the BRDF of the material, the
//! light sample's `eval` and `pdf`, then `sample`, `eval` and `pdf` of the bounce (what
//! `PathTracer::radiance` calls at a surface). Lambertian (`Ks = 0`) against the glossy BRDF
//! with each microfacet distribution; criterion reports ns per vertex.

use criterion::{Criterion, criterion_group, criterion_main};
use pathlight::material::{Brdf, Material, Microfacet};
use pathlight::math::Vec3;
use pathlight::sampler::IndependentSampler;
use std::hint::black_box;

fn vertex(c: &mut Criterion) {
    let lambertian = Material::diffuse(Vec3::new(0.6, 0.5, 0.4));
    let glossy = Material::glossy(Vec3::new(0.4, 0.37, 0.14), Vec3::splat(0.3), 120.0);
    let n = Vec3::new(0.1, 0.2, 0.97).normalize();
    let wo = Vec3::new(0.5, -0.3, 0.8).normalize();
    let to_light = Vec3::new(-0.3, 0.4, 0.87).normalize();
    let mut group = c.benchmark_group("brdf-vertex");
    let cases = [
        ("lambertian", lambertian, Microfacet::Ggx),
        ("ggx", glossy, Microfacet::Ggx),
        ("beckmann", glossy, Microfacet::Beckmann),
        ("phong", glossy, Microfacet::Phong),
    ];
    for (name, material, microfacet) in cases {
        let mut s = IndependentSampler::new(1, 0, 0);
        group.bench_function(name, |b| {
            b.iter(|| {
                let m = black_box(material);
                let brdf = m.brdf(black_box(microfacet));
                let light = brdf.eval(n, wo, to_light) * brdf.pdf(n, wo, to_light);
                let wi = brdf.sample(n, wo, &mut s);
                let bounce = brdf.eval(n, wo, wi) * brdf.pdf(n, wo, wi);
                black_box((light, bounce))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, vertex);
criterion_main!(benches);
