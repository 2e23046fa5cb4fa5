//! Accuracy control: from a requested tolerance to a kernel width and oversampling at least cost.
//!
//! Per view the cost is the gather, `w^3` taps per plane sample (the 2D FFT does not depend on the
//! setting); preparation time and memory grow as `sigma^3`. So the rule picks the smallest width `w`
//! whose predicted error at an oversampling that fits the memory budget meets the tolerance, and of
//! those the smallest `sigma`.
//!
//! The predictions, [`PREDICTED_ERROR`], are measured, not estimated: the worst relative L2 error
//! against the direct DFT over hard-edged, textured test objects (all frequencies present) at oblique
//! views, isotropic and anisotropic, odd, even and prime sizes, times a safety factor of 1.25
//! (`cargo run --release -p ffp-fourier --example calibrate` regenerates the measurements). They follow
//! the exponential-of-semicircle estimate of Barnett et al. (FINUFFT), error about
//! `exp(-pi w sqrt(1 - 1/sigma))`, down to the float32 floor.

use ffp_core::KernelSpec;
use ffp_core::kernel::{ExpSemicircle, KaiserBessel};

use crate::{FourierError, Result};

/// The smallest relative L2 error that float32 storage and arithmetic deliver reliably: the float32
/// FFT of the padded volume and float32 taps leave 1.3e-7 to 2.6e-7 on the calibration objects.
pub const FLOAT32_FLOOR: f64 = 5e-7;

/// The oversampling factors `--tol` chooses from, smallest first.
pub const SIGMAS: [f64; 3] = [1.25, 1.5, 2.0];

/// Smallest width in [`PREDICTED_ERROR`].
pub const MIN_WIDTH: usize = 2;

/// Predicted worst-case relative L2 error of the exponential-of-semicircle kernel for widths
/// `MIN_WIDTH..` (columns) at each of [`SIGMAS`] (rows); see the module docs.
pub const PREDICTED_ERROR: [[f64; 9]; 3] = [
    [
        1.1e-1, 2.1e-2, 5.1e-3, 5.3e-4, 1.6e-4, 5.8e-5, 1.5e-5, 2.1e-6, 4.6e-7,
    ],
    [
        1.1e-1, 1.5e-2, 3.3e-3, 4.6e-4, 5.6e-5, 5.8e-6, 8.4e-7, 3.3e-7, 2.4e-7,
    ],
    [
        7.4e-2, 7.6e-3, 8.8e-4, 1.1e-4, 1.0e-5, 9.8e-7, 1.8e-7, 1.9e-7, 1.6e-7,
    ],
];

/// A kernel family for a manual setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KernelFamily {
    /// Trilinear (the seed paper's interpolator).
    Linear,
    /// Keys' cubic convolution.
    Cubic,
    /// Exponential of semicircle.
    ExpSemicircle,
    /// Kaiser-Bessel.
    KaiserBessel,
}

/// What the user asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Accuracy {
    /// A relative L2 error of at most `E` against the exact discrete answer, at least cost.
    Tolerance(f64),
    /// A fixed kernel and oversampling; `width` only for the gridding kernels (default 6).
    Manual {
        /// Kernel family.
        family: KernelFamily,
        /// Taps per axis for the gridding kernels.
        width: Option<usize>,
        /// Oversampling factor (1 = no zero-padding).
        sigma: f64,
        /// Divide the volume by the kernel's Fourier transform before the FFT.
        deapodize: bool,
    },
    /// The 1992 paper's method: trilinear k-space interpolation, no oversampling, no correction.
    Paper,
}

impl Default for Accuracy {
    fn default() -> Self {
        Self::Tolerance(1e-3)
    }
}

/// A resolved setting: what the preparation and the views will use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setting {
    /// The k-space interpolation kernel.
    pub kernel: KernelSpec,
    /// Oversampling factor requested (the padded sizes round it up to FFT-friendly sizes).
    pub sigma: f64,
    /// Whether the volume is divided by the kernel's transform.
    pub deapodize: bool,
    /// The tolerance asked for, if any.
    pub tolerance: Option<f64>,
    /// The error the calibration table predicts for this setting, if it is a tolerance setting.
    pub predicted_error: Option<f64>,
}

/// The smallest width whose predicted error at `sigma` (one of [`SIGMAS`]) is at most `tol`, with
/// that prediction; `None` below the float32 floor of that oversampling.
#[must_use]
pub fn width_for(tol: f64, sigma: f64) -> Option<(usize, f64)> {
    let row = SIGMAS.iter().position(|&s| (s - sigma).abs() < 1e-12)?;
    PREDICTED_ERROR[row]
        .iter()
        .enumerate()
        .find(|(_, e)| **e <= tol)
        .map(|(i, e)| (i + MIN_WIDTH, *e))
}

impl Accuracy {
    /// Resolves the request. `fits(sigma)` says whether the spectrum at that oversampling fits the
    /// memory budget; a tolerance picks only oversamplings that fit.
    ///
    /// # Errors
    /// [`FourierError::BadTolerance`], [`FourierError::BadOversampling`], or a kernel error.
    pub fn resolve(&self, fits: &dyn Fn(f64) -> bool) -> Result<Setting> {
        match *self {
            Self::Tolerance(tol) => {
                if !(tol.is_finite() && (FLOAT32_FLOOR..=0.1 + 1e-12).contains(&tol)) {
                    return Err(FourierError::BadTolerance(tol));
                }
                let mut best: Option<(usize, f64, f64)> = None;
                let mut any: Option<(usize, f64, f64)> = None;
                for sigma in SIGMAS {
                    let Some((w, predicted)) = width_for(tol, sigma) else {
                        continue;
                    };
                    if any.is_none_or(|(bw, _, _)| w < bw) {
                        any = Some((w, sigma, predicted));
                    }
                    if fits(sigma) && best.is_none_or(|(bw, _, _)| w < bw) {
                        best = Some((w, sigma, predicted));
                    }
                }
                // Nothing fits the budget: take the leanest oversampling that meets the tolerance;
                // preparation then reports the memory it needs.
                let lean = SIGMAS
                    .iter()
                    .find_map(|&sg| width_for(tol, sg).map(|(w, e)| (w, sg, e)));
                let Some((w, sigma, predicted)) = best.or(lean).or(any) else {
                    return Err(FourierError::BadTolerance(tol));
                };
                Ok(Setting {
                    kernel: KernelSpec::ExpSemicircle(ExpSemicircle::for_oversampling(w, sigma)?),
                    sigma,
                    deapodize: true,
                    tolerance: Some(tol),
                    predicted_error: Some(predicted),
                })
            }
            Self::Manual {
                family,
                width,
                sigma,
                deapodize,
            } => {
                if !(sigma.is_finite() && (1.0..=4.0).contains(&sigma)) {
                    return Err(FourierError::BadOversampling(sigma));
                }
                let w = width.unwrap_or(6);
                let gridding_sigma = sigma.max(1.0 + 1e-9);
                let kernel = match family {
                    KernelFamily::Linear => KernelSpec::Linear,
                    KernelFamily::Cubic => KernelSpec::Cubic,
                    KernelFamily::ExpSemicircle => KernelSpec::ExpSemicircle(
                        ExpSemicircle::for_oversampling(w, gridding_sigma)?,
                    ),
                    KernelFamily::KaiserBessel => {
                        KernelSpec::KaiserBessel(KaiserBessel::for_oversampling(w, gridding_sigma)?)
                    }
                };
                Ok(Setting {
                    kernel,
                    sigma,
                    deapodize,
                    tolerance: None,
                    predicted_error: None,
                })
            }
            Self::Paper => Ok(Setting {
                kernel: KernelSpec::Linear,
                sigma: 1.0,
                deapodize: false,
                tolerance: None,
                predicted_error: None,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn predictions_fall_with_width_to_the_floor() {
        for row in PREDICTED_ERROR {
            for pair in row.windows(2).take(6) {
                assert!(pair[1] < pair[0], "{row:?}");
            }
        }
        assert_eq!(width_for(1e-3, 2.0), Some((4, 8.8e-4)));
        assert!(width_for(1e-7, 2.0).is_none());
    }

    #[test]
    fn picks_least_width_then_least_sigma() {
        let s = Accuracy::Tolerance(1e-3).resolve(&|_| true).unwrap();
        assert_eq!((s.kernel.width(), s.sigma), (4, 2.0));
        let s = Accuracy::Tolerance(1e-2).resolve(&|_| true).unwrap();
        assert_eq!((s.kernel.width(), s.sigma), (3, 2.0));
        // A budget that only fits the smallest oversampling.
        let lean = Accuracy::Tolerance(1e-3).resolve(&|sg| sg <= 1.25).unwrap();
        assert_eq!((lean.kernel.width(), lean.sigma), (5, 1.25));
        let at_floor = Accuracy::Tolerance(FLOAT32_FLOOR)
            .resolve(&|_| true)
            .unwrap();
        assert!(at_floor.predicted_error.unwrap() <= FLOAT32_FLOOR);
    }

    #[test]
    fn rejects_impossible_requests() {
        assert!(Accuracy::Tolerance(1e-9).resolve(&|_| true).is_err());
        assert!(Accuracy::Tolerance(0.5).resolve(&|_| true).is_err());
        assert!(Accuracy::Tolerance(f64::NAN).resolve(&|_| true).is_err());
        let bad = Accuracy::Manual {
            family: KernelFamily::Linear,
            width: None,
            sigma: 0.5,
            deapodize: false,
        };
        assert!(bad.resolve(&|_| true).is_err());
    }
}
