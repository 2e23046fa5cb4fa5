//! Fuzzes the `.npy` reader: any bytes must give an array or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::input_file("npy", data);
    let _ = ffp_io::npy::read_npy_f32(&path, &common::limits());
});
