//! Min/max bricks (macrocells) for skipping.
//!
//! Brick `b` on an axis holds the interpolation cells `8 b .. 8 b + 7` (cell `i` spans voxels `i` and
//! `i + 1`), so it reads voxels `8 b ..= 8 b + 8`: one voxel of overlap with the next brick, exactly
//! the support of the trilinear (and, on a slice, bilinear) lookup of any point whose cell lies in
//! the brick. A sample there is a convex combination of those voxels, so it lies in the brick's
//! value range, up to the lookup's rounding, which the stored bounds absorb (see [`Bricks::build`]).

use ffp_core::{Limits, Volume};
use rayon::prelude::*;

use crate::Result;

/// log2 of the brick size in cells.
pub(crate) const BRICK_SHIFT: u32 = 3;
/// Cells per brick and axis.
pub(crate) const BRICK: usize = 1 << BRICK_SHIFT;

/// Value bounds of every brick.
#[derive(Debug, Clone)]
pub(crate) struct Bricks {
    /// Bricks per axis.
    pub nb: [usize; 3],
    /// An upper bound of every non-NaN trilinear sample in the brick (`-inf` if all voxels are NaN).
    pub hi: Vec<f32>,
    /// A lower bound likewise (`+inf` if all voxels are NaN).
    pub lo: Vec<f32>,
    /// Every voxel is 0 or NaN, so every `sum` sample (NaN read as 0) is exactly 0.
    pub zero: Vec<bool>,
}

impl Bricks {
    /// Scans the volume once (in parallel over slabs of bricks).
    ///
    /// The lookups compute `(1 - f) a + f b` in f32, three levels deep; each level's result lies in
    /// its inputs' range widened by at most 3 ulps of the largest magnitude involved (two products, a
    /// sum, and weights that sum to 1 within an ulp), so a sample exceeds the brick's true maximum by
    /// at most about 9 ulps of `scale = max(|min|, |max|)`. The bounds are
    /// widened by `32 eps scale` (eps = 2^-23), more than 3 times that, so that a skipped sample can
    /// never have changed a MIP or MinIP; an all-zero brick gets bounds exactly 0, which is exact too
    /// since every lerp of zeros is 0.
    ///
    /// # Errors
    /// [`crate::RaycastError::Core`] if the brick arrays do not fit in memory.
    pub fn build(volume: &Volume<f32>, limits: &Limits) -> Result<Self> {
        let n = volume.dims().get();
        let cells = n.map(|m| m.saturating_sub(1).max(1));
        let nb = cells.map(|c| c.div_ceil(BRICK));
        let count = nb[0] * nb[1] * nb[2];
        let mut hi = limits.alloc("ray-casting bricks", count, 0.0f32)?;
        let mut lo = limits.alloc("ray-casting bricks", count, 0.0f32)?;
        let mut zero = limits.alloc("ray-casting bricks", count, false)?;
        let data = volume.data();
        let plane = nb[0] * nb[1];
        hi.par_chunks_mut(plane)
            .zip(lo.par_chunks_mut(plane))
            .zip(zero.par_chunks_mut(plane))
            .enumerate()
            .for_each(|(b2, ((hi, lo), zero))| {
                for b1 in 0..nb[1] {
                    for b0 in 0..nb[0] {
                        let b = [b0, b1, b2];
                        let range =
                            [0, 1, 2].map(|a| b[a] * BRICK..=(b[a] * BRICK + BRICK).min(n[a] - 1));
                        let (mut mn, mut mx) = (f32::INFINITY, f32::NEG_INFINITY);
                        for i2 in range[2].clone() {
                            for i1 in range[1].clone() {
                                let row = n[0] * (i1 + n[1] * i2);
                                for &v in &data[row + range[0].start()..=row + range[0].end()] {
                                    // NaN compares false and so never enters the range.
                                    if v < mn {
                                        mn = v;
                                    }
                                    if v > mx {
                                        mx = v;
                                    }
                                }
                            }
                        }
                        let j = b0 + nb[0] * b1;
                        let margin = 32.0 * f32::EPSILON * mn.abs().max(mx.abs());
                        if mn <= mx {
                            hi[j] = mx + margin;
                            lo[j] = mn - margin;
                        } else {
                            hi[j] = f32::NEG_INFINITY;
                            lo[j] = f32::INFINITY;
                        }
                        zero[j] = !(mx > 0.0 || mn < 0.0);
                    }
                }
            });
        Ok(Self { nb, hi, lo, zero })
    }

    /// The brick of interpolation cell `cell`.
    #[inline]
    pub fn index(&self, cell: [usize; 3]) -> usize {
        self.index_of(cell.map(|c| c >> BRICK_SHIFT))
    }

    /// The linear index of the brick with brick coordinates `b`.
    #[inline]
    pub fn index_of(&self, b: [usize; 3]) -> usize {
        b[0] + self.nb[0] * (b[1] + self.nb[1] * b[2])
    }

    /// The brick coordinates of the brick with linear index `b` (the inverse of
    /// [`Bricks::index_of`]).
    #[inline]
    pub fn coords(&self, b: usize) -> [usize; 3] {
        [
            b % self.nb[0],
            (b / self.nb[0]) % self.nb[1],
            b / (self.nb[0] * self.nb[1]),
        ]
    }

    /// The box of bricks `lo..=hi` widened by `halo` bricks on every side, within the array of
    /// bricks: the bricks holding every voxel that a lookup reading up to `halo` bricks beyond
    /// its node's brick can reach.
    #[inline]
    pub fn widened(&self, lo: [usize; 3], hi: [usize; 3], halo: usize) -> ([usize; 3], [usize; 3]) {
        (
            lo.map(|x| x.saturating_sub(halo)),
            [0, 1, 2].map(|a| (hi[a] + halo).min(self.nb[a] - 1)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::VolView;
    use ffp_core::{Dims, Spacing};
    use rand::{Rng, SeedableRng, rngs::StdRng};

    #[test]
    fn every_sample_lies_within_its_brick() {
        let dims = [19, 9, 17];
        let mut rng = StdRng::seed_from_u64(2);
        let vol = Volume::from_fn(Dims::new(dims).unwrap(), Spacing::isotropic_mm(1.0), |i| {
            if i[0] > 12 {
                0.0
            } else {
                ((i[0] * 7 + i[1] * 3 + i[2]) % 11) as f32 * 100.3 - 400.0
            }
        })
        .unwrap();
        let bricks = Bricks::build(&vol, &Limits::system()).unwrap();
        assert_eq!(bricks.nb, [3, 1, 2]);
        let view = VolView::new(vol.data(), dims);
        for _ in 0..20_000 {
            let g = [0, 1, 2].map(|a| rng.random_range(0.0..=(dims[a] - 1) as f64));
            let cell = [0, 1, 2].map(|a| view.cell(a, g[a]).0);
            let b = bricks.index(cell);
            let v = view.trilinear(g);
            assert!(v <= bricks.hi[b] && v >= bricks.lo[b], "{g:?}: {v}");
            if bricks.zero[b] {
                assert_eq!(v, 0.0);
            }
        }
        // The bricks of cells 16.. on axis 0 (voxels 16..=18) hold only zeros.
        assert!(bricks.zero[2]);
        assert!(!bricks.zero[0]);
    }
}
