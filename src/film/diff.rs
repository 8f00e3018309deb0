//! Image comparison: summary statistics for `pathlight diff`, RMSE, and block means.

use std::fmt;

use super::{FilmError, Image};

/// Default absolute per-channel difference above which a pixel counts as differing in
/// [`diff`]: 1e-3 in linear radiance, about a quarter of an 8-bit sRGB step at mid-grey and
/// far above the rounding noise between two runs that should agree.
pub const DEFAULT_DIFF_THRESHOLD: f64 = 1e-3;

/// Summary of the difference between two images `A` and `B` of the same size.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffStats {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Per-channel mean of `A`.
    pub mean_a: [f64; 3],
    /// Per-channel mean of `B`.
    pub mean_b: [f64; 3],
    /// Per channel `|mean_a − mean_b| / mean_b` (0 if both means are 0, infinite if only
    /// `mean_b` is).
    pub rel_mean_diff: [f64; 3],
    /// Root-mean-square difference over all pixels and channels.
    pub rmse: f64,
    /// Largest absolute difference of any channel of any pixel.
    pub max_abs: f64,
    /// Number of pixels where any channel differs by more than `threshold` (or is NaN in
    /// one image only).
    pub differing_pixels: usize,
    /// The absolute threshold used for `differing_pixels`.
    pub threshold: f64,
}

/// Compares `a` with `b` (the reference), counting pixels that differ by more than
/// [`DEFAULT_DIFF_THRESHOLD`].
pub fn diff(a: &Image, b: &Image) -> Result<DiffStats, FilmError> {
    diff_with_threshold(a, b, DEFAULT_DIFF_THRESHOLD)
}

/// Compares `a` with `b` (the reference) with an explicit absolute per-channel threshold.
pub fn diff_with_threshold(a: &Image, b: &Image, threshold: f64) -> Result<DiffStats, FilmError> {
    check_same_size(a, b)?;
    let mut sum_a = [0.0f64; 3];
    let mut sum_b = [0.0f64; 3];
    let mut sq = 0.0f64;
    let mut max_abs = 0.0f64;
    let mut differing_pixels = 0;
    for (pa, pb) in a.data.iter().zip(&b.data) {
        let mut differs = false;
        for c in 0..3 {
            let (va, vb) = (f64::from(pa[c]), f64::from(pb[c]));
            sum_a[c] += va;
            sum_b[c] += vb;
            let d = (va - vb).abs();
            sq += d * d;
            max_abs = max_abs.max(d);
            // Written so that a NaN difference (NaN in one image) counts as differing; the
            // same NaN in both images is treated as equal.
            let same = d <= threshold || (va.is_nan() && vb.is_nan());
            differs |= !same;
        }
        differing_pixels += usize::from(differs);
    }
    let n = a.data.len().max(1) as f64;
    let mean_a = sum_a.map(|s| s / n);
    let mean_b = sum_b.map(|s| s / n);
    let rel_mean_diff = std::array::from_fn(|c| {
        let d = (mean_a[c] - mean_b[c]).abs();
        if d == 0.0 { 0.0 } else { d / mean_b[c].abs() }
    });
    Ok(DiffStats {
        width: a.width,
        height: a.height,
        mean_a,
        mean_b,
        rel_mean_diff,
        rmse: (sq / (3.0 * n)).sqrt(),
        max_abs,
        differing_pixels,
        threshold,
    })
}

/// Root-mean-square difference over all pixels and channels.
///
/// # Panics
/// If the images differ in size (use [`diff`] for a checked comparison of user-supplied files).
pub fn rmse(a: &Image, b: &Image) -> f64 {
    assert!(
        a.width == b.width && a.height == b.height && a.data.len() == b.data.len(),
        "rmse of images of different sizes"
    );
    let sq: f64 = a
        .data
        .iter()
        .zip(&b.data)
        .flat_map(|(pa, pb)| (0..3).map(move |c| f64::from(pa[c]) - f64::from(pb[c])))
        .map(|d| d * d)
        .sum();
    (sq / (3.0 * a.data.len().max(1) as f64)).sqrt()
}

/// Means of `block × block` pixel blocks, row-major in image order (top-left block first),
/// `ceil(width / block) × ceil(height / block)` of them. Blocks on the right and bottom edges
/// that extend past the image average only the pixels they contain.
///
/// # Panics
/// If `block == 0`.
pub fn block_means(img: &Image, block: usize) -> Vec<[f64; 3]> {
    assert!(block > 0, "block size must be positive");
    let bx = img.width.div_ceil(block);
    let by = img.height.div_ceil(block);
    let mut sums = vec![([0.0f64; 3], 0usize); bx * by];
    for row in 0..img.height {
        let brow = (row / block) * bx;
        for x in 0..img.width {
            let p = img.data[row * img.width + x];
            let (s, count) = &mut sums[brow + x / block];
            for c in 0..3 {
                s[c] += f64::from(p[c]);
            }
            *count += 1;
        }
    }
    sums.into_iter()
        .map(|(s, count)| s.map(|v| v / count.max(1) as f64))
        .collect()
}

fn check_same_size(a: &Image, b: &Image) -> Result<(), FilmError> {
    if a.width == b.width && a.height == b.height && a.data.len() == b.data.len() {
        Ok(())
    } else {
        Err(FilmError::SizeMismatch {
            a: (a.width, a.height),
            b: (b.width, b.height),
        })
    }
}

impl fmt::Display for DiffStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let pixels = self.width * self.height;
        writeln!(
            f,
            "size              {} x {} ({pixels} pixels)",
            self.width, self.height
        )?;
        writeln!(f, "                  {:>12} {:>12} {:>12}", "R", "G", "B")?;
        let row = |f: &mut fmt::Formatter<'_>, name: &str, v: [f64; 3]| {
            writeln!(f, "{name:<18}{:>12.6} {:>12.6} {:>12.6}", v[0], v[1], v[2])
        };
        row(f, "mean A", self.mean_a)?;
        row(f, "mean B", self.mean_b)?;
        let pct = self.rel_mean_diff.map(|r| format!("{:.4}%", 100.0 * r));
        writeln!(
            f,
            "{:<18}{:>12} {:>12} {:>12}",
            "|A-B|/B of mean", pct[0], pct[1], pct[2]
        )?;
        writeln!(f, "RMSE              {:.6e}", self.rmse)?;
        writeln!(f, "max |A-B|         {:.6e}", self.max_abs)?;
        let share = 100.0 * self.differing_pixels as f64 / pixels.max(1) as f64;
        write!(
            f,
            "differing pixels  {} ({share:.3}%; any channel |A-B| > {:e})",
            self.differing_pixels, self.threshold
        )
    }
}
