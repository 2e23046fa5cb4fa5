//! A damaged file in a DICOM folder is skipped with a note naming it, as files that are not
//! DICOM are; the folder fails only when no readable slice remains.
#![cfg(feature = "dicom")]
// Test helpers outside #[test] functions panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use ffp_io::{IoError, ReadOptions, read_volume};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/fixtures")
        .join(name)
}

/// A copy of the fixture folder `dicom_ct` under a fresh name.
fn copy_ct(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("ffp-io-dicom-damaged")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for entry in std::fs::read_dir(fixture("dicom_ct")).unwrap().flatten() {
        std::fs::copy(entry.path(), dir.join(entry.file_name())).unwrap();
    }
    dir
}

fn read(dir: &Path) -> ffp_io::Result<ffp_io::LoadedVolume> {
    read_volume(dir, &ReadOptions::default(), &ffp_core::Control::none())
}

#[test]
fn a_file_with_a_corrupt_header_is_skipped_with_a_note() {
    let good = read(&fixture("dicom_ct")).unwrap();
    let dir = copy_ct("corrupt_header");
    // The DICM magic, then a header cut short: a damaged DICOM file, not a stray one.
    let slice = std::fs::read(dir.join("IM0000")).unwrap();
    std::fs::write(dir.join("IM9999.dcm"), &slice[..300]).unwrap();
    let v = read(&dir).unwrap();
    assert_eq!(v.volume.data(), good.volume.data());
    let note = v
        .notes
        .iter()
        .find(|n| n.contains("corrupt DICOM files skipped (1)"))
        .unwrap_or_else(|| panic!("{:?}", v.notes));
    assert!(note.contains("IM9999.dcm"), "{note}");
}

#[test]
fn a_slice_whose_pixel_data_do_not_decode_is_skipped_and_leaves_a_gap() {
    let good = read(&fixture("dicom_ct")).unwrap();
    let [n1, n2, n3] = good.volume.dims().get();
    assert_eq!(n3, 4);
    let dir = copy_ct("short_pixels");
    // IM0000 holds the third of four slices (k = 2): its header parses, its pixel data end early.
    let slice = std::fs::read(dir.join("IM0000")).unwrap();
    std::fs::write(dir.join("IM0000"), &slice[..slice.len() - 10]).unwrap();
    let v = read(&dir).unwrap();
    assert_eq!(v.volume.dims().get(), [n1, n2, 3]);
    let per = n1 * n2;
    let d = good.volume.data();
    let kept: Vec<f32> = [&d[..2 * per], &d[3 * per..]].concat();
    assert_eq!(v.volume.data(), &kept[..]);
    assert!(
        v.notes
            .iter()
            .any(|n| n.contains("skipped (1)") && n.contains("IM0000")),
        "{:?}",
        v.notes
    );
    assert!(
        v.notes.iter().any(|n| n.contains("missing")),
        "{:?}",
        v.notes
    );
}

#[test]
fn a_folder_of_only_damaged_slices_fails() {
    let dir = copy_ct("all_damaged");
    for entry in std::fs::read_dir(&dir).unwrap().flatten() {
        let bytes = std::fs::read(entry.path()).unwrap();
        if bytes.get(128..132) == Some(b"DICM") {
            std::fs::write(entry.path(), &bytes[..bytes.len() - 10]).unwrap();
        }
    }
    let e = read(&dir).unwrap_err();
    assert!(matches!(e, IoError::BadFile { .. }), "{e}");
    assert!(!e.to_string().contains('\n'), "{e}");

    for entry in std::fs::read_dir(&dir).unwrap().flatten() {
        let bytes = std::fs::read(entry.path()).unwrap();
        if bytes.get(128..132) == Some(b"DICM") {
            std::fs::write(entry.path(), &bytes[..200]).unwrap();
        }
    }
    let e = read(&dir).unwrap_err();
    assert!(matches!(e, IoError::BadFile { .. }), "{e}");
    assert!(e.to_string().contains("corrupt"), "{e}");
}

#[test]
fn opening_a_damaged_file_by_name_fails() {
    let dir = copy_ct("by_name");
    let slice = std::fs::read(dir.join("IM0000")).unwrap();
    std::fs::write(dir.join("IM9999.dcm"), &slice[..300]).unwrap();
    let e = read_volume(
        &dir.join("IM9999.dcm"),
        &ReadOptions::default(),
        &ffp_core::Control::none(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("IM9999.dcm"), "{e}");
}
