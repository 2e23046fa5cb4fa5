//! The invariants of the command line's number syntaxes, shared by the `parse_numbers` fuzz target
//! and the stable replay of its corpus (`crates/ffp-phantom/tests/fuzz_corpus.rs`), which both
//! include this file with `#[path]` next to `app/src/parse.rs` as `crate::parse`.
//!
//! Each check panics with the offending text, so libFuzzer records a violation as a crash.

use ffp_phantom::PhantomSpec;
use ffp_phantom::spec::{parse_size, parse_spacing};

/// Splits the input into fields and runs every check on each field and on the whole text.
/// Bytes that are not UTF-8 are replaced (`U+FFFD`), as the command line gives only strings.
pub fn check_input(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    check_text(&text);
    // Fields as a shell would split them (lines, spaces) and as the syntaxes nest them.
    for field in text.split(['\n', ' ', '\t']).take(64) {
        check_text(field);
    }
}

/// Every parser on one string: an accepted value must satisfy its syntax's promise.
pub fn check_text(t: &str) {
    check_scalars(t);
    check_cli_syntaxes(t);
    check_phantom(t);
    check_bytes(t);
}

fn check_scalars(t: &str) {
    if let Ok(x) = crate::parse::finite_f64(t) {
        assert!(x.is_finite(), "finite_f64({t:?}) = {x}");
        assert_eq!(t.trim().parse::<f64>().ok(), Some(x), "finite_f64({t:?})");
    }
    if let Ok(x) = crate::parse::finite_f32(t) {
        assert!(x.is_finite(), "finite_f32({t:?}) = {x}");
    }
    if let Ok(x) = crate::parse::positive_f64(t) {
        assert!(x.is_finite() && x > 0.0, "positive_f64({t:?}) = {x}");
    }
    if let Ok(x) = crate::parse::non_negative_f64(t) {
        assert!(x.is_finite() && x >= 0.0, "non_negative_f64({t:?}) = {x}");
    }
}

fn check_cli_syntaxes(t: &str) {
    if let Ok(v) = crate::parse::triple(t, "fuzz") {
        assert!(v.iter().all(|x| x.is_finite()), "triple({t:?}) = {v:?}");
        assert_eq!(t.matches(',').count(), 2, "triple({t:?}) accepted");
    }
    if let Ok(v) = crate::parse::pair(t, "fuzz") {
        assert!(v.iter().all(|x| x.is_finite()), "pair({t:?}) = {v:?}");
        assert_eq!(t.matches(',').count(), 1, "pair({t:?}) accepted");
    }
    if let Ok([m1, m2]) = crate::parse::image_size(t) {
        assert!(m1 >= 1 && m2 >= 1, "image_size({t:?}) = {m1}x{m2}");
        assert!(
            m1.checked_mul(m2).is_some_and(|p| p <= 1 << 28),
            "image_size({t:?}) = {m1}x{m2}: more than 2^28 pixels"
        );
    }
    if let Ok(p) = crate::parse::pixel(t) {
        assert!(
            p.iter().all(|x| x.is_finite() && *x > 0.0),
            "pixel({t:?}) = {p:?}"
        );
    }
}

fn dims_ok(n: [usize; 3]) -> bool {
    n.iter().all(|&x| x >= 1)
        && n[0]
            .checked_mul(n[1])
            .and_then(|p| p.checked_mul(n[2]))
            .is_some()
}

fn spacing_ok(d: [f64; 3]) -> bool {
    d.iter().all(|x| x.is_finite() && *x > 0.0)
}

fn check_phantom(t: &str) {
    if let Ok(d) = parse_size(t) {
        assert!(dims_ok(d.get()), "parse_size({t:?}) = {d}");
    }
    if let Ok(s) = parse_spacing(t) {
        assert!(spacing_ok(s.mm()), "parse_spacing({t:?}) = {:?}", s.mm());
    }
    match PhantomSpec::parse(t) {
        Ok(spec) => {
            // The volume is not generated (too slow for a fuzzer); its size and spacing are checked.
            assert!(PhantomSpec::is_spec(t), "parse({t:?}) took a non-spec");
            assert!(dims_ok(spec.dims.get()), "parse({t:?}) dims {}", spec.dims);
            assert!(
                spacing_ok(spec.spacing.mm()),
                "parse({t:?}) spacing {:?}",
                spec.spacing.mm()
            );
            // The canonical form parses back to the same value (its Display promise).
            let canonical = spec.to_string();
            let again = PhantomSpec::parse(&canonical);
            assert!(
                again.as_ref().is_ok_and(|a| *a == spec),
                "parse({t:?}) = {canonical:?}, which parses to {again:?}"
            );
        }
        Err(e) => {
            assert!(!e.to_string().is_empty(), "parse({t:?}): empty error");
        }
    }
}

fn check_bytes(t: &str) {
    if let Some(b) = ffp_core::memory::parse_bytes(t) {
        // A plain count reads back as itself.
        assert_eq!(
            ffp_core::memory::parse_bytes(&b.to_string()),
            Some(b),
            "parse_bytes({t:?}) = {b}"
        );
        let digits = t.trim().trim_end_matches(|c: char| "kKmMgGtT".contains(c));
        if let Ok(n) = digits.trim().parse::<u64>() {
            assert!(b >= n, "parse_bytes({t:?}) = {b} < {n}");
        }
    }
}
