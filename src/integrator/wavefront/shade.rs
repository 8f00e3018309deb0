//! The shading stage: at every live path's surface point `SampleLight` and its shadow
//! ray, then Russian roulette and `SampleBRDF`, eight paths at a time in lanes.

use super::super::path::Scatter;
use super::super::{RayCounts, Strategy};
use super::paths::Paths;
use super::shadows::Shadows;
use super::{Wavefront, lanes};
use crate::lanes::{LANES, with_widest_isa};
use crate::material::{Brdf, BrdfLanes, ExpLobeLanes, GgxLanes, LobeLanes, SurfaceBrdf};
use crate::sampler::Sampler;

impl Wavefront<'_, '_> {
    /// At every path's surface point, `SampleLight` and its shadow ray, then Russian
    /// roulette and `SampleBRDF`: the shadow rays to trace and the extension rays of the
    /// paths that go on. Eight paths at a time in lanes ([`lanes::connect_light`],
    /// [`lanes::scatter`]), loaded once for both (eight with Beckmann or Phong lobes in
    /// a copy of their own, [`Self::shade_exp_lobes`]); eight with glass among them, and
    /// the rest, path by path.
    #[inline(always)]
    pub(super) fn shade<S: Sampler>(
        &self,
        paths: &mut Paths<S>,
        shadows: &mut Shadows,
        counts: &mut RayCounts,
    ) {
        shadows.reserve(paths.len());
        let mut done = 0;
        while done + LANES <= paths.len() {
            let r = done..done + LANES;
            let at = paths.surface_lanes(done);
            let w = paths.w.lanes(done);
            let surfaces = &self.brdfs(paths, done);
            let brdf = BrdfLanes::<GgxLanes>::gather(surfaces);
            let samplers: &mut [S; LANES] = (&mut paths.sampler[r.clone()]).try_into().unwrap();
            // Glass connects through its surface too, and not at all when smooth: path by
            // path.
            let glass = surfaces.iter().any(|b| b.transmits());
            if brdf.is_none()
                && !glass
                && let Some(other) = BrdfLanes::<ExpLobeLanes>::gather(surfaces)
            {
                self.shade_exp_lobes(paths, done, &other, shadows, counts);
                done += LANES;
                continue;
            }
            let links = if glass {
                None
            } else {
                self.connect_lanes(&at, surfaces, brdf.as_ref(), samplers)
            };
            match links {
                Some(links) => shadows.push_lanes(&links, w, &paths.pixel[r.clone()]),
                None => {
                    for i in r.clone() {
                        self.connect_one(paths, i, shadows);
                    }
                }
            }
            let Some(brdf) = brdf else {
                for i in r {
                    self.scatter_one(paths, i, counts);
                }
                done += LANES;
                continue;
            };
            let bounce = &paths.bounce[r.clone()];
            let samplers: &mut [S; LANES] = (&mut paths.sampler[r.clone()]).try_into().unwrap();
            let sc = lanes::scatter(self.tracer, &at, &brdf, bounce, w, samplers);
            paths.write_scatter(done, &at, w, &sc, counts);
            done += LANES;
        }
        for i in done..paths.len() {
            self.connect_one(paths, i, shadows);
            self.scatter_one(paths, i, counts);
        }
    }

    /// [`Self::shade`]'s eight paths from `i` whose glossy lobes are Beckmann's or
    /// Phong's (`brdf`), in lanes: `SampleLight`, roulette and `SampleBRDF` as for GGX's,
    /// out of line (compiled for AVX2 where the CPU has it), so that the GGX lanes'
    /// copy, the default's, stays as small as it was. (Inlined beside them, the two lobes
    /// cost the bundled scene 2 % of its instructions.)
    #[inline(never)]
    fn shade_exp_lobes<S: Sampler>(
        &self,
        paths: &mut Paths<S>,
        i: usize,
        brdf: &BrdfLanes<ExpLobeLanes>,
        shadows: &mut Shadows,
        counts: &mut RayCounts,
    ) {
        with_widest_isa(
            #[inline(always)]
            || {
                let r = i..i + LANES;
                let at = paths.surface_lanes(i);
                let w = paths.w.lanes(i);
                let surfaces = &self.brdfs(paths, i);
                let samplers: &mut [S; LANES] = (&mut paths.sampler[r.clone()]).try_into().unwrap();
                if let Some(links) = self.connect_lanes(&at, surfaces, Some(brdf), samplers) {
                    shadows.push_lanes(&links, w, &paths.pixel[r.clone()]);
                }
                let bounce = &paths.bounce[r.clone()];
                let samplers: &mut [S; LANES] = (&mut paths.sampler[r.clone()]).try_into().unwrap();
                let sc = lanes::scatter(self.tracer, &at, brdf, bounce, w, samplers);
                paths.write_scatter(i, &at, w, &sc, counts);
            },
        )
    }

    /// The BRDFs of paths `i..i + 8`, their materials' (as seen from outside: glass,
    /// which depends on the side, is shaded path by path, [`PathTracer::brdf_at`]).
    ///
    /// [`PathTracer::brdf_at`]: super::super::PathTracer::brdf_at
    #[inline(always)]
    fn brdfs<'s, S>(&'s self, paths: &Paths<S>, i: usize) -> [&'s SurfaceBrdf; LANES] {
        std::array::from_fn(|j| self.tracer.brdf_of(paths.material(i + j)))
    }

    /// `SampleLight` for eight paths in lanes ([`lanes::connect_light`], of the
    /// strategy's kind); `None` where there is none to make (implicit paths, no lights),
    /// no number drawn.
    #[inline(always)]
    fn connect_lanes<S: Sampler, L: LobeLanes>(
        &self,
        at: &lanes::SurfaceLanes,
        surfaces: &[&SurfaceBrdf; LANES],
        brdf: Option<&BrdfLanes<L>>,
        samplers: &mut [S; LANES],
    ) -> Option<lanes::LinkLanes> {
        let t = self.tracer;
        match t.strategy {
            Strategy::Mis => lanes::connect_light::<S, _, false>(t, at, surfaces, brdf, samplers),
            Strategy::Explicit => {
                lanes::connect_light::<S, _, true>(t, at, surfaces, brdf, samplers)
            }
            Strategy::Implicit => None,
        }
    }

    /// `SampleLight` for path `i` alone.
    #[inline(always)]
    fn connect_one<S: Sampler>(&self, paths: &mut Paths<S>, i: usize, shadows: &mut Shadows) {
        let p = paths.point(i);
        let link = self.tracer.connect_light(
            &p,
            paths.wo(i),
            &self.tracer.brdf_at(&p),
            &mut paths.sampler[i],
        );
        if let Some(link) = link {
            shadows.push(
                link.shadow,
                link.light_shape,
                paths.w.get(i) * link.value,
                paths.pixel[i],
            );
        }
    }

    /// Russian roulette and `SampleBRDF` for path `i` alone.
    #[inline(always)]
    fn scatter_one<S: Sampler>(&self, paths: &mut Paths<S>, i: usize, counts: &mut RayCounts) {
        {
            let p = paths.point(i);
            let w = paths.w.get(i);
            let scatter = self.tracer.scatter(
                &p,
                paths.wo(i),
                &self.tracer.brdf_at(&p),
                paths.bounce[i],
                w,
                &mut paths.sampler[i],
            );
            match scatter {
                Scatter::Absorbed => paths.alive[i] = false,
                Scatter::BelowSurface => {
                    counts.below_surface += 1;
                    paths.alive[i] = false;
                }
                Scatter::Extend {
                    ray,
                    weight,
                    pdf_brdf,
                } => {
                    paths.w.set(i, w * weight);
                    paths.from.set(i, p.p);
                    paths.ray[i] = ray;
                    paths.pdf_brdf[i] = pdf_brdf;
                }
            }
        }
    }
}
