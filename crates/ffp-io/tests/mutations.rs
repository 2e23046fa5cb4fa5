//! A fuzzing substitute that runs on stable in every test run: each fixture, damaged in
//! deterministic pseudo-random ways (bytes flipped, header digits changed, cut short), must give
//! a consistent volume or an error, never a panic. The cargo-fuzz targets in `fuzz/` explore
//! further where nightly is available.

// Test helpers outside #[test] functions panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use ffp_io::{ReadOptions, read_volume};

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/fixtures")
}

/// xorshift64*: a fixed seed keeps the mutants the same on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn mutate(rng: &mut Rng, original: &[u8]) -> Vec<u8> {
    let mut b = original.to_vec();
    // Headers are at most the first 600 bytes here; damage there finds the parsing bugs.
    let span = b.len().min(600);
    match rng.below(4) {
        0 => {
            for _ in 0..=rng.below(4) {
                let k = rng.below(span);
                b[k] ^= 1 << rng.below(8);
            }
        }
        1 => {
            let k = rng.below(span);
            b[k] = [b'0', b'9', b'-', b' ', 0xff, 0, b'\n', b'('][rng.below(8)];
        }
        2 => b.truncate(rng.below(b.len())),
        _ => {
            let k = rng.below(span.saturating_sub(8));
            let v: [u8; 8] = rng.next().to_le_bytes();
            b[k..k + 8].copy_from_slice(&v);
        }
    }
    b
}

#[test]
fn damaged_fixtures_never_panic() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ffp-io-mutants");
    std::fs::create_dir_all(&dir).unwrap();
    // Detached data files must sit beside their mutated headers.
    // DICOM folders are left out: dicom-rs parses their files, and the fuzz targets cover ours.
    let files: Vec<_> = std::fs::read_dir(fixtures())
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_file())
        .collect();
    for entry in &files {
        let name = entry.file_name().to_string_lossy().into_owned();
        std::fs::copy(entry.path(), dir.join(&name)).unwrap();
    }
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut outcomes = [0usize; 2];
    for entry in &files {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.ends_with(".json") || name.ends_with(".raw") || name.ends_with(".img") {
            continue;
        }
        let original = std::fs::read(entry.path()).unwrap();
        for k in 0..150 {
            // A fresh name per mutant: rewriting one file in place makes ext4 flush it to disk
            // each time (auto_da_alloc), which turns a second of work into many.
            let target = dir.join(format!("mutant{k}_{name}"));
            std::fs::write(&target, mutate(&mut rng, &original)).unwrap();
            match read_volume(&target, &ReadOptions::default(), &ffp_core::Control::none()) {
                Ok(v) => {
                    assert_eq!(v.volume.data().len(), v.volume.dims().len());
                    outcomes[0] += 1;
                }
                Err(e) => {
                    assert!(!e.to_string().contains('\n'), "{e}");
                    outcomes[1] += 1;
                }
            }
            std::fs::remove_file(&target).unwrap();
        }
    }
    // Both outcomes occur, so the mutants are neither all harmless nor all fatal.
    assert!(outcomes[0] > 0 && outcomes[1] > 0, "{outcomes:?}");
}

/// dicom-rs parses the files; our series logic must stay panic-free whatever it returns.
#[cfg(feature = "dicom")]
#[test]
fn damaged_dicom_slices_never_panic() {
    let src = fixtures().join("dicom_ct");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ffp-io-dicom-mutants");
    std::fs::create_dir_all(&dir).unwrap();
    for entry in std::fs::read_dir(&src).unwrap().flatten() {
        if entry.file_name() != "IM0001" {
            std::fs::copy(entry.path(), dir.join(entry.file_name())).unwrap();
        }
    }
    let original = std::fs::read(src.join("IM0001")).unwrap();
    let mut rng = Rng(0x0DDB_1A5E_5BAD_5EED);
    for k in 0..100 {
        // A fresh name per mutant, as above (ext4 flushes files rewritten in place).
        let target = dir.join(format!("IM0001_{k}"));
        std::fs::write(&target, mutate(&mut rng, &original)).unwrap();
        match read_volume(&dir, &ReadOptions::default(), &ffp_core::Control::none()) {
            // A damaged slice still decodes, or fails, or drops out (its magic or series UID
            // damaged) with a note saying so; never silently.
            Ok(v) => assert!(
                v.volume.dims().get() == [6, 5, 4]
                    || v.notes
                        .iter()
                        .any(|n| n.contains("skipped") || n.contains("3 series")),
                "{} {:?}",
                v.volume.dims(),
                v.notes
            ),
            Err(e) => assert!(!e.to_string().contains('\n'), "{e}"),
        }
        std::fs::remove_file(&target).unwrap();
    }
}

/// The compressed and multi-frame fixtures, one slice (or the one multi-frame file) damaged:
/// never a panic, an error of one line, or a volume of finite values; and never slow (CharLS took
/// ten seconds over a JPEG-LS stream cut short, before the reader refused such streams).
#[cfg(feature = "dicom")]
#[test]
fn damaged_compressed_slices_never_panic() {
    let mut folders = vec![
        ("dicom_jpeg_baseline", "IM0001"),
        ("dicom_jpeg_lossless", "IM0001"),
        ("dicom_j2k", "IM0001"),
        ("dicom_j2k_lossy", "IM0001"),
        ("dicom_rle", "IM0001"),
        ("dicom_deflate", "IM0001"),
        ("dicom_enhanced_ct", "enhanced.dcm"),
    ];
    if cfg!(feature = "dicom-jpegls") {
        folders.extend([
            ("dicom_jpegls", "IM0001"),
            ("dicom_jpegls_near", "IM0001"),
            ("dicom_enhanced_jpegls", "enhanced.dcm"),
        ]);
    }
    let mut rng = Rng(0x5EED_0FC0_DEC5);
    let mut outcomes = [0usize; 2];
    for (folder, victim) in folders {
        let src = fixtures().join(folder);
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
            .join("ffp-io-compressed-mutants")
            .join(folder);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for entry in std::fs::read_dir(&src).unwrap().flatten() {
            if entry.file_name() != victim {
                std::fs::copy(entry.path(), dir.join(entry.file_name())).unwrap();
            }
        }
        let original = std::fs::read(src.join(victim)).unwrap();
        for k in 0..60 {
            let target = dir.join(format!("{victim}_{k}"));
            std::fs::write(&target, mutate(&mut rng, &original)).unwrap();
            let start = std::time::Instant::now();
            match read_volume(&dir, &ReadOptions::default(), &ffp_core::Control::none()) {
                Ok(v) => {
                    assert_eq!(v.volume.data().len(), v.volume.dims().len());
                    assert!(
                        v.volume.data().iter().all(|x| x.is_finite()),
                        "{folder} {k}"
                    );
                    outcomes[0] += 1;
                }
                Err(e) => {
                    assert!(!e.to_string().contains('\n'), "{e}");
                    outcomes[1] += 1;
                }
            }
            let seconds = start.elapsed().as_secs_f64();
            assert!(seconds < 2.0, "{folder} mutant {k} took {seconds:.1} s");
            std::fs::remove_file(&target).unwrap();
        }
    }
    assert!(outcomes[0] > 0 && outcomes[1] > 0, "{outcomes:?}");
}
