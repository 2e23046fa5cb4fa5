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
/// [`IoError::Io`] on write failure, [`IoError::Unsupported`] for sizes beyond `u32`.
pub fn write_tiff(path: &Path, frames: &[&ImageF32]) -> Result<()> {
    let mut w = OutputFile::create(path)?;
    {
        let mut encoder = TiffEncoder::new(&mut w).map_err(|e| encode_error(path, &e))?;
        for frame in frames {
            check_size_fits(path, frame.size(), u32::MAX as usize, "TIFF")?;
            // check_size_fits bounds both sizes by u32::MAX.
            #[allow(clippy::cast_possible_truncation)]
            let (width, height) = (frame.width() as u32, frame.height() as u32);
            encoder
                .write_image::<Gray32Float>(width, height, frame.data())
                .map_err(|e| encode_error(path, &e))?;
        }
    }
    w.commit()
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
