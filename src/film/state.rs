//! Render state files: a film's exact sums with a header that says what they are, so
//! passes rendered anywhere can be merged, and a stopped render resumed, bit for bit.
//!
//! Layout (all integers little-endian):
//!
//! | bytes | what |
//! |---|---|
//! | 8 | magic `PLSTATE\n` |
//! | 4 | header length `H` (at most 1 MiB) |
//! | `H` | the [`StateHeader`], UTF-8 JSON |
//! | 48 × K per pixel | r, g, b (`i128`) of each of the K error groups, film row 0 (bottom) first |
//! | 120 per pixel | only with `surface_layers`: [`SurfaceSums`] (albedo, normal, depth: `i128`; hits: `u64`) |
//! | 4 + 4 × K per entry | dropped samples: pixel (`u32`), count per error group (K × `u32`), `dropped_pixels` entries |
//! | 8 per entry | adaptive sampling's stopped pixels: pixel (`u32`), the pass it stopped before (`u32`), `stopped_pixels` entries, pixels ascending |
//! | 32 | BLAKE3 of every byte before it |
//!
//! K, the film's [`ErrorGroups`] (1 or 4), is the header's `error_groups` setting
//! ([`ERROR_GROUPS_KEY`]). Format 4 added the stopped pixels (a pixel holds the file's
//! passes below its stop); format 3 is the same layout without them, and format 2, the
//! layout before the count was a setting, always had 4 groups and no such setting. This
//! build reads all three and writes format 4.
//! The header also holds the BLAKE3 of the data (pixels and dropped entries). Files are
//! written to a temporary file beside the target and renamed over it.

use std::collections::BTreeMap;
use std::io::{self, BufWriter, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::FilmError;
use super::io::{existing_parent, temp_file_in};
use super::sums::GROUP_BYTES;
use super::{ErrorGroups, Film, PassSet, SurfaceSums};

#[cfg(test)]
#[path = "state_tests.rs"]
mod tests;

/// The first bytes of every state file.
pub const STATE_MAGIC: &[u8; 8] = b"PLSTATE\n";
/// The layout version this build writes (it also reads [`LEGACY_STATE_FORMAT_VERSION`]).
pub const STATE_FORMAT_VERSION: u32 = 4;
/// The layout before the stopped pixels (no adaptive sampling), read as it is.
pub const UNSTOPPED_STATE_FORMAT_VERSION: u32 = 3;
/// The oldest layout, read as a film of four error groups.
pub const LEGACY_STATE_FORMAT_VERSION: u32 = 2;
/// Bytes per entry of the stopped-pixel list.
pub(super) const STOP_BYTES: u64 = 8;
/// The settings key of the film's error group count (`"1"` or `"4"`), which the layout
/// depends on.
pub const ERROR_GROUPS_KEY: &str = "error_groups";
pub(super) const MAX_HEADER_BYTES: u32 = 1 << 20;
pub(super) const SURFACE_BYTES: u64 = SurfaceSums::BYTES as u64;
pub(super) const TRAILER_BYTES: u64 = 32;

/// Bytes per pixel of the image sums of a film of `groups`.
pub(super) fn pixel_bytes(groups: ErrorGroups) -> u64 {
    (GROUP_BYTES * groups.count()) as u64
}

/// Bytes per entry of the dropped-sample list of a film of `groups`.
pub(super) fn dropped_bytes(groups: ErrorGroups) -> u64 {
    4 + 4 * groups.count() as u64
}

/// What a state file's sums are: everything that must agree for two states to merge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateHeader {
    /// [`STATE_FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// The pathlight version that rendered it.
    pub pathlight_version: String,
    /// The scene file as given on the command line (`bundled` for the built-in scene).
    pub scene: String,
    /// Hash of the scene's content, meshes included ([`crate::scene::Scene::content_hash`]).
    pub scene_hash: String,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Seed of every random stream.
    pub seed: u64,
    /// Passes of the whole render the file is part of.
    pub total_passes: u32,
    /// The passes this file's render was asked for, `[start, end)`.
    pub target: [u32; 2],
    /// The passes the file holds, as sorted half-open `[start, end)` ranges.
    pub passes: Vec<[u32; 2]>,
    /// Every setting that changes the image (integrator, sampler, roulette, …), by name;
    /// `error_groups` ([`ERROR_GROUPS_KEY`]) also sets the layout.
    pub settings: BTreeMap<String, String>,
    /// The backend and what may change its rounding (Embree version, instruction set).
    pub backend: BTreeMap<String, String>,
    /// The images the render writes (a resumed render writes them again by default).
    pub outputs: Vec<String>,
    /// True when the file holds the surface layers' sums (albedo, normal, depth).
    pub surface_layers: bool,
    /// Entries in the dropped-sample list.
    pub dropped_pixels: u64,
    /// The first dropped sample, `[pass, pixel]`.
    pub first_dropped: Option<[u32; 2]>,
    /// Entries in the stopped-pixel list (adaptive sampling; 0 before format 4).
    #[serde(default)]
    pub stopped_pixels: u64,
    /// A shard of an adaptive render's round: the round's passes `[start, end)`, so a
    /// merge knows the passes it needs (format 4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub round: Option<[u32; 2]>,
    /// BLAKE3 of the data (pixels and dropped list), hex.
    pub data_blake3: String,
}

impl StateHeader {
    /// The passes held, as a [`PassSet`]; `None` if the ranges are not sorted, disjoint,
    /// non-empty and within `total_passes`.
    pub fn pass_set(&self) -> Option<PassSet> {
        let mut set = PassSet::new();
        let mut last_end = 0;
        for (i, &[a, b]) in self.passes.iter().enumerate() {
            if a >= b || b > self.total_passes || (i > 0 && a < last_end) {
                return None;
            }
            last_end = b;
            set.insert(a..b).ok()?;
        }
        Some(set)
    }

    /// The target range.
    pub fn target_range(&self) -> Range<u32> {
        self.target[0]..self.target[1]
    }

    /// The film's error groups, from the `error_groups` setting (a header read by
    /// [`super::StateReader`] always has a valid one: a format-2 file's is set to 4).
    pub fn error_groups(&self) -> Result<ErrorGroups, String> {
        match self.settings.get(ERROR_GROUPS_KEY) {
            Some(s) => s.parse(),
            None => Err(format!("no {ERROR_GROUPS_KEY} setting")),
        }
    }

    /// The first field that differs from `other` among those that must agree for a merge
    /// (`backend` only when `with_backend`), as (name, this value, other value). The error
    /// groups come last, named [`ERROR_GROUPS_KEY`]: a merge names a different setting
    /// (such as the layers that implied the groups) before them.
    pub fn mismatch(
        &self,
        other: &StateHeader,
        with_backend: bool,
    ) -> Option<(String, String, String)> {
        let pair = |n: &str, a: String, b: String| (a != b).then(|| (n.to_string(), a, b));
        pair(
            "format version",
            self.format_version.to_string(),
            other.format_version.to_string(),
        )
        .or_else(|| {
            pair(
                "pathlight version",
                self.pathlight_version.clone(),
                other.pathlight_version.clone(),
            )
        })
        .or_else(|| {
            pair(
                "scene content (hash)",
                self.scene_hash.clone(),
                other.scene_hash.clone(),
            )
        })
        .or_else(|| {
            pair(
                "resolution",
                format!("{}x{}", self.width, self.height),
                format!("{}x{}", other.width, other.height),
            )
        })
        .or_else(|| pair("seed", self.seed.to_string(), other.seed.to_string()))
        .or_else(|| {
            pair(
                "total passes",
                self.total_passes.to_string(),
                other.total_passes.to_string(),
            )
        })
        .or_else(|| map_mismatch(&self.settings, &other.settings, ERROR_GROUPS_KEY))
        .or_else(|| {
            with_backend
                .then(|| map_mismatch(&self.backend, &other.backend, ""))
                .flatten()
        })
        .or_else(|| {
            let groups = |h: &StateHeader| {
                h.settings
                    .get(ERROR_GROUPS_KEY)
                    .cloned()
                    .unwrap_or_else(|| "(none)".into())
            };
            pair(ERROR_GROUPS_KEY, groups(self), groups(other))
        })
    }
}

/// The first key but `skip` whose value differs between two maps.
fn map_mismatch(
    a: &BTreeMap<String, String>,
    b: &BTreeMap<String, String>,
    skip: &str,
) -> Option<(String, String, String)> {
    let none = || "(none)".to_string();
    a.keys()
        .chain(b.keys())
        .find(|k| k.as_str() != skip && a.get(*k) != b.get(*k))
        .map(|k| {
            (
                k.clone(),
                a.get(k).cloned().unwrap_or_else(none),
                b.get(k).cloned().unwrap_or_else(none),
            )
        })
}

/// Errors reading or writing a state file; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    /// An I/O error.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// The file is not a pathlight state, or is damaged.
    #[error("{}: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Creating the temporary file or the output directory failed.
    #[error(transparent)]
    Film(#[from] FilmError),
}

pub(super) fn invalid(path: &Path, reason: impl Into<String>) -> StateError {
    StateError::Invalid {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// Checks, before rendering starts, that a state file can be written at `path`: its
/// directory exists and accepts a new file, and `path` is not a directory.
pub fn check_state_path(path: &Path) -> Result<(), StateError> {
    Ok(super::io::check_writable(path)?)
}

/// Fills in `header`'s format version, size, pass list, error groups, dropped-sample
/// fields and data checksum from `film`, and writes both to `path` atomically (temporary
/// file, flush, rename).
pub fn write_state(film: &Film, header: &StateHeader, path: &Path) -> Result<(), StateError> {
    let io_err = |source| StateError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut header = header.clone();
    header.format_version = STATE_FORMAT_VERSION;
    header
        .settings
        .insert(ERROR_GROUPS_KEY.into(), film.error_groups().to_string());
    header.width = film.width() as u32;
    header.height = film.height() as u32;
    header.passes = film
        .passes
        .ranges()
        .iter()
        .map(|r| [r.start, r.end])
        .collect();
    header.surface_layers = film.has_surface_layers();
    header.dropped_pixels = film.dropped.len() as u64;
    header.first_dropped = film.first_dropped.map(|d| [d.pass, d.pixel]);
    header.stopped_pixels = film.stopped_entries().count() as u64;
    header.data_blake3 = {
        let mut h = blake3::Hasher::new();
        write_data(film, &mut h).map_err(io_err)?;
        h.finalize().to_hex().to_string()
    };
    let json = serde_json::to_vec_pretty(&header).expect("a header always serialises");
    if json.len() as u64 > u64::from(MAX_HEADER_BYTES) {
        return Err(invalid(path, "the state header is over 1 MiB"));
    }
    let dir = existing_parent(path)?;
    let mut tmp = temp_file_in(path, &dir)?;
    {
        let mut out = Hashing::new(BufWriter::new(tmp.as_file_mut()));
        out.write_all(STATE_MAGIC).map_err(io_err)?;
        out.write_all(&(json.len() as u32).to_le_bytes())
            .map_err(io_err)?;
        out.write_all(&json).map_err(io_err)?;
        write_data(film, &mut out).map_err(io_err)?;
        let trailer = out.hasher.finalize();
        out.inner.write_all(trailer.as_bytes()).map_err(io_err)?;
        out.inner.flush().map_err(io_err)?;
    }
    tmp.as_file().sync_all().map_err(io_err)?;
    tmp.persist(path).map_err(|e| io_err(e.error))?;
    Ok(())
}

fn write_data(film: &Film, out: &mut impl Write) -> io::Result<()> {
    let k = film.error_groups().count();
    let mut buf = Vec::with_capacity(GROUP_BYTES * 4096);
    // Pixel-major, as the film keeps them: pixel 0's groups, then pixel 1's, …
    for chunk in film.sums.chunks(4096) {
        buf.clear();
        super::sums::write_groups_le(chunk, &mut buf);
        out.write_all(&buf)?;
    }
    if let Some(surface) = &film.surface {
        for chunk in surface.chunks(4096) {
            buf.clear();
            for s in chunk {
                s.write_le(&mut buf);
            }
            out.write_all(&buf)?;
        }
    }
    for (&pixel, counts) in &film.dropped {
        out.write_all(&pixel.to_le_bytes())?;
        for n in &counts[..k] {
            out.write_all(&n.to_le_bytes())?;
        }
    }
    buf.clear();
    for (pixel, stop) in film.stopped_entries() {
        buf.extend_from_slice(&pixel.to_le_bytes());
        buf.extend_from_slice(&stop.to_le_bytes());
        if buf.len() >= 1 << 16 {
            out.write_all(&buf)?;
            buf.clear();
        }
    }
    out.write_all(&buf)?;
    Ok(())
}

/// A writer (or reader) that hashes every byte passing through.
struct Hashing<T> {
    inner: T,
    hasher: blake3::Hasher,
}

impl<T> Hashing<T> {
    fn new(inner: T) -> Self {
        Hashing {
            inner,
            hasher: blake3::Hasher::new(),
        }
    }
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// A header for tests: `total` passes, everything else neutral.
#[cfg(test)]
pub(crate) fn test_header(w: usize, h: usize, total: u32) -> StateHeader {
    StateHeader {
        format_version: STATE_FORMAT_VERSION,
        pathlight_version: "test".into(),
        scene: "test".into(),
        scene_hash: "0".into(),
        width: w as u32,
        height: h as u32,
        seed: 0,
        total_passes: total,
        target: [0, total],
        passes: Vec::new(),
        settings: Default::default(),
        backend: Default::default(),
        outputs: Vec::new(),
        surface_layers: false,
        dropped_pixels: 0,
        first_dropped: None,
        stopped_pixels: 0,
        round: None,
        data_blake3: String::new(),
    }
}
