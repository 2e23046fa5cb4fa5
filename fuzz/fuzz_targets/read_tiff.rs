//! Fuzzes the TIFF reader (multi-page, BigTIFF, ImageJ, OME-TIFF) through `read_volume`: any
//! bytes must give a volume or an error, never a panic, a hang or a huge allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::input_file("tif", data);
    let _ = ffp_io::read_volume(&path, &common::options(), &ffp_core::Control::none());
});
