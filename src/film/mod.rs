//! The film: progressive accumulation of radiance passes, image files, and image comparison.
//!
//! The renderer runs progressive passes; each pass adds one radiance sample per pixel to a
//! [`Film`], and the picture is the mean of all passes ([`Film::mean`] → [`Image`]).
//!
//! Row conventions (the one place in the crate where they meet):
//! - [`Film`] rows are numbered like the camera's raster: row `y = 0` is the **bottom** row of
//!   the picture.
//! - [`Image`] data is stored **top row first**, the order every image file uses, so
//!   `Image::data[0]` is the top-left pixel and the film's row `y = 0` is the image's last row.
//!
//! Files ([`write_image`], [`read_image`]) are chosen by extension: `.exr` (linear f32 RGB),
//! `.png` (8-bit, exact sRGB transfer function, clamped to `[0, 1]`) and `.hdr` (Radiance
//! RGBE). Writes go to a temporary file in the target's directory which is then renamed over
//! the target, so an interrupted write never leaves a truncated image behind.
#![forbid(unsafe_code)]

mod diff;
mod io;
#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::math::Vec3;

pub use diff::{DEFAULT_DIFF_THRESHOLD, DiffStats, block_means, diff, diff_with_threshold, rmse};
pub use io::{check_output_path, linear_to_srgb, read_image, srgb_to_linear, write_image};

/// Errors from writing, reading or comparing images. File errors name the file.
#[derive(Debug, thiserror::Error)]
pub enum FilmError {
    /// The file extension is not one of `.exr`, `.png`, `.hdr`.
    #[error("{}: unsupported image format (expected a .exr, .png or .hdr file name)", path.display())]
    UnknownFormat {
        /// The offending path.
        path: PathBuf,
    },
    /// The output path names an existing directory.
    #[error("{}: is a directory, not an image file name", path.display())]
    IsDirectory {
        /// The offending path.
        path: PathBuf,
    },
    /// The directory that should hold the output file does not exist.
    #[error("{}: directory {} does not exist", path.display(), dir.display())]
    MissingDirectory {
        /// The output path.
        path: PathBuf,
        /// Its parent directory.
        dir: PathBuf,
    },
    /// A temporary file could not be created next to the output file.
    #[error("{}: cannot create a file in {}: {source}", path.display(), dir.display())]
    NotWritable {
        /// The output path.
        path: PathBuf,
        /// Its parent directory.
        dir: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An I/O error while reading, writing or renaming the file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The OpenEXR encoder or decoder failed.
    #[error("{}: OpenEXR: {source}", path.display())]
    Exr {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: exr::error::Error,
    },
    /// The PNG or Radiance HDR encoder or decoder failed.
    #[error("{}: {source}", path.display())]
    Codec {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: image::ImageError,
    },
    /// The image is empty or its data length does not match its size.
    #[error("{}: invalid image: {reason}", path.display())]
    InvalidImage {
        /// The file being written or read.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Two images of different sizes were compared.
    #[error("image sizes differ: {}x{} vs {}x{}", a.0, a.1, b.0, b.1)]
    SizeMismatch {
        /// Width and height of the first image.
        a: (usize, usize),
        /// Width and height of the second image.
        b: (usize, usize),
    },
}

/// An image file format, chosen by file extension (case-insensitive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// OpenEXR, linear f32 RGB, lossless.
    Exr,
    /// PNG, 8-bit sRGB (exact sRGB transfer function), clamped to `[0, 1]`.
    Png,
    /// Radiance RGBE (`.hdr`), linear, ~1% precision relative to the brightest channel.
    Hdr,
}

impl Format {
    /// The format named by `path`'s extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Format, FilmError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("exr") => Ok(Format::Exr),
            Some("png") => Ok(Format::Png),
            Some("hdr") => Ok(Format::Hdr),
            _ => Err(FilmError::UnknownFormat {
                path: path.to_path_buf(),
            }),
        }
    }
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Format::Exr => "OpenEXR",
            Format::Png => "PNG",
            Format::Hdr => "Radiance HDR",
        })
    }
}

/// A linear RGB image, stored **top row first** (the order of image files).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` linear RGB pixels, row-major, top row first.
    pub data: Vec<[f32; 3]>,
}

impl Image {
    /// A black image.
    pub fn new(width: usize, height: usize) -> Image {
        Image {
            width,
            height,
            data: vec![[0.0; 3]; width * height],
        }
    }

    /// An image whose pixel at column `x`, row `row` (0 = top) is `f(x, row)`.
    pub fn from_fn(
        width: usize,
        height: usize,
        mut f: impl FnMut(usize, usize) -> [f32; 3],
    ) -> Image {
        let mut data = Vec::with_capacity(width * height);
        for row in 0..height {
            for x in 0..width {
                data.push(f(x, row));
            }
        }
        Image {
            width,
            height,
            data,
        }
    }

    /// The pixel at column `x`, row `row` (0 = top). Panics if out of range.
    pub fn get(&self, x: usize, row: usize) -> [f32; 3] {
        assert!(x < self.width && row < self.height, "pixel out of range");
        self.data[row * self.width + x]
    }

    /// Checks that the image is non-empty and that `data` matches its size.
    fn validate(&self, path: &Path) -> Result<(), FilmError> {
        let reason = if self.width == 0 || self.height == 0 {
            format!("empty image ({}x{})", self.width, self.height)
        } else if self.data.len() != self.width * self.height {
            format!(
                "{} pixels of data for a {}x{} image",
                self.data.len(),
                self.width,
                self.height
            )
        } else {
            return Ok(());
        };
        Err(FilmError::InvalidImage {
            path: path.to_path_buf(),
            reason,
        })
    }
}

/// The progressive accumulation buffer: per-pixel RGB sums of all passes so far.
///
/// Sums are kept in **f64**. An f32 sum has a 24-bit mantissa; after 4096 passes the sum is
/// ~2^12 times larger than one sample, so each new sample keeps only ~12 of its bits when
/// added. For well-behaved noise these rounding errors mostly cancel (about 1e-6 relative at
/// 4096–16384 passes of uniform samples), but they become systematic once a pixel's sum is
/// dominated by a few bright samples (fireflies): later dim samples are rounded coarsely or
/// dropped altogether, biasing the mean (see the accumulation test). f64's 53-bit mantissa
/// keeps the mean exact to far below f32 output precision for any realistic pass count, at
/// 24 bytes per pixel (50 MB at 1920×1080, 200 MB at 3840×2160).
///
/// Rows are numbered with `y = 0` at the **bottom** of the picture; [`Film::mean`] flips them
/// into an [`Image`] (top row first).
#[derive(Clone, Debug)]
pub struct Film {
    width: usize,
    height: usize,
    /// `width * height` RGB sums, row-major, `y = 0` (bottom row) first.
    sums: Vec<[f64; 3]>,
    passes: u32,
    /// Pixels that have had non-finite samples dropped, with how many (sparse: in a sound
    /// render this stays empty).
    dropped: BTreeMap<usize, u32>,
}

impl Film {
    /// An empty film (all sums zero, no passes).
    pub fn new(width: usize, height: usize) -> Film {
        Film {
            width,
            height,
            sums: vec![[0.0; 3]; width * height],
            passes: 0,
            dropped: BTreeMap::new(),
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

    /// Number of complete passes accumulated.
    pub fn passes(&self) -> u32 {
        self.passes
    }

    /// Adds one complete pass: `width * height` samples, row-major, `y = 0` (bottom) first.
    ///
    /// A non-finite sample (NaN or ±∞) is dropped: it is not added, and that pixel's mean
    /// is taken over its remaining samples. Returns how many samples were dropped.
    ///
    /// # Panics
    /// If `pass.len() != width * height` (a renderer bug, not a user error).
    pub fn add_pass(&mut self, pass: &[Vec3]) -> u64 {
        assert_eq!(
            pass.len(),
            self.sums.len(),
            "pass size does not match the film"
        );
        self.sums
            .par_iter_mut()
            .zip(pass.par_iter())
            .for_each(|(sum, &v)| {
                if v.is_finite() {
                    add_sample(sum, v)
                }
            });
        let mut dropped = 0;
        for (i, v) in pass.iter().enumerate() {
            if !v.is_finite() {
                *self.dropped.entry(i).or_insert(0) += 1;
                dropped += 1;
            }
        }
        self.passes += 1;
        dropped
    }

    /// Samples dropped so far (non-finite), over all pixels.
    pub fn dropped(&self) -> u64 {
        self.dropped.values().map(|&n| u64::from(n)).sum()
    }

    /// Runs one pass in parallel over rows (rayon, no locks) and adds it.
    ///
    /// `fill(y, row)` must write the radiance sample of every pixel `(x, y)` into `row[x]`
    /// (`row.len() == width`, zero-initialised; `y = 0` is the bottom row). Each worker thread
    /// reuses one scratch row.
    pub fn accumulate_pass<F>(&mut self, fill: F)
    where
        F: Fn(usize, &mut [Vec3]) + Sync,
    {
        let width = self.width;
        if width > 0 {
            self.sums
                .par_chunks_exact_mut(width)
                .enumerate()
                .for_each_init(
                    || vec![Vec3::ZERO; width],
                    |scratch, (y, sums)| {
                        scratch.fill(Vec3::ZERO);
                        fill(y, scratch);
                        for (sum, &v) in sums.iter_mut().zip(scratch.iter()) {
                            add_sample(sum, v);
                        }
                    },
                );
        }
        self.passes += 1;
    }

    /// Low-level access: the film's sum rows, `(y, row)` with `y = 0` the bottom row, as a
    /// rayon parallel iterator over disjoint rows. Add each pixel's sample to its sum exactly
    /// once, then call [`Film::commit_pass`].
    pub fn rows_mut(&mut self) -> impl IndexedParallelIterator<Item = (usize, &mut [[f64; 3]])> {
        // `max(1)` keeps a zero-width film from panicking; it then simply has no rows.
        self.sums
            .par_chunks_exact_mut(self.width.max(1))
            .enumerate()
    }

    /// Records that one more pass has been added through [`Film::rows_mut`].
    pub fn commit_pass(&mut self) {
        self.passes += 1;
    }

    /// The mean of all passes as an [`Image`] (top row first). Black if no pass was added.
    pub fn mean(&self) -> Image {
        let scale = if self.passes == 0 {
            0.0
        } else {
            1.0 / f64::from(self.passes)
        };
        let mut data = Vec::with_capacity(self.sums.len());
        if self.width > 0 {
            for (y, row) in self.sums.chunks_exact(self.width).enumerate().rev() {
                data.extend(row.iter().enumerate().map(|(x, s)| {
                    let scale = match self.dropped.get(&(y * self.width + x)) {
                        None => scale,
                        Some(&d) if d < self.passes => 1.0 / f64::from(self.passes - d),
                        Some(_) => 0.0,
                    };
                    s.map(|c| (c * scale) as f32)
                }));
            }
        }
        Image {
            width: self.width,
            height: self.height,
            data,
        }
    }
}

/// Adds one (finite) sample to an f64 RGB sum.
#[inline]
fn add_sample(sum: &mut [f64; 3], v: Vec3) {
    debug_assert!(v.is_finite(), "non-finite radiance sample {v:?}");
    sum[0] += f64::from(v.x);
    sum[1] += f64::from(v.y);
    sum[2] += f64::from(v.z);
}
