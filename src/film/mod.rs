//! The film: progressive accumulation of radiance passes, image files, and image comparison.
//!
//! The renderer runs progressive passes; each pass adds one radiance sample per pixel to a
//! [`Film`], and the picture is the mean of all passes ([`Film::mean`] → [`Image`]). The
//! film's sums are exact fixed-point integers, so the image does not depend on how passes
//! were grouped (threads, shards, merges, resumes); a film is saved and read back as a
//! render state file ([`write_state`], [`StateReader`]).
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

mod accum;
mod adaptive;
mod diff;
mod estimate;
mod io;
mod layers;
mod passes;
mod state;
mod state_read;
mod sums;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

pub use accum::{ACTIVE, DroppedAt, Film};
pub use adaptive::{
    ADAPTIVE_EVERY, ADAPTIVE_EVERY_KEY, ADAPTIVE_FLOOR, ADAPTIVE_KEY, ADAPTIVE_MIN_KEY,
    ADAPTIVE_POOL_RADIUS, ADAPTIVE_RULE, ADAPTIVE_RULE_KEY, AdaptiveRule,
};
pub use diff::{DEFAULT_DIFF_THRESHOLD, DiffStats, block_means, diff, diff_with_threshold, rmse};
pub use estimate::{ErrorEstimate, RELATIVE_ERROR_FLOOR};
pub use io::{
    check_output_path, check_writable, linear_to_srgb, read_image, srgb_to_linear,
    write_file_atomically, write_image, write_image_with,
};
pub use layers::{Layer, LayerImage, LayerSet, tagged_path, write_layered};
pub use passes::PassSet;
pub use state::{
    ERROR_GROUPS_KEY, LEGACY_STATE_FORMAT_VERSION, STATE_FORMAT_VERSION, STATE_MAGIC, StateError,
    StateHeader, check_state_path, write_state,
};
pub use state_read::StateReader;
pub use sums::{
    ErrorGroups, FRACTION_BITS, MAX_ERROR_GROUPS, MAX_SAMPLE, QUANTUM, SurfaceSample, SurfaceSums,
    rgb_of,
};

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
