//! Section 6: guided fuzzing of the readers and the command line's number syntaxes, read from the
//! JSON `scripts/fuzz/run.sh` writes (`docs/report/fuzz.json`).

use std::fmt::Write as _;
use std::path::Path;

use serde::Deserialize;

use crate::table::Table;
use crate::{ReportError, Result};

/// One fuzz target's run.
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
pub struct FuzzRow {
    /// The cargo-fuzz target, e.g. `read_nifti`.
    pub target: String,
    /// Wall-clock seconds of the run (`-max_total_time`).
    pub seconds: f64,
    /// Inputs executed (libFuzzer's `stat::number_of_executed_units`).
    pub executions: u64,
    /// Coverage counters reached (libFuzzer's final `cov:`).
    #[serde(default)]
    pub coverage: Option<u64>,
    /// Features reached (libFuzzer's final `ft:`).
    #[serde(default)]
    pub features: Option<u64>,
    /// Crashes, leaks, timeouts and out-of-memory inputs found (libFuzzer stops at the first).
    pub crashes: u64,
    /// Files in the minimized corpus after the run.
    #[serde(default)]
    pub corpus_files: Option<u64>,
    /// Bytes of the minimized corpus after the run.
    #[serde(default)]
    pub corpus_bytes: Option<u64>,
    /// When it ran (UTC).
    #[serde(default)]
    pub date: String,
    /// The git commit it ran on.
    #[serde(default)]
    pub commit: String,
    /// Anything to know (a crash's artifact, say).
    #[serde(default)]
    pub note: Option<String>,
}

/// The JSON file of a fuzzing run.
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
pub struct FuzzFile {
    /// Where it ran.
    #[serde(default)]
    pub machine: String,
    /// The fuzzer and toolchain.
    #[serde(default)]
    pub fuzzer: String,
    /// The libFuzzer options of every run.
    #[serde(default)]
    pub options: String,
    /// One row per target.
    pub targets: Vec<FuzzRow>,
    /// What was not fuzzed, and why.
    #[serde(default)]
    pub not_fuzzed: Vec<String>,
    /// Notes.
    #[serde(default)]
    pub notes: Vec<String>,
}

/// Reads a fuzzing file.
///
/// # Errors
/// [`ReportError::Io`] if unreadable, [`ReportError::Fuzz`] if it is not a fuzzing file.
pub fn read(path: &Path) -> Result<FuzzFile> {
    let text = crate::read_text(path)?;
    parse(&text).map_err(|reason| ReportError::Fuzz {
        path: path.to_path_buf(),
        reason,
    })
}

/// Parses the JSON of a fuzzing file; the error says what is wrong.
///
/// # Errors
/// The reason, when the text is not JSON of this shape or a row is not a possible run (no
/// target name, or a negative or non-finite time).
pub fn parse(text: &str) -> std::result::Result<FuzzFile, String> {
    let file: FuzzFile = serde_json::from_str(text).map_err(|e| e.to_string())?;
    for r in &file.targets {
        if r.target.trim().is_empty() {
            return Err("a target without a name".to_owned());
        }
        if !(r.seconds.is_finite() && r.seconds >= 0.0) {
            return Err(format!("{}: {} seconds", r.target, r.seconds));
        }
    }
    Ok(file)
}

fn count(x: u64) -> String {
    // Thousands separated by commas: 12,345,678.
    let s = x.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

fn opt(x: Option<u64>) -> String {
    x.map_or_else(|| "-".to_owned(), count)
}

/// The table of runs, one row per target.
#[must_use]
pub fn table(file: &FuzzFile) -> String {
    let mut t = Table::new(&[
        "target",
        ">seconds",
        ">executions",
        ">exec/s",
        ">coverage",
        ">features",
        ">crashes",
        ">corpus files",
        ">corpus KiB",
        "commit",
        "date",
    ]);
    for r in &file.targets {
        let rate = if r.seconds > 0.0 {
            let e = r.executions as f64;
            format!("{:.0}", e / r.seconds)
        } else {
            "-".to_owned()
        };
        t.row(vec![
            r.target.clone(),
            format!("{:.0}", r.seconds),
            count(r.executions),
            rate,
            opt(r.coverage),
            opt(r.features),
            r.crashes.to_string(),
            opt(r.corpus_files),
            r.corpus_bytes
                .map_or_else(|| "-".to_owned(), |b| b.div_ceil(1024).to_string()),
            r.commit.chars().take(10).collect(),
            r.date.clone(),
        ]);
    }
    t.to_markdown()
}

/// The whole section, from the file if there is one (`path` is named in the text).
#[must_use]
pub fn section(file: Option<&FuzzFile>, path: Option<&Path>) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## 6. Guided fuzzing\n");
    let Some(f) = file else {
        let _ = writeln!(
            md,
            "No fuzzing file was given or found (`--fuzz FILE.json`), so this section is empty. To fill it: \
             `scripts/fuzz/run.sh SECONDS` (cargo-fuzz and libFuzzer on the stable toolchain with \
             `RUSTC_BOOTSTRAP=1`), which writes `docs/report/fuzz.json`.\n"
        );
        return md;
    };
    let crashes: u64 = f.targets.iter().map(|r| r.crashes).sum();
    let executions: u64 = f.targets.iter().map(|r| r.executions).sum();
    let _ = writeln!(
        md,
        "From `{}` (written by `scripts/fuzz/run.sh` on {}; {}). Each reader's target writes the \
         fuzzer's bytes to a file and reads it as a volume under a 64 MiB memory limit; `parse_numbers` \
         feeds the command line's number syntaxes, phantom specifications and byte counts, and checks \
         that every accepted value keeps its promise (finite, positive, at least 1, at most 2^28 \
         pixels). The minimized corpora are committed in `fuzz/corpus/` and replayed by `cargo test` \
         (`crates/ffp-io/tests/fuzz_corpus.rs`, `crates/ffp-phantom/tests/fuzz_corpus.rs`). \
         {} executions in all, {} crash{}.\n",
        path.map(|p| p.display().to_string()).unwrap_or_default(),
        f.machine,
        f.fuzzer,
        count(executions),
        crashes,
        if crashes == 1 { "" } else { "es" }
    );
    let _ = writeln!(md, "{}", table(f));
    if !f.options.is_empty() {
        let _ = writeln!(md, "libFuzzer options: `{}`.\n", f.options);
    }
    for r in f.targets.iter().filter(|r| r.note.is_some()) {
        let _ = writeln!(md, "- {}: {}", r.target, r.note.clone().unwrap_or_default());
    }
    for n in &f.not_fuzzed {
        let _ = writeln!(md, "- Not fuzzed: {n}");
    }
    for n in &f.notes {
        let _ = writeln!(md, "- {n}");
    }
    let _ = writeln!(md);
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"{"machine": "AMD EPYC", "fuzzer": "libFuzzer",
        "targets": [{"target": "read_nifti", "seconds": 480, "executions": 1234567,
            "coverage": 2100, "features": 9000, "crashes": 0, "corpus_files": 40,
            "corpus_bytes": 20000, "date": "2025-01-02", "commit": "0123456789abcdef"},
            {"target": "parse_numbers", "seconds": 0, "executions": 5, "crashes": 1,
            "note": "crash-abc"}],
        "not_fuzzed": ["TIFF stacks and OME-Zarr: no reader yet"]}"#;

    #[test]
    fn reads_a_minimal_file_and_tabulates() {
        let f = parse(MINIMAL).unwrap();
        let md = table(&f);
        assert!(
            md.contains(
                "| read_nifti | 480 | 1,234,567 | 2572 | 2,100 | 9,000 | 0 | 40 | 20 | 0123456789 | 2025-01-02 |"
            ),
            "{md}"
        );
        assert!(
            md.contains("| parse_numbers | 0 | 5 | - | - | - | 1 | - | - |  |  |"),
            "{md}"
        );
        let s = section(Some(&f), Some(Path::new("docs/report/fuzz.json")));
        assert!(s.contains("1,234,572 executions in all, 1 crash."), "{s}");
        assert!(s.contains("- Not fuzzed: TIFF stacks and OME-Zarr"), "{s}");
        assert!(s.contains("- parse_numbers: crash-abc"), "{s}");
    }

    #[test]
    fn refuses_what_is_not_a_run() {
        assert!(
            parse(r#"{"targets": [{"target": "", "seconds": 1, "executions": 1, "crashes": 0}]}"#)
                .is_err()
        );
        assert!(
            parse(
                r#"{"targets": [{"target": "x", "seconds": -1, "executions": 1, "crashes": 0}]}"#
            )
            .is_err()
        );
        assert!(parse(r#"{"peers": []}"#).is_err());
        assert!(section(None, None).contains("No fuzzing file"));
    }

    #[test]
    fn the_committed_file_parses_and_names_every_target() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/report/fuzz.json");
        let f = read(&path).unwrap();
        let md = section(Some(&f), Some(Path::new("docs/report/fuzz.json")));
        println!("{md}");
        for t in [
            "read_nifti",
            "read_nrrd",
            "read_metaimage",
            "read_npy",
            "read_dicom",
            "parse_numbers",
        ] {
            assert!(
                f.targets.iter().any(|r| r.target == t && r.executions > 0),
                "{t}"
            );
        }
        assert!(md.contains("- Not fuzzed: "), "{md}");
    }
}
