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
//! - A channel with `|v| ≥ 2^55` ([`MAX_SAMPLE`], 3.6e16), or a NaN or infinite one, drops
//!   the whole sample: it is not added and is counted (the pixel's mean is then over its
//!   remaining samples). Each stored channel is then below 2^95 in magnitude; a film holds
//!   at most 2^32 passes (pass indices are `u32`), so every sum stays below 2^127 and an
//!   `i128` cannot overflow. Merging films adds sums with checked arithmetic all the same.
//! - One second moment per pixel, for variance estimates: `Σ min(Y, 2^27)²` of the
//!   sample's luminance `Y = 0.2126 R + 0.7152 G + 0.0722 B`, in units of 2^-40, in a
//!   `u128` (each term below 2^94, so 2^32 of them stay below 2^126).
//!
//! That is 64 bytes per pixel (three `i128` sums and one `u128`), plus a sparse list of the
//! pixels that had samples dropped.

use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;

use rayon::prelude::*;

use super::Image;
use crate::math::Vec3;

#[cfg(test)]
#[path = "accum_tests.rs"]
mod tests;

/// Fractional bits of the fixed-point sums.
pub const FRACTION_BITS: i32 = 40;
/// The value of one unit of a fixed-point sum, 2^-40 ≈ 9.1e-13.
pub const QUANTUM: f64 = 1.0 / (1u64 << FRACTION_BITS) as f64;
/// Sample channels of this magnitude or more (2^55 ≈ 3.6e16) are dropped and counted.
pub const MAX_SAMPLE: f32 = (1u64 << 55) as f32;
/// The luminance is clamped at this value (2^27 ≈ 1.3e8) in the second moment.
pub const MAX_MOMENT_LUMINANCE: f64 = (1u64 << 27) as f64;

const SCALE: f64 = (1u64 << FRACTION_BITS) as f64;

/// `round(v · 2^40)` (ties to even) of a finite `|v| < 2^55`, from the bits of `v`: the
/// same integer as `(f64::from(v) * 2^40).round_ties_even() as i128`, without the slow
/// float-to-i128 conversion.
#[inline]
fn to_fixed(v: f32) -> i128 {
    let bits = v.to_bits();
    let exp = ((bits >> 23) & 0xff) as i32;
    let frac = bits & 0x7f_ffff;
    // Subnormals have no implicit bit and the exponent of the smallest normal.
    let (m, e) = if exp == 0 {
        (frac, 1)
    } else {
        (frac | 0x80_0000, exp)
    };
    // |v| = m · 2^(e − 150), so |v| · 2^40 = m · 2^(e − 110).
    let shift = e - 110;
    let mag: i128 = if shift >= 0 {
        i128::from(m) << shift
    } else if shift > -32 {
        let s = (-shift) as u32;
        let (q, r) = (m >> s, m & ((1u32 << s) - 1));
        let half = 1u32 << (s - 1);
        i128::from(q + u32::from(r > half || (r == half && q & 1 == 1)))
    } else {
        0 // below a quarter of a quantum (m < 2^24 ≤ 2^31): rounds to 0
    };
    if bits >> 31 == 1 { -mag } else { mag }
}

/// The exact sums of one pixel: 64 bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(C)]
pub struct PixelSums {
    /// Σ of each channel, in units of [`QUANTUM`].
    pub rgb: [i128; 3],
    /// Σ of the clamped luminance squared, in units of [`QUANTUM`].
    pub y2: u128,
}

impl PixelSums {
    /// The sample as fixed-point terms, or `None` if it is to be dropped.
    #[inline]
    fn terms(v: Vec3) -> Option<PixelSums> {
        let ok = |c: f32| c.is_finite() && c.abs() < MAX_SAMPLE;
        if !(ok(v.x) && ok(v.y) && ok(v.z)) {
            return None;
        }
        let y = 0.2126 * f64::from(v.x) + 0.7152 * f64::from(v.y) + 0.0722 * f64::from(v.z);
        let y = y.abs().min(MAX_MOMENT_LUMINANCE);
        Some(PixelSums {
            rgb: [to_fixed(v.x), to_fixed(v.y), to_fixed(v.z)],
            y2: (y * y * SCALE).round_ties_even() as u128,
        })
    }

    #[inline]
    fn add(&mut self, t: &PixelSums) {
        // Cannot overflow within one film (see the module doc).
        for (s, t) in self.rgb.iter_mut().zip(t.rgb) {
            *s += t;
        }
        self.y2 += t.y2;
    }

    /// `self + other`, or `None` on overflow.
    pub fn checked_add(&self, other: &PixelSums) -> Option<PixelSums> {
        Some(PixelSums {
            rgb: [
                self.rgb[0].checked_add(other.rgb[0])?,
                self.rgb[1].checked_add(other.rgb[1])?,
                self.rgb[2].checked_add(other.rgb[2])?,
            ],
            y2: self.y2.checked_add(other.y2)?,
        })
    }

    /// The 64 bytes of the state file (little-endian: r, g, b, y²).
    pub fn to_le_bytes(&self) -> [u8; 64] {
        let mut b = [0u8; 64];
        for (i, s) in self.rgb.iter().enumerate() {
            b[16 * i..16 * i + 16].copy_from_slice(&s.to_le_bytes());
        }
        b[48..].copy_from_slice(&self.y2.to_le_bytes());
        b
    }

    /// Inverse of [`PixelSums::to_le_bytes`].
    pub fn from_le_bytes(b: &[u8; 64]) -> PixelSums {
        let word = |i: usize| -> [u8; 16] { b[16 * i..16 * i + 16].try_into().expect("16 bytes") };
        PixelSums {
            rgb: [
                i128::from_le_bytes(word(0)),
                i128::from_le_bytes(word(1)),
                i128::from_le_bytes(word(2)),
            ],
            y2: u128::from_le_bytes(word(3)),
        }
    }
}

/// A set of pass indices as sorted, disjoint, non-adjacent half-open ranges.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PassSet {
    ranges: Vec<Range<u32>>,
}

impl PassSet {
    /// No passes.
    pub fn new() -> PassSet {
        PassSet::default()
    }

    /// The ranges, sorted.
    pub fn ranges(&self) -> &[Range<u32>] {
        &self.ranges
    }

    /// How many passes.
    pub fn count(&self) -> u64 {
        self.ranges.iter().map(|r| u64::from(r.end - r.start)).sum()
    }

    /// True if `pass` is in the set.
    pub fn contains(&self, pass: u32) -> bool {
        self.ranges.iter().any(|r| r.contains(&pass))
    }

    /// The first range that shares a pass with `r`, if any.
    pub fn overlap(&self, r: &Range<u32>) -> Option<Range<u32>> {
        self.ranges
            .iter()
            .find(|s| s.start < r.end && r.start < s.end)
            .cloned()
    }

    /// Adds the passes of `r`; `Err` with the range already held if they overlap.
    pub fn insert(&mut self, r: Range<u32>) -> Result<(), Range<u32>> {
        if r.is_empty() {
            return Ok(());
        }
        if let Some(o) = self.overlap(&r) {
            return Err(o);
        }
        let at = self.ranges.partition_point(|s| s.start < r.start);
        self.ranges.insert(at, r);
        // Join neighbours that touch.
        let mut joined: Vec<Range<u32>> = Vec::with_capacity(self.ranges.len());
        for s in self.ranges.drain(..) {
            match joined.last_mut() {
                Some(last) if last.end == s.start => last.end = s.end,
                _ => joined.push(s),
            }
        }
        self.ranges = joined;
        Ok(())
    }

    /// The passes of `0..total` that are not in the set.
    pub fn missing(&self, total: u32) -> PassSet {
        let mut out = PassSet::new();
        let mut next = 0;
        for r in &self.ranges {
            if r.start > next {
                out.ranges.push(next..r.start.min(total));
            }
            next = next.max(r.end);
        }
        if next < total {
            out.ranges.push(next..total);
        }
        out.ranges.retain(|r| !r.is_empty());
        out
    }
}

impl fmt::Display for PassSet {
    /// `0..16, 32..64` (half-open), or `none`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.ranges.is_empty() {
            return f.write_str("none");
        }
        for (i, r) in self.ranges.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{}..{}", r.start, r.end)?;
        }
        Ok(())
    }
}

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
    /// `width * height` sums, row-major, `y = 0` (bottom row) first.
    pub(super) pixels: Vec<PixelSums>,
    pub(super) passes: PassSet,
    /// Pixels that had samples dropped, with how many (sparse: in a sound render it stays
    /// empty).
    pub(super) dropped: BTreeMap<u32, u32>,
    pub(super) first_dropped: Option<DroppedAt>,
}

impl Film {
    /// An empty film (all sums zero, no passes).
    pub fn new(width: usize, height: usize) -> Film {
        Film {
            width,
            height,
            pixels: vec![PixelSums::default(); width * height],
            passes: PassSet::new(),
            dropped: BTreeMap::new(),
            first_dropped: None,
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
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

    /// The exact sums, row-major, film row 0 (the picture's bottom row) first.
    pub fn sums(&self) -> &[PixelSums] {
        &self.pixels
    }

    /// Adds pass number `pass`: `width * height` samples, row-major, `y = 0` (bottom) first.
    ///
    /// A sample with a NaN, infinite or too large ([`MAX_SAMPLE`]) channel is dropped: it is
    /// not added, and that pixel's mean is taken over its remaining samples. Returns how
    /// many samples were dropped.
    ///
    /// # Panics
    /// If `pass.len() != width * height` or the film already holds pass `pass` (renderer
    /// bugs, not user errors).
    pub fn add_pass(&mut self, pass: u32, samples: &[Vec3]) -> u64 {
        assert_eq!(
            samples.len(),
            self.pixels.len(),
            "pass size does not match the film"
        );
        assert!(
            self.passes.insert(pass..pass + 1).is_ok(),
            "pass {pass} added twice"
        );
        let dropped: u64 = self
            .pixels
            .par_iter_mut()
            .zip(samples.par_iter())
            .map(|(sum, &v)| match PixelSums::terms(v) {
                Some(t) => {
                    sum.add(&t);
                    0
                }
                None => 1,
            })
            .sum();
        if dropped > 0 {
            for (i, &v) in samples.iter().enumerate() {
                if PixelSums::terms(v).is_none() {
                    *self.dropped.entry(i as u32).or_insert(0) += 1;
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
        self.dropped.values().map(|&n| u64::from(n)).sum()
    }

    /// The first dropped sample, if any, as (x, row from the top, pass).
    pub fn first_dropped(&self) -> Option<(usize, usize, u32)> {
        self.first_dropped.map(|d| {
            let (i, w) = (d.pixel as usize, self.width.max(1));
            (i % w, self.height - 1 - i / w, d.pass)
        })
    }

    /// Per pixel (top row first, like [`Film::mean`]), the estimated variance of the mean
    /// luminance: the samples' variance from the second moment, over the sample count.
    /// Assumes independent passes; with a low-discrepancy sampler it overstates the error.
    /// 0 where a pixel has fewer than two samples.
    pub fn luminance_variance_of_mean(&self) -> Vec<f64> {
        self.top_row_first(|s, n| {
            if n < 2 {
                return 0.0;
            }
            let n = n as f64;
            let [r, g, b] = s.rgb.map(|c| c as f64 * QUANTUM / n);
            let mean = 0.2126 * r + 0.7152 * g + 0.0722 * b;
            let m2 = s.y2 as f64 * QUANTUM / n;
            (m2 - mean * mean).max(0.0) / (n - 1.0)
        })
    }

    /// The mean of all passes as an [`Image`] (top row first). Black if no pass was added.
    pub fn mean(&self) -> Image {
        let data = self.top_row_first(|s, n| {
            let scale = if n == 0 { 0.0 } else { QUANTUM / n as f64 };
            s.rgb.map(|c| (c as f64 * scale) as f32)
        });
        Image {
            width: self.width,
            height: self.height,
            data,
        }
    }

    /// `f(sums, samples)` of every pixel, top row first (the order of [`Image`]), where
    /// `samples` is the passes held less the pixel's dropped samples.
    fn top_row_first<T>(&self, f: impl Fn(&PixelSums, u64) -> T) -> Vec<T> {
        let passes = self.passes.count();
        let mut out = Vec::with_capacity(self.pixels.len());
        if self.width > 0 {
            for (y, row) in self.pixels.chunks_exact(self.width).enumerate().rev() {
                out.extend(row.iter().enumerate().map(|(x, s)| {
                    let i = (y * self.width + x) as u32;
                    f(
                        s,
                        passes - self.dropped.get(&i).map_or(0, |&d| u64::from(d)),
                    )
                }));
            }
        }
        out
    }
}
