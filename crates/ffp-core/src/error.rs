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
    #[error("pixel spacing {0:?}x{1:?} mm must be positive and finite")]
    BadPixelSpacing(f64, f64),
    /// The caller's argument: an image size of zero pixels.
    #[error("image size {0}x{1} must be at least 1x1")]
    BadImageSize(usize, usize),
    /// The caller's argument: an image lattice with more pixels than any buffer should hold (pixels
    /// far finer than the volume, or a huge size).
    #[error(
        "an image of {} x {} pixels is larger than the {limit} pixels allowed; ask for coarser pixels or fewer",
        count(pixels[0]), count(pixels[1])
    )]
    ImageTooLarge {
        /// `[M1, M2]` the request needs (as `f64`: it may exceed any integer type).
        pixels: [f64; 2],
        /// The most pixels a lattice may have.
        limit: usize,
    },
    /// The caller's argument: a number that must be finite (a depth, a slab, a level) is not.
    #[error("{what} must be a finite number, got {value:?}")]
    NotFinite {
        /// What the number is.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// The caller's argument: an output buffer of the wrong length for its image.
    #[error("the output buffer has {got} values but the {m1}x{m2} image needs {}", m1 * m2)]
    OutputLength {
        /// `M1`.
        m1: usize,
        /// `M2`.
        m2: usize,
        /// Values given.
        got: usize,
    },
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
    /// The caller's argument: a matrix that is not a proper rotation (orthonormal rows,
    /// determinant +1) to within 1e-6.
    #[error("not a rotation matrix (rows r1, r2, r3 orthonormal, determinant +1): {0:?}")]
    NotARotation([[f64; 3]; 3]),
    /// A file's orientation (its affine) that names no patient frame, or a frame no rotation can
    /// show (see [`crate::anatomy`]).
    #[error("patient orientation: {0}")]
    BadOrientation(String),
}

/// A count that may exceed every integer type, for messages: whole below `1e12`, else `1.23e15`.
fn count(x: f64) -> String {
    if x.is_finite() && x.abs() < 1e12 {
        format!("{x:.0}")
    } else {
        format!("{x:.3e}")
    }
}

/// Result alias for the core crate.
pub type Result<T, E = CoreError> = std::result::Result<T, E>;
