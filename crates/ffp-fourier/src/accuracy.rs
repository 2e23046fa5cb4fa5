//! Accuracy control: from a requested tolerance to a kernel width and oversampling at least cost.
//!
//! Per view the cost is the gather of the plane's stencils (the 2D FFT does not depend on the
//! setting). It is bound by memory traffic as much as by the `w^3` taps: a plane at a new angle
//! reads lines of the spectrum no earlier view brought into cache, and how many grows with the
//! oversampling as much as with the width, while the taps cost one 8-lane vector chunk per 4 of a
//! line. Neither alone predicts the cost, so the rule takes, of the settings whose predicted error
//! meets the tolerance at an oversampling that fits the memory budget, the one of least measured
//! view cost, [`VIEW_COST`] ([`VIEW_COST_CUED`] for a spectrum prepared for depth-cued and shaded
//! views); within [`COST_TIE`] of it, the smaller `sigma` (preparation time and memory grow as
//! `sigma^3`).
//!
//! The predictions, [`PREDICTED_ERROR`], are measured, not estimated: the worst relative L2 error
//! against the direct DFT over hard-edged, textured test objects (all frequencies present) at oblique
//! views, isotropic and anisotropic, odd, even and prime sizes, and slabs that fill their short
//! axis (whose mass sits on the transformed box's faces; a 512x512x4 one seen along that axis, its
//! exact answer the plain sum, sets most of the sigma = 1.25 row), times a
//! safety factor of 1.25 (`cargo run --release -p ffp-fourier --example calibrate` regenerates the
//! measurements); an entry is the larger of this and the previous calibration (before the guard
//! voxels of `spectrum::GUARD`), so the table only ever grew. They follow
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
        1.7e-1, 3.4e-2, 6.3e-3, 1.4e-3, 3.5e-4, 7.2e-5, 1.9e-5, 5.3e-6, 1.5e-6,
    ],
    [
        1.4e-1, 1.5e-2, 3.3e-3, 4.6e-4, 5.6e-5, 9.9e-6, 1.5e-6, 4.0e-7, 2.8e-7,
    ],
    [
        9.4e-2, 8.9e-3, 8.8e-4, 1.1e-4, 1.0e-5, 1.1e-6, 2.7e-7, 2.2e-7, 2.2e-7,
    ],
];

/// Measured per-view cost of each setting of [`PREDICTED_ERROR`] (same rows and columns), relative
/// to `w = 4, sigma = 2`: median views of turntables of a 256^3 ball on a 256^2 image on this 2-core
/// machine, `cargo run --release -p ffp-fourier --example view_cost`, each entry the median of
/// three runs (single runs moved entries by up to 20%), remeasured once the interior taps were
/// summed in AVX2 registers. Smaller oversampling is cheaper at every width up to 9; each further
/// 4 taps per line take another 8-lane chunk (the steps at `w = 5` and `w = 9`).
pub const VIEW_COST: [[f64; 9]; 3] = [
    [0.60, 0.76, 0.82, 1.10, 1.20, 1.37, 1.55, 2.28, 2.67],
    [0.61, 0.82, 0.85, 1.19, 1.33, 1.50, 1.76, 2.32, 2.64],
    [0.70, 0.86, 1.00, 1.41, 1.71, 1.89, 2.24, 4.08, 4.39],
];

/// Measured per-view cost of depth-cued and shaded views (`--depth-cue 0.7 --light 1,1,1`: the
/// value and its derivative along the view from the same taps) at each setting of
/// [`PREDICTED_ERROR`], relative to the same plain `w = 4, sigma = 2` view as [`VIEW_COST`]:
/// `FFP_CUED=1 cargo run --release -p ffp-fourier --example view_cost`, each entry the median of
/// three runs. A jet's tap costs more than a plain one, so the width weighs more than in
/// [`VIEW_COST`]: from `w = 4` to `w = 5` a cued view costs 1.6 to 2 times more (the second
/// 8-lane chunk per line, carried through value and derivative accumulators), so at `--tol 1e-3`
/// the cheapest cued setting is `w = 5, sigma = 1.5`, not the `w = 6, sigma = 1.25` the plain
/// table would pick.
pub const VIEW_COST_CUED: [[f64; 9]; 3] = [
    [0.69, 0.77, 0.89, 1.66, 2.00, 2.61, 2.71, 4.16, 4.39],
    [0.70, 0.96, 1.11, 1.81, 2.43, 2.84, 2.96, 4.50, 4.76],
    [0.83, 1.05, 1.17, 2.28, 2.66, 3.29, 3.44, 4.92, 5.58],
];

/// Settings whose [`VIEW_COST`] is within this factor of the cheapest count as tied (the table's
/// run-to-run spread on this shared machine); of tied settings the one of smaller `sigma` wins.
pub const COST_TIE: f64 = 1.05;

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

/// How much larger a depth-cued view's error is than a plain view's at oversampling `sigma`, at
/// most: the depth-weighted spectrum is the derivative of the gridded one, under which each
/// aliased replica of the padded grid, centred `L` away, weighs its depth `x + m L` against the
/// object's `x`, up to `(1 - 1/(2 sigma)) / (1/(2 sigma)) = 2 sigma - 1` times more. Measured on the
/// test objects of `tests/cued.rs` at `C = 1` the worst view at `w = 4, sigma = 2` erred 1.7 times
/// its plain prediction, within the bound's 3.
#[must_use]
pub fn derivative_factor(sigma: f64) -> f64 {
    (2.0 * sigma - 1.0).max(1.0)
}

/// Of the settings whose predicted error is at most `tol` at an oversampling that `fits`, the one of
/// least [`VIEW_COST`], preferring the smaller `sigma` within [`COST_TIE`]: `(w, sigma, predicted)`.
/// With `derivative` the predictions are those of depth-cued views ([`derivative_factor`]) and
/// the costs theirs ([`VIEW_COST_CUED`]).
fn cheapest(tol: f64, fits: &dyn Fn(f64) -> bool, derivative: bool) -> Option<(usize, f64, f64)> {
    let costs = if derivative {
        &VIEW_COST_CUED
    } else {
        &VIEW_COST
    };
    let mut candidates: Vec<(usize, f64, f64, f64)> = Vec::new();
    for (row, &sigma) in SIGMAS.iter().enumerate() {
        if !fits(sigma) {
            continue;
        }
        let factor = if derivative {
            derivative_factor(sigma)
        } else {
            1.0
        };
        for (col, &e) in PREDICTED_ERROR[row].iter().enumerate() {
            let e = e * factor;
            if e <= tol {
                candidates.push((col + MIN_WIDTH, sigma, e, costs[row][col]));
            }
        }
    }
    let least = candidates.iter().map(|c| c.3).fold(f64::INFINITY, f64::min);
    candidates
        .into_iter()
        .filter(|c| c.3 <= least * COST_TIE)
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.3.total_cmp(&b.3)))
        .map(|(w, sigma, e, _)| (w, sigma, e))
}

impl Accuracy {
    /// Resolves the request. `fits(sigma)` says whether the spectrum at that oversampling fits the
    /// memory budget; a tolerance picks only oversamplings that fit.
    ///
    /// # Errors
    /// [`FourierError::BadTolerance`], [`FourierError::BadOversampling`], or a kernel error.
    pub fn resolve(&self, fits: &dyn Fn(f64) -> bool) -> Result<Setting> {
        self.resolve_for(fits, false)
    }

    /// [`Accuracy::resolve`] for views that may be depth-cued (`derivative`): a tolerance then
    /// picks, of the settings whose depth-cued prediction ([`derivative_factor`]) meets it, the
    /// one of least cued view cost ([`VIEW_COST_CUED`]).
    ///
    /// # Errors
    /// As [`Accuracy::resolve`]; with `derivative`, also a tolerance that no setting's depth-cued
    /// prediction meets above the float32 floor.
    pub fn resolve_for(&self, fits: &dyn Fn(f64) -> bool, derivative: bool) -> Result<Setting> {
        match *self {
            Self::Tolerance(tol) => {
                if !(tol.is_finite() && (FLOAT32_FLOOR..=0.1 + 1e-12).contains(&tol)) {
                    return Err(FourierError::BadTolerance(tol));
                }
                let (w, sigma, predicted) = cheapest(tol, fits, derivative)
                    // Nothing fits the budget: take the leanest oversampling that meets the
                    // tolerance; preparation then reports the memory it needs.
                    .or_else(|| {
                        SIGMAS.iter().find_map(|&sg| {
                            let factor = if derivative {
                                derivative_factor(sg)
                            } else {
                                1.0
                            };
                            width_for(tol / factor, sg).map(|(w, e)| (w, sg, e * factor))
                        })
                    })
                    .ok_or(FourierError::BadTolerance(tol))?;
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
    fn picks_the_cheapest_setting_that_meets_the_tolerance() {
        for tol in [1e-1, 1.3e-2, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, FLOAT32_FLOOR] {
            let s = Accuracy::Tolerance(tol).resolve(&|_| true).unwrap();
            let (w, sigma) = (s.kernel.width(), s.sigma);
            let row = SIGMAS.iter().position(|&x| x == sigma).unwrap();
            let cost = VIEW_COST[row][w - MIN_WIDTH];
            assert!(s.predicted_error.unwrap() <= tol);
            // No setting that meets the tolerance is cheaper by more than the tie margin.
            for (r, errors) in PREDICTED_ERROR.iter().enumerate() {
                for (c, &e) in errors.iter().enumerate() {
                    if e <= tol {
                        assert!(
                            cost <= VIEW_COST[r][c] * COST_TIE,
                            "tol {tol}: w{w} s{sigma}"
                        );
                    }
                }
            }
        }
        let s = Accuracy::Tolerance(1e-3).resolve(&|_| true).unwrap();
        assert_eq!((s.kernel.width(), s.sigma), (4, 2.0));
        let s = Accuracy::Tolerance(1e-2).resolve(&|_| true).unwrap();
        assert_eq!((s.kernel.width(), s.sigma), (4, 1.25));
        let s = Accuracy::Tolerance(1e-4).resolve(&|_| true).unwrap();
        assert_eq!((s.kernel.width(), s.sigma), (7, 1.25));
        // Without room for sigma = 2 (a 512^3 volume in the default budget).
        let s = Accuracy::Tolerance(1e-3).resolve(&|sg| sg < 2.0).unwrap();
        assert_eq!((s.kernel.width(), s.sigma), (6, 1.25));
        // A budget that only fits the smallest oversampling.
        let lean = Accuracy::Tolerance(1e-3).resolve(&|sg| sg <= 1.25).unwrap();
        assert_eq!((lean.kernel.width(), lean.sigma), (6, 1.25));
        let at_floor = Accuracy::Tolerance(FLOAT32_FLOOR)
            .resolve(&|_| true)
            .unwrap();
        assert!(at_floor.predicted_error.unwrap() <= FLOAT32_FLOOR);
    }

    #[test]
    fn picks_the_cheapest_cued_setting_whose_cued_prediction_meets_the_tolerance() {
        for tol in [1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 2e-6] {
            let s = Accuracy::Tolerance(tol)
                .resolve_for(&|_| true, true)
                .unwrap();
            let (w, sigma) = (s.kernel.width(), s.sigma);
            let row = SIGMAS.iter().position(|&x| x == sigma).unwrap();
            let cost = VIEW_COST_CUED[row][w - MIN_WIDTH];
            let predicted = s.predicted_error.unwrap();
            assert!(predicted <= tol, "tol {tol}: w{w} s{sigma} {predicted}");
            assert_eq!(
                predicted,
                PREDICTED_ERROR[row][w - MIN_WIDTH] * derivative_factor(sigma)
            );
            for (r, errors) in PREDICTED_ERROR.iter().enumerate() {
                for (c, &e) in errors.iter().enumerate() {
                    if e * derivative_factor(SIGMAS[r]) <= tol {
                        assert!(
                            cost <= VIEW_COST_CUED[r][c] * COST_TIE,
                            "tol {tol}: w{w} s{sigma}"
                        );
                    }
                }
            }
        }
        let s = Accuracy::Tolerance(1e-3)
            .resolve_for(&|_| true, true)
            .unwrap();
        assert_eq!((s.kernel.width(), s.sigma), (5, 1.5));
        // With room for sigma = 1.25 only, the wider kernel.
        let s = Accuracy::Tolerance(1e-3)
            .resolve_for(&|sg| sg <= 1.25, true)
            .unwrap();
        assert_eq!((s.kernel.width(), s.sigma), (6, 1.25));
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
