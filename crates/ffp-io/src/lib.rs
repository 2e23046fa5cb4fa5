//! Volume readers and image writers of ffp, following `CONVENTIONS.md` (Files).
//!
//! Writers (format picked by the file name's extension):
//! - [`write_image`]: `.npy` (float32 little-endian, shape `(M2, M1)`, C order), `.tif`/`.tiff`
//!   (32-bit float gray), `.png` (8- or 16-bit, after window/level and LUT), `.gif`.
//! - [`write_stack`]: `.npy` of shape `(K, M2, M1)`, multi-page `.tif`/`.tiff`, animated `.gif`.
//! - [`write_volume`]: NIfTI-1 `.nii` / `.nii.gz` (float32, spacing in `pixdim`, qform and sform
//!   the scaled identity with voxel `floor(n/2)` at 0 mm), or `.npy` of shape `(n3, n2, n1)`.
//!
//! Reader: [`read_volume`] opens NIfTI-1/2 (`.nii`, `.nii.gz`, `.hdr` + `.img`), NRRD (`.nrrd`,
//! `.nhdr`; raw, gzip, text), MetaImage (`.mha`, `.mhd`; raw or zlib), TIFF stacks (multi-page
//! TIFF and BigTIFF, ImageJ hyperstacks, OME-TIFF, a folder of numbered single-page TIFFs; see
//! [`tiff_read`]), a DICOM series folder (feature `dicom`, on by default: native, deflated, RLE,
//! JPEG baseline and lossless, JPEG 2000, and JPEG-LS with the opt-in feature `dicom-jpegls`
//! (CharLS, C++); single-frame slices and enhanced multi-frame files; uneven spacing and gaps resampled
//! onto an even grid, see [`dicom`]), an OME-Zarr store (NGFF 0.4 on Zarr v2, 0.5 on Zarr v3: a
//! level, channel and time point, chunk by chunk; see [`zarr`]), or raw samples with
//! [`RawOptions`], into a [`LoadedVolume`]:
//! the `Volume<f32>` with spacing in mm, the stored [`DataType`], the file's orientation as a RAS+
//! `world_from_voxel` affine, and notes (skipped volumes, assumed units, a DICOM series'
//! transfer syntax, frames and resampling).
//! The memory a header asks for is checked before anything is allocated
//! ([`IoError::TooLarge`] gives the bytes), and every failure is a one-line [`IoError`] naming
//! the file.
//!
//! Headers are not trusted (see the crate's `README.md`, "What the readers check"):
//! - a plain file must be as long as the data its header declares, and compressed data may not
//!   declare more than deflate's largest expansion (1032:1) of their length; both are checked
//!   before anything is inflated or allocated, and data declared at over 64:1 are verified whole
//!   before their samples are allocated;
//! - compressed data (gzip, zlib) are read to their end, so every checksum (CRC-32 and length,
//!   Adler-32) is verified, and they must hold exactly what the header declares, with nothing
//!   after them in the file: for NIfTI, everything up to `vox_offset` and then every volume;
//! - a NRRD `data file` or MetaImage `ElementDataFile` must lie inside the header's folder, after
//!   `..` and symbolic links are resolved, unless [`ReadOptions::allow_outside_data`] is set;
//! - in a DICOM folder, damaged files and slices are skipped with a note naming each; the folder
//!   fails only when no readable slice remains; a compressed frame's own header must declare the
//!   image the DICOM header does before it is decoded.
//!
//! Every writer is atomic ([`OutputFile`]): it writes a temporary file in the target's folder,
//! `fsync`s it and renames it over the target, so a failed or interrupted write (disk full, a
//! file-size limit, an error, a panic) leaves a previous file byte for byte as it was and no
//! temporary behind; only a process killed outright leaves its `.<name>.ffp-tmp-<pid>-<n>`, which
//! a later write to the same target removes. [`check_output`] refuses before the work what would
//! fail at the end (unknown extension, missing or unwritable folder, a folder as target, sizes
//! the format cannot hold, a file larger than the free space) and gives the writer's memory.
//!
//! Pictures (PNG, GIF) map values through a [`Window`] (default: [`Window::auto`], min..max of the
//! finite values) and a [`Lut`]; NaN pixels become black and are counted in the returned
//! [`WriteSummary`]. Float files keep NaN as NaN.
//!
//! ```
//! use ffp_io::{ImageF32, ImageWriteOptions, write_image};
//!
//! let dir = std::env::temp_dir().join("ffp-io-doc");
//! std::fs::create_dir_all(&dir)?;
//! let image = ImageF32::new([4, 3], (0..12).map(|i| i as f32).collect()).unwrap();
//! let summary = write_image(&dir.join("ramp.png"), &image, &ImageWriteOptions::default())?;
//! assert_eq!(summary.nan_count, 0);
//! write_image(&dir.join("ramp.npy"), &image, &ImageWriteOptions::default())?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Hand-written parts, and why: the NPY header (a dozen lines; the NPY crates bring a
//! Python-literal parser we do not need), NIfTI (the `nifti` crate has no NIfTI-2, reads all data
//! before any memory check, and its writer needs `ndarray`; the header is a fixed binary layout),
//! NRRD and MetaImage (short text headers; no crate streams large data after a memory check).
//! DICOM uses dicom-rs (`dicom-object`, `dicom-pixeldata` with the pure-Rust `jpeg-decoder` and
//! `openjp2`, and CharLS, C++, for JPEG-LS), PNG/TIFF/GIF the `image`, `tiff` and
//! `gif` crates, gzip and zlib `flate2`. Fuzzing and fixtures: see the crate's `README.md`.

#[cfg(feature = "dicom")]
pub mod dicom;
#[cfg(feature = "dicom")]
mod dicom_check;
#[cfg(feature = "dicom")]
mod dicom_frames;
#[cfg(feature = "dicom")]
mod dicom_spacing;
pub mod error;
mod file;
pub mod image;
mod inflate;
pub mod metaimage;
pub mod nifti;
pub mod nifti_write;
pub mod npy;
pub mod nrrd;
pub mod output;
pub mod picture;
pub mod raw;
pub mod read;
pub mod sample;
pub mod tiff;
pub mod tiff_read;
pub mod window;
pub mod zarr;

use std::path::Path;

use ffp_core::Volume;

pub use error::{IoError, Result};
pub use image::ImageF32;
pub use output::{
    OutputFile, OutputKind, OutputPlan, OutputShape, check_output, check_output_path, write_file,
};
pub use picture::{ImageWriteOptions, PngDepth, WriteSummary};
pub use read::{LoadedVolume, RawOptions, ReadOptions, VOLUME_IN_EXTENSIONS, read_volume};
pub use sample::{DataType, Endian};
pub use window::{ColorMap, Lut, Window, WindowChoice};

use file::lower_name;

/// Extensions [`write_image`] accepts.
pub const IMAGE_EXTENSIONS: &str = ".npy, .tif, .tiff, .png, .gif";
/// Extensions [`write_stack`] accepts.
pub const STACK_EXTENSIONS: &str = ".npy, .tif, .tiff (pages), .gif (animated)";
/// Extensions [`write_volume`] accepts.
pub const VOLUME_OUT_EXTENSIONS: &str = ".nii, .nii.gz, .npy";

fn count_nan(frames: &[&ImageF32]) -> usize {
    frames
        .iter()
        .map(|f| f.data().iter().filter(|v| v.is_nan()).count())
        .sum()
}

/// Writes one image, the format chosen by the extension of `path` (case-insensitive).
///
/// # Errors
/// [`IoError::UnknownFormat`] naming the supported extensions; otherwise the writer's errors.
pub fn write_image(
    path: &Path,
    image: &ImageF32,
    opts: &ImageWriteOptions,
) -> Result<WriteSummary> {
    let name = lower_name(path);
    if name.ends_with(".npy") {
        let [m1, m2] = image.size();
        npy::write_npy_f32(path, &[m2, m1], image.data())?;
    } else if name.ends_with(".tif") || name.ends_with(".tiff") {
        tiff::write_tiff(path, &[image])?;
    } else if name.ends_with(".png") {
        return picture::write_png(path, image, opts);
    } else if name.ends_with(".gif") {
        return picture::write_gif(path, &[image], opts);
    } else {
        return Err(IoError::UnknownFormat {
            path: path.to_owned(),
            supported: IMAGE_EXTENSIONS,
        });
    }
    Ok(WriteSummary {
        nan_count: count_nan(&[image]),
        window: None,
    })
}

/// Writes a stack of frames of one size (a cine): `.npy` `(K, M2, M1)`, TIFF pages or animated GIF.
///
/// # Errors
/// [`IoError::UnknownFormat`] naming the supported extensions, [`IoError::BadArgument`] for an
/// empty stack or frames of different sizes; otherwise the writer's errors.
pub fn write_stack(
    path: &Path,
    frames: &[ImageF32],
    opts: &ImageWriteOptions,
) -> Result<WriteSummary> {
    let refs: Vec<&ImageF32> = frames.iter().collect();
    let [m1, m2] = image::check_stack(path, &refs)?;
    let name = lower_name(path);
    if name.ends_with(".npy") {
        // Frame after frame from the caller's memory: no second copy of the stack.
        let parts: Vec<&[f32]> = frames.iter().map(ImageF32::data).collect();
        npy::write_npy_f32_parts(path, &[frames.len(), m2, m1], &parts)?;
    } else if name.ends_with(".tif") || name.ends_with(".tiff") {
        tiff::write_tiff(path, &refs)?;
    } else if name.ends_with(".gif") {
        return picture::write_gif(path, &refs, opts);
    } else {
        return Err(IoError::UnknownFormat {
            path: path.to_owned(),
            supported: STACK_EXTENSIONS,
        });
    }
    Ok(WriteSummary {
        nan_count: count_nan(&refs),
        window: None,
    })
}

/// Writes a volume: NIfTI-1 float32 (`.nii`, `.nii.gz`) or `.npy` of shape `(n3, n2, n1)`.
///
/// # Errors
/// [`IoError::UnknownFormat`] naming the supported extensions; otherwise the writer's errors.
pub fn write_volume(path: &Path, volume: &Volume<f32>) -> Result<()> {
    let name = lower_name(path);
    if name.ends_with(".nii") || name.ends_with(".nii.gz") {
        nifti_write::write_nifti(path, volume)
    } else if name.ends_with(".npy") {
        let [n1, n2, n3] = volume.dims().get();
        npy::write_npy_f32(path, &[n3, n2, n1], volume.data())
    } else {
        Err(IoError::UnknownFormat {
            path: path.to_owned(),
            supported: VOLUME_OUT_EXTENSIONS,
        })
    }
}
