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
//! | 64 per pixel | [`PixelSums`]: r, g, b (`i128`), y² (`u128`), film row 0 (bottom) first |
//! | 8 per entry | dropped samples: pixel (`u32`), count (`u32`), `dropped_pixels` entries |
//! | 32 | BLAKE3 of every byte before it |
//!
//! The header also holds the BLAKE3 of the data (pixels and dropped entries). Files are
//! written to a temporary file beside the target and renamed over it.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::FilmError;
use super::accum::{DroppedAt, Film, PassSet, PixelSums};
use super::io::{existing_parent, temp_file_in};

#[cfg(test)]
#[path = "state_tests.rs"]
mod tests;

/// The first bytes of every state file.
pub const STATE_MAGIC: &[u8; 8] = b"PLSTATE\n";
/// The layout version this build reads and writes.
pub const STATE_FORMAT_VERSION: u32 = 1;
const MAX_HEADER_BYTES: u32 = 1 << 20;
const PIXEL_BYTES: u64 = 64;
const DROPPED_BYTES: u64 = 8;
const TRAILER_BYTES: u64 = 32;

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
    /// Every setting that changes the image (integrator, sampler, roulette, …), by name.
    pub settings: BTreeMap<String, String>,
    /// The backend and what may change its rounding (Embree version, instruction set).
    pub backend: BTreeMap<String, String>,
    /// The images the render writes (a resumed render writes them again by default).
    pub outputs: Vec<String>,
    /// Entries in the dropped-sample list.
    pub dropped_pixels: u64,
    /// The first dropped sample, `[pass, pixel]`.
    pub first_dropped: Option<[u32; 2]>,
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

    /// The first field that differs from `other` among those that must agree for a merge
    /// (`backend` only when `with_backend`), as (name, this value, other value).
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
        .or_else(|| map_mismatch(&self.settings, &other.settings))
        .or_else(|| {
            with_backend
                .then(|| map_mismatch(&self.backend, &other.backend))
                .flatten()
        })
    }
}

/// The first key whose value differs between two maps.
fn map_mismatch(
    a: &BTreeMap<String, String>,
    b: &BTreeMap<String, String>,
) -> Option<(String, String, String)> {
    let none = || "(none)".to_string();
    a.keys()
        .chain(b.keys())
        .find(|k| a.get(*k) != b.get(*k))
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

fn invalid(path: &Path, reason: impl Into<String>) -> StateError {
    StateError::Invalid {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// Checks, before rendering starts, that a state file can be written at `path`: its
/// directory exists and accepts a new file, and `path` is not a directory.
pub fn check_state_path(path: &Path) -> Result<(), StateError> {
    if path.is_dir() {
        return Err(invalid(path, "is a directory, not a state file name"));
    }
    let dir = existing_parent(path)?;
    drop(temp_file_in(path, &dir)?);
    Ok(())
}

/// Fills in `header`'s pass list, dropped-sample fields and data checksum from `film`, and
/// writes both to `path` atomically (temporary file, flush, rename).
pub fn write_state(film: &Film, header: &StateHeader, path: &Path) -> Result<(), StateError> {
    let io_err = |source| StateError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut header = header.clone();
    header.width = film.width() as u32;
    header.height = film.height() as u32;
    header.passes = film
        .passes
        .ranges()
        .iter()
        .map(|r| [r.start, r.end])
        .collect();
    header.dropped_pixels = film.dropped.len() as u64;
    header.first_dropped = film.first_dropped.map(|d| [d.pass, d.pixel]);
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
    for p in &film.pixels {
        out.write_all(&p.to_le_bytes())?;
    }
    for (&pixel, &count) in &film.dropped {
        out.write_all(&pixel.to_le_bytes())?;
        out.write_all(&count.to_le_bytes())?;
    }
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

/// An open state file whose header has been read and checked; [`StateReader::add_into`]
/// streams its data into a film.
pub struct StateReader {
    path: PathBuf,
    header: StateHeader,
    passes: PassSet,
    file: BufReader<File>,
    /// BLAKE3 of every byte read so far (for the trailer).
    whole: blake3::Hasher,
}

impl StateReader {
    /// Opens `path` and reads its header: the magic, the version, a parseable header whose
    /// pass ranges are sound, and a file size that matches the header exactly.
    pub fn open(path: &Path) -> Result<StateReader, StateError> {
        let io_err = |source| StateError::Io {
            path: path.to_path_buf(),
            source,
        };
        let meta = std::fs::metadata(path).map_err(io_err)?;
        if !meta.is_file() {
            return Err(invalid(path, "not a regular file"));
        }
        let mut file = BufReader::new(File::open(path).map_err(io_err)?);
        let mut whole = blake3::Hasher::new();
        let mut magic = [0u8; 8];
        let not_state = || invalid(path, "not a pathlight render state (no PLSTATE header)");
        file.read_exact(&mut magic).map_err(|_| not_state())?;
        if &magic != STATE_MAGIC {
            return Err(not_state());
        }
        let mut len = [0u8; 4];
        file.read_exact(&mut len)
            .map_err(|_| invalid(path, "truncated header"))?;
        let len = u32::from_le_bytes(len);
        if len > MAX_HEADER_BYTES || 12 + u64::from(len) > meta.len() {
            return Err(invalid(
                path,
                format!("header length {len} is out of range (truncated or damaged file)"),
            ));
        }
        let mut json = vec![0u8; len as usize];
        file.read_exact(&mut json).map_err(io_err)?;
        whole.update(&magic);
        whole.update(&len.to_le_bytes());
        whole.update(&json);
        // Check the version before the fields, whose set may change between versions.
        let version = serde_json::from_slice::<serde_json::Value>(&json)
            .ok()
            .and_then(|v| v.get("format_version")?.as_u64());
        if let Some(v) = version
            && v != u64::from(STATE_FORMAT_VERSION)
        {
            return Err(invalid(
                path,
                format!(
                    "state format version {v}, but this pathlight reads version {STATE_FORMAT_VERSION}"
                ),
            ));
        }
        let header: StateHeader = serde_json::from_slice(&json)
            .map_err(|e| invalid(path, format!("damaged header: {e}")))?;
        let passes = header.pass_set().ok_or_else(|| {
            invalid(
                path,
                "damaged header: pass ranges are not sorted, disjoint and within the total",
            )
        })?;
        let [a, b] = header.target;
        if a >= b || b > header.total_passes {
            return Err(invalid(
                path,
                format!(
                    "damaged header: target {a}..{b} of {} passes",
                    header.total_passes
                ),
            ));
        }
        let pixels = u64::from(header.width) * u64::from(header.height);
        if header.width == 0 || header.height == 0 || pixels > crate::scene::MAX_SCREEN_PIXELS {
            return Err(invalid(
                path,
                format!(
                    "damaged header: resolution {}x{}",
                    header.width, header.height
                ),
            ));
        }
        if header.dropped_pixels > pixels {
            return Err(invalid(
                path,
                "damaged header: more dropped-sample entries than pixels",
            ));
        }
        let expected = 12
            + u64::from(len)
            + pixels * PIXEL_BYTES
            + header.dropped_pixels * DROPPED_BYTES
            + TRAILER_BYTES;
        if meta.len() != expected {
            return Err(invalid(
                path,
                format!(
                    "{} bytes, but its header describes {expected} ({})",
                    meta.len(),
                    if meta.len() < expected {
                        "truncated"
                    } else {
                        "trailing data"
                    }
                ),
            ));
        }
        Ok(StateReader {
            path: path.to_path_buf(),
            header,
            passes,
            file,
            whole,
        })
    }

    /// The header.
    pub fn header(&self) -> &StateHeader {
        &self.header
    }

    /// The passes the file holds.
    pub fn passes(&self) -> &PassSet {
        &self.passes
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Streams the file's sums into `film` (of the same size, holding none of the file's
    /// passes), checking both checksums. On error `film` is left part-way: discard it.
    pub fn add_into(mut self, film: &mut Film) -> Result<(), StateError> {
        let path = self.path.clone();
        if (film.width(), film.height())
            != (self.header.width as usize, self.header.height as usize)
        {
            return Err(invalid(
                &path,
                format!(
                    "resolution {}x{} differs from {}x{}",
                    self.header.width,
                    self.header.height,
                    film.width(),
                    film.height()
                ),
            ));
        }
        for r in self.passes.ranges() {
            if let Err(o) = film.passes.insert(r.clone()) {
                return Err(invalid(
                    &path,
                    format!(
                        "passes {}..{} overlap passes {}..{} already merged",
                        r.start, r.end, o.start, o.end
                    ),
                ));
            }
        }
        let damaged = |what: &str| invalid(&path, format!("damaged data: {what}"));
        let mut data = blake3::Hasher::new();
        let mut buf = vec![0u8; 64 * 4096];
        let mut done = 0;
        while done < film.pixels.len() {
            let n = (film.pixels.len() - done).min(4096);
            let bytes = &mut buf[..n * 64];
            self.file.read_exact(bytes).map_err(|e| StateError::Io {
                path: path.clone(),
                source: e,
            })?;
            data.update(bytes);
            self.whole.update(bytes);
            for (dst, src) in film.pixels[done..done + n]
                .iter_mut()
                .zip(bytes.chunks_exact(64))
            {
                let add = PixelSums::from_le_bytes(src.try_into().expect("64 bytes"));
                *dst = dst
                    .checked_add(&add)
                    .ok_or_else(|| damaged("a pixel sum overflows"))?;
            }
            done += n;
        }
        for _ in 0..self.header.dropped_pixels {
            let mut e = [0u8; 8];
            self.file.read_exact(&mut e).map_err(|e| StateError::Io {
                path: path.clone(),
                source: e,
            })?;
            data.update(&e);
            self.whole.update(&e);
            let pixel = u32::from_le_bytes(e[..4].try_into().expect("4 bytes"));
            let count = u32::from_le_bytes(e[4..].try_into().expect("4 bytes"));
            if pixel as usize >= film.pixels.len() || count == 0 {
                return Err(damaged("a dropped-sample entry is out of range"));
            }
            let slot = film.dropped.entry(pixel).or_insert(0);
            *slot = slot
                .checked_add(count)
                .ok_or_else(|| damaged("dropped-sample count overflows"))?;
        }
        if let Some([pass, pixel]) = self.header.first_dropped {
            let at = DroppedAt { pass, pixel };
            film.first_dropped = Some(film.first_dropped.map_or(at, |f| f.min(at)));
        }
        if data.finalize().to_hex().as_str() != self.header.data_blake3 {
            return Err(damaged("checksum mismatch"));
        }
        let mut trailer = [0u8; 32];
        self.file
            .read_exact(&mut trailer)
            .map_err(|e| StateError::Io {
                path: path.clone(),
                source: e,
            })?;
        // The whole-file hash also covers the header: magic, length, JSON, data.
        if self.whole.finalize().as_bytes() != &trailer {
            return Err(invalid(&path, "damaged file: checksum mismatch"));
        }
        Ok(())
    }

    /// Reads the whole file into a new film.
    pub fn into_film(self) -> Result<Film, StateError> {
        let mut film = Film::new(self.header.width as usize, self.header.height as usize);
        self.add_into(&mut film)?;
        Ok(film)
    }
}
