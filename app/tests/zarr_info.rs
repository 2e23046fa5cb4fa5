//! `ffp info` and `ffp render` on an OME-Zarr store: the levels from the metadata, the level the
//! memory budget picks, `--level`, and one-line errors.

// Test helpers panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

fn store() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/data/fixtures/zarr_v05_sharded_u8.zarr")
        .display()
        .to_string()
}

/// Runs `ffp` with a memory budget: (exit code, stdout, stderr).
fn ffp(args: &[&str], memory: &str) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_ffp"))
        .args(args)
        .env("FFP_MEMORY_LIMIT", memory)
        .output()
        .expect("run ffp");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn info_lists_the_levels_and_reads_the_one_the_budget_allows() {
    // 900 bytes: level 0 (5x6x7 f32 and two decoded 144-byte shards) does not fit, level 1 does.
    let (code, out, err) = ffp(&["info", &store(), "--json"], "900");
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in ["dims", "spacing", "dtype", "min", "max", "nan_count"] {
        assert!(v.get(key).is_some(), "no {key} in {v}");
    }
    assert_eq!(v["dims"], serde_json::json!([3, 3, 4]));
    assert_eq!(v["zarr"]["level"], 1);
    assert_eq!(v["zarr"]["levels"].as_array().unwrap().len(), 3);
    assert_eq!(
        v["zarr"]["levels"][0]["shape"],
        serde_json::json!([7, 6, 5])
    );
    let notes = v["notes"].as_array().unwrap();
    assert!(
        notes
            .iter()
            .any(|n| n.as_str().unwrap().starts_with("level 1 of 3")),
        "{notes:?}"
    );
    // The text form prints the levels (the chosen one starred) before what the read found.
    let (code, out, _) = ffp(&["info", &store(), "--level", "2"], "1G");
    assert_eq!(code, 0);
    let starred = out.find("level 2    * 2x2x2 voxels").expect(&out);
    assert!(
        starred < out.find("dims       2 x 2 x 2").expect(&out),
        "{out}"
    );
    assert!(out.contains("0.0005 x 0.0005 x 0.003 mm"), "{out}");
}

#[test]
fn a_level_the_store_lacks_or_over_the_budget_is_one_line() {
    let (code, out, err) = ffp(&["info", &store(), "--level", "9"], "1G");
    assert_eq!((code, out.as_str()), (1, ""), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("level 9 does not exist: the store has 3 levels (0 to 2)"),
        "{err}"
    );
    let (code, _, err) = ffp(&["info", &store(), "--level", "0"], "900");
    assert_eq!(code, 1);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("level 0 of 3") && err.contains("1128 bytes"),
        "{err}"
    );
}

#[test]
fn render_takes_the_level() {
    let dir = std::env::temp_dir().join(format!("ffp-zarr-render-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("mip.npy");
    let (code, _, err) = ffp(
        &[
            "render",
            &store(),
            "--level",
            "2",
            "--method",
            "mip",
            "-o",
            &out.display().to_string(),
        ],
        "1G",
    );
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::metadata(&out).unwrap().len() > 128);
    let _ = std::fs::remove_dir_all(&dir);
}
