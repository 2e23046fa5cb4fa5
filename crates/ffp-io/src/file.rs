//! Writing bytes with errors that name the file. Files are created through
//! [`OutputFile`](crate::output::OutputFile), which makes every output atomic.

use std::io::Write;
use std::path::Path;

use crate::{IoError, Result};

/// Writes all of `bytes`, reporting the error against `path`.
pub(crate) fn write_all<W: Write>(path: &Path, w: &mut W, bytes: &[u8]) -> Result<()> {
    w.write_all(bytes)
        .map_err(|e| IoError::io(path, "cannot write", e))
}

/// Writes `f32` values little-endian in chunks (so a large volume needs no second full copy).
pub(crate) fn write_f32_le<W: Write>(path: &Path, w: &mut W, data: &[f32]) -> Result<()> {
    let mut buf = Vec::with_capacity(4 << 14);
    for chunk in data.chunks(1 << 14) {
        buf.clear();
        for v in chunk {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        write_all(path, w, &buf)?;
    }
    Ok(())
}

/// The lower-cased file name, for picking a format by extension.
pub(crate) fn lower_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}
