//! Section 7: pixels coarser than the voxels, where Fourier projection is band-limited and a ray
//! caster aliases.
//!
//! At pixels coarser than the voxels, `ffp` gives CONVENTIONS.md's band-limited (area-averaged)
//! projection, while a ray caster point-samples the continuous projection at the pixel centres, so
//! detail finer than the pixels folds back into them. The two images then differ by that aliasing,
//! not by either method's error. `sum --band-limit` renders on pixels no coarser than the voxels
//! and keeps only the coarse lattice's frequencies (`ffp_fourier::bandlimit`), so it agrees with
//! `ffp`. This section measures both sums against `ffp` at its float32 floor on the blobs phantom.

use std::fmt::Write as _;

use ffp_core::{Angles, Control, Dims, ImageLattice, Limits, Rotation, Spacing};
use ffp_fourier::bandlimit::band_limited;
use ffp_fourier::{Accuracy, PrepareOptions, Projector, Spectrum};
use ffp_phantom::Phantom;
use ffp_raycast::{RayCaster, RayMethod, RayOptions};

use crate::measure::{Repeats, rel_l2, time_view};
use crate::table::{Table, ms, sci};
use crate::tradeoff::{REFERENCE_TOL, VIEW_DEG};
use crate::{Context, Result};

/// The phantom of the section: smooth Gaussians, so the differences are the pixels' and not a
/// voxelization's.
pub const PHANTOM: &str = "blobs";

/// The voxel spacing, mm.
pub const VOXEL_MM: f64 = 1.0;

/// The volume sizes N (of N^3) and the pixel sizes (mm) of a run.
#[must_use]
pub fn cases(quick: bool) -> (Vec<usize>, Vec<f64>) {
    let sizes = if quick { vec![16] } else { vec![32, 64, 128] };
    (sizes, vec![1.0, 2.0, 4.0])
}

/// One volume at one pixel size.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AliasingRow {
    /// N of the N^3 volume.
    pub size: usize,
    /// Pixel spacing, mm (both axes).
    pub pixel_mm: f64,
    /// Image size (the default covering image at this pixel).
    pub image: [usize; 2],
    /// How many times finer the band-limited sum renders, per image axis.
    pub factor: [usize; 2],
    /// `ffp --tol 5e-7` per view, ms (the reference).
    pub ffp_ms: f64,
    /// Joseph ray-cast sum, point-sampled at the pixels: relative L2 against `ffp`.
    pub point_error: f64,
    /// Its median time per view, ms.
    pub point_ms: f64,
    /// The same sum with `--band-limit`: relative L2 against `ffp`.
    pub band_error: f64,
    /// Its median time per view, ms.
    pub band_ms: f64,
}

/// Section 7's results.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Aliasing {
    /// One row per volume and pixel size.
    pub rows: Vec<AliasingRow>,
}

/// Runs section 7.
///
/// # Errors
/// A renderer or phantom error.
pub fn run(ctx: &Context) -> Result<Aliasing> {
    let rotation = Rotation::from_angles(Angles::new(VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2])?);
    let repeats = Repeats {
        fast: if ctx.quick { 2 } else { 5 },
        slow: 2,
    };
    let options = RayOptions::new(RayMethod::Sum);
    let (sizes, pixels) = cases(ctx.quick);
    let mut out = Aliasing::default();
    for n in sizes {
        ctx.say(&format!("coarse pixels: {PHANTOM} {n}^3"));
        let volume = Phantom::from_name(PHANTOM)?
            .scene(Dims::new([n; 3])?, Spacing::isotropic_mm(VOXEL_MM))
            .generate()?;
        let spectrum = Spectrum::prepare(
            &volume,
            &PrepareOptions {
                accuracy: Accuracy::Tolerance(REFERENCE_TOL),
                ..PrepareOptions::default()
            },
            &Control::none(),
        )?;
        let mut projector = Projector::new(&spectrum);
        let caster = RayCaster::new(&volume)?;
        for &p in &pixels {
            let lattice = ImageLattice::covering(&volume, &rotation, Some([p, p]))?;
            let mut reference = vec![0.0f32; lattice.len()];
            projector.render(&rotation, &lattice, &mut reference)?;
            let ffp_ms = time_view(repeats, || {
                let _ = projector.render(&rotation, &lattice, &mut reference);
            });
            let mut point = vec![0.0f32; lattice.len()];
            caster.render_into(&rotation, &lattice, &options, &mut point, &Control::none())?;
            let point_ms = time_view(repeats, || {
                let _ =
                    caster.render_into(&rotation, &lattice, &options, &mut point, &Control::none());
            });
            let band = |lattice: &ImageLattice| {
                band_limited(
                    &volume,
                    &rotation,
                    lattice,
                    &Limits::system(),
                    |fine| -> Result<Vec<f32>> {
                        Ok(caster.render(&rotation, fine, &options)?.data)
                    },
                )
            };
            let (banded, report) = band(&lattice)?;
            let band_ms = time_view(repeats, || {
                let _ = band(&lattice);
            });
            let reference: Vec<f64> = reference.iter().map(|&x| f64::from(x)).collect();
            out.rows.push(AliasingRow {
                size: n,
                pixel_mm: p,
                image: lattice.size(),
                factor: report.factor,
                ffp_ms,
                point_error: rel_l2(&point, &reference),
                point_ms,
                band_error: rel_l2(&banded, &reference),
                band_ms,
            });
        }
    }
    Ok(out)
}

/// The summary line: the largest volume at the coarsest pixel.
#[must_use]
pub fn headline(r: &Aliasing) -> Option<String> {
    let x = r.rows.iter().max_by(|a, b| {
        (a.size, a.pixel_mm)
            .partial_cmp(&(b.size, b.pixel_mm))
            .unwrap_or(std::cmp::Ordering::Equal)
    })?;
    Some(format!(
        "Pixels coarser than the voxels ({} mm through {VOXEL_MM} mm, {PHANTOM} {}^3): the point-sampled ray-cast sum differs from `ffp` by {} (aliasing), the band-limited sum (`--band-limit`) by {}.",
        x.pixel_mm,
        x.size,
        sci(x.point_error),
        sci(x.band_error)
    ))
}

/// The whole section.
#[must_use]
pub fn section(r: &Aliasing) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## 7. Pixels coarser than the voxels: band limit and aliasing\n"
    );
    let _ = writeln!(
        md,
        "At pixels coarser than the voxels, `ffp` gives the band-limited (area-averaged) projection of \
         CONVENTIONS.md: it keeps the plane frequencies the pixel lattice can hold and nothing finer. A ray \
         caster point-samples the projection at the pixel centres, so detail finer than the pixels folds back \
         into them: the two images then differ by aliasing, not by either method's error. `sum --band-limit` \
         renders on pixels no coarser than the voxels (a factor finer per image axis, below) and keeps only \
         the coarse lattice's frequencies, which removes the difference. {PHANTOM} N^3 at {VOXEL_MM} mm \
         voxels, view ({}, {}, {}), the default image covering the projection at each pixel size; relative \
         L2 differences against `ffp --tol {REFERENCE_TOL:.0e}` of the same lattice, and median times per \
         view (ray casting: Joseph's slices, trilinear, 2 threads). The blobs are placed and sized in units \
         of the volume, so at 32^3 they are a quarter the size in mm of 128^3's: the smaller N, the more \
         of their detail lies beyond a coarse lattice's band.\n",
        VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2]
    );
    let mut t = Table::new(&[
        ">N",
        ">pixel mm",
        "image",
        "band-limit factor",
        ">ffp ms",
        ">point-sampled sum vs ffp",
        ">point-sampled ms",
        ">band-limited sum vs ffp",
        ">band-limited ms",
    ]);
    for x in &r.rows {
        t.row(vec![
            x.size.to_string(),
            format!("{}", x.pixel_mm),
            format!("{}x{}", x.image[0], x.image[1]),
            format!("{}x{}", x.factor[0], x.factor[1]),
            ms(x.ffp_ms),
            sci(x.point_error),
            ms(x.point_ms),
            sci(x.band_error),
            ms(x.band_ms),
        ]);
    }
    let _ = writeln!(md, "{}", t.to_markdown());
    let _ = writeln!(
        md,
        "At 1 mm pixels (factor 1) both sums are the same image, and their difference from `ffp` is the ray \
         caster's own error (trilinear against band-limited interpolation, as in section 1); the band-limited \
         sum keeps about that error at every pixel size. What the point-sampled sum differs by beyond it is \
         aliasing: it grows as the pixels coarsen and as the blobs shrink, and vanishes where the object has \
         no detail finer than the pixels. The band-limited sum costs about the 1 mm render plus two small \
         FFTs, whatever the pixel size.\n"
    );
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(size: usize, pixel_mm: f64, point_error: f64, band_error: f64) -> AliasingRow {
        AliasingRow {
            size,
            pixel_mm,
            image: [13, 11],
            factor: [4, 4],
            ffp_ms: 0.5,
            point_error,
            point_ms: 1.25,
            band_error,
            band_ms: 12.5,
        }
    }

    #[test]
    fn the_cases_are_coarser_than_the_voxels_and_small_when_quick() {
        let (sizes, pixels) = cases(false);
        assert_eq!(sizes, [32, 64, 128]);
        assert_eq!(pixels, [1.0, 2.0, 4.0]);
        assert!(pixels.iter().all(|&p| p >= VOXEL_MM));
        let (quick, _) = cases(true);
        assert!(quick.iter().all(|&n| n <= 16));
    }

    #[test]
    fn the_headline_takes_the_largest_volume_at_the_coarsest_pixel() {
        let r = Aliasing {
            rows: vec![
                row(32, 4.0, 0.74, 0.031),
                row(128, 1.0, 0.02, 0.02),
                row(128, 4.0, 0.052, 0.011),
                row(64, 4.0, 0.46, 0.024),
            ],
        };
        let h = headline(&r).unwrap();
        assert!(h.contains("4 mm through 1 mm, blobs 128^3"), "{h}");
        assert!(h.contains("by 5.2e-2 (aliasing)"), "{h}");
        assert!(h.contains("by 1.1e-2."), "{h}");
        assert!(headline(&Aliasing::default()).is_none());
    }

    #[test]
    fn the_section_has_one_row_per_case() {
        let r = Aliasing {
            rows: vec![row(32, 1.0, 0.02, 0.02), row(32, 4.0, 0.74, 0.031)],
        };
        let md = section(&r);
        assert!(
            md.starts_with("## 7. Pixels coarser than the voxels"),
            "{md}"
        );
        assert!(
            md.contains("| 32 | 4 | 13x11 | 4x4 | 5.00e-1 | 7.4e-1 | 1.250 | 3.1e-2 | 12.50 |"),
            "{md}"
        );
        assert_eq!(md.matches("\n| 32 |").count(), 2, "{md}");
    }
}
