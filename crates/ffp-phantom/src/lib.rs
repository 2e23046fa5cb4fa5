//! The built-in phantoms of ffp, generated in parallel at any size and spacing, with exact analytic
//! projections to measure renderers against.
//!
//! | name | what | closed forms |
//! |---|---|---|
//! | `shepp-logan` | the 3D Shepp-Logan head ([`shepp_logan`]: Kak & Slaney geometry, Yu-Ye-Wang contrast) | sum, MIP |
//! | `blobs` | eight rotated anisotropic Gaussians, nearly band-limited ([`blobs`]) | sum, MIP |
//! | `vessels` | an MR-angiography-like vessel tree with Rician noise ([`vessels`]) | none |
//! | `ct-head` | a CT head in HU, air -1000 to metal 3000 ([`ct_head`]) | sum, MIP |
//! | `ct-head-padded` | `ct-head` with -3024 HU outside the reconstruction circle | none |
//!
//! Inputs name them as CONVENTIONS.md writes, `phantom:NAME[:N1xN2xN3[:D1xD2xD3]]` ([`PhantomSpec`]).
//!
//! **Placement.** Each phantom is a function of absolute position in mm, defined in a normalized cube
//! `[-1, 1]^3` and scaled by one number, half the shortest side of the volume box
//! (`min_a(n_a d_a) / 2`, see [`Frame`]): shapes stay true in mm at anisotropic spacing, and the whole
//! object fits in any volume. Voxel `i` sits at `x_a = (i_a - floor(n_a/2)) d_a`.
//!
//! **Sampling.** A generated voxel is the phantom function at the voxel centre (point sampling, no
//! partial-volume averaging); `vessels` adds white noise per voxel.
//!
//! **Analytic references** ([`AnalyticProjection`]): the transparent projection integrates
//! `f - background` along each pixel's ray `s1 r1 + s2 r2 + t r3` over all `t` or a [`DepthRange`],
//! in f64, row-major (`M2` rows of `M1` columns). For ellipsoids it is density x chord length in closed
//! form ([`ellipsoid`]), for Gaussians the closed-form line integral ([`gaussian`]); MIPs are exact for
//! ellipsoids and within 1e-9 of the peak for `blobs`.
//!
//! ```
//! use ffp_core::{Angles, ImageLattice, Rotation};
//! use ffp_phantom::PhantomSpec;
//!
//! let spec: PhantomSpec = "phantom:blobs:64".parse()?;
//! let volume = spec.generate()?;
//! assert_eq!(volume.dims().get(), [64, 64, 64]);
//!
//! let rotation = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0)?);
//! let lattice = ImageLattice::covering(&volume, &rotation, None)?;
//! let scene = spec.scene();
//! if let Some(exact) = scene.analytic() {
//!     let image = exact.analytic_sum(&rotation, &lattice, None);
//!     // The image covers the whole projection, so it holds the whole mass.
//!     let [p1, p2] = lattice.pixel_mm();
//!     let mass: f64 = image.iter().sum::<f64>() * p1 * p2;
//!     assert!((mass - exact.mass()).abs() < 1e-9 * exact.mass());
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod analytic;
pub mod blobs;
pub mod ct_head;
pub mod ellipsoid;
pub mod error;
pub mod frame;
pub mod gaussian;
pub mod phantom;
pub mod shepp_logan;
pub mod spec;
pub mod splitmix;
pub mod vessels;

pub use analytic::{AnalyticProjection, DepthRange, Ray};
pub use ellipsoid::{Ellipsoid, EllipsoidSet};
pub use error::PhantomError;
pub use frame::Frame;
pub use gaussian::{BlobSet, GaussianBlob};
pub use phantom::{Phantom, Scene};
pub use spec::{DEFAULT_SIZE, PhantomSpec, parse_size, parse_spacing};
pub use vessels::VesselTree;
