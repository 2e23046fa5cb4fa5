//! The slice grid of a DICOM series: even spacing kept, uneven spacing and gaps resampled onto an
//! even grid, gaps too wide to interpolate across refused.
//!
//! Slices sorted by their depth `z_k` along the normal are evenly spaced when their steps differ
//! by at most [`UNEVEN_FRACTION`] of the median step (the rounding of DICOM's decimal strings and
//! scanners' table positions); the volume then uses the median step. Otherwise (missing slices,
//! a series stitched from two spacings) stacking them at one step would misplace every slice
//! beyond the first uneven step, so the series is resampled:
//!
//! - the grid runs from the first slice to the last, in `round(extent / smallest step)` steps
//!   (at least one), so its step is the smallest step to within half a step over the extent and
//!   both end slices are kept as they are;
//! - a grid slice at depth `z` between slices `k` and `k + 1` is
//!   `(1 - t) A_k + t A_{k+1}` with `t = (z - z_k) / (z_{k+1} - z_k)`, voxel by voxel (linear
//!   interpolation along the normal, exact for values linear in depth); a grid slice within
//!   `1e-3` of a step of an original slice is that slice;
//! - a step more than [`MAX_GAP_RATIO`] times the smallest one is refused: interpolating across
//!   it would invent more than two slices in a row from the two on either side (linear
//!   interpolation's error grows with the square of the gap).

/// Steps differing from the median by at most this fraction are taken as even.
pub(crate) const UNEVEN_FRACTION: f64 = 0.01;
/// The widest step, in smallest steps, that resampling fills (two missing slices in a row).
pub(crate) const MAX_GAP_RATIO: f64 = 3.0;

/// How the slices at sorted depths become the volume's third axis.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SliceGrid {
    /// The volume's slice spacing, mm.
    pub step_mm: f64,
    /// `Some(count)`: resample onto `count` slices `step_mm` apart from the first; `None`: the
    /// slices as they are.
    pub resample: Option<usize>,
    /// What the user should know (a single slice, gaps, uneven steps), if anything.
    pub note: Option<String>,
}

/// The grid for slices at strictly increasing depths `depth` (mm along the normal). `Err` says why
/// the series cannot be resampled soundly, in one line.
pub(crate) fn plan(depth: &[f64]) -> Result<SliceGrid, String> {
    let steps: Vec<f64> = depth.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return Ok(SliceGrid {
            step_mm: 1.0,
            resample: None,
            note: Some("a single slice: slice spacing set to 1 mm".to_owned()),
        });
    }
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let (smallest, largest) = (sorted[0], sorted[sorted.len() - 1]);
    let median = sorted[sorted.len() / 2];
    if largest - smallest <= UNEVEN_FRACTION * median {
        return Ok(SliceGrid {
            step_mm: median,
            resample: None,
            note: None,
        });
    }
    if largest > MAX_GAP_RATIO * smallest * (1.0 + UNEVEN_FRACTION) {
        let k = steps.iter().position(|&s| s == largest).unwrap_or_default();
        return Err(format!(
            "slices at {:.3} and {:.3} mm along the normal are {largest:.3} mm apart, more than \
             {MAX_GAP_RATIO} times the smallest step ({smallest:.3} mm): too wide a gap to \
             interpolate across",
            depth[k],
            depth[k + 1]
        ));
    }
    let extent = depth[depth.len() - 1] - depth[0];
    let count_steps = (extent / smallest).round().max(1.0);
    let step_mm = extent / count_steps;
    // Steps near a multiple r >= 2 of the smallest (within a tenth of a step) are r - 1 missing
    // slices; the others are uneven.
    let missing: f64 = steps
        .iter()
        .map(|s| {
            let r = (s / smallest).round();
            if r >= 2.0 && (s / smallest - r).abs() <= 0.1 {
                r - 1.0
            } else {
                0.0
            }
        })
        .sum();
    let why = if missing > 0.0 {
        let s = if missing == 1.0 { "" } else { "s" };
        format!("about {missing} slice{s} missing")
    } else {
        "uneven slice spacing".to_owned()
    };
    Ok(SliceGrid {
        step_mm,
        resample: Some(count_steps as usize + 1),
        note: Some(format!(
            "{why} (steps from {smallest:.3} to {largest:.3} mm): resampled onto {} slices \
             {step_mm:.3} mm apart (the smallest step fitted to the extent of {extent:.3} mm), \
             each by linear interpolation between the two nearest slices along the normal",
            count_steps as usize + 1
        )),
    })
}

/// Resamples `data` (`depth.len()` slices of `per_slice` samples, at strictly increasing
/// `depth`) onto `out` (`out.len() / per_slice` slices `step_mm` apart from `depth[0]`) as
/// [`plan`] describes; returns how many grid slices were interpolated (not original slices).
///
/// # Panics
/// If `data` or `out` are not whole slices, or `depth` does not match `data`.
pub(crate) fn resample(
    data: &[f32],
    depth: &[f64],
    per_slice: usize,
    step_mm: f64,
    out: &mut [f32],
) -> usize {
    assert!(per_slice > 0 && data.len() == depth.len() * per_slice);
    assert_eq!(out.len() % per_slice, 0);
    let last = depth.len() - 1;
    let mut k = 0;
    let mut interpolated = 0;
    for (j, slice) in out.chunks_exact_mut(per_slice).enumerate() {
        let z = (depth[0] + j as f64 * step_mm).min(depth[last]);
        while k + 1 < last && depth[k + 1] <= z {
            k += 1;
        }
        let near = 1e-3 * step_mm;
        let source = |i: usize| &data[i * per_slice..(i + 1) * per_slice];
        if (z - depth[k]).abs() <= near || k == last {
            slice.copy_from_slice(source(k));
        } else if (depth[k + 1] - z).abs() <= near {
            slice.copy_from_slice(source(k + 1));
        } else {
            let t = (z - depth[k]) / (depth[k + 1] - depth[k]);
            for ((o, &a), &b) in slice.iter_mut().zip(source(k)).zip(source(k + 1)) {
                *o = ((1.0 - t) * f64::from(a) + t * f64::from(b)) as f32;
            }
            interpolated += 1;
        }
    }
    interpolated
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn even_steps_are_kept() {
        let g = plan(&[0.0, 2.5, 5.0, 7.505]).unwrap();
        assert_eq!(g.resample, None);
        assert_eq!(g.note, None);
        assert!((g.step_mm - 2.5).abs() < 1e-12);
        assert_eq!(plan(&[3.0]).unwrap().step_mm, 1.0);
    }

    #[test]
    fn a_missing_slice_is_interpolated_from_its_neighbours() {
        let depth = [0.0, 1.5, 4.5, 6.0];
        let g = plan(&depth).unwrap();
        assert_eq!(g.resample, Some(5));
        assert!((g.step_mm - 1.5).abs() < 1e-12);
        let note = g.note.unwrap();
        assert!(note.contains("about 1 slice missing"), "{note}");
        // Two voxels a slice; values linear in depth (10 per mm) plus a per-voxel offset.
        let data: Vec<f32> = depth
            .iter()
            .flat_map(|z| [10.0 * *z as f32, 10.0 * *z as f32 + 7.0])
            .collect();
        let mut out = vec![0.0; 10];
        assert_eq!(resample(&data, &depth, 2, g.step_mm, &mut out), 1);
        assert_eq!(
            out,
            [0.0, 7.0, 15.0, 22.0, 30.0, 37.0, 45.0, 52.0, 60.0, 67.0]
        );
    }

    #[test]
    fn uneven_steps_are_resampled_onto_the_smallest_fitted_to_the_extent() {
        let depth = [0.0, 1.25, 2.5, 4.0, 5.0];
        let g = plan(&depth).unwrap();
        assert_eq!(g.resample, Some(6));
        assert!((g.step_mm - 1.0).abs() < 1e-12);
        assert!(g.note.unwrap().starts_with("uneven slice spacing"));
        let data: Vec<f32> = depth.iter().map(|z| 40.0 * *z as f32).collect();
        let mut out = vec![0.0; 6];
        // Grid 0..5: 1.25, 2.5 and 5 are not on it, 0 and 4 are (and 5 the last).
        assert_eq!(resample(&data, &depth, 1, 1.0, &mut out), 3);
        for (j, v) in out.iter().enumerate() {
            assert!((v - 40.0 * j as f32).abs() < 1e-4, "{j}: {v}");
        }
    }

    #[test]
    fn a_wide_gap_is_refused() {
        let e = plan(&[0.0, 1.0, 2.0, 6.0, 7.0]).unwrap_err();
        assert!(
            e.contains("2.000 and 6.000") && e.contains("too wide"),
            "{e}"
        );
        // Two missing slices in a row are still filled.
        assert_eq!(plan(&[0.0, 1.0, 4.0, 5.0]).unwrap().resample, Some(6));
    }
}
