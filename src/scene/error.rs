//! The one error type of scene loading: a file, a line and a one-line message.

use std::fmt;

/// Why a scene could not be loaded.
///
/// `Display` is exactly one line, `FILE:LINE: what is wrong (what was expected)`, in the
/// form compilers use so editors can jump to it. `line` is 1-based; line 0 means the file
/// as a whole (it could not be read, or something required is missing from it, such as
/// the `camera`). Errors in a mesh file are reported at the `.scn` line that references
/// the mesh, and the message names the mesh file (and, for OBJ, the mesh's own line).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct SceneError {
    /// The scene file as given (path or name).
    pub file: String,
    /// 1-based line in `file`, or 0 for the file as a whole.
    pub line: usize,
    /// What is wrong, with what was expected in parentheses; never contains a newline.
    pub message: String,
}

impl SceneError {
    /// An error at `file:line`. Line breaks and tabs in `message` (for instance from a
    /// library's error text) are folded into single spaces so the error stays one line.
    pub fn new(file: impl Into<String>, line: usize, message: impl AsRef<str>) -> Self {
        SceneError {
            file: file.into(),
            line,
            message: one_line(message.as_ref()),
        }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.message)
    }
}

/// Collapses every run of whitespace containing a line break or tab into one space.
pub(crate) fn one_line(s: &str) -> String {
    if !s.contains(['\n', '\r', '\t']) {
        return s.to_string();
    }
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
