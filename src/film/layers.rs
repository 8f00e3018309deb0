//! Output layers beside the image (`--aov`): albedo, normal and depth at the first visible
//! surface, and the variance of each pixel's mean; their images from a film and their files.
//!
//! An EXR output holds them all as channels of one file (`R G B`, `albedo.R/G/B`,
//! `normal.X/Y/Z`, `depth.Z`, `variance.R/G/B`: the names Blender, OpenImageIO and tev
//! group into layers). A PNG or HDR output `NAME.EXT` gets one more file per layer,
//! `NAME.LAYER.EXT`; those formats hold no negative values, so normals are written as
//! `(n + 1) / 2`, and a miss's infinite depth as 0 (PNG depth is divided by the largest
//! depth in the image, so it spans `[0, 1]`). A PNG layer goes through the sRGB transfer
//! function like every PNG the renderer writes: decode it as sRGB to get the values back
//! (to 8 bits); EXR keeps them exact.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use super::{Film, FilmError, Format, Image, QUANTUM};

/// One output layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Layer {
    /// Albedo of the first visible surface (`Kd + Ks`; a light's radiance clamped to 1).
    Albedo,
    /// World-space shading normal of the first visible surface.
    Normal,
    /// Distance from the camera to the first visible surface (+inf: nothing hit).
    Depth,
    /// Per channel, the estimated variance of the pixel's mean.
    Variance,
    /// The passes each pixel holds (adaptive sampling's sample-count map).
    Samples,
}

impl Layer {
    /// Every layer, in the order files and lists use.
    pub const ALL: [Layer; 5] = [
        Layer::Albedo,
        Layer::Normal,
        Layer::Depth,
        Layer::Variance,
        Layer::Samples,
    ];

    /// The name used on the command line, in channel names and in file names.
    pub fn name(self) -> &'static str {
        match self {
            Layer::Albedo => "albedo",
            Layer::Normal => "normal",
            Layer::Depth => "depth",
            Layer::Variance => "variance",
            Layer::Samples => "samples",
        }
    }

    /// The layer's channel suffixes (`albedo.R`, …).
    pub fn channels(self) -> &'static [&'static str] {
        match self {
            Layer::Albedo | Layer::Variance => &["R", "G", "B"],
            Layer::Normal => &["X", "Y", "Z"],
            Layer::Depth => &["Z"],
            Layer::Samples => &["N"],
        }
    }

    /// True for the layers a film records per sample (the others come from its sums).
    pub fn is_surface(self) -> bool {
        matches!(self, Layer::Albedo | Layer::Normal | Layer::Depth)
    }
}

/// A set of layers, as `--aov albedo,normal,depth,variance` names it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct LayerSet(u8);

impl LayerSet {
    /// No layers.
    pub const NONE: LayerSet = LayerSet(0);

    /// True if `layer` is in the set.
    pub fn contains(self, layer: Layer) -> bool {
        self.0 & (1 << layer as u8) != 0
    }

    /// The set with `layer` added.
    pub fn with(self, layer: Layer) -> LayerSet {
        LayerSet(self.0 | (1 << layer as u8))
    }

    /// The layers in the set, in [`Layer::ALL`]'s order.
    pub fn iter(self) -> impl Iterator<Item = Layer> {
        Layer::ALL.into_iter().filter(move |&l| self.contains(l))
    }

    /// True if the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// True if a film must record the surface layers for this set.
    pub fn needs_surface(self) -> bool {
        self.iter().any(Layer::is_surface)
    }
}

impl fmt::Display for LayerSet {
    /// `albedo,normal`, or `none`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("none");
        }
        let names: Vec<&str> = self.iter().map(Layer::name).collect();
        f.write_str(&names.join(","))
    }
}

impl FromStr for LayerSet {
    type Err = String;
    /// A comma-separated list of layer names (`none` or empty: no layers).
    fn from_str(s: &str) -> Result<LayerSet, String> {
        let mut set = LayerSet::NONE;
        if s.trim() == "none" {
            return Ok(set);
        }
        for name in s.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            let layer = Layer::ALL
                .into_iter()
                .find(|l| l.name() == name)
                .ok_or_else(|| {
                    format!(
                        "unknown layer '{name}' (expected albedo, normal, depth, variance or samples)"
                    )
                })?;
            set = set.with(layer);
        }
        Ok(set)
    }
}

/// One layer's image: three channels per pixel, top row first (depth repeats its value).
#[derive(Clone, Debug, PartialEq)]
pub struct LayerImage {
    /// Which layer.
    pub layer: Layer,
    /// Its values.
    pub image: Image,
}

impl Film {
    /// The image of `layer`, or `None` for a layer the film cannot give: a surface layer
    /// it does not record, or the variance of a film of one error group.
    pub fn layer_image(&self, layer: Layer) -> Option<Image> {
        if layer == Layer::Variance {
            return self.estimates_error().then(|| self.variance_image());
        }
        if layer == Layer::Samples {
            return Some(self.samples_image());
        }
        let surface = self.surface.as_ref()?;
        let data = self.top_row_first(|i, n| {
            let s = &surface[i];
            let n: u64 = n.iter().sum();
            let per = |c: i128, n: u64| {
                if n == 0 {
                    0.0
                } else {
                    (c as f64 * QUANTUM / n as f64) as f32
                }
            };
            match layer {
                Layer::Albedo => s.albedo.map(|c| per(c, n)),
                Layer::Normal => s.normal.map(|c| per(c, n)),
                _ if s.hits == 0 => [f32::INFINITY; 3],
                _ => [per(s.depth, s.hits); 3],
            }
        });
        Some(self.image(data))
    }

    /// The images of every layer of `set` this film can give.
    pub fn layer_images(&self, set: LayerSet) -> Vec<LayerImage> {
        set.iter()
            .filter_map(|layer| {
                self.layer_image(layer)
                    .map(|image| LayerImage { layer, image })
            })
            .collect()
    }
}

/// `NAME.TAG.EXT` for an output `NAME.EXT`: where a layer (`TAG` its name) or the
/// denoised image (`denoised`) goes beside it.
pub fn tagged_path(path: &Path, tag: &str) -> PathBuf {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let ext = path.extension().unwrap_or_default().to_string_lossy();
    path.with_file_name(format!("{stem}.{tag}.{ext}"))
}

/// Writes `img` and its `layers` to `path` (see the module doc for where each layer goes),
/// every file atomically; returns the files written, `path` first.
pub fn write_layered(
    img: &Image,
    layers: &[LayerImage],
    path: &Path,
    meta: &BTreeMap<String, String>,
) -> Result<Vec<PathBuf>, FilmError> {
    let format = Format::from_path(path)?;
    let mut written = vec![path.to_path_buf()];
    if format == Format::Exr {
        super::io::write_exr_file(img, layers, path, meta)?;
    } else {
        super::write_image_with(img, path, meta)?;
        for l in layers
            .iter()
            .filter(|l| l.layer != Layer::Samples || format != Format::Png)
        {
            let file = tagged_path(path, l.layer.name());
            super::write_image_with(&for_display(l, format), &file, meta)?;
            written.push(file);
        }
    }
    // The sample counts also as a heat map to look at, beside any output.
    if let Some(l) = layers.iter().find(|l| l.layer == Layer::Samples) {
        let file = tagged_path(&path.with_extension("png"), "samples");
        super::write_image_with(&heat_map(&l.image), &file, meta)?;
        written.push(file);
    }
    Ok(written)
}

/// A layer's image as a PNG or HDR file holds it.
fn for_display(l: &LayerImage, format: Format) -> Image {
    let mut img = l.image.clone();
    match l.layer {
        Layer::Normal => {
            for p in &mut img.data {
                *p = p.map(|c| (c + 1.0) / 2.0);
            }
        }
        Layer::Depth => {
            let far = img
                .data
                .iter()
                .map(|p| p[0])
                .filter(|d| d.is_finite())
                .fold(0.0f32, f32::max);
            let scale = if format == Format::Png && far > 0.0 {
                1.0 / far
            } else {
                1.0
            };
            for p in &mut img.data {
                *p = p.map(|d| if d.is_finite() { d * scale } else { 0.0 });
            }
        }
        Layer::Albedo | Layer::Variance | Layer::Samples => {}
    }
    img
}

/// The samples layer as a heat map for a PNG: the count over the image's largest, through
/// black, purple, red, yellow and white (sRGB stops, linearised for the PNG writer).
fn heat_map(counts: &Image) -> Image {
    const STOPS: [[f32; 3]; 5] = [
        [0.0, 0.0, 0.0],
        [0.34, 0.06, 0.43],
        [0.86, 0.22, 0.23],
        [0.99, 0.75, 0.15],
        [1.0, 1.0, 1.0],
    ];
    let most = counts.data.iter().map(|p| p[0]).fold(0.0f32, f32::max);
    let mut img = counts.clone();
    for p in &mut img.data {
        let t = if most > 0.0 { p[0] / most } else { 0.0 } * (STOPS.len() - 1) as f32;
        let i = (t.floor() as usize).min(STOPS.len() - 2);
        let f = t - i as f32;
        *p = std::array::from_fn(|c| {
            super::srgb_to_linear(STOPS[i][c] + f * (STOPS[i + 1][c] - STOPS[i][c]))
        });
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layer_lists_parse_and_print() {
        let s: LayerSet = "depth, albedo".parse().unwrap();
        assert!(s.contains(Layer::Albedo) && s.contains(Layer::Depth));
        assert!(!s.contains(Layer::Normal) && !s.contains(Layer::Variance));
        assert_eq!(s.to_string(), "albedo,depth");
        assert!(s.needs_surface());
        let v: LayerSet = "variance".parse().unwrap();
        assert!(!v.needs_surface());
        assert_eq!("none".parse::<LayerSet>().unwrap(), LayerSet::NONE);
        assert_eq!(LayerSet::NONE.to_string(), "none");
        let e = "albedo,speed".parse::<LayerSet>().unwrap_err();
        assert!(e.contains("unknown layer 'speed'"), "{e}");
    }

    #[test]
    fn png_layers_go_beside_the_image() {
        assert_eq!(
            tagged_path(Path::new("out/room.png"), Layer::Normal.name()),
            Path::new("out/room.normal.png")
        );
    }
}
