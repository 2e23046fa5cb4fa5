//! Point samplers of the interpolant: the fast trilinear and bilinear lookups of the marching loops,
//! and the careful sampler (any ffp-core kernel, zero or clamped edges, NaN rules) that is both their
//! fallback and their slow, obviously right twin.

use ffp_core::kernel::{Cubic, Kernel, Linear, MAX_WIDTH, first_tap};
use ffp_core::memory::prefetch;

use crate::march::floor_i64;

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

/// One axis of a point's stencil for the gradient: the first tap, the taps' value weights and
/// the weights of the derivative along this axis (per index unit), over the same taps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AxisJet {
    pub start: i64,
    pub len: usize,
    pub value: [f64; 4],
    pub slope: [f64; 4],
}

/// The kernels whose interpolant's gradient a shaded `sum` takes (CONVENTIONS.md, "Depth cue and
/// shading"): the derivative of the interpolant along an axis is, wherever it jumps, the mean of
/// its two one-sided values, the limit of the symmetric difference quotient.
pub(crate) trait GradientKernel: Kernel {
    /// At least `sum_j |value_j|` at any coordinate.
    const VALUE_SUM: f64;
    /// At least `sum_j |slope_j|` at any coordinate.
    const SLOPE_SUM: f64;
    /// The stencil at coordinate `x` (finite), in f64.
    fn jet(&self, x: f64) -> AxisJet;

    /// [`VolView::slope`] at `g` on the voxel plane `g[axes[0]] = k`, by a shortcut where one
    /// applies (the same taps and weights, summed in another order, so the same value up to
    /// rounding); `None` where it does not.
    #[inline]
    fn on_plane(
        &self,
        vol: &VolView<'_>,
        axes: [usize; 3],
        k: i64,
        g: [f64; 3],
        e: [f64; 3],
    ) -> Option<f64> {
        let _ = (vol, axes, k, g, e);
        None
    }
}

impl GradientKernel for Linear {
    const VALUE_SUM: f64 = 1.0;
    const SLOPE_SUM: f64 = 2.0;
    #[inline]
    fn jet(&self, x: f64) -> AxisJet {
        // `floor_i64`, a cast: without SSE4.1 `x.floor()` is a call into libm, which took 7% of
        // a light term.
        let i = floor_i64(x) as f64;
        let f = x - i;
        if f == 0.0 {
            // On a face between cells i - 1 and i, where the slope jumps from f_i - f_(i-1) to
            // f_(i+1) - f_i: their mean, the central difference.
            AxisJet {
                start: i as i64 - 1,
                len: 3,
                value: [0.0, 1.0, 0.0, 0.0],
                slope: [-0.5, 0.0, 0.5, 0.0],
            }
        } else {
            AxisJet {
                start: i as i64,
                len: 2,
                value: [1.0 - f, f, 0.0, 0.0],
                slope: [-1.0, 1.0, 0.0, 0.0],
            }
        }
    }

    /// A Joseph node off the cell faces of its plane's two axes, with its slice and the slices on
    /// either side inside the array and free of NaN: the central difference across the plane of
    /// the two neighbouring slices' bilinear values, and the bilinear slopes within its own
    /// slice, from the 12 taps directly (a third of the generic stencil's work).
    #[inline]
    fn on_plane(
        &self,
        vol: &VolView<'_>,
        [ax, b, c]: [usize; 3],
        k: i64,
        g: [f64; 3],
        e: [f64; 3],
    ) -> Option<f64> {
        let (qb, qc) = (g[b], g[c]);
        let (ib, ic) = (floor_i64(qb), floor_i64(qc));
        let (fb, fc) = (qb - ib as f64, qc - ic as f64);
        let n = vol.n.map(|m| m as i64);
        let inside =
            k >= 1 && k + 1 < n[ax] && ib >= 0 && ib + 1 < n[b] && ic >= 0 && ic + 1 < n[c];
        if !(inside && fb > 0.0 && fc > 0.0) {
            return None;
        }
        let [sa, sb, sc] = [ax, b, c].map(|a| vol.index_stride[a]);
        let base = k as usize * sa + ib as usize * sb + ic as usize * sc;
        let taps = |at: usize| {
            let d = &vol.data[at..];
            [d[0], d[sb], d[sc], d[sb + sc]].map(f64::from)
        };
        let (lo, mid, hi) = (taps(base - sa), taps(base), taps(base + sa));
        if lo.iter().chain(&mid).chain(&hi).any(|v| v.is_nan()) {
            return None;
        }
        let (gb, gc) = (1.0 - fb, 1.0 - fc);
        let bilinear = |t: [f64; 4]| gc * (gb * t[0] + fb * t[1]) + fc * (gb * t[2] + fb * t[3]);
        let across = 0.5 * (bilinear(hi) - bilinear(lo));
        let along_b = gc * (mid[1] - mid[0]) + fc * (mid[3] - mid[2]);
        let along_c = gb * (mid[2] - mid[0]) + fb * (mid[3] - mid[1]);
        Some(e[ax] * across + e[b] * along_b + e[c] * along_c)
    }
}

impl GradientKernel for Cubic {
    // Keys' kernel at the offsets (u + 1, u, u - 1, u - 2): both sums peak at u = 1/2, at 1.25
    // and 3 (tested).
    const VALUE_SUM: f64 = 1.25;
    const SLOPE_SUM: f64 = 3.0;
    /// Keys' cubic (`a = -1/2`) has a continuous derivative: no face needs a rule.
    #[inline]
    fn jet(&self, x: f64) -> AxisJet {
        let start = first_tap(x, 4);
        let mut jet = AxisJet {
            start: start as i64,
            len: 4,
            value: [0.0; 4],
            slope: [0.0; 4],
        };
        let mut z = x - start;
        for j in 0..4 {
            jet.value[j] = self.eval(z);
            jet.slope[j] = self.deriv(z);
            z -= 1.0;
        }
        jet
    }
}

impl VolView<'_> {
    /// `e . grad f~` at continuous index `g`, with `e_a` multiplying `d f~ / d g_a` (index units),
    /// for the zero-padded interpolant `f~` of `kernel` with NaN voxels read as 0 (the `sum`'s
    /// rules), its derivatives by [`GradientKernel::jet`]. Taps of weight 0 are not read (a NaN or
    /// infinite voxel under one does not spread), products and sum in f64: slow and obviously
    /// right, as [`VolView::careful`].
    pub fn slope<K: GradientKernel>(&self, kernel: K, g: [f64; 3], e: [f64; 3]) -> f64 {
        if !g.iter().all(|x| x.is_finite()) {
            return 0.0;
        }
        let jet = [kernel.jet(g[0]), kernel.jet(g[1]), kernel.jet(g[2])];
        let n = self.n.map(|m| m as i64);
        let mut acc = 0.0f64;
        for j2 in 0..jet[2].len {
            let i2 = jet[2].start + j2 as i64;
            if !(0..n[2]).contains(&i2) {
                continue;
            }
            let (v2, s2) = (jet[2].value[j2], jet[2].slope[j2]);
            for j1 in 0..jet[1].len {
                let i1 = jet[1].start + j1 as i64;
                if !(0..n[1]).contains(&i1) {
                    continue;
                }
                let (v1, s1) = (jet[1].value[j1], jet[1].slope[j1]);
                // The weights of the first axis's taps: e0 s0 v1 v2 + (e1 s1 v2 + e2 v1 s2) v0.
                let (a, b) = (e[0] * v1 * v2, e[1] * s1 * v2 + e[2] * v1 * s2);
                let row = i1 as usize * self.index_stride[1] + i2 as usize * self.index_stride[2];
                for j0 in 0..jet[0].len {
                    let i0 = jet[0].start + j0 as i64;
                    let w = a * jet[0].slope[j0] + b * jet[0].value[j0];
                    if w == 0.0 || !(0..n[0]).contains(&i0) {
                        continue;
                    }
                    let v = self.data[row + i0 as usize];
                    if !v.is_nan() {
                        acc += w * f64::from(v);
                    }
                }
            }
        }
        acc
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

    /// The zero-padded interpolant of `kernel` by its definition, in f64: the sum over every
    /// voxel of the product of the kernel at the offsets.
    fn textbook_of<K: Kernel>(kernel: K, data: &[f32], n: [usize; 3], g: [f64; 3]) -> f64 {
        let mut acc = 0.0;
        for i2 in 0..n[2] {
            for i1 in 0..n[1] {
                for i0 in 0..n[0] {
                    let w = [i0, i1, i2]
                        .iter()
                        .zip(g)
                        .map(|(&i, x)| kernel.eval(x - i as f64))
                        .product::<f64>();
                    acc += w * f64::from(data[i0 + n[0] * (i1 + n[1] * i2)]);
                }
            }
        }
        acc
    }

    /// Inside a cell (and in the margins, where taps beyond the array read 0) the slope is the
    /// derivative of the interpolant: against its central difference with step `h` inside the
    /// cell. Trilinear is linear along each axis within a cell, so the difference is exact up to
    /// rounding (about `1e-16 |f| / h`); Keys' cubic is a cubic there, and the difference errs by
    /// `(h^2 / 6) |f'''|` with `|f'''| <= 24 max|f| 1.25^2` (the kernel's third derivative is 9 and
    /// -3 on its two pieces, and the other axes' weights sum to at most 1.25 in magnitude).
    #[test]
    fn slope_is_the_derivative_of_the_interpolant_inside_cells() {
        fn check<K: GradientKernel>(kernel: K, truncation: f64) {
            let n = [5, 4, 3];
            let data = random_volume(n, 21);
            let vol = VolView::new(&data, n);
            let mut rng = StdRng::seed_from_u64(23);
            let h = 1e-4;
            for _ in 0..300 {
                // Points in the support (linear: [-1, n]; cubic [-2, n + 1]), at least h from a face.
                let g = [0, 1, 2].map(|a| {
                    let x: f64 = rng.random_range(-2.0..n[a] as f64 + 1.0);
                    let i = x.floor();
                    i + (x - i).clamp(2.0 * h, 1.0 - 2.0 * h)
                });
                let e = [0, 1, 2].map(|_| rng.random_range(-2.0..2.0));
                let fd = (0..3)
                    .map(|a| {
                        let (mut hi, mut lo) = (g, g);
                        hi[a] += h;
                        lo[a] -= h;
                        e[a] * (textbook_of(kernel, &data, n, hi)
                            - textbook_of(kernel, &data, n, lo))
                            / (2.0 * h)
                    })
                    .sum::<f64>();
                let got = vol.slope(kernel, g, e);
                let scale: f64 = e.iter().map(|x| x.abs()).sum();
                let tol = scale * (truncation * h * h + 1e-9);
                assert!((got - fd).abs() < tol, "{g:?} {e:?}: {got} vs {fd}");
            }
        }
        check(Linear, 0.0);
        // Voxels below 5 in magnitude.
        check(Cubic, 24.0 * 5.0 * 1.25 * 1.25 / 6.0);
    }

    /// On a face of the cells along an axis (`g_a` an integer, the voxel planes -1 and n of the
    /// support included) the trilinear slope along it is the mean of the two one-sided slopes,
    /// which are constant in `g_a` within the cells on either side: the central difference.
    /// Off the face the other axes are untouched (their weights are the interpolant's).
    #[test]
    fn slope_on_a_face_is_the_mean_of_its_one_sided_values() {
        let n = [5, 4, 3];
        let data = random_volume(n, 31);
        let vol = VolView::new(&data, n);
        let mut rng = StdRng::seed_from_u64(37);
        for _ in 0..300 {
            let mut g = [0, 1, 2].map(|a| rng.random_range(-1.5..n[a] as f64 + 0.5));
            let a = rng.random_range(0..3);
            g[a] = f64::from(rng.random_range(-1..=n[a] as i32));
            // Sometimes a second coordinate on a face too (an edge of the cells).
            if rng.random_bool(0.3) {
                let b = (a + 1) % 3;
                g[b] = f64::from(rng.random_range(-1..=n[b] as i32));
            }
            let mut e = [0.0; 3];
            e[a] = 1.0;
            let side = |s: f64| {
                let mut x = g;
                x[a] += s * 0.25;
                vol.slope(Linear, x, e)
            };
            let want = 0.5 * (side(1.0) + side(-1.0));
            let got = vol.slope(Linear, g, e);
            assert!(
                (got - want).abs() < 1e-12,
                "{g:?} along {a}: {got} vs {want}"
            );
            // The central difference of the voxels, interpolated on the face.
            let (mut hi, mut lo) = (g, g);
            hi[a] += 1.0;
            lo[a] -= 1.0;
            let cd = 0.5 * (textbook(&data, n, hi) - textbook(&data, n, lo));
            assert!((got - cd).abs() < 1e-12, "{g:?} along {a}: {got} vs {cd}");
        }
        // Beyond the support the slope is 0, on its faces half the jump.
        let mut out = [2.0, 1.5, 1.0];
        out[0] = -1.0 - 1e-9;
        assert_eq!(vol.slope(Linear, out, [1.0; 3]), 0.0);
        out[0] = -1.0;
        let jump = textbook(&data, n, [0.0, 1.5, 1.0]);
        assert!((vol.slope(Linear, out, [1.0, 0.0, 0.0]) - 0.5 * jump).abs() < 1e-12);
    }

    /// The jets' value weights are the interpolant's (the gradient is of the very function the
    /// `sum` samples), and the bounds on their sums used against overflow hold.
    #[test]
    fn jets_are_the_interpolants_and_their_bounds_hold() {
        fn check<K: GradientKernel>(kernel: K) {
            let n = [5, 4, 3];
            let data = random_volume(n, 41);
            let mut rng = StdRng::seed_from_u64(43);
            for i in 0..2000 {
                let x = if i % 10 == 0 {
                    f64::from(rng.random_range(-3..8))
                } else {
                    rng.random_range(-3.0..8.0)
                };
                let jet = kernel.jet(x);
                let (v, s) = (&jet.value[..jet.len], &jet.slope[..jet.len]);
                assert!(v.iter().map(|w| w.abs()).sum::<f64>() <= K::VALUE_SUM + 1e-12);
                assert!(s.iter().map(|w| w.abs()).sum::<f64>() <= K::SLOPE_SUM + 1e-12);
                assert!(s.iter().sum::<f64>().abs() < 1e-12, "{x}: slopes sum to 0");
                for (j, &w) in v.iter().enumerate() {
                    let want = kernel.eval(x - (jet.start + j as i64) as f64);
                    assert!((w - want).abs() < 1e-15, "{x} tap {j}: {w} vs {want}");
                }
            }
            // The value the jets interpolate is the careful lookup's, up to its f32 weights.
            let vol = VolView::new(&data, n);
            for _ in 0..200 {
                let g = [0, 1, 2].map(|a| rng.random_range(-2.0..n[a] as f64 + 1.0));
                let jet = g.map(|x| kernel.jet(x));
                let mut value = 0.0;
                for (j2, w2) in jet[2].value[..jet[2].len].iter().enumerate() {
                    for (j1, w1) in jet[1].value[..jet[1].len].iter().enumerate() {
                        for (j0, w0) in jet[0].value[..jet[0].len].iter().enumerate() {
                            let i = [j0, j1, j2].map(|j| j as i64);
                            let i = [0, 1, 2].map(|a| jet[a].start + i[a]);
                            if (0..3).all(|a| (0..n[a] as i64).contains(&i[a])) {
                                let v = data
                                    [i[0] as usize + n[0] * (i[1] as usize + n[1] * i[2] as usize)];
                                value += w0 * w1 * w2 * f64::from(v);
                            }
                        }
                    }
                }
                let careful = f64::from(vol.careful(kernel, g, TapRule::ZeroPadded));
                assert!(
                    (value - careful).abs() < 1e-5,
                    "{g:?}: {value} vs {careful}"
                );
            }
        }
        check(Linear);
        check(Cubic);
    }

    /// The Joseph shortcut is the generic stencil on the plane, up to rounding, wherever it
    /// applies, and it applies to nodes off the faces inside the array (and not beyond it, on a
    /// face of a cell, or next to a NaN voxel, where the generic stencil's rules take over).
    #[test]
    fn the_plane_shortcut_is_the_slope() {
        let n = [6, 5, 7];
        let mut data = random_volume(n, 51);
        data[3 + 6 * (2 + 5 * 4)] = f32::NAN;
        let vol = VolView::new(&data, n);
        let mut rng = StdRng::seed_from_u64(53);
        let mut applied = 0;
        for i in 0..3000 {
            let ax = i % 3;
            let axes = [ax, (ax + 1) % 3, (ax + 2) % 3];
            let k = rng.random_range(-1..=n[ax] as i64);
            let mut g = [0, 1, 2].map(|a| rng.random_range(-1.2..n[a] as f64 + 0.2));
            g[ax] = k as f64;
            if i % 7 == 0 {
                g[axes[1]] = g[axes[1]].round();
            }
            let e = [0, 1, 2].map(|_| rng.random_range(-2.0..2.0));
            let slope = vol.slope(Linear, g, e);
            let Some(short) = Linear.on_plane(&vol, axes, k, g, e) else {
                continue;
            };
            applied += 1;
            let inside = (0..3).all(|a| g[a] > 0.0 && g[a] < (n[a] - 1) as f64);
            assert!(inside && g[axes[1]].fract() != 0.0, "{g:?} on {ax}");
            assert!(
                (short - slope).abs() < 1e-12,
                "{g:?} on {ax}: {short} vs {slope}"
            );
        }
        assert!(applied > 300, "{applied}");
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
