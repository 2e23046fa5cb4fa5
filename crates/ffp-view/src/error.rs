//! The error type of the workstation model: what a job can fail with, shown in the window.

use thiserror::Error;

/// What can go wrong in a workstation job. Each variant says whose fault it is.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ViewError {
    /// The input file: unreadable, malformed, unsupported or too large (ffp-io names the file).
    #[error(transparent)]
    Io(#[from] ffp_io::IoError),
    /// The user's input: a phantom specification that names no phantom or a bad size.
    #[error(transparent)]
    Phantom(#[from] ffp_phantom::PhantomError),
    /// Fourier projection: a bad accuracy request, not enough memory, or cancelled.
    #[error(transparent)]
    Fourier(#[from] ffp_fourier::FourierError),
    /// Ray casting: a bad slab or sampling, or not enough memory.
    #[error(transparent)]
    Raycast(#[from] ffp_raycast::RaycastError),
    /// A core value (lattice, angles) was invalid, or memory ran short.
    #[error(transparent)]
    Core(#[from] ffp_core::CoreError),
    /// The library surface: loading, preparing or rendering (each names its cause).
    #[error(transparent)]
    Engine(#[from] ffp_engine::EngineError),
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
        matches!(
            self,
            Self::Cancelled
                | Self::Fourier(ffp_fourier::FourierError::Cancelled)
                | Self::Raycast(ffp_raycast::RaycastError::Cancelled)
                | Self::Io(ffp_io::IoError::Cancelled { .. })
        ) || matches!(self, Self::Engine(e) if e.is_cancel())
    }
}
