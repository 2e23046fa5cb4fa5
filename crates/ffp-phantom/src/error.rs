//! The error type of the phantom crate.

use ffp_core::CoreError;
use thiserror::Error;

/// Everything that can go wrong when naming, sizing or generating a phantom. Each variant says whose
/// fault it is.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum PhantomError {
    /// The caller's input: text that does not start with `phantom:`.
    #[error("'{0}' is not a phantom specification (expected phantom:NAME[:N1xN2xN3[:D1xD2xD3]])")]
    NotASpec(String),
    /// The caller's input: a phantom name that does not exist.
    #[error("unknown phantom '{name}'; known phantoms: {known}")]
    UnknownName {
        /// The name given.
        name: String,
        /// The known names, comma separated.
        known: String,
    },
    /// The caller's input: a size that is not `N` or `N1xN2xN3` with positive integers that fit.
    #[error("bad phantom size '{text}': {reason} (expected N or N1xN2xN3, positive integers)")]
    BadSize {
        /// The size text given.
        text: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The caller's input: a spacing that is not `D` or `D1xD2xD3` with positive finite numbers (mm).
    #[error(
        "bad voxel spacing '{text}': {reason} (expected D or D1xD2xD3 in mm, positive numbers)"
    )]
    BadSpacing {
        /// The spacing text given.
        text: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The caller's input: a specification with more than `phantom:NAME:SIZE:SPACING`.
    #[error(
        "phantom specification '{0}' has too many fields (expected phantom:NAME[:SIZE[:SPACING]])"
    )]
    TooManyFields(String),
    /// The caller's argument: a depth range whose ends are NaN or not in increasing order.
    #[error("depth range [{0}, {1}] mm must have near < far and no NaN")]
    BadDepthRange(f64, f64),
    /// A resource limit (the volume does not fit in memory) or an invalid core value; the inner
    /// error says which.
    #[error(transparent)]
    Core(#[from] CoreError),
}
