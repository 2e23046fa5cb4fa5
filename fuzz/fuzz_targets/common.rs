//! Shared by the fuzz targets: the readers take paths, so each input is written to a file in a
//! per-process scratch folder with the extension that picks the reader under test.

use std::path::PathBuf;

/// The memory budget of every target: 64 MiB, so the fuzzer explores parsing rather than
/// allocation.
#[allow(dead_code)]
pub fn limits() -> ffp_core::Limits {
    ffp_core::Limits::system().with_memory(64 << 20)
}

/// The read options of every target: the defaults within [`limits`].
#[allow(dead_code)]
pub fn options() -> ffp_io::ReadOptions {
    ffp_io::ReadOptions {
        limits: limits(),
        ..ffp_io::ReadOptions::default()
    }
}

/// Writes `data` to `input.<ext>` and returns its path.
pub fn input_file(ext: &str, data: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ffp-io-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join(format!("input.{ext}"));
    let _ = std::fs::write(&path, data);
    path
}
