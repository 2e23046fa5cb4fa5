//! Fuzzes the OME-Zarr reader through `read_volume`: the bytes become a small store (group and
//! array metadata, chunk files; see `zarr_store.rs`), which must give a volume or an error,
//! never a panic, a hang or a huge allocation. Metadata-only `describe` runs on it too.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;
#[path = "zarr_store.rs"]
mod zarr_store;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("ffp-io-fuzz-{}", std::process::id()));
    let store = dir.join("input.zarr");
    zarr_store::build(&store, data);
    let _ = ffp_io::zarr::describe(&store, &common::options());
    let _ = ffp_io::read_volume(&store, &common::options(), &ffp_core::Control::none());
});
