//! The per-ray integrator: which samples a ray takes, with what weights, and how bricks let it skip.
//!
//! A ray `g(t) = p + t dir` (continuous voxel index, `t` in mm) samples *nodes* of an arithmetic
//! progression `g_k = a + k c` at depths `t_k = t0 + k dt`:
//!
//! - `Slices`: the crossings of the voxel planes `g_axis = k` of the dominant axis, so `c_axis = 1`,
//!   `a_axis = 0` and the node's axis coordinate is the integer `k` exactly; `|dt| = 1 / |dir_axis|`.
//! - `Step(h)`: `t_k = k h`, so `c = h dir`.
//!
//! Whole-ray `sum` with `Slices` integrates the zero-padded interpolant, which vanishes continuously
//! at its support's faces, with the uniform rule `|dt| sum_k f(g_k)` over every node (the trapezoid
//! rule on the whole line: Joseph's projector). Everything else (mip, minip, mean, slabs that cut
//! the support, and every `Step` sum, whose step may be longer than the chord) works on a closed
//! interval `[ta, tb]`: the nodes inside it plus the two ends, with trapezoid weights on that
//! non-uniform partition.

use ffp_core::kernel::{Cubic, Linear};

use crate::bricks::{BRICK, BRICK_SHIFT, Bricks};
use crate::clip::{Direction, clip, greater, lesser};
use crate::sampler::{GradientKernel, TapRule, VolView};
use crate::{RayMethod, RayStats};

/// [`snap`]'s window: coordinates within this of an integer are snapped to it (as MPR's are),
/// so that axis-aligned rays and chord ends on voxel planes read voxels exactly.
const SNAP: f64 = ffp_core::geometry::SNAP;

/// Points within this many voxels of the centre box count as inside it (for mip, minip, mean and
/// the fast lookups), so that a ray lying in a face of the box, such as every ray through a
/// one-voxel-thick volume seen edge-on, is not lost to a direction component of 1e-17 instead of 0.
pub(crate) const INSIDE_VOX: f64 = SNAP;

pub(crate) use ffp_core::geometry::snap;

/// `[f(0), f(1), f(2)]`, written out: `[0, 1, 2].map(f)` left a call per use in the per-ray
/// code of slab rays (`array::try_map`, a fifth of their instructions with the snaps it wraps).
#[inline(always)]
pub(crate) fn each3<T>(f: impl Fn(usize) -> T) -> [T; 3] {
    [f(0), f(1), f(2)]
}

/// `x.floor()` as an integer for `|x| < 2^63`, by a cast (without SSE4.1 `f64::floor` is a call
/// into libm).
#[inline]
pub(crate) fn floor_i64(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) > x { i - 1 } else { i }
}

#[inline]
fn ceil_i64(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) < x { i + 1 } else { i }
}

/// Which part of each ray counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Extent {
    /// The whole line.
    Full,
    /// `t` in `[lo, hi]` mm.
    Slab { lo: f64, hi: f64 },
}

/// Where nodes lie.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum NodeLattice {
    /// Voxel planes of `axes[0]`; `axes[1]`, `axes[2]` are the in-plane axes.
    Slices { axes: [usize; 3] },
    /// Uniform depths `k h`.
    Step { h: f64 },
}

/// The node progression of one ray.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Prog {
    pub a: [f64; 3],
    pub c: [f64; 3],
    pub t0: f64,
    pub dt: f64,
    /// Allowed node indices (the slices of the array for `Slices`).
    pub kmin: i64,
    pub kmax: i64,
}

impl Prog {
    /// Node `k`'s position: the single definition that samplers and bricks both use, so that a
    /// node's brick is exactly the brick of the cell it is sampled in.
    #[inline(always)]
    pub fn pos(&self, k: i64) -> [f64; 3] {
        let kf = k as f64;
        [
            self.a[0] + kf * self.c[0],
            self.a[1] + kf * self.c[1],
            self.a[2] + kf * self.c[2],
        ]
    }

    #[inline]
    pub fn t(&self, k: i64) -> f64 {
        self.t0 + k as f64 * self.dt
    }

    /// Node indices whose depth may lie in `[ta, tb]`: a superset by one node on each side.
    pub(crate) fn range(&self, ta: f64, tb: f64) -> (i64, i64) {
        let (ka, kb) = ((ta - self.t0) / self.dt, (tb - self.t0) / self.dt);
        let lo = floor_i64(lesser(ka, kb)).saturating_sub(1).max(self.kmin);
        let hi = ceil_i64(greater(ka, kb)).saturating_add(1).min(self.kmax);
        (lo, hi)
    }
}

/// The shrink-to-fit of a superset `[lo, hi]` of an interval of node indices given by a predicate
/// that holds on an interval (positions and depths are monotone in `k`).
#[inline(always)]
fn shrink(mut lo: i64, mut hi: i64, keep: impl Fn(i64) -> bool) -> (i64, i64) {
    while lo <= hi && !keep(lo) {
        lo += 1;
    }
    while hi >= lo && !keep(hi) {
        hi -= 1;
    }
    (lo, hi)
}

/// How nodes are looked up.
pub(crate) trait NodeSampler: Sync {
    /// Bricks bound this sampler's values (false for the overshooting cubic kernel).
    const BRICKS: bool;
    /// How many bricks beyond the brick of a node's cell its lookup may read, on each side: 0 for
    /// the interpolants, whose taps lie in the brick; 1 for the light term, whose derivative on a
    /// cell face reads the voxels on either side of it. Skipping tests the box widened by as much.
    const HALO: usize = 0;
    /// The sampler reads only the centre box, so nodes beyond it need the careful lookup (`sum`).
    const NEEDS_MARGINS: bool;
    /// Node `k` of `p`, which lies in the centre box up to rounding (NaN if a tap is NaN).
    fn node(&self, vol: &VolView<'_>, p: &Prog, k: i64) -> f32;
    /// Any point (chord ends, margins, NaN fallback) by the careful rules.
    fn careful(&self, vol: &VolView<'_>, g: [f64; 3], rule: TapRule) -> f32;

    /// What a sampler computes once per ray run and its sweeps and cell lookups then share.
    type Ray: Copy;
    /// The per-ray constants of nodes `k0..=k1` of `p` (every later sweep lies within them).
    fn ray(&self, vol: &VolView<'_>, p: &Prog, k0: i64, k1: i64) -> Self::Ray;

    /// [`NodeSampler::sweep`] with the constants of [`NodeSampler::ray`].
    #[inline]
    fn sweep_ray<A: Acc>(
        &self,
        vol: &VolView<'_>,
        p: &Prog,
        _ray: &Self::Ray,
        k0: i64,
        k1: i64,
        acc: &mut A,
    ) {
        self.sweep(vol, p, k0, k1, acc);
    }

    /// The interpolation cells node `k` reads, by the very arithmetic of the lookup (with the
    /// constants of [`NodeSampler::ray`]), so that a node's brick is exactly the brick of its taps.
    #[inline]
    fn ray_cells(&self, vol: &VolView<'_>, p: &Prog, _ray: &Self::Ray, k: i64) -> [usize; 3] {
        let g = p.pos(k);
        [0, 1, 2].map(|a| vol.cell(a, g[a]).0)
    }

    /// Nodes `k0..=k1` of `p`, all in the centre box, into `acc` in increasing `k`, without
    /// skipping: the innermost loop of every method.
    #[inline]
    fn sweep<A: Acc>(&self, vol: &VolView<'_>, p: &Prog, k0: i64, k1: i64, acc: &mut A) {
        for k in k0..=k1 {
            let v = self.node(vol, p, k);
            acc.add(if v.is_nan() {
                self.careful(vol, p.pos(k), A::RULE)
            } else {
                v
            });
        }
    }

    /// Node `k` of a `sum` beyond the centre box (zero-padded taps, NaN read as 0).
    #[inline]
    fn margin(&self, vol: &VolView<'_>, p: &Prog, k: i64) -> f32 {
        self.careful(vol, p.pos(k), TapRule::ZeroPadded)
    }

    /// The axis whose voxel planes carry the nodes, if they lie on planes: node `k` is then on
    /// plane `k`, and bricks can be taken a slab of [`crate::bricks::BRICK`] planes at a time.
    fn slice_axis(&self) -> Option<usize> {
        None
    }
}

/// Bilinear lookups on the slices of `axes[0]`.
pub(crate) struct SliceNodes {
    pub axes: [usize; 3],
}

/// One ray's constants for the Joseph loop, hoisted out of it.
#[derive(Clone, Copy)]
pub(crate) struct SweepRay {
    pub qb0: i64,
    pub dqb: i64,
    pub qc0: i64,
    pub dqc: i64,
    /// Index strides of the in-plane axes and of the slice axis.
    pub sb: usize,
    pub sc: usize,
    pub sa: usize,
    /// Tap strides (0 on an axis of one voxel).
    pub tb: usize,
    pub tc: usize,
    pub lb: i64,
    pub lc: i64,
    pub la: i64,
}

impl SweepRay {
    #[inline(always)]
    pub fn new([ax, b, c]: [usize; 3], vol: &VolView<'_>, p: &Prog) -> Self {
        Self {
            qb0: fixed(p.a[b]),
            dqb: fixed(p.c[b]),
            qc0: fixed(p.a[c]),
            dqc: fixed(p.c[c]),
            sb: vol.index_stride[b],
            sc: vol.index_stride[c],
            sa: vol.index_stride[ax],
            tb: vol.tap_stride[b],
            tc: vol.tap_stride[c],
            lb: vol.last_cell[b],
            lc: vol.last_cell[c],
            la: vol.last_cell[ax],
        }
    }

    /// Whether node `k`'s cell lies inside the array on both in-plane axes, so that the clamps of
    /// [`fixed_cell`] are the identity for it.
    #[inline(always)]
    fn inside(&self, k: i64) -> bool {
        let (ib, ic) = (
            (self.qb0 + k * self.dqb) >> FIXED_BITS,
            (self.qc0 + k * self.dqc) >> FIXED_BITS,
        );
        (0..=self.lb).contains(&ib) && (0..=self.lc).contains(&ic)
    }

    /// The cells node `k`'s lookup reads, on axes `[ax, b, c]`.
    #[inline(always)]
    pub fn cells(&self, [ax, b, c]: [usize; 3], k: i64) -> [usize; 3] {
        let mut cell = [0; 3];
        cell[ax] = k.clamp(0, self.la) as usize;
        cell[b] = fixed_cell(self.qb0 + k * self.dqb, self.lb).0;
        cell[c] = fixed_cell(self.qc0 + k * self.dqc, self.lc).0;
        cell
    }

    /// Node `k`'s lookup where a tap is NaN, with NaN voxels treated by `rule`: `ZeroPadded` reads
    /// them as 0, `ClampedMissing` makes the sample missing (NaN) if one has nonzero weight and
    /// drops it otherwise. On the node's own cell and f32 fractions, those of the sweep: a position
    /// recomputed in f64 can land a rounding error across a voxel plane, into a cell whose brick
    /// the node was not judged by (a skipped sample would then not be 0) and where a NaN
    /// neighbour has weight 1e-16 instead of 0.
    #[inline(never)]
    pub fn masked(&self, d: &[f32], k: i64, rule: TapRule) -> f32 {
        let (ib, fb) = fixed_cell(self.qb0 + k * self.dqb, self.lb);
        let (ic, fc) = fixed_cell(self.qc0 + k * self.dqc, self.lc);
        let base = k as usize * self.sa + ib * self.sb + ic * self.sc;
        let (gb, gc) = (1.0 - fb, 1.0 - fc);
        let (tb, tc) = (self.tb, self.tc);
        let index = [base, base + tb, base + tc, base + tb + tc];
        let weight = [gb * gc, fb * gc, gb * fc, fb * fc];
        let mut taps = [0.0; 4];
        for j in 0..4 {
            let v = d[index[j]];
            if !v.is_nan() {
                taps[j] = v;
            } else if rule == TapRule::ClampedMissing && weight[j] != 0.0 {
                return f32::NAN;
            }
        }
        bilerp(taps, fb, fc)
    }

    /// Nodes `k0..=k1` (none if `k1 < k0`) until a NaN, as [`SliceRay::sweep`]. `CLAMP`:
    /// the cells may leave the array (else the caller checked they do not); `PAIR`: the first
    /// in-plane axis has tap stride 1, so a row's two taps are adjacent.
    #[inline(always)]
    fn sweep<A: Acc, const CLAMP: bool, const PAIR: bool>(
        &self,
        d: &[f32],
        k0: i64,
        k1: i64,
        acc: &mut A,
    ) -> Option<i64> {
        if k1 < k0 {
            return None;
        }
        let Self {
            dqb,
            dqc,
            sb,
            sc,
            sa,
            tb,
            tc,
            lb,
            lc,
            ..
        } = *self;
        let t11 = tc + tb;
        let mut value = *acc;
        // Exact integers, so stepping by `dq` gives every node the value `q0 + k dq` that
        // `SweepRay::cells` computes directly for the bricks.
        let (mut qb, mut qc) = (self.qb0 + k0 * dqb, self.qc0 + k0 * dqc);
        let mut slice = k0 as usize * sa;
        // The slice index is the loop counter: one register fewer than a separate `k`.
        let end = k1 as usize * sa;
        let mut nan = None;
        while slice <= end {
            let ((ib, fb), (ic, fc)) = if CLAMP {
                (fixed_cell(qb, lb), fixed_cell(qc, lc))
            } else {
                (fixed_cell_inside(qb), fixed_cell_inside(qc))
            };
            let base = slice + ib * sb + ic * sc;
            let taps = if PAIR {
                // Ranges two long are [f32; 2]: the conversions cannot fail.
                #[allow(clippy::expect_used)]
                let r0: [f32; 2] = d[base..base + 2].try_into().expect("a pair");
                #[allow(clippy::expect_used)]
                let r1: [f32; 2] = d[base + tc..base + tc + 2].try_into().expect("a pair");
                [r0[0], r0[1], r1[0], r1[1]]
            } else {
                [d[base], d[base + tb], d[base + tc], d[base + t11]]
            };
            let v = bilerp(taps, fb, fc);
            if v.is_nan() {
                nan = Some((slice / sa.max(1)) as i64);
                break;
            }
            value.add(v);
            qb += dqb;
            qc += dqc;
            slice += sa;
        }
        *acc = value;
        nan
    }
}

/// A [`SliceNodes`] ray: its Joseph constants and the run of nodes, within the range it was made
/// for, whose cells lie inside the array (found once by [`shrink`], since the cells are monotone
/// in `k`; empty if `i0 > i1`).
#[derive(Clone, Copy)]
pub(crate) struct SliceRay {
    r: SweepRay,
    i0: i64,
    i1: i64,
}

impl SliceRay {
    /// Nodes `k0..=k1` into `acc` until one has a NaN tap, whose index is returned (unevaluated).
    /// The slow fallback stays outside this loop, so that no call inside it forces the per-ray
    /// values out of registers.
    ///
    /// Nodes in the interior run take a loop without the clamps of [`fixed_cell`], which are the
    /// identity there, and with the two taps of a row read as one pair when the first in-plane
    /// axis is the array's contiguous one: the same arithmetic on the same values, so the same bits.
    #[inline]
    fn sweep<A: Acc>(&self, d: &[f32], k0: i64, k1: i64, acc: &mut A) -> Option<i64> {
        let r = &self.r;
        let (i0, i1) = (self.i0.max(k0), self.i1.min(k1));
        if i0 > i1 {
            return r.sweep::<A, true, false>(d, k0, k1, acc);
        }
        if let Some(nan) = r.sweep::<A, true, false>(d, k0, i0 - 1, acc) {
            return Some(nan);
        }
        let middle = if r.tb == 1 {
            r.sweep::<A, false, true>(d, i0, i1, acc)
        } else {
            r.sweep::<A, false, false>(d, i0, i1, acc)
        };
        if middle.is_some() {
            return middle;
        }
        r.sweep::<A, true, false>(d, i1 + 1, k1, acc)
    }
}

/// What one ray's brick tests leave for the next ray of its row, which crosses nearly the same
/// bricks: the wait after a failed test, so that a row through a noisy background stops testing
/// early in every ray instead of relearning it ray by ray.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct SkipHint {
    backoff: u32,
    /// Groups still to sweep untested. A ray starts testing afresh (only the backoff carries
    /// to the next ray); `Ctx::cast_tile` carries it from tile to tile too, as a slab's tile
    /// holds only three or four groups.
    wait: u32,
}

impl SkipHint {
    /// Whether the next group is to be tested; if not, it is swept untested and the wait is one
    /// group shorter.
    #[inline]
    pub fn test_due(&mut self) -> bool {
        if self.wait > 0 {
            self.wait -= 1;
            false
        } else {
            true
        }
    }

    /// A test's outcome: a skip resets the backoff; a failure waits `backoff` groups untested and
    /// doubles it (from 1 up to [`MAX_BACKOFF`]), so that tests back off where they keep failing.
    #[inline]
    pub fn record(&mut self, skipped: bool) {
        if skipped {
            self.backoff = 0;
        } else {
            self.wait = self.backoff;
            self.backoff = (self.backoff * 2).clamp(1, MAX_BACKOFF);
        }
    }
}

/// The most groups of [`BRICK`] slices swept untested after a failed brick test.
const MAX_BACKOFF: u32 = 32;

/// Fraction bits of the sweep's fixed-point in-plane coordinates: 2^-32 voxel, so a ray of
/// 10^5 nodes drifts from its f64 line by at most about 2^-32 10^5 = 2e-5 voxel (the step is
/// rounded once), far below any interpolation error, while integer steps cost one add and make the
/// cell and fraction one shift and one conversion instead of a saturating float-to-int cast.
pub(crate) const FIXED_BITS: u32 = 32;

/// `x` in fixed point (truncated; only consistency matters, and every user goes through here).
#[inline]
pub(crate) fn fixed(x: f64) -> i64 {
    (x * (1u64 << FIXED_BITS) as f64) as i64
}

/// `VolView::cell` in fixed point: the cell `floor(q)` clamped to `[0, last]`, and the fraction
/// within it clamped to `[0, 1]` (a node a rounding error outside the centre box reads its face).
#[inline(always)]
fn fixed_cell(q: i64, last: i64) -> (usize, f32) {
    let i = (q >> FIXED_BITS).max(0).min(last);
    (i as usize, fixed_fraction(q, i).clamp(0.0, 1.0))
}

/// `q`'s offset from the start of cell `i`, in cells.
#[inline(always)]
fn fixed_fraction(q: i64, i: i64) -> f32 {
    (q - (i << FIXED_BITS)) as f32 * (1.0 / (1u64 << FIXED_BITS) as f32)
}

/// [`fixed_cell`] for a `q` whose cell is known to lie in `[0, last]`: the clamps are the
/// identity there, so this is the same value without them.
#[inline(always)]
fn fixed_cell_inside(q: i64) -> (usize, f32) {
    let i = q >> FIXED_BITS;
    (i as usize, fixed_fraction(q, i))
}

impl NodeSampler for SliceNodes {
    const BRICKS: bool = true;
    const NEEDS_MARGINS: bool = true;
    #[inline(always)]
    fn node(&self, vol: &VolView<'_>, p: &Prog, k: i64) -> f32 {
        let [_, b, c] = self.axes;
        let kf = k as f64;
        // The same expressions as `Prog::pos`, so bricks and lookups agree bit for bit.
        vol.bilinear(
            self.axes,
            k as usize,
            p.a[b] + kf * p.c[b],
            p.a[c] + kf * p.c[c],
        )
    }
    fn careful(&self, vol: &VolView<'_>, g: [f64; 3], rule: TapRule) -> f32 {
        vol.careful(Linear, g, rule)
    }

    /// Joseph's loop: per node two multiply-adds for the in-plane coordinates (the same
    /// expressions as [`Prog::pos`], with `k` counted in f64 so that `kf` is `k as f64` exactly),
    /// the slice's base index advanced by one stride, and 4 taps. Per-ray constants are hoisted
    /// here, out of the loop, which the generic [`NodeSampler::node`] cannot do.
    #[inline]
    fn sweep<A: Acc>(&self, vol: &VolView<'_>, p: &Prog, k0: i64, k1: i64, acc: &mut A) {
        let ray = self.ray(vol, p, k0, k1);
        self.sweep_ray(vol, p, &ray, k0, k1, acc);
    }

    type Ray = SliceRay;
    #[inline]
    fn ray(&self, vol: &VolView<'_>, p: &Prog, k0: i64, k1: i64) -> SliceRay {
        let r = SweepRay::new(self.axes, vol, p);
        let (i0, i1) = shrink(k0, k1, |k| r.inside(k));
        SliceRay { r, i0, i1 }
    }

    #[inline]
    fn sweep_ray<A: Acc>(
        &self,
        vol: &VolView<'_>,
        _: &Prog,
        ray: &SliceRay,
        k0: i64,
        k1: i64,
        acc: &mut A,
    ) {
        let mut k = k0;
        while k <= k1 {
            match ray.sweep(vol.data, k, k1, acc) {
                None => return,
                Some(nan) => {
                    acc.add(ray.r.masked(vol.data, nan, A::RULE));
                    k = nan + 1;
                }
            }
        }
    }

    #[inline]
    fn ray_cells(&self, _: &VolView<'_>, _: &Prog, ray: &SliceRay, k: i64) -> [usize; 3] {
        ray.r.cells(self.axes, k)
    }

    /// The zero-padded bilinear lookup on slice `k` (taps beyond the array read 0), which is what
    /// the careful lookup computes there, in f32 like the fast lookups; NaN taps go to it.
    #[inline]
    fn margin(&self, vol: &VolView<'_>, p: &Prog, k: i64) -> f32 {
        let [ax, b, c] = self.axes;
        let kf = k as f64;
        let (qb, qc) = (p.a[b] + kf * p.c[b], p.a[c] + kf * p.c[c]);
        let (ib, ic) = (floor_i64(qb), floor_i64(qc));
        let (nb, nc) = (vol.n[b] as i64, vol.n[c] as i64);
        if ib < -1 || ib >= nb || ic < -1 || ic >= nc {
            // Every tap beyond the array: the interpolant below of four zeros with weights of
            // at least 0 is +0, without reading or weighing anything (nodes of the range's
            // margin of one, past the support).
            return 0.0;
        }
        let (fb, fc) = ((qb - ib as f64) as f32, (qc - ic as f64) as f32);
        let slice = k as usize * vol.index_stride[ax];
        let tap = |jb: i64, jc: i64| {
            if (0..nb).contains(&jb) && (0..nc).contains(&jc) {
                vol.data
                    [slice + jb as usize * vol.index_stride[b] + jc as usize * vol.index_stride[c]]
            } else {
                0.0
            }
        };
        let v = bilerp(
            [
                tap(ib, ic),
                tap(ib + 1, ic),
                tap(ib, ic + 1),
                tap(ib + 1, ic + 1),
            ],
            fb,
            fc,
        );
        if v.is_nan() {
            vol.careful(Linear, p.pos(k), TapRule::ZeroPadded)
        } else {
            v
        }
    }

    fn slice_axis(&self) -> Option<usize> {
        Some(self.axes[0])
    }
}

/// The bilinear interpolant of taps `[v00, v10, v01, v11]` at fractions `fb` (first index) and
/// `fc`, as `(1 - f) a + f b` per axis like [`VolView::bilinear`] (exact at both ends).
#[inline(always)]
fn bilerp(t: [f32; 4], fb: f32, fc: f32) -> f32 {
    let (gb, gc) = (1.0 - fb, 1.0 - fc);
    (t[0] * gb + t[1] * fb) * gc + (t[2] * gb + t[3] * fb) * fc
}

/// Trilinear lookups anywhere along the ray.
pub(crate) struct StepNodes;

impl NodeSampler for StepNodes {
    const BRICKS: bool = true;
    const NEEDS_MARGINS: bool = true;
    type Ray = ();
    fn ray(&self, _: &VolView<'_>, _: &Prog, _: i64, _: i64) {}
    #[inline(always)]
    fn node(&self, vol: &VolView<'_>, p: &Prog, k: i64) -> f32 {
        vol.trilinear(p.pos(k))
    }
    fn careful(&self, vol: &VolView<'_>, g: [f64; 3], rule: TapRule) -> f32 {
        vol.careful(Linear, g, rule)
    }
}

/// Keys cubic lookups (always careful).
pub(crate) struct CubicNodes {
    pub rule: TapRule,
}

impl NodeSampler for CubicNodes {
    const BRICKS: bool = false;
    const NEEDS_MARGINS: bool = false;
    type Ray = ();
    fn ray(&self, _: &VolView<'_>, _: &Prog, _: i64, _: i64) {}
    #[inline(always)]
    fn node(&self, vol: &VolView<'_>, p: &Prog, k: i64) -> f32 {
        vol.careful(Cubic, p.pos(k), self.rule)
    }
    fn careful(&self, vol: &VolView<'_>, g: [f64; 3], rule: TapRule) -> f32 {
        vol.careful(Cubic, g, rule)
    }
}

/// The light term of a shaded `sum` at every node and chord end `g`: `w(g) (e . grad f~)(g)`, the
/// depth weight times the derivative of the zero-padded interpolant of `K` along the light, by
/// the careful rules everywhere ([`VolView::slope`]; NaN voxels read as 0).
pub(crate) struct LightNodes<K> {
    pub kernel: K,
    /// The light in index units: `e_a = S L_a / d_a`, so that `e . grad_g f~ = S L . grad f~`.
    pub e: [f64; 3],
    /// The depth weight as an affine function of the continuous index: `w = w0 + beta . g`.
    pub w0: f64,
    pub beta: [f64; 3],
    /// The axes `[ax, b, c]` of Joseph's lattice, whose voxel planes of `ax` carry the nodes, if
    /// they lie on planes.
    pub slices: Option<[usize; 3]>,
}

impl<K: GradientKernel> LightNodes<K> {
    #[inline]
    fn weight(&self, g: [f64; 3]) -> f64 {
        self.w0 + self.beta[0] * g[0] + self.beta[1] * g[1] + self.beta[2] * g[2]
    }

    #[inline]
    fn at(&self, vol: &VolView<'_>, g: [f64; 3]) -> f32 {
        (self.weight(g) * vol.slope(self.kernel, g, self.e)) as f32
    }
}

impl<K: GradientKernel> NodeSampler for LightNodes<K> {
    // Zero voxels have a zero gradient whatever the kernel, and bricks are only asked whether
    // they hold zeros (`SumAcc`), so the cubic kernel's overshoot does not matter here.
    const BRICKS: bool = true;
    // Every node goes through the careful lookup (and so do chord ends, in `Ctx::point`).
    const NEEDS_MARGINS: bool = false;
    const HALO: usize = 1;
    type Ray = ();
    fn ray(&self, _: &VolView<'_>, _: &Prog, _: i64, _: i64) {}
    #[inline]
    fn node(&self, vol: &VolView<'_>, p: &Prog, k: i64) -> f32 {
        let g = p.pos(k);
        if let Some(axes) = self.slices
            && let Some(slope) = self.kernel.on_plane(vol, axes, k, g, self.e)
        {
            return (self.weight(g) * slope) as f32;
        }
        self.at(vol, g)
    }
    fn careful(&self, vol: &VolView<'_>, g: [f64; 3], _: TapRule) -> f32 {
        self.at(vol, g)
    }
    fn slice_axis(&self) -> Option<usize> {
        self.slices.map(|axes| axes[0])
    }
}

/// A method's running value along one ray.
pub(crate) trait Acc: Copy {
    const METHOD: RayMethod;
    const RULE: TapRule;
    fn new() -> Self;
    /// Adds a sample; NaN (missing) is ignored by all but `sum`, which never sees one.
    fn add(&mut self, v: f32);
    /// Whether no sample in brick `b` can change this value.
    fn skip(&self, bricks: &Bricks, b: usize) -> bool;
    /// Whether no sample in any brick of the box `lo..=hi` (brick coordinates) can change it.
    #[inline]
    fn skip_box(&self, bricks: &Bricks, lo: [usize; 3], hi: [usize; 3]) -> bool {
        // Rows of the box are runs of consecutive brick indices: exclusive ranges and one index
        // per row (inclusive ranges cost a flag test a step in the brick tests of every group).
        for b2 in lo[2]..hi[2] + 1 {
            for b1 in lo[1]..hi[1] + 1 {
                let row = bricks.index_of([0, b1, b2]);
                for b in row + lo[0]..row + hi[0] + 1 {
                    if !self.skip(bricks, b) {
                        return false;
                    }
                }
            }
        }
        true
    }
    /// `(sum or extremum, count of samples)`.
    fn parts(&self) -> (f64, f64);
}

/// [`Acc::skip_box`] of the box `lo..=hi` widened by `halo` bricks (a sampler's
/// [`NodeSampler::HALO`]), in loops of its own: the brick tests call it only where the halo is not
/// 0, so that `skip_box` keeps the callers it had before the light term, into which it is
/// inlined (a third caller left its closures as calls: 0.5% more instructions in a plain sum).
fn skip_widened<A: Acc>(
    acc: &A,
    bricks: &Bricks,
    lo: [usize; 3],
    hi: [usize; 3],
    halo: usize,
) -> bool {
    let (lo, hi) = bricks.widened(lo, hi, halo);
    for b2 in lo[2]..=hi[2] {
        for b1 in lo[1]..=hi[1] {
            for b0 in lo[0]..=hi[0] {
                if !acc.skip(bricks, bricks.index_of([b0, b1, b2])) {
                    return false;
                }
            }
        }
    }
    true
}

#[derive(Clone, Copy)]
pub(crate) struct SumAcc(f64);
impl Acc for SumAcc {
    const METHOD: RayMethod = RayMethod::Sum;
    const RULE: TapRule = TapRule::ZeroPadded;
    fn new() -> Self {
        Self(0.0)
    }
    #[inline(always)]
    fn add(&mut self, v: f32) {
        self.0 += f64::from(v);
    }
    #[inline(always)]
    fn skip(&self, bricks: &Bricks, b: usize) -> bool {
        bricks.zero[b]
    }
    fn parts(&self) -> (f64, f64) {
        (self.0, 0.0)
    }
}

#[derive(Clone, Copy)]
pub(crate) struct MaxAcc(f32);
impl Acc for MaxAcc {
    const METHOD: RayMethod = RayMethod::Mip;
    const RULE: TapRule = TapRule::ClampedMissing;
    fn new() -> Self {
        Self(f32::NEG_INFINITY)
    }
    #[inline(always)]
    fn add(&mut self, v: f32) {
        if v > self.0 {
            self.0 = v;
        }
    }
    #[inline(always)]
    fn skip(&self, bricks: &Bricks, b: usize) -> bool {
        bricks.hi[b] <= self.0
    }
    fn parts(&self) -> (f64, f64) {
        (f64::from(self.0), 0.0)
    }
}

#[derive(Clone, Copy)]
pub(crate) struct MinAcc(f32);
impl Acc for MinAcc {
    const METHOD: RayMethod = RayMethod::Minip;
    const RULE: TapRule = TapRule::ClampedMissing;
    fn new() -> Self {
        Self(f32::INFINITY)
    }
    #[inline(always)]
    fn add(&mut self, v: f32) {
        if v < self.0 {
            self.0 = v;
        }
    }
    #[inline(always)]
    fn skip(&self, bricks: &Bricks, b: usize) -> bool {
        bricks.lo[b] >= self.0
    }
    fn parts(&self) -> (f64, f64) {
        (f64::from(self.0), 0.0)
    }
}

/// Mip and minip: a running extremum that is a plain f32 (the vector kernel of `tile.rs`, on
/// x86-64, keeps eight in a register).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) trait Extremum: Acc {
    /// Maximum (else minimum).
    const MAX: bool;
    fn get(self) -> f32;
    fn of(v: f32) -> Self;
}

/// [`Extremum`] for `$acc` (a maximum if `$max`). A tile's brick test takes its lanes' weakest
/// value, the least of their maxima (`Lanes::group`).
macro_rules! extremum {
    ($acc:ident, $max:expr) => {
        impl Extremum for $acc {
            const MAX: bool = $max;
            #[inline(always)]
            fn get(self) -> f32 {
                self.0
            }
            #[inline(always)]
            fn of(v: f32) -> Self {
                Self(v)
            }
        }
    };
}
extremum!(MaxAcc, true);
extremum!(MinAcc, false);

#[derive(Clone, Copy)]
pub(crate) struct MeanAcc {
    sum: f64,
    count: u64,
}
impl Acc for MeanAcc {
    const METHOD: RayMethod = RayMethod::Mean;
    const RULE: TapRule = TapRule::ClampedMissing;
    fn new() -> Self {
        Self { sum: 0.0, count: 0 }
    }
    #[inline(always)]
    fn add(&mut self, v: f32) {
        if !v.is_nan() {
            self.sum += f64::from(v);
            self.count += 1;
        }
    }
    #[inline(always)]
    fn skip(&self, _: &Bricks, _: usize) -> bool {
        false
    }
    #[inline(always)]
    fn skip_box(&self, _: &Bricks, _: [usize; 3], _: [usize; 3]) -> bool {
        false
    }
    fn parts(&self) -> (f64, f64) {
        (self.sum, self.count as f64)
    }
}

/// Everything a ray needs that is the same for the whole view.
pub(crate) struct Ctx<'a> {
    pub vol: VolView<'a>,
    /// Present when skipping is on and the sampler and method can use it.
    pub bricks: Option<&'a Bricks>,
    /// `r3 / d` (index units per mm of `t`) and its inverse, for clipping.
    pub direction: Direction,
    pub lattice: NodeLattice,
    pub extent: Extent,
    pub miss: f32,
    /// `n - 1` per axis: the far corner of the centre box.
    pub centre_hi: [f64; 3],
    /// The support of the zero-padded interpolant (`[-1, n]` trilinear, `[-2, n + 1]` cubic).
    pub support: ([f64; 3], [f64; 3]),
    /// Voxel planes beyond the array on each side that carry nodes of a `Slices` lattice: 0 for
    /// the value, which is 0 on them; 1 for the light term, whose derivative on the planes `-1`
    /// and `n` of the dominant axis is half the jump to the first and last slice.
    pub slice_reach: i64,
}

/// A ray's part in its box and extent ([`Ctx::chord`]).
#[derive(Clone, Copy)]
pub(crate) struct Chord {
    pub p: Prog,
    pub ta: f64,
    pub tb: f64,
    /// A `sum` over the whole support, where every node weighs the same.
    pub uniform: bool,
}

impl Ctx<'_> {
    #[inline(always)]
    pub fn prog(&self, p: [f64; 3]) -> Prog {
        match self.lattice {
            NodeLattice::Slices { axes } => {
                let ax = axes[0];
                let inv = self.direction.inv[ax];
                let mut c = self.direction.dir.map(|x| x * inv);
                c[ax] = 1.0;
                let mut a = each3(|i| snap(p[i] - p[ax] * c[i]));
                a[ax] = 0.0;
                Prog {
                    a,
                    c,
                    t0: -p[ax] * inv,
                    dt: inv,
                    kmin: -self.slice_reach,
                    kmax: self.vol.n[ax] as i64 - 1 + self.slice_reach,
                }
            }
            NodeLattice::Step { h } => Prog {
                a: p,
                c: self.direction.dir.map(|x| x * h),
                t0: 0.0,
                dt: h,
                kmin: i64::MIN / 4,
                kmax: i64::MAX / 4,
            },
        }
    }

    #[inline]
    fn inside_centre(&self, g: [f64; 3]) -> bool {
        let inside = |a: usize| g[a] >= -INSIDE_VOX && g[a] <= self.centre_hi[a] + INSIDE_VOX;
        inside(0) && inside(1) && inside(2)
    }

    /// The centre box widened by [`INSIDE_VOX`].
    pub(crate) fn centre_box(&self) -> ([f64; 3], [f64; 3]) {
        ([-INSIDE_VOX; 3], self.centre_hi.map(|x| x + INSIDE_VOX))
    }

    /// The point at depth `t` of the ray through `p`, as the chord ends are sampled.
    #[inline]
    pub fn point_at(&self, p: [f64; 3], t: f64) -> [f64; 3] {
        each3(|a| snap(p[a] + t * self.direction.dir[a]))
    }

    /// The brick `b` of node `k`, and the first index past the run of nodes from `k` (at most
    /// `kend + 1`) that share it, computed from the brick's faces and then verified against the
    /// bricks of the nodes themselves, so that rounding can shorten a run but never let it leave `b`.
    #[inline]
    fn brick_run(&self, bricks: &Bricks, p: &Prog, k: i64, kend: i64) -> (usize, i64) {
        let cell = self.cells(p.pos(k));
        let b = bricks.index(cell);
        let mut next = kend + 1;
        for (a, &cell_a) in cell.iter().enumerate() {
            let c = p.c[a];
            let bc = cell_a >> BRICK_SHIFT;
            if c > 0.0 && bc + 1 < bricks.nb[a] {
                let face = ((bc + 1) << BRICK_SHIFT) as f64;
                next = next.min(ceil_i64((face - p.a[a]) / c));
            } else if c < 0.0 && bc > 0 {
                let face = (bc << BRICK_SHIFT) as f64;
                next = next.min(floor_i64((face - p.a[a]) / c) + 1);
            }
        }
        let mut next = next.max(k + 1);
        while next > k + 1 && bricks.index(self.cells(p.pos(next - 1))) != b {
            next -= 1;
        }
        (b, next)
    }

    #[inline]
    fn cells(&self, g: [f64; 3]) -> [usize; 3] {
        [0, 1, 2].map(|a| self.vol.cell(a, g[a]).0)
    }

    /// Node `k` by the fast lookup, falling back to the careful one where a tap is NaN.
    #[inline(always)]
    fn eval<S: NodeSampler, A: Acc>(&self, s: &S, p: &Prog, k: i64) -> f32 {
        let v = s.node(&self.vol, p, k);
        if v.is_nan() {
            s.careful(&self.vol, p.pos(k), A::RULE)
        } else {
            v
        }
    }

    /// Nodes `k0..=k1` (all in the centre box) into `acc`, skipping bricks where allowed.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn run<S: NodeSampler, A: Acc>(
        &self,
        s: &S,
        p: &Prog,
        k0: i64,
        k1: i64,
        acc: &mut A,
        st: &mut RayStats,
        hint: &mut SkipHint,
    ) {
        if k0 > k1 {
            return;
        }
        match self.bricks {
            Some(bricks) if S::BRICKS && s.slice_axis().is_some() => {
                self.run_slabs(s, p, bricks, k0, k1, acc, st, hint);
            }
            Some(bricks) if S::BRICKS => {
                let mut k = k0;
                while k <= k1 {
                    let (b, next) = self.brick_run(bricks, p, k, k1);
                    let skip = if S::HALO == 0 {
                        acc.skip(bricks, b)
                    } else {
                        let c = bricks.coords(b);
                        skip_widened(acc, bricks, c, c, S::HALO)
                    };
                    if skip {
                        st.samples_skipped += (next - k) as u64;
                    } else {
                        for j in k..next {
                            acc.add(self.eval::<S, A>(s, p, j));
                        }
                        st.samples += (next - k) as u64;
                    }
                    k = next;
                }
            }
            _ => {
                s.sweep(&self.vol, p, k0, k1, acc);
                st.samples += (k1 - k0 + 1) as u64;
            }
        }
    }

    /// Nodes `k0..=k1` on slices, [`BRICK`] slices at a time: node `k`'s brick along the slice axis
    /// is `k / BRICK` (or the last brick's for the last slice), and positions are monotone in `k`,
    /// so the bricks of a group of nodes are the box spanned by the bricks of its first and last
    /// node. A group is skipped when no brick of that box can change `acc`: one test per group
    /// instead of a face-crossing computation per brick.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn run_slabs<S: NodeSampler, A: Acc>(
        &self,
        s: &S,
        p: &Prog,
        bricks: &Bricks,
        k0: i64,
        k1: i64,
        acc: &mut A,
        st: &mut RayStats,
        hint: &mut SkipHint,
    ) {
        const GROUP: i64 = BRICK as i64;
        // Nodes are slices 0..n (and -1 and n for the light term), and `k | (GROUP - 1)` ends k's
        // aligned group (for k = -1 in two's complement, the group of -1 alone).
        let groups = || {
            std::iter::successors(Some(k0), move |&k| Some((k | (GROUP - 1)) + 1))
                .take_while(move |&k| k <= k1)
        };
        // Tests back off where they keep failing (a noisy background, where every brick holds a
        // value above the ray's running maximum): after the second failed test in a row the next
        // 1, then 2, 4, up to [`MAX_BACKOFF`] groups are swept untested, together with it in one
        // sweep; a success resets the wait, and the next ray of the row starts where this one
        // ended ([`SkipHint`]). Which groups are tested changes only the work, never the image:
        // a skipped group is one no sample of which could change `acc`.
        let mut tests = SkipHint { wait: 0, ..*hint };
        let mut pending: Option<i64> = None;
        let ray = s.ray(&self.vol, p, k0, k1);
        let flush = |from: &mut Option<i64>, to: i64, acc: &mut A, st: &mut RayStats| {
            if let Some(start) = from.take() {
                s.sweep_ray(&self.vol, p, &ray, start, to, acc);
                st.samples += (to - start + 1) as u64;
            }
        };
        for k in groups() {
            let end = (k | (GROUP - 1)).min(k1);
            if !tests.test_due() {
                pending.get_or_insert(k);
                continue;
            }
            flush(&mut pending, k - 1, acc, st);
            let first = s.ray_cells(&self.vol, p, &ray, k);
            let last = s.ray_cells(&self.vol, p, &ray, end);
            let lo = [0, 1, 2].map(|a| first[a].min(last[a]) >> BRICK_SHIFT);
            let hi = [0, 1, 2].map(|a| first[a].max(last[a]) >> BRICK_SHIFT);
            let skip = if S::HALO == 0 {
                acc.skip_box(bricks, lo, hi)
            } else {
                skip_widened(acc, bricks, lo, hi, S::HALO)
            };
            tests.record(skip);
            if skip {
                st.samples_skipped += (end - k + 1) as u64;
            } else {
                pending = Some(k);
            }
        }
        flush(&mut pending, k1, acc, st);
        hint.backoff = tests.backoff;
    }

    /// Nodes `k0..=k1` of a `sum`: the careful lookup beyond the centre box, the fast one (with
    /// skipping) inside it, in increasing `k` either way.
    #[allow(clippy::too_many_arguments)]
    fn run_sum<S: NodeSampler>(
        &self,
        s: &S,
        p: &Prog,
        ray: [f64; 3],
        k0: i64,
        k1: i64,
        st: &mut RayStats,
        hint: &mut SkipHint,
    ) -> f64 {
        let mut acc = SumAcc::new();
        let acc = &mut acc;
        if !S::NEEDS_MARGINS {
            self.run::<S, SumAcc>(s, p, k0, k1, acc, st, hint);
            return acc.0;
        }
        let (f0, f1) = self.sum_interior(p, ray, k0, k1);
        let careful = |from: i64, to: i64, acc: &mut SumAcc, st: &mut RayStats| {
            for k in from..=to {
                acc.add(s.margin(&self.vol, p, k));
            }
            st.samples += (to - from + 1).max(0) as u64;
        };
        if f0 > f1 {
            careful(k0, k1, acc, st);
        } else {
            careful(k0, f0 - 1, acc, st);
            self.run::<S, SumAcc>(s, p, f0, f1, acc, st, hint);
            careful(f1 + 1, k1, acc, st);
        }
        acc.0
    }

    /// The run `f0..=f1` of nodes `k0..=k1` of a `sum` that lie in the centre box (empty if
    /// `f0 > f1`), where the fast lookup applies; the nodes before and after it take the careful
    /// one ([`NodeSampler::margin`]).
    #[inline]
    pub(crate) fn sum_interior(&self, p: &Prog, ray: [f64; 3], k0: i64, k1: i64) -> (i64, i64) {
        let (clo, chi) = self.centre_box();
        match clip(ray, &self.direction, clo, chi) {
            Some((tc0, tc1)) => {
                let (e0, e1) = p.range(tc0, tc1);
                shrink(e0.max(k0), e1.min(k1), |k| self.inside_centre(p.pos(k)))
            }
            None => (k1 + 1, k1),
        }
    }

    /// A chord end or other free point, by the method's rules.
    pub(crate) fn point<S: NodeSampler, A: Acc>(&self, s: &S, g: [f64; 3]) -> f32 {
        if S::NEEDS_MARGINS && (A::METHOD != RayMethod::Sum || self.inside_centre(g)) {
            let v = self.vol.trilinear(g);
            if !v.is_nan() {
                return v;
            }
        }
        s.careful(&self.vol, g, A::RULE)
    }

    /// The chord of the ray through continuous index `ray`: the depths `[ta, tb]` it spends in the
    /// box its method reads (the support for `sum`, else the centre box) and in the extent, and its
    /// node progression; `None` if it misses either (counted in `st`, which also counts the ray).
    #[inline(always)]
    pub(crate) fn chord<A: Acc>(&self, ray: [f64; 3], st: &mut RayStats) -> Option<Chord> {
        st.rays += 1;
        let is_sum = A::METHOD == RayMethod::Sum;
        let (lo, hi) = if is_sum {
            self.support
        } else {
            self.centre_box()
        };
        let Some((c0, c1)) = clip(ray, &self.direction, lo, hi) else {
            st.rays_missed += 1;
            return None;
        };
        // The uniform rule needs nodes no farther apart than the voxel planes, where the
        // interpolant is piecewise linear between them; a step-sampled sum takes the trapezoid
        // rule on its chord instead, which stays the integral over the path inside the volume
        // whatever the step (a step of 100 mm through a 30 mm chord weighed one sample by 100).
        let slices = matches!(self.lattice, NodeLattice::Slices { .. });
        let (ta, tb, uniform) = match self.extent {
            Extent::Full => (c0, c1, is_sum && slices),
            Extent::Slab { lo, hi } => {
                let (ta, tb) = (greater(c0, lo), lesser(c1, hi));
                if ta > tb {
                    st.rays_missed += 1;
                    return None;
                }
                (ta, tb, is_sum && slices && lo <= c0 && hi >= c1)
            }
        };
        Some(Chord {
            p: self.prog(ray),
            ta,
            tb,
            uniform,
        })
    }

    /// The nodes `k0..=k1` of an interval method on `chord`: for `sum` those with depths in
    /// `[ta, tb]`, for mip, minip and mean those in the centre box and the slab, classified by their
    /// own positions so that nodes on the box's faces count exactly. Empty if `k0 > k1`.
    #[inline(always)]
    pub(crate) fn interval_nodes<A: Acc>(&self, chord: &Chord) -> (i64, i64) {
        let Chord { p, ta, tb, .. } = *chord;
        let (klo, khi) = p.range(ta, tb);
        if A::METHOD == RayMethod::Sum {
            shrink(klo, khi, |k| {
                let t = p.t(k);
                t >= ta && t <= tb
            })
        } else {
            shrink(klo, khi, |k| {
                let t = p.t(k);
                self.inside_centre(p.pos(k))
                    && match self.extent {
                        Extent::Full => true,
                        Extent::Slab { lo, hi } => t >= lo && t <= hi,
                    }
            })
        }
    }

    /// The values at the chord's two ends (the same one twice for a chord of length 0), counted in
    /// `st`.
    #[inline(always)]
    pub(crate) fn ends<S: NodeSampler, A: Acc>(
        &self,
        s: &S,
        ray: [f64; 3],
        chord: &Chord,
        st: &mut RayStats,
    ) -> (f32, f32) {
        let (ta, tb) = (chord.ta, chord.tb);
        let fa = self.point::<S, A>(s, self.point_at(ray, ta));
        let fb = if tb > ta {
            self.point::<S, A>(s, self.point_at(ray, tb))
        } else {
            fa
        };
        st.samples += if tb > ta { 2 } else { 1 };
        (fa, fb)
    }

    /// One ray through continuous index `ray` at `t = 0`.
    pub fn cast<S: NodeSampler, A: Acc>(
        &self,
        s: &S,
        ray: [f64; 3],
        st: &mut RayStats,
        hint: &mut SkipHint,
    ) -> f32 {
        let is_sum = A::METHOD == RayMethod::Sum;
        let Some(chord) = self.chord::<A>(ray, st) else {
            return self.miss;
        };
        let Chord { p, ta, tb, uniform } = chord;
        let step = p.dt.abs();

        if uniform {
            // Whole-line sum: f vanishes at the support's faces, so every node weighs `|dt|`.
            let (klo, khi) = p.range(ta, tb);
            return (self.run_sum(s, &p, ray, klo, khi, st, hint) * step) as f32;
        }

        if is_sum && self.extent == Extent::Full {
            // Only step sampling gets here (see `chord`).
            return self.step_sum::<S>(s, ray, &chord, st, hint);
        }

        // Interval methods: the nodes in [ta, tb], plus the two ends.
        let (k0, k1) = self.interval_nodes::<A>(&chord);
        let (fa, fb) = self.ends::<S, A>(s, ray, &chord, st);

        let mut acc = A::new();
        if matches!(A::METHOD, RayMethod::Mip | RayMethod::Minip) {
            acc.add(fa);
            acc.add(fb);
            self.run::<S, A>(s, &p, k0, k1, &mut acc, st, hint);
            let v = acc.parts().0 as f32;
            return if v.is_finite() { v } else { self.miss };
        }
        // sum over a cut slab, or mean: trapezoid weights on ta, the nodes, tb. Nodes weigh |dt|
        // except the two next to the ends, which take half the gap to their end plus half a step.
        let mut num = 0.0f64;
        let mut den = 0.0f64;
        let mut add = |w: f64, v: f32| {
            if !v.is_nan() {
                num += w * f64::from(v);
                den += w;
            }
        };
        if tb <= ta {
            // A chord of length 0 (a ray grazing an edge or a corner, or a slab of thickness 0): the
            // mean is the value there, the sum 0.
            add(1.0, if is_sum { 0.0 } else { fa });
        } else if k0 > k1 {
            add(0.5 * (tb - ta), fa);
            add(0.5 * (tb - ta), fb);
        } else if k0 == k1 {
            // One node (a chord shorter than two steps): its weight directly, without the
            // cancellation of `|dt| - |dt|/2 - |dt|/2` below.
            let wa = 0.5 * (p.t(k0) - ta).max(0.0);
            let wb = 0.5 * (tb - p.t(k0)).max(0.0);
            add(wa, fa);
            add(wb, fb);
            add(wa + wb, self.node_value::<S, A>(s, &p, k0));
            st.samples += 1;
        } else {
            let (ka, kb) = if p.dt > 0.0 { (k0, k1) } else { (k1, k0) };
            let wa = 0.5 * (p.t(ka) - ta).max(0.0);
            let wb = 0.5 * (tb - p.t(kb)).max(0.0);
            add(wa, fa);
            add(wb, fb);
            add(wa - 0.5 * step, self.node_value::<S, A>(s, &p, ka));
            add(wb - 0.5 * step, self.node_value::<S, A>(s, &p, kb));
            st.samples += 2;
            if is_sum {
                num += step * self.run_sum(s, &p, ray, k0, k1, st, hint);
            } else {
                self.run::<S, A>(s, &p, k0, k1, &mut acc, st, hint);
                let (sum, count) = acc.parts();
                num += step * sum;
                den += step * count;
            }
        }
        if is_sum {
            num as f32
        } else if den > 0.0 {
            (num / den) as f32
        } else {
            self.miss
        }
    }

    /// The whole-ray `sum` of step sampling: each node stands for the part of the chord
    /// `[ta, tb]` nearest to it (half a step either side, the first and last taking the chord's
    /// remainders up to its ends), so the weights add up to the chord's length whatever the step.
    /// A chord holding no node takes its midpoint's value over its whole length. Inside the
    /// volume this is the uniform rule `h sum f`; only the end nodes' weights differ, where the
    /// zero-padded interpolant is nearly 0.
    fn step_sum<S: NodeSampler>(
        &self,
        s: &S,
        ray: [f64; 3],
        chord: &Chord,
        st: &mut RayStats,
        hint: &mut SkipHint,
    ) -> f32 {
        let Chord { p, ta, tb, .. } = *chord;
        let step = p.dt.abs();
        let (k0, k1) = self.interval_nodes::<SumAcc>(chord);
        if k0 > k1 {
            let mid = self.point::<S, SumAcc>(s, self.point_at(ray, 0.5 * (ta + tb)));
            st.samples += 1;
            return (f64::from(mid) * (tb - ta)) as f32;
        }
        if k0 == k1 {
            st.samples += 1;
            return (f64::from(self.node_value::<S, SumAcc>(s, &p, k0)) * (tb - ta)) as f32;
        }
        // ka is the node nearest ta, kb the one nearest tb.
        let (ka, kb) = if p.dt > 0.0 { (k0, k1) } else { (k1, k0) };
        let wa = (p.t(ka) + 0.5 * step - ta).max(0.0);
        let wb = (tb - (p.t(kb) - 0.5 * step)).max(0.0);
        let fa = f64::from(self.node_value::<S, SumAcc>(s, &p, ka));
        let fb = f64::from(self.node_value::<S, SumAcc>(s, &p, kb));
        st.samples += 2;
        let total =
            step * self.run_sum(s, &p, ray, k0, k1, st, hint) + (wa - step) * fa + (wb - step) * fb;
        total as f32
    }

    /// Node `k` as the node loops see it: careful beyond the centre box for `sum`.
    fn node_value<S: NodeSampler, A: Acc>(&self, s: &S, p: &Prog, k: i64) -> f32 {
        if A::METHOD == RayMethod::Sum && S::NEEDS_MARGINS && !self.inside_centre(p.pos(k)) {
            s.careful(&self.vol, p.pos(k), TapRule::ZeroPadded)
        } else {
            self.eval::<S, A>(s, p, k)
        }
    }
}
