//! The live paths of a batch as structure of arrays, compacted between stages.

use crate::material::SurfaceBrdf;
use crate::math::{Ray, Vec3};
use crate::scene::{Hit, SurfacePoint};

/// The paths of one batch, one entry per path in every array; entry `i` of each array is
/// path `i`. Stages read and write whole arrays; the paths that ended are removed,
/// keeping the order of the others, by [`Paths::compact_rays`] after the shading stage
/// and by the surface stages themselves, which write the paths that go on to slots
/// `0..k` as they go ([`Paths::keep_surface_path`]). An entry a stage does not keep may
/// hold a stale value: every stage writes a field before a later one reads it.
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
    pub w: Vec<Vec3>,
    /// Scattering events so far (0 at the first visible surface).
    pub bounce: Vec<u32>,
    /// The density of the BRDF sample that made `ray`, for the MIS weight of a light it
    /// hits.
    pub pdf_brdf: Vec<f32>,
    /// The surface point `ray` left from.
    pub from: Vec<Vec3>,
    /// The surface point the path is at.
    pub point: Vec<SurfacePoint>,
    /// Its BRDF.
    pub brdf: Vec<SurfaceBrdf>,
    /// The direction back along `ray`, unit.
    pub wo: Vec<Vec3>,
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
            w: Vec::with_capacity(n),
            bounce: Vec::with_capacity(n),
            pdf_brdf: Vec::with_capacity(n),
            from: Vec::with_capacity(n),
            point: Vec::with_capacity(n),
            brdf: Vec::with_capacity(n),
            wo: Vec::with_capacity(n),
            alive: Vec::with_capacity(n),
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
    /// the point it leaves (the surface point, its BRDF, `wo` and the hit are written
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
        self.w[k] = self.w[i];
        self.bounce[k] = self.bounce[i];
        self.pdf_brdf[k] = self.pdf_brdf[i];
        self.from[k] = self.from[i];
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
        self.point.resize(n, SurfacePoint::default());
        self.brdf.resize(n, SurfaceBrdf::default());
        self.wo.resize(n, Vec3::ZERO);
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
        self.point.truncate(k);
        self.brdf.truncate(k);
        self.wo.truncate(k);
        self.alive.truncate(k);
    }
}
