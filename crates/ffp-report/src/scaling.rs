//! Section 2: per-view time and memory against N.

use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing};
use ffp_fourier::Preprocess;
use ffp_phantom::Phantom;

use crate::fit::{PowerFit, power_fit};
use crate::measure::Repeats;
use crate::method::{Method, measure};
use crate::tradeoff::VIEW_DEG;
use crate::{Context, Result};

/// The tolerance of the scaling runs.
pub const SCALING_TOL: f64 = 1e-3;

/// Fits use the sizes from this N up (smaller views are dominated by fixed costs), unless fewer
/// than three sizes reach it.
pub const FIT_FROM: usize = 64;

/// One size.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ScalingRow {
    /// N of the N^3 volume.
    pub size: usize,
    /// Default image size.
    pub image: [usize; 2],
    /// `ffp --tol 1e-3` preparation, ms.
    pub ffp_prepare_ms: f64,
    /// `ffp --tol 1e-3` per view, ms.
    pub ffp_view_ms: f64,
    /// Joseph ray-cast sum per view, ms.
    pub ray_view_ms: f64,
    /// Bytes of the stored half spectrum.
    pub spectrum_bytes: u64,
    /// Bytes of the f32 volume.
    pub volume_bytes: u64,
}

/// Section 2's results.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Scaling {
    /// One row per size.
    pub rows: Vec<ScalingRow>,
    /// Fit of the FFP view time.
    pub ffp_fit: Option<PowerFit>,
    /// Fit of the ray-cast view time.
    pub ray_fit: Option<PowerFit>,
    /// Fit of the FFP preparation time.
    pub prepare_fit: Option<PowerFit>,
    /// Fit of the spectrum's bytes.
    pub spectrum_fit: Option<PowerFit>,
    /// The smallest N in the fits.
    pub fit_from: usize,
}

/// Runs section 2 at `sizes` on `shepp-logan` at the oblique view.
///
/// # Errors
/// A renderer or phantom error.
pub fn run(ctx: &Context, sizes: &[usize]) -> Result<Scaling> {
    let rotation = Rotation::from_angles(Angles::new(VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2])?);
    let repeats = Repeats {
        fast: if ctx.quick { 2 } else { 9 },
        slow: 3,
    };
    let mut out = Scaling::default();
    for &n in sizes {
        ctx.say(&format!("scaling: {n}^3"));
        let volume = Phantom::from_name("shepp-logan")?
            .generate(Dims::new([n; 3])?, Spacing::isotropic_mm(1.0))?;
        let lattice = ImageLattice::covering(&volume, &rotation, None)?;
        let pre = Preprocess::default();
        let f = measure(
            &volume,
            &rotation,
            &lattice,
            &Method::tol(SCALING_TOL),
            pre,
            repeats,
        )?;
        let r = measure(
            &volume,
            &rotation,
            &lattice,
            &Method::joseph_sum(),
            pre,
            repeats,
        )?;
        out.rows.push(ScalingRow {
            size: n,
            image: lattice.size(),
            ffp_prepare_ms: f.prepare_ms,
            ffp_view_ms: f.view_ms,
            ray_view_ms: r.view_ms,
            spectrum_bytes: f.spectrum_bytes,
            volume_bytes: volume.dims().bytes_for::<f32>(),
        });
    }
    let big = out.rows.iter().filter(|r| r.size >= FIT_FROM).count();
    out.fit_from = if big >= 3 { FIT_FROM } else { 0 };
    let fit = |y: &dyn Fn(&ScalingRow) -> f64| {
        let pts: Vec<(f64, f64)> = out
            .rows
            .iter()
            .filter(|r| r.size >= out.fit_from)
            .map(|r| (r.size as f64, y(r)))
            .collect();
        power_fit(&pts)
    };
    out.ffp_fit = fit(&|r| r.ffp_view_ms);
    out.ray_fit = fit(&|r| r.ray_view_ms);
    out.prepare_fit = fit(&|r| r.ffp_prepare_ms);
    out.spectrum_fit = fit(&|r| r.spectrum_bytes as f64);
    Ok(out)
}
