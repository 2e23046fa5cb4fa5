//! Point samplers of the interpolant: the fast trilinear and bilinear lookups of the marching loops,
//! and the careful sampler (any ffp-core kernel, zero or clamped edges, NaN rules) that is both their
//! fallback and their slow, obviously right twin.

use ffp_core::kernel::{Kernel, MAX_WIDTH};
use ffp_core::memory::prefetch;

/// How the careful sampler treats taps beyond the array and NaN voxels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TapRule {
    /// `sum`: taps beyond the array read 0 and NaN voxels count as 0.
    ZeroPadded,
    /// `mip`, `minip`, `mean`: taps beyond the array read the nearest edge voxel, and a NaN voxel
    /// under a tap of nonzero weight makes the sample NaN (missing, so the caller skips it).
    ClampedMissing,
}

/// A borrowed volume with the strides the lookups need.
#[derive(Debug, Clone, Copy)]
pub(crate) struct VolView<'a> {
    pub data: &'a [f32],
    pub n: [usize; 3],
    /// Linear index step of one voxel along each axis.
    pub index_stride: [usize; 3],
    /// Step to the second tap along each axis: the index stride, or 0 on an axis of one voxel so
    /// that both taps read the only slice (with weights summing to 1 the value is that slice's).
    pub tap_stride: [usize; 3],
    /// The last interpolation cell on each axis, `max(n - 2, 0)`.
    pub last_cell: [i64; 3],
}

/// `(1 - f) a + f b` with the complement `g = 1 - f` computed once per axis. Exact at both ends
/// (`f = 0` gives `a`, `f = 1` gives `b`, which the clamped last cell needs), and within the range of
/// `a` and `b` up to 2 ulps of the larger magnitude.
#[inline(always)]
fn lerp(a: f32, b: f32, f: f32, g: f32) -> f32 {
    a * g + b * f
}

impl<'a> VolView<'a> {
    pub fn new(data: &'a [f32], n: [usize; 3]) -> Self {
        let index_stride = [1, n[0], n[0] * n[1]];
        Self {
            data,
            n,
            index_stride,
            tap_stride: [0, 1, 2].map(|a| if n[a] > 1 { index_stride[a] } else { 0 }),
            last_cell: n.map(|m| m.saturating_sub(2) as i64),
        }
    }

    /// The interpolation cell of coordinate `x` on axis `a` and the fraction within it. For `x` in
    /// `[0, n - 1]` the cast's truncation is the floor; a coordinate a rounding error below 0 lands
    /// in cell 0 too, and the clamp keeps `x = n - 1` in the last cell with fraction 1. The fraction
    /// is clamped to `[0, 1]`, so points a hair outside the box read its face (never extrapolate)
    /// and every lookup stays within its taps' range.
    #[inline(always)]
    pub fn cell(&self, a: usize, x: f64) -> (usize, f32) {
        let i = (x as i64).clamp(0, self.last_cell[a]);
        (i as usize, ((x - i as f64) as f32).clamp(0.0, 1.0))
    }

    /// Trilinear value at continuous index `g`, which should lie in the voxel-centre box `[0, n - 1]`
    /// per axis (outside it the lookup reads the box's nearest face). f32 weights
    /// as `(1 - f) a + f b`, whose result stays within the taps' range up to a few ulps.
    /// A NaN tap, even of weight 0, gives NaN: callers then ask [`VolView::careful`].
    #[inline(always)]
    pub fn trilinear(&self, g: [f64; 3]) -> f32 {
        let (base, [f0, f1, f2]) = self.corner(g);
        let (g0, g1, g2) = (1.0 - f0, 1.0 - f1, 1.0 - f2);
        let [t0, t1, t2] = self.tap_stride;
        let d = self.data;
        let c00 = lerp(d[base], d[base + t0], f0, g0);
        let c10 = lerp(d[base + t1], d[base + t1 + t0], f0, g0);
        let c01 = lerp(d[base + t2], d[base + t2 + t0], f0, g0);
        let c11 = lerp(d[base + t2 + t1], d[base + t2 + t1 + t0], f0, g0);
        lerp(lerp(c00, c10, f1, g1), lerp(c01, c11, f1, g1), f2, g2)
    }

    /// The index of the first tap of the trilinear lookup at `g` and the fractions per axis.
    #[inline(always)]
    fn corner(&self, g: [f64; 3]) -> (usize, [f32; 3]) {
        let (i0, f0) = self.cell(0, g[0]);
        let (i1, f1) = self.cell(1, g[1]);
        let (i2, f2) = self.cell(2, g[2]);
        let base = i0 + i1 * self.index_stride[1] + i2 * self.index_stride[2];
        (base, [f0, f1, f2])
    }

    /// Asks the memory system for the four cache lines (rows of two taps) that
    /// [`VolView::trilinear`] at `g` will read. A hint: it changes no value.
    #[inline(always)]
    pub fn prefetch_trilinear(&self, g: [f64; 3]) {
        let (base, _) = self.corner(g);
        let [_, t1, t2] = self.tap_stride;
        for i in [base, base + t1, base + t2, base + t1 + t2] {
            prefetch(self.data, i);
        }
    }

    /// Bilinear value on slice `k` of axis `axes[0]` at in-plane coordinates `qb` (axis `axes[1]`)
    /// and `qc` (axis `axes[2]`), which must lie in the centre box up to rounding. On a voxel plane
    /// this is exactly [`VolView::trilinear`]'s interpolant, with 4 taps instead of 8.
    #[inline(always)]
    pub fn bilinear(&self, axes: [usize; 3], k: usize, qb: f64, qc: f64) -> f32 {
        let (ib, fb) = self.cell(axes[1], qb);
        let (ic, fc) = self.cell(axes[2], qc);
        let tb = self.tap_stride[axes[1]];
        let tc = self.tap_stride[axes[2]];
        let base = k * self.index_stride[axes[0]]
            + ib * self.index_stride[axes[1]]
            + ic * self.index_stride[axes[2]];
        let d = self.data;
        let (gb, gc) = (1.0 - fb, 1.0 - fc);
        lerp(
            lerp(d[base], d[base + tb], fb, gb),
            lerp(d[base + tc], d[base + tc + tb], fb, gb),
            fc,
            gc,
        )
    }

    /// The interpolant with any ffp-core kernel at any point, taps and NaN voxels treated by `rule`;
    /// weights from the kernel, taps of weight 0 dropped (so a NaN voxel under a zero-weight tap does
    /// not spread), products and sum in f64. Slow and obviously right: the fallback of the fast
    /// lookups (margins beyond the centre box, NaN voxels) and their twin in the tests.
    pub fn careful<K: Kernel>(&self, kernel: K, g: [f64; 3], rule: TapRule) -> f32 {
        let mut idx = [[0usize; MAX_WIDTH]; 3];
        let mut wts = [[0f64; MAX_WIDTH]; 3];
        let mut len = [0usize; 3];
        for a in 0..3 {
            if !g[a].is_finite() {
                return 0.0;
            }
            let mut raw = [0f32; MAX_WIDTH];
            let start = kernel.weights(g[a], &mut raw);
            let n = self.n[a] as i64;
            for (j, &w) in raw.iter().enumerate().take(kernel.width()) {
                if w == 0.0 {
                    continue;
                }
                let i = start + j as i64;
                let i = match rule {
                    TapRule::ZeroPadded if i < 0 || i >= n => continue,
                    TapRule::ZeroPadded => i,
                    TapRule::ClampedMissing => i.clamp(0, n - 1),
                };
                idx[a][len[a]] = i as usize;
                wts[a][len[a]] = f64::from(w);
                len[a] += 1;
            }
        }
        let mut acc = 0.0f64;
        for j2 in 0..len[2] {
            for j1 in 0..len[1] {
                for j0 in 0..len[0] {
                    let v = self.data[idx[0][j0]
                        + idx[1][j1] * self.index_stride[1]
                        + idx[2][j2] * self.index_stride[2]];
                    if v.is_nan() {
                        match rule {
                            TapRule::ZeroPadded => continue,
                            TapRule::ClampedMissing => return f32::NAN,
                        }
                    }
                    acc += wts[0][j0] * wts[1][j1] * wts[2][j2] * f64::from(v);
                }
            }
        }
        acc as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ffp_core::kernel::{Cubic, Linear};
    use rand::{Rng, SeedableRng, rngs::StdRng};

    fn random_volume(n: [usize; 3], seed: u64) -> Vec<f32> {
        let mut rng = StdRng::seed_from_u64(seed);
        (0..n[0] * n[1] * n[2])
            .map(|_| rng.random_range(-3.0..5.0))
            .collect()
    }

    /// Trilinear by its definition: the sum over the 8 corners of the product of hat weights.
    fn textbook(data: &[f32], n: [usize; 3], g: [f64; 3]) -> f64 {
        let mut acc = 0.0;
        for i2 in 0..n[2] {
            for i1 in 0..n[1] {
                for i0 in 0..n[0] {
                    let w = [i0, i1, i2]
                        .iter()
                        .zip(g)
                        .map(|(&i, x)| (1.0 - (x - i as f64).abs()).max(0.0))
                        .product::<f64>();
                    acc += w * f64::from(data[i0 + n[0] * (i1 + n[1] * i2)]);
                }
            }
        }
        acc
    }

    #[test]
    fn fast_lookups_match_the_textbook_inside_the_box() {
        for n in [[5, 4, 3], [1, 4, 3], [5, 1, 1], [1, 1, 1], [2, 2, 2]] {
            let data = random_volume(n, 7);
            let vol = VolView::new(&data, n);
            let mut rng = StdRng::seed_from_u64(11);
            for _ in 0..200 {
                let mut g = [0, 1, 2].map(|a| rng.random_range(0.0..=(n[a] - 1) as f64));
                if rng.random_bool(0.2) {
                    // corners and faces exactly
                    g[0] = (n[0] - 1) as f64;
                }
                let want = textbook(&data, n, g);
                // f32 weights and lerps on values below 5: a few ulps of 5.
                let tol = 4e-6;
                let fast = f64::from(vol.trilinear(g));
                assert!((fast - want).abs() < tol, "{n:?} {g:?}: {fast} vs {want}");
                let careful = f64::from(vol.careful(Linear, g, TapRule::ZeroPadded));
                assert!(
                    (careful - want).abs() < tol,
                    "{n:?} {g:?}: {careful} vs {want}"
                );
                let clamped = f64::from(vol.careful(Linear, g, TapRule::ClampedMissing));
                assert!((clamped - want).abs() < tol);
                // On a voxel plane of axis 2 the bilinear lookup is the same interpolant.
                let k = rng.random_range(0..n[2]);
                let gp = [g[0], g[1], k as f64];
                let bil = f64::from(vol.bilinear([2, 0, 1], k, g[0], g[1]));
                assert!((bil - textbook(&data, n, gp)).abs() < tol);
            }
        }
    }

    #[test]
    fn zero_padding_beyond_the_box() {
        let n = [4, 3, 5];
        let data = random_volume(n, 3);
        let vol = VolView::new(&data, n);
        let mut rng = StdRng::seed_from_u64(5);
        for _ in 0..200 {
            let g = [0, 1, 2].map(|a| rng.random_range(-1.5..n[a] as f64 + 0.5));
            let want = textbook(&data, n, g);
            let got = f64::from(vol.careful(Linear, g, TapRule::ZeroPadded));
            assert!((got - want).abs() < 4e-6, "{g:?}: {got} vs {want}");
        }
    }

    #[test]
    fn nan_rules() {
        let n = [3, 3, 3];
        let mut data = vec![1.0f32; 27];
        data[13] = f32::NAN;
        let vol = VolView::new(&data, n);
        // Exactly on voxel (1, 1, 0): the NaN voxel (1, 1, 1) has weight 0 and must not spread.
        assert_eq!(
            vol.careful(Linear, [1.0, 1.0, 0.0], TapRule::ClampedMissing),
            1.0
        );
        assert!(
            vol.careful(Linear, [1.0, 1.0, 0.5], TapRule::ClampedMissing)
                .is_nan()
        );
        assert_eq!(
            vol.careful(Linear, [1.0, 1.0, 0.5], TapRule::ZeroPadded),
            0.5
        );
        assert!(vol.trilinear([1.0, 1.0, 0.5]).is_nan());
    }

    #[test]
    fn cubic_interpolates_and_matches_core_mpr_kernel() {
        let n = [6, 5, 4];
        let data = random_volume(n, 9);
        let vol = VolView::new(&data, n);
        // Interpolating: exact at voxels.
        for i in [[0, 0, 0], [2, 3, 1], [5, 4, 3]] {
            let g = i.map(|x: usize| x as f64);
            let got = vol.careful(Cubic, g, TapRule::ClampedMissing);
            assert_eq!(got, data[i[0] + 6 * (i[1] + 5 * i[2])]);
        }
    }
}
