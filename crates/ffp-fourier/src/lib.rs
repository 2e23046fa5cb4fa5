//! Fast Fourier Projection (Dunne, Napel and Rutt, 1992) with controlled accuracy.
//!
//! # The method
//!
//! By the projection-slice theorem the 2D Fourier transform of the transparent projection
//! `P(s1, s2) = integral f(s1 r1 + s2 r2 + t r3) dt` is the volume's 3D transform on the central plane
//! spanned by `r1, r2`: `P^(q1, q2) = F(q1 r1 + q2 r2)`. CONVENTIONS.md defines the exact discrete
//! answer as the inverse 2D DFT (normalized by `1 / (M1 p1 M2 p2)`) of the volume's DTFT
//! `F(k) = d1 d2 d3 sum_i A[i] exp(-2 pi i k . x_i)` at `k = (a / (M1 p1)) r1 + (b / (M2 p2)) r2`, zero
//! outside the Nyquist box `|k_a| <= 1 / (2 d_a)`.
//!
//! In the paper's notation the plane frequency `nu` (cycles per pixel) maps to the sample frequency
//! `nu T^-T` with `T = S_R R S_S^-1` (see [`ffp_core::ViewTransform`]); on a grid zero-padded to `L`
//! samples that is grid index `kappa_a = k_a d_a L_a`.
//!
//! Evaluating `F` on the plane is a type-2 nonuniform FFT whose expensive half is the same for every
//! view, so it is done once ([`Spectrum::prepare`]): crop to the support plus one zero guard voxel
//! on each side ([`spectrum::GUARD`]), divide by the kernel's
//! Fourier transform (deapodization), zero-pad by `sigma`, real-to-complex 3D FFT keeping the
//! Hermitian half. Per view ([`Projector::render`]) the plane is interpolated with a compact kernel
//! through ffp-core's one plane resampler (half the plane: the rest is its conjugate), multiplied by
//! the phase of the crop's shift, and inverse transformed in 2D with a complex-to-real FFT. With an
//! exponential-of-semicircle kernel of width `w` the error falls exponentially with `w`, so
//! [`Accuracy::Tolerance`] buys exactly the accuracy asked for.
//!
//! ```
//! use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume};
//! use ffp_fourier::{PrepareOptions, Projector, Spectrum};
//!
//! let v = Volume::from_fn(Dims::new([16, 16, 16])?, Spacing::isotropic_mm(1.0), |i| {
//!     if i.iter().all(|&x| (4..12).contains(&x)) { 1.0 } else { 0.0 }
//! })?;
//! let spectrum = Spectrum::prepare(&v, &PrepareOptions::default(), &ffp_core::Control::none())?;
//! let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0)?);
//! let lattice = ImageLattice::covering(&v, &r, None)?;
//! let (image, _report) = Projector::new(&spectrum).render_image(&r, &lattice)?;
//! let mass: f64 = image.iter().map(|&x| f64::from(x)).sum();
//! assert!((mass - 512.0).abs() < 1e-3 * 512.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod accuracy;
pub mod bandlimit;
pub mod cue;
pub mod error;
pub mod fft3;
pub mod preprocess;
pub mod project;
pub mod reference;
pub mod spectrum;

pub use accuracy::{Accuracy, KernelFamily, Setting};
pub use cue::{Cue, Light};
pub use error::{FourierError, Result};
pub use preprocess::{CropBox, Preprocess};
pub use project::{Projector, ViewReport};
pub use spectrum::{PrepareOptions, PrepareReport, Spectrum};
