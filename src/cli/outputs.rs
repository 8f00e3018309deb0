//! What renders and merges write from a film: the image with its layers, and the error
//! estimate the summary line prints and `--target-error` stops on.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Result, bail};

use crate::film::{self, ErrorEstimate, Film, Image, LayerSet};

/// What `--denoise` and `denoise-compare` say in a build without the denoiser.
pub(super) const DENOISE_HELP: &str = "this pathlight is built without Open Image Denoise: run eval \"$(scripts/oidn-env)\", then cargo build --release --features denoise";

/// The film's image denoised by Open Image Denoise with the film's albedo and normal
/// layers as guides (the film must record the surface layers).
#[cfg(feature = "denoise")]
pub(super) fn denoised(film: &Film) -> Result<Image> {
    use crate::film::Layer;
    let albedo = film.layer_image(Layer::Albedo);
    let normal = film.layer_image(Layer::Normal);
    Ok(crate::denoise::denoise(
        &film.mean(),
        albedo.as_ref(),
        normal.as_ref(),
    )?)
}

/// Without the `denoise` feature: the error that says how to get it.
#[cfg(not(feature = "denoise"))]
pub(super) fn denoised(_film: &Film) -> Result<Image> {
    bail!(DENOISE_HELP)
}

/// Writes the film's denoised image beside every output as `NAME.denoised.EXT`; returns
/// the files written.
pub(super) fn write_denoised(
    film: &Film,
    outputs: &[PathBuf],
    meta: &BTreeMap<String, String>,
) -> Result<Vec<PathBuf>> {
    if outputs.is_empty() {
        return Ok(Vec::new());
    }
    if !film.has_surface_layers() {
        bail!("denoising needs the albedo and normal layers, which this film does not hold");
    }
    let img = denoised(film)?;
    let mut meta = meta.clone();
    meta.insert(
        "pathlight:denoiser".into(),
        "Open Image Denoise RT, hdr, albedo + normal".into(),
    );
    let mut written = Vec::new();
    for o in outputs {
        let path = film::tagged_path(o, "denoised");
        film::write_image_with(&img, &path, &meta)?;
        written.push(path);
    }
    Ok(written)
}

/// Writes the film's image and the `layers` it can give to every output; returns every
/// file written (each output, then its layer files).
pub(super) fn write_outputs(
    film: &Film,
    layers: LayerSet,
    outputs: &[PathBuf],
    meta: &BTreeMap<String, String>,
) -> Result<Vec<PathBuf>> {
    if outputs.is_empty() {
        return Ok(Vec::new());
    }
    let img = film.mean();
    let layer_images = film.layer_images(layers);
    let mut written = Vec::new();
    for o in outputs {
        written.extend(film::write_layered(&img, &layer_images, o, meta)?);
    }
    Ok(written)
}

/// True when `--target-error` looks at the film's error estimate: once every error group
/// holds as many passes as the others (so the estimate has its 3 degrees of freedom) and
/// at least two passes each. A film of one error group has no estimate: never. (An image
/// with no pixel above the floor, all black, has no estimate either, and no error to wait
/// for: the target is reached.)
pub(super) fn error_looked_at(film: &Film) -> bool {
    let n = film.passes() as usize;
    let k = film.error_groups().count();
    film.estimates_error() && n >= 2 * k && n.is_multiple_of(k)
}

/// The summary line's words for the error estimate `e` of `film`.
pub(super) fn error_summary(film: &Film, e: Option<ErrorEstimate>) -> String {
    match e {
        Some(e) => format!(
            "relative error {:.3} % ({} pixels)",
            100.0 * e.relative,
            e.pixels
        ),
        None if !film.estimates_error() => "error not estimated (--error-estimate)".into(),
        None => "relative error unknown (fewer than 2 passes, or a black image)".into(),
    }
}
