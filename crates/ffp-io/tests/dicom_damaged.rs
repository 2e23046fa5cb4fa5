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

/// The gap a skipped slice leaves is resampled: `dicom_ct`'s values are linear along the slices
/// (200 HU a slice), so the slice interpolated from its two neighbours is the one skipped.
#[test]
fn a_slice_whose_pixel_data_do_not_decode_is_skipped_and_its_gap_resampled() {
    let good = read(&fixture("dicom_ct")).unwrap();
    let [n1, n2, n3] = good.volume.dims().get();
    assert_eq!(n3, 4);
    let dir = copy_ct("short_pixels");
    // IM0000 holds the third of four slices (k = 2): its header parses, its pixel data end early.
    let slice = std::fs::read(dir.join("IM0000")).unwrap();
    std::fs::write(dir.join("IM0000"), &slice[..slice.len() - 10]).unwrap();
    let v = read(&dir).unwrap();
    assert_eq!(v.volume.dims().get(), [n1, n2, n3]);
    assert_eq!(v.volume.spacing(), good.volume.spacing());
    assert_eq!(v.volume.data(), good.volume.data());
    assert!(
        v.notes
            .iter()
            .any(|n| n.contains("skipped (1)") && n.contains("IM0000")),
        "{:?}",
        v.notes
    );
    assert!(
        v.notes
            .iter()
            .any(|n| n.contains("about 1 slice missing") && n.contains("resampled onto 4 slices")),
        "{:?}",
        v.notes
    );
    assert!(
        v.notes
            .iter()
            .any(|n| n.starts_with("1 of the 4 slices are interpolated")),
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

/// A slice whose `BitsStored` is 0 or more than its `BitsAllocated` (16) is skipped with a note:
/// dicom-pixeldata 0.10 panics on 0 and above 32 (the `read_dicom` fuzz target's crash, a slice
/// like these with 1296) and would build a table of 2^BitsStored entries below that.
#[test]
fn a_slice_with_impossible_bits_stored_is_skipped() {
    let good = read(&fixture("dicom_ct")).unwrap();
    for stored in [0u16, 17, 33, 1296] {
        let dir = copy_ct(&format!("bits_stored_{stored}"));
        let mut slice = std::fs::read(dir.join("IM0000")).unwrap();
        // (0028,0101) Bits Stored, US, 2 bytes, in explicit VR little endian.
        let tag = [0x28, 0x00, 0x01, 0x01, b'U', b'S', 0x02, 0x00];
        let at = slice.windows(tag.len()).position(|w| w == tag).unwrap() + tag.len();
        slice[at..at + 2].copy_from_slice(&stored.to_le_bytes());
        std::fs::write(dir.join("IM0000"), &slice).unwrap();
        let v = read(&dir).unwrap();
        // The slice skipped is interior: its gap is resampled, exactly (values linear in k).
        assert_eq!(
            v.volume.dims().get(),
            good.volume.dims().get(),
            "BitsStored {stored}"
        );
        assert_eq!(v.volume.data(), good.volume.data());
        assert!(
            v.notes
                .iter()
                .any(|n| n.contains(&format!("BitsStored {stored} is not")) && n.contains("IM0000")),
            "{:?}",
            v.notes
        );
    }
}
