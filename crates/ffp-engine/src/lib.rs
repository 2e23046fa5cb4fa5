//! The library surface of ffp: load a volume, prepare a renderer once, render any view.
//!
//! Every caller (the `ffp` command line, the workstation window, the Python package) goes
//! through the same few types:
//!
//! - [`Source`] names an input (`phantom:NAME[:SIZE[:SPACING]]` or a file or DICOM folder) and
//!   [`Source::load`] reads it into a [`Loaded`] volume;
//! - [`Method`] says how to render: Fourier projection at a tolerance, ray casting (`sum`,
//!   `mip`, `minip`, `mean`, the band-limited `sum`), thick slabs, MPR;
//! - [`Renderer::prepare`] does the once-per-volume work (the spectrum, the ray caster's bricks)
//!   and [`Renderer::render`] renders any [`View`] (rotation, lattice, depth) into an [`Image`]:
//!   `M2 x M1` float pixels, their lattice, and a [`ViewReport`] of what was computed and
//!   skipped; [`Renderer::render_into`] writes into the caller's buffer instead;
//! - [`MethodRequest`] names a method and its options as the command line and the Python
//!   package spell them, and [`json`] gives their `--json` accounts;
//! - [`Control`] carries progress and cancel into every long call, [`Limits`] the memory budget
//!   and thread count; the library reads no environment variable.
//!
//! Prepare Fourier projection once, render a turntable, then ray-cast the MIP of one view on the
//! same lattice:
//!
//! ```
//! use ffp_engine::{Control, Limits, Method, RayMethod, Renderer, Source, View};
//!
//! let volume = Source::parse("phantom:shepp-logan:48").load(&Default::default(), &Control::none())?.volume;
//! let views = View::turntable(&volume, 12)?;
//! let mut ffp = Renderer::prepare(volume.clone(), Method::ffp(1e-3), &Limits::system(), &Control::none())?;
//! let turntable = ffp.render_all(&views, &Control::none())?;
//! let mip = Renderer::prepare(volume, Method::ray(RayMethod::Mip), &Limits::system(), &Control::none())?.render(&views[3])?;
//! # assert_eq!(turntable.len(), 12);
//! # assert_eq!(mip.lattice, turntable[3].lattice);
//! # Ok::<(), ffp_engine::EngineError>(())
//! ```

pub mod anatomy;
pub mod ct;
mod error;
pub mod json;
mod method;
mod renderer;
pub mod request;
mod source;

pub use error::{EngineError, Result};
pub use method::Method;
pub use renderer::{
    Image, PrepareDetails, PrepareReport, Renderer, View, ViewDetails, ViewReport, covering_all,
    lattice_for, turntable, turntable_about_vertical,
};
pub use request::{HuDecision, MethodName, MethodRequest, Spelling};
pub use source::{Loaded, Source};

pub use anatomy::Anatomy;
pub use ffp_core::anatomy::AnatomicalView;
pub use ffp_core::{Angles, Control, ImageLattice, KernelSpec, Limits, Rotation, Volume};
pub use ffp_fourier::{Accuracy, KernelFamily, PrepareOptions, Preprocess};
pub use ffp_io::ReadOptions;
pub use ffp_raycast::{Interpolation, RayMethod, RayOptions, Sampling, SamplingOptions, Skipping};

/// The README's library example (its `rust` block), run as a doctest so that it stays true.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeLibraryExample;
