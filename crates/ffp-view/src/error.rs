//! The error type of the workstation model: what a job can fail with, shown in the window.

use thiserror::Error;

use ffp_engine::EngineError;

/// What can go wrong in a workstation job: the library's error (loading, preparing, rendering,
/// writing, each naming its cause), a request the state cannot carry out, or a cancel.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ViewError {
    /// The library surface: the input file, the phantom, the renderers, the writers, memory.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The caller's argument: a request that cannot be carried out in the current state.
    #[error("{0}")]
    Unavailable(String),
    /// The user cancelled the job.
    #[error("cancelled")]
    Cancelled,
}

impl ViewError {
    /// Whether this is a cancellation (not worth an error message).
    #[must_use]
    pub fn is_cancel(&self) -> bool {
        match self {
            Self::Cancelled => true,
            Self::Engine(e) => e.is_cancel(),
            Self::Unavailable(_) => false,
        }
    }
}

/// The crates' own errors reach the window through the library's.
macro_rules! through_engine {
    ($($t:ty),*) => {$(
        impl From<$t> for ViewError {
            fn from(e: $t) -> Self {
                Self::Engine(e.into())
            }
        }
    )*};
}

through_engine!(
    ffp_io::IoError,
    ffp_phantom::PhantomError,
    ffp_fourier::FourierError,
    ffp_raycast::RaycastError,
    ffp_core::CoreError
);
