//! Replays the committed corpus of the `parse_numbers` fuzz target (`fuzz/corpus/parse_numbers/`)
//! on stable, in every test run, with the target's own invariants: the app's number syntaxes
//! (`app/src/parse.rs`, compiled in here as in the target), phantom specifications, sizes,
//! spacings and byte counts must accept only values that keep their promise, and never panic.

#![allow(clippy::unwrap_used)] // test code

use std::path::PathBuf;

// The app is a binary crate; its parsing module is compiled here as the fuzz target compiles it.
#[allow(dead_code, missing_docs)]
#[path = "../../../app/src/parse.rs"]
mod parse;

#[allow(missing_docs)]
#[path = "../../../fuzz/fuzz_targets/number_invariants.rs"]
mod number_invariants;

#[test]
fn committed_number_corpus_keeps_the_invariants() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/parse_numbers");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    assert!(
        files.len() >= 10,
        "{} holds {} files",
        dir.display(),
        files.len()
    );
    let mut failures = Vec::new();
    for file in &files {
        let data = std::fs::read(file).unwrap();
        if std::panic::catch_unwind(|| number_invariants::check_input(&data)).is_err() {
            failures.push(format!(
                "{}: {:?}",
                file.file_name().unwrap().to_string_lossy(),
                String::from_utf8_lossy(&data)
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "invariant broken by:\n{}",
        failures.join("\n")
    );
}

/// The hand-written seeds keep the invariants, and the bounds the invariants rely on are the parsers' own.
#[test]
fn the_invariants_hold_on_hand_written_inputs() {
    for text in [
        "phantom:shepp-logan:64x32x16:0.5",
        "1,2,3",
        "40,400",
        "16384x16384",
        "0.5x0.7",
        "512M",
        "1e39",
        "NaN",
        "phantom:ct-head:0",
    ] {
        number_invariants::check_text(text);
    }
    assert!(parse::image_size("16384x16385").is_err());
    assert!(ffp_phantom::spec::parse_spacing("0").is_err());
}
