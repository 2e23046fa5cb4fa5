//! A compressed file whose header declares more than its bytes can inflate to is refused before
//! anything is inflated or allocated. A counting allocator watches the readers: a gzip or zlib
//! bomb (64 MiB of zeros in about 64 KiB) under a header declaring 512^3 f32 (512 MiB) must be
//! refused with well under a megabyte allocated, where a reader that inflates first would grow
//! its sample buffer to 64 MiB before finding that the data end early.
//!
//! One test in its own binary, so no other test allocates while it measures.
// The counting allocator needs `unsafe impl GlobalAlloc`; it only forwards to the system
// allocator and counts.
#![allow(unsafe_code)]
// Test helpers outside #[test] functions panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use ffp_io::{IoError, ReadOptions, read_volume};

struct Counting;

static NOW: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(bytes: usize) {
    let now = NOW.fetch_add(bytes, Ordering::Relaxed) + bytes;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

// SAFETY: every call is forwarded unchanged to the system allocator; the counters are atomics
// touched only after it returns.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract for `alloc` is passed on as is.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above, for `dealloc`.
        unsafe { System.dealloc(ptr, layout) };
        NOW.fetch_sub(layout.size(), Ordering::Relaxed);
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as above, for `alloc_zeroed`.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as above, for `realloc`.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            NOW.fetch_sub(layout.size(), Ordering::Relaxed);
            grew(new_size);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Bytes allocated at the peak of `f`, above what was live before it.
fn peak_during<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let before = NOW.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let out = f();
    (out, PEAK.load(Ordering::Relaxed) - before)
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
fn bombs_are_refused_before_inflating() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ffp-io-memory-first");
    std::fs::create_dir_all(&dir).unwrap();
    let zeros = vec![0u8; 64 << 20];

    let mut nii = nifti_header(512);
    nii.extend_from_slice(&zeros);
    let nii = compress(true, &nii);
    let nrrd = [
        b"NRRD0004\ntype: float\ndimension: 3\nsizes: 512 512 512\nendian: little\nencoding: gzip\n\n"
            .to_vec(),
        compress(true, &zeros),
    ]
    .concat();
    let mha = [
        b"ObjectType = Image\nNDims = 3\nDimSize = 512 512 512\nElementType = MET_FLOAT\n\
          CompressedData = True\nElementDataFile = LOCAL\n"
            .to_vec(),
        compress(false, &zeros),
    ]
    .concat();
    drop(zeros);

    for (name, bytes) in [("bomb.nii.gz", nii), ("bomb.nrrd", nrrd), ("bomb.mha", mha)] {
        let path = dir.join(name);
        std::fs::write(&path, &bytes).unwrap();
        assert!(bytes.len() < 1 << 20, "{name}: {} bytes", bytes.len());
        drop(bytes);
        let (got, peak) = peak_during(|| read_volume(&path, &ReadOptions::default(), &|_| {}));
        let e = got.unwrap_err();
        // Refused by the ratio (or, on a machine with under 512 MiB free, by the memory check):
        // either way before the data, naming the bytes.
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
