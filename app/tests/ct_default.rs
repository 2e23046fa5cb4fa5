//! A CT's first picture: a file whose values look like Hounsfield units gets the
//! Hounsfield-to-attenuation mapping by default for the transparent projections (ffp, sum, mean),
//! said in `--json` and `ffp info`, and `--no-hu` turns it off. Checked against exact invariants:
//! the default on the HU file is bit for bit the explicit `--hu` (ffp), and the plain render of
//! the same voxels mapped beforehand (sum, mean); MIP keeps raw HU.

// Test helpers panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;

use common::{ffp, scratch};

use ffp_core::{Dims, Spacing, Volume};

/// A small head-like CT in HU: air -1000 inside the reconstruction circle, padding -3024
/// outside it, a soft-tissue ellipsoid (40 HU) with a bone shell (1000 HU) and an air pocket.
fn ct_values(n: [usize; 3]) -> Vec<f32> {
    let mut v = Vec::with_capacity(n[0] * n[1] * n[2]);
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let x = (i as f64 + 0.5) / n[0] as f64 * 2.0 - 1.0;
                let y = (j as f64 + 0.5) / n[1] as f64 * 2.0 - 1.0;
                let z = (k as f64 + 0.5) / n[2] as f64 * 2.0 - 1.0;
                let r = (x * x / 0.5 + y * y / 0.4 + z * z / 0.6).sqrt();
                let value = if x * x + y * y > 1.0 {
                    -3024.0
                } else if r < 0.2 {
                    -1000.0
                } else if r < 0.8 {
                    40.0
                } else if r < 1.0 {
                    1000.0
                } else {
                    -1000.0
                };
                v.push(value);
            }
        }
    }
    v
}

fn write(dir: &Path, name: &str, values: Vec<f32>, n: [usize; 3]) -> String {
    let vol = Volume::from_vec(
        Dims::new(n).unwrap(),
        Spacing::new([0.8, 0.8, 1.2]).unwrap(),
        values,
    )
    .unwrap();
    let path = dir.join(name);
    ffp_io::write_volume(&path, &vol).unwrap();
    path.to_string_lossy().into_owned()
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("{e}: {text}"))
}

fn render(dir: &Path, input: &str, out: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["render", input, "--rot", "20,10,0", "-o", out, "--json"];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = ffp(dir, &args);
    assert_eq!(code, 0, "{args:?}: {stderr}");
    json(&stdout)
}

#[test]
fn a_ct_is_mapped_for_transparent_methods_unless_told_not_to() {
    let dir = scratch("ct-default");
    let n = [24, 20, 16];
    let hu = ct_values(n);
    let mapped: Vec<f32> = hu
        .iter()
        .map(|&v| ((v + 1000.0) / 1000.0).max(0.0))
        .collect();
    let ct = write(&dir, "ct.nii", hu, n);
    let mu = write(&dir, "mu.nii", mapped, n);

    let (code, stdout, stderr) = ffp(&dir, &["info", &ct, "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let info = json(&stdout);
    assert_eq!(info["ct"]["is_ct"], true, "{info}");
    assert!(
        info["ct"]["why"]
            .as_str()
            .unwrap()
            .contains("at padding -3024"),
        "{info}"
    );
    let (_, stdout, _) = ffp(&dir, &["info", &mu, "--json"]);
    assert_eq!(json(&stdout)["ct"]["is_ct"], false);

    let read = |name: &str| std::fs::read(dir.join(name)).unwrap();
    for method in ["sum", "mean"] {
        let auto = render(&dir, &ct, "auto.npy", &["--method", method]);
        assert_eq!(auto["hu"]["on"], true, "{auto}");
        assert!(
            auto["hu"]["why"].as_str().unwrap().starts_with("a CT"),
            "{auto}"
        );
        let pre = render(&dir, &mu, "pre.npy", &["--method", method]);
        assert_eq!(pre["hu"]["on"], false, "{pre}");
        assert_eq!(
            read("auto.npy"),
            read("pre.npy"),
            "{method}: mapped by default"
        );
        let raw = render(&dir, &ct, "raw.npy", &["--method", method, "--no-hu"]);
        assert_eq!(raw["hu"]["why"], "turned off");
        assert_ne!(
            read("auto.npy"),
            read("raw.npy"),
            "{method}: --no-hu keeps HU"
        );
    }
    let auto = render(&dir, &ct, "auto.npy", &["--method", "ffp"]);
    assert_eq!(auto["hu"]["on"], true);
    let asked = render(&dir, &ct, "asked.npy", &["--method", "ffp", "--hu"]);
    assert_eq!(asked["hu"]["why"], "asked for");
    assert_eq!(
        read("auto.npy"),
        read("asked.npy"),
        "ffp: the default is --hu"
    );
    render(&dir, &ct, "raw.npy", &["--method", "ffp", "--no-hu"]);
    assert_ne!(read("auto.npy"), read("raw.npy"));

    // A MIP keeps HU; --hu with it, and --hu with --no-hu, are refused.
    let mip = render(&dir, &ct, "mip.npy", &["--method", "mip"]);
    assert_eq!(mip["hu"]["on"], false);
    // Raw HU: the bone's 1000 HU, not its attenuation 2.
    let max = mip["image"]["max"].as_f64().unwrap();
    assert!(max > 100.0 && max < 1000.01, "{mip}");
    let (code, _, stderr) = ffp(
        &dir,
        &["render", &ct, "--method", "mip", "--hu", "-o", "x.npy"],
    );
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("--hu applies to the transparent projections"),
        "{stderr}"
    );
    let (code, _, stderr) = ffp(&dir, &["render", &ct, "--hu", "--no-hu", "-o", "x.npy"]);
    assert_eq!(code, 2, "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
