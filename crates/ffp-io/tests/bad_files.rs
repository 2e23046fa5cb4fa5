//! The corpus of broken files in `tests/data/bad/` (made by `scripts/make_io_fixtures.py`): each
//! must give one error, of the expected kind, on one line naming the file, and never a panic or a
//! volume.

// Test helpers outside #[test] functions panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use ffp_io::{IoError, ReadOptions, read_volume};

fn bad_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/bad")
}

fn kind(e: &IoError) -> &'static str {
    match e {
        IoError::BadFile { .. } => "file",
        IoError::Unsupported { .. } => "unsupported",
        IoError::TooLarge { .. } => "limit",
        IoError::Io { .. } => "io",
        IoError::UnknownFormat { .. } => "unknown",
        IoError::BadArgument { .. } => "argument",
        _ => "other",
    }
}

#[test]
fn every_bad_file_gives_one_clear_error() {
    let expected = std::fs::read_to_string(bad_dir().join("expected.txt")).unwrap();
    let mut failures = Vec::new();
    let mut seen = 0;
    for line in expected
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let (name, want) = line.split_once(' ').unwrap();
        seen += 1;
        if name.starts_with("dicom") && !cfg!(feature = "dicom")
            || name.contains("jpegls") && !cfg!(feature = "dicom-jpegls")
        {
            continue;
        }
        let path = bad_dir().join(name);
        match read_volume(&path, &ReadOptions::default(), &ffp_core::Control::none()) {
            Ok(v) => failures.push(format!("{name}: read as a {} volume", v.volume.dims())),
            Err(e) => {
                let msg = e.to_string();
                if kind(&e) != want.trim() {
                    failures.push(format!("{name}: {} error, want {want}: {msg}", kind(&e)));
                }
                if msg.contains('\n') || !msg.contains(name.split('.').next().unwrap()) {
                    failures.push(format!(
                        "{name}: message not one line naming the file: {msg}"
                    ));
                }
                println!("{msg}");
            }
        }
    }
    // Every file in the folder is listed, so none is skipped by accident.
    let files = std::fs::read_dir(bad_dir()).unwrap().count() - 1;
    assert_eq!(seen, files, "expected.txt lists {seen} of {files} files");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
