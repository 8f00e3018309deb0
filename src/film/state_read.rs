//! Reading render state files: the header first (checked against the file's size), then
//! the data streamed into a film with both checksums verified.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use super::state::{
    ERROR_GROUPS_KEY, LEGACY_STATE_FORMAT_VERSION, MAX_HEADER_BYTES, STATE_FORMAT_VERSION,
    STATE_MAGIC, STOP_BYTES, SURFACE_BYTES, StateError, StateHeader, TRAILER_BYTES,
    UNSTOPPED_STATE_FORMAT_VERSION, dropped_bytes, invalid, pixel_bytes,
};
use super::sums::{GROUP_BYTES, checked_add_groups, read_group_le};
use super::{ACTIVE, DroppedAt, ErrorGroups, Film, MAX_ERROR_GROUPS, PassSet, SurfaceSums};

/// An open state file whose header has been read and checked; [`StateReader::add_into`]
/// streams its data into a film.
pub struct StateReader {
    path: PathBuf,
    header: StateHeader,
    passes: PassSet,
    groups: ErrorGroups,
    file: BufReader<File>,
    /// BLAKE3 of every byte read so far (for the trailer).
    whole: blake3::Hasher,
}

impl StateReader {
    /// Opens `path` and reads its header: the magic, the version (4; 3, the same without
    /// stopped pixels; or 2, read as four error groups), a parseable header whose pass ranges and error groups are sound, and
    /// a file size that matches the header exactly.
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
            && !(u64::from(LEGACY_STATE_FORMAT_VERSION)..=u64::from(STATE_FORMAT_VERSION))
                .contains(&v)
        {
            return Err(invalid(
                path,
                format!(
                    "state format version {v}, but this pathlight reads versions {LEGACY_STATE_FORMAT_VERSION} to {STATE_FORMAT_VERSION}"
                ),
            ));
        }
        let mut header: StateHeader = serde_json::from_slice(&json)
            .map_err(|e| invalid(path, format!("damaged header: {e}")))?;
        // Format 2 had four error groups and no setting for them; format 3 names its count.
        let legacy = header.format_version == LEGACY_STATE_FORMAT_VERSION;
        let groups = match (legacy, header.settings.get(ERROR_GROUPS_KEY)) {
            (true, None) => {
                header
                    .settings
                    .insert(ERROR_GROUPS_KEY.into(), ErrorGroups::Four.to_string());
                ErrorGroups::Four
            }
            (true, Some(_)) => {
                return Err(invalid(
                    path,
                    format!(
                        "damaged header: a format {LEGACY_STATE_FORMAT_VERSION} state has no {ERROR_GROUPS_KEY} setting"
                    ),
                ));
            }
            (false, _) => header
                .error_groups()
                .map_err(|e| invalid(path, format!("damaged header: {e}")))?,
        };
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
        if let Some([a, b]) = header.round
            && !(a < b && b <= header.total_passes)
        {
            return Err(invalid(
                path,
                format!(
                    "damaged header: round {a}..{b} of {} passes",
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
        if header.stopped_pixels > 0 && header.format_version <= UNSTOPPED_STATE_FORMAT_VERSION {
            return Err(invalid(
                path,
                format!(
                    "damaged header: a format {} state has no stopped pixels",
                    header.format_version
                ),
            ));
        }
        if header.stopped_pixels > pixels {
            return Err(invalid(
                path,
                "damaged header: more stopped-pixel entries than pixels",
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
            + pixels * pixel_bytes(groups)
            + if header.surface_layers {
                pixels * SURFACE_BYTES
            } else {
                0
            }
            + header.dropped_pixels * dropped_bytes(groups)
            + header.stopped_pixels * STOP_BYTES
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
            groups,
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

    /// The error groups of the file's film.
    pub fn error_groups(&self) -> ErrorGroups {
        self.groups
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
        // The passes merged before this file: a pixel this file stops must hold none of
        // them from its stop on, and the other way round.
        let before = film.passes.clone();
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
        if film.error_groups() != self.groups {
            let n = |g: ErrorGroups| match g {
                ErrorGroups::One => "1 error group".to_string(),
                g => format!("{g} error groups"),
            };
            return Err(invalid(
                &path,
                format!(
                    "the file holds {} and the render it joins {}",
                    n(self.groups),
                    n(film.error_groups())
                ),
            ));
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
        let k = self.groups.count();
        let own = self.passes.count_by_group(k);
        let bound = |samples: u64| -> u128 { u128::from(samples) << 95 };
        let within = |v: i128, samples: u64| v.unsigned_abs() <= bound(samples);
        // Whole pixels per chunk (4096 pixels of one group, 1024 of four).
        let per_chunk = 4096 / k * k;
        let mut buf = vec![0u8; GROUP_BYTES * per_chunk];
        let mut add = [[0i128; 3]; MAX_ERROR_GROUPS];
        for chunk in film.sums.chunks_mut(per_chunk) {
            let bytes = &mut buf[..chunk.len() * GROUP_BYTES];
            read(bytes)?;
            for (dst, src) in chunk
                .chunks_exact_mut(k)
                .zip(bytes.chunks_exact(GROUP_BYTES * k))
            {
                for (g, b) in src.chunks_exact(GROUP_BYTES).enumerate() {
                    add[g] = read_group_le(b);
                }
                let sound = (0..k).all(|g| add[g].iter().all(|&c| within(c, own[g])));
                if !sound {
                    return Err(damaged("a pixel sum is larger than its passes allow"));
                }
                checked_add_groups(dst, &add[..k])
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
        let pixels = film.pixel_count();
        for _ in 0..self.header.dropped_pixels {
            let mut e = [0u8; 4 + 4 * MAX_ERROR_GROUPS];
            let e = &mut e[..dropped_bytes(self.groups) as usize];
            read(e)?;
            let word = |i: usize| u32::from_le_bytes(e[4 * i..4 * i + 4].try_into().expect("4"));
            let pixel = word(0);
            let counts: [u32; MAX_ERROR_GROUPS] =
                std::array::from_fn(|g| if g < k { word(g + 1) } else { 0 });
            if pixel as usize >= pixels || counts.iter().all(|&n| n == 0) {
                return Err(damaged("a dropped-sample entry is out of range"));
            }
            if (0..k).any(|g| u64::from(counts[g]) > own[g]) {
                return Err(damaged("more dropped samples than passes"));
            }
            let slot = film.dropped.entry(pixel).or_default();
            for g in 0..k {
                slot[g] = slot[g]
                    .checked_add(counts[g])
                    .ok_or_else(|| damaged("dropped-sample count overflows"))?;
            }
        }
        let mut stops = Vec::with_capacity(self.header.stopped_pixels as usize);
        for _ in 0..self.header.stopped_pixels {
            let mut e = [0u8; STOP_BYTES as usize];
            read(&mut e)?;
            let pixel = u32::from_le_bytes(e[0..4].try_into().expect("4"));
            let stop = u32::from_le_bytes(e[4..8].try_into().expect("4"));
            let ascending = stops.last().is_none_or(|&(p, _)| p < pixel);
            if pixel as usize >= pixels || !ascending || stop == 0 || stop == ACTIVE {
                return Err(damaged("a stopped-pixel entry is out of range or order"));
            }
            stops.push((pixel, stop));
        }
        // Each pixel's passes are those below its stop in every file merged: a file that
        // holds passes of a pixel from where another stopped it comes from another
        // schedule.
        let conflict =
            |held: &PassSet, from: u32, to: u32| from < to && held.overlap(&(from..to)).is_some();
        let mut next = stops.iter().peekable();
        let any_stops = !stops.is_empty() || film.has_stops();
        for i in (0..pixels).filter(|_| any_stops) {
            let file_stop = match next.peek() {
                Some(&&(p, s)) if p as usize == i => {
                    next.next();
                    s
                }
                _ => ACTIVE,
            };
            let film_stop = film.stop(i);
            if file_stop == film_stop {
                continue;
            }
            if conflict(&before, file_stop, film_stop)
                || conflict(&self.passes, film_stop, file_stop)
            {
                return Err(invalid(
                    &path,
                    format!(
                        "pixel {i} stopped before pass {} in one part and holds passes after it in another: the parts are of different adaptive renders",
                        file_stop.min(film_stop)
                    ),
                ));
            }
            film.merge_stop(i, file_stop);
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
        let mut film = Film::with_layout(
            self.header.width as usize,
            self.header.height as usize,
            self.header.surface_layers,
            self.groups,
        );
        self.add_into(&mut film)?;
        Ok(film)
    }
}
