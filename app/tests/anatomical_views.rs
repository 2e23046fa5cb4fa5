//! Anatomical views (`--view anterior|posterior|left|right|superior|inferior`): one anatomy stored
//! five ways by nibabel and pynrrd (RAS, LPS, LAS with its negative determinant, a sagittal PIR
//! with exchanged axes, LPS NRRD; `scripts/make_orientation_fixtures.py`) gives, for every view,
//! the ray-cast sum the fixture script computed from the RAS array by CONVENTIONS.md's formulas
//! alone, value for value, and so the same image bit for bit whatever the storage. Even sizes
//! make a storage that only reversed an axis miss by a voxel.

// Test helpers panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};

use common::{ffp, scratch};

use serde_json::Value;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/fixtures/orientation")
}

fn manifest() -> Value {
    let text = std::fs::read_to_string(fixtures().join("orientation_manifest.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// The float32 pixels at the end of a `.npy` of `count` values.
fn npy_values(path: &Path, count: usize) -> Vec<f32> {
    let bytes = std::fs::read(path).unwrap();
    bytes[bytes.len() - 4 * count..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn file(name: &str) -> String {
    fixtures().join(name).to_string_lossy().into_owned()
}

/// Renders `input` at `--view view` with `method` on the manifest's lattice; returns the JSON.
fn render(dir: &Path, input: &str, view: &str, method: &str, pixel: &str, out: &str) -> Value {
    let args = [
        "render", input, "--view", view, "--method", method, "--size", "8x10", "--pixel", pixel,
        "-o", out, "--json",
    ];
    let (code, stdout, stderr) = ffp(dir, &args);
    assert_eq!(code, 0, "{args:?}: {stderr}");
    serde_json::from_str(stdout.trim()).unwrap()
}

#[test]
fn every_storage_gives_the_conventions_image_of_every_view() {
    let dir = scratch("anatomy-views");
    let m = manifest();
    let views = m["views"].as_object().unwrap();
    for entry in m["files"].as_array().unwrap() {
        let name = entry["file"].as_str().unwrap();
        let storage = entry["storage"].as_str().unwrap();
        for (view, want) in views {
            let p: Vec<f64> = want["pixel"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            let pixel = format!("{}x{}", p[0], p[1]);
            let report = render(&dir, &file(name), view, "sum", &pixel, "sum.npy");
            assert_eq!(report["view"]["name"], view.as_str());
            assert_eq!(report["view"]["stored"], storage, "{name}");
            let expected: Vec<f32> = want["sum"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() as f32)
                .collect();
            let got = npy_values(&dir.join("sum.npy"), expected.len());
            // Sums of a few integers times 1, 1.5 or 2 mm are exact in float32: no tolerance.
            assert_eq!(got, expected, "{name} --view {view}");
        }
    }
}

#[test]
fn the_fourier_projection_and_mip_are_the_same_bits_for_every_storage() {
    let dir = scratch("anatomy-bits");
    let m = manifest();
    for method in ["ffp", "mip"] {
        let mut first: Option<Vec<u8>> = None;
        for entry in m["files"].as_array().unwrap() {
            let name = entry["file"].as_str().unwrap();
            let report = render(&dir, &file(name), "anterior", method, "1x2", "out.npy");
            let letters = &report["view"]["letters"];
            assert_eq!(
                [
                    &letters["left"],
                    &letters["right"],
                    &letters["top"],
                    &letters["bottom"]
                ],
                ["R", "L", "S", "I"],
                "{report}"
            );
            let bytes = std::fs::read(dir.join("out.npy")).unwrap();
            match &first {
                None => first = Some(bytes),
                Some(f) => assert!(f == &bytes, "{method}: {name} differs from ras.nii.gz"),
            }
        }
    }
}

#[test]
fn a_cine_from_an_anatomical_view_turns_the_patient_about_the_vertical() {
    let dir = scratch("anatomy-cine");
    let input = file("lps.nii.gz");
    let args = [
        "cine", &input, "--view", "anterior", "--frames", "4", "--method", "sum", "--size", "8x10",
        "--pixel", "1x2", "-o", "cine.npy", "--json",
    ];
    let (code, stdout, stderr) = ffp(&dir, &args);
    assert_eq!(code, 0, "{stderr}");
    let report: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(report["axis"], "vertical");
    let frames = npy_values(&dir.join("cine.npy"), 4 * 80);
    for (k, view) in ["anterior", "left", "posterior", "right"]
        .iter()
        .enumerate()
    {
        render(&dir, &input, view, "sum", "1x2", "one.npy");
        let one = npy_values(&dir.join("one.npy"), 80);
        assert_eq!(
            &frames[k * 80..(k + 1) * 80],
            &one[..],
            "frame {k} is the {view} view"
        );
    }
}

#[test]
fn info_names_the_storage_and_bad_combinations_are_refused() {
    let dir = scratch("anatomy-info");
    for (name, code) in [
        ("las.nii.gz", "LAS"),
        ("pir.nii.gz", "PIR"),
        ("lps.nrrd", "LPS"),
    ] {
        let (status, stdout, stderr) = ffp(&dir, &["info", &file(name), "--json"]);
        assert_eq!(status, 0, "{stderr}");
        let info: Value = serde_json::from_str(stdout.trim()).unwrap();
        assert_eq!(info["storage"], code, "{name}");
    }
    let (_, stdout, _) = ffp(&dir, &["info", "phantom:blobs:8", "--json"]);
    let info: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert!(info["storage"].is_null());

    let input = file("ras.nii.gz");
    let (code, _, stderr) = ffp(
        &dir,
        &[
            "render", &input, "--view", "anterior", "--rot", "1,2,3", "-o", "x.npy",
        ],
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--rot"), "{stderr}");
    let (code, _, stderr) = ffp(
        &dir,
        &[
            "cine", &input, "--view", "left", "--axis", "1", "-o", "x.npy",
        ],
    );
    assert_eq!(code, 2, "{stderr}");
    let (code, _, stderr) = ffp(
        &dir,
        &["render", &input, "--view", "lateral", "-o", "x.npy"],
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("anterior"), "{stderr}");
    // A phantom has no orientation: its array axes are taken as RAS, and stderr says so.
    let (code, stdout, stderr) = ffp(
        &dir,
        &[
            "render",
            "phantom:blobs:16",
            "--view",
            "anterior",
            "-o",
            "p.npy",
            "--json",
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("no patient orientation"), "{stderr}");
    let report: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert!(report["view"]["letters"].is_null(), "{report}");
    assert!(!dir.join("x.npy").exists());
}
