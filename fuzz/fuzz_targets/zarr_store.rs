//! Builds a small Zarr store (a folder) from fuzzer bytes, so that mutations reach the NGFF
//! metadata parser, zarrs' array metadata and its codecs. Shared by the `read_zarr` target and
//! the corpus replay test of ffp-io (`tests/fuzz_corpus.rs`).
//!
//! Input layout: byte 0 picks the Zarr format (bit 0 clear: v2, set: v3); then the group
//! metadata (v2 `.zattrs`, v3 `zarr.json`), a NUL, the array metadata of the dataset `0`
//! (v2 `0/.zarray`, v3 `0/zarr.json`), a NUL, then chunk files, each a little-endian u16 length
//! and that many bytes, stored under the keys of [`V2_KEYS`] or [`V3_KEYS`] in order (length 0:
//! no file for that key, a missing chunk).

use std::path::Path;

/// Where the chunks of a v2 array go (`.` and `/` separators, 2 to 5 dimensions).
pub const V2_KEYS: [&str; 8] = [
    "0.0.0",
    "0.0.1",
    "0.1.0",
    "1.0.0",
    "1.1.1",
    "0/0/0",
    "0.0",
    "0.0.0.0.0",
];
/// Where the chunks of a v3 array go (default and v2 key encodings).
pub const V3_KEYS: [&str; 8] = [
    "c/0/0/0",
    "c/0/0/1",
    "c/0/1/0",
    "c/1/0/0",
    "c/1/1/1",
    "0.0.0",
    "c/0/0",
    "c/0/0/0/0/0",
];

/// Writes the store for `data` into `dir` (emptied first).
pub fn build(dir: &Path, data: &[u8]) {
    let _ = std::fs::remove_dir_all(dir);
    let _ = std::fs::create_dir_all(dir.join("0"));
    let Some((&flags, rest)) = data.split_first() else {
        return;
    };
    let v3 = flags & 1 == 1;
    let mut parts = rest.splitn(3, |&b| b == 0);
    let group = parts.next().unwrap_or_default();
    let array = parts.next().unwrap_or_default();
    let mut chunks = parts.next().unwrap_or_default();
    if v3 {
        let _ = std::fs::write(dir.join("zarr.json"), group);
        let _ = std::fs::write(dir.join("0").join("zarr.json"), array);
    } else {
        let _ = std::fs::write(dir.join(".zgroup"), b"{\"zarr_format\": 2}");
        let _ = std::fs::write(dir.join(".zattrs"), group);
        let _ = std::fs::write(dir.join("0").join(".zarray"), array);
    }
    let keys = if v3 { V3_KEYS } else { V2_KEYS };
    for key in keys {
        if chunks.len() < 2 {
            break;
        }
        let n = usize::from(u16::from_le_bytes([chunks[0], chunks[1]])).min(chunks.len() - 2);
        if n > 0 {
            let file = dir.join("0").join(key);
            if let Some(parent) = file.parent() {
                let _ = std::fs::create_dir_all(parent);
            }
            let _ = std::fs::write(&file, &chunks[2..2 + n]);
        }
        chunks = &chunks[2 + n..];
    }
}
