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
    #[error("tolerance {0} is out of range: ask for 1e-1 down to {floor:.0e} (the float32 floor)", floor = crate::accuracy::FLOAT32_FLOOR)]
    BadTolerance(f64),
    /// The caller's argument: an oversampling factor outside [1, 4].
    #[error("oversampling {0} must be between 1 and 4")]
    BadOversampling(f64),
    /// The caller cancelled preparation.
    #[error("spectrum preparation was cancelled")]
    Cancelled,
}

/// Result alias of the Fourier crate.
pub type Result<T, E = FourierError> = std::result::Result<T, E>;
