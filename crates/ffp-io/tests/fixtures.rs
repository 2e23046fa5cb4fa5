//! Files written by independent tools (nibabel, pynrrd, SimpleITK, pydicom; see
//! `scripts/make_io_fixtures.py`; DCMTK and GDCM for the compressed DICOM series, see
//! `scripts/make_dicom_fixtures.py`; tifffile, see `scripts/make_tiff_fixtures.py`; zarr-python
//! and ome-zarr-py, see `scripts/make_zarr_fixtures.py`) read back with what those tools say
//! about them in the manifests of `tests/data/fixtures/` (`manifest.json`, `dicom_manifest.json`,
//! `tiff_manifest.json`, `zarr_manifest.json`): dimensions, spacing, sample type, every value,
//! orientation, notes, and for OME-Zarr the level read. An entry may name its `file` (several
//! entries read one file with different `options`: channel, time point, series, level, memory
//! budget in bytes).

// Test helpers outside #[test] functions panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use ffp_io::{ReadOptions, read_volume};
use serde_json::Value;

/// Spacing and affines pass through `f32` in NIfTI-1 headers, so they agree with the tools'
/// `f64` values to the `f32` rounding, a relative `2^-24`; 1e-6 leaves room for the products in
/// the quaternion form.
const GEOMETRY_TOL: f64 = 1e-6;

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/fixtures")
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= GEOMETRY_TOL * (1.0 + a.abs().max(b.abs()))
}

/// The entries of the manifests `files`, a later one's replacing an earlier one's of the same
/// name (`dicom_manifest.json`'s `dicom_gap`: the series with a missing slice, which the reader
/// now resamples).
fn manifest(files: &[&str]) -> serde_json::Map<String, Value> {
    let read = |name: &str| -> serde_json::Map<String, Value> {
        let text = std::fs::read_to_string(fixtures().join(name)).unwrap();
        let v: Value = serde_json::from_str(&text).unwrap();
        v.as_object().unwrap().clone()
    };
    let mut entries = serde_json::Map::new();
    for f in files {
        entries.extend(read(f));
    }
    entries
}

/// The read options of an entry: its `options` (channel, time, series), else the defaults.
fn options(want: &Value) -> ReadOptions {
    let o = &want["options"];
    let index = |k: &str| o.get(k).and_then(Value::as_u64).map(|v| v as usize);
    let mut limits = ffp_core::Limits::system();
    if let Some(bytes) = o.get("memory").and_then(Value::as_u64) {
        limits = limits.with_memory(bytes);
    }
    ReadOptions {
        channel: index("channel"),
        time: index("time"),
        level: index("level"),
        series: o.get("series").and_then(Value::as_str).map(str::to_owned),
        limits,
        ..ReadOptions::default()
    }
}

#[test]
fn every_fixture_matches_its_writer() {
    check(&["manifest.json", "dicom_manifest.json"], 30);
}

#[test]
fn every_tiff_fixture_matches_tifffile() {
    check(&["tiff_manifest.json"], 20);
}

#[test]
fn every_zarr_fixture_matches_zarr_python() {
    check(&["zarr_manifest.json"], 13);
    // The level each entry reads, as the metadata alone (no chunk read) tells.
    for (name, want) in &manifest(&["zarr_manifest.json"]) {
        let path = fixtures().join(want["file"].as_str().unwrap());
        let info = ffp_io::zarr::describe(&path, &options(want)).unwrap();
        assert_eq!(
            info.level as u64,
            want["level"].as_u64().unwrap(),
            "{name}: {:?}",
            info.notes
        );
        let level = &info.levels[info.level];
        let dims: Vec<u64> = level.dims.iter().map(|&d| d as u64).collect();
        let want_dims: Vec<u64> = want["dims"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d.as_u64().unwrap())
            .collect();
        assert_eq!(dims, want_dims, "{name}");
        assert_eq!(info.dtype.name(), want["dtype"].as_str().unwrap(), "{name}");
    }
}

fn check(files: &[&str], at_least: usize) {
    let entries = manifest(files);
    assert!(
        entries.len() >= at_least,
        "{files:?} have {} entries",
        entries.len()
    );
    let entries = &entries;
    let mut failures = Vec::new();
    for (name, want) in entries {
        if name.starts_with("dicom") && !cfg!(feature = "dicom")
            || name.contains("jpegls") && !cfg!(feature = "dicom-jpegls")
        {
            continue;
        }
        let path = fixtures().join(want["file"].as_str().unwrap_or(name));
        let read = read_volume(&path, &options(want), &ffp_core::Control::none());
        // A valid file the reader cannot decode (dicom_jpeg_extended: 12-bit JPEG) must say why.
        if let Some(expect) = want.get("expect_error").filter(|e| !e.is_null()) {
            let (kind, contains) = (
                expect["kind"].as_str(),
                expect["contains"].as_str().unwrap(),
            );
            match read {
                Err(e @ ffp_io::IoError::Unsupported { .. })
                    if kind == Some("unsupported") && e.to_string().contains(contains) => {}
                other => failures.push(format!("{name}: {other:?}, want {expect}")),
            }
            continue;
        }
        let got = match read {
            Ok(v) => v,
            Err(e) => {
                failures.push(format!("{name}: {e}"));
                continue;
            }
        };
        let dims: Vec<usize> = want["dims"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d.as_u64().unwrap() as usize)
            .collect();
        if got.volume.dims().get().to_vec() != dims {
            failures.push(format!("{name}: dims {} want {dims:?}", got.volume.dims()));
        }
        let spacing: Vec<f64> = want["spacing"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d.as_f64().unwrap())
            .collect();
        if !got
            .volume
            .spacing()
            .mm()
            .iter()
            .zip(&spacing)
            .all(|(a, b)| close(*a, *b))
        {
            failures.push(format!(
                "{name}: spacing {:?} want {spacing:?}",
                got.volume.spacing().mm()
            ));
        }
        if got.source_dtype.name() != want["dtype"].as_str().unwrap() {
            failures.push(format!(
                "{name}: dtype {} want {}",
                got.source_dtype, want["dtype"]
            ));
        }
        let values: Vec<f64> = want["values"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d.as_f64().unwrap())
            .collect();
        // The fixtures' values are small integers and halves, exact in f32, except where the
        // manifest gives a tolerance: for lossy codecs, what two conforming decoders may differ
        // by, against the values the writer's own decoder gave (`values_reference`); for
        // resampled series, the f32 rounding of the interpolation.
        let tol = want
            .get("values_tol")
            .and_then(Value::as_f64)
            .unwrap_or(0.0);
        if values.len() != got.volume.data().len() {
            failures.push(format!(
                "{name}: {} values, want {}",
                got.volume.data().len(),
                values.len()
            ));
        }
        let worst = got
            .volume
            .data()
            .iter()
            .zip(&values)
            .enumerate()
            .map(|(k, (a, b))| (k, f64::from(*a), *b, (f64::from(*a) - b).abs()))
            .max_by(|x, y| x.3.total_cmp(&y.3));
        if let Some((k, a, b, err)) = worst
            && err > tol
        {
            failures.push(format!(
                "{name}: value {k} is {a}, want {b} (worst of all; tolerance {tol})"
            ));
        }
        match (&want["orientation"], got.orientation) {
            (Value::Null, None) => {}
            (Value::Array(rows), Some(m)) => {
                for (r, row) in rows.iter().enumerate() {
                    for (c, x) in row.as_array().unwrap().iter().enumerate() {
                        if !close(m[r][c], x.as_f64().unwrap()) {
                            failures.push(format!("{name}: orientation {m:?} want {rows:?}"));
                        }
                    }
                }
            }
            (w, g) => failures.push(format!("{name}: orientation {g:?} want {w}")),
        }
        for note in want["notes_contain"].as_array().unwrap() {
            let note = note.as_str().unwrap();
            if !got.notes.iter().any(|n| n.contains(note)) {
                failures.push(format!(
                    "{name}: no note containing '{note}' in {:?}",
                    got.notes
                ));
            }
        }
    }
    failures.dedup();
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
