//! Fuzzes the DICOM series reader: the input is one file in a folder of its own, read as a
//! series. Any bytes must give a volume or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::input_file("dcm", data);
    let _ = ffp_io::read_volume(&path, &common::options(), &ffp_core::Control::none());
});
