//! The float image that the writers take: `M1 x M2` pixels, row-major, row `v = 0` first.

use std::path::Path;

use crate::{IoError, Result};

/// A rendered image of `size = [M1, M2]` pixels (columns x rows).
///
/// Pixel `(u, v)` (column `u`, row `v`) is `data[u + M1 * v]`: row-major with row `v = 0` first,
/// which is the order of the `.npy` shape `(M2, M1)` in C order, of TIFF strips, and of PNG/GIF rows
/// with row 0 at the top. This is the order `ffp_core`'s renderers return their lattice samples in.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageF32 {
    size: [usize; 2],
    data: Vec<f32>,
}

impl ImageF32 {
    /// Wraps `data` (row-major, `M1 * M2` values) as an image of `size = [M1, M2]`.
    ///
    /// Returns `None` when a size is zero or `data.len() != M1 * M2`.
    #[must_use]
    pub fn new(size: [usize; 2], data: Vec<f32>) -> Option<Self> {
        let n = size[0].checked_mul(size[1])?;
        (n > 0 && data.len() == n).then_some(Self { size, data })
    }

    /// `[M1, M2]`: columns, rows.
    #[must_use]
    pub fn size(&self) -> [usize; 2] {
        self.size
    }

    /// Columns `M1`.
    #[must_use]
    pub fn width(&self) -> usize {
        self.size[0]
    }

    /// Rows `M2`.
    #[must_use]
    pub fn height(&self) -> usize {
        self.size[1]
    }

    /// The pixels, row-major, row 0 first.
    #[must_use]
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// Takes the pixels out.
    #[must_use]
    pub fn into_data(self) -> Vec<f32> {
        self.data
    }

    /// Pixel `(u, v)`.
    ///
    /// # Panics
    /// If `u >= M1` or `v >= M2`.
    #[must_use]
    pub fn at(&self, u: usize, v: usize) -> f32 {
        assert!(u < self.size[0] && v < self.size[1], "pixel out of range");
        self.data[u + self.size[0] * v]
    }
}

/// Checks that every frame of a stack has the size of the first, and that there is one.
pub(crate) fn check_stack(path: &Path, frames: &[&ImageF32]) -> Result<[usize; 2]> {
    let first = frames
        .first()
        .ok_or_else(|| IoError::bad_argument(path, "a stack needs at least one frame"))?;
    if let Some((k, f)) = frames
        .iter()
        .enumerate()
        .find(|(_, f)| f.size != first.size)
    {
        return Err(IoError::bad_argument(
            path,
            format!(
                "frame {k} is {}x{} but frame 0 is {}x{}; all frames of a stack must have one size",
                f.size[0], f.size[1], first.size[0], first.size[1]
            ),
        ));
    }
    Ok(first.size)
}

/// Checks that an image fits a format whose sizes are `u16` or `u32`.
pub(crate) fn check_size_fits(
    path: &Path,
    size: [usize; 2],
    max: usize,
    format: &str,
) -> Result<()> {
    if size[0] > max || size[1] > max {
        return Err(IoError::unsupported(
            path,
            format!(
                "{format} images are at most {max}x{max} pixels, this one is {}x{}",
                size[0], size[1]
            ),
        ));
    }
    Ok(())
}
