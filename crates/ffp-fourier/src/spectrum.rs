//! Preparation, once per volume and accuracy setting: preprocess, crop to the support, deapodize,
//! zero-pad by the oversampling factor, and the pruned real-to-complex 3D FFT.

use std::time::Instant;

use ffp_core::lattice::next_fft_size;
use ffp_core::memory::human_bytes;
use ffp_core::{Control, Limits};
use ffp_core::{CoreError, Dims, Spacing, Volume};

use crate::accuracy::{Accuracy, Setting};
use crate::fft3::{Fft3Input, FftCounts, HalfSpectrum, half_spectrum, stored_bytes};
use crate::preprocess::{CropBox, Preprocess, support, support_shell};
use rayon::prelude::*;

use crate::{FourierError, Result};

/// The spectrum's memory budget when none is given (and the machine has at least this much free):
/// 3 GiB keeps a 512^3 volume within a 4 GiB process at any tolerance: where the cheapest
/// setting's spectrum does not fit, the cheapest that fits is taken. At `--tol 1e-3`, shepp-logan
/// 512^3's cropped support fits w = 4, sigma = 2 (3.1 GiB resident); ct-head 512^3 in raw HU fills
/// its box and takes w = 6, sigma = 1.25 (1.6 GiB resident).
pub const DEFAULT_SPECTRUM_BUDGET: u64 = 3 << 30;

/// How to prepare a spectrum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrepareOptions {
    /// Accuracy request (default `--tol 1e-3`).
    pub accuracy: Accuracy,
    /// Voxel clean-up before the transform (default: none).
    pub preprocess: Preprocess,
    /// Transform only the bounding box of the contributing voxels (default true).
    pub crop_to_support: bool,
    /// The views will be depth-cued or shaded ([`crate::Cue`]): a tolerance picks the setting
    /// whose depth-cued error meets it ([`Accuracy::resolve_for`]; default false). Plain views of
    /// such a spectrum are as accurate or more; cued views of a plain one may miss the tolerance
    /// by up to [`crate::accuracy::derivative_factor`], and a shaded view's light term weighs
    /// the high frequencies (where the gridding error is largest) by up to `2 pi S / p`. The
    /// engine, the command line and the window set it for any cue that is not plain.
    pub depth_cue: bool,
    /// Bytes the stored spectrum may use (default: [`DEFAULT_SPECTRUM_BUDGET`] or the memory
    /// budget of `limits`, whichever is smaller). The accuracy rule picks the oversampling that fits.
    pub memory_budget: Option<u64>,
    /// The memory budget of every allocation of the preparation and of the views of its
    /// [`crate::Projector`]s (default: [`Limits::system`]).
    pub limits: Limits,
}

impl Default for PrepareOptions {
    fn default() -> Self {
        Self {
            accuracy: Accuracy::default(),
            preprocess: Preprocess::default(),
            crop_to_support: true,
            depth_cue: false,
            memory_budget: None,
            limits: Limits::system(),
        }
    }
}

/// What preparation did and what it left out, for `--json` and the app.
#[derive(Debug, Clone, PartialEq)]
pub struct PrepareReport {
    /// Kernel name with its parameters.
    pub kernel: String,
    /// Taps per axis.
    pub width: usize,
    /// Oversampling asked for.
    pub sigma: f64,
    /// The tolerance asked for, if any.
    pub tolerance: Option<f64>,
    /// Whether the volume was divided by the kernel's transform.
    pub deapodize: bool,
    /// The transformed box.
    pub crop: CropBox,
    /// Voxels outside the support that were not transformed.
    pub voxels_skipped: u64,
    /// Padded grid `[L0, L1, L2]`.
    pub padded: [usize; 3],
    /// Stored half-spectrum dimensions.
    pub stored: [usize; 3],
    /// Bytes of the stored spectrum.
    pub spectrum_bytes: u64,
    /// Bytes a full complex spectrum of the uncropped volume at the same oversampling would take.
    pub full_spectrum_bytes: u64,
    /// 1D transforms run and skipped, per pass.
    pub ffts: [FftCounts; 3],
    /// Wall time, ms.
    pub prepare_ms: f64,
}

/// A prepared spectrum: everything a view needs.
#[derive(Debug, Clone)]
pub struct Spectrum {
    pub(crate) half: HalfSpectrum,
    pub(crate) setting: Setting,
    pub(crate) spacing: Spacing,
    pub(crate) dims: Dims,
    /// Boxes whose union holds the support, as (centre, half extent) in absolute mm, each widened by
    /// one voxel (the trilinear support, as the default lattice of ffp-core uses): the projected
    /// support of a view is their shadow (see `Projector::computed_size`).
    pub(crate) shell: Vec<([f64; 3], [f64; 3])>,
    /// Absolute position (mm) of the transformed box's centre voxel `lo + floor(m/2)`.
    pub(crate) centre_mm: [f64; 3],
    /// The power of two the volume was multiplied by before the transform; views divide by it.
    pub(crate) prescale: f64,
    /// `sum_i x_i A[i]` (value x mm, the positions from the volume's centre voxel, not
    /// prescaled), for the exact zero frequency of depth-cued views.
    pub(crate) moment_mm: [f64; 3],
    /// `sum_i A[i]` in f64 (not prescaled).
    pub(crate) sum: f64,
    /// Half the volume box's diagonal, mm: the `R` of the depth cue.
    pub(crate) half_diagonal_mm: f64,
    pub(crate) report: PrepareReport,
    pub(crate) limits: Limits,
}

/// Zero voxels added on each side of the support before deapodization and the transform.
///
/// Cropping to the support makes the content touch the transformed box's faces, where the
/// deapodization divides by the kernel transform's smallest values; an object that fills an axis
/// (a slab, a CT body filling the field of view) then has much of its mass there, and its views
/// erred by up to twice the calibrated prediction (1.8e-3 at `--tol 1e-3` on a textured
/// 48x48x4 slab; the calibration objects do not touch their box). One zero voxel on each side
/// brought that slab to 5-6e-4 at w = 5, sigma = 1.5 (then `--tol 1e-3`) and 7.3e-4 at w = 5,
/// sigma = 1.25, at the cost of two voxels per axis (none for the paper's method, which is
/// reproduced as published). Tested in `tests/exact.rs`.
pub const GUARD: usize = 1;

/// The zero voxels on each side of the support at oversampling `sigma`: [`GUARD`], or none for
/// the paper's method (`sigma = 1`).
#[must_use]
pub fn guard_for(sigma: f64) -> usize {
    if sigma > 1.0 { GUARD } else { 0 }
}

/// The box transformed for a support of `m` voxels at oversampling `sigma`: the support and
/// [`guard_for`] zero voxels on each side.
#[must_use]
pub fn transformed_box(m: [usize; 3], sigma: f64) -> [usize; 3] {
    m.map(|x| x + 2 * guard_for(sigma))
}

/// Padded sizes for a box of `m` voxels at oversampling `sigma` (exactly `m` at `sigma = 1`;
/// `usize::MAX` for an axis beyond [`ffp_core::lattice::MAX_FFT_SIZE`], which no memory holds).
#[must_use]
pub fn padded_sizes(m: [usize; 3], sigma: f64) -> [usize; 3] {
    m.map(|x| {
        if sigma <= 1.0 {
            x
        } else {
            // Beyond any FFT size: saturate, and the memory check that follows refuses it.
            next_fft_size((sigma * x as f64).ceil() as usize).map_or(usize::MAX, |l| l.max(x))
        }
    })
}

/// Mirrored planes for a kernel of `width` taps: the stencil's half width plus one.
#[must_use]
pub fn margin_for(width: usize) -> usize {
    width.div_ceil(2) + 1
}

impl Spectrum {
    /// Prepares the spectrum of `volume`, reporting progress in `[0, 1]` to `control` and stopping
    /// when it is cancelled.
    ///
    /// # Errors
    /// [`FourierError::Core`] with [`CoreError::TooMuchMemory`] (naming the bytes) before anything
    /// large is allocated; [`FourierError::BadTolerance`] and friends for bad requests, and
    /// [`CoreError::NotFinite`] for a threshold or background that is not a number;
    /// [`FourierError::Overflow`] and [`FourierError::Underflow`] for volumes whose projections
    /// float32 cannot hold; [`FourierError::Cancelled`].
    pub fn prepare(
        volume: &Volume<f32>,
        options: &PrepareOptions,
        control: &Control,
    ) -> Result<Self> {
        let start = Instant::now();
        let dims = volume.dims();
        let n = dims.get();
        let pre = options.preprocess;
        pre.validate()?;
        let crop = if options.crop_to_support {
            support(volume, &pre)
        } else {
            CropBox::whole(n)
        };
        let budget = options
            .memory_budget
            .unwrap_or_else(|| options.limits.memory_bytes.min(DEFAULT_SPECTRUM_BUDGET));
        let fits = |sigma: f64| {
            let m = transformed_box(crop.size, sigma);
            stored_bytes(padded_sizes(m, sigma), margin_for(8)) <= budget
        };
        let setting = options.accuracy.resolve_for(&fits, options.depth_cue)?;
        // The transformed box: the support plus the guard voxels (see [`GUARD`]).
        let m = transformed_box(crop.size, setting.sigma);
        let guard = guard_for(setting.sigma);
        let width = setting.kernel.width();
        let padded = padded_sizes(m, setting.sigma);
        let margin = margin_for(width);
        let needed = stored_bytes(padded, margin);
        if needed > budget {
            return Err(CoreError::TooMuchMemory {
                what: format!(
                    "the half spectrum ({}x{}x{} padded)",
                    padded[0], padded[1], padded[2]
                ),
                needed,
                needed_h: human_bytes(needed),
                limit_h: human_bytes(budget),
            }
            .into());
        }
        options.limits.check("the half spectrum", needed)?;

        // Deapodization: 1 / phi_hat(j_c / L) per axis, j_c the centred source index.
        let deapod: [Vec<f32>; 3] = [0, 1, 2].map(|a| {
            (0..m[a])
                .map(|j| {
                    if setting.deapodize {
                        let jc = j as f64 - (m[a] / 2) as f64;
                        (1.0 / setting.kernel.fourier(jc / padded[a] as f64)) as f32
                    } else {
                        1.0
                    }
                })
                .collect()
        });
        let data = volume.data();
        let spacing = volume.spacing();
        let d = spacing.mm();
        // One pass over the box in f64: the exact zero frequency, and the magnitudes that decide
        // whether float32 can hold the spectrum and the projections.
        let sm = crop.size;
        // With the first moments `sum x_a A` (mm from the volume's centre voxel), the exact zero
        // frequency of a depth-cued view.
        let c = dims.centre();
        let (sum, abs_sum, max_abs, moment) = (0..sm[1] * sm[2])
            .into_par_iter()
            .map(|r| {
                let (i1, i2) = (crop.lo[1] + r % sm[1], crop.lo[2] + r / sm[1]);
                let base = crop.lo[0] + n[0] * (i1 + n[1] * i2);
                let (s, a, mx, m0) = data[base..base + sm[0]].iter().enumerate().fold(
                    (0.0, 0.0, 0.0f64, 0.0),
                    |(s, a, mx, m0), (j, &v)| {
                        let x = f64::from(pre.apply(v));
                        let x0 = (crop.lo[0] + j) as f64 - c[0] as f64;
                        (s + x, a + x.abs(), mx.max(x.abs()), m0 + x * x0)
                    },
                );
                let m = [
                    m0,
                    s * (i1 as f64 - c[1] as f64),
                    s * (i2 as f64 - c[2] as f64),
                ];
                (s, a, mx, m)
            })
            .reduce(
                || (0.0, 0.0, 0.0, [0.0; 3]),
                |a, b| {
                    (
                        a.0 + b.0,
                        a.1 + b.1,
                        a.2.max(b.2),
                        [0, 1, 2].map(|k| a.3[k] + b.3[k]),
                    )
                },
            );
        let moment_mm = [0, 1, 2].map(|a| moment[a] * d[a]);
        // No line through the box is longer than its diagonal, so no projection value exceeds
        // max|A| times it; past float32's range the image cannot be represented: refuse.
        let diagonal_mm = (0..3)
            .map(|a| (m[a] as f64 * d[a]).powi(2))
            .sum::<f64>()
            .sqrt();
        if max_abs * diagonal_mm >= f64::from(f32::MAX) {
            return Err(FourierError::Overflow {
                max_abs,
                bound: max_abs * diagonal_mm,
            });
        }
        // At the other end, a volume whose brightest possible pixel lies within 2^8 of float32's
        // smallest normal number (a spacing of 1e-40 mm) would come out in subnormals, whose
        // absolute rounding (2^-149) is then no longer small against the pixels, or as zeros:
        // refuse rather than give that picture. (Above it the image keeps float32's precision:
        // views are computed prescaled and unscaled in f64.)
        if max_abs > 0.0 && max_abs * diagonal_mm < f64::from(f32::MIN_POSITIVE) * 256.0 {
            return Err(FourierError::Underflow {
                max_abs,
                bound: max_abs * diagonal_mm,
            });
        }
        // The spectrum's samples are bounded by sum|A| times the deapodization gain. Scale the
        // volume by a power of two (exact in binary floating point) that puts that bound near 2^60,
        // far from float32's overflow at 2^128 and its subnormals below 2^-126; views undo it.
        let gain: f64 = deapod
            .iter()
            .map(|f| f.iter().fold(0.0f64, |g, &x| g.max(f64::from(x))))
            .product();
        let exponent = if abs_sum * gain > 0.0 {
            (60.0 - (abs_sum * gain).log2().ceil()).clamp(-120.0, 120.0) as i32
        } else {
            0
        };
        let prescale = 2f64.powi(exponent);
        let prescale_f32 = prescale as f32;
        let row = |j1: usize, j2: usize, out: &mut [f32]| {
            // Guard rows and the two guard values of each row are the zeros around the support.
            let inner = |j: usize, a: usize| (guard..guard + sm[a]).contains(&j);
            if !(inner(j1, 1) && inner(j2, 2)) {
                out.fill(0.0);
                return;
            }
            let (i1, i2) = (crop.lo[1] + j1 - guard, crop.lo[2] + j2 - guard);
            let base = crop.lo[0] + n[0] * (i1 + n[1] * i2);
            let f12 = deapod[1][j1] * deapod[2][j2] * prescale_f32;
            out[..guard].fill(0.0);
            out[guard + sm[0]..].fill(0.0);
            for ((o, &v), &f0) in out[guard..guard + sm[0]]
                .iter_mut()
                .zip(&data[base..base + sm[0]])
                .zip(&deapod[0][guard..])
            {
                *o = pre.apply(v) * f0 * f12;
            }
        };
        let input = Fft3Input {
            source: m,
            row: &row,
            padded,
            margin,
            control,
            limits: options.limits,
        };
        let (half, ffts) = half_spectrum(&input)?;

        let bricks = if options.crop_to_support {
            support_shell(volume, &pre, &crop)
        } else {
            vec![crop]
        };
        let shell = bricks
            .iter()
            .map(|b| {
                // Voxels lo - 1 ..= lo + size, relative to the volume's centre voxel.
                let lo = [0, 1, 2].map(|a| (b.lo[a] as f64 - 1.0 - c[a] as f64) * d[a]);
                let hi = [0, 1, 2].map(|a| ((b.lo[a] + b.size[a]) as f64 - c[a] as f64) * d[a]);
                (
                    [0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a])),
                    [0, 1, 2].map(|a| 0.5 * (hi[a] - lo[a])),
                )
            })
            .collect();
        let centre_mm = [0, 1, 2]
            .map(|a| (crop.lo[a] as f64 - guard as f64 + (m[a] / 2) as f64 - c[a] as f64) * d[a]);
        let full = padded_sizes(n, setting.sigma);
        let full_spectrum_bytes = (full[0] as u64)
            .saturating_mul(full[1] as u64)
            .saturating_mul(full[2] as u64)
            .saturating_mul(8);
        let report = PrepareReport {
            kernel: setting.kernel.name(),
            width,
            sigma: setting.sigma,
            tolerance: setting.tolerance,
            deapodize: setting.deapodize,
            crop,
            voxels_skipped: (dims.len() - crop.len()) as u64,
            padded,
            stored: half.stored,
            spectrum_bytes: needed,
            full_spectrum_bytes,
            ffts,
            prepare_ms: start.elapsed().as_secs_f64() * 1e3,
        };
        Ok(Self {
            half,
            setting,
            spacing,
            dims,
            shell,
            centre_mm,
            prescale,
            moment_mm,
            sum,
            half_diagonal_mm: crate::cue::half_diagonal_mm(n, d),
            report,
            limits: options.limits,
        })
    }

    /// The spectrum's exact zero-frequency sample: the sum of the transformed values, prescaled.
    pub(crate) fn dc(&self) -> f32 {
        (self.sum * self.prescale) as f32
    }

    /// What preparation did.
    #[must_use]
    pub fn report(&self) -> &PrepareReport {
        &self.report
    }

    /// The resolved accuracy setting.
    #[must_use]
    pub fn setting(&self) -> &Setting {
        &self.setting
    }

    /// Dimensions of the volume the spectrum was prepared from.
    #[must_use]
    pub fn dims(&self) -> Dims {
        self.dims
    }

    /// Spacing of that volume.
    #[must_use]
    pub fn spacing(&self) -> Spacing {
        self.spacing
    }

    /// The limits it was prepared with, which its projectors' buffers are checked against.
    #[must_use]
    pub fn limits(&self) -> &Limits {
        &self.limits
    }
}

/// Bytes the stored spectrum of an uncropped volume of `dims` would need under `accuracy` and the
/// default budget within `limits`: an upper bound for `ffp info` (cropping to the support only
/// lowers it).
#[must_use]
pub fn estimate_bytes(dims: [usize; 3], accuracy: &Accuracy, limits: &Limits) -> u64 {
    let budget = limits.memory_bytes.min(DEFAULT_SPECTRUM_BUDGET);
    let padded = |sigma: f64| padded_sizes(transformed_box(dims, sigma), sigma);
    let fits = |sigma: f64| stored_bytes(padded(sigma), margin_for(8)) <= budget;
    accuracy.resolve(&fits).map_or(0, |s| {
        stored_bytes(padded(s.sigma), margin_for(s.kernel.width()))
    })
}
