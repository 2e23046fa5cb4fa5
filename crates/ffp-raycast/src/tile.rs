//! MIP and MinIP (of slabs and of whole rays) a tile of rays at a time: the rays of [`Ctx::cast`], set up eight lanes at
//! once, their chord ends looked up eight at once, and their nodes taken a slice at a time across
//! the tile, eight lanes per AVX2 register. x86-64 only: a scalar tile loop measured slower than
//! the ray-by-ray one, so other CPUs (and CPUs without AVX2) go ray by ray.

use ffp_core::simd::Avx2;

use crate::RayStats;
use crate::bricks::{BRICK, BRICK_SHIFT};
use crate::clip::{Direction, TOUCH_MM, greater, lesser};
use crate::march::{
    Acc, Ctx, Extent, Extremum, FIXED_BITS, INSIDE_VOX, MaxAcc, NodeSampler, Prog, SkipHint,
    SliceNodes, SumAcc, SweepRay, each3, fixed, snap,
};

/// Rays per tile of [`Ctx::cast_tile`]: a row's neighbours, which read neighbouring voxels of
/// each slice.
pub(crate) const TILE: usize = 8;

/// `march::shrink` of every lane's node range `k0[j]..=k1[j]` (integers held in f64) to the
/// nodes `keep(j, k)` holds on, each lane by the same steps as the ray-by-ray shrink, written
/// without branches on lanes so that the compiler takes four lanes a register.
#[inline(always)]
fn shrink_lanes(k0: &mut [f64; TILE], k1: &mut [f64; TILE], keep: impl Fn(usize, f64) -> bool) {
    loop {
        let mut moved = false;
        for j in 0..TILE {
            let step = (k0[j] <= k1[j]) & !keep(j, k0[j]);
            k0[j] += if step { 1.0 } else { 0.0 };
            moved |= step;
        }
        if !moved {
            break;
        }
    }
    loop {
        let mut moved = false;
        for j in 0..TILE {
            let step = (k1[j] >= k0[j]) & !keep(j, k1[j]);
            k1[j] -= if step { 1.0 } else { 0.0 };
            moved |= step;
        }
        if !moved {
            break;
        }
    }
}

/// The vector engine: proof that this CPU has AVX2 and the caller allowed it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Engine(Avx2);

impl Engine {
    /// `f()` compiled for AVX2 where inlined into it (as the tile setups are).
    #[inline]
    pub fn run<R>(self, f: impl FnOnce() -> R) -> R {
        avx2::enabled(self.0, f)
    }

    /// The vector engine, if `simd` allows it ([`Avx2::detect`]) and voxel indices fit in 32
    /// bits (a volume of `len` voxels).
    pub fn vector(len: usize, simd: Option<Avx2>) -> Option<Self> {
        let proof = simd?;
        i32::try_from(len).is_ok().then_some(Self(proof))
    }
}

/// A tile's rays, as [`Ctx::cast`] takes them one at a time: lane `j`'s continuous index at
/// `t = 0` in column `j` of `x`. Lanes from `lanes` on (past the end of a row) are computed along
/// and ignored.
pub(crate) struct TileRays {
    pub x: [[f64; TILE]; 3],
    pub lanes: usize,
}

/// The nodes of a tile's rays that the vector kernel takes: for lane `j`, its sweep's fixed-point
/// start on the two in-plane axes and its node range (empty if `k0 > k1`).
pub(crate) struct TileNodes {
    q0: [[i64; 2]; TILE],
    range: [(i64, i64); TILE],
    lanes: usize,
}

impl TileNodes {
    fn new(lanes: usize) -> Self {
        Self {
            q0: [[0; 2]; TILE],
            range: [(i64::MAX, i64::MIN); TILE],
            lanes,
        }
    }
}

/// How a tile's lanes accumulate: the extrema of MIP and MinIP, or the whole-ray sum.
pub(crate) trait TileAcc: Acc {
    /// The value a brick test of the group `k..=end` uses (one that skips a brick only where
    /// every lane with nodes there would), and how many nodes of the lanes lie there.
    fn group(lanes: &avx2::Lanes, k: i64, end: i64) -> (Self, i64);
    /// The lanes' nodes on the slices `from..=last`; `masked(j, node)` is lane
    /// `j`'s node by the careful rules, for a node with a NaN tap. `inside`: every lane is
    /// active on every one of those slices and its cells lie in the array, so the kernel may
    /// leave out the activity mask and the clamps (the identity there).
    fn run(
        lanes: &mut avx2::Lanes,
        d: &[f32],
        r: &SweepRay,
        from: i64,
        last: i64,
        masked: &dyn Fn(usize, i64) -> f32,
        inside: bool,
    );
}

impl<A: Extremum> TileAcc for A {
    #[inline]
    fn group(lanes: &avx2::Lanes, k: i64, end: i64) -> (Self, i64) {
        let (weakest, due) = lanes.group::<A>(k, end);
        (A::of(weakest), due)
    }
    #[inline]
    fn run(
        lanes: &mut avx2::Lanes,
        d: &[f32],
        r: &SweepRay,
        from: i64,
        last: i64,
        masked: &dyn Fn(usize, i64) -> f32,
        inside: bool,
    ) {
        lanes.run::<A>(d, r, from, last, masked, inside);
    }
}

impl TileAcc for SumAcc {
    #[inline]
    fn group(lanes: &avx2::Lanes, k: i64, end: i64) -> (Self, i64) {
        // A sum skips only bricks of zeros, whatever its value.
        (SumAcc::new(), lanes.group::<MaxAcc>(k, end).1)
    }
    #[inline]
    fn run(
        lanes: &mut avx2::Lanes,
        d: &[f32],
        r: &SweepRay,
        from: i64,
        last: i64,
        masked: &dyn Fn(usize, i64) -> f32,
        inside: bool,
    ) {
        lanes.run_sum(d, r, from, last, masked, inside);
    }
}

/// What [`Ctx::tile_setup`] finds for each lane of a tile ([`Ctx::setup_tile`]).
pub(crate) struct Setup {
    /// The lanes that hold rays (those of [`TileRays::lanes`]).
    lanes: usize,
    /// The ray meets the centre box within the slab ([`Ctx::chord`] is `Some`).
    hit: [bool; TILE],
    /// Its chord has two ends (`tb > ta`).
    two: [bool; TILE],
    /// Its first and last node ([`Ctx::interval_nodes`]), integers held in f64 (exact for any
    /// array), none if the first is past the last.
    k: [[f64; TILE]; 2],
    /// Its sweep's fixed-point starts on the two in-plane axes ([`SweepRay::new`]).
    q0: [[i64; TILE]; 2],
    /// Its chord ends ([`Ctx::point_at`] at `ta` and `tb`; the far one is the near one if the
    /// chord has one end), the points [`Ctx::ends`] samples.
    near: [[f64; TILE]; 3],
    far: [[f64; TILE]; 3],
}

impl Setup {
    /// The lanes that hold rays.
    pub fn lanes(&self) -> usize {
        self.lanes
    }
}

/// What [`Ctx::sum_setup`] finds for each lane of a whole-ray `sum` tile.
pub(crate) struct SumSetup {
    /// The ray meets the support ([`Ctx::chord`] is `Some`).
    hit: [bool; TILE],
    /// Its node progression's start on each axis and the depth of slice 0 ([`Ctx::prog`]).
    a: [[f64; TILE]; 3],
    t0: [f64; TILE],
    /// Its nodes `k0..=k1` (`Prog::range` of its chord) and their run `f0..=f1` in the centre
    /// box ([`Ctx::sum_interior`], empty if `f0 > f1`), integers held in f64.
    k: [[f64; TILE]; 2],
    f: [[f64; TILE]; 2],
}

impl Ctx<'_> {
    /// A MIP or MinIP of up to [`TILE`] neighbouring rays on slices (`out` holds their
    /// pixels): each ray's chord, node range and end values exactly as [`Ctx::cast`] finds them
    /// ([`Ctx::tile_setup`]), then the tile's nodes a group of [`BRICK`] slices at a time, slice
    /// by slice across the lanes. The values are those of `cast`
    /// bit for bit: each ray still takes its samples in the same order (its ends, then its nodes
    /// in increasing `k`) by the same arithmetic (the clamped cell lookup, which is the identity
    /// where `cast` leaves the clamps out), so even the sign of a zero maximum agrees.
    ///
    /// What this saves is most of the per-ray work of a ray-major sweep, which dominates a
    /// slab's rays of a dozen or two nodes: the setup of eight rays in four-lane registers, one
    /// brick test for each group of [`BRICK`] slices of the whole tile instead of one per ray,
    /// no split of every short run of nodes into clamped and unclamped stretches, and eight
    /// rays' nodes and chord ends per instruction.
    pub fn cast_tile<A: Extremum>(
        &self,
        s: &SliceNodes,
        set: &Setup,
        out: &mut [f32],
        st: &mut RayStats,
        hint: &mut SkipHint,
        engine: Engine,
    ) {
        let lanes = set.lanes;
        debug_assert!(lanes <= TILE && out.len() == lanes);
        let mut tile = TileNodes::new(lanes);
        let mut acc = [A::new(); TILE];
        let mut hits = 0;
        st.rays += lanes as u64;
        for j in 0..lanes {
            if !set.hit[j] {
                st.rays_missed += 1;
                continue;
            }
            hits += 1;
            let (k0, k1) = (set.k[0][j] as i64, set.k[1][j] as i64);
            if k0 <= k1 {
                tile.range[j] = (k0, k1);
            }
            tile.q0[j] = [set.q0[0][j], set.q0[1][j]];
            st.samples += if set.two[j] { 2 } else { 1 };
        }
        if hits == 0 {
            out.fill(self.miss);
            return;
        }
        let point = |g: &[[f64; TILE]; 3], j: usize| [g[0][j], g[1][j], g[2][j]];
        // The ends by eight lookups at once where the first axis has two voxels (the lookup
        // reads its taps as pairs), else one by one, as `Ctx::ends` takes them.
        let (fa, fb) = if self.vol.tap_stride[0] == 1 {
            let careful = |v: [f32; TILE], g: &[[f64; TILE]; 3]| {
                std::array::from_fn::<f32, TILE, _>(|j| {
                    if set.hit[j] && v[j].is_nan() {
                        s.careful(&self.vol, point(g, j), A::RULE)
                    } else {
                        v[j]
                    }
                })
            };
            (
                careful(avx2::trilinear8(engine.0, &self.vol, &set.near), &set.near),
                careful(avx2::trilinear8(engine.0, &self.vol, &set.far), &set.far),
            )
        } else {
            let (mut fa, mut fb) = ([0.0; TILE], [0.0; TILE]);
            for j in (0..lanes).filter(|&j| set.hit[j]) {
                fa[j] = self.point::<SliceNodes, A>(s, point(&set.near, j));
                fb[j] = if set.two[j] {
                    self.point::<SliceNodes, A>(s, point(&set.far, j))
                } else {
                    fa[j]
                };
            }
            (fa, fb)
        };
        for j in (0..lanes).filter(|&j| set.hit[j]) {
            acc[j].add(fa[j]);
            acc[j].add(fb[j]);
        }
        // The constants every ray of the view shares (all but the starts, which are the lanes').
        let r = SweepRay::new(s.axes, &self.vol, &self.prog([0.0; 3]));
        if let Some(mut vector) = self.tile_lanes(&r, &tile, engine) {
            vector.set_extrema(&acc);
            self.tile_nodes::<A>(s.axes, &r, &tile, &mut vector, st, hint);
            vector.store(&mut acc, lanes);
        }
        for (j, px) in out.iter_mut().enumerate() {
            let v = acc[j].parts().0 as f32;
            *px = if set.hit[j] && v.is_finite() {
                v
            } else {
                self.miss
            };
        }
    }

    /// A whole-ray `sum` of up to [`TILE`] neighbouring rays on slices (`rays.lanes` of them;
    /// `out` holds their pixels), bit for bit the value of [`Ctx::cast`]: each ray's chord,
    /// node range and run in the centre box as `cast` finds them ([`Ctx::sum_interior`]), its
    /// nodes before that run by the careful lookup, the run a group of [`BRICK`] slices at a time
    /// across the lanes (groups whose bricks are all zero skipped), then its nodes after the run:
    /// each sum taken in increasing `k` in f64 by the same additions, then times the step.
    pub fn cast_sum_tile(
        &self,
        s: &SliceNodes,
        rays: &TileRays,
        out: &mut [f32],
        st: &mut RayStats,
        hint: &mut SkipHint,
        engine: Engine,
    ) {
        let lanes = rays.lanes;
        debug_assert!(lanes <= TILE && out.len() == lanes);
        let [_, b, c] = s.axes;
        let mut tile = TileNodes::new(lanes);
        let mut sums = [0.0f64; TILE];
        // Each hit lane's progression, its step and the nodes after its run.
        let mut rest: [Option<(Prog, i64, i64)>; TILE] = [None; TILE];
        let margins = |p: &Prog, from: i64, to: i64, sum: &mut f64, st: &mut RayStats| {
            for k in from..=to {
                *sum += f64::from(s.margin(&self.vol, p, k));
            }
            st.samples += (to - from + 1).max(0) as u64;
        };
        let set = avx2::sum_setup(engine.0, self, s.axes, rays);
        let template = self.prog([0.0; 3]);
        st.rays += lanes as u64;
        for j in 0..lanes {
            if !set.hit[j] {
                st.rays_missed += 1;
                continue;
            }
            debug_assert!(self.extent == Extent::Full, "a whole-ray sum");
            let p = Prog {
                a: [set.a[0][j], set.a[1][j], set.a[2][j]],
                t0: set.t0[j],
                ..template
            };
            let (k0, k1) = (set.k[0][j] as i64, set.k[1][j] as i64);
            let (f0, f1) = (set.f[0][j] as i64, set.f[1][j] as i64);
            if f0 > f1 {
                margins(&p, k0, k1, &mut sums[j], st);
                rest[j] = Some((p, 1, 0));
            } else {
                margins(&p, k0, f0 - 1, &mut sums[j], st);
                tile.range[j] = (f0, f1);
                tile.q0[j] = [fixed(p.a[b]), fixed(p.a[c])];
                rest[j] = Some((p, f1 + 1, k1));
            }
        }
        let r = SweepRay::new(s.axes, &self.vol, &template);
        if let Some(mut vector) = self.tile_lanes(&r, &tile, engine) {
            vector.set_sums(&sums);
            self.tile_nodes::<SumAcc>(s.axes, &r, &tile, &mut vector, st, hint);
            vector.store_sums(&mut sums);
        }
        for (j, px) in out.iter_mut().enumerate() {
            *px = match rest[j] {
                Some((p, from, to)) => {
                    margins(&p, from, to, &mut sums[j], st);
                    (sums[j] * p.dt.abs()) as f32
                }
                None => self.miss,
            };
        }
    }

    /// The setup of a tile's rays for [`Ctx::cast_tile`] ([`Ctx::tile_setup`], compiled for
    /// AVX2).
    pub fn setup_tile(&self, s: &SliceNodes, rays: &TileRays, engine: Engine) -> Setup {
        // The whole line is the slab of all depths: the same tests, which every depth passes.
        let slab = match self.extent {
            Extent::Slab { lo, hi } => [lo, hi],
            Extent::Full => [f64::NEG_INFINITY, f64::INFINITY],
        };
        avx2::setup(engine.0, self, s.axes, slab, rays)
    }

    /// Asks the memory system for the cache lines a tile's chord-end lookups will read: the first
    /// reads of each ray, which would otherwise wait for memory. A hint: it changes no value.
    pub fn prefetch_tile(&self, set: &Setup, engine: Engine) {
        for g in [&set.near, &set.far] {
            avx2::prefetch8(engine.0, &self.vol, g, &set.hit, set.lanes);
        }
    }

    /// `clip` of the tile's rays on the box `lo..=hi`, lane by lane by the same operations:
    /// whether each meets it and its depths there (a ray that only touches it, within
    /// [`TOUCH_MM`], at the midpoint).
    #[inline(always)]
    #[allow(clippy::float_cmp)]
    fn clip_tile(
        &self,
        rays: &TileRays,
        lo: [f64; 3],
        hi: [f64; 3],
    ) -> ([bool; TILE], [f64; TILE], [f64; TILE]) {
        let x = &rays.x;
        let Direction { dir, inv } = self.direction;
        let (mut t0, mut t1) = ([f64::NEG_INFINITY; TILE], [f64::INFINITY; TILE]);
        let mut hit = [true; TILE];
        for a in 0..3 {
            if dir[a] == 0.0 {
                for j in 0..TILE {
                    hit[j] &= (x[a][j] >= lo[a]) & (x[a][j] <= hi[a]);
                }
            } else {
                for j in 0..TILE {
                    let ta = (lo[a] - x[a][j]) * inv[a];
                    let tb = (hi[a] - x[a][j]) * inv[a];
                    t0[j] = greater(t0[j], lesser(ta, tb));
                    t1[j] = lesser(t1[j], greater(ta, tb));
                }
            }
        }
        for j in 0..TILE {
            let crossed = t0[j] <= t1[j];
            let touch = !crossed & (t0[j] - t1[j] <= TOUCH_MM);
            let m = 0.5 * (t0[j] + t1[j]);
            if touch {
                (t0[j], t1[j]) = (m, m);
            }
            hit[j] &= crossed | touch;
        }
        (hit, t0, t1)
    }

    /// [`Ctx::chord`], [`Ctx::prog`], `Prog::range` and [`Ctx::sum_interior`] for a tile of
    /// whole-ray `sum` rays on slices, lane by lane by the same operations in the same order
    /// (node indices as integers in f64), so each lane's results are the ray-by-ray ones bit for
    /// bit. Written without branches on lanes, as [`Ctx::tile_setup`], so that the compiler
    /// takes four lanes a register; [`avx2::sum_setup`] compiles it for AVX2.
    #[inline(always)]
    #[allow(clippy::float_cmp, clippy::neg_cmp_op_on_partial_ord)]
    fn sum_setup(&self, [ax, b, c]: [usize; 3], rays: &TileRays) -> SumSetup {
        let x = &rays.x;
        let (slo, shi) = self.support;
        let (hit, ta, tb) = self.clip_tile(rays, slo, shi);
        let template = self.prog([0.0; 3]);
        let (cv, dt) = (template.c, template.dt);
        let (kmin, kmax) = (template.kmin as f64, template.kmax as f64);
        let mut a = [[0.0; TILE]; 3];
        let mut t0 = [0.0; TILE];
        for j in 0..TILE {
            a[b][j] = snap(x[b][j] - x[ax][j] * cv[b]);
            a[c][j] = snap(x[c][j] - x[ax][j] * cv[c]);
            t0[j] = -x[ax][j] * dt;
        }
        // `Prog::range`, with floors and ceilings in f64 (exact for these integers).
        let range = |j: usize, lo: f64, hi: f64| {
            let (ka, kb) = ((lo - t0[j]) / dt, (hi - t0[j]) / dt);
            (
                greater(lesser(ka, kb).floor() - 1.0, kmin),
                lesser(greater(ka, kb).ceil() + 1.0, kmax),
            )
        };
        let mut k = [[1.0; TILE], [0.0; TILE]];
        for j in 0..TILE {
            let (k0, k1) = range(j, ta[j], tb[j]);
            if hit[j] {
                (k[0][j], k[1][j]) = (k0, k1);
            }
        }
        // `Ctx::sum_interior`: the centre box's nodes, shrunk to those inside it.
        let (clo, chi) = self.centre_box();
        let (inner, tc0, tc1) = self.clip_tile(rays, clo, chi);
        let mut f = [[1.0; TILE], [0.0; TILE]];
        for j in 0..TILE {
            let (e0, e1) = range(j, tc0[j], tc1[j]);
            let (f0, f1) = (greater(e0, k[0][j]), lesser(e1, k[1][j]));
            (f[0][j], f[1][j]) = if inner[j] {
                (f0, f1)
            } else {
                (k[1][j] + 1.0, k[1][j])
            };
        }
        let inside = |i: usize, g: f64| (g >= -INSIDE_VOX) & (g <= self.centre_hi[i] + INSIDE_VOX);
        let keep = |j: usize, k: f64| {
            inside(ax, 0.0 + k * 1.0)
                & inside(b, a[b][j] + k * cv[b])
                & inside(c, a[c][j] + k * cv[c])
        };
        let [mut f0, mut f1] = f;
        shrink_lanes(&mut f0, &mut f1, keep);
        let f = [f0, f1];
        SumSetup { hit, a, t0, k, f }
    }

    /// [`Ctx::chord`], [`Ctx::interval_nodes`], the starts of [`SweepRay::new`] and the points of
    /// [`Ctx::ends`] for a tile of MIP or MinIP rays on slices (`slab` is the extent's `[lo, hi]`,
    /// all depths for whole rays), lane by lane by the same operations in the same order: minima and maxima by
    /// [`lesser`] and [`greater`] as there, node indices as integers in f64. So each lane's
    /// results are the ray-by-ray ones bit for bit. Written without branches on lanes (a lane
    /// that misses computes along and is masked out), so that the compiler takes four lanes a
    /// register; [`avx2::setup`] compiles it for AVX2.
    #[inline(always)]
    #[allow(clippy::float_cmp, clippy::neg_cmp_op_on_partial_ord)]
    fn tile_setup(&self, [ax, b, c]: [usize; 3], [slo, shi]: [f64; 2], rays: &TileRays) -> Setup {
        let x = &rays.x;
        let Direction { dir, inv } = self.direction;
        // `clip` on the centre box, then the slab, as `Ctx::chord` for mip and minip.
        let (lo, hi) = self.centre_box();
        let (mut t0, mut t1) = ([f64::NEG_INFINITY; TILE], [f64::INFINITY; TILE]);
        let mut hit = [true; TILE];
        for a in 0..3 {
            if dir[a] == 0.0 {
                for j in 0..TILE {
                    hit[j] &= (x[a][j] >= lo[a]) & (x[a][j] <= hi[a]);
                }
            } else {
                for j in 0..TILE {
                    let ta = (lo[a] - x[a][j]) * inv[a];
                    let tb = (hi[a] - x[a][j]) * inv[a];
                    t0[j] = greater(t0[j], lesser(ta, tb));
                    t1[j] = lesser(t1[j], greater(ta, tb));
                }
            }
        }
        let (mut ta, mut tb) = ([0.0; TILE], [0.0; TILE]);
        for j in 0..TILE {
            let crossed = t0[j] <= t1[j];
            let touch = !crossed & (t0[j] - t1[j] <= TOUCH_MM);
            let m = 0.5 * (t0[j] + t1[j]);
            let (c0, c1) = if touch { (m, m) } else { (t0[j], t1[j]) };
            ta[j] = greater(c0, slo);
            tb[j] = lesser(c1, shi);
            // `!(ta > tb)`, the negation of `Ctx::chord`'s test for a miss.
            hit[j] &= (crossed | touch) & !(ta[j] > tb[j]);
        }
        // `Ctx::prog` on slices: the in-plane starts `a` and the depth `t0` of slice 0.
        let dt = inv[ax];
        let cv = each3(|i| if i == ax { 1.0 } else { dir[i] * dt });
        let (mut ab, mut ac, mut tz) = ([0.0; TILE], [0.0; TILE], [0.0; TILE]);
        for j in 0..TILE {
            ab[j] = snap(x[b][j] - x[ax][j] * cv[b]);
            ac[j] = snap(x[c][j] - x[ax][j] * cv[c]);
            tz[j] = -x[ax][j] * dt;
        }
        // `Prog::range` and `shrink`, as `Ctx::interval_nodes` for mip and minip.
        let kmax = self.centre_hi[ax];
        let (mut k0, mut k1) = ([1.0; TILE], [0.0; TILE]);
        for j in 0..TILE {
            let (ka, kb) = ((ta[j] - tz[j]) / dt, (tb[j] - tz[j]) / dt);
            let first = greater(lesser(ka, kb).floor() - 1.0, 0.0);
            let last = lesser(greater(ka, kb).ceil() + 1.0, kmax);
            if hit[j] {
                (k0[j], k1[j]) = (first, last);
            }
        }
        let inside = |a: usize, g: f64| (g >= -INSIDE_VOX) & (g <= self.centre_hi[a] + INSIDE_VOX);
        let keep = |j: usize, k: f64| {
            let t = tz[j] + k * dt;
            inside(ax, 0.0 + k * 1.0)
                & inside(b, ab[j] + k * cv[b])
                & inside(c, ac[j] + k * cv[c])
                & (t >= slo)
                & (t <= shi)
        };
        shrink_lanes(&mut k0, &mut k1, keep);
        // `SweepRay::new`'s starts and `Ctx::ends`' points.
        let q0 = [ab.map(fixed), ac.map(fixed)];
        let (mut near, mut far) = ([[0.0; TILE]; 3], [[0.0; TILE]; 3]);
        let two = std::array::from_fn(|j| tb[j] > ta[j]);
        for a in 0..3 {
            for j in 0..TILE {
                near[a][j] = snap(x[a][j] + ta[j] * dir[a]);
                let f = snap(x[a][j] + tb[j] * dir[a]);
                far[a][j] = if two[j] { f } else { near[a][j] };
            }
        }
        Setup {
            lanes: rays.lanes,
            hit,
            two,
            k: [k0, k1],
            q0,
            near,
            far,
        }
    }

    /// The vector lanes of `tile` over the slices its rays' nodes span (`None` if no lane has
    /// nodes).
    fn tile_lanes(&self, r: &SweepRay, tile: &TileNodes, engine: Engine) -> Option<avx2::Lanes> {
        let ranges = &tile.range[..tile.lanes];
        let kmin = ranges.iter().map(|x| x.0).min().unwrap_or(i64::MAX);
        let kmax = ranges.iter().map(|x| x.1).max().unwrap_or(i64::MIN);
        (kmin <= kmax).then(|| avx2::Lanes::new(engine.0, self.vol.data, r, tile, kmin, kmax))
    }

    /// The nodes of a tile's `vector` lanes (from [`Ctx::tile_lanes`]), a group of [`BRICK`]
    /// slices at a time, each group skipped if no brick its nodes read can change the value of
    /// [`TileAcc::group`], with the backoff of [`Ctx::run_slabs`] carried along the row. `r`
    /// holds the constants every ray of the tile shares (all but its start).
    fn tile_nodes<A: TileAcc>(
        &self,
        axes: [usize; 3],
        r: &SweepRay,
        tile: &TileNodes,
        vector: &mut avx2::Lanes,
        st: &mut RayStats,
        hint: &mut SkipHint,
    ) {
        const GROUP: i64 = BRICK as i64;
        let lanes = tile.lanes;
        let (kmin, kmax) = vector.span();
        let d = self.vol.data;
        let q0 = tile.q0;
        let lane_ray = |j: usize| SweepRay {
            qb0: q0[j][0],
            qc0: q0[j][1],
            ..*r
        };
        // The least and greatest fixed-point start on each in-plane axis over the lanes that
        // have nodes: with the step every lane shares, they bound the cells of every node of a
        // group of slices by two products, however many lanes.
        let mut starts = [(i64::MAX, i64::MIN); 2];
        for j in (0..lanes).filter(|&j| tile.range[j].0 <= tile.range[j].1) {
            for (axis, bound) in starts.iter_mut().enumerate() {
                *bound = (bound.0.min(q0[j][axis]), bound.1.max(q0[j][axis]));
            }
        }
        let [ax, b, c] = axes;
        // The cells, before `fixed_cell`'s clamps, that bound every tap the nodes `k..=end` of
        // any lane read on the two in-plane axes: a superset of the lanes' own (lanes whose range
        // ends inside the group, or starts after it, are taken over the whole group).
        let cell_bounds = |k: i64, end: i64| {
            [(r.dqb, starts[0]), (r.dqc, starts[1])].map(|(dq, (lo, hi))| {
                let (x, y) = (k * dq, end * dq);
                ((lo + x.min(y)) >> FIXED_BITS, (hi + x.max(y)) >> FIXED_BITS)
            })
        };
        // Their bricks, the cells clamped as `fixed_cell` clamps them (monotone, so the bounds'
        // cells bound the cells): a skip is never wrong, only sometimes missed.
        let brick_box = |k: i64, end: i64| {
            let mut lo = [0; 3];
            let mut hi = [0; 3];
            lo[ax] = (k.clamp(0, r.la) as usize) >> BRICK_SHIFT;
            hi[ax] = (end.clamp(0, r.la) as usize) >> BRICK_SHIFT;
            for ((axis, last), (lo_cell, hi_cell)) in
                [(b, r.lb), (c, r.lc)].into_iter().zip(cell_bounds(k, end))
            {
                let brick = |cell: i64| (cell.clamp(0, last.max(0)) as usize) >> BRICK_SHIFT;
                lo[axis] = brick(lo_cell);
                hi[axis] = brick(hi_cell);
            }
            (lo, hi)
        };
        // Whether those cells lie in the array, so that the clamps are the identity.
        let cells_inside = |k: i64, end: i64| {
            [r.lb, r.lc]
                .into_iter()
                .zip(cell_bounds(k, end))
                .all(|(last, (lo_cell, hi_cell))| lo_cell >= 0 && hi_cell <= last)
        };
        // The lanes are kept from group to group (their coordinates moved on to a group only
        // when it runs, by one sum however many groups were skipped since).
        let mut k = kmin;
        while k <= kmax {
            // Nodes are slices 0..n, so k >= 0 and `k | (GROUP - 1)` ends k's aligned group.
            let end = (k | (GROUP - 1)).min(kmax);
            let (weakest, due) = A::group(vector, k, end);
            let skip = due == 0
                || match self.bricks {
                    Some(bricks) if hint.test_due() => {
                        let (lo, hi) = brick_box(k, end);
                        let skip = weakest.skip_box(bricks, lo, hi);
                        hint.record(skip);
                        skip
                    }
                    _ => false,
                };
            if skip {
                // The lanes' coordinates stay where they are: the next run moves them on.
                st.samples_skipped += due as u64;
            } else {
                st.samples += due as u64;
                let inside = due == TILE as i64 * (end - k + 1) && cells_inside(k, end);
                A::run(
                    vector,
                    d,
                    r,
                    k,
                    end,
                    &|j, node| lane_ray(j).masked(d, node, A::RULE),
                    inside,
                );
            }
            k = end + 1;
        }
    }
}

/// The vector engine: one group of slices of a [`Tile`], eight lanes per AVX2 register.
mod avx2 {
    #![allow(unsafe_code)]

    use std::arch::x86_64::*;

    use ffp_core::memory::prefetch;

    use super::{Avx2, FIXED_BITS, Setup, SumSetup, TILE, TileNodes, TileRays};
    use crate::march::{Ctx, Extremum, SweepRay};
    use crate::sampler::VolView;

    /// The two adjacent taps at `at[pos] + offset` of every position, as two registers of first
    /// and second taps in [`LANE`] order: lanes 0-3 and 4-7 as 64-bit words, split by one in-lane
    /// shuffle each (the first tap in the low half of each word, x86 being little-endian). The
    /// caller has checked that every `at[pos] + offset + 1` is below `d.len()`. A macro, so that
    /// it is inlined into the kernels (a function with a target feature is inlined only where
    /// the compiler's size rules allow).
    macro_rules! pair_taps {
        ($d:expr, $at:expr, $offset:expr) => {{
            let (d, at, offset): (&[f32], &[i32; TILE], usize) = ($d, $at, $offset);
            let word = |pos: usize| -> f64 {
                let i = at[pos] as usize + offset;
                debug_assert!(i + 1 < d.len());
                // SAFETY: `i + 1 < d.len()`, which the caller checked, so the 8 bytes read are
                // within `d`; `read_unaligned` asks no alignment (the taps are f32-aligned, and
                // a plain `*const f64` read would assume 8).
                unsafe { std::ptr::read_unaligned(d.as_ptr().add(i).cast::<f64>()) }
            };
            // Two 64-bit words into the halves of a register (a 64-bit load and a load into the
            // high half: moves of bits), not through general registers.
            let two = |a: usize, b: usize| _mm_set_pd(word(b), word(a));
            // Register position 4 holds lane 2 and position 2 lane 4 (LANE), and so on.
            let low = _mm256_castpd_ps(_mm256_set_m128d(two(4, 5), two(0, 1)));
            let high = _mm256_castpd_ps(_mm256_set_m128d(two(6, 7), two(2, 3)));
            (
                _mm256_shuffle_ps::<0b10_00_10_00>(low, high),
                _mm256_shuffle_ps::<0b11_01_11_01>(low, high),
            )
        }};
    }

    /// The taps at `at[pos] + offset`, position by position, as one register: for views whose
    /// taps are adjacent along neither in-plane axis (rays mostly along the array's first axis),
    /// where eight single loads beat both a gather and a ray-by-ray sweep on the CPU measured
    /// (once the tile's lanes run along the image axis whose rays read nearby rows). The caller
    /// has checked that every `at[pos] + offset` is below `d.len()`. A macro, as `pair_taps`.
    macro_rules! single_taps {
        ($d:expr, $at:expr, $offset:expr) => {{
            let (d, at, offset): (&[f32], &[i32; TILE], usize) = ($d, $at, $offset);
            let tap = |pos: usize| -> f32 {
                let i = at[pos] as usize + offset;
                debug_assert!(i < d.len());
                // SAFETY: `i < d.len()`, which the caller checked.
                unsafe { *d.get_unchecked(i) }
            };
            _mm256_setr_ps(
                tap(0),
                tap(1),
                tap(2),
                tap(3),
                tap(4),
                tap(5),
                tap(6),
                tap(7),
            )
        }};
    }

    /// A tile's lanes in [`LANE`] order, as the vector kernel keeps them between groups of
    /// slices: each lane's fixed-point coordinates at the next slice as a 32-bit cell and a
    /// 32-bit fraction per in-plane axis, its node range and its running extremum.
    pub(crate) struct Lanes {
        hi: [[i32; TILE]; 2],
        lo: [[u32; TILE]; 2],
        k0: [i32; TILE],
        k1: [i32; TILE],
        acc: [f32; TILE],
        /// The running sums of a `sum` tile (unused by MIP and MinIP).
        sums: [f64; TILE],
        /// The slice the coordinates are at.
        next: i64,
        proof: Avx2,
    }

    impl Lanes {
        /// The lanes of `tile` at slice `first`, for slices up to `last`. Checks once that every
        /// lane's taps on those slices, active or not, lie in the array (the cells are clamped
        /// to the last ones), which the kernel's unchecked reads rely on.
        pub fn new(
            proof: Avx2,
            d: &[f32],
            r: &SweepRay,
            rays: &TileNodes,
            first: i64,
            last: i64,
        ) -> Self {
            assert!(0 <= first && first <= last, "nodes are slices");
            let largest = last as usize * r.sa
                + r.lb.max(0) as usize * r.sb
                + r.lc.max(0) as usize * r.sc
                + r.tb
                + r.tc;
            assert!(largest < d.len(), "tap {largest} beyond {} voxels", d.len());
            let mut lanes = Self {
                hi: [[0; TILE]; 2],
                lo: [[0; TILE]; 2],
                k0: [i32::MAX; TILE],
                k1: [i32::MIN; TILE],
                acc: [0.0; TILE],
                sums: [0.0; TILE],
                next: first,
                proof,
            };
            for (pos, &j) in LANE.iter().enumerate() {
                if j >= rays.lanes {
                    continue;
                }
                let (a, b) = rays.range[j];
                if a <= b {
                    // Ranges are slices of the array, whose count `Engine::vector` bounded.
                    (lanes.k0[pos], lanes.k1[pos]) = (a as i32, b as i32);
                }
                for (axis, (q0, dq)) in [(rays.q0[j][0], r.dqb), (rays.q0[j][1], r.dqc)]
                    .into_iter()
                    .enumerate()
                {
                    let q = q0 + first * dq;
                    lanes.hi[axis][pos] = (q >> FIXED_BITS) as i32;
                    lanes.lo[axis][pos] = q as u32;
                }
            }
            lanes
        }

        /// The coordinates moved on to slice `from` if they are not there (after skipped groups
        /// or a run of the kernel that kept only the taps' index and the fractions):
        /// [`Lanes::skip_to`]'s sums, the integers stepping gives.
        #[inline]
        fn catch_up(&mut self, r: &SweepRay, from: i64) {
            debug_assert!(self.next <= from, "coordinates only move forward");
            if self.next != from {
                self.skip_to(r, from);
            }
        }

        /// Moves the coordinates on to slice `to` without sampling (skipped slices): the same
        /// 64-bit fixed-point sums as stepping slice by slice (one add with carry of `n dq`).
        pub fn skip_to(&mut self, r: &SweepRay, to: i64) {
            let n = to - self.next;
            // SAFETY: an `Avx2` exists only where AVX2 was detected on this CPU.
            unsafe { skip_avx2(self, [n * r.dqb, n * r.dqc]) };
            self.next = to;
        }

        /// The weakest running value among the lanes whose node range meets `k..=end` (the
        /// one value that skips a brick only where each of them would), and how many of their
        /// nodes lie there. With no such lane the count is 0 and the value the neutral one.
        pub fn group<A: Extremum>(&self, k: i64, end: i64) -> (f32, i64) {
            // Slices of the array, whose count `Engine::vector` bounded.
            let (k, end) = (k as i32, end as i32);
            // SAFETY: as `skip_to`.
            unsafe { group_avx2(self, k, end, A::MAX) }
        }

        /// Slices `next..=last` of every lane whose range holds them, as the ray-by-ray sweep
        /// (`SweepRay::sweep`) takes them, bit for bit: the fixed-point coordinates as a
        /// 32-bit cell and a 32-bit fraction stepped with carry (the same integers), the cell
        /// and fraction clamped as `fixed_cell` does (the fraction converted with one rounding,
        /// as the scalar `i64 as f32`), the four taps read as two pairs (or one by one), the bilinear
        /// interpolant with the same products and sums in the same order (no fused
        /// multiply-add), and the extremum updated by the same strict comparison. A lane whose
        /// sample is NaN gets `masked(lane, node)`, as in the scalar loop.
        pub fn run<A: Extremum>(
            &mut self,
            d: &[f32],
            r: &SweepRay,
            from: i64,
            last: i64,
            masked: &dyn Fn(usize, i64) -> f32,
            inside: bool,
        ) {
            let _ = self.proof;
            self.catch_up(r, from);
            let masked = |pos: usize, node: i64| masked(LANE[pos], node);
            // SAFETY: an `Avx2` exists only where AVX2 was detected on this CPU; `new` checked
            // the taps of every slice up to its `last`, which bounds this one, and `inside` is
            // the caller's promise that the clamps are the identity.
            unsafe {
                match (r.tb == 1, r.tc == 1, inside) {
                    (true, _, false) => run_avx2::<A, PAIRS_B, false>(self, d, r, last, &masked),
                    (true, _, true) => run_avx2::<A, PAIRS_B, true>(self, d, r, last, &masked),
                    (false, true, false) => {
                        run_avx2::<A, PAIRS_C, false>(self, d, r, last, &masked);
                    }
                    (false, true, true) => run_avx2::<A, PAIRS_C, true>(self, d, r, last, &masked),
                    (false, false, _) => run_avx2::<A, SINGLES, false>(self, d, r, last, &masked),
                }
            };
        }

        /// The running values into a tile's first `lanes` values.
        pub fn store<A: Extremum>(&self, acc: &mut [A; TILE], lanes: usize) {
            for (pos, &j) in LANE.iter().enumerate() {
                if j < lanes {
                    acc[j] = A::of(self.acc[pos]);
                }
            }
        }

        /// The running extrema from a tile's values (lane `j`'s is `acc[j]`).
        pub fn set_extrema<A: Extremum>(&mut self, acc: &[A; TILE]) {
            for (pos, &j) in LANE.iter().enumerate() {
                self.acc[pos] = acc[j].get();
            }
        }

        /// The running sums from a tile's sums (lane `j`'s is `sums[j]`).
        pub fn set_sums(&mut self, sums: &[f64; TILE]) {
            for (pos, &j) in LANE.iter().enumerate() {
                self.sums[pos] = sums[j];
            }
        }

        /// The running sums into a tile's sums.
        pub fn store_sums(&self, sums: &mut [f64; TILE]) {
            for (pos, &j) in LANE.iter().enumerate() {
                sums[j] = self.sums[pos];
            }
        }

        /// The first and last slice any lane has a node on.
        pub fn span(&self) -> (i64, i64) {
            let first = self.k0.iter().min().copied().unwrap_or(i32::MAX);
            let last = self.k1.iter().max().copied().unwrap_or(i32::MIN);
            (i64::from(first), i64::from(last))
        }

        /// [`Lanes::run`] for a whole-ray `sum`: each active lane's node added to its f64 sum
        /// as `SumAcc::add` adds it (the f32 value widened, one rounding), in increasing `k`;
        /// a lane whose node is NaN adds `masked(lane, node)` instead, as `SliceNodes`' loop
        /// does. Inactive lanes add +0, which changes no sum (a sum that starts at +0 is never
        /// -0).
        pub fn run_sum(
            &mut self,
            d: &[f32],
            r: &SweepRay,
            from: i64,
            last: i64,
            masked: &dyn Fn(usize, i64) -> f32,
            inside: bool,
        ) {
            let _ = self.proof;
            self.catch_up(r, from);
            let masked = |pos: usize, node: i64| masked(LANE[pos], node);
            // SAFETY: as `run`.
            unsafe {
                match (r.tb == 1, r.tc == 1, inside) {
                    (true, _, false) => run_sum_avx2::<PAIRS_B, false>(self, d, r, last, &masked),
                    (true, _, true) => run_sum_avx2::<PAIRS_B, true>(self, d, r, last, &masked),
                    (false, true, false) => {
                        run_sum_avx2::<PAIRS_C, false>(self, d, r, last, &masked);
                    }
                    (false, true, true) => run_sum_avx2::<PAIRS_C, true>(self, d, r, last, &masked),
                    (false, false, _) => run_sum_avx2::<SINGLES, false>(self, d, r, last, &masked),
                }
            };
        }
    }

    /// [`Lanes::skip_to`]'s step by `dq` on each in-plane axis.
    #[target_feature(enable = "avx2")]
    fn skip_avx2(lanes: &mut Lanes, dq: [i64; 2]) {
        for (axis, dq) in dq.into_iter().enumerate() {
            let (dh, dl) = split(dq);
            let (hi, lo) = step(
                load(&lanes.hi[axis]),
                load(&lanes.lo[axis].map(|x| x as i32)),
                dh,
                dl,
            );
            // SAFETY: eight i32 or u32 in bounds, each.
            unsafe {
                _mm256_storeu_si256(lanes.hi[axis].as_mut_ptr().cast(), hi);
                _mm256_storeu_si256(lanes.lo[axis].as_mut_ptr().cast(), lo);
            }
        }
    }

    /// [`Lanes::group`]'s lanes: each lane's running value (the neutral one, infinity for a
    /// maximum, where its range misses `k..=end`) and its count of nodes there.
    #[target_feature(enable = "avx2")]
    fn group_avx2(lanes: &Lanes, k: i32, end: i32, max: bool) -> (f32, i64) {
        let (k0, k1) = (load(&lanes.k0), load(&lanes.k1));
        let (kv, ev) = (_mm256_set1_epi32(k), _mm256_set1_epi32(end));
        // A lane misses the group if its range ends before it or starts after it (an empty
        // range, `k0 = i32::MAX` and `k1 = i32::MIN`, does both); else its first and last node
        // there are at most `end - k` apart.
        let apart = _mm256_or_si256(_mm256_cmpgt_epi32(k0, ev), _mm256_cmpgt_epi32(kv, k1));
        let span = _mm256_sub_epi32(_mm256_min_epi32(k1, ev), _mm256_max_epi32(k0, kv));
        let count = _mm256_andnot_si256(apart, _mm256_add_epi32(span, _mm256_set1_epi32(1)));
        let neutral = _mm256_set1_ps(if max {
            f32::INFINITY
        } else {
            f32::NEG_INFINITY
        });
        // SAFETY: eight f32 in bounds.
        let acc = unsafe { _mm256_loadu_ps(lanes.acc.as_ptr()) };
        let values = _mm256_blendv_ps(acc, neutral, _mm256_castsi256_ps(apart));
        // The weakest (least for a maximum) and the total, across the register: the halves,
        // then pairs, then neighbours. Running values are never NaN, and a zero's sign does not
        // change a brick test (`hi <= value`), so `minps` serves for `f32::min`.
        let fold = |x: __m128, y: __m128| {
            if max {
                _mm_min_ps(x, y)
            } else {
                _mm_max_ps(x, y)
            }
        };
        let w = fold(
            _mm256_castps256_ps128(values),
            _mm256_extractf128_ps::<1>(values),
        );
        let w = fold(w, _mm_movehl_ps(w, w));
        let w = fold(w, _mm_shuffle_ps::<0b01>(w, w));
        let c = _mm_add_epi32(
            _mm256_castsi256_si128(count),
            _mm256_extracti128_si256::<1>(count),
        );
        let c = _mm_add_epi32(c, _mm_unpackhi_epi64(c, c));
        let c = _mm_add_epi32(c, _mm_shuffle_epi32::<0b01>(c));
        (_mm_cvtss_f32(w), i64::from(_mm_cvtsi128_si32(c)))
    }

    /// The tile lane in each position of a register: tap pairs of lanes 0-3 and 4-7 loaded as
    /// 64-bit words and split into first and second taps by one in-lane shuffle land in this
    /// order, so every register of the kernel keeps its lanes in it (it is its own inverse).
    const LANE: [usize; TILE] = [0, 1, 4, 5, 2, 3, 6, 7];

    /// Eight i32.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn load(x: &[i32; TILE]) -> __m256i {
        // SAFETY: eight i32 in bounds; an unaligned load.
        unsafe { _mm256_loadu_si256(x.as_ptr().cast()) }
    }

    /// A fixed-point step split into its high (cell) and low (fraction) words, in every lane.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn split(dq: i64) -> (__m256i, __m256i) {
        (
            _mm256_set1_epi32((dq >> FIXED_BITS) as i32),
            _mm256_set1_epi32(dq as i32),
        )
    }

    /// `f()` compiled for AVX2 where inlined into this function's body.
    #[inline]
    pub(super) fn enabled<R>(_: Avx2, f: impl FnOnce() -> R) -> R {
        #[target_feature(enable = "avx2")]
        fn run<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        // SAFETY: an `Avx2` exists only where AVX2 was detected on this CPU.
        unsafe { run(f) }
    }

    /// [`super::Ctx::tile_setup`] compiled for AVX2.
    pub(super) fn setup(
        proof: Avx2,
        ctx: &Ctx<'_>,
        axes: [usize; 3],
        slab: [f64; 2],
        rays: &TileRays,
    ) -> Setup {
        enabled(proof, || ctx.tile_setup(axes, slab, rays))
    }

    /// [`super::Ctx::sum_setup`] compiled for AVX2.
    pub(super) fn sum_setup(
        proof: Avx2,
        ctx: &Ctx<'_>,
        axes: [usize; 3],
        rays: &TileRays,
    ) -> SumSetup {
        enabled(proof, || ctx.sum_setup(axes, rays))
    }

    /// [`VolView::trilinear`] at eight points (lane `j` in column `j` of `g`), bit for bit: the
    /// same cells (truncation, clamped), fractions (the f64 difference rounded to f32, clamped as
    /// `f32::clamp` does) and lerps `a g + b f` in the same order; NaN where a tap is, as there.
    /// Needs two voxels along the first axis (`tap_stride[0] == 1`). Any point reads inside the
    /// array (the cells are clamped), and the value is `trilinear`'s for points in the centre box
    /// up to rounding, where truncation to 32 bits is the truncation of the scalar cast.
    pub(super) fn trilinear8(_: Avx2, vol: &VolView<'_>, g: &[[f64; TILE]; 3]) -> [f32; TILE] {
        assert!(vol.tap_stride[0] == 1 && i32::try_from(vol.data.len()).is_ok());
        // Written out: `g.map(|row| LANE.map(|j| row[j]))` was left as calls (`array::try_map`)
        // when code elsewhere in the crate changed how it was split for compilation (5% more
        // instructions in a slab MIP).
        let mut x = [[0.0; TILE]; 3];
        for (xa, ga) in x.iter_mut().zip(g) {
            for (pos, &j) in LANE.iter().enumerate() {
                xa[pos] = ga[j];
            }
        }
        // SAFETY: an `Avx2` exists only where AVX2 was detected on this CPU.
        let v = unsafe { trilinear8_avx2(vol, &x) };
        let mut out = [0f32; TILE];
        for (pos, &j) in LANE.iter().enumerate() {
            out[j] = v[pos];
        }
        out
    }

    /// The index of the first tap of [`VolView::trilinear`]'s lookup at eight points (lane `j`
    /// in column `j` of `x`) and the fractions per axis, as `trilinear8` takes them: the cells
    /// truncated to 32 bits and clamped, the fractions the f64 differences rounded to f32 and
    /// clamped as `f32::clamp` does. Indices fit in 32 bits (the caller's [`super::Engine`]).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn corners8(vol: &VolView<'_>, x: &[[f64; TILE]; 3]) -> (__m256i, [__m256; 3]) {
        let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
        let mut cells = [_mm256_setzero_si256(); 3];
        let mut fractions = [zero; 3];
        for a in 0..3 {
            // SAFETY: four f64 in bounds, twice.
            let (lo, hi) = unsafe {
                (
                    _mm256_loadu_pd(x[a].as_ptr()),
                    _mm256_loadu_pd(x[a].as_ptr().add(4)),
                )
            };
            let (ilo, ihi) = (_mm256_cvttpd_epi32(lo), _mm256_cvttpd_epi32(hi));
            let last = _mm256_set1_epi32(vol.last_cell[a] as i32);
            let i = _mm256_min_epi32(
                _mm256_max_epi32(_mm256_set_m128i(ihi, ilo), _mm256_setzero_si256()),
                last,
            );
            let (clo, chi) = (_mm256_castsi256_si128(i), _mm256_extracti128_si256::<1>(i));
            let f = _mm256_set_m128(
                _mm256_cvtpd_ps(_mm256_sub_pd(hi, _mm256_cvtepi32_pd(chi))),
                _mm256_cvtpd_ps(_mm256_sub_pd(lo, _mm256_cvtepi32_pd(clo))),
            );
            // `f32::clamp(0, 1)`: NaN stays NaN, -0 stays -0.
            let f = _mm256_blendv_ps(f, zero, _mm256_cmp_ps::<_CMP_LT_OQ>(f, zero));
            fractions[a] = _mm256_blendv_ps(f, one, _mm256_cmp_ps::<_CMP_GT_OQ>(f, one));
            cells[a] = i;
        }
        let [s1, s2] = [1, 2].map(|a| _mm256_set1_epi32(vol.index_stride[a] as i32));
        let base = _mm256_add_epi32(
            cells[0],
            _mm256_add_epi32(
                _mm256_mullo_epi32(cells[1], s1),
                _mm256_mullo_epi32(cells[2], s2),
            ),
        );
        (base, fractions)
    }

    /// Asks the memory system for the cache lines of the trilinear lookups at the points of the
    /// lanes `j < lanes` with `hit[j]` (lane `j` in column `j` of `g`): [`super::Ctx::prefetch_tile`]'s
    /// corners eight at a time (one by one in f64 they cost a slab tile more instructions than
    /// its setup). A hint: it changes no value.
    pub(super) fn prefetch8(
        _: Avx2,
        vol: &VolView<'_>,
        g: &[[f64; TILE]; 3],
        hit: &[bool; TILE],
        lanes: usize,
    ) {
        assert!(i32::try_from(vol.data.len()).is_ok());
        // SAFETY: an `Avx2` exists only where AVX2 was detected on this CPU.
        let base = unsafe { prefetch8_avx2(vol, g) };
        let [_, t1, t2] = vol.tap_stride;
        for j in (0..lanes).filter(|&j| hit[j]) {
            // Cells are clamped to the array, so the index is not negative.
            let i = base[j] as usize;
            for at in [i, i + t1, i + t2, i + t1 + t2] {
                prefetch(vol.data, at);
            }
        }
    }

    #[target_feature(enable = "avx2")]
    fn prefetch8_avx2(vol: &VolView<'_>, g: &[[f64; TILE]; 3]) -> [i32; TILE] {
        let (base, _) = corners8(vol, g);
        let mut at = [0i32; TILE];
        // SAFETY: eight i32 in bounds.
        unsafe { _mm256_storeu_si256(at.as_mut_ptr().cast(), base) };
        at
    }

    #[target_feature(enable = "avx2")]
    unsafe fn trilinear8_avx2(vol: &VolView<'_>, x: &[[f64; TILE]; 3]) -> [f32; TILE] {
        let one = _mm256_set1_ps(1.0);
        let (base, fractions) = corners8(vol, x);
        let mut at = [0i32; TILE];
        // SAFETY: eight i32 in bounds.
        unsafe { _mm256_storeu_si256(at.as_mut_ptr().cast(), base) };
        // Every cell is clamped to the last, so the farthest tap, `base + t1 + t2 + 1`, is at
        // most the last voxel (`tap_stride[0] == 1`, checked by the caller).
        let [_, t1, t2] = vol.tap_stride;
        let d = vol.data;
        let (a00, b00) = pair_taps!(d, &at, 0);
        let (a10, b10) = pair_taps!(d, &at, t1);
        let (a01, b01) = pair_taps!(d, &at, t2);
        let (a11, b11) = pair_taps!(d, &at, t1 + t2);
        let [f0, f1, f2] = fractions;
        let lerp = |a: __m256, b: __m256, f: __m256, g: __m256| {
            _mm256_add_ps(_mm256_mul_ps(a, g), _mm256_mul_ps(b, f))
        };
        let (g0, g1, g2) = (
            _mm256_sub_ps(one, f0),
            _mm256_sub_ps(one, f1),
            _mm256_sub_ps(one, f2),
        );
        let c00 = lerp(a00, b00, f0, g0);
        let c10 = lerp(a10, b10, f0, g0);
        let c01 = lerp(a01, b01, f0, g0);
        let c11 = lerp(a11, b11, f0, g0);
        let v = lerp(lerp(c00, c10, f1, g1), lerp(c01, c11, f1, g1), f2, g2);
        let mut out = [0f32; TILE];
        // SAFETY: eight f32 in bounds.
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), v) };
        out
    }

    /// The fraction bits as an unsigned 32-bit integer, rounded once to f32 as `fixed_fraction`
    /// rounds them: both 16-bit halves convert exactly and the product by 2^16 is exact, so the
    /// sum is the one rounding; then the exact scaling by 2^-32. The fraction of a cell inside
    /// the array (`fixed_cell_inside`).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn fraction(lo: __m256i) -> __m256 {
        let top = _mm256_cvtepi32_ps(_mm256_srli_epi32::<16>(lo));
        let bottom = _mm256_cvtepi32_ps(_mm256_and_si256(lo, _mm256_set1_epi32(0xFFFF)));
        let f = _mm256_add_ps(_mm256_mul_ps(top, _mm256_set1_ps(65_536.0)), bottom);
        _mm256_mul_ps(f, _mm256_set1_ps(1.0 / 4_294_967_296.0))
    }

    /// `q` as cell and fraction on one axis: `fixed_cell(q, last)`.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn cell(hi: __m256i, lo: __m256i, last: __m256i) -> (__m256i, __m256) {
        let cell = _mm256_min_epi32(_mm256_max_epi32(hi, _mm256_setzero_si256()), last);
        let f = fraction(lo);
        // Below cell 0 the fraction clamps to 0, beyond the last cell to 1.
        let below = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_setzero_si256(), hi));
        let above = _mm256_castsi256_ps(_mm256_cmpgt_epi32(hi, last));
        let f = _mm256_blendv_ps(f, _mm256_setzero_ps(), below);
        let f = _mm256_blendv_ps(f, _mm256_set1_ps(1.0), above);
        (cell, f)
    }

    /// `lo + dlo` and the mask (all ones) of the lanes where the sum carried out of the low word:
    /// [`step`]'s low word and carry.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn carried(lo: __m256i, dlo: __m256i) -> (__m256i, __m256i) {
        let sum = _mm256_add_epi32(lo, dlo);
        // The sum wrapped below the old value (unsigned), which flipping the sign bits turns
        // into a signed comparison.
        let sign = _mm256_set1_epi32(i32::MIN);
        let carry = _mm256_cmpgt_epi32(_mm256_xor_si256(lo, sign), _mm256_xor_si256(sum, sign));
        (sum, carry)
    }

    /// `(hi, lo) + (dhi, dlo)` as one 64-bit fixed-point number per lane.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn step(hi: __m256i, lo: __m256i, dhi: __m256i, dlo: __m256i) -> (__m256i, __m256i) {
        let (sum, carry) = carried(lo, dlo);
        (_mm256_sub_epi32(_mm256_add_epi32(hi, dhi), carry), sum)
    }

    /// How [`run_avx2`] reads a node's four taps: as pairs adjacent along the first in-plane
    /// axis, along the second, or one by one (rays mostly along the array's first axis). A
    /// constant, so that each way has its own loop.
    const PAIRS_B: u8 = 0;
    const PAIRS_C: u8 = 1;
    const SINGLES: u8 = 2;

    /// What every node of a group shares: the in-plane steps and strides, the last cells.
    struct Kernel {
        dhb: __m256i,
        dlb: __m256i,
        dhc: __m256i,
        dlc: __m256i,
        last_b: __m256i,
        last_c: __m256i,
        vsb: __m256i,
        vsc: __m256i,
        /// `sa + dhb sb + dhc sc` (wrapping): a slice's step of the first taps' index without
        /// carries.
        slice_step: __m256i,
        sa: i32,
        tb: usize,
        tc: usize,
        /// How far in elements a lane's taps move over [`AHEAD`] slices (rounded; a hint).
        ahead: usize,
    }

    impl Kernel {
        #[inline]
        #[target_feature(enable = "avx2")]
        fn new(r: &SweepRay) -> Self {
            let (dhb, dlb) = split(r.dqb);
            let (dhc, dlc) = split(r.dqc);
            Self {
                dhb,
                dlb,
                dhc,
                dlc,
                last_b: _mm256_set1_epi32(r.lb as i32),
                last_c: _mm256_set1_epi32(r.lc as i32),
                vsb: _mm256_set1_epi32(r.sb as i32),
                vsc: _mm256_set1_epi32(r.sc as i32),
                slice_step: _mm256_set1_epi32(
                    (r.sa as i32)
                        .wrapping_add(((r.dqb >> FIXED_BITS) as i32).wrapping_mul(r.sb as i32))
                        .wrapping_add(((r.dqc >> FIXED_BITS) as i32).wrapping_mul(r.sc as i32)),
                ),
                sa: r.sa as i32,
                tb: r.tb,
                tc: r.tc,
                ahead: {
                    let cells = |dq: i64| dq as f64 / (1u64 << FIXED_BITS) as f64;
                    let step =
                        r.sa as f64 + cells(r.dqb) * r.sb as f64 + cells(r.dqc) * r.sc as f64;
                    (AHEAD as f64 * step).round().max(0.0) as usize
                },
            }
        }

        /// The first taps' index on the next slice from `base` on this one, where the cells
        /// need no clamps: `base + sa + dhb sb + dhc sc`, plus `sb` where the first in-plane
        /// fraction carried (`cb`) and `sc` where the second did (`cc`). The same integers as
        /// `k sa + hb sb + hc sc` of the stepped cells, in the 32-bit wrapping arithmetic both
        /// use (every index lies in the array, which `Engine::vector` bounded).
        #[inline]
        #[target_feature(enable = "avx2")]
        fn next_base(&self, base: __m256i, cb: __m256i, cc: __m256i) -> __m256i {
            let carries = _mm256_add_epi32(
                _mm256_and_si256(cb, self.vsb),
                _mm256_and_si256(cc, self.vsc),
            );
            _mm256_add_epi32(_mm256_add_epi32(base, self.slice_step), carries)
        }

        /// The eight lanes' mask of those whose range holds slice `k`.
        #[inline]
        #[target_feature(enable = "avx2")]
        fn active(k0: __m256i, k1: __m256i, k: i32) -> __m256 {
            let kv = _mm256_set1_epi32(k);
            let outside = _mm256_or_si256(_mm256_cmpgt_epi32(k0, kv), _mm256_cmpgt_epi32(kv, k1));
            _mm256_castsi256_ps(_mm256_andnot_si256(outside, _mm256_cmpeq_epi32(k0, k0)))
        }

        /// The bilinear lookups of the eight lanes at fixed-point coordinates `(hb, lb)` and
        /// `(hc, lc)` on slice `k`: the cells and fractions of `fixed_cell`, the taps read
        /// as `TAPS` says, and the interpolant with `bilerp`'s products and sums in its order
        /// (no fused multiply-add).
        ///
        /// # Safety
        /// Every lane's taps on slice `k`, with its cells clamped, lie in `d`.
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn bilinear<const TAPS: u8>(
            &self,
            d: &[f32],
            k: i32,
            (hb, lb): (__m256i, __m256i),
            (hc, lc): (__m256i, __m256i),
        ) -> __m256 {
            let ((ib, fb), (ic, fc)) = (cell(hb, lb, self.last_b), cell(hc, lc, self.last_c));
            // SAFETY: the caller's promise.
            unsafe { self.interpolate::<TAPS>(d, self.index(k, ib, ic), fb, fc) }
        }

        /// The first taps' index on slice `k` of cells `ib` and `ic`: `k sa + ib sb + ic sc`.
        #[inline]
        #[target_feature(enable = "avx2")]
        fn index(&self, k: i32, ib: __m256i, ic: __m256i) -> __m256i {
            _mm256_add_epi32(
                _mm256_set1_epi32(k * self.sa),
                _mm256_add_epi32(
                    _mm256_mullo_epi32(ib, self.vsb),
                    _mm256_mullo_epi32(ic, self.vsc),
                ),
            )
        }

        /// The lanes of a run at its first slice, `lanes.next`: their coordinates, and inside
        /// the array (`INSIDE`) their first taps' index there.
        #[inline]
        #[target_feature(enable = "avx2")]
        fn cursor<const INSIDE: bool>(&self, lanes: &Lanes) -> Cursor {
            let (b, c) = load_coords(lanes);
            let base = if INSIDE {
                self.index(lanes.next as i32, b.0, c.0)
            } else {
                _mm256_setzero_si256()
            };
            Cursor { b, c, base }
        }

        /// The eight lanes' bilinear lookups on slice `k` where `at` has them: inside the array
        /// from the first taps' index and the fractions, else by the clamped cells of
        /// [`Kernel::bilinear`].
        ///
        /// # Safety
        /// As [`Kernel::bilinear`].
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn sample<const TAPS: u8, const INSIDE: bool>(
            &self,
            d: &[f32],
            k: i32,
            at: &Cursor,
        ) -> __m256 {
            // SAFETY: the caller's promise.
            unsafe {
                if INSIDE {
                    self.interpolate::<TAPS>(d, at.base, fraction(at.b.1), fraction(at.c.1))
                } else {
                    self.bilinear::<TAPS>(d, k, at.b, at.c)
                }
            }
        }

        /// `at` moved on one slice: inside the array its fractions and its first taps' index
        /// ([`Kernel::next_base`]; the cells are left behind), else its coordinates ([`step`]).
        #[inline]
        #[target_feature(enable = "avx2")]
        fn advance<const INSIDE: bool>(&self, at: &mut Cursor) {
            if INSIDE {
                let (lb, cb) = carried(at.b.1, self.dlb);
                let (lc, cc) = carried(at.c.1, self.dlc);
                at.base = self.next_base(at.base, cb, cc);
                (at.b.1, at.c.1) = (lb, lc);
            } else {
                at.b = step(at.b.0, at.b.1, self.dhb, self.dlb);
                at.c = step(at.c.0, at.c.1, self.dhc, self.dlc);
            }
        }

        /// The end of a run to slice `last` from `at`: outside the array the lanes' coordinates
        /// stepped on past it; inside they stay at the run's first slice (`lanes.next`), and
        /// the next run moves them on ([`Lanes::catch_up`]).
        #[inline]
        #[target_feature(enable = "avx2")]
        fn finish<const INSIDE: bool>(lanes: &mut Lanes, at: &Cursor, last: i64) {
            if !INSIDE {
                store_coords(lanes, (at.b, at.c));
                lanes.next = last + 1;
            }
        }

        /// The bilinear interpolant of the eight lanes whose first taps are at `base`, with
        /// fractions `fb` and `fc`: the taps read as `TAPS` says, then `bilerp`'s products and
        /// sums in its order (no fused multiply-add).
        ///
        /// # Safety
        /// Every lane's taps from `base` lie in `d`.
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn interpolate<const TAPS: u8>(
            &self,
            d: &[f32],
            base: __m256i,
            fb: __m256,
            fc: __m256,
        ) -> __m256 {
            let mut at = [0i32; TILE];
            // SAFETY: eight i32 in bounds.
            unsafe { _mm256_storeu_si256(at.as_mut_ptr().cast(), base) };
            // Read back from memory (eight loads) rather than taken out of the register (the
            // compiler's choice otherwise: an extract and a sign extension per lane).
            std::hint::black_box(&at);
            // The rows the first and last lane will read `AHEAD` slices on: the slices are a
            // whole plane apart, a stride no prefetcher follows, and the lanes' taps lie between
            // those rows' lines when the lanes are neighbours on a slice.
            for pos in [0, TILE - 1] {
                let i = at[pos] as usize + self.ahead;
                prefetch(d, i);
                prefetch(d, i + self.tc.max(self.tb));
            }
            let [t00, t10, t01, t11] = if TAPS == PAIRS_B {
                let (t00, t10) = pair_taps!(d, &at, 0);
                let (t01, t11) = pair_taps!(d, &at, self.tc);
                [t00, t10, t01, t11]
            } else if TAPS == PAIRS_C {
                let (t00, t01) = pair_taps!(d, &at, 0);
                let (t10, t11) = pair_taps!(d, &at, self.tb);
                [t00, t10, t01, t11]
            } else {
                [
                    single_taps!(d, &at, 0),
                    single_taps!(d, &at, self.tb),
                    single_taps!(d, &at, self.tc),
                    single_taps!(d, &at, self.tb + self.tc),
                ]
            };
            let one = _mm256_set1_ps(1.0);
            let (gb, gc) = (_mm256_sub_ps(one, fb), _mm256_sub_ps(one, fc));
            let near = _mm256_add_ps(_mm256_mul_ps(t00, gb), _mm256_mul_ps(t10, fb));
            let far = _mm256_add_ps(_mm256_mul_ps(t01, gb), _mm256_mul_ps(t11, fb));
            _mm256_add_ps(_mm256_mul_ps(near, gc), _mm256_mul_ps(far, fc))
        }
    }

    /// Slices ahead whose taps the kernel prefetches, from the first and last lane: 2 measured
    /// best of 2, 3, 4, 8 and 12 (best of 9, alternating; 256^3 at 30,20,10, default image: MIP
    /// 19.6 -> 16.1 ms, sum 31 -> 23.5 ms, the half-resolution preview MIP 8.2 -> 6.1 ms; at
    /// 0,70,0, 70,0,0 and 10,50,80 within noise of none, where 4 lost up to 13%).
    const AHEAD: usize = 2;

    /// The lanes' coordinates as registers: `(hi, lo)` on the first and second in-plane axis.
    type Coords = ((__m256i, __m256i), (__m256i, __m256i));

    /// Where a run's lanes are: their fixed-point coordinates `(hi, lo)` on each in-plane axis
    /// (inside the array only the fractions `lo` are kept up) and, inside the array, their first
    /// taps' index.
    struct Cursor {
        b: (__m256i, __m256i),
        c: (__m256i, __m256i),
        base: __m256i,
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    fn load_coords(lanes: &Lanes) -> Coords {
        (
            (load(&lanes.hi[0]), load(&lanes.lo[0].map(|x| x as i32))),
            (load(&lanes.hi[1]), load(&lanes.lo[1].map(|x| x as i32))),
        )
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    fn store_coords(lanes: &mut Lanes, ((hb, lb), (hc, lc)): Coords) {
        // SAFETY: eight i32 or u32 in bounds, each.
        unsafe {
            _mm256_storeu_si256(lanes.hi[0].as_mut_ptr().cast(), hb);
            _mm256_storeu_si256(lanes.lo[0].as_mut_ptr().cast(), lb);
            _mm256_storeu_si256(lanes.hi[1].as_mut_ptr().cast(), hc);
            _mm256_storeu_si256(lanes.lo[1].as_mut_ptr().cast(), lc);
        }
    }

    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2<A: Extremum, const TAPS: u8, const INSIDE: bool>(
        lanes: &mut Lanes,
        d: &[f32],
        r: &SweepRay,
        last: i64,
        masked: &dyn Fn(usize, i64) -> f32,
    ) {
        let first = lanes.next;
        let kernel = Kernel::new(r);
        // Inside the array the cells need no clamps, and the first taps' index moves from slice
        // to slice by the same integers as `k sa + hb sb + hc sc` does (`Kernel::advance`).
        let mut at = kernel.cursor::<INSIDE>(lanes);
        let (k0, k1) = (load(&lanes.k0), load(&lanes.k1));
        let acc = &mut lanes.acc;
        // SAFETY: eight f32 in bounds.
        let mut vacc = unsafe { _mm256_loadu_ps(acc.as_ptr()) };
        for node in first..=last {
            let k = node as i32;
            let active = if INSIDE {
                _mm256_castsi256_ps(_mm256_cmpeq_epi32(k0, k0))
            } else {
                Kernel::active(k0, k1, k)
            };
            // SAFETY: the caller's promise (`Lanes::new` checked every slice up to `last`).
            let v = unsafe { kernel.sample::<TAPS, INSIDE>(d, k, &at) };
            let better = if A::MAX {
                _mm256_cmp_ps::<_CMP_GT_OQ>(v, vacc)
            } else {
                _mm256_cmp_ps::<_CMP_LT_OQ>(v, vacc)
            };
            vacc = _mm256_blendv_ps(vacc, v, _mm256_and_ps(better, active));
            let nan =
                _mm256_movemask_ps(_mm256_and_ps(_mm256_cmp_ps::<_CMP_UNORD_Q>(v, v), active));
            if nan != 0 {
                // SAFETY: eight f32 in bounds.
                unsafe { _mm256_storeu_ps(acc.as_mut_ptr(), vacc) };
                for (j, a) in acc.iter_mut().enumerate() {
                    if nan & (1 << j) != 0 {
                        let mut e = A::of(*a);
                        e.add(masked(j, node));
                        *a = e.get();
                    }
                }
                // SAFETY: as above.
                vacc = unsafe { _mm256_loadu_ps(acc.as_ptr()) };
            }
            kernel.advance::<INSIDE>(&mut at);
        }
        // SAFETY: eight f32 in bounds.
        unsafe { _mm256_storeu_ps(acc.as_mut_ptr(), vacc) };
        Kernel::finish::<INSIDE>(lanes, &at, last);
    }

    #[target_feature(enable = "avx2")]
    unsafe fn run_sum_avx2<const TAPS: u8, const INSIDE: bool>(
        lanes: &mut Lanes,
        d: &[f32],
        r: &SweepRay,
        last: i64,
        masked: &dyn Fn(usize, i64) -> f32,
    ) {
        let first = lanes.next;
        let kernel = Kernel::new(r);
        // As `run_avx2`: inside the array the taps' index moves by the stepped cells' integers.
        let mut at = kernel.cursor::<INSIDE>(lanes);
        let (k0, k1) = (load(&lanes.k0), load(&lanes.k1));
        let sums = &mut lanes.sums;
        // SAFETY: four f64 in bounds, twice.
        let (mut low, mut high) = unsafe {
            (
                _mm256_loadu_pd(sums.as_ptr()),
                _mm256_loadu_pd(sums.as_ptr().add(4)),
            )
        };
        for node in first..=last {
            let k = node as i32;
            let active = if INSIDE {
                _mm256_castsi256_ps(_mm256_cmpeq_epi32(k0, k0))
            } else {
                Kernel::active(k0, k1, k)
            };
            // SAFETY: the caller's promise (`Lanes::new` checked every slice up to `last`).
            let v = unsafe { kernel.sample::<TAPS, INSIDE>(d, k, &at) };
            let nan_mask = _mm256_and_ps(_mm256_cmp_ps::<_CMP_UNORD_Q>(v, v), active);
            // The active lanes' values, +0 elsewhere (and for NaN, added below).
            let x = _mm256_andnot_ps(nan_mask, _mm256_and_ps(v, active));
            low = _mm256_add_pd(low, _mm256_cvtps_pd(_mm256_castps256_ps128(x)));
            high = _mm256_add_pd(high, _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(x)));
            let nan = _mm256_movemask_ps(nan_mask);
            if nan != 0 {
                // SAFETY: four f64 in bounds, twice.
                unsafe {
                    _mm256_storeu_pd(sums.as_mut_ptr(), low);
                    _mm256_storeu_pd(sums.as_mut_ptr().add(4), high);
                }
                for (j, s) in sums.iter_mut().enumerate() {
                    if nan & (1 << j) != 0 {
                        *s += f64::from(masked(j, node));
                    }
                }
                // SAFETY: as above.
                unsafe {
                    low = _mm256_loadu_pd(sums.as_ptr());
                    high = _mm256_loadu_pd(sums.as_ptr().add(4));
                }
            }
            kernel.advance::<INSIDE>(&mut at);
        }
        // SAFETY: four f64 in bounds, twice.
        unsafe {
            _mm256_storeu_pd(sums.as_mut_ptr(), low);
            _mm256_storeu_pd(sums.as_mut_ptr().add(4), high);
        }
        Kernel::finish::<INSIDE>(lanes, &at, last);
    }
}
