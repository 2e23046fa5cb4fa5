//! The error type of the core crate.

use thiserror::Error;

/// Everything that can go wrong when building core values. Each variant says whose fault it is.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum CoreError {
    /// The caller (or a file header) asked for a dimension of zero.
    #[error("volume dimensions {0}x{1}x{2} contain a zero")]
    ZeroDimension(usize, usize, usize),
    /// The caller (or a file header) asked for more elements than the address space holds.
    #[error("volume dimensions {0}x{1}x{2} overflow the element count")]
    DimensionOverflow(usize, usize, usize),
    /// A resource limit: the request needs more memory than is allowed or available.
    #[error("{what} needs {needed} bytes ({needed_h}), more than the {limit_h} allowed")]
    TooMuchMemory {
        /// What was being allocated.
        what: String,
        /// Bytes the request needs.
        needed: u64,
        /// Human-readable `needed`.
        needed_h: String,
        /// Human-readable limit.
        limit_h: String,
    },
    /// The caller's argument: a spacing that is not a positive finite number.
    #[error("voxel spacing {0:?} mm must be positive and finite")]
    BadSpacing([f64; 3]),
    /// The caller's argument: a pixel spacing that is not a positive finite number.
    #[error("pixel spacing {0}x{1} mm must be positive and finite")]
    BadPixelSpacing(f64, f64),
    /// The caller's argument: an image size of zero pixels.
    #[error("image size {0}x{1} must be at least 1x1")]
    BadImageSize(usize, usize),
    /// The caller's argument: data length disagrees with the dimensions.
    #[error("data has {got} elements but dimensions {dims:?} need {want}")]
    LengthMismatch {
        /// Dimensions given.
        dims: [usize; 3],
        /// Elements the dimensions need.
        want: usize,
        /// Elements given.
        got: usize,
    },
    /// The input data: a voxel is infinite (NaN is allowed and counts as missing).
    #[error(
        "voxel {index:?} is infinite ({value}); only finite values or NaN (missing) are allowed"
    )]
    InfiniteValue {
        /// Array index of the first infinite voxel.
        index: [usize; 3],
        /// Its value.
        value: f32,
    },
    /// The caller's argument: an angle that is not finite.
    #[error("view angles must be finite, got {0:?}")]
    BadAngles([f64; 3]),
    /// The caller's argument: a kernel parameter out of range.
    #[error("bad kernel: {0}")]
    BadKernel(String),
}

/// Result alias for the core crate.
pub type Result<T, E = CoreError> = std::result::Result<T, E>;
