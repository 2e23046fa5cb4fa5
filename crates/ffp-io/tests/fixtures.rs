//! Files written by independent tools (nibabel, pynrrd, SimpleITK, pydicom; see
//! `scripts/make_io_fixtures.py`; tifffile, see `scripts/make_tiff_fixtures.py`) read back with
//! what those tools say about them in the manifests of `tests/data/fixtures/` (`manifest.json`,
//! `tiff_manifest.json`): dimensions, spacing, sample type, every value, orientation. An entry may
//! name its `file` (several entries read one file with different `options`: channel, time point,
//! series).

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

fn options(want: &Value) -> ReadOptions {
    let o = &want["options"];
    let index = |k: &str| o.get(k).and_then(Value::as_u64).map(|v| v as usize);
    ReadOptions {
        channel: index("channel"),
        time: index("time"),
        series: o.get("series").and_then(Value::as_str).map(str::to_owned),
        ..ReadOptions::default()
    }
}

#[test]
fn every_fixture_matches_its_writer() {
    check_manifest("manifest.json", 20);
}

#[test]
fn every_tiff_fixture_matches_tifffile() {
    check_manifest("tiff_manifest.json", 20);
}

fn check_manifest(file: &str, at_least: usize) {
    let text = std::fs::read_to_string(fixtures().join(file)).unwrap();
    let manifest: Value = serde_json::from_str(&text).unwrap();
    let entries = manifest.as_object().unwrap();
    assert!(
        entries.len() >= at_least,
        "{file} has {} entries",
        entries.len()
    );
    let mut failures = Vec::new();
    for (name, want) in entries {
        if name.starts_with("dicom") && !cfg!(feature = "dicom") {
            continue;
        }
        let path = fixtures().join(want["file"].as_str().unwrap_or(name));
        let got = match read_volume(&path, &options(want), &ffp_core::Control::none()) {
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
        // The fixtures' values are small integers and halves: exact in f32.
        if let Some((k, (a, b))) = got
            .volume
            .data()
            .iter()
            .zip(&values)
            .enumerate()
            .find(|(_, (a, b))| f64::from(**a) != **b)
        {
            failures.push(format!("{name}: value {k} is {a}, want {b}"));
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
