//! 32-bit float grayscale TIFF (`SampleFormat = IEEEFP`, one sample per pixel), one page per frame.

use std::path::Path;

use ::tiff::encoder::{TiffEncoder, colortype::Gray32Float};

use crate::image::{ImageF32, check_size_fits};
use crate::output::OutputFile;
use crate::{IoError, Result};

/// Writes the frames as the pages of one float TIFF (one frame: an ordinary single-page TIFF),
/// atomically (see [`OutputFile`]). Row 0 is the first strip, so TIFF viewers show row `v = 0`
/// at the top. NaN stays NaN.
///
/// # Errors
/// [`IoError::Io`] on write failure, [`IoError::Unsupported`] for sizes beyond `u32` or a file
/// beyond classic TIFF's 4 GiB.
pub fn write_tiff(path: &Path, frames: &[&ImageF32]) -> Result<()> {
    let mut bytes = HEADER_BYTES;
    for frame in frames {
        check_size_fits(path, frame.size(), u32::MAX as usize, "TIFF")?;
        bytes = bytes.saturating_add(page_bytes(frame.size()));
    }
    if bytes > u64::from(u32::MAX) {
        return Err(IoError::unsupported(
            path,
            format!(
                "a TIFF file holds at most 4 GiB, these {} frames need {} (write .npy)",
                frames.len(),
                ffp_core::memory::human_bytes(bytes)
            ),
        ));
    }
    let mut w = OutputFile::create(path)?;
    {
        let mut encoder = TiffEncoder::new(&mut w).map_err(|e| encode_error(path, &e))?;
        for frame in frames {
            // check_size_fits bounds both sizes by u32::MAX.
            let (width, height) = (frame.width() as u32, frame.height() as u32);
            encoder
                .write_image::<Gray32Float>(width, height, frame.data())
                .map_err(|e| encode_error(path, &e))?;
        }
    }
    w.commit()
}

/// The file header: byte order, magic, first directory's offset.
const HEADER_BYTES: u64 = 8;

/// An upper bound of one page's bytes: the samples, and a directory of the dozen tags the
/// encoder writes (12 bytes each, their out-of-line values, word padding), with a strip offset
/// and a byte count (4 bytes each) for at most every row.
fn page_bytes([m1, m2]: [usize; 2]) -> u64 {
    let (m1, m2) = (m1 as u64, m2 as u64);
    m1.saturating_mul(m2)
        .saturating_mul(4)
        .saturating_add(m2.saturating_mul(8))
        .saturating_add(512)
}

/// An upper bound of the size of a TIFF of `frames` pages of `size` pixels (within 512 bytes and
/// 8 bytes a row of each page), for checking the free space before the work.
#[must_use]
pub fn file_bytes(size: [usize; 2], frames: usize) -> u64 {
    page_bytes(size)
        .saturating_mul(frames as u64)
        .saturating_add(HEADER_BYTES)
}

fn encode_error(path: &Path, e: &::tiff::TiffError) -> IoError {
    match e {
        ::tiff::TiffError::IoError(io) => IoError::io(
            path,
            "cannot write",
            std::io::Error::new(io.kind(), io.to_string()),
        ),
        other => IoError::unsupported(path, format!("TIFF encoder: {other}")),
    }
}
