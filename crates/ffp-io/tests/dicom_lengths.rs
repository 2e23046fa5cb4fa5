//! A DICOM file declaring a value longer than the file is refused before dicom-rs allocates it.
//!
//! dicom-rs allocates (and zero-fills) each value by its declared length before reading it, so
//! a damaged header of a few bytes declaring 4 GiB cost that much memory, and a second, before
//! the read failed at the end of the file (the `read_dicom` fuzz target ran 3 inputs a second at
//! a peak of 1.5 GB). Each hand-made file here declares about 4 GiB somewhere dicom-rs would
//! allocate it: the meta group, a top-level value, a value inside a sequence item, an implicit-VR
//! value, a deflated data set, native pixel data and an encapsulated pixel data fragment. A
//! counting allocator checks that each is refused with well under a megabyte allocated, and the
//! same files with honest lengths still read, value for value.
//!
//! One test in its own binary, so no other test allocates while it measures.
#![cfg(feature = "dicom")]
// The counting allocator (tests/peak) needs `unsafe impl GlobalAlloc`; it only forwards to the
// system allocator and counts.
#![allow(unsafe_code)]
// Test helpers outside #[test] functions panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used)]

use std::io::Write;
use std::path::PathBuf;

use ffp_io::{IoError, ReadOptions, read_volume};

mod peak;
use peak::peak_during;

/// The declared length of every hostile value: about 4 GiB, even.
const HUGE: u32 = 0xFFFF_FFF0;

const EXPLICIT_LE: &str = "1.2.840.10008.1.2.1";
const IMPLICIT_LE: &str = "1.2.840.10008.1.2";
const DEFLATED: &str = "1.2.840.10008.1.2.1.99";
const JPEG_BASELINE: &str = "1.2.840.10008.1.2.4.50";

/// Explicit VR little endian element `tag` of `vr` declaring `len` bytes, then `value`.
fn explicit_len(tag: (u16, u16), vr: &[u8; 2], len: u32, value: &[u8]) -> Vec<u8> {
    let mut e = Vec::new();
    e.extend(tag.0.to_le_bytes());
    e.extend(tag.1.to_le_bytes());
    e.extend(vr);
    if matches!(vr, b"OB" | b"OW" | b"SQ" | b"UN" | b"UT") {
        e.extend([0, 0]);
        e.extend(len.to_le_bytes());
    } else {
        e.extend(u16::try_from(len).unwrap().to_le_bytes());
    }
    e.extend(value);
    e
}

/// An explicit VR element holding `value` (padded to an even length).
fn explicit(tag: (u16, u16), vr: &[u8; 2], value: &[u8]) -> Vec<u8> {
    let mut v = value.to_vec();
    if v.len() % 2 == 1 {
        v.push(if vr == b"UI" { 0 } else { b' ' });
    }
    explicit_len(tag, vr, u32::try_from(v.len()).unwrap(), &v)
}

/// Implicit VR little endian element `tag` declaring `len` bytes, then `value`.
fn implicit_len(tag: (u16, u16), len: u32, value: &[u8]) -> Vec<u8> {
    let mut e = Vec::new();
    e.extend(tag.0.to_le_bytes());
    e.extend(tag.1.to_le_bytes());
    e.extend(len.to_le_bytes());
    e.extend(value);
    e
}

fn us(x: u16) -> Vec<u8> {
    x.to_le_bytes().to_vec()
}

/// Preamble, magic and file meta group for transfer syntax `ts`; `sop_class_len` overrides the
/// declared length of the SOP class UID (the meta group's own allocation by length).
fn file(ts: &str, sop_class_len: Option<u32>, data_set: &[u8]) -> Vec<u8> {
    let sop_class = b"1.2.840.10008.5.1.4.1.1.2\0";
    let mut meta = explicit((0x0002, 0x0001), b"OB", &[0, 1]);
    meta.extend(match sop_class_len {
        Some(len) => explicit_len((0x0002, 0x0002), b"UN", len, sop_class),
        None => explicit((0x0002, 0x0002), b"UI", sop_class),
    });
    meta.extend(explicit((0x0002, 0x0003), b"UI", b"1.2.3.4"));
    meta.extend(explicit((0x0002, 0x0010), b"UI", ts.as_bytes()));
    let mut out = vec![0u8; 128];
    out.extend(b"DICM");
    out.extend(explicit(
        (0x0002, 0x0000),
        b"UL",
        &u32::try_from(meta.len()).unwrap().to_le_bytes(),
    ));
    out.extend(meta);
    out.extend(data_set);
    out
}

/// The image elements of a 3 x 2 slice of 16-bit unsigned samples, in explicit VR, before the
/// pixel data (`extra` goes between the series UID and the image description).
fn image_header(extra: &[u8]) -> Vec<u8> {
    let mut d = explicit((0x0020, 0x000E), b"UI", b"1.2.3.5");
    d.extend(extra);
    d.extend(explicit((0x0028, 0x0002), b"US", &us(1)));
    d.extend(explicit((0x0028, 0x0004), b"CS", b"MONOCHROME2"));
    d.extend(explicit((0x0028, 0x0010), b"US", &us(2)));
    d.extend(explicit((0x0028, 0x0011), b"US", &us(3)));
    d.extend(explicit((0x0028, 0x0100), b"US", &us(16)));
    d.extend(explicit((0x0028, 0x0101), b"US", &us(16)));
    d.extend(explicit((0x0028, 0x0102), b"US", &us(15)));
    d.extend(explicit((0x0028, 0x0103), b"US", &us(0)));
    d
}

/// The six samples of the slice, as native pixel data.
fn pixels() -> Vec<u8> {
    [1u16, 2, 3, 4, 5, 6]
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect()
}

/// The same image in implicit VR (the pixel data element after it), `name_len` the declared
/// length of the patient's name.
fn implicit_image(name_len: u32) -> Vec<u8> {
    let mut d = implicit_len((0x0010, 0x0010), name_len, b"DOE^JOHN");
    d.extend(implicit_len((0x0020, 0x000E), 8, b"1.2.3.5\0"));
    for (e, v) in [
        (0x0002, 1),
        (0x0010, 2),
        (0x0011, 3),
        (0x0100, 16),
        (0x0101, 16),
        (0x0102, 15),
        (0x0103, 0),
    ] {
        d.extend(implicit_len((0x0028, e), 2, &us(v)));
    }
    d.extend(implicit_len((0x0028, 0x0004), 12, b"MONOCHROME2 "));
    d.extend(implicit_len((0x7FE0, 0x0010), 12, &pixels()));
    d
}

fn deflate(data: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::DeflateEncoder::new(Vec::new(), flate2::Compression::best());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

/// A sequence of undefined length holding one item of undefined length holding `inner`.
fn sequence(inner: &[u8]) -> Vec<u8> {
    let mut s = explicit_len((0x0008, 0x1140), b"SQ", u32::MAX, &[]);
    s.extend(implicit_len((0xFFFE, 0xE000), u32::MAX, inner));
    s.extend(implicit_len((0xFFFE, 0xE00D), 0, &[]));
    s.extend(implicit_len((0xFFFE, 0xE0DD), 0, &[]));
    s
}

/// Each case's file with an honest length (`false`) or the hostile one (`true`).
fn case(name: &str, hostile: bool) -> Vec<u8> {
    let len = |honest: u32| if hostile { HUGE } else { honest };
    let native = |d: Vec<u8>| [d, explicit((0x7FE0, 0x0010), b"OW", &pixels())].concat();
    match name {
        "meta_group" => file(
            EXPLICIT_LE,
            hostile.then_some(HUGE),
            &native(image_header(&[])),
        ),
        "top_level" => file(
            EXPLICIT_LE,
            None,
            &native(image_header(&explicit_len(
                (0x0020, 0x4000),
                b"UT",
                len(4),
                b"note",
            ))),
        ),
        "in_sequence" => file(
            EXPLICIT_LE,
            None,
            &native(
                [
                    sequence(&explicit_len((0x0008, 0x1155), b"UN", len(4), b"1.2\0")),
                    image_header(&[]),
                ]
                .concat(),
            ),
        ),
        "implicit_vr" => file(IMPLICIT_LE, None, &implicit_image(len(8))),
        "deflated" => file(
            DEFLATED,
            None,
            &deflate(&native(image_header(&explicit_len(
                (0x0020, 0x4000),
                b"UT",
                len(4),
                b"note",
            )))),
        ),
        "native_pixels" => file(
            EXPLICIT_LE,
            None,
            &[
                image_header(&[]),
                explicit_len((0x7FE0, 0x0010), b"OW", len(12), &pixels()),
            ]
            .concat(),
        ),
        "fragment" => {
            // Encapsulated: an empty offset table, then one fragment (not valid JPEG, so the
            // honest file fails in the decoder, after the check).
            let mut d = image_header(&[]);
            d.extend(explicit_len((0x7FE0, 0x0010), b"OB", u32::MAX, &[]));
            d.extend(implicit_len((0xFFFE, 0xE000), 0, &[]));
            d.extend(implicit_len(
                (0xFFFE, 0xE000),
                len(4),
                &[0xFF, 0xD8, 0xFF, 0xD9],
            ));
            d.extend(implicit_len((0xFFFE, 0xE0DD), 0, &[]));
            file(JPEG_BASELINE, None, &d)
        }
        _ => unreachable!("{name}"),
    }
}

#[test]
fn values_declared_longer_than_the_file_are_refused_before_they_are_allocated() {
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ffp-io-dicom-lengths");
    let names = [
        "meta_group",
        "top_level",
        "in_sequence",
        "implicit_vr",
        "deflated",
        "native_pixels",
        "fragment",
    ];
    for name in names {
        for hostile in [false, true] {
            // Each file alone in its folder: a `.dcm` opens the series of its folder.
            let dir = root.join(format!(
                "{name}_{}",
                if hostile { "hostile" } else { "honest" }
            ));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            let path = dir.join("slice.dcm");
            std::fs::write(&path, case(name, hostile)).unwrap();
            let (got, peak) = peak_during(|| {
                read_volume(&path, &ReadOptions::default(), &ffp_core::Control::none())
            });
            match (hostile, got) {
                (false, Ok(v)) => {
                    assert_eq!(v.volume.dims().get(), [3, 2, 1], "{name}");
                    assert_eq!(v.volume.data(), &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], "{name}");
                }
                // The fragment is no JPEG: the honest file passes the check and fails to decode.
                (false, Err(e)) if name == "fragment" => {
                    assert!(!e.to_string().contains("declares"), "{name}: {e}");
                }
                (false, Err(e)) => panic!("{name}: the honest file fails: {e}"),
                (true, Ok(_)) => panic!("{name}: the hostile file was read"),
                (true, Err(e)) => {
                    let msg = e.to_string();
                    assert!(
                        peak < 1 << 20,
                        "{name}: {peak} bytes allocated before refusing: {msg}"
                    );
                    assert!(matches!(e, IoError::BadFile { .. }), "{name}: {msg}");
                    assert!(msg.contains(&HUGE.to_string()), "{name}: {msg}");
                    assert!(!msg.contains('\n'), "{name}: {msg}");
                    println!("{name}: refused with {peak} bytes allocated: {msg}");
                }
            }
        }
    }
}
