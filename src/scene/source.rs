//! Where mesh files come from: the disk, or memory (the bundled scene, tests, fuzzers).

use std::borrow::Cow;
use std::collections::HashMap;
use std::io::{self, Read};
use std::path::{Path, PathBuf};

/// The largest scene or mesh file read by default, in bytes (4 GiB: above the 4M-triangle
/// scale-series PLY, about 100 MB, by a wide margin; `--max-file-size` changes it). Larger
/// files are refused before they are read.
pub const MAX_FILE_SIZE: u64 = 4 << 30;

/// Reads a whole file of at most `max` bytes. Anything that is not a regular file (a FIFO,
/// a device such as `/dev/zero`, a directory) is refused without being read, so input can
/// neither hang the loader nor exhaust memory; so is a file over `max`, and the read stops
/// at `max` even if the file grows meanwhile.
pub fn read_file_bounded(path: &Path, max: u64) -> io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "not a regular file",
        ));
    }
    let too_big = |n: u64| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{n} bytes or more, over the limit of {max} bytes (--max-file-size)"),
        )
    };
    if meta.len() > max {
        return Err(too_big(meta.len()));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)?
        .take(max + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(too_big(bytes.len() as u64));
    }
    Ok(bytes)
}

/// Resolves a mesh path (the scene folder joined with the name written in the `.scn`
/// file) to the file's bytes.
pub trait MeshSource {
    /// The bytes of the file at `path`.
    fn read(&self, path: &Path) -> io::Result<Cow<'_, [u8]>>;
}

/// Reads mesh files from the file system, refusing files over `max_file_size` bytes.
#[derive(Clone, Copy, Debug)]
pub struct DiskMeshes {
    /// The largest file read, in bytes.
    pub max_file_size: u64,
}

impl Default for DiskMeshes {
    fn default() -> Self {
        DiskMeshes {
            max_file_size: MAX_FILE_SIZE,
        }
    }
}

impl MeshSource for DiskMeshes {
    fn read(&self, path: &Path) -> io::Result<Cow<'_, [u8]>> {
        read_file_bounded(path, self.max_file_size).map(Cow::Owned)
    }
}

/// Mesh files held in memory, keyed by path.
#[derive(Clone, Debug, Default)]
pub struct MemoryMeshes {
    files: HashMap<PathBuf, Cow<'static, [u8]>>,
}

impl MemoryMeshes {
    /// An empty set of files.
    pub fn new() -> Self {
        MemoryMeshes::default()
    }

    /// Adds (or replaces) the file at `path`.
    pub fn insert(&mut self, path: impl Into<PathBuf>, bytes: impl Into<Cow<'static, [u8]>>) {
        self.files.insert(path.into(), bytes.into());
    }

    /// Adds a file and returns `self`, for chaining.
    pub fn with(mut self, path: impl Into<PathBuf>, bytes: impl Into<Cow<'static, [u8]>>) -> Self {
        self.insert(path, bytes);
        self
    }
}

impl MeshSource for MemoryMeshes {
    fn read(&self, path: &Path) -> io::Result<Cow<'_, [u8]>> {
        self.files
            .get(path)
            .map(|b| Cow::Borrowed(b.as_ref()))
            .ok_or_else(|| io::Error::new(io::ErrorKind::NotFound, "no such file"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_reads_refuse_devices_and_large_files() {
        let err = read_file_bounded(Path::new("/dev/zero"), MAX_FILE_SIZE).unwrap_err();
        assert_eq!(err.to_string(), "not a regular file");
        let dir = tempfile::tempdir().unwrap();
        let err = read_file_bounded(dir.path(), MAX_FILE_SIZE).unwrap_err();
        assert_eq!(err.to_string(), "not a regular file");
        let f = dir.path().join("ten.obj");
        std::fs::write(&f, b"0123456789").unwrap();
        assert_eq!(read_file_bounded(&f, 10).unwrap(), b"0123456789");
        let err = read_file_bounded(&f, 9).unwrap_err();
        assert!(
            err.to_string().contains("over the limit of 9 bytes"),
            "{err}"
        );
        // A file whose size is not known beforehand (procfs reports 0): the read itself
        // stops at the bound.
        let err = read_file_bounded(Path::new("/proc/self/status"), 16).unwrap_err();
        assert!(
            err.to_string().contains("over the limit of 16 bytes"),
            "{err}"
        );
    }
}
