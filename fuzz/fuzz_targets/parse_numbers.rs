//! Fuzzes the command line's number syntaxes: `app/src/parse.rs` (`A,B,C`, `A,B`, `M1xM2`,
//! `P1xP2` and the finite/positive value parsers), phantom specifications
//! (`phantom:NAME[:SIZE[:SPACING]]`, `--size`, `--spacing`) and byte counts (`FFP_MEMORY_LIMIT`).
//! Beyond "no panic", every accepted value must keep its syntax's promise (finite, positive,
//! at least 1, at most 2^28 pixels); see `number_invariants.rs`.
#![no_main]

use libfuzzer_sys::fuzz_target;

// The app is a binary crate, so its parsing module is compiled in here as the app compiles it.
#[allow(dead_code)]
#[path = "../../app/src/parse.rs"]
mod parse;

#[path = "number_invariants.rs"]
mod number_invariants;

fuzz_target!(|data: &[u8]| {
    number_invariants::check_input(data);
});
