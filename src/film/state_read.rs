//! Reading render state files: the header first (checked against the file's size), then
//! the data streamed into a film with both checksums verified.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use super::state::{
    DROPPED_BYTES, MAX_HEADER_BYTES, PIXEL_BYTES, STATE_FORMAT_VERSION, STATE_MAGIC, SURFACE_BYTES,
    StateError, StateHeader, TRAILER_BYTES, invalid,
};
use super::{DroppedAt, ERROR_GROUPS, Film, PassSet, PixelSums, SurfaceSums};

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
        let first_sound = match header.first_dropped {
            None => header.dropped_pixels == 0,
            Some([pass, pixel]) => {
                header.dropped_pixels > 0 && u64::from(pixel) < pixels && passes.contains(pass)
            }
        };
        if !first_sound {
            return Err(invalid(
                path,
                "damaged header: the first dropped sample does not match the dropped-sample list",
            ));
        }
        let expected = 12
            + u64::from(len)
            + pixels * PIXEL_BYTES
            + if header.surface_layers {
                pixels * SURFACE_BYTES
            } else {
                0
            }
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
        if film.has_surface_layers() != self.header.surface_layers {
            let (file, film) = if self.header.surface_layers {
                ("holds", "does not")
            } else {
                ("does not hold", "does")
            };
            return Err(invalid(
                &path,
                format!(
                    "the file {file} the surface layers (albedo, normal, depth) and the render it joins {film}"
                ),
            ));
        }
        let damaged = |what: &str| invalid(&path, format!("damaged data: {what}"));
        let mut data = blake3::Hasher::new();
        let mut read = |bytes: &mut [u8]| -> Result<(), StateError> {
            self.file.read_exact(bytes).map_err(|e| StateError::Io {
                path: path.clone(),
                source: e,
            })?;
            data.update(bytes);
            self.whole.update(bytes);
            Ok(())
        };
        // Every sum the file holds is bounded by its own samples: each term is below 2^95
        // (see `sums`). A file that says otherwise is damaged (or made up), and taking it
        // would break the bound the film's sums rely on.
        let own = self.passes.count_by_group::<ERROR_GROUPS>();
        let bound = |samples: u64| -> u128 { u128::from(samples) << 95 };
        let within = |v: i128, samples: u64| v.unsigned_abs() <= bound(samples);
        let mut buf = vec![0u8; PixelSums::BYTES * 4096];
        for chunk in film.pixels.chunks_mut(4096) {
            let bytes = &mut buf[..chunk.len() * PixelSums::BYTES];
            read(bytes)?;
            for (dst, src) in chunk.iter_mut().zip(bytes.chunks_exact(PixelSums::BYTES)) {
                let add = PixelSums::read_le(src);
                let sound =
                    (0..ERROR_GROUPS).all(|g| add.groups[g].iter().all(|&c| within(c, own[g])));
                if !sound {
                    return Err(damaged("a pixel sum is larger than its passes allow"));
                }
                *dst = dst
                    .checked_add(&add)
                    .ok_or_else(|| damaged("a pixel sum overflows"))?;
            }
        }
        let samples: u64 = own.iter().sum();
        if let Some(surface) = &mut film.surface {
            for chunk in surface.chunks_mut(4096) {
                let bytes = &mut buf[..chunk.len() * SurfaceSums::BYTES];
                read(bytes)?;
                for (dst, src) in chunk.iter_mut().zip(bytes.chunks_exact(SurfaceSums::BYTES)) {
                    let add = SurfaceSums::read_le(src);
                    let sound = add.hits <= samples
                        && add
                            .albedo
                            .iter()
                            .chain(&add.normal)
                            .all(|&c| within(c, samples))
                        && within(add.depth, add.hits);
                    if !sound {
                        return Err(damaged(
                            "a surface layer sum is larger than its samples allow",
                        ));
                    }
                    *dst = dst
                        .checked_add(&add)
                        .ok_or_else(|| damaged("a surface layer sum overflows"))?;
                }
            }
        }
        let pixels = film.pixels.len();
        for _ in 0..self.header.dropped_pixels {
            let mut e = [0u8; DROPPED_BYTES as usize];
            read(&mut e)?;
            let word = |i: usize| u32::from_le_bytes(e[4 * i..4 * i + 4].try_into().expect("4"));
            let pixel = word(0);
            let counts: [u32; ERROR_GROUPS] = std::array::from_fn(|g| word(g + 1));
            if pixel as usize >= pixels || counts.iter().all(|&n| n == 0) {
                return Err(damaged("a dropped-sample entry is out of range"));
            }
            if (0..ERROR_GROUPS).any(|g| u64::from(counts[g]) > own[g]) {
                return Err(damaged("more dropped samples than passes"));
            }
            let slot = film.dropped.entry(pixel).or_default();
            for g in 0..ERROR_GROUPS {
                slot[g] = slot[g]
                    .checked_add(counts[g])
                    .ok_or_else(|| damaged("dropped-sample count overflows"))?;
            }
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
        let mut film = Film::with_surface_layers(
            self.header.width as usize,
            self.header.height as usize,
            self.header.surface_layers,
        );
        self.add_into(&mut film)?;
        Ok(film)
    }
}
