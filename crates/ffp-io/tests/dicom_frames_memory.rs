//! A compressed DICOM frame whose own stream declares a huge image, or a multi-frame file
//! declaring 2^31 - 1 frames, is refused with well under a megabyte allocated.
//!
//! The decoders allocate the image their stream's header declares before decoding it: CharLS
//! 65535 x 65535 x 2 bytes (8 GiB) for a JPEG-LS start of frame patched to that size, jpeg-decoder
//! 4 GiB for a JPEG one, OpenJPEG whatever a SIZ segment says. Each fixture here is a committed
//! compressed slice (16 x 12 in its DICOM header) with its stream's header patched to a huge
//! image; the reader must refuse it from that header alone, naming both sizes. A counting
//! allocator measures the peak.
//!
//! One test in its own binary, so no other test allocates while it measures.
#![cfg(feature = "dicom")]
// The counting allocator (tests/peak) needs `unsafe impl GlobalAlloc`; it only forwards to the
// system allocator and counts.
#![allow(unsafe_code)]
// Test helpers outside #[test] functions panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use ffp_io::{ReadOptions, read_volume};

mod peak;
use peak::peak_during;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data")
        .join(rel)
}

/// `file` patched by `patch`, alone in a fresh folder `name`.
fn patched(name: &str, file: &Path, patch: impl FnOnce(&mut Vec<u8>)) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("ffp-io-dicom-frames-memory")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut bytes = std::fs::read(file).unwrap();
    patch(&mut bytes);
    std::fs::write(dir.join("slice.dcm"), bytes).unwrap();
    dir
}

/// The offset just after the first occurrence of `marker` in `bytes`.
fn after(bytes: &[u8], marker: &[u8]) -> usize {
    bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .unwrap()
        + marker.len()
}

#[test]
fn huge_images_in_frame_headers_are_refused_before_decoding() {
    let mut cases: Vec<(&str, PathBuf, &str)> = Vec::new();
    // JPEG-LS SOF55: length (2), precision (1), lines (2), samples per line (2).
    #[cfg(feature = "dicom-jpegls")]
    cases.push((
        "jpegls",
        patched(
            "jpegls",
            &data("fixtures/dicom_jpegls/IM0000"),
            |b: &mut Vec<u8>| {
                let at = after(b, &[0xFF, 0xF7]);
                b[at + 3..at + 7].copy_from_slice(&[0xFF, 0xFF, 0xFF, 0xFF]);
            },
        ),
        "65535 x 65535",
    ));
    // JPEG baseline SOF0, laid out alike.
    cases.push((
        "jpeg",
        patched(
            "jpeg",
            &data("fixtures/dicom_jpeg_baseline/IM0000"),
            |b: &mut Vec<u8>| {
                let at = after(b, &[0xFF, 0xC0]);
                b[at + 3..at + 7].copy_from_slice(&[0xFF, 0xFF, 0xFF, 0xFF]);
            },
        ),
        "65535 x 65535",
    ));
    // JPEG 2000 SIZ: length (2), capabilities (2), Xsiz (4), Ysiz (4).
    cases.push((
        "j2k",
        patched(
            "j2k",
            &data("fixtures/dicom_j2k/IM0000"),
            |b: &mut Vec<u8>| {
                let at = after(b, &[0xFF, 0x4F, 0xFF, 0x51]);
                b[at + 4..at + 12].copy_from_slice(&[0x40, 0, 0, 0, 0x40, 0, 0, 0]);
            },
        ),
        "1073741824 x 1073741824",
    ));
    // An enhanced CT declaring 2^31 - 1 frames for its 4 (the bad corpus's file).
    cases.push((
        "frames",
        data("bad/dicom_enhanced_huge_frames"),
        "NumberOfFrames 2147483647",
    ));
    for (name, dir, says) in cases {
        let (got, peak) =
            peak_during(|| read_volume(&dir, &ReadOptions::default(), &ffp_core::Control::none()));
        let e = got.unwrap_err().to_string();
        println!("{name}: {peak} bytes at the peak: {e}");
        assert!(e.contains(says) && !e.contains('\n'), "{name}: {e}");
        assert!(peak < 1 << 20, "{name}: {peak} bytes allocated");
    }
}
