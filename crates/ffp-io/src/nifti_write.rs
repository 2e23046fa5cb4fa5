//! NIfTI-1 writer for `Volume<f32>`: single-file `.nii`, gzip-compressed when the name ends `.gz`.
//!
//! The 348-byte header is written by hand (see the crate docs for why no NIfTI crate is used).
//! The data are float32 little-endian. `pixdim` holds the spacing in mm, and both qform (identity
//! quaternion) and sform are the scaled identity placing voxel `floor(n / 2)` at 0 mm, the
//! conventions' origin, so `world_from_voxel(i) = (i - floor(n/2)) * d`.

use std::io::Write;
use std::path::Path;

use ffp_core::Volume;
use flate2::{Compression, write::GzEncoder};

use crate::file::{lower_name, write_all, write_f32_le};
use crate::output::OutputFile;
use crate::{IoError, Result};

/// `NIFTI_TYPE_FLOAT32`.
const DT_FLOAT32: i16 = 16;
/// `NIFTI_XFORM_SCANNER_ANAT`: the affine gives the volume's own millimetre frame.
const XFORM_SCANNER: i16 = 1;
/// `NIFTI_UNITS_MM`.
const UNITS_MM: u8 = 2;
/// Header (348) plus the 4-byte extension flag.
pub(crate) const VOX_OFFSET: usize = 352;

/// The world-from-voxel affine the writer stores (row-major 4x4, mm), the conventions' layout.
#[must_use]
pub fn conventions_affine(volume: &Volume<f32>) -> [[f64; 4]; 4] {
    let d = volume.spacing().mm();
    let c = volume.dims().centre();
    let mut m = [[0.0; 4]; 4];
    for a in 0..3 {
        m[a][a] = d[a];
        m[a][3] = -(c[a] as f64) * d[a];
    }
    m[3][3] = 1.0;
    m
}

/// The NIfTI-1 header bytes (including the 4 extension bytes) for a float32 volume.
///
/// # Errors
/// [`IoError::Unsupported`] when a dimension exceeds NIfTI-1's `i16` limit of 32767.
pub fn nifti1_header(path: &Path, volume: &Volume<f32>) -> Result<Vec<u8>> {
    let mut dim = [1i16; 8];
    dim[0] = 3;
    dim[1..4].copy_from_slice(&check_dims(path, volume.dims().get())?);
    let d = volume.spacing().mm();
    check_spacing(path, d)?;
    let affine = conventions_affine(volume);
    let mut h = vec![0u8; VOX_OFFSET];
    let mut put = |at: usize, bytes: &[u8]| h[at..at + bytes.len()].copy_from_slice(bytes);
    put(0, &348i32.to_le_bytes());
    for (k, v) in dim.iter().enumerate() {
        put(40 + 2 * k, &v.to_le_bytes());
    }
    put(70, &DT_FLOAT32.to_le_bytes());
    put(72, &32i16.to_le_bytes());
    // pixdim[0] = qfac = 1 (right-handed), then the spacing; unused entries 1 as nibabel writes.
    let mut pixdim = [1.0f32; 8];
    for a in 0..3 {
        pixdim[a + 1] = d[a] as f32;
    }
    for (k, v) in pixdim.iter().enumerate() {
        put(76 + 4 * k, &v.to_le_bytes());
    }
    put(108, &(VOX_OFFSET as f32).to_le_bytes());
    put(112, &1.0f32.to_le_bytes());
    put(123, &[UNITS_MM]);
    put(148, b"ffp: voxel floor(n/2) at 0 mm");
    put(252, &XFORM_SCANNER.to_le_bytes());
    put(254, &XFORM_SCANNER.to_le_bytes());
    // Identity quaternion (b = c = d = 0), offsets = the translation.
    for (a, row) in affine.iter().take(3).enumerate() {
        put(268 + 4 * a, &(row[3] as f32).to_le_bytes());
    }
    for (row, m) in affine.iter().take(3).enumerate() {
        for (col, v) in m.iter().enumerate() {
            put(280 + 16 * row + 4 * col, &(*v as f32).to_le_bytes());
        }
    }
    put(344, b"n+1\0");
    Ok(h)
}

/// Checks that float32 `pixdim` can hold the spacing: a spacing beyond 3.4e38 mm would be written
/// as infinity, and one below float32's smallest normal (1.2e-38 mm) as a subnormal or 0.
///
/// # Errors
/// [`IoError::Unsupported`] naming the spacing.
pub fn check_spacing(path: &Path, spacing_mm: [f64; 3]) -> Result<()> {
    let min = f64::from(f32::MIN_POSITIVE);
    let max = f64::from(f32::MAX);
    if spacing_mm.iter().all(|&d| (min..=max).contains(&d)) {
        return Ok(());
    }
    Err(IoError::unsupported(
        path,
        format!(
            "NIfTI-1 stores the spacing as float32, which cannot hold {:?} x {:?} x {:?} mm (1.2e-38 to 3.4e38)",
            spacing_mm[0], spacing_mm[1], spacing_mm[2]
        ),
    ))
}

/// The dimensions as NIfTI-1 stores them.
///
/// # Errors
/// [`IoError::Unsupported`] when one exceeds NIfTI-1's `i16` limit of 32767.
pub(crate) fn check_dims(path: &Path, n: [usize; 3]) -> Result<[i16; 3]> {
    let mut dim = [0i16; 3];
    for a in 0..3 {
        dim[a] = i16::try_from(n[a]).map_err(|_| {
            IoError::unsupported(
                path,
                format!(
                    "NIfTI-1 dimensions are at most 32767, this volume is {}x{}x{}",
                    n[0], n[1], n[2]
                ),
            )
        })?;
    }
    Ok(dim)
}

/// Writes a volume as NIfTI-1 float32, gzip-compressed if `path` ends with `.gz`, atomically
/// (see [`OutputFile`]).
///
/// # Errors
/// [`IoError::Io`] on write failure, [`IoError::Unsupported`] for dimensions above 32767.
pub fn write_nifti(path: &Path, volume: &Volume<f32>) -> Result<()> {
    let header = nifti1_header(path, volume)?;
    let mut w = OutputFile::create(path)?;
    if lower_name(path).ends_with(".gz") {
        let mut gz = GzEncoder::new(&mut w, Compression::new(6));
        write_body(path, &mut gz, &header, volume)?;
        gz.finish()
            .map_err(|e| IoError::io(path, "cannot write", e))?;
    } else {
        write_body(path, &mut w, &header, volume)?;
    }
    w.commit()
}

fn write_body<W: Write>(path: &Path, w: &mut W, header: &[u8], volume: &Volume<f32>) -> Result<()> {
    write_all(path, w, header)?;
    write_f32_le(path, w, volume.data())
}
