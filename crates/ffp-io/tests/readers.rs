//! Readers against the crate's own writer, raw options, progress, and (where present) real scans.

// Test helpers outside #[test] functions panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use ffp_core::{Dims, Spacing, Volume};
use ffp_io::{DataType, Endian, IoError, RawOptions, ReadOptions, read_volume, write_volume};

fn out(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ffp-io-readers");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn test_volume() -> Volume<f32> {
    let dims = Dims::new([7, 5, 3]).unwrap();
    Volume::from_fn(dims, Spacing::new([0.5, 2.0, 3.0]).unwrap(), |i| {
        if i == [1, 1, 1] {
            f32::NAN
        } else {
            (i[0] + 10 * i[1] + 100 * i[2]) as f32 - 50.0
        }
    })
    .unwrap()
}

#[test]
fn nifti_round_trip_keeps_values_spacing_and_origin() {
    let vol = test_volume();
    for name in ["rt.nii", "rt.nii.gz"] {
        let path = out(name);
        write_volume(&path, &vol).unwrap();
        let back = read_volume(&path, &ReadOptions::default(), &ffp_core::Control::none()).unwrap();
        assert_eq!(back.format, "NIfTI-1");
        assert_eq!(back.source_dtype, DataType::F32);
        assert_eq!(back.volume.dims(), vol.dims());
        assert_eq!(back.volume.spacing(), vol.spacing());
        // NaN (missing) survives; everything else is bit-identical.
        for (a, b) in back.volume.data().iter().zip(vol.data()) {
            assert!(a.to_bits() == b.to_bits(), "{a} vs {b}");
        }
        // The affine maps voxel floor(n/2) = (3, 2, 1) to 0 mm.
        let m = back.orientation.unwrap();
        let centre = [3.0, 2.0, 1.0];
        for row in m.iter().take(3) {
            let x: f64 = (0..3).map(|c| row[c] * centre[c]).sum::<f64>() + row[3];
            assert_eq!(x, 0.0);
        }
    }
}

#[test]
fn progress_runs_from_zero_to_one() {
    let path = out("progress.nii.gz");
    write_volume(&path, &test_volume()).unwrap();
    let seen = std::sync::Arc::new(Mutex::new(Vec::new()));
    let control = ffp_core::Control::with_progress({
        let seen = std::sync::Arc::clone(&seen);
        move |f| seen.lock().unwrap().push(f)
    });
    read_volume(&path, &ReadOptions::default(), &control).unwrap();
    let seen = seen.lock().unwrap().clone();
    assert_eq!(seen.first(), Some(&0.0));
    assert_eq!(seen.last(), Some(&1.0));
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
    // A cancelled read stops at its first chunk with an error naming the file, not a volume.
    control.cancel();
    let err = read_volume(&path, &ReadOptions::default(), &control).unwrap_err();
    assert!(matches!(err, IoError::Cancelled { .. }), "{err}");
    assert!(err.to_string().contains("progress.nii.gz"), "{err}");
}

#[test]
fn raw_with_options() {
    let path = out("vol.raw");
    let values: Vec<u16> = (0..24).map(|k| k * 1000).collect();
    let mut bytes = vec![0xAB; 16]; // a header to skip
    bytes.extend(values.iter().flat_map(|v| v.to_be_bytes()));
    std::fs::write(&path, &bytes).unwrap();
    let raw = RawOptions {
        dims: [4, 3, 2],
        dtype: DataType::U16,
        spacing_mm: [1.0, 1.0, 2.5],
        endian: Endian::Big,
        header_bytes: 16,
    };
    let opts = ReadOptions {
        raw: Some(raw),
        ..ReadOptions::default()
    };
    let v = read_volume(&path, &opts, &ffp_core::Control::none()).unwrap();
    assert_eq!(v.volume.at([3, 2, 1]), 23000.0);
    assert_eq!(v.volume.spacing().mm(), [1.0, 1.0, 2.5]);
    assert_eq!(v.orientation, None);

    // Dimensions that need more bytes than the file has are refused before allocating.
    let too_big = ReadOptions {
        raw: Some(RawOptions {
            dims: [4, 3, 3],
            ..raw
        }),
        ..ReadOptions::default()
    };
    let err = read_volume(&path, &too_big, &ffp_core::Control::none()).unwrap_err();
    assert!(matches!(err, IoError::BadFile { .. }), "{err}");
    let zero = ReadOptions {
        raw: Some(RawOptions {
            dims: [0, 3, 3],
            ..raw
        }),
        ..ReadOptions::default()
    };
    let err = read_volume(&path, &zero, &ffp_core::Control::none()).unwrap_err();
    assert!(matches!(err, IoError::BadArgument { .. }), "{err}");
    // Without options a .raw file cannot be read, and the message says what is missing.
    let err = read_volume(&path, &ReadOptions::default(), &ffp_core::Control::none()).unwrap_err();
    assert!(err.to_string().contains("dimensions"), "{err}");
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    let err = read_volume(
        Path::new("/nonexistent/x.nii"),
        &ReadOptions::default(),
        &ffp_core::Control::none(),
    )
    .unwrap_err();
    assert!(matches!(err, IoError::Io { .. }), "{err}");
    assert!(
        err.to_string()
            .starts_with("/nonexistent/x.nii: cannot open"),
        "{err}"
    );
}

#[test]
fn sniffs_format_without_extension() {
    let path = out("noext.nii");
    write_volume(&path, &test_volume()).unwrap();
    let renamed = out("noext_volume");
    std::fs::copy(&path, &renamed).unwrap();
    let v = read_volume(
        &renamed,
        &ReadOptions::default(),
        &ffp_core::Control::none(),
    )
    .unwrap();
    assert_eq!(v.volume.dims(), test_volume().dims());
}

/// Real scans exist on the development machine only; elsewhere this test says so and passes.
#[test]
fn real_scans_if_present() {
    let dir = Path::new("/work/shared/data");
    let Ok(entries) = std::fs::read_dir(dir) else {
        eprintln!("skipped: {} not present", dir.display());
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if !path.to_string_lossy().ends_with(".nii.gz") {
            continue;
        }
        let v = read_volume(&path, &ReadOptions::default(), &ffp_core::Control::none()).unwrap();
        let stats = v.volume.stats();
        eprintln!(
            "{}: {} {:?} mm {} min {} max {} notes {:?}",
            path.display(),
            v.volume.dims(),
            v.volume.spacing().mm(),
            v.source_dtype,
            stats.min,
            stats.max,
            v.notes
        );
        assert!(v.volume.dims().len() > 1000);
        assert!(stats.max > stats.min);
        assert!(v.orientation.is_some());
    }
}

#[cfg(feature = "dicom")]
#[test]
fn one_dicom_file_opens_its_series() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/fixtures/dicom_ct");
    let v = read_volume(
        &dir.join("OTHER1"),
        &ReadOptions::default(),
        &ffp_core::Control::none(),
    )
    .unwrap();
    // OTHER1 belongs to the 2-slice scout, not to the larger series beside it.
    assert_eq!(v.volume.dims().get(), [3, 3, 2]);
    assert!(v.notes[0].contains("whole series"), "{:?}", v.notes);
    let uid = v.notes[0].split_whitespace().nth(4).unwrap().to_owned();
    let opts = ReadOptions {
        series: Some(uid),
        ..ReadOptions::default()
    };
    assert_eq!(
        read_volume(&dir, &opts, &ffp_core::Control::none())
            .unwrap()
            .volume
            .dims()
            .get(),
        [3, 3, 2]
    );
    let opts = ReadOptions {
        series: Some("1.2.3".to_owned()),
        ..ReadOptions::default()
    };
    let err = read_volume(&dir, &opts, &ffp_core::Control::none()).unwrap_err();
    assert!(err.to_string().contains("no series 1.2.3"), "{err}");
}

/// JPEG-LS is opt-in (CharLS is C++): a build without it refuses such a series in one line that
/// says how to get it, and never reads it as something else.
#[cfg(all(feature = "dicom", not(feature = "dicom-jpegls")))]
#[test]
fn jpeg_ls_without_its_feature_says_how_to_get_it() {
    let dir =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/fixtures/dicom_jpegls");
    let err = read_volume(&dir, &ReadOptions::default(), &ffp_core::Control::none()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, ffp_io::IoError::Unsupported { .. }), "{msg}");
    assert!(
        msg.contains("JPEG-LS") && msg.contains("--features dicom-jpegls") && !msg.contains('\n'),
        "{msg}"
    );
}
