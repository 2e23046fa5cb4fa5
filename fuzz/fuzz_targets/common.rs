//! Shared by the fuzz targets: the readers take paths, so each input is written to a file in a
//! per-process scratch folder with the extension that picks the reader under test.

use std::path::PathBuf;
use std::sync::Once;

static LIMIT: Once = Once::new();

/// Writes `data` to `input.<ext>` and returns its path. Caps the memory a header may ask for at
/// 64 MiB, so the fuzzer explores parsing rather than allocation.
pub fn input_file(ext: &str, data: &[u8]) -> PathBuf {
    LIMIT.call_once(|| {
        // SAFETY: called once, before any reader runs, from libFuzzer's single fuzzing thread.
        unsafe { std::env::set_var("FFP_MEMORY_LIMIT", "64M") };
    });
    let dir = std::env::temp_dir().join(format!("ffp-io-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join(format!("input.{ext}"));
    let _ = std::fs::write(&path, data);
    path
}
