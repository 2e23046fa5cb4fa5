//! Outputs are atomic: a write that fails part way leaves the previous file byte for byte and no
//! temporary behind.
//!
//! The failure is real: a child process (this test binary again) writes every format over an
//! existing file under a small file-size limit (`ulimit -f`, i.e. `RLIMIT_FSIZE`, with SIGXFSZ
//! ignored so that `write` fails with EFBIG instead of killing the process), as a full disk or a
//! quota would stop it.

#![cfg(unix)]
// Test helpers outside #[test] functions panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use ffp_core::{Dims, Spacing, Volume};
use ffp_io::{ImageF32, ImageWriteOptions, PngDepth, WindowChoice};

/// Set in the child to the folder it writes in.
const CHILD_DIR: &str = "FFP_IO_ATOMIC_CHILD_DIR";
/// The limit in the child: 256 blocks of 512 bytes (128 KiB; 256 KiB where a shell counts
/// kibibytes). Every output below is larger than 1 MiB.
const LIMIT_BLOCKS: u32 = 256;

/// Pseudo-random values in [0, 1), so that no compressor gets under the limit.
fn noise(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        })
        .collect()
}

fn image(size: [usize; 2], seed: u64) -> ImageF32 {
    ImageF32::new(size, noise(size[0] * size[1], seed)).unwrap()
}

/// The outputs written over existing files: (file name, what to write).
#[allow(clippy::type_complexity)]
fn cases() -> Vec<(&'static str, Box<dyn Fn(&Path) -> ffp_io::Result<()>>)> {
    let opts = ImageWriteOptions::default();
    let png16 = ImageWriteOptions {
        png_depth: PngDepth::Sixteen,
        ..ImageWriteOptions::default()
    };
    let pct = ImageWriteOptions {
        window: WindowChoice::Percentiles(1.0, 99.0),
        ..ImageWriteOptions::default()
    };
    let big = image([1024, 512], 1);
    let frames: Vec<ImageF32> = (0..4).map(|k| image([512, 256], 10 + k)).collect();
    let volume = Volume::from_vec(
        Dims::new([128, 64, 64]).unwrap(),
        Spacing::isotropic_mm(1.0),
        noise(128 * 64 * 64, 3),
    )
    .unwrap();
    let (b1, b2, b3) = (big.clone(), big.clone(), big.clone());
    let (f1, f2, f3) = (frames.clone(), frames.clone(), frames);
    let (v1, v2, v3) = (volume.clone(), volume.clone(), volume);
    let (o1, o2) = (opts.clone(), opts.clone());
    vec![
        (
            "image.npy",
            Box::new(move |p: &Path| ffp_io::write_image(p, &b1, &o1).map(drop)),
        ),
        (
            "image.tiff",
            Box::new(move |p: &Path| ffp_io::write_image(p, &b2, &opts).map(drop)),
        ),
        (
            "image.png",
            Box::new(move |p: &Path| ffp_io::write_image(p, &b3, &png16).map(drop)),
        ),
        (
            "image.gif",
            Box::new(move |p: &Path| ffp_io::write_image(p, &big, &o2).map(drop)),
        ),
        (
            "stack.npy",
            Box::new(move |p: &Path| {
                ffp_io::write_stack(p, &f1, &ImageWriteOptions::default()).map(drop)
            }),
        ),
        (
            "stack.tif",
            Box::new(move |p: &Path| {
                ffp_io::write_stack(p, &f2, &ImageWriteOptions::default()).map(drop)
            }),
        ),
        (
            "stack.gif",
            Box::new(move |p: &Path| ffp_io::write_stack(p, &f3, &pct).map(drop)),
        ),
        (
            "volume.nii",
            Box::new(move |p: &Path| ffp_io::write_volume(p, &v1)),
        ),
        (
            "volume.nii.gz",
            Box::new(move |p: &Path| ffp_io::write_volume(p, &v2)),
        ),
        (
            "volume.npy",
            Box::new(move |p: &Path| ffp_io::write_volume(p, &v3)),
        ),
    ]
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn failed_writes_keep_the_previous_file_and_leave_no_temporary() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ffp-io-atomic");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // The previous files: small valid outputs of the same writers.
    let small = image([3, 2], 99);
    let small_volume = Volume::from_vec(
        Dims::new([2, 2, 2]).unwrap(),
        Spacing::isotropic_mm(1.0),
        noise(8, 5),
    )
    .unwrap();
    let mut before = Vec::new();
    for (name, _) in cases() {
        let path = dir.join(name);
        let opts = ImageWriteOptions::default();
        if name.starts_with("volume") {
            ffp_io::write_volume(&path, &small_volume).unwrap();
        } else if name.starts_with("stack") {
            ffp_io::write_stack(&path, &[small.clone(), small.clone()], &opts).unwrap();
        } else {
            ffp_io::write_image(&path, &small, &opts).unwrap();
        }
        before.push((path.clone(), std::fs::read(&path).unwrap()));
    }
    let exe = std::env::current_exe().unwrap();
    let out = Command::new("/bin/sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f {LIMIT_BLOCKS} && exec \"$0\" \"$@\""
        ))
        .arg(&exe)
        .args([
            "child_writes_under_a_file_size_limit",
            "--exact",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_DIR, &dir)
        .output()
        .unwrap();
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "child failed: {log}");
    assert!(
        log.contains("1 passed"),
        "the child test did not run: {log}"
    );
    for (path, bytes) in &before {
        assert!(
            std::fs::read(path).unwrap() == *bytes,
            "{} changed by a failed write: {log}",
            path.display()
        );
    }
    let mut expected: Vec<String> = cases().iter().map(|(n, _)| (*n).to_owned()).collect();
    expected.push("fits.npy".to_owned());
    expected.sort();
    assert_eq!(names(&dir), expected, "{log}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Runs in the child only: every case must fail with the file-size error, naming its target.
#[test]
fn child_writes_under_a_file_size_limit() {
    let Some(dir) = std::env::var_os(CHILD_DIR).map(PathBuf::from) else {
        return;
    };
    for (name, write) in cases() {
        let path = dir.join(name);
        let err = write(&path).expect_err(name);
        let text = err.to_string();
        println!("{name}: {text}");
        assert!(
            matches!(err, ffp_io::IoError::Io { .. }),
            "{name}: not a write error: {text}"
        );
        assert!(
            text.starts_with(&path.display().to_string()),
            "{name}: the error does not name the target: {text}"
        );
        assert!(text.contains("File too large"), "{name}: {text}");
        assert_eq!(text.lines().count(), 1, "{text}");
        assert!(
            !names(&dir).iter().any(|n| n.contains(".ffp-tmp-")),
            "{name}: a temporary was left: {:?}",
            names(&dir)
        );
    }
    // The limit stops only what exceeds it: a small file is still written.
    let fits = dir.join("fits.npy");
    ffp_io::write_image(&fits, &image([8, 8], 7), &ImageWriteOptions::default()).unwrap();
}
