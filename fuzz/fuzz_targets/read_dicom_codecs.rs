//! Fuzzes the DICOM pixel data paths: the input is wrapped into a well-formed DICOM file
//! (`dicom_wrap.rs`: a transfer syntax, sample type, size and frame count from its first bytes,
//! its frames' compressed streams from the rest, enhanced CT groups for several frames), which is
//! read as a series. Any bytes must give a volume or an error, never a panic, a hang or a large
//! allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;
#[path = "dicom_wrap.rs"]
mod dicom_wrap;

fuzz_target!(|data: &[u8]| {
    let path = common::input_file("dcm", &dicom_wrap::wrap(data));
    let _ = ffp_io::read_volume(&path, &common::options(), &ffp_core::Control::none());
});
