//! Image files: write-then-rename writers and readers for OpenEXR, PNG and Radiance HDR.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use image::{ImageFormat, Rgb};
use tempfile::NamedTempFile;

use super::{FilmError, Format, Image, LayerImage};

/// The exact sRGB opto-electronic transfer function (IEC 61966-2-1): linear → encoded.
/// Not clamped; callers clamp to `[0, 1]` before quantising.
pub fn linear_to_srgb(l: f32) -> f32 {
    if l <= 0.003_130_8 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// The exact inverse sRGB transfer function: encoded → linear.
pub fn srgb_to_linear(s: f32) -> f32 {
    if s <= 0.040_45 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

/// Checks, before rendering starts, that `path` can be written: its extension names a
/// supported format, it is not a directory, and its directory exists and accepts a new file
/// (a temporary file is created there and removed again).
pub fn check_output_path(path: &Path) -> Result<Format, FilmError> {
    let format = Format::from_path(path)?;
    check_writable(path)?;
    Ok(format)
}

/// Checks that a file can be written at `path` (any kind of file): it is not a directory,
/// and its directory exists and accepts a new file (a temporary file is created there and
/// removed again).
pub fn check_writable(path: &Path) -> Result<(), FilmError> {
    if path.is_dir() {
        return Err(FilmError::IsDirectory {
            path: path.to_path_buf(),
        });
    }
    let dir = existing_parent(path)?;
    drop(temp_file_in(path, &dir)?);
    Ok(())
}

/// Writes `bytes` to `path` the way images are written: a temporary file beside it,
/// flushed to disk, renamed over it.
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<(), FilmError> {
    write_encoded(path, |out| {
        out.write_all(bytes).map_err(|source| FilmError::Io {
            path: path.to_path_buf(),
            source,
        })
    })
}

/// Writes `img` to `path` in the format its extension names.
///
/// The image is encoded into a temporary file in the same directory, flushed to disk, and then
/// renamed over `path` (an atomic replace on POSIX file systems): readers, and a crash mid-write,
/// only ever see the old file or the complete new one. On error the temporary file is removed.
pub fn write_image(img: &Image, path: &Path) -> Result<(), FilmError> {
    write_image_with(img, path, &BTreeMap::new())
}

/// [`write_image`] with metadata: each `(key, value)` becomes a `key=value` line of the
/// EXR header's text attribute `pathlight`, a PNG `tEXt` chunk, or a Radiance HDR header
/// comment `# key=value`. Keys
/// and values should be ASCII (EXR's and PNG's text is Latin-1); others are left out.
pub fn write_image_with(
    img: &Image,
    path: &Path,
    meta: &BTreeMap<String, String>,
) -> Result<(), FilmError> {
    let meta = clean_meta(meta);
    let format = Format::from_path(path)?;
    img.validate(path)?;
    write_encoded(path, |out| match format {
        Format::Exr => write_exr(img, &[], &meta, out, path),
        Format::Png => write_png(img, &meta, out, path),
        Format::Hdr => write_hdr(img, &meta, out, path),
    })
}

/// [`write_image_with`] for an EXR file holding `layers` as more channels.
pub(super) fn write_exr_file(
    img: &Image,
    layers: &[LayerImage],
    path: &Path,
    meta: &BTreeMap<String, String>,
) -> Result<(), FilmError> {
    let meta = clean_meta(meta);
    img.validate(path)?;
    for l in layers {
        if (l.image.width, l.image.height) != (img.width, img.height) {
            return Err(FilmError::InvalidImage {
                path: path.to_path_buf(),
                reason: format!("layer {} is not the image's size", l.layer.name()),
            });
        }
        l.image.validate(path)?;
    }
    write_encoded(path, |out| write_exr(img, layers, &meta, out, path))
}

/// The metadata entries a text field can hold (ASCII, no line breaks, no `=` in keys).
fn clean_meta(meta: &BTreeMap<String, String>) -> Vec<(&str, &str)> {
    meta.iter()
        .filter(|(k, v)| k.is_ascii() && v.is_ascii() && !k.is_empty() && k.len() < 80)
        .filter(|(k, v)| !(k.contains(['\n', '=']) || v.contains('\n')))
        .map(|(k, v)| (k.as_str(), v.as_str()))
        .collect()
}

/// Runs `encode` into a temporary file beside `path`, flushes it to disk and renames it
/// over `path`; on error the temporary file is removed.
fn write_encoded(
    path: &Path,
    encode: impl FnOnce(&mut BufWriter<&mut File>) -> Result<(), FilmError>,
) -> Result<(), FilmError> {
    if path.is_dir() {
        return Err(FilmError::IsDirectory {
            path: path.to_path_buf(),
        });
    }
    let dir = existing_parent(path)?;
    let mut tmp = temp_file_in(path, &dir)?;
    let io_err = |source| FilmError::Io {
        path: path.to_path_buf(),
        source,
    };
    {
        let mut out = BufWriter::new(tmp.as_file_mut());
        encode(&mut out)?;
        out.flush().map_err(io_err)?;
    }
    tmp.as_file().sync_all().map_err(io_err)?;
    tmp.persist(path).map_err(|e| io_err(e.error))?;
    Ok(())
}

/// Reads an `.exr`, `.png` or `.hdr` file into a linear RGB [`Image`] (top row first).
///
/// PNG pixels are decoded from sRGB to linear (8- or 16-bit; gray is expanded to RGB; alpha
/// is ignored). EXR files must have `R`, `G`, `B` channels (any sample type); other channels
/// are ignored.
pub fn read_image(path: &Path) -> Result<Image, FilmError> {
    let format = Format::from_path(path)?;
    let img = match format {
        Format::Exr => read_exr(path)?,
        Format::Png | Format::Hdr => read_with_image_crate(path, format)?,
    };
    img.validate(path)?;
    Ok(img)
}

/// The directory that will hold `path` (`.` for a bare file name); it must exist.
pub(super) fn existing_parent(path: &Path) -> Result<PathBuf, FilmError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if dir.is_dir() {
        Ok(dir)
    } else {
        Err(FilmError::MissingDirectory {
            path: path.to_path_buf(),
            dir,
        })
    }
}

/// A hidden temporary file in `dir`, readable by others once renamed (subject to the umask),
/// unlike `NamedTempFile::new_in`'s owner-only default.
pub(super) fn temp_file_in(path: &Path, dir: &Path) -> Result<NamedTempFile, FilmError> {
    let mut builder = tempfile::Builder::new();
    builder.prefix(".pathlight-").suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    builder
        .tempfile_in(dir)
        .map_err(|source| FilmError::NotWritable {
            path: path.to_path_buf(),
            dir: dir.to_path_buf(),
            source,
        })
}

fn write_exr(
    img: &Image,
    layers: &[LayerImage],
    meta: &[(&str, &str)],
    out: &mut BufWriter<&mut File>,
    path: &Path,
) -> Result<(), FilmError> {
    use exr::meta::attribute::{AttributeValue, Text};
    use exr::prelude::{
        AnyChannel, AnyChannels, Encoding, FlatSamples, Image as ExrImage, Layer, LayerAttributes,
        LineOrder, SmallVec, WritableImage,
    };
    // Blocks in increasing order: the parallel encoder would otherwise write them in the
    // order they finish, so the same image could give different files.
    let encoding = Encoding {
        line_order: LineOrder::Increasing,
        ..Encoding::FAST_LOSSLESS
    };
    let channel = |name: String, data: &[[f32; 3]], c: usize| {
        AnyChannel::new(
            name.as_str(),
            FlatSamples::F32(data.iter().map(|p| p[c]).collect()),
        )
    };
    let mut list: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
    for (c, name) in ["R", "G", "B"].into_iter().enumerate() {
        list.push(channel(name.to_string(), &img.data, c));
    }
    for l in layers {
        for (c, suffix) in l.layer.channels().iter().enumerate() {
            list.push(channel(
                format!("{}.{suffix}", l.layer.name()),
                &l.image.data,
                c,
            ));
        }
    }
    let layer = Layer::new(
        (img.width, img.height),
        LayerAttributes::default(),
        encoding,
        AnyChannels::sort(list),
    );
    let mut image = ExrImage::from_layer(layer);
    // One text attribute, `pathlight`, of `key=value` lines: the crate keeps attributes in
    // a hash map and writes them in its random order, and the same image must give the
    // same bytes.
    if !meta.is_empty() {
        let lines: Vec<String> = meta.iter().map(|(k, v)| format!("{k}={v}")).collect();
        if let (Some(k), Some(v)) = (
            Text::new_or_none("pathlight"),
            Text::new_or_none(lines.join("\n")),
        ) {
            image.attributes.other.insert(k, AttributeValue::Text(v));
        }
    }
    image
        .write()
        .to_buffered(out)
        .map_err(|source| FilmError::Exr {
            path: path.to_path_buf(),
            source,
        })
}

fn dims_u32(img: &Image, path: &Path) -> Result<(u32, u32), FilmError> {
    match (u32::try_from(img.width), u32::try_from(img.height)) {
        (Ok(w), Ok(h)) => Ok((w, h)),
        _ => Err(FilmError::InvalidImage {
            path: path.to_path_buf(),
            reason: format!("{}x{} is too large for this format", img.width, img.height),
        }),
    }
}

fn write_png(
    img: &Image,
    meta: &[(&str, &str)],
    out: &mut BufWriter<&mut File>,
    path: &Path,
) -> Result<(), FilmError> {
    let (w, h) = dims_u32(img, path)?;
    let bytes: Vec<u8> = img.data.iter().flat_map(|p| p.map(encode_srgb8)).collect();
    let err = |e: png::EncodingError| FilmError::InvalidImage {
        path: path.to_path_buf(),
        reason: format!("PNG encoder: {e}"),
    };
    let mut enc = png::Encoder::new(out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    for (k, v) in meta {
        enc.add_text_chunk(k.to_string(), v.to_string())
            .map_err(err)?;
    }
    let mut writer = enc.write_header().map_err(err)?;
    writer.write_image_data(&bytes).map_err(err)?;
    writer.finish().map_err(err)
}

/// Linear → 8-bit sRGB, clamped to `[0, 1]` (NaN → 0), rounded to nearest.
fn encode_srgb8(l: f32) -> u8 {
    let l = if l.is_nan() { 0.0 } else { l.clamp(0.0, 1.0) };
    (linear_to_srgb(l) * 255.0 + 0.5).floor().clamp(0.0, 255.0) as u8
}

fn write_hdr(
    img: &Image,
    meta: &[(&str, &str)],
    out: &mut BufWriter<&mut File>,
    path: &Path,
) -> Result<(), FilmError> {
    dims_u32(img, path)?;
    // RGBE cannot store negative or non-finite values.
    let clean = |c: f32| if c.is_finite() { c.max(0.0) } else { 0.0 };
    let rgb: Vec<Rgb<f32>> = img.data.iter().map(|p| Rgb(p.map(clean))).collect();
    let mut bytes = Vec::new();
    image::codecs::hdr::HdrEncoder::new(&mut bytes)
        .encode(&rgb, img.width, img.height)
        .map_err(|source| FilmError::Codec {
            path: path.to_path_buf(),
            source,
        })?;
    // The metadata as header comments, after the `#?RADIANCE` line.
    let first = bytes.iter().position(|&b| b == b'\n').map_or(0, |i| i + 1);
    let comments: String = meta.iter().map(|(k, v)| format!("# {k}={v}\n")).collect();
    let io_err = |source| FilmError::Io {
        path: path.to_path_buf(),
        source,
    };
    out.write_all(&bytes[..first]).map_err(io_err)?;
    out.write_all(comments.as_bytes()).map_err(io_err)?;
    out.write_all(&bytes[first..]).map_err(io_err)
}

fn read_exr(path: &Path) -> Result<Image, FilmError> {
    use exr::prelude::{ReadChannels, ReadLayers, Vec2, read};
    let exr_img = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |size: Vec2<usize>, _| Image::new(size.width(), size.height()),
            |img: &mut Image, pos: Vec2<usize>, (r, g, b): (f32, f32, f32)| {
                let i = pos.y() * img.width + pos.x();
                img.data[i] = [r, g, b];
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|source| FilmError::Exr {
            path: path.to_path_buf(),
            source,
        })?;
    Ok(exr_img.layer_data.channel_data.pixels)
}

fn read_with_image_crate(path: &Path, format: Format) -> Result<Image, FilmError> {
    let file = File::open(path).map_err(|source| FilmError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let image_format = match format {
        Format::Png => ImageFormat::Png,
        _ => ImageFormat::Hdr,
    };
    let decoded = image::ImageReader::with_format(BufReader::new(file), image_format)
        .decode()
        .map_err(|source| FilmError::Codec {
            path: path.to_path_buf(),
            source,
        })?;
    let (width, height) = (decoded.width() as usize, decoded.height() as usize);
    let data: Vec<[f32; 3]> = if format == Format::Hdr {
        decoded.to_rgb32f().pixels().map(|p| p.0).collect()
    } else if decoded.color().bytes_per_pixel() / decoded.color().channel_count() > 1 {
        let lin = |c: u16| srgb_to_linear(f32::from(c) / 65535.0);
        decoded.to_rgb16().pixels().map(|p| p.0.map(lin)).collect()
    } else {
        let lut: Vec<f32> = (0..=255u8)
            .map(|c| srgb_to_linear(f32::from(c) / 255.0))
            .collect();
        decoded
            .to_rgb8()
            .pixels()
            .map(|p| p.0.map(|c| lut[usize::from(c)]))
            .collect()
    };
    Ok(Image {
        width,
        height,
        data,
    })
}
