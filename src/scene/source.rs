//! Where mesh files come from: the disk, or memory (the bundled scene, tests, fuzzers).

use std::borrow::Cow;
use std::collections::HashMap;
use std::io;
use std::path::{Path, PathBuf};

/// Resolves a mesh path (the scene folder joined with the name written in the `.scn`
/// file) to the file's bytes.
pub trait MeshSource {
    /// The bytes of the file at `path`.
    fn read(&self, path: &Path) -> io::Result<Cow<'_, [u8]>>;
}

/// Reads mesh files from the file system.
#[derive(Clone, Copy, Debug, Default)]
pub struct DiskMeshes;

impl MeshSource for DiskMeshes {
    fn read(&self, path: &Path) -> io::Result<Cow<'_, [u8]>> {
        std::fs::read(path).map(Cow::Owned)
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
