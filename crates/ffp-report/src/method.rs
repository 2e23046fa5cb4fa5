//! The methods under test, each with its setting, and one timed, measured view of each.

use std::time::Instant;

use ffp_core::{Control, ImageLattice, Rotation, Volume};
use ffp_fourier::{Accuracy, KernelFamily, PrepareOptions, Preprocess, Projector, Spectrum};
use ffp_raycast::{
    Interpolation, RayCaster, RayMethod, RayOptions, Sampling, SamplingOptions, Skipping,
};

use crate::Result;
use crate::measure::{Repeats, time_after_warm_up, time_view};

/// A renderer and its setting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Fourier projection.
    Ffp(Accuracy),
    /// Ray casting.
    Ray(RayOptions),
}

impl Method {
    /// The seed paper's Fourier projection: trilinear, no oversampling, no deapodization.
    pub const PAPER: Self = Self::Ffp(Accuracy::Paper);
    /// Trilinear k-space interpolation with oversampling 2 and the separable sinc^2 correction.
    pub const TRILINEAR_OS2: Self = Self::Ffp(Accuracy::Manual {
        family: KernelFamily::Linear,
        width: None,
        sigma: 2.0,
        deapodize: true,
    });

    /// Fourier projection at `--tol tol`.
    #[must_use]
    pub fn tol(tol: f64) -> Self {
        Self::Ffp(Accuracy::Tolerance(tol))
    }

    /// Ray casting with `method`, `sampling` and `interpolation` (bricks on, as by default).
    #[must_use]
    pub fn ray(method: RayMethod, sampling: Sampling, interpolation: Interpolation) -> Self {
        Self::Ray(RayOptions {
            method,
            sampling: SamplingOptions {
                sampling,
                interpolation,
                skipping: Skipping::Bricks,
            },
        })
    }

    /// Joseph's ray-cast sum (the ray caster's default).
    #[must_use]
    pub fn joseph_sum() -> Self {
        Self::ray(RayMethod::Sum, Sampling::Slices, Interpolation::Trilinear)
    }

    /// `ffp` or `ray`.
    #[must_use]
    pub fn family(&self) -> &'static str {
        match self {
            Self::Ffp(_) => "ffp",
            Self::Ray(_) => "ray",
        }
    }

    /// A short label for tables and legends.
    #[must_use]
    pub fn label(&self) -> String {
        match self {
            Self::Ffp(Accuracy::Paper) => "ffp paper (trilinear, sigma 1)".to_owned(),
            Self::Ffp(Accuracy::Tolerance(t)) => format!("ffp --tol {t:.0e}"),
            Self::Ffp(Accuracy::Manual {
                family,
                width,
                sigma,
                deapodize,
            }) => {
                let k = match family {
                    KernelFamily::Linear => "trilinear".to_owned(),
                    KernelFamily::Cubic => "cubic".to_owned(),
                    KernelFamily::ExpSemicircle => format!("ES w{}", width.unwrap_or(6)),
                    KernelFamily::KaiserBessel => format!("KB w{}", width.unwrap_or(6)),
                };
                let dea = if *deapodize { " + deapod." } else { "" };
                format!("ffp {k}, sigma {sigma}{dea}")
            }
            Self::Ray(o) => {
                let s = match o.sampling.sampling {
                    Sampling::Slices => "Joseph slices".to_owned(),
                    Sampling::StepMm(h) => format!("step {h} mm"),
                };
                let i = match o.sampling.interpolation {
                    Interpolation::Trilinear => "trilinear",
                    Interpolation::Cubic => "cubic",
                };
                format!("ray {} ({s}, {i})", o.method.name())
            }
        }
    }
}

/// One measured view.
#[derive(Debug, Clone)]
pub struct Measured {
    /// The image (row-major, `M2` rows of `M1`).
    pub image: Vec<f32>,
    /// One-time preparation, ms (spectrum for `ffp`, bricks for ray casting).
    pub prepare_ms: f64,
    /// Median per-view time, ms.
    pub view_ms: f64,
    /// What the renderer chose (kernel, sigma) or did.
    pub detail: String,
    /// Bytes of the prepared spectrum (`ffp`) or 0.
    pub spectrum_bytes: u64,
}

/// Prepares `method` for `volume` and renders the view `repeats` times after a warm-up; returns
/// the last image and the median view time.
///
/// # Errors
/// What the renderer refuses (memory, a bad setting).
pub fn measure(
    volume: &Volume<f32>,
    rotation: &Rotation,
    lattice: &ImageLattice,
    method: &Method,
    preprocess: Preprocess,
    repeats: Repeats,
) -> Result<Measured> {
    let mut image = vec![0.0f32; lattice.len()];
    match method {
        Method::Ffp(accuracy) => {
            let t = Instant::now();
            let spectrum = Spectrum::prepare(
                volume,
                &PrepareOptions {
                    accuracy: *accuracy,
                    preprocess,
                    ..PrepareOptions::default()
                },
                &ffp_core::Control::none(),
            )?;
            let prepare_ms = t.elapsed().as_secs_f64() * 1e3;
            let mut projector = Projector::new(&spectrum);
            // One checked view first: the timed ones repeat it exactly and cannot fail differently.
            projector.render(rotation, lattice, &mut image)?;
            let view_ms = time_view(repeats, || {
                let _ = projector.render(rotation, lattice, &mut image);
            });
            let r = spectrum.report();
            Ok(Measured {
                image,
                prepare_ms,
                view_ms,
                detail: format!("{}, sigma {}", r.kernel, r.sigma),
                spectrum_bytes: r.spectrum_bytes,
            })
        }
        Method::Ray(options) => {
            let t = Instant::now();
            let caster = RayCaster::new(volume)?;
            let prepare_ms = t.elapsed().as_secs_f64() * 1e3;
            // The warm-up shows errors (a bad step); the timed calls repeat it exactly.
            let t = Instant::now();
            caster.render_into(rotation, lattice, options, &mut image, &Control::none())?;
            let warm_ms = t.elapsed().as_secs_f64() * 1e3;
            let view_ms = time_after_warm_up(repeats, warm_ms, || {
                let _ =
                    caster.render_into(rotation, lattice, options, &mut image, &Control::none());
            });
            Ok(Measured {
                image,
                prepare_ms,
                view_ms,
                detail: String::new(),
                spectrum_bytes: 0,
            })
        }
    }
}
