//! The whole report in quick mode: every section runs, the files appear, the markdown has its parts.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test code

use ffp_report::{ReportOptions, run};

#[test]
fn quick_report_writes_markdown_plots_and_data() {
    let dir = std::env::temp_dir().join(format!("ffp-report-smoke-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("REPORT.md");
    let mut opts = ReportOptions::quick(&out);
    // A peers file that does not exist: the section says how to make one instead of failing.
    opts.peers = Some(dir.join("absent.json"));
    opts.fuzz = Some(dir.join("absent-fuzz.json"));
    let summary = run(&opts, &|_| {}).unwrap();
    let md = std::fs::read_to_string(&out).unwrap();
    for part in [
        "## 1. Error against run time",
        "## 2. Scaling with N",
        "## 3. Stability on stiff and extreme cases",
        "## 4. Speed",
        "## 5. Outside peers",
        "No peers file",
        "## 6. Guided fuzzing",
        "No fuzzing file",
        "## 7. Pixels coarser than the voxels",
        "band-limited sum vs ffp",
        "## 9. Depth cue and shading",
        "three-spectra error",
        "cued error",
        "cued / plain",
        "total run time",
        "Pareto",
    ] {
        assert!(md.contains(part), "missing {part:?}");
    }
    assert!(summary.files.iter().all(|f| f.exists()));
    assert!(dir.join("report/scaling-time.svg").exists());
    assert!(dir.join("report/tradeoff-shepp-logan-24.svg").exists());
    assert!(!summary.headlines.is_empty());
    for tag in ["plain", "depth", "shaded", "sum-depth", "sum-shaded"] {
        let png = dir.join(format!("report/cued-vessels-{tag}.png"));
        assert!(png.exists(), "{}", png.display());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
