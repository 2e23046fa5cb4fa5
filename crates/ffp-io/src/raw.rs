//! Raw samples with a layout the caller gives (`--raw-dims`, `--raw-type`, `--raw-spacing`,
//! `--raw-endian`).

use ffp_core::{Control, Limits};
use std::path::Path;

use ffp_core::Spacing;

use crate::read::{
    LoadedVolume, RawOptions, file_len, header_dims, make_volume, open, precision_note,
};
use crate::sample::{Decode, read_samples, skip};
use crate::{IoError, Result};

/// Reads a raw file. The file must hold at least `header_bytes` plus the samples; extra bytes at
/// the end are reported in the notes (they usually mean the dimensions or type are wrong).
///
/// # Errors
/// [`IoError::BadArgument`] for zero or overflowing dimensions or a bad spacing (the options are
/// the caller's), [`IoError::BadFile`] when the file is shorter than the options say, and the
/// errors of [`crate::read_volume`].
pub fn read_raw(
    path: &Path,
    opts: &RawOptions,
    limits: &Limits,
    control: &Control,
) -> Result<LoadedVolume> {
    let dims = header_dims(path, opts.dims)
        .map_err(|e| IoError::bad_argument(path, format!("raw dimensions: {e}")))?;
    let spacing = Spacing::new(opts.spacing_mm)
        .map_err(|e| IoError::bad_argument(path, format!("raw spacing: {e}")))?;
    let count = dims.len();
    let data_bytes = (count as u64).saturating_mul(opts.dtype.size() as u64);
    limits
        .check("volume", ffp_core::memory::bytes_for::<f32>(count))
        .map_err(|e| IoError::from_core_in_file(path, e))?;
    let len = file_len(path)?;
    let mut notes = Vec::new();
    let need = opts.header_bytes.saturating_add(data_bytes);
    if len < need {
        return Err(IoError::bad_file(
            path,
            format!(
                "has {len} bytes but {dims} {} samples after {} header bytes need {need}",
                opts.dtype, opts.header_bytes
            ),
        ));
    }
    if len > need {
        notes.push(format!(
            "{} bytes after the samples were ignored",
            len - need
        ));
    }
    precision_note(opts.dtype, &mut notes);
    let mut r = open(path)?;
    skip(path, &mut r, opts.header_bytes, false)?;
    let decode = Decode {
        dtype: opts.dtype,
        endian: opts.endian,
        scale: None,
        compressed: false,
    };
    let samples = read_samples(path, r, decode, count, limits, control)?;
    let volume = make_volume(path, dims, spacing, samples)?;
    Ok(LoadedVolume {
        volume,
        format: "raw",
        source_dtype: opts.dtype,
        orientation: None,
        modality: None,
        notes,
    })
}
