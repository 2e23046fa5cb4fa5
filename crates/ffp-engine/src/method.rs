//! What to render: a method and its options.

use ffp_core::KernelSpec;
use ffp_fourier::{Accuracy, PrepareOptions};
use ffp_raycast::{RayMethod, RayOptions, SamplingOptions};

/// A rendering method with its options. Each prepares once per volume (the spectrum, the ray
/// caster's bricks, the slicer's fill value) and then renders any view.
#[derive(Debug, Clone, PartialEq)]
// A gridding kernel carries its tap polynomials inline (`KernelSpec`); a method is made once
// per renderer, so its size costs nothing and boxing would only burden callers.
#[allow(clippy::large_enum_variant)]
pub enum Method {
    /// Fast Fourier projection: the transparent (line-integral) projection, band-limited to the
    /// pixels, at the accuracy asked for. The renderer's [`ffp_core::Limits`] replace
    /// `options.limits`.
    Ffp(PrepareOptions),
    /// Ray casting of whole rays: `sum` (the line integral, point-sampled at the pixels), `mip`,
    /// `minip`, `mean`.
    Ray(RayOptions),
    /// The ray-cast `sum` band-limited to the pixels as [`Method::Ffp`]'s image is: rendered on
    /// pixels no coarser than the voxels, then low-passed (`ffp_fourier::bandlimit`).
    SumBandLimited(SamplingOptions),
    /// A thick slab of `thickness_mm` around the view's depth, reduced by `mode`.
    Slab {
        /// Thickness, mm (0 for `mip`, `minip`, `mean` is the MPR slice itself).
        thickness_mm: f64,
        /// `sum`, `mip`, `minip` or `mean` over the slab.
        mode: RayMethod,
        /// How the rays sample.
        sampling: SamplingOptions,
    },
    /// A multiplanar reformat: the slice at the view's depth, interpolated by `kernel`.
    Mpr(KernelSpec),
}

impl Method {
    /// Fourier projection at the relative L2 tolerance `tol` (all else default).
    #[must_use]
    pub fn ffp(tol: f64) -> Self {
        Self::Ffp(PrepareOptions {
            accuracy: Accuracy::Tolerance(tol),
            ..PrepareOptions::default()
        })
    }

    /// Ray casting of whole rays by `method` with default sampling (Joseph slices, trilinear,
    /// brick skipping).
    #[must_use]
    pub fn ray(method: RayMethod) -> Self {
        Self::Ray(RayOptions::new(method))
    }

    /// Trilinear MPR.
    #[must_use]
    pub fn mpr() -> Self {
        Self::Mpr(KernelSpec::Linear)
    }

    /// The method's short name, as the command line spells it (`ffp`, `sum`, `mip`, `mpr`, ...),
    /// with the slab's mode and thickness.
    #[must_use]
    pub fn name(&self) -> String {
        match self {
            Self::Ffp(_) => "ffp".to_owned(),
            Self::Ray(o) => o.method.name().to_owned(),
            Self::SumBandLimited(_) => "sum".to_owned(),
            Self::Slab {
                thickness_mm, mode, ..
            } => format!("slab {} {thickness_mm:.1} mm", mode.name()),
            Self::Mpr(_) => "mpr".to_owned(),
        }
    }

    /// Whether the method takes a depth (MPR and slabs) rather than whole rays.
    #[must_use]
    pub fn has_depth(&self) -> bool {
        matches!(self, Self::Slab { .. } | Self::Mpr(_))
    }
}
