//! Core of ffp: volumes, the view geometry of `CONVENTIONS.md`, interpolation kernels, and the one
//! plane resampler shared by image-space MPR and k-space plane extraction for Fourier projection.
//!
//! ```
//! use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume, mpr::{Mpr, MprOptions}};
//!
//! let dims = Dims::new([32, 32, 32])?;
//! let volume = Volume::from_fn(dims, Spacing::isotropic_mm(1.0), |i| i[2] as f32)?;
//! let rotation = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0)?);
//! let lattice = ImageLattice::covering(&volume, &rotation, None)?;
//! let slice = Mpr::new(&volume).render(&rotation, &lattice, &MprOptions::default())?;
//! assert_eq!(slice.len(), lattice.len());
//! # Ok::<(), ffp_core::CoreError>(())
//! ```

pub mod anatomy;
pub mod control;
pub mod error;
pub mod geometry;
pub mod held;
pub mod kernel;
pub mod lattice;
pub mod memory;
pub mod metrics;
pub mod mpr;
pub mod resample;
pub mod simd;
pub mod volume;

pub use control::Control;
pub use error::{CoreError, Result};
pub use geometry::{Angles, Rotation, ViewTransform};
pub use held::Held;
pub use kernel::{Kernel, KernelSpec};
pub use lattice::ImageLattice;
pub use memory::Limits;
pub use resample::{Edge, Grid3, PlaneSampling, Sample, resample_plane};
pub use volume::{Dims, SharedSamples, Spacing, Volume, VolumeStats};
