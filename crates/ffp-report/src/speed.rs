//! Section 4: Fourier projection against ray casting, side by side in one run.

use std::path::{Path, PathBuf};

use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume};
use ffp_fourier::Preprocess;
use ffp_phantom::Phantom;
use ffp_raycast::{Interpolation, RayMethod, Sampling};

use crate::measure::Repeats;
use crate::method::{Method, measure};
use crate::tradeoff::VIEW_DEG;
use crate::{Context, Result};

/// The real MRI volumes of the shared data folder, read when present.
pub const REAL_VOLUMES: [&str; 2] = [
    "mni_icbm152_t1_tal_nlin_sym_09a_converted.nii.gz",
    "mricron_ch2better.nii.gz",
];

/// One volume and image size.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SpeedRow {
    /// What is measured: `Table 1` or `today`, and the volume.
    pub case: String,
    /// Volume dims.
    pub dims: [usize; 3],
    /// Image size.
    pub image: [usize; 2],
    /// `ffp --tol 1e-3` preparation, ms.
    pub ffp_prepare_ms: f64,
    /// `ffp --tol 1e-3` per view, ms.
    pub ffp_ms: f64,
    /// The paper's FFP per view, ms.
    pub paper_ms: f64,
    /// Joseph ray-cast sum per view, ms.
    pub sum_ms: f64,
    /// Ray-cast MIP per view, ms.
    pub mip_ms: f64,
}

/// Section 4's results.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Speed {
    /// Rows.
    pub rows: Vec<SpeedRow>,
    /// Messages (real volumes skipped and why).
    pub notes: Vec<String>,
}

fn measure_row(
    case: String,
    volume: &Volume<f32>,
    lattice: &ImageLattice,
    rotation: &Rotation,
    repeats: Repeats,
) -> Result<SpeedRow> {
    let pre = Preprocess::default();
    let f = measure(volume, rotation, lattice, &Method::tol(1e-3), pre, repeats)?;
    let p = measure(volume, rotation, lattice, &Method::PAPER, pre, repeats)?;
    let s = measure(
        volume,
        rotation,
        lattice,
        &Method::joseph_sum(),
        pre,
        repeats,
    )?;
    let mip = Method::ray(RayMethod::Mip, Sampling::Slices, Interpolation::Trilinear);
    let m = measure(volume, rotation, lattice, &mip, pre, repeats)?;
    Ok(SpeedRow {
        case,
        dims: volume.dims().get(),
        image: lattice.size(),
        ffp_prepare_ms: f.prepare_ms,
        ffp_ms: f.view_ms,
        paper_ms: p.view_ms,
        sum_ms: s.view_ms,
        mip_ms: m.view_ms,
    })
}

/// Runs section 4: `table1` sizes with `N x N` images at 1 mm (the paper's Table 1), `today` sizes
/// with the default (covering) image, and the real volumes in `data_dir` when it exists.
///
/// # Errors
/// A renderer or phantom error (an unreadable real volume is a note, not an error).
pub fn run(
    ctx: &Context,
    table1: &[usize],
    today: &[usize],
    data_dir: Option<&Path>,
) -> Result<Speed> {
    let rotation = Rotation::from_angles(Angles::new(VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2])?);
    let repeats = Repeats {
        fast: if ctx.quick { 2 } else { 9 },
        slow: 3,
    };
    let mut out = Speed::default();
    let phantom = Phantom::from_name("shepp-logan")?;
    for &n in table1 {
        ctx.say(&format!("speed: Table 1 size {n}^3, {n}x{n} image"));
        let volume = phantom.generate(Dims::new([n; 3])?, Spacing::isotropic_mm(1.0))?;
        let lattice = ImageLattice::new([n, n], [1.0, 1.0])?;
        out.rows.push(measure_row(
            format!("Table 1: shepp-logan {n}^3"),
            &volume,
            &lattice,
            &rotation,
            repeats,
        )?);
    }
    for &n in today {
        ctx.say(&format!("speed: {n}^3 at the default image size"));
        let volume = phantom.generate(Dims::new([n; 3])?, Spacing::isotropic_mm(1.0))?;
        let lattice = ImageLattice::covering(&volume, &rotation, None)?;
        out.rows.push(measure_row(
            format!("default image: shepp-logan {n}^3"),
            &volume,
            &lattice,
            &rotation,
            repeats,
        )?);
    }
    match data_dir {
        Some(dir) if dir.is_dir() => {
            for name in REAL_VOLUMES {
                let path: PathBuf = dir.join(name);
                if !path.exists() {
                    out.notes
                        .push(format!("{name}: not in {}, skipped", dir.display()));
                    continue;
                }
                ctx.say(&format!("speed: {name}"));
                match ffp_io::read_volume(
                    &path,
                    &ffp_io::ReadOptions::default(),
                    &ffp_core::Control::none(),
                ) {
                    Ok(loaded) => {
                        let v = &loaded.volume;
                        let lattice = ImageLattice::covering(v, &rotation, None)?;
                        out.rows.push(measure_row(
                            format!("default image: MRI {name}"),
                            v,
                            &lattice,
                            &rotation,
                            repeats,
                        )?);
                    }
                    Err(e) => out.notes.push(format!("{name}: {e}; skipped")),
                }
            }
        }
        Some(dir) => out.notes.push(format!(
            "the real MRI volumes were skipped: {} is absent",
            dir.display()
        )),
        None => {}
    }
    Ok(out)
}
