//! The film's exact state: fixed-point per-pixel sums that do not depend on how passes are
//! grouped, and the set of passes they hold.
//!
//! Floating-point addition is not associative, so an f64 sum over passes depends on the
//! order they were added in: one process, four shards merged, or a render resumed would
//! each round differently. Integers add associatively, so the film keeps every sample as
//! an integer multiple of [`QUANTUM`] and sums those exactly:
//!
//! - A sample channel `v` (an f32) is stored as `round(v · 2^40)` (ties to even), exact for
//!   `|v| ≥ 2^-17` and within half a quantum (4.5e-13) below that.
//! - A channel with `|v| ≥ 2^55` ([`MAX_SAMPLE`](super::sums::MAX_SAMPLE), 3.6e16), or a
//!   NaN or infinite one, drops the whole sample: it is not added and is counted (the
//!   pixel's mean is then over its remaining samples). Each stored channel is then below 2^95 in magnitude; a film holds
//!   at most 2^32 passes (pass indices are `u32`), so every sum stays below 2^127 and an
//!   `i128` cannot overflow. Merging films adds sums with checked arithmetic all the same.
//! - The sums are kept per **error group**: a film of `K` groups ([`ErrorGroups`]: 1, the
//!   default, or 4) adds pass `p` to group `p mod K`. The groups' means are independent
//!   estimates of the pixel (the Sobol sampler scrambles each group with its own seed),
//!   which is what the error estimate needs; the image is their sum. One group gives no
//!   estimate and keeps the Sobol sampler's points in one set.
//! - With the surface layers (albedo, normal, depth), each sample also adds its first
//!   visible surface's albedo, shading normal and depth, in the same fixed point (depth
//!   clamped at [`MAX_SAMPLE`](super::sums::MAX_SAMPLE)), and the number of samples that
//!   hit a surface.
//!
//! That is 48 bytes per pixel and group (three `i128` sums): 48 with one group, 192 with
//! four; 120 more with the surface layers; plus a sparse list of the pixels that had
//! samples dropped.

use std::collections::BTreeMap;

use rayon::prelude::*;

use super::sums::{add3, fixed3, rgb_of};
use super::{ErrorGroups, Image, MAX_ERROR_GROUPS, PassSet, QUANTUM, SurfaceSample, SurfaceSums};
use crate::math::Vec3;

#[cfg(test)]
#[path = "accum_tests.rs"]
mod tests;

/// Where the first dropped sample was: the lowest pass, and in it the lowest pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct DroppedAt {
    /// The pass index.
    pub pass: u32,
    /// The pixel index (row-major, film row 0 = the picture's bottom row).
    pub pixel: u32,
}

/// The progressive accumulation buffer: exact per-pixel sums of the passes it holds
/// (see the module doc for the fixed-point scheme).
///
/// Rows are numbered with `y = 0` at the **bottom** of the picture; [`Film::mean`] flips them
/// into an [`Image`] (top row first).
#[derive(Clone, Debug)]
pub struct Film {
    width: usize,
    height: usize,
    /// How many error groups the passes are dealt to.
    pub(super) groups: ErrorGroups,
    /// `width * height * groups` R, G, B sums, pixel-major (pixel `i`'s group `g` at
    /// `i * groups + g`), pixels row-major, `y = 0` (bottom row) first.
    pub(super) sums: Vec<[i128; 3]>,
    /// The surface layers' sums, when the film records them (same order).
    pub(super) surface: Option<Vec<SurfaceSums>>,
    pub(super) passes: PassSet,
    /// Pixels that had samples dropped, with how many per error group (the first
    /// `groups` entries; sparse: in a sound render it stays empty).
    pub(super) dropped: BTreeMap<u32, [u32; MAX_ERROR_GROUPS]>,
    pub(super) first_dropped: Option<DroppedAt>,
    /// Adaptive sampling's per-pixel stops: empty while no pixel has stopped (every
    /// uniform render), else one entry per pixel (same order), the pass before which the
    /// pixel stopped ([`ACTIVE`] for a pixel still rendered). A pixel holds the film's
    /// passes below its stop.
    pub(super) stops: Vec<u32>,
    /// How many pixels are active (stop [`ACTIVE`]).
    pub(super) active: usize,
}

/// The stop of a pixel that has not stopped.
pub const ACTIVE: u32 = u32::MAX;

impl Film {
    /// An empty film (all sums zero, no passes) of the image alone, in one error group.
    pub fn new(width: usize, height: usize) -> Film {
        Film::with_layout(width, height, false, ErrorGroups::One)
    }

    /// An empty film in one error group that also records the surface layers (albedo,
    /// normal, depth) when `surface` is true.
    pub fn with_surface_layers(width: usize, height: usize, surface: bool) -> Film {
        Film::with_layout(width, height, surface, ErrorGroups::One)
    }

    /// An empty film that deals its passes to `groups` error groups and records the
    /// surface layers when `surface` is true: `48 · groups` bytes per pixel, 120 more with
    /// the surface layers.
    pub fn with_layout(width: usize, height: usize, surface: bool, groups: ErrorGroups) -> Film {
        Film {
            width,
            height,
            groups,
            sums: vec![[0; 3]; width * height * groups.count()],
            surface: surface.then(|| vec![SurfaceSums::default(); width * height]),
            passes: PassSet::new(),
            dropped: BTreeMap::new(),
            first_dropped: None,
            stops: Vec::new(),
            active: width * height,
        }
    }

    /// An empty film of this one's size and layout whose pixels have this one's stops: the
    /// film a shard of an adaptive render's next round renders into.
    pub fn empty_with_stops(&self) -> Film {
        let mut film =
            Film::with_layout(self.width, self.height, self.surface.is_some(), self.groups);
        film.stops = self.stops.clone();
        film.active = self.active;
        film
    }

    /// How many error groups the film deals its passes to.
    pub fn error_groups(&self) -> ErrorGroups {
        self.groups
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// True when the film records the surface layers.
    pub fn has_surface_layers(&self) -> bool {
        self.surface.is_some()
    }

    /// Number of passes held.
    pub fn passes(&self) -> u32 {
        // At most 2^32 − 1 passes fit in distinct u32 indices… plus one: saturate.
        u32::try_from(self.passes.count()).unwrap_or(u32::MAX)
    }

    /// Which passes the film holds.
    pub fn pass_set(&self) -> &PassSet {
        &self.passes
    }

    /// The exact R, G, B sums in units of [`QUANTUM`], pixel-major: pixel `i`'s group `g`
    /// at `i * groups + g` ([`Film::error_groups`]), pixels row-major, film row 0 (the
    /// picture's bottom row) first.
    pub fn sums(&self) -> &[[i128; 3]] {
        &self.sums
    }

    /// Pixel `i`'s sums (row-major index, film row 0 first), one per error group.
    pub fn pixel_sums(&self, i: usize) -> &[[i128; 3]] {
        let k = self.groups.count();
        &self.sums[i * k..(i + 1) * k]
    }

    /// Number of pixels.
    pub(super) fn pixel_count(&self) -> usize {
        self.width * self.height
    }

    /// The surface layers' exact sums, if recorded (same order as [`Film::sums`]).
    pub fn surface_sums(&self) -> Option<&[SurfaceSums]> {
        self.surface.as_deref()
    }

    /// True while some pixel has stopped (adaptive sampling); a uniform film never has.
    pub fn has_stops(&self) -> bool {
        !self.stops.is_empty()
    }

    /// The pass before which pixel `i` (row-major, film row 0 first) stopped, or
    /// [`ACTIVE`].
    pub fn stop(&self, i: usize) -> u32 {
        self.stops.get(i).copied().unwrap_or(ACTIVE)
    }

    /// True if pixel `i` is still rendered.
    pub fn is_active(&self, i: usize) -> bool {
        self.stop(i) == ACTIVE
    }

    /// How many pixels are still rendered.
    pub fn active_count(&self) -> usize {
        self.active
    }

    /// Stops each pixel of `pixels` (active ones; others are left as they are) before
    /// pass `pass`: it holds no pass from `pass` on, and [`Film::add_active_pass`] skips
    /// it. Returns how many pixels stopped.
    pub fn stop_pixels(&mut self, pass: u32, pixels: impl IntoIterator<Item = usize>) -> usize {
        assert!(pass != ACTIVE, "pass {pass} is no stop");
        let mut n = 0;
        for i in pixels {
            if self.stops.is_empty() {
                self.stops = vec![ACTIVE; self.pixel_count()];
            }
            if self.stops[i] == ACTIVE {
                self.stops[i] = pass;
                n += 1;
            }
        }
        self.active -= n;
        n
    }

    /// The stopped pixels as (pixel, stop), pixels ascending.
    pub(super) fn stopped_entries(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.stops
            .iter()
            .enumerate()
            .filter(|(_, s)| **s != ACTIVE)
            .map(|(i, &s)| (i as u32, s))
    }

    /// Sets pixel `i`'s stop to `stop` if that is earlier than its own (a merge).
    pub(super) fn merge_stop(&mut self, i: usize, stop: u32) {
        if stop == ACTIVE {
            return;
        }
        if self.stops.is_empty() {
            self.stops = vec![ACTIVE; self.pixel_count()];
        }
        if self.stops[i] == ACTIVE {
            self.active -= 1;
        }
        self.stops[i] = self.stops[i].min(stop);
    }

    /// Passes pixel `i` holds: the film's passes below its stop.
    pub fn pixel_passes(&self, i: usize) -> u64 {
        match self.stop(i) {
            ACTIVE => self.passes.count(),
            s => self.passes.below(s).count(),
        }
    }

    /// Pixel-passes held over the whole film (each pixel's [`Film::pixel_passes`]).
    pub fn pixel_passes_total(&self) -> u64 {
        if self.stops.is_empty() {
            return self.passes.count() * self.pixel_count() as u64;
        }
        let mut by_stop: BTreeMap<u32, u64> = BTreeMap::new();
        for &s in &self.stops {
            *by_stop.entry(s).or_default() += 1;
        }
        by_stop
            .iter()
            .map(|(&s, &n)| {
                let held = if s == ACTIVE {
                    self.passes.count()
                } else {
                    self.passes.below(s).count()
                };
                held * n
            })
            .sum()
    }

    /// Adds pass number `pass` to the active pixels only: `pixels` lists them (row-major
    /// indices, film row 0 first, ascending), `samples` (and `surfaces`, as for
    /// [`Film::add_pass`]) hold one sample per listed pixel. The stopped pixels are not
    /// walked. Returns how many samples were dropped.
    ///
    /// # Panics
    /// If `pixels` is not the film's active pixels in ascending order, a slice's length
    /// differs from `pixels`', or the film already holds pass `pass` (renderer bugs).
    pub fn add_active_pass(
        &mut self,
        pass: u32,
        pixels: &[u32],
        samples: &[Vec3],
        surfaces: Option<&[SurfaceSample]>,
    ) -> u64 {
        if self.stops.is_empty() {
            assert_eq!(pixels.len(), self.pixel_count(), "every pixel is active");
            return self.add_pass(pass, samples, surfaces);
        }
        assert_eq!(pixels.len(), self.active, "the active pixels");
        assert_eq!(samples.len(), pixels.len(), "a sample per active pixel");
        assert_eq!(
            surfaces.is_some(),
            self.surface.is_some(),
            "surface samples exactly when the film records them"
        );
        assert!(
            pixels.windows(2).all(|w| w[0] < w[1])
                && pixels.iter().all(|&i| self.stops[i as usize] == ACTIVE),
            "active pixels in ascending order"
        );
        assert!(
            self.passes.insert(pass..pass + 1).is_ok(),
            "pass {pass} added twice"
        );
        let k = self.groups.count();
        let group = pass as usize % k;
        let mut dropped = 0;
        for (j, (&i, &v)) in pixels.iter().zip(samples).enumerate() {
            let i = i as usize;
            match fixed3(v) {
                Some(t) => {
                    add3(&mut self.sums[i * k + group], &t);
                    if let (Some(layers), Some(s)) = (&mut self.surface, surfaces) {
                        layers[i].add(&SurfaceSums::terms(&s[j]));
                    }
                }
                None => {
                    dropped += 1;
                    self.dropped.entry(i as u32).or_default()[group] += 1;
                    let at = DroppedAt {
                        pass,
                        pixel: i as u32,
                    };
                    self.first_dropped = Some(self.first_dropped.map_or(at, |f| f.min(at)));
                }
            }
        }
        dropped
    }

    /// Adds pass number `pass`: `width * height` samples, row-major, `y = 0` (bottom) first,
    /// with their first visible surfaces when the film records the surface layers.
    ///
    /// A sample with a NaN, infinite or too large ([`MAX_SAMPLE`](super::sums::MAX_SAMPLE)) channel is dropped: it is
    /// not added (nor its surface), and that pixel's mean is taken over its remaining
    /// samples. Returns how many samples were dropped.
    ///
    /// # Panics
    /// If a slice's length is not `width * height`, `surfaces` is given exactly when the
    /// film has no surface layers, or the film already holds pass `pass` (renderer bugs,
    /// not user errors).
    pub fn add_pass(
        &mut self,
        pass: u32,
        samples: &[Vec3],
        surfaces: Option<&[SurfaceSample]>,
    ) -> u64 {
        assert_eq!(
            samples.len(),
            self.pixel_count(),
            "pass size does not match the film"
        );
        assert!(
            self.stops.is_empty(),
            "a film with stopped pixels adds active ones"
        );
        assert_eq!(
            surfaces.is_some(),
            self.surface.is_some(),
            "surface samples exactly when the film records them"
        );
        assert!(
            self.passes.insert(pass..pass + 1).is_ok(),
            "pass {pass} added twice"
        );
        let k = self.groups.count();
        let group = pass as usize % k;
        let dropped: u64 = match (&mut self.surface, surfaces) {
            (Some(layers), Some(surfaces)) => {
                assert_eq!(surfaces.len(), samples.len(), "surface samples per pixel");
                self.sums
                    .par_chunks_mut(k)
                    .zip(layers.par_iter_mut())
                    .zip(samples.par_iter().zip(surfaces.par_iter()))
                    .map(|((sum, layer), (&v, s))| match fixed3(v) {
                        Some(t) => {
                            add3(&mut sum[group], &t);
                            layer.add(&SurfaceSums::terms(s));
                            0
                        }
                        None => 1,
                    })
                    .sum()
            }
            _ => self
                .sums
                .par_chunks_mut(k)
                .zip(samples.par_iter())
                .map(|(sum, &v)| match fixed3(v) {
                    Some(t) => {
                        add3(&mut sum[group], &t);
                        0
                    }
                    None => 1,
                })
                .sum(),
        };
        if dropped > 0 {
            for (i, &v) in samples.iter().enumerate() {
                if fixed3(v).is_none() {
                    self.dropped.entry(i as u32).or_default()[group] += 1;
                    let at = DroppedAt {
                        pass,
                        pixel: i as u32,
                    };
                    self.first_dropped = Some(self.first_dropped.map_or(at, |f| f.min(at)));
                }
            }
        }
        dropped
    }

    /// Samples dropped so far (non-finite or too large), over all pixels.
    pub fn dropped(&self) -> u64 {
        self.dropped.values().flatten().map(|&n| u64::from(n)).sum()
    }

    /// The first dropped sample, if any, as (x, row from the top, pass).
    pub fn first_dropped(&self) -> Option<(usize, usize, u32)> {
        self.first_dropped.map(|d| {
            let (i, w) = (d.pixel as usize, self.width.max(1));
            (i % w, self.height - 1 - i / w, d.pass)
        })
    }

    /// The mean of all passes as an [`Image`] (top row first). Black if no pass was added.
    pub fn mean(&self) -> Image {
        let data = self.top_row_first(|i, n| {
            let n: u64 = n.iter().sum();
            let scale = if n == 0 { 0.0 } else { QUANTUM / n as f64 };
            rgb_of(self.pixel_sums(i)).map(|c| (c as f64 * scale) as f32)
        });
        self.image(data)
    }

    /// An image of this film's size from pixels in top-row-first order.
    pub(super) fn image(&self, data: Vec<[f32; 3]>) -> Image {
        Image {
            width: self.width,
            height: self.height,
            data,
        }
    }

    /// `f(pixel index, samples per error group)` of every pixel, top row first (the order
    /// of [`Image`]), where a group's samples are the pixel's passes (those below its stop)
    /// less its dropped ones (one entry per group of the film).
    pub(super) fn top_row_first<T>(&self, f: impl Fn(usize, &[u64]) -> T) -> Vec<T> {
        let k = self.groups.count();
        let all = self.passes.count_by_group(k);
        // The few distinct stops (round boundaries) and their passes per group.
        let mut by_stop: BTreeMap<u32, [u64; MAX_ERROR_GROUPS]> = BTreeMap::new();
        for &s in &self.stops {
            if s != ACTIVE && !by_stop.contains_key(&s) {
                by_stop.insert(s, self.passes.below(s).count_by_group(k));
            }
        }
        let mut out = Vec::with_capacity(self.pixel_count());
        if self.width > 0 {
            for y in (0..self.height).rev() {
                out.extend((0..self.width).map(|x| {
                    let i = y * self.width + x;
                    let mut n = match self.stop(i) {
                        ACTIVE => all,
                        s => by_stop[&s],
                    };
                    if let Some(d) = self.dropped.get(&(i as u32)) {
                        for g in 0..k {
                            n[g] = n[g].saturating_sub(u64::from(d[g]));
                        }
                    }
                    f(i, &n[..k])
                }));
            }
        }
        out
    }
}
