//! Replays the committed corpora of the reader fuzz targets (`fuzz/corpus/read_*/`) on stable, in
//! every test run: each file goes through the reader its target calls, named as the target names
//! it (`input.<ext>`, alone in its folder; for `read_zarr` the store `input.zarr` built from it)
//! and under the targets' 64 MiB memory limit. Each must give a value or an error of one line,
//! never a panic. `scripts/fuzz/run.sh` grows the corpora.

// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use ffp_core::Limits;
use ffp_io::{ReadOptions, read_volume};

/// The `read_dicom_codecs` target's wrapping of its inputs into DICOM files.
#[cfg(feature = "dicom")]
#[path = "../../../fuzz/fuzz_targets/dicom_wrap.rs"]
mod dicom_wrap;

/// The `read_zarr` target's building of a store from its inputs.
#[path = "../../../fuzz/fuzz_targets/zarr_store.rs"]
mod zarr_store;

/// The targets: corpus folder and the extension `fuzz/fuzz_targets/<target>.rs` writes.
const TARGETS: [(&str, &str); 8] = [
    ("read_nifti", "nii"),
    ("read_nrrd", "nrrd"),
    ("read_metaimage", "mha"),
    ("read_npy", "npy"),
    ("read_dicom", "dcm"),
    ("read_tiff", "tif"),
    ("read_dicom_codecs", "dcm"),
    ("read_zarr", "zarr"),
];

/// The file the target writes for corpus input `bytes`.
fn input_bytes(target: &str, bytes: Vec<u8>) -> Vec<u8> {
    #[cfg(feature = "dicom")]
    if target == "read_dicom_codecs" {
        return dicom_wrap::wrap(&bytes);
    }
    let _ = target;
    bytes
}

fn corpus(target: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target)
}

/// The targets' memory budget (`fuzz/fuzz_targets/common.rs`).
fn limits() -> Limits {
    Limits::system().with_memory(64 << 20)
}

/// What the target does with one input: `Err(message)` or `Ok(())`.
fn read(target: &str, path: &Path) -> Result<(), String> {
    let opts = ReadOptions {
        limits: limits(),
        ..ReadOptions::default()
    };
    if target == "read_zarr" {
        // Metadata alone first, as the target does.
        if let Err(e) = ffp_io::zarr::describe(path, &opts) {
            let msg = e.to_string();
            if msg.contains('\n') {
                return Err(msg);
            }
        }
    }
    let r = if target == "read_npy" {
        ffp_io::npy::read_npy_f32(path, &limits()).map(|_| ())
    } else {
        read_volume(path, &opts, &ffp_core::Control::none()).map(|_| ())
    };
    r.map_err(|e| e.to_string())
}

#[test]
fn committed_fuzz_corpora_replay_without_panics() {
    let scratch = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ffp-io-fuzz-replay");
    let mut failures = Vec::new();
    for (target, ext) in TARGETS {
        if target.starts_with("read_dicom") && !cfg!(feature = "dicom") {
            continue;
        }
        let dir = scratch.join(target);
        std::fs::create_dir_all(&dir).unwrap();
        let input = dir.join(format!("input.{ext}"));
        let mut files: Vec<PathBuf> = std::fs::read_dir(corpus(target))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "fuzz/corpus/{target} is empty");
        let (mut ok, mut err) = (0, 0);
        for file in &files {
            if target == "read_zarr" {
                zarr_store::build(&input, &std::fs::read(file).unwrap());
            } else {
                std::fs::write(&input, input_bytes(target, std::fs::read(file).unwrap())).unwrap();
            }
            let name = file.file_name().unwrap().to_string_lossy();
            match std::panic::catch_unwind(|| read(target, &input)) {
                Ok(Ok(())) => ok += 1,
                Ok(Err(msg)) => {
                    err += 1;
                    if msg.contains('\n') || msg.trim().is_empty() {
                        failures.push(format!("{target}/{name}: error not one line: {msg:?}"));
                    }
                }
                Err(_) => failures.push(format!("{target}/{name}: panicked")),
            }
        }
        println!("{target}: {} files, {ok} read, {err} refused", files.len());
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
