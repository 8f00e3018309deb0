//! The live paths of a batch as structure of arrays, compacted between stages.

use super::super::RayCounts;
use super::lanes::{ScatterLanes, SurfaceLanes};
use crate::lanes::{F8, LANES, V3};
use crate::math::{Ray, Vec3, offset_ray_origin, offset_ray_origin_lanes};
use crate::scene::{Hit, SurfacePoint};

/// A 3-vector per path, stored eight paths to a block as Embree's packets are: block `b`
/// holds the x, y and z coordinates of paths `8b..8b + 8` as three runs of eight, so
/// that the lanes of a run of eight paths load and store as whole vectors
/// ([`Soa3::lanes`], [`Soa3::set_lanes`]) rather than gathered one path at a time, and a
/// path's entry is one block look-up. (The surface point's geometry and `wo` are one
/// block of four, [`PointBlock`].)
pub(super) struct Soa3(Vec<V3<F8>>);

impl Soa3 {
    /// Entry `i`.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Vec3 {
        self.0[i / LANES].at(i % LANES)
    }

    /// Sets entry `i`.
    #[inline(always)]
    pub fn set(&mut self, i: usize, v: Vec3) {
        let (b, j) = (&mut self.0[i / LANES], i % LANES);
        (b.x.0[j], b.y.0[j], b.z.0[j]) = (v.x, v.y, v.z);
    }

    /// Entries `i..i + 8` in lanes, `i` a multiple of 8.
    #[inline(always)]
    pub fn lanes(&self, i: usize) -> V3<F8> {
        debug_assert_eq!(i % LANES, 0);
        self.0[i / LANES]
    }

    /// Sets entries `i..i + 8` to the lanes of `v`, `i` a multiple of 8.
    #[inline(always)]
    pub fn set_lanes(&mut self, i: usize, v: V3<F8>) {
        debug_assert_eq!(i % LANES, 0);
        self.0[i / LANES] = v;
    }

    /// Copies entry `i` to `k`.
    #[inline(always)]
    fn copy(&mut self, i: usize, k: usize) {
        let v = self.get(i);
        self.set(k, v);
    }

    fn with_capacity(n: usize) -> Self {
        Soa3(Vec::with_capacity(n.div_ceil(LANES)))
    }

    /// Room for `n` entries; the new blocks hold `v` in every lane (the entries of a
    /// block that was partly in use keep what they held).
    fn resize(&mut self, n: usize, v: Vec3) {
        self.0.resize(n.div_ceil(LANES), V3::splat(v));
    }

    /// Keeps the blocks of the first `n` entries.
    fn truncate(&mut self, n: usize) {
        self.0.truncate(n.div_ceil(LANES));
    }
}

/// The surface points of eight paths and their `wo`, as [`Soa3`]'s blocks are: all four
/// in one block, so that a surface stage's write is one block look-up. The offset
/// origin is not stored: the shading stage computes it in lanes from `p` and `ng`
/// ([`Paths::surface_lanes`]), as [`Scene::surface`](crate::scene::Scene::surface) does
/// for one point. The surface stages inline `Scene::surface` and leave its origin
/// unread, so its scalar arithmetic is not compiled into them (3.9 % of the bundled
/// scene's instructions, callgrind).
#[derive(Clone, Copy)]
struct PointBlock {
    p: V3<F8>,
    ns: V3<F8>,
    ng: V3<F8>,
    wo: V3<F8>,
}

/// What a path's surface point holds besides its geometry (kept a coordinate per
/// array): the shape and material hit, and the side.
#[derive(Clone, Copy, Default)]
pub(super) struct PointTag {
    material: u32,
    geom: u32,
    front: bool,
}

/// The paths of one batch, one entry per path in every array; entry `i` of each array is
/// path `i`. Stages read and write whole arrays; the paths that ended are removed,
/// keeping the order of the others, by [`Paths::compact_rays`] after the shading stage
/// and by the surface stages themselves, which write the paths that go on to slots
/// `0..k` as they go ([`Paths::keep_surface_path`]). An entry a stage does not keep may
/// hold a stale value: every stage writes a field before a later one reads it. What the
/// shading stage reads and writes in lanes (the surface point's geometry and `wo`, the
/// path weight, the point left from) is stored eight paths to a block ([`Soa3`],
/// [`SurfaceLanes`]).
pub(super) struct Paths<S> {
    /// The pixel (index into the batch's row) the path adds to.
    pub pixel: Vec<u32>,
    /// The path's own random numbers.
    pub sampler: Vec<S>,
    /// The ray last traced: the camera ray, then the extension ray.
    pub ray: Vec<Ray>,
    /// Its closest hit.
    pub hit: Vec<Option<Hit>>,
    /// The path weight (throughput).
    pub w: Soa3,
    /// Scattering events so far (0 at the first visible surface).
    pub bounce: Vec<u32>,
    /// The density of the BRDF sample that made `ray`, for the MIS weight of a light it
    /// hits.
    pub pdf_brdf: Vec<f32>,
    /// The surface point `ray` left from.
    pub from: Soa3,
    /// The surface point the path is at and the direction back along the ray that
    /// reached it, unit `wo` ([`Paths::set_point`], [`Paths::point`], [`Paths::wo`]):
    /// its position and normals ([`SurfacePoint`]'s fields of those names) and `wo`,
    /// eight paths to a block; and the rest.
    at: Vec<PointBlock>,
    tag: Vec<PointTag>,
    /// In the shading stage: false once the path has ended (removed by
    /// [`Paths::compact_rays`]).
    pub alive: Vec<bool>,
}

impl<S> Paths<S> {
    /// No paths, with room for `n`.
    pub fn with_capacity(n: usize) -> Self {
        Paths {
            pixel: Vec::with_capacity(n),
            sampler: Vec::with_capacity(n),
            ray: Vec::with_capacity(n),
            hit: Vec::with_capacity(n),
            w: Soa3::with_capacity(n),
            bounce: Vec::with_capacity(n),
            pdf_brdf: Vec::with_capacity(n),
            from: Soa3::with_capacity(n),
            at: Vec::with_capacity(n.div_ceil(LANES)),
            tag: Vec::with_capacity(n),
            alive: Vec::with_capacity(n),
        }
    }

    /// Writes back the eight scatterings `sc` of paths `i..i + 8` (at `at`, of weights
    /// `w`): every lane, the paths that end too (they are compacted away unread), so no
    /// branch follows the roulette's random outcome.
    #[inline(always)]
    pub fn write_scatter(
        &mut self,
        i: usize,
        at: &SurfaceLanes,
        w: V3<F8>,
        sc: &ScatterLanes,
        counts: &mut RayCounts,
    ) {
        counts.below_surface += u64::from((!sc.absorbed & sc.below).count());
        let goes_on = !(sc.absorbed | sc.below);
        self.w.set_lanes(i, w * sc.weight);
        self.from.set_lanes(i, at.p);
        self.pdf_brdf[i..i + LANES].copy_from_slice(&sc.pdf_brdf.0);
        for k in 0..LANES {
            self.alive[i + k] = goes_on.get(k);
            self.ray[i + k] = Ray::new(sc.origin.lane(k), sc.dir.lane(k));
        }
    }

    /// Path `i`'s surface point.
    #[inline(always)]
    pub fn point(&self, i: usize) -> SurfacePoint {
        let (b, j, tag) = (&self.at[i / LANES], i % LANES, self.tag[i]);
        let (p, ng) = (b.p.at(j), b.ng.at(j));
        SurfacePoint {
            p,
            ng,
            ns: b.ns.at(j),
            material: tag.material,
            geom: tag.geom,
            front: tag.front,
            origin: offset_ray_origin(p, ng),
        }
    }

    /// The material of path `i`'s surface point (its BRDF is the material's, glass
    /// seen from the side the point's `front` says, [`PathTracer::brdf_at`]).
    ///
    /// [`PathTracer::brdf_at`]: super::super::PathTracer::brdf_at
    #[inline(always)]
    pub fn material(&self, i: usize) -> u32 {
        self.tag[i].material
    }

    /// Path `i`'s `wo`.
    #[inline(always)]
    pub fn wo(&self, i: usize) -> Vec3 {
        self.at[i / LANES].wo.at(i % LANES)
    }

    /// Sets path `i`'s surface point (all but its offset origin, which is computed again
    /// from `p` and `ng` where it is read) and `wo`.
    #[inline(always)]
    pub fn set_point(&mut self, i: usize, q: &SurfacePoint, wo: Vec3) {
        let (at, j) = (&mut self.at[i / LANES], i % LANES);
        for (v, q) in [
            (&mut at.p, q.p),
            (&mut at.ng, q.ng),
            (&mut at.ns, q.ns),
            (&mut at.wo, wo),
        ] {
            (v.x.0[j], v.y.0[j], v.z.0[j]) = (q.x, q.y, q.z);
        }
        self.tag[i] = PointTag {
            material: q.material,
            geom: q.geom,
            front: q.front,
        };
    }

    /// The surface points of paths `i..i + 8` and their `wo`, in lanes, `i` a multiple
    /// of 8; the offset origins computed in lanes.
    #[inline(always)]
    pub fn surface_lanes(&self, i: usize) -> SurfaceLanes {
        debug_assert_eq!(i % LANES, 0);
        let at = self.at[i / LANES];
        SurfaceLanes {
            p: at.p,
            ns: at.ns,
            ng: at.ng,
            origin: offset_ray_origin_lanes(at.p, at.ng),
            wo: at.wo,
        }
    }

    /// Live paths (after the last compaction).
    pub fn len(&self) -> usize {
        self.pixel.len()
    }

    /// Removes every path whose `alive` is false (after the shading stage); the others
    /// keep their order. Entries are copied down over the ended paths (the sampler, not
    /// `Copy`, is swapped), only what the extension query and the next surface stage
    /// read: the pixel, sampler, path weight, bounce, extension ray, its BRDF density and
    /// the point it leaves (the surface point, its material, `wo` and the hit are written
    /// again before they are read).
    #[inline(always)]
    pub fn compact_rays(&mut self) {
        let n = self.len();
        let mut k = 0;
        for i in 0..n {
            if !self.alive[i] {
                continue;
            }
            if k != i {
                self.move_ray_stage(i, k);
            }
            k += 1;
        }
        self.truncate(k);
    }

    /// Copies what [`Paths::compact_rays`] keeps of path `i` to slot `k < i`.
    #[inline(always)]
    fn move_ray_stage(&mut self, i: usize, k: usize) {
        self.pixel[k] = self.pixel[i];
        self.sampler.swap(k, i);
        self.ray[k] = self.ray[i];
        self.w.copy(i, k);
        self.bounce[k] = self.bounce[i];
        self.pdf_brdf[k] = self.pdf_brdf[i];
        self.from.copy(i, k);
        self.alive[k] = true;
    }

    /// Moves what the shading stage reads of path `i` (its pixel and sampler; the
    /// surface stage writes the rest) to slot `k ≤ i`, in a surface stage that compacts
    /// as it goes.
    #[inline(always)]
    pub fn keep_surface_path(&mut self, i: usize, k: usize) {
        if k != i {
            self.pixel[k] = self.pixel[i];
            self.sampler.swap(k, i);
        }
        self.alive[k] = true;
    }

    /// Gives the other arrays an entry for each camera path (pixel, sampler and ray
    /// pushed): no hit yet, a unit path weight, and placeholders that the first surface
    /// stage writes before they are read. (Filled whole rather than pushed entry by
    /// entry: 2.2 M fewer instructions on the bundled scene at 80×60, 4 passes.)
    #[inline(always)]
    pub fn fill_camera_paths(&mut self) {
        let n = self.pixel.len();
        self.hit.resize(n, None);
        self.w.resize(n, Vec3::ONE);
        self.bounce.resize(n, 0);
        self.pdf_brdf.resize(n, 0.0);
        self.from.resize(n, Vec3::ZERO);
        let zero = V3::splat(Vec3::ZERO);
        let block = PointBlock {
            p: zero,
            ns: zero,
            ng: zero,
            wo: zero,
        };
        self.at.resize(n.div_ceil(LANES), block);
        self.tag.resize(n, PointTag::default());
        self.alive.resize(n, true);
    }

    /// Removes every path (the arrays keep their memory).
    pub fn clear(&mut self) {
        self.truncate(0);
    }

    /// Keeps the first `k` paths.
    pub fn truncate(&mut self, k: usize) {
        self.pixel.truncate(k);
        self.sampler.truncate(k);
        self.ray.truncate(k);
        self.hit.truncate(k);
        self.w.truncate(k);
        self.bounce.truncate(k);
        self.pdf_brdf.truncate(k);
        self.from.truncate(k);
        self.at.truncate(k.div_ceil(LANES));
        self.tag.truncate(k);
        self.alive.truncate(k);
    }
}
