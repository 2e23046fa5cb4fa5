//! A compressed file whose header declares more than its bytes can inflate to is refused before
//! anything is inflated or allocated, and one that could hold its data only at a ratio real
//! volumes seldom reach is verified before its samples are allocated. A counting allocator
//! watches the readers: gzip and zlib bombs (64 MiB of zeros in about 64 KiB) under headers
//! declaring 512^3 f32 (512 MiB) must be refused with well under a megabyte allocated, where a
//! reader that inflates into its sample buffer would grow it to 64 MiB before finding that the
//! data end early.
//!
//! One test in its own binary, so no other test allocates while it measures.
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

/// `n` bytes no deflate can shrink (xorshift64*), so a file can be made long enough to pass the
/// 1032:1 bound while it still holds far less than its header declares.
fn noise(n: usize) -> Vec<u8> {
    let mut x = 0x9E37_79B9_7F4A_7C15u64;
    (0..n)
        .map(|_| {
            x ^= x >> 12;
            x ^= x << 25;
            x ^= x >> 27;
            x.wrapping_mul(0x2545_F491_4F6C_DD1D).to_le_bytes()[7]
        })
        .collect()
}

fn compress(gzip: bool, data: &[u8]) -> Vec<u8> {
    let level = flate2::Compression::best();
    if gzip {
        let mut e = flate2::write::GzEncoder::new(Vec::new(), level);
        e.write_all(data).unwrap();
        e.finish().unwrap()
    } else {
        let mut e = flate2::write::ZlibEncoder::new(Vec::new(), level);
        e.write_all(data).unwrap();
        e.finish().unwrap()
    }
}

/// A NIfTI-1 header declaring `n`^3 float32 samples at `vox_offset` 352.
fn nifti_header(n: i16) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    h[..4].copy_from_slice(&348i32.to_le_bytes());
    for (k, d) in [3i16, n, n, n, 1, 1, 1, 1].iter().enumerate() {
        h[40 + 2 * k..42 + 2 * k].copy_from_slice(&d.to_le_bytes());
    }
    h[70..72].copy_from_slice(&16i16.to_le_bytes()); // float32
    h[72..74].copy_from_slice(&32i16.to_le_bytes());
    for k in 0..4 {
        h[76 + 4 * k..80 + 4 * k].copy_from_slice(&1f32.to_le_bytes());
    }
    h[108..112].copy_from_slice(&352f32.to_le_bytes());
    h[123] = 2; // mm
    h[344..348].copy_from_slice(b"n+1\0");
    h
}

#[test]
fn bombs_are_refused_before_their_samples_are_allocated() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ffp-io-memory-first");
    std::fs::create_dir_all(&dir).unwrap();
    let zeros = vec![0u8; 64 << 20];

    // 64 MiB of zeros then 600 KiB of noise: long enough for 1032:1 to allow 512 MiB, far above
    // 64:1, and 448 MiB short of the data.
    let mut long = zeros.clone();
    long.extend(noise(600 << 10));
    let nrrd_head =
        b"NRRD0004\ntype: float\ndimension: 3\nsizes: 512 512 512\nendian: little\nencoding: gzip\n\n";
    let mha_head =
        b"ObjectType = Image\nNDims = 3\nDimSize = 512 512 512\nElementType = MET_FLOAT\n\
                     CompressedData = True\nElementDataFile = LOCAL\n";
    let mut files = Vec::new();
    for (kind, data) in [("bomb", &zeros), ("short", &long)] {
        let mut nii = nifti_header(512);
        nii.extend_from_slice(data);
        files.push((format!("{kind}.nii.gz"), compress(true, &nii)));
        files.push((
            format!("{kind}.nrrd"),
            [nrrd_head.to_vec(), compress(true, data)].concat(),
        ));
        files.push((
            format!("{kind}.mha"),
            [mha_head.to_vec(), compress(false, data)].concat(),
        ));
    }
    drop(zeros);
    drop(long);

    for (name, bytes) in files {
        let path = dir.join(&name);
        std::fs::write(&path, &bytes).unwrap();
        assert!(bytes.len() < 2 << 20, "{name}: {} bytes", bytes.len());
        drop(bytes);
        let (got, peak) =
            peak_during(|| read_volume(&path, &ReadOptions::default(), &ffp_core::Control::none()));
        let e = got.unwrap_err();
        // Refused by the 1032:1 bound (bombs), by the verification pass (short), or, on a
        // machine with under 512 MiB free, by the memory check: each before the samples are
        // allocated, naming the bytes.
        assert!(
            matches!(e, IoError::BadFile { .. } | IoError::TooLarge { .. }),
            "{name}: {e}"
        );
        let msg = e.to_string();
        assert!(msg.contains("536870912"), "{name}: {msg}");
        assert!(
            peak < 1 << 20,
            "{name}: {peak} bytes allocated before refusing: {msg}"
        );
        println!("{name}: refused with {peak} bytes allocated: {msg}");
    }
}
