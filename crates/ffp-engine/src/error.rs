//! The one error type of the library surface.

/// Why a load, a preparation or a view failed. Every variant prints as one line that names its
/// cause (the file, the option, the bytes).
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The input file: unreadable, malformed, unsupported or too large (names the file).
    #[error(transparent)]
    Io(#[from] ffp_io::IoError),
    /// A phantom specification that names no phantom, or a bad size.
    #[error(transparent)]
    Phantom(#[from] ffp_phantom::PhantomError),
    /// Fourier projection: a bad accuracy request, not enough memory, a volume float32 cannot hold.
    #[error(transparent)]
    Fourier(#[from] ffp_fourier::FourierError),
    /// Ray casting: a bad slab or sampling, too much work, not enough memory.
    #[error(transparent)]
    Raycast(#[from] ffp_raycast::RaycastError),
    /// A core value (lattice, angles, depth) was invalid, or memory ran short.
    #[error(transparent)]
    Core(#[from] ffp_core::CoreError),
    /// A request that has no meaning for the method (a depth for a transparent projection).
    #[error("{0}")]
    Request(String),
    /// The worker threads of [`ffp_core::Limits::threads`] could not be started.
    #[error("cannot start {threads} worker threads: {reason}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// What the system said.
        reason: String,
    },
    /// The caller's [`ffp_core::Control`] was cancelled.
    #[error("cancelled")]
    Cancelled,
}

impl EngineError {
    /// Whether this is a cancellation (not worth an error message).
    #[must_use]
    pub fn is_cancel(&self) -> bool {
        matches!(
            self,
            Self::Cancelled
                | Self::Fourier(ffp_fourier::FourierError::Cancelled)
                | Self::Raycast(ffp_raycast::RaycastError::Cancelled)
                | Self::Io(ffp_io::IoError::Cancelled { .. })
        )
    }
}

/// Results of this crate.
pub type Result<T, E = EngineError> = std::result::Result<T, E>;
