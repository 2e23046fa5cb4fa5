//! The error type of the Fourier projector.

use thiserror::Error;

/// What can go wrong preparing a spectrum or rendering a view. Each variant says whose fault it is.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum FourierError {
    /// A core value was invalid (the caller's argument, or a resource limit).
    #[error(transparent)]
    Core(#[from] ffp_core::CoreError),
    /// The caller's argument: a tolerance outside what float32 can deliver or not a number.
    #[error("tolerance {0:?} is out of range: ask for 1e-1 down to {floor:.0e} (the float32 floor)", floor = crate::accuracy::FLOAT32_FLOOR)]
    BadTolerance(f64),
    /// The caller's argument: an oversampling factor outside [1, 4].
    #[error("oversampling {0:?} must be between 1 and 4")]
    BadOversampling(f64),
    /// The input data: values so large that projections would exceed float32's range.
    #[error(
        "voxel values up to {max_abs:.3e} give projections up to {bound:.3e} (value x mm), beyond float32's 3.4e38; rescale the volume"
    )]
    Overflow {
        /// Largest magnitude after preprocessing.
        max_abs: f64,
        /// Its product with the longest line through the volume, mm.
        bound: f64,
    },
    /// The input data: values and spacings so small that projections would fall into float32's
    /// subnormal range, where they lose their precision.
    #[error(
        "voxel values up to {max_abs:.3e} give projections of at most {bound:.3e} (value x mm), too close to float32's smallest normal 1.2e-38 (they would be subnormal); rescale the volume or its spacing"
    )]
    Underflow {
        /// Largest magnitude after preprocessing.
        max_abs: f64,
        /// Its product with the longest line through the volume, mm.
        bound: f64,
    },
    /// The caller's argument: a depth cue or light that has no meaning (see [`crate::Cue`]).
    #[error("{0}")]
    BadCue(String),
    /// The caller cancelled preparation.
    #[error("spectrum preparation was cancelled")]
    Cancelled,
}

/// Result alias of the Fourier crate.
pub type Result<T, E = FourierError> = std::result::Result<T, E>;
