//! Denoising with Intel Open Image Denoise (cargo feature `denoise`).
//!
//! [`denoise`] runs Open Image Denoise's `RT` filter (its general filter for
//! Monte Carlo ray-traced images) on the CPU over a rendered [`Image`], optionally
//! guided by an albedo and a normal image of the same size. The denoised image is
//! an estimate with a bias the filter does not bound; it is meant to be written
//! beside the noisy render, which stays the unbiased result.
//!
//! Filter settings, and why:
//! - `hdr = true`, `srgb = false`: the film holds linear radiance with values
//!   above 1, which is what the filter's HDR mode is trained on. The filter picks
//!   its own exposure (`inputScale` is left automatic).
//! - `cleanAux` is left at its default, off. Open Image Denoise says to set it only
//!   when the guides are noise-free; pathlight's guides are averaged over the same
//!   passes as the color image, so at low pass counts their antialiased edges still
//!   carry sampling noise. (The `oidn` crate's setter for it also writes a parameter
//!   name, `clean_aux`, that Open Image Denoise 2.5.1 does not recognise — its name is
//!   `cleanAux` — so turning it on would take the raw C API.)
//! - `quality` is the library's default (high, for final frames).
//!
//! The library is linked from `$OIDN_DIR/lib` at build time and found through
//! `LD_LIBRARY_PATH` at run time; `scripts/oidn-env` provides both.
#![forbid(unsafe_code)]

use crate::film::Image;

/// Why an image could not be denoised.
#[derive(Debug, thiserror::Error)]
pub enum DenoiseError {
    /// The color image has no pixels.
    #[error("cannot denoise an empty {width}x{height} image")]
    Empty {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
    },
    /// An image's pixel data does not hold `width * height` pixels.
    #[error("the {layer} image claims {width}x{height} pixels but holds {pixels}")]
    Malformed {
        /// `"color"`, `"albedo"` or `"normal"`.
        layer: &'static str,
        /// Its width.
        width: usize,
        /// Its height.
        height: usize,
        /// The number of pixels its data holds.
        pixels: usize,
    },
    /// A guide image does not have the color image's size.
    #[error("the {layer} guide is {width}x{height} but the image is {image_width}x{image_height}")]
    SizeMismatch {
        /// `"albedo"` or `"normal"`.
        layer: &'static str,
        /// The guide's width.
        width: usize,
        /// The guide's height.
        height: usize,
        /// The color image's width.
        image_width: usize,
        /// The color image's height.
        image_height: usize,
    },
    /// A normal guide was given without an albedo guide.
    #[error(
        "a normal guide needs an albedo guide too (Open Image Denoise uses normals only together with albedo)"
    )]
    NormalWithoutAlbedo,
    /// Open Image Denoise failed (no CPU device, out of memory, ...); its message.
    #[error("Open Image Denoise: {0}")]
    Oidn(#[from] oidn::Error),
}

/// Denoises linear HDR radiance with Open Image Denoise's `RT` filter.
///
/// `albedo` and `normal` are the optional guide images, both of `color`'s size:
/// the albedo of the first visible surface (values in `[0, 1]`) and its shading
/// normal (world space, components in `[-1, 1]`, any length). Open Image Denoise
/// uses a normal only together with an albedo, so `normal` without `albedo` is an
/// error rather than silently ignored. Guides sharpen edges and texture detail
/// that the noise would otherwise blur away.
///
/// The filter sanitizes its input (NaN, infinite and negative values are replaced),
/// so the output is finite. The call creates and releases its own CPU device, which
/// uses every core.
///
/// # Errors
/// [`DenoiseError`] for an empty or malformed image, a guide of another size, a
/// normal without an albedo, or a failure inside Open Image Denoise (with its
/// message; e.g. when its CPU device module is not found beside the library).
pub fn denoise(
    color: &Image,
    albedo: Option<&Image>,
    normal: Option<&Image>,
) -> Result<Image, DenoiseError> {
    check_pixels("color", color)?;
    let (width, height) = (color.width, color.height);
    if color.data.is_empty() {
        return Err(DenoiseError::Empty { width, height });
    }
    if normal.is_some() && albedo.is_none() {
        return Err(DenoiseError::NormalWithoutAlbedo);
    }
    for (layer, guide) in [("albedo", albedo), ("normal", normal)] {
        let Some(guide) = guide else { continue };
        check_pixels(layer, guide)?;
        if (guide.width, guide.height) != (width, height) {
            return Err(DenoiseError::SizeMismatch {
                layer,
                width: guide.width,
                height: guide.height,
                image_width: width,
                image_height: height,
            });
        }
    }

    let device = oidn::Device::cpu()?;
    let mut filter = oidn::RayTracing::try_new(&device)?;
    // Dimensions first: setting them drops guides of another size.
    filter.hdr(true).srgb(false).image_dimensions(width, height);
    match (albedo, normal) {
        (Some(albedo), Some(normal)) => {
            filter.albedo_normal(albedo.data.as_flattened(), normal.data.as_flattened());
        }
        (Some(albedo), None) => {
            filter.albedo(albedo.data.as_flattened());
        }
        (None, _) => {}
    }
    let mut output = vec![[0.0f32; 3]; color.data.len()];
    filter.filter(color.data.as_flattened(), output.as_flattened_mut())?;
    Ok(Image {
        width,
        height,
        data: output,
    })
}

/// `image.data` holds exactly `width * height` pixels.
fn check_pixels(layer: &'static str, image: &Image) -> Result<(), DenoiseError> {
    if image.width.checked_mul(image.height) == Some(image.data.len()) {
        Ok(())
    } else {
        Err(DenoiseError::Malformed {
            layer,
            width: image.width,
            height: image.height,
            pixels: image.data.len(),
        })
    }
}
