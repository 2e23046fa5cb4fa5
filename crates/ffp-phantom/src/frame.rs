//! Where a phantom sits in a volume: the volume's grid and the scale from the phantom's normalized
//! cube to millimetres.
//!
//! Every phantom is defined in a normalized cube `[-1, 1]^3` and placed in absolute coordinates by one
//! scalar scale, `x_mm = scale_mm * p` with `scale_mm = min_a(n_a d_a) / 2`, the half-extent of the
//! volume box along its shortest side. A common scale keeps shapes true in millimetres (a sphere stays a
//! sphere at anisotropic spacing), and the shortest side bounds it, so every volume, whatever its
//! dimensions, contains the whole object. The same name at `64^3` and `256^3` with the same physical
//! extent is the same object; at `128^3` and `256^3` of 1 mm it is the same object twice as large.

use ffp_core::{Dims, Spacing};
use glam::DVec3;

/// The grid of one volume and the scale that places a phantom in it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    dims: Dims,
    spacing: Spacing,
    scale_mm: f64,
}

impl Frame {
    /// The frame of a volume of `dims` voxels of `spacing`: `scale_mm = min_a(n_a d_a) / 2`.
    #[must_use]
    pub fn new(dims: Dims, spacing: Spacing) -> Self {
        let n = dims.get();
        let d = spacing.mm();
        let scale_mm = (0..3)
            .map(|a| n[a] as f64 * d[a])
            .fold(f64::INFINITY, f64::min)
            / 2.0;
        Self {
            dims,
            spacing,
            scale_mm,
        }
    }

    /// Volume dimensions.
    #[must_use]
    pub fn dims(&self) -> Dims {
        self.dims
    }

    /// Voxel spacing.
    #[must_use]
    pub fn spacing(&self) -> Spacing {
        self.spacing
    }

    /// Millimetres per unit of the phantom's normalized cube.
    #[must_use]
    pub fn scale_mm(&self) -> f64 {
        self.scale_mm
    }

    /// Absolute position (mm) of a point given in the normalized cube.
    #[must_use]
    pub fn mm_from_normalized(&self, p: DVec3) -> DVec3 {
        p * self.scale_mm
    }

    /// Absolute position (mm) of voxel `i`, as CONVENTIONS.md places it: `(i_a - floor(n_a/2)) d_a`.
    #[must_use]
    #[inline]
    pub fn voxel_position_mm(&self, i: [usize; 3]) -> DVec3 {
        let c = self.dims.centre();
        let d = self.spacing.mm();
        DVec3::new(
            (i[0] as f64 - c[0] as f64) * d[0],
            (i[1] as f64 - c[1] as f64) * d[1],
            (i[2] as f64 - c[2] as f64) * d[2],
        )
    }
}

/// One row of voxels along the first axis, as generation walks them: voxel `i` of the row sits at
/// `(xs[i], y, z)` mm, computed with the same expressions as [`Frame::voxel_position_mm`] so that row
/// filling and point evaluation see bit-identical positions.
#[derive(Debug, Clone, Copy)]
pub(crate) struct VoxelRow<'a> {
    /// First coordinates of the row's voxels (the same for every row).
    pub xs: &'a [f64],
    /// Second coordinate.
    pub y: f64,
    /// Third coordinate.
    pub z: f64,
    /// Linear index of the row's first voxel.
    pub first_index: u64,
}

impl VoxelRow<'_> {
    /// Position of voxel `i` of the row.
    #[inline]
    pub fn at(&self, i: usize) -> DVec3 {
        DVec3::new(self.xs[i], self.y, self.z)
    }

    /// The voxels `i` whose first coordinate may lie in `[lo, hi]` mm: a conservative range (one
    /// voxel of slack on each side), clamped to the row.
    pub fn index_range(&self, lo: f64, hi: f64) -> std::ops::Range<usize> {
        let n = self.xs.len();
        let (x0, step) = (
            self.xs[0],
            if n > 1 { self.xs[1] - self.xs[0] } else { 1.0 },
        );
        let a = ((lo - x0) / step).floor() - 1.0;
        let b = ((hi - x0) / step).ceil() + 2.0;
        let clamp = |v: f64| v.clamp(0.0, n as f64) as usize;
        clamp(a)..clamp(b)
    }

    /// The voxels whose first coordinate surely lies in `[lo, hi]` mm: the range shrunk by one voxel
    /// of slack on each side (possibly empty), clamped to the row.
    pub fn index_range_within(&self, lo: f64, hi: f64) -> std::ops::Range<usize> {
        let n = self.xs.len();
        let (x0, step) = (
            self.xs[0],
            if n > 1 { self.xs[1] - self.xs[0] } else { 1.0 },
        );
        let a = ((lo - x0) / step).ceil() + 1.0;
        let b = ((hi - x0) / step).floor();
        let clamp = |v: f64| v.clamp(0.0, n as f64) as usize;
        clamp(a)..clamp(b).max(clamp(a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ffp_core::Volume;

    #[test]
    fn scale_is_half_the_shortest_side() {
        let f = Frame::new(
            Dims::new([256, 256, 96]).unwrap(),
            Spacing::new([0.7, 0.7, 1.4]).unwrap(),
        );
        // 96 * 1.4 = 134.4 mm is shorter than 256 * 0.7 = 179.2 mm.
        assert!((f.scale_mm() - 67.2).abs() < 1e-12);
        let f = Frame::new(Dims::new([128; 3]).unwrap(), Spacing::isotropic_mm(1.0));
        assert_eq!(f.scale_mm(), 64.0);
    }

    #[test]
    fn voxel_positions_match_core() {
        let dims = Dims::new([5, 4, 7]).unwrap();
        let spacing = Spacing::new([0.5, 2.0, 1.25]).unwrap();
        let v = Volume::zeros(dims, spacing).unwrap();
        let f = Frame::new(dims, spacing);
        for i in [[0, 0, 0], [2, 2, 3], [4, 3, 6], [1, 0, 5]] {
            assert_eq!(f.voxel_position_mm(i).to_array(), v.position_mm(i));
        }
    }
}
