//! The error type of the ray caster.

use ffp_core::CoreError;
use thiserror::Error;

/// Everything that can go wrong when asking for a ray-cast image. Each variant says whose fault it is.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum RaycastError {
    /// The caller's argument: a sampling step that is not a positive finite number of millimetres.
    #[error("ray step {0:?} mm must be positive and finite")]
    BadStep(f64),
    /// The caller's argument (or a resource limit): the step is so small against the volume that one
    /// ray would take more samples than allowed.
    #[error(
        "ray step {step_mm:?} mm needs {samples:.3e} samples per ray, more than the {limit:.0e} allowed"
    )]
    TooManySamples {
        /// The step asked for.
        step_mm: f64,
        /// Samples the longest ray would take.
        samples: f64,
        /// The most allowed.
        limit: f64,
    },
    /// The caller's request (or a resource limit): the whole image would take more samples than
    /// allowed, so that the render would run for many minutes.
    #[error(
        "this ray-cast image needs about {samples:.3e} samples of {taps} voxel reads ({rays} rays), more than the {limit:.0e} reads allowed; use coarser pixels, a larger ray step or a smaller image"
    )]
    TooMuchWork {
        /// Samples the image would take, estimated from its rays and their chords.
        samples: f64,
        /// Voxel reads a sample takes.
        taps: u32,
        /// Rays of the image.
        rays: usize,
        /// The most voxel reads allowed.
        limit: f64,
    },
    /// The input data: voxel values so large that ray sums would exceed float32's range.
    #[error(
        "voxel values up to {max_abs:.3e} give ray sums up to {bound:.3e} (value x mm), beyond float32's 3.4e38; rescale the volume"
    )]
    Overflow {
        /// Largest voxel magnitude.
        max_abs: f64,
        /// Its product with the longest path a ray sums over, mm.
        bound: f64,
    },
    /// The input data: voxel values and spacings so small that ray sums would fall into float32's
    /// subnormal range, where they lose their precision.
    #[error(
        "voxel values up to {max_abs:.3e} give ray sums of at most {bound:.3e} (value x mm), too close to float32's smallest normal 1.2e-38 (they would be subnormal); rescale the volume or its spacing"
    )]
    Underflow {
        /// Largest voxel magnitude.
        max_abs: f64,
        /// Its product with the longest path a ray sums over, mm.
        bound: f64,
    },
    /// The caller's argument: a slab thickness that is negative or not finite, or a depth that is not
    /// finite.
    #[error(
        "slab of thickness {thickness_mm:?} mm at depth {depth_mm:?} mm: thickness must be >= 0 and both finite"
    )]
    BadSlab {
        /// Thickness asked for.
        thickness_mm: f64,
        /// Depth asked for.
        depth_mm: f64,
    },
    /// The caller's argument: a shading light or depth weight that is not finite.
    #[error("shading light {light_mm:?} mm and depth weight {depth_weight:?} must be finite")]
    BadShading {
        /// The light asked for, `S (l1, l2, l3)`.
        light_mm: [f64; 3],
        /// The depth weight asked for.
        depth_weight: [f64; 2],
    },
    /// The caller's argument: the output buffer does not hold one value per pixel.
    #[error("output buffer has {got} values but the image has {want} pixels")]
    OutputLength {
        /// Pixels of the lattice.
        want: usize,
        /// Length of the buffer given.
        got: usize,
    },
    /// The caller's request: the render was cancelled through its
    /// [`Control`](ffp_core::Control) before it finished.
    #[error("render cancelled")]
    Cancelled,
    /// A resource limit or bad core value, from `ffp-core` (for example the memory for the image).
    #[error(transparent)]
    Core(#[from] CoreError),
}

/// Result alias for the ray caster.
pub type Result<T, E = RaycastError> = std::result::Result<T, E>;
