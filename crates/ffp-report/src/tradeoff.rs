//! Section 1: error against run time, for every method and setting, against the exact discrete
//! answer and against the analytic projections.

use std::time::Instant;

use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing};
use ffp_fourier::Preprocess;
use ffp_fourier::reference::exact_projection;
use ffp_phantom::Phantom;
use ffp_raycast::{Interpolation, RayMethod, Sampling};

use crate::measure::{Repeats, rel_l2};
use crate::method::{Method, measure};
use crate::{Context, Result};

/// The oblique view of the report.
pub const VIEW_DEG: [f64; 3] = [30.0, 20.0, 10.0];

/// The tolerances asked of Fourier projection.
pub const TOLERANCES: [f64; 6] = [1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6];

/// The tolerance whose Fourier projection stands in for the exact answer where the direct DFT is
/// too slow: the float32 floor.
pub const REFERENCE_TOL: f64 = ffp_fourier::accuracy::FLOAT32_FLOOR;

/// The direct DFT is used when (nonzero voxels) x (pixels) is at most this: about a minute on 2
/// cores at the ~30 ns per complex exponential and accumulate measured here (so both 64^3 phantoms,
/// and no 128^3 one).
pub const DIRECT_DFT_MAX_TERMS: f64 = 3e9;

/// One method at one size on one phantom.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TradeoffRow {
    /// N of the N^3 volume.
    pub size: usize,
    /// Phantom name.
    pub phantom: String,
    /// `ffp` or `ray`.
    pub family: String,
    /// Method and setting.
    pub method: String,
    /// What the renderer chose.
    pub detail: String,
    /// Preparation, ms.
    pub prepare_ms: f64,
    /// Median per-view time, ms.
    pub view_ms: f64,
    /// Relative L2 error against the exact discrete answer (or its stand-in, see `reference`).
    pub err_exact: f64,
    /// Relative L2 error against the analytic projection.
    pub err_analytic: f64,
    /// `direct DFT` or `ffp at 5e-7`.
    pub reference: String,
}

/// A check of the stand-in reference against the direct DFT.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ReferenceCheck {
    /// N.
    pub size: usize,
    /// Phantom.
    pub phantom: String,
    /// Relative L2 difference of `ffp --tol 5e-7` and the direct DFT.
    pub difference: f64,
    /// Time of the direct DFT, s.
    pub dft_s: f64,
}

/// Section 1's results.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Tradeoff {
    /// All rows.
    pub rows: Vec<TradeoffRow>,
    /// Stand-in checks.
    pub checks: Vec<ReferenceCheck>,
    /// Image size per N.
    pub images: Vec<(usize, [usize; 2])>,
}

/// The methods of section 1.
#[must_use]
pub fn methods() -> Vec<Method> {
    let mut m = vec![Method::PAPER, Method::TRILINEAR_OS2];
    m.extend(TOLERANCES.iter().map(|&t| Method::tol(t)));
    m.push(Method::joseph_sum());
    m.push(Method::ray(
        RayMethod::Sum,
        Sampling::Slices,
        Interpolation::Cubic,
    ));
    m.push(Method::ray(
        RayMethod::Sum,
        Sampling::StepMm(0.5),
        Interpolation::Trilinear,
    ));
    m.push(Method::ray(
        RayMethod::Sum,
        Sampling::StepMm(0.25),
        Interpolation::Trilinear,
    ));
    m
}

/// Runs section 1 at `sizes` on `blobs` and `shepp-logan`.
///
/// # Errors
/// A renderer or phantom error.
pub fn run(ctx: &Context, sizes: &[usize]) -> Result<Tradeoff> {
    let rotation = Rotation::from_angles(Angles::new(VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2])?);
    let mut out = Tradeoff::default();
    let repeats = Repeats {
        fast: if ctx.quick { 2 } else { 7 },
        slow: 2,
    };
    for &n in sizes {
        for name in ["blobs", "shepp-logan"] {
            ctx.say(&format!("error against time: {name} {n}^3"));
            let scene =
                Phantom::from_name(name)?.scene(Dims::new([n; 3])?, Spacing::isotropic_mm(1.0));
            let volume = scene.generate()?;
            let lattice = ImageLattice::covering(&volume, &rotation, None)?;
            if !out.images.iter().any(|(s, _)| *s == n) {
                out.images.push((n, lattice.size()));
            }
            let analytic = scene
                .analytic()
                .map(|a| a.analytic_sum(&rotation, &lattice, None))
                .unwrap_or_default();
            let nonzero = volume.data().iter().filter(|v| **v != 0.0).count() as f64;
            let direct = ctx.quick || nonzero * lattice.len() as f64 <= DIRECT_DFT_MAX_TERMS;
            let stand_in = measure(
                &volume,
                &rotation,
                &lattice,
                &Method::tol(REFERENCE_TOL),
                Preprocess::default(),
                Repeats { fast: 1, slow: 1 },
            )?;
            let (exact, reference) = if direct {
                let t = Instant::now();
                let exact = exact_projection(&volume, &rotation, &lattice);
                out.checks.push(ReferenceCheck {
                    size: n,
                    phantom: name.to_owned(),
                    difference: rel_l2(&stand_in.image, &exact),
                    dft_s: t.elapsed().as_secs_f64(),
                });
                (exact, "direct DFT".to_owned())
            } else {
                (
                    stand_in.image.iter().map(|&x| f64::from(x)).collect(),
                    format!("ffp --tol {REFERENCE_TOL:.0e}"),
                )
            };
            for method in methods() {
                let m = measure(
                    &volume,
                    &rotation,
                    &lattice,
                    &method,
                    Preprocess::default(),
                    repeats,
                )?;
                out.rows.push(TradeoffRow {
                    size: n,
                    phantom: name.to_owned(),
                    family: method.family().to_owned(),
                    method: method.label(),
                    detail: m.detail,
                    prepare_ms: m.prepare_ms,
                    view_ms: m.view_ms,
                    err_exact: rel_l2(&m.image, &exact),
                    err_analytic: if analytic.is_empty() {
                        f64::NAN
                    } else {
                        rel_l2(&m.image, &analytic)
                    },
                    reference: reference.clone(),
                });
            }
        }
    }
    Ok(out)
}
