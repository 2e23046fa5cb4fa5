//! The one plane resampler of the project.
//!
//! It fills an `M1 x M2` lattice of points `g(a, b) = origin + a step_u + b step_v` (continuous grid
//! index coordinates) on any plane through a 3D grid, with any [`Kernel`], per-axis [`Edge`] rules, a
//! domain outside which points take a fill value, and optional conjugate (Hermitian) symmetry. It is
//! generic over the sample type: MPR calls it with `f32` voxels in image space, Fourier projection with
//! `Complex<f32>` spectrum samples in k-space. No other copy of this loop exists in the project.
//!
//! Rows run in parallel (rayon); each sample computes its separable weights once per axis on the stack
//! and allocates nothing. Points whose taps lie inside the grid on every axis (after wrapping a
//! periodic one) take a constant-width path; the band loop is compiled twice, portable and AVX2
//! (whose interior taps are summed with AVX2 intrinsics, a line chunk per register), picked at run
//! time with identical results; and the grid lines of the point a few ahead are
//! prefetched, since a plane through a large spectrum is bound by cache misses as much as by
//! arithmetic.

use std::ops::{Add, AddAssign, Mul};

use num_complex::Complex;
use rayon::prelude::*;

use crate::kernel::{Kernel, KernelSpec, MAX_WIDTH, WithKernel};
use crate::memory::prefetch;
use crate::simd::Avx2;

/// A value the resampler can interpolate: real voxels or complex spectrum samples.
pub trait Sample:
    Copy + Send + Sync + Default + Add<Output = Self> + AddAssign + Mul<f32, Output = Self>
{
    /// The `f32` components of a sample (1 real, 2 complex): the interior path works on them
    /// lane by lane so that a line of taps fills whole vector registers.
    const LANES: usize;

    /// Complex conjugate (identity for real samples).
    #[must_use]
    fn conj(self) -> Self;

    /// The samples' components, `LANES` per sample, in order.
    fn lanes(samples: &[Self]) -> &[f32];

    /// The sample of components `lanes[..LANES]`.
    fn from_lanes(lanes: &[f32]) -> Self;
}

impl Sample for f32 {
    const LANES: usize = 1;
    #[inline]
    fn conj(self) -> Self {
        self
    }
    #[inline(always)]
    fn lanes(samples: &[Self]) -> &[f32] {
        samples
    }
    #[inline(always)]
    fn from_lanes(lanes: &[f32]) -> Self {
        lanes[0]
    }
}

impl Sample for Complex<f32> {
    const LANES: usize = 2;
    #[inline]
    fn conj(self) -> Self {
        Complex::conj(&self)
    }
    #[inline(always)]
    fn lanes(samples: &[Self]) -> &[f32] {
        bytemuck::cast_slice(samples)
    }
    #[inline(always)]
    fn from_lanes(lanes: &[f32]) -> Self {
        Complex::new(lanes[0], lanes[1])
    }
}

/// The most `f32` lanes of one line of taps (complex samples, [`MAX_WIDTH`] taps).
const MAX_LINE_LANES: usize = 2 * MAX_WIDTH;

/// A borrowed 3D grid in the conventions' layout (first index fastest).
#[derive(Debug, Clone, Copy)]
pub struct Grid3<'a, T> {
    data: &'a [T],
    dims: [usize; 3],
}

impl<'a, T> Grid3<'a, T> {
    /// Wraps `data` of dimensions `dims`.
    ///
    /// # Panics
    /// If `data.len()` is not the product of `dims`, or a dimension is zero.
    #[must_use]
    pub fn new(data: &'a [T], dims: [usize; 3]) -> Self {
        assert!(
            !dims.contains(&0),
            "grid dimensions {dims:?} contain a zero"
        );
        assert_eq!(data.len(), dims[0] * dims[1] * dims[2], "grid data length");
        Self { data, dims }
    }

    /// The dimensions.
    #[must_use]
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The samples.
    #[must_use]
    pub fn data(&self) -> &'a [T] {
        self.data
    }
}

/// What a kernel tap beyond the grid's end on one axis reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Edge {
    /// Zero: the grid is embedded in zeros.
    Zero,
    /// The nearest edge sample (constant extension).
    Clamp,
    /// Periodic: index modulo the size (spectra of sampled data are periodic).
    Wrap,
}

/// Where and how to sample: a lattice of points on a plane, in grid index coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneSampling<T> {
    /// Grid coordinates of lattice point `(0, 0)`.
    pub origin: [f64; 3],
    /// Grid-coordinate step from column `a` to `a + 1`.
    pub step_u: [f64; 3],
    /// Grid-coordinate step from row `b` to `b + 1`.
    pub step_v: [f64; 3],
    /// `[columns, rows]` of the lattice.
    pub size: [usize; 2],
    /// Tap rule per axis.
    pub edges: [Edge; 3],
    /// Inclusive `[lo, hi]` box per axis (grid coordinates, after any Hermitian reflection); points
    /// outside it take `fill` and are not interpolated.
    pub domain: [[f64; 2]; 3],
    /// The value of points outside `domain`.
    pub fill: T,
    /// Conjugate symmetry about a centre `c`: the grid holds only points with `g[0] >= c[0]` of a
    /// function with `f(2c - g) = conj(f(g))` (the half spectrum of a real volume); points with
    /// `g[0] < c[0]` are read at `2c - g` and conjugated.
    pub hermitian_centre: Option<[f64; 3]>,
}

impl<T: Sample> PlaneSampling<T> {
    /// Grid coordinates of lattice point `(a, b)`.
    #[must_use]
    #[inline(always)]
    pub fn point(&self, a: usize, b: usize) -> [f64; 3] {
        let (a, b) = (a as f64, b as f64);
        [0, 1, 2].map(|k| self.origin[k] + a * self.step_u[k] + b * self.step_v[k])
    }

    /// Whether the stored point `g` lies in [`PlaneSampling::domain`] (inclusive); a NaN
    /// coordinate does not, so it takes the fill value.
    #[must_use]
    #[inline(always)]
    pub fn in_domain(&self, g: [f64; 3]) -> bool {
        g.iter()
            .zip(self.domain)
            .all(|(x, [lo, hi])| *x >= lo && *x <= hi)
    }

    /// Where the grid holds point `g`: `g` itself, or under Hermitian symmetry its reflection
    /// `2c - g` when `g` lies in the half that is not stored, with `true` (conjugate the value).
    #[must_use]
    #[inline(always)]
    pub fn stored_point(&self, g: [f64; 3]) -> ([f64; 3], bool) {
        match self.hermitian_centre {
            Some(c) if g[0] < c[0] => ([0, 1, 2].map(|k| 2.0 * c[k] - g[k]), true),
            _ => (g, false),
        }
    }
}

/// Fills `out` (row-major, `size[1]` rows of `size[0]` columns) with the grid resampled on `plane`,
/// by the AVX2 compilation of the loop when `simd` is given ([`Avx2::detect`]), else the portable
/// one: the same bits either way.
///
/// # Panics
/// If `out.len()` is not `size[0] * size[1]`.
pub fn resample_plane<T: Sample>(
    grid: &Grid3<'_, T>,
    kernel: &KernelSpec,
    plane: &PlaneSampling<T>,
    out: &mut [T],
    simd: Option<Avx2>,
) {
    struct Op<'g, 'o, T: Sample> {
        grid: &'g Grid3<'g, T>,
        plane: &'g PlaneSampling<T>,
        out: &'o mut [T],
        simd: Option<Avx2>,
    }
    impl<T: Sample> WithKernel for Op<'_, '_, T> {
        type Output = ();
        fn run<K: Kernel>(self, kernel: K) {
            resample_plane_with(self.grid, kernel, self.plane, self.out, self.simd);
        }
    }
    kernel.with(Op {
        grid,
        plane,
        out,
        simd,
    });
}

/// [`resample_plane`] for a concrete kernel type (one compiled loop per kernel).
///
/// # Panics
/// If `out.len()` is not `size[0] * size[1]`.
pub fn resample_plane_with<T: Sample, K: Kernel>(
    grid: &Grid3<'_, T>,
    kernel: K,
    plane: &PlaneSampling<T>,
    out: &mut [T],
    simd: Option<Avx2>,
) {
    let [m1, m2] = plane.size;
    assert_eq!(out.len(), m1 * m2, "output length must be the lattice size");
    if m1 == 0 {
        return;
    }
    let keep = |_: usize, _: usize, v: T| v;
    by_width(grid, &kernel, plane, out, simd, Value, &keep);
}

/// [`resample_plane`] with the derivative of the interpolant along `direction` (grid
/// coordinates, `sum_a direction[a] d/dg_a`) computed from the same taps, each point's value `v`
/// and derivative `d` combined by `finish(a, b, v, d)` into `out[a + size[0] b]` (points outside
/// the domain take `fill`, not combined). Under Hermitian symmetry a reflected point's derivative
/// is `-conj` of the stored point's, as the chain rule through `g -> 2c - g` gives. The values
/// are [`resample_plane`]'s bits; a second accumulator per line of taps costs far less than a
/// second pass, since the grid lines are read once.
///
/// This is the plane extraction of depth-cued Fourier projection: the depth-weighted volume's
/// spectrum is the derivative of the volume's along the viewing direction.
///
/// # Panics
/// If `out.len()` is not `size[0] * size[1]`.
pub fn resample_plane_jet<T: Sample, F: Fn(usize, usize, T, T) -> T + Sync>(
    grid: &Grid3<'_, T>,
    kernel: &KernelSpec,
    plane: &PlaneSampling<T>,
    direction: [f64; 3],
    finish: &F,
    out: &mut [T],
    simd: Option<Avx2>,
) {
    struct Op<'g, 'o, T: Sample, F> {
        grid: &'g Grid3<'g, T>,
        plane: &'g PlaneSampling<T>,
        dir: [f32; 3],
        finish: &'g F,
        out: &'o mut [T],
        simd: Option<Avx2>,
    }
    impl<T: Sample, F: Fn(usize, usize, T, T) -> T + Sync> WithKernel for Op<'_, '_, T, F> {
        type Output = ();
        fn run<K: Kernel>(self, kernel: K) {
            let [m1, m2] = self.plane.size;
            assert_eq!(
                self.out.len(),
                m1 * m2,
                "output length must be the lattice size"
            );
            if m1 == 0 {
                return;
            }
            let finish = |a: usize, b: usize, (v, d): (T, T)| (self.finish)(a, b, v, d);
            by_width(
                self.grid,
                &kernel,
                self.plane,
                self.out,
                self.simd,
                Jet { dir: self.dir },
                &finish,
            );
        }
    }
    kernel.with(Op {
        grid,
        plane,
        dir: direction.map(|x| x as f32),
        finish,
        out,
        simd,
    });
}

/// What resampling a plane reads of its grid: the kernel taps of nonzero weight summed over the
/// points inside the domain, and the distinct 64-byte cache lines and 4 KiB pages those taps fall
/// in, from the grid's real addresses. `lines * 64` is what the plane must bring from memory when
/// nothing of the grid is cached (a new angle through a large spectrum), against `taps *
/// size_of::<T>()` read from the caches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Footprint {
    /// Points interpolated (inside the domain).
    pub points: u64,
    /// Grid samples read, summed over the points (one per tap of nonzero weight).
    pub taps: u64,
    /// Distinct 64-byte cache lines of the grid read.
    pub lines: u64,
    /// Distinct 4 KiB pages of the grid read.
    pub pages: u64,
}

impl Footprint {
    /// Bytes of the distinct cache lines, `64 lines`.
    #[must_use]
    pub fn line_bytes(&self) -> u64 {
        self.lines * 64
    }

    /// Both footprints added, field by field: an upper bound of two planes' reads of one grid,
    /// since lines and pages they share count twice.
    #[must_use]
    pub fn plus(self, other: Self) -> Self {
        Self {
            points: self.points + other.points,
            taps: self.taps + other.taps,
            lines: self.lines + other.lines,
            pages: self.pages + other.pages,
        }
    }
}

/// The [`Footprint`] of [`resample_plane`] on `plane`: the same points, reflections, domain and
/// edge rules, the taps walked on the calling thread instead of summed (a few milliseconds for a
/// Fourier view's plane; for measuring what a view costs the memory system, not for rendering).
#[must_use]
pub fn plane_footprint<T: Sample>(
    grid: &Grid3<'_, T>,
    kernel: &KernelSpec,
    plane: &PlaneSampling<T>,
) -> Footprint {
    struct Op<'g, T: Sample> {
        grid: &'g Grid3<'g, T>,
        plane: &'g PlaneSampling<T>,
    }
    impl<T: Sample> WithKernel for Op<'_, T> {
        type Output = Footprint;
        fn run<K: Kernel>(self, kernel: K) -> Footprint {
            footprint_with(self.grid, &kernel, self.plane)
        }
    }
    kernel.with(Op { grid, plane })
}

fn footprint_with<T: Sample, K: Kernel>(
    grid: &Grid3<'_, T>,
    kernel: &K,
    plane: &PlaneSampling<T>,
) -> Footprint {
    let size = std::mem::size_of::<T>();
    let start = grid.data.as_ptr() as usize;
    let end = start + std::mem::size_of_val(grid.data);
    // One bit per cache line and per page spanned by the grid, indexed from the first.
    let words = |unit: usize| ((end - 1) / unit - start / unit + 1).div_ceil(64);
    let mut lines = vec![0u64; words(64)];
    let mut pages = vec![0u64; words(4096)];
    let mark = |set: &mut [u64], unit: usize, addr: usize| {
        let k = addr / unit - start / unit;
        set[k / 64] |= 1 << (k % 64);
    };
    let [n0, n1, n2] = grid.dims;
    let mut f = Footprint::default();
    for b in 0..plane.size[1] {
        for a in 0..plane.size[0] {
            let (g, _) = plane.stored_point(plane.point(a, b));
            if !plane.in_domain(g) {
                continue;
            }
            let t0 = axis_taps::<K, MAX_WIDTH>(kernel, g[0], n0, plane.edges[0]);
            let t1 = axis_taps::<K, MAX_WIDTH>(kernel, g[1], n1, plane.edges[1]);
            let t2 = axis_taps::<K, MAX_WIDTH>(kernel, g[2], n2, plane.edges[2]);
            f.points += 1;
            f.taps += (t0.len * t1.len * t2.len) as u64;
            for &i2 in &t2.idx[..t2.len] {
                for &i1 in &t1.idx[..t1.len] {
                    let row = n0 * (i1 + n1 * i2);
                    for &i0 in &t0.idx[..t0.len] {
                        let addr = start + (row + i0) * size;
                        mark(&mut lines, 64, addr);
                        mark(&mut pages, 4096, addr);
                    }
                }
            }
        }
    }
    let count = |set: &[u64]| set.iter().map(|w| u64::from(w.count_ones())).sum();
    f.lines = count(&lines);
    f.pages = count(&pages);
    f
}

/// One compiled loop per kernel width, so that the tap loops have constant trip counts.
fn by_width<T: Sample, K: Kernel, M: Mode<T>, F: Fn(usize, usize, M::Out) -> T + Sync>(
    grid: &Grid3<'_, T>,
    kernel: &K,
    plane: &PlaneSampling<T>,
    out: &mut [T],
    simd: Option<Avx2>,
    mode: M,
    finish: &F,
) {
    let args = (grid, kernel, plane, out, simd, mode, finish);
    match kernel.width() {
        1 => fill::<T, K, 1, M, F>(args),
        2 => fill::<T, K, 2, M, F>(args),
        3 => fill::<T, K, 3, M, F>(args),
        4 => fill::<T, K, 4, M, F>(args),
        5 => fill::<T, K, 5, M, F>(args),
        6 => fill::<T, K, 6, M, F>(args),
        7 => fill::<T, K, 7, M, F>(args),
        8 => fill::<T, K, 8, M, F>(args),
        9 => fill::<T, K, 9, M, F>(args),
        10 => fill::<T, K, 10, M, F>(args),
        11 => fill::<T, K, 11, M, F>(args),
        12 => fill::<T, K, 12, M, F>(args),
        13 => fill::<T, K, 13, M, F>(args),
        14 => fill::<T, K, 14, M, F>(args),
        15 => fill::<T, K, 15, M, F>(args),
        _ => fill::<T, K, MAX_WIDTH, M, F>(args),
    }
}

/// What [`by_width`] hands each compiled loop.
type FillArgs<'a, 'g, T, K, M, F> = (
    &'a Grid3<'g, T>,
    &'a K,
    &'a PlaneSampling<T>,
    &'a mut [T],
    Option<Avx2>,
    M,
    &'a F,
);

/// The parallel loop of [`resample_plane_with`] for kernels of width `W`.
fn fill<T: Sample, K: Kernel, const W: usize, M: Mode<T>, F>(
    (grid, kernel, plane, out, simd, mode, finish): FillArgs<'_, '_, T, K, M, F>,
) where
    F: Fn(usize, usize, M::Out) -> T + Sync,
{
    let m1 = plane.size[0];
    let band = |(band, rows): (usize, &mut [T])| match simd {
        Some(proof) => {
            let b0 = band * BAND_ROWS;
            wide::band_wide::<T, K, W, M, F>(grid, kernel, plane, b0, rows, proof, mode, finish);
        }
        None => fill_band::<T, K, W, _, M, F>(
            grid,
            kernel,
            plane,
            band * BAND_ROWS,
            rows,
            Portable,
            mode,
            finish,
        ),
    };
    // Bands of rows in parallel, each walked in tiles of columns: neighbouring lattice points read
    // overlapping kernel stencils, and a tile keeps the grid lines they share in cache (and their
    // pages in the TLB) where whole rows of a large lattice would evict them. A small lattice (the
    // unpaired Nyquist column of an FFP view) stays on this thread: waking the pool costs more.
    if out.len() <= SERIAL_POINTS {
        out.chunks_mut(m1 * BAND_ROWS).enumerate().for_each(band);
    } else {
        out.par_chunks_mut(m1 * BAND_ROWS)
            .enumerate()
            .for_each(band);
    }
}

/// Lattices of at most this many points are resampled on the calling thread (a few tens of
/// microseconds of work, the order of a thread pool's wake-up).
const SERIAL_POINTS: usize = 2048;

/// Rows `b0..` of the lattice into `rows` (whole rows of `size[0]` points), in cache tiles. Each
/// point's [`Plan`] is made [`PREFETCH_AHEAD`] points early and its grid lines prefetched then, so
/// that by its turn they are on their way; the plans wait in a small ring.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn fill_band<T: Sample, K: Kernel, const W: usize, E: TapEngine, M: Mode<T>, F>(
    grid: &Grid3<'_, T>,
    kernel: &K,
    plane: &PlaneSampling<T>,
    b0: usize,
    rows: &mut [T],
    engine: E,
    mode: M,
    finish: &F,
) where
    F: Fn(usize, usize, M::Out) -> T,
{
    let m1 = plane.size[0];
    let nrows = rows.len() / m1;
    let mut ring = [Plan::<M::Weights<W>>::Fill; RING];
    for a0 in (0..m1).step_by(TILE_COLUMNS) {
        let a1 = (a0 + TILE_COLUMNS).min(m1);
        for r in 0..nrows {
            let b = b0 + r;
            let row = &mut rows[r * m1..(r + 1) * m1];
            for a in a0..(a0 + PREFETCH_AHEAD).min(a1) {
                ring[a % RING] =
                    plan::<T, K, W, E, M>(grid, kernel, plane, plane.point(a, b), engine);
            }
            for (a, px) in row.iter_mut().enumerate().take(a1).skip(a0) {
                let ahead = a + PREFETCH_AHEAD;
                if ahead < a1 {
                    let p =
                        plan::<T, K, W, E, M>(grid, kernel, plane, plane.point(ahead, b), engine);
                    prefetch_plan::<T, W, _>(grid, &p);
                    ring[ahead % RING] = p;
                }
                *px = match execute::<T, K, W, E, M>(
                    grid,
                    kernel,
                    plane,
                    &ring[a % RING],
                    engine,
                    mode,
                ) {
                    Some(v) => finish(a, b, v),
                    None => plane.fill,
                };
            }
        }
    }
}

/// The same loop compiled a second time for the wider vector units most x86-64 CPUs have (AVX2),
/// chosen at run time. Only the instruction set differs: no fused multiply-add, no reassociation,
/// so both compilations produce bit-identical samples (tested).
mod wide {
    use super::{Grid3, Kernel, Mode, PlaneSampling, Sample, TapEngine, fill_band};
    use crate::simd::Avx2;

    /// [`fill_band`] with AVX2 enabled, which `proof` allows.
    #[inline]
    #[allow(unsafe_code, clippy::too_many_arguments)]
    pub(super) fn band_wide<T: Sample, K: Kernel, const W: usize, M: Mode<T>, F>(
        grid: &Grid3<'_, T>,
        kernel: &K,
        plane: &PlaneSampling<T>,
        b0: usize,
        rows: &mut [T],
        proof: Avx2,
        mode: M,
        finish: &F,
    ) where
        F: Fn(usize, usize, M::Out) -> T,
    {
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2")]
            #[allow(clippy::too_many_arguments)]
            fn band_avx2<T: Sample, K: Kernel, const W: usize, M: Mode<T>, F>(
                grid: &Grid3<'_, T>,
                kernel: &K,
                plane: &PlaneSampling<T>,
                b0: usize,
                rows: &mut [T],
                proof: Avx2,
                mode: M,
                finish: &F,
            ) where
                F: Fn(usize, usize, M::Out) -> T,
            {
                fill_band::<T, K, W, _, M, F>(grid, kernel, plane, b0, rows, proof, mode, finish);
            }
            // SAFETY: the CPU supports AVX2: `proof` exists only where `Avx2::detect` found it.
            unsafe {
                band_avx2::<T, K, W, M, F>(grid, kernel, plane, b0, rows, proof, mode, finish);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = proof;
            fill_band::<T, K, W, _, M, F>(
                grid,
                kernel,
                plane,
                b0,
                rows,
                super::Portable,
                mode,
                finish,
            );
        }
    }

    /// The AVX2 engine: an [`Avx2`] proof, which only [`Avx2::detect`] makes.
    #[cfg(target_arch = "x86_64")]
    impl TapEngine for Avx2 {
        /// [`super::interior_taps`] with each chunk of a line in one AVX2 register: the same
        /// multiplies and adds lane by lane in the same order (no fused multiply-add), so the same
        /// bits. Written with intrinsics because the compiler, left to itself, splits the portable
        /// loop into 2-lane pieces (one complex tap each). Not a `#[target_feature]` function, which
        /// could not be inlined here: it is inlined into `band_avx2`, whose AVX2 the intrinsics
        /// then share.
        #[inline(always)]
        #[allow(unsafe_code)]
        fn interior<T: Sample, const W: usize>(
            self,
            grid: &Grid3<'_, T>,
            base: usize,
            w: &[[f32; W]; 3],
        ) -> T {
            use super::{CHUNK, MAX_LINE_LANES, line_chunks, sum_axis0};
            use std::arch::x86_64::{
                _mm256_add_ps, _mm256_loadu_ps, _mm256_mul_ps, _mm256_set1_ps, _mm256_setzero_ps,
            };
            let [n0, n1, _] = grid.dims;
            let (row, slab_stride) = (T::LANES * n0, T::LANES * n0 * n1);
            let chunks = line_chunks(T::LANES * W);
            let data = T::lanes(grid.data);
            // One bounds check for the whole stencil (the one `interior_plan` made) instead of
            // one per line, which cost more than the line's arithmetic.
            let end = T::LANES * base + (W - 1) * (slab_stride + row) + chunks * CHUNK;
            assert!(end <= data.len(), "interior stencil past the grid");
            let mut col = [[0.0f32; CHUNK]; MAX_LINE_LANES / CHUNK];
            for (c, out) in col.iter_mut().enumerate().take(chunks) {
                let mut at_slab = T::LANES * base + c * CHUNK;
                // SAFETY (the intrinsics below): an `Avx2` exists only where AVX2 was
                // detected on this CPU.
                let mut acc = unsafe { _mm256_setzero_ps() };
                for &wz in &w[2] {
                    let mut slab = unsafe { _mm256_setzero_ps() };
                    let mut at = at_slab;
                    for &wy in &w[1] {
                        // SAFETY: AVX2 as above; `at + CHUNK <= end <= data.len()` (asserted), so
                        // the unaligned load reads only `data`.
                        slab = unsafe {
                            let v = _mm256_loadu_ps(data.as_ptr().add(at));
                            _mm256_add_ps(slab, _mm256_mul_ps(v, _mm256_set1_ps(wy)))
                        };
                        at += row;
                    }
                    acc = unsafe { _mm256_add_ps(acc, _mm256_mul_ps(slab, _mm256_set1_ps(wz))) };
                    at_slab += slab_stride;
                }
                *out = bytemuck::cast(acc);
            }
            sum_axis0::<T, W>(&col, &w[0])
        }

        #[inline(always)]
        fn weights3<K: Kernel, const W: usize>(
            self,
            kernel: &K,
            g: [f64; 3],
            out: &mut [[f32; W]; 3],
        ) -> [i64; 3] {
            kernel.weights3_exact_avx2::<W>(g, out, self)
        }

        /// [`super::interior_jet_taps`] in AVX2 registers, operation for operation.
        #[inline(always)]
        #[allow(unsafe_code)]
        fn interior_jet<T: Sample, const W: usize>(
            self,
            grid: &Grid3<'_, T>,
            base: usize,
            w: &[[f32; W]; 3],
            dw: &[[f32; W]; 3],
            dir: [f32; 3],
        ) -> (T, T) {
            use super::{CHUNK, MAX_LINE_LANES, jet_axis0_avx2, line_chunks};
            use std::arch::x86_64::{
                __m128, __m256, _mm_add_ps, _mm_mul_ps, _mm_set1_ps, _mm256_add_ps,
                _mm256_broadcast_ps, _mm256_castps256_ps128, _mm256_extractf128_ps,
                _mm256_loadu_ps, _mm256_mul_ps, _mm256_set_m128, _mm256_set1_ps, _mm256_setzero_ps,
            };
            let [n0, n1, _] = grid.dims;
            let (row, slab_stride) = (T::LANES * n0, T::LANES * n0 * n1);
            let chunks = line_chunks(T::LANES * W);
            let data = T::lanes(grid.data);
            let end = T::LANES * base + (W - 1) * (slab_stride + row) + chunks * CHUNK;
            assert!(end <= data.len(), "interior stencil past the grid");
            let mut col = [[0.0f32; CHUNK]; MAX_LINE_LANES / CHUNK];
            let mut dcol = [[0.0f32; CHUNK]; MAX_LINE_LANES / CHUNK];
            // A last chunk of at most half a register's lanes (w = 5 and 6 of complex taps, whose
            // lines end 2 and 4 lanes into their second chunk) takes one pass: see below.
            let tail = T::LANES * W - (chunks - 1) * CHUNK;
            let full = if tail <= CHUNK / 2 {
                chunks - 1
            } else {
                chunks
            };
            for c in 0..full {
                // Two passes over the chunk's lines: the value with axis 2's derivative, then axis
                // 1's derivative, each accumulator updated in the portable twin's order (so the same
                // bits). One pass holding both needs more registers than there are, and the
                // compiler then spills every loaded line to the stack; the second pass reloads them
                // from L1 instead.
                let start = T::LANES * base + c * CHUNK;
                // SAFETY (the intrinsics below): an `Avx2` exists only where AVX2 was
                // detected on this CPU.
                let (mut acc, mut acc1, mut acc2) = unsafe {
                    (
                        _mm256_setzero_ps(),
                        _mm256_setzero_ps(),
                        _mm256_setzero_ps(),
                    )
                };
                let mut at_slab = start;
                for (&wz, &dz) in w[2].iter().zip(&dw[2]) {
                    let mut slab = unsafe { _mm256_setzero_ps() };
                    let mut at = at_slab;
                    for &wy in &w[1] {
                        // SAFETY: AVX2 as above; `at + CHUNK <= end <= data.len()` (asserted).
                        unsafe {
                            let v = _mm256_loadu_ps(data.as_ptr().add(at));
                            slab = _mm256_add_ps(slab, _mm256_mul_ps(v, _mm256_set1_ps(wy)));
                        }
                        at += row;
                    }
                    unsafe {
                        acc = _mm256_add_ps(acc, _mm256_mul_ps(slab, _mm256_set1_ps(wz)));
                        acc2 = _mm256_add_ps(acc2, _mm256_mul_ps(slab, _mm256_set1_ps(dz)));
                    }
                    at_slab += slab_stride;
                }
                // Opaque to the compiler, which would otherwise see the same addresses, keep the
                // first pass's loads for the second and spill them after all.
                let mut at_slab = std::hint::black_box(start);
                for &wz in &w[2] {
                    let mut dslab = unsafe { _mm256_setzero_ps() };
                    let mut at = at_slab;
                    for &dy in &dw[1] {
                        // SAFETY: AVX2 as above; `at + CHUNK <= end <= data.len()` (asserted).
                        unsafe {
                            let v = _mm256_loadu_ps(data.as_ptr().add(at));
                            dslab = _mm256_add_ps(dslab, _mm256_mul_ps(v, _mm256_set1_ps(dy)));
                        }
                        at += row;
                    }
                    unsafe {
                        acc1 = _mm256_add_ps(acc1, _mm256_mul_ps(dslab, _mm256_set1_ps(wz)));
                    }
                    at_slab += slab_stride;
                }
                col[c] = bytemuck::cast(acc);
                dcol[c] = bytemuck::cast(unsafe {
                    _mm256_add_ps(
                        _mm256_mul_ps(acc1, _mm256_set1_ps(dir[1])),
                        _mm256_mul_ps(acc2, _mm256_set1_ps(dir[2])),
                    )
                });
            }
            if full < chunks {
                // The short last chunk: its 4 lanes loaded into both halves of a register, the
                // low half summed with axis 1's weights (the first pass's `slab`), the high half
                // with its derivative weights (the second pass's `dslab`), so one pass over the
                // lines does both; then the low half of `acc` is the value's partial sums, its
                // high half `acc1`'s, and the low half of `acc2` `acc2`'s. Lane by lane the
                // operations and their order are the two passes', so the same bits.
                let start = T::LANES * base + full * CHUNK;
                // Axis 1's weights and derivative weights side by side, made once per point (made
                // per line they cost more instructions than the line's arithmetic).
                // SAFETY (the intrinsics below): AVX2 as above.
                let wyd: [__m256; W] = std::array::from_fn(|j| unsafe {
                    _mm256_set_m128(_mm_set1_ps(dw[1][j]), _mm_set1_ps(w[1][j]))
                });
                let (mut acc, mut acc2) = unsafe { (_mm256_setzero_ps(), _mm256_setzero_ps()) };
                let mut at_slab = start;
                for (&wz, &dz) in w[2].iter().zip(&dw[2]) {
                    let mut slab = unsafe { _mm256_setzero_ps() };
                    let mut at = at_slab;
                    for wv in &wyd {
                        // SAFETY: AVX2 as above; `at + 4 <= at + CHUNK <= end <= data.len()`
                        // (asserted), so the unaligned 4-lane read stays in `data`; the value
                        // read is a local, so the broadcast's reference is aligned.
                        unsafe {
                            let half: __m128 =
                                std::ptr::read_unaligned(data.as_ptr().add(at).cast::<__m128>());
                            let v = _mm256_broadcast_ps(&half);
                            slab = _mm256_add_ps(slab, _mm256_mul_ps(v, *wv));
                        }
                        at += row;
                    }
                    unsafe {
                        acc = _mm256_add_ps(acc, _mm256_mul_ps(slab, _mm256_set1_ps(wz)));
                        acc2 = _mm256_add_ps(acc2, _mm256_mul_ps(slab, _mm256_set1_ps(dz)));
                    }
                    at_slab += slab_stride;
                }
                let (value, d) = unsafe {
                    let d1 = _mm256_extractf128_ps::<1>(acc);
                    let d2 = _mm256_castps256_ps128(acc2);
                    (
                        _mm256_castps256_ps128(acc),
                        _mm_add_ps(
                            _mm_mul_ps(d1, _mm_set1_ps(dir[1])),
                            _mm_mul_ps(d2, _mm_set1_ps(dir[2])),
                        ),
                    )
                };
                let value: [f32; 4] = bytemuck::cast(value);
                let d: [f32; 4] = bytemuck::cast(d);
                col[full][..4].copy_from_slice(&value);
                dcol[full][..4].copy_from_slice(&d);
            }
            jet_axis0_avx2::<T, W>(&col, &dcol, &w[0], &dw[0], dir[0])
        }

        #[inline(always)]
        fn jet_weights3<K: Kernel, const W: usize>(
            self,
            kernel: &K,
            g: [f64; 3],
            out: &mut [[f32; W]; 3],
            dout: &mut [[f32; W]; 3],
        ) -> [i64; 3] {
            kernel.jet_weights3_exact_avx2::<W>(g, out, dout, self)
        }
    }
}

/// [`jet_axis0`] of complex taps with AVX2: per tap `j` one register holds the tap's value partial
/// sums and derivative partial sums twice, `[col_j, dcol_j | col_j, dcol_j]`, against
/// `[w0_j x 4 | dw0_j x 4]`, so one multiply and one add update the three sums that
/// [`jet_axis0`] keeps in six scalar accumulators (its lanes `0..2`: `col` against `w0`, the
/// value; `2..4`: `dcol` against `w0`; `4..6`: `col` against `dw0`). Lane by lane the same
/// operations in the same order, so the same bits; other sample types take [`jet_axis0`].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(unsafe_code)]
fn jet_axis0_avx2<T: Sample, const W: usize>(
    col: &[[f32; CHUNK]; MAX_LINE_LANES / CHUNK],
    dcol: &[[f32; CHUNK]; MAX_LINE_LANES / CHUNK],
    w0: &[f32; W],
    dw0: &[f32; W],
    dir0: f32,
) -> (T, T) {
    use std::arch::x86_64::{
        _mm_castpd_ps, _mm_set_pd, _mm_set1_ps, _mm256_add_ps, _mm256_mul_ps, _mm256_set_m128,
        _mm256_setzero_ps,
    };
    if T::LANES != 2 {
        return jet_axis0::<T, W>(col, dcol, w0, dw0, dir0);
    }
    let (c, dc) = (col.as_flattened(), dcol.as_flattened());
    // Tap `j`'s two lanes as one 64-bit word (read unaligned: the arrays are f32-aligned).
    let word = |lanes: &[f32], j: usize| -> f64 {
        let pair = &lanes[2 * j..2 * j + 2];
        // SAFETY: `pair` is 8 readable bytes; `read_unaligned` asks no alignment.
        unsafe { std::ptr::read_unaligned(pair.as_ptr().cast::<f64>()) }
    };
    // SAFETY (the intrinsics): callers run under the AVX2 engine, which exists only where
    // AVX2 was detected on this CPU.
    let mut acc = unsafe { _mm256_setzero_ps() };
    for j in 0..W {
        unsafe {
            let pair = _mm_castpd_ps(_mm_set_pd(word(dc, j), word(c, j)));
            let weights = _mm256_set_m128(_mm_set1_ps(dw0[j]), _mm_set1_ps(w0[j]));
            acc = _mm256_add_ps(acc, _mm256_mul_ps(_mm256_set_m128(pair, pair), weights));
        }
    }
    let lanes: [f32; 8] = bytemuck::cast(acc);
    let v = T::from_lanes(&lanes[0..2]);
    let d = T::from_lanes(&lanes[4..6]) * dir0 + T::from_lanes(&lanes[2..4]);
    (v, d)
}

/// How a band computes an interior point's weights and sums its taps: [`Portable`], or in AVX2
/// registers (a [`crate::simd::Avx2`]). Both give the same bits.
trait TapEngine: Copy {
    /// The value of the interior point whose first tap is `base`, with weights `w` per axis.
    fn interior<T: Sample, const W: usize>(
        self,
        grid: &Grid3<'_, T>,
        base: usize,
        w: &[[f32; W]; 3],
    ) -> T;

    /// [`Kernel::weights3_exact`], in this engine's registers.
    fn weights3<K: Kernel, const W: usize>(
        self,
        kernel: &K,
        g: [f64; 3],
        out: &mut [[f32; W]; 3],
    ) -> [i64; 3];

    /// The value and the derivative along `dir` of an interior point, with derivative weights
    /// `dw` beside the weights `w` ([`interior_jet_taps`]).
    fn interior_jet<T: Sample, const W: usize>(
        self,
        grid: &Grid3<'_, T>,
        base: usize,
        w: &[[f32; W]; 3],
        dw: &[[f32; W]; 3],
        dir: [f32; 3],
    ) -> (T, T);

    /// [`Kernel::jet_weights3_exact`], in this engine's registers.
    fn jet_weights3<K: Kernel, const W: usize>(
        self,
        kernel: &K,
        g: [f64; 3],
        out: &mut [[f32; W]; 3],
        dout: &mut [[f32; W]; 3],
    ) -> [i64; 3];
}

/// [`interior_taps`] and [`Kernel::weights3_exact`] as the compiler vectorizes them.
#[derive(Clone, Copy)]
struct Portable;

impl TapEngine for Portable {
    #[inline(always)]
    fn interior<T: Sample, const W: usize>(
        self,
        grid: &Grid3<'_, T>,
        base: usize,
        w: &[[f32; W]; 3],
    ) -> T {
        interior_taps::<T, W>(grid, base, w)
    }

    #[inline(always)]
    fn weights3<K: Kernel, const W: usize>(
        self,
        kernel: &K,
        g: [f64; 3],
        out: &mut [[f32; W]; 3],
    ) -> [i64; 3] {
        kernel.weights3_exact::<W>(g, out)
    }

    #[inline(always)]
    fn interior_jet<T: Sample, const W: usize>(
        self,
        grid: &Grid3<'_, T>,
        base: usize,
        w: &[[f32; W]; 3],
        dw: &[[f32; W]; 3],
        dir: [f32; 3],
    ) -> (T, T) {
        interior_jet_taps::<T, W>(grid, base, w, dw, dir)
    }

    #[inline(always)]
    fn jet_weights3<K: Kernel, const W: usize>(
        self,
        kernel: &K,
        g: [f64; 3],
        out: &mut [[f32; W]; 3],
        dout: &mut [[f32; W]; 3],
    ) -> [i64; 3] {
        kernel.jet_weights3_exact::<W>(g, out, dout)
    }
}

/// What the band loop computes at each point: its value ([`Value`]), or its value and a
/// directional derivative ([`Jet`]). The loop, its tiles, prefetching and edge rules are the same
/// code for both.
trait Mode<T: Sample>: Copy + Send + Sync {
    /// A point's weights, computed when it is planned.
    type Weights<const W: usize>: Copy;
    /// What a point yields before the caller's `finish`.
    type Out: Copy;

    /// The weights of the point at `g` and the first taps.
    fn weights<K: Kernel, E: TapEngine, const W: usize>(
        engine: E,
        kernel: &K,
        g: [f64; 3],
    ) -> (Self::Weights<W>, [i64; 3]);

    /// The value weights among them (the interior test and prefetching look at these).
    fn values<const W: usize>(w: &Self::Weights<W>) -> &[[f32; W]; 3];

    /// An interior point from its first tap and weights.
    fn interior<E: TapEngine, const W: usize>(
        self,
        engine: E,
        grid: &Grid3<'_, T>,
        base: usize,
        w: &Self::Weights<W>,
    ) -> Self::Out;

    /// Any other point, by per-axis tap lists.
    fn general<K: Kernel, const W: usize>(
        self,
        grid: &Grid3<'_, T>,
        kernel: &K,
        edges: [Edge; 3],
        g: [f64; 3],
    ) -> Self::Out;

    /// A point read at its Hermitian reflection.
    fn reflect(out: Self::Out) -> Self::Out;
}

/// The interpolant's value.
#[derive(Clone, Copy)]
struct Value;

impl<T: Sample> Mode<T> for Value {
    type Weights<const W: usize> = [[f32; W]; 3];
    type Out = T;

    #[inline(always)]
    fn weights<K: Kernel, E: TapEngine, const W: usize>(
        engine: E,
        kernel: &K,
        g: [f64; 3],
    ) -> ([[f32; W]; 3], [i64; 3]) {
        let mut w = [[0.0f32; W]; 3];
        let s = engine.weights3::<K, W>(kernel, g, &mut w);
        (w, s)
    }

    #[inline(always)]
    fn values<const W: usize>(w: &[[f32; W]; 3]) -> &[[f32; W]; 3] {
        w
    }

    #[inline(always)]
    fn interior<E: TapEngine, const W: usize>(
        self,
        engine: E,
        grid: &Grid3<'_, T>,
        base: usize,
        w: &[[f32; W]; 3],
    ) -> T {
        engine.interior::<T, W>(grid, base, w)
    }

    #[inline(always)]
    fn general<K: Kernel, const W: usize>(
        self,
        grid: &Grid3<'_, T>,
        kernel: &K,
        edges: [Edge; 3],
        g: [f64; 3],
    ) -> T {
        interpolate_general::<T, K, W>(grid, kernel, edges, g)
    }

    #[inline(always)]
    fn reflect(v: T) -> T {
        v.conj()
    }
}

/// The interpolant's value and its derivative along `dir` (grid coordinates).
#[derive(Clone, Copy)]
struct Jet {
    dir: [f32; 3],
}

impl<T: Sample> Mode<T> for Jet {
    type Weights<const W: usize> = [[[f32; W]; 3]; 2];
    type Out = (T, T);

    #[inline(always)]
    fn weights<K: Kernel, E: TapEngine, const W: usize>(
        engine: E,
        kernel: &K,
        g: [f64; 3],
    ) -> ([[[f32; W]; 3]; 2], [i64; 3]) {
        let (mut w, mut dw) = ([[0.0f32; W]; 3], [[0.0f32; W]; 3]);
        let s = engine.jet_weights3::<K, W>(kernel, g, &mut w, &mut dw);
        ([w, dw], s)
    }

    #[inline(always)]
    fn values<const W: usize>(w: &[[[f32; W]; 3]; 2]) -> &[[f32; W]; 3] {
        &w[0]
    }

    #[inline(always)]
    fn interior<E: TapEngine, const W: usize>(
        self,
        engine: E,
        grid: &Grid3<'_, T>,
        base: usize,
        w: &[[[f32; W]; 3]; 2],
    ) -> (T, T) {
        engine.interior_jet::<T, W>(grid, base, &w[0], &w[1], self.dir)
    }

    #[inline(always)]
    fn general<K: Kernel, const W: usize>(
        self,
        grid: &Grid3<'_, T>,
        kernel: &K,
        edges: [Edge; 3],
        g: [f64; 3],
    ) -> (T, T) {
        interpolate_general_jet::<T, K, W>(grid, kernel, edges, g, self.dir)
    }

    #[inline(always)]
    fn reflect((v, d): (T, T)) -> (T, T) {
        // d/dg conj(f(2c - g)) = -conj(f'(2c - g)).
        (v.conj(), d.conj() * -1.0)
    }
}

/// How many points ahead [`fill_band`] plans a point and asks the memory system for its grid lines.
const PREFETCH_AHEAD: usize = 3;
/// Plans waiting in [`fill_band`]'s ring: the point being computed and those ahead of it.
const RING: usize = PREFETCH_AHEAD + 1;

/// Prefetches the cache lines of each of the `W x W` grid lines an interior plan reads. A hint:
/// it changes no value, and a wrong guess costs a wasted line.
#[inline(always)]
fn prefetch_plan<T: Sample, const W: usize, Wt>(grid: &Grid3<'_, T>, plan: &Plan<Wt>) {
    if let Plan::Interior { base, .. } = *plan {
        let [n0, n1, _] = grid.dims;
        // A sample every cache line along the line, and its last: a line of taps that straddles
        // a cache line's end would otherwise miss on the next (at a new angle, a fifth of a
        // Fourier view's gather).
        let step = (64 / std::mem::size_of::<T>()).max(1);
        for j2 in 0..W {
            for j1 in 0..W {
                let first = base + n0 * (j1 + n1 * j2);
                let mut o = 0;
                while o + 1 < W {
                    prefetch(grid.data, first + o);
                    o += step;
                }
                prefetch(grid.data, first + W - 1);
            }
        }
    }
}

/// Rows per parallel task of [`resample_plane_with`].
const BAND_ROWS: usize = 8;
/// Columns per cache tile of [`resample_plane_with`].
const TILE_COLUMNS: usize = 32;

/// What one lattice point needs, worked out ahead of its taps (symmetry, domain, weights, first
/// tap), so that its grid lines can be prefetched a few points early without working it out twice.
#[derive(Clone, Copy)]
enum Plan<Wt> {
    /// Outside the domain: the fill value.
    Fill,
    /// All `W` taps inside the grid on every axis (after wrapping) and none of zero weight at either
    /// end: the index of the first tap and the weights per axis (the mode's).
    Interior { base: usize, w: Wt, conjugate: bool },
    /// Every other case (edges, zero weights, narrower kernels), by tap lists at the stored point.
    General { g: [f64; 3], conjugate: bool },
}

/// The [`Plan`] of the point at grid coordinates `g`.
#[inline(always)]
fn plan<T: Sample, K: Kernel, const W: usize, E: TapEngine, M: Mode<T>>(
    grid: &Grid3<'_, T>,
    kernel: &K,
    plane: &PlaneSampling<T>,
    g: [f64; 3],
    engine: E,
) -> Plan<M::Weights<W>> {
    let (g, conjugate) = plane.stored_point(g);
    if !plane.in_domain(g) {
        return Plan::Fill;
    }
    match interior_plan::<T, K, W, E, M>(grid, kernel, plane.edges, g, engine) {
        Some((base, w)) => Plan::Interior { base, w, conjugate },
        None => Plan::General { g, conjugate },
    }
}

/// The value of a point from its [`Plan`] (`None`: the fill value).
#[inline(always)]
fn execute<T: Sample, K: Kernel, const W: usize, E: TapEngine, M: Mode<T>>(
    grid: &Grid3<'_, T>,
    kernel: &K,
    plane: &PlaneSampling<T>,
    plan: &Plan<M::Weights<W>>,
    engine: E,
    mode: M,
) -> Option<M::Out> {
    let (v, conjugate) = match *plan {
        Plan::Fill => return None,
        Plan::Interior {
            base,
            ref w,
            conjugate,
        } => (mode.interior::<E, W>(engine, grid, base, w), conjugate),
        Plan::General { g, conjugate } => (
            mode.general::<K, W>(grid, kernel, plane.edges, g),
            conjugate,
        ),
    };
    Some(if conjugate { M::reflect(v) } else { v })
}

/// Taps of one axis after the edge rule: indices with nonzero weight, in increasing tap order.
/// `full` means all `W` taps, contiguous from `idx[0]`: the constant-trip-count fast path.
struct AxisTaps<const W: usize> {
    idx: [usize; W],
    w: [f32; W],
    len: usize,
    contiguous: bool,
    full: bool,
}

#[inline(always)]
fn axis_taps<K: Kernel, const W: usize>(kernel: &K, x: f64, n: usize, edge: Edge) -> AxisTaps<W> {
    let mut raw = [0.0f32; MAX_WIDTH];
    let start = kernel.weights(x, &mut raw);
    axis_taps_of::<W>(&raw, start, kernel.width(), n, edge)
}

/// [`axis_taps`] from the kernel's raw weights `raw[..width]` (values or derivatives) of the taps
/// from `start`.
#[inline(always)]
fn axis_taps_of<const W: usize>(
    raw: &[f32; MAX_WIDTH],
    start: i64,
    width: usize,
    n: usize,
    edge: Edge,
) -> AxisTaps<W> {
    let mut t = AxisTaps {
        idx: [0; W],
        w: [0.0; W],
        len: 0,
        contiguous: true,
        full: false,
    };
    let n_i = n as i64;
    let w = width.min(W);
    // A periodic axis read where the taps do not straddle its seam is an interior read of the
    // wrapped period: the same taps in the same order.
    if let Some(first) = interior_start(start, w, n, edge) {
        // Interior: no edge rule applies. The kernels' zero weights can only be leading or trailing
        // taps (exact grid hits of the interpolating kernels), so trimming the ends drops them all.
        let (mut lo, mut hi) = (0, w);
        while lo < hi && raw[lo] == 0.0 {
            lo += 1;
        }
        while hi > lo && raw[hi - 1] == 0.0 {
            hi -= 1;
        }
        let first = first + lo;
        t.len = hi - lo;
        t.full = t.len == W;
        for j in 0..t.len {
            t.idx[j] = first + j;
            t.w[j] = raw[lo + j];
        }
        return t;
    }
    for (j, &wj) in raw.iter().enumerate().take(w) {
        // Zero weights are dropped so that a tap of weight 0 cannot turn a NaN voxel into a NaN pixel,
        // and so that exact grid hits cost one tap.
        if wj == 0.0 {
            continue;
        }
        let i = start + j as i64;
        let idx = match edge {
            Edge::Zero => {
                if i < 0 || i >= n_i {
                    continue;
                }
                i as usize
            }
            Edge::Clamp => i.clamp(0, n_i - 1) as usize,
            Edge::Wrap => i.rem_euclid(n_i) as usize,
        };
        if t.len > 0 && t.idx[t.len - 1] == idx {
            // Clamped taps fold onto the edge sample.
            t.w[t.len - 1] += wj;
            continue;
        }
        if t.len > 0 && t.idx[t.len - 1] + 1 != idx {
            t.contiguous = false;
        }
        t.idx[t.len] = idx;
        t.w[t.len] = wj;
        t.len += 1;
    }
    t
}

/// The first tap of a run of `w` taps from `start` that needs no edge rule on an axis of `n`
/// samples: `start` itself inside the grid, or on a periodic axis the wrapped start when the run
/// does not straddle the seam (the negative frequencies of a spectrum in FFT order).
#[inline(always)]
fn interior_start(start: i64, w: usize, n: usize, edge: Edge) -> Option<usize> {
    let (n, w) = (n as i64, w as i64);
    let start = if edge == Edge::Wrap && (start < 0 || start + w > n) {
        if (-n..0).contains(&start) {
            start + n
        } else if (n..2 * n).contains(&start) {
            start - n
        } else {
            start.rem_euclid(n)
        }
    } else {
        start
    };
    (start >= 0 && start + w <= n).then_some(start as usize)
}

/// The first tap and the weights of `g` when the kernel has exactly `W` taps, all inside the grid
/// on every axis (after wrapping) and none of zero weight at either end; `None` sends every other
/// case to [`interpolate_general`]. The weights are the ones the general path computes.
#[inline(always)]
fn interior_plan<T: Sample, K: Kernel, const W: usize, E: TapEngine, M: Mode<T>>(
    grid: &Grid3<'_, T>,
    kernel: &K,
    edges: [Edge; 3],
    g: [f64; 3],
    engine: E,
) -> Option<(usize, M::Weights<W>)> {
    if kernel.width() != W {
        return None;
    }
    let [n0, n1, n2] = grid.dims;
    let (w, s) = M::weights::<K, E, W>(engine, kernel, g);
    if M::values(&w).iter().any(|w| w[0] == 0.0 || w[W - 1] == 0.0) {
        return None;
    }
    let s0 = interior_start(s[0], W, n0, edges[0])?;
    let s1 = interior_start(s[1], W, n1, edges[1])?;
    let s2 = interior_start(s[2], W, n2, edges[2])?;
    let base = s0 + n0 * (s1 + n1 * s2);
    // The last line's vector chunks may read up to one chunk past its end (see `interior_taps`).
    let last =
        T::LANES * (base + n0 * ((W - 1) + n1 * (W - 1))) + line_chunks(T::LANES * W) * CHUNK;
    (last <= T::LANES * grid.data.len()).then_some((base, w))
}

/// `f32` lanes per vector chunk of [`interior_taps`]: one AVX2 register (two SSE registers).
const CHUNK: usize = 8;

/// Vector chunks covering `lanes` lanes of a line of taps.
#[inline(always)]
const fn line_chunks(lanes: usize) -> usize {
    lanes.div_ceil(CHUNK)
}

/// The taps of an interior point: axes 2 and 1 first, whole lines at a time, as partial sums per
/// tap of the contiguous axis 0 updated [`CHUNK`] lanes at a time (a line of 4 complex taps is one
/// AVX2 register; lanes past the line's end are computed and never used), then axis 0's weights
/// once. Lane by lane these are the operations of complex arithmetic in the order of
/// [`interpolate_general`], so the same bits.
#[inline(always)]
fn interior_taps<T: Sample, const W: usize>(
    grid: &Grid3<'_, T>,
    base: usize,
    w: &[[f32; W]; 3],
) -> T {
    let [n0, n1, _] = grid.dims;
    let chunks = line_chunks(T::LANES * W);
    let data = T::lanes(grid.data);
    let mut col = [[0.0f32; CHUNK]; MAX_LINE_LANES / CHUNK];
    // Chunk by chunk, as the AVX2 engine does; every lane sums its taps in the same order.
    for (c, col) in col.iter_mut().enumerate().take(chunks) {
        let start = T::LANES * base + c * CHUNK;
        for (j2, &wz) in w[2].iter().enumerate() {
            let mut slab = [0.0f32; CHUNK];
            for (j1, &wy) in w[1].iter().enumerate() {
                let at = start + T::LANES * n0 * (j1 + n1 * j2);
                // A range CHUNK long is a [f32; CHUNK]: the conversion cannot fail.
                #[allow(clippy::expect_used)]
                let v: &[f32; CHUNK] = data[at..at + CHUNK].try_into().expect("a CHUNK-long range");
                for (p, &v) in slab.iter_mut().zip(v) {
                    *p += v * wy;
                }
            }
            for (c, &p) in col.iter_mut().zip(&slab) {
                *c += p * wz;
            }
        }
    }
    sum_axis0::<T, W>(&col, &w[0])
}

/// The last step of [`interior_taps`]: the partial sums per tap of axis 0 (as lanes) times that
/// axis's weights.
#[inline(always)]
fn sum_axis0<T: Sample, const W: usize>(
    col: &[[f32; CHUNK]; MAX_LINE_LANES / CHUNK],
    w0: &[f32; W],
) -> T {
    let col = col.as_flattened();
    let mut acc = [0.0f32; 2];
    for (line, &wx) in col[..T::LANES * W].chunks_exact(T::LANES).zip(w0) {
        for (a, &c) in acc.iter_mut().zip(line) {
            *a += c * wx;
        }
    }
    T::from_lanes(&acc)
}

/// [`interior_taps`] with the derivative along `dir`: partial sums per line with the derivative
/// weights of axis 1 (a second pass over the lines, which the first brought into L1), and per slab
/// with those of axis 2; axis 0's derivative weights enter at the end ([`jet_axis0`]). The value
/// is [`interior_taps`]' bits.
#[inline(always)]
fn interior_jet_taps<T: Sample, const W: usize>(
    grid: &Grid3<'_, T>,
    base: usize,
    w: &[[f32; W]; 3],
    dw: &[[f32; W]; 3],
    dir: [f32; 3],
) -> (T, T) {
    let [n0, n1, _] = grid.dims;
    let chunks = line_chunks(T::LANES * W);
    let data = T::lanes(grid.data);
    let line = |at: usize| -> &[f32; CHUNK] {
        // A range CHUNK long is a [f32; CHUNK]: the conversion cannot fail.
        #[allow(clippy::expect_used)]
        data[at..at + CHUNK].try_into().expect("a CHUNK-long range")
    };
    let mut col = [[0.0f32; CHUNK]; MAX_LINE_LANES / CHUNK];
    let mut dcol = [[0.0f32; CHUNK]; MAX_LINE_LANES / CHUNK];
    for (c, (col, dcol)) in col.iter_mut().zip(dcol.iter_mut()).enumerate().take(chunks) {
        let start = T::LANES * base + c * CHUNK;
        // Two passes over the lines, as the AVX2 engine makes them: the value with axis 2's
        // derivative (`acc2`), then axis 1's derivative (`acc1`).
        let (mut acc1, mut acc2) = ([0.0f32; CHUNK], [0.0f32; CHUNK]);
        for (j2, (&wz, &dz)) in w[2].iter().zip(&dw[2]).enumerate() {
            let mut slab = [0.0f32; CHUNK];
            for (j1, &wy) in w[1].iter().enumerate() {
                let v = line(start + T::LANES * n0 * (j1 + n1 * j2));
                for (p, &v) in slab.iter_mut().zip(v) {
                    *p += v * wy;
                }
            }
            for k in 0..CHUNK {
                col[k] += slab[k] * wz;
                acc2[k] += slab[k] * dz;
            }
        }
        for (j2, &wz) in w[2].iter().enumerate() {
            let mut dslab = [0.0f32; CHUNK];
            for (j1, &dy) in dw[1].iter().enumerate() {
                let v = line(start + T::LANES * n0 * (j1 + n1 * j2));
                for (q, &v) in dslab.iter_mut().zip(v) {
                    *q += v * dy;
                }
            }
            for k in 0..CHUNK {
                acc1[k] += dslab[k] * wz;
            }
        }
        for k in 0..CHUNK {
            dcol[k] = acc1[k] * dir[1] + acc2[k] * dir[2];
        }
    }
    jet_axis0::<T, W>(&col, &dcol, &w[0], &dw[0], dir[0])
}

/// The last step of [`interior_jet_taps`]: the value from the partial sums `col`, the derivative
/// from `col` against axis 0's derivative weights (times `dir0`) and from `dcol` (the other two
/// axes' derivatives) against its weights.
#[inline(always)]
fn jet_axis0<T: Sample, const W: usize>(
    col: &[[f32; CHUNK]; MAX_LINE_LANES / CHUNK],
    dcol: &[[f32; CHUNK]; MAX_LINE_LANES / CHUNK],
    w0: &[f32; W],
    dw0: &[f32; W],
    dir0: f32,
) -> (T, T) {
    let v = sum_axis0::<T, W>(col, w0);
    let d = sum_axis0::<T, W>(col, dw0) * dir0 + sum_axis0::<T, W>(dcol, w0);
    (v, d)
}

/// [`interpolate_general`] with the derivative along `dir`: `sum_a dir[a]` times the separable
/// sum with axis `a`'s derivative weights, each from the same edge rule.
#[inline(always)]
fn interpolate_general_jet<T: Sample, K: Kernel, const W: usize>(
    grid: &Grid3<'_, T>,
    kernel: &K,
    edges: [Edge; 3],
    g: [f64; 3],
    dir: [f32; 3],
) -> (T, T) {
    let n = grid.dims;
    let (mut w, mut dw) = ([[0.0f32; W]; 3], [[0.0f32; W]; 3]);
    let start = kernel.jet_weights3_exact::<W>(g, &mut w, &mut dw);
    let width = kernel.width();
    let taps = |w: &[[f32; W]; 3]| {
        [0, 1, 2].map(|a| {
            let mut raw = [0.0f32; MAX_WIDTH];
            raw[..W].copy_from_slice(&w[a]);
            axis_taps_of::<W>(&raw, start[a], width, n[a], edges[a])
        })
    };
    let [t0, t1, t2] = taps(&w);
    let [d0, d1, d2] = taps(&dw);
    let v = separable_sum(grid, &t0, &t1, &t2);
    let d = separable_sum(grid, &d0, &t1, &t2) * dir[0]
        + separable_sum(grid, &t0, &d1, &t2) * dir[1]
        + separable_sum(grid, &t0, &t1, &d2) * dir[2];
    (v, d)
}

/// Separable interpolation at continuous index `g` by per-axis tap lists, for every case (edges,
/// zero weights, narrower kernels).
#[inline(always)]
fn interpolate_general<T: Sample, K: Kernel, const W: usize>(
    grid: &Grid3<'_, T>,
    kernel: &K,
    edges: [Edge; 3],
    g: [f64; 3],
) -> T {
    let [n0, n1, n2] = grid.dims;
    let t0 = axis_taps::<K, W>(kernel, g[0], n0, edges[0]);
    let t1 = axis_taps::<K, W>(kernel, g[1], n1, edges[1]);
    let t2 = axis_taps::<K, W>(kernel, g[2], n2, edges[2]);
    separable_sum(grid, &t0, &t1, &t2)
}

/// The sum over the taps of three axes' tap lists, axes 2 and 1 per tap of axis 0, then axis 0.
#[inline(always)]
fn separable_sum<T: Sample, const W: usize>(
    grid: &Grid3<'_, T>,
    t0: &AxisTaps<W>,
    t1: &AxisTaps<W>,
    t2: &AxisTaps<W>,
) -> T {
    let [n0, n1, _] = grid.dims;
    let data = grid.data;
    // Sums over axes 2 and 1 per tap of axis 0, then over axis 0 (see `interior_taps`). The
    // innermost axis is contiguous in memory: with all W taps one bounds check per line and loops of
    // constant length that the compiler unrolls.
    let n_0 = t0.len;
    let mut col = [T::default(); W];
    for (&i2, &w2) in t2.idx[..t2.len].iter().zip(&t2.w[..t2.len]) {
        let mut slab = [T::default(); W];
        for (&i1, &w1) in t1.idx[..t1.len].iter().zip(&t1.w[..t1.len]) {
            let base = n0 * (i1 + n1 * i2);
            if t0.full {
                let first = base + t0.idx[0];
                // A range W long is a [T; W]: the conversion cannot fail.
                #[allow(clippy::expect_used)]
                let taps: &[T; W] = data[first..first + W].try_into().expect("a W-long range");
                for (p, &v) in slab.iter_mut().zip(taps) {
                    *p += v * w1;
                }
            } else if t0.contiguous && n_0 > 0 {
                let first = base + t0.idx[0];
                for (p, &v) in slab[..n_0].iter_mut().zip(&data[first..first + n_0]) {
                    *p += v * w1;
                }
            } else {
                for (p, &i0) in slab[..n_0].iter_mut().zip(&t0.idx[..n_0]) {
                    *p += data[base + i0] * w1;
                }
            }
        }
        for (c, &p) in col[..n_0].iter_mut().zip(&slab[..n_0]) {
            *c += p * w2;
        }
    }
    let mut acc = T::default();
    for (&c, &w0) in col[..n_0].iter().zip(&t0.w[..n_0]) {
        acc += c * w0;
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{ExpSemicircle, KaiserBessel, Linear};
    use rand::{Rng, SeedableRng, rngs::StdRng};

    fn kernels() -> Vec<KernelSpec> {
        vec![
            KernelSpec::Nearest,
            KernelSpec::Linear,
            KernelSpec::Cubic,
            // Wide kernels at sigma = 2, whose edge values (below 1e-7) keep their tap polynomials
            // exact to f32 everywhere, so the naive twin can evaluate the kernel itself.
            KernelSpec::ExpSemicircle(ExpSemicircle::for_oversampling(8, 2.0).unwrap()),
            KernelSpec::KaiserBessel(KaiserBessel::for_oversampling(7, 2.0).unwrap()),
        ]
    }

    /// The slow, obviously right twin: sum over every grid point of the kernel product, with the edge
    /// rule applied by brute force over an extended index range.
    fn naive<T: Sample>(
        data: &[T],
        dims: [usize; 3],
        k: &KernelSpec,
        p: &PlaneSampling<T>,
        a: usize,
        b: usize,
    ) -> T {
        let mut g = p.point(a, b);
        let mut conj = false;
        if let Some(c) = p.hermitian_centre
            && g[0] < c[0]
        {
            g = [0, 1, 2].map(|i| 2.0 * c[i] - g[i]);
            conj = true;
        }
        if (0..3).any(|i| !(g[i] >= p.domain[i][0] && g[i] <= p.domain[i][1])) {
            return p.fill;
        }
        let phi = |z: f64| -> f64 {
            struct E(f64);
            impl WithKernel for E {
                type Output = f64;
                fn run<K: Kernel>(self, k: K) -> f64 {
                    k.eval(self.0)
                }
            }
            k.with(E(z))
        };
        let reach = 20i64;
        let mut acc = T::default();
        let map = |i: i64, n: usize, e: Edge| -> Option<usize> {
            let n = n as i64;
            match e {
                Edge::Zero => (0..n).contains(&i).then_some(i as usize),
                Edge::Clamp => Some(i.clamp(0, n - 1) as usize),
                Edge::Wrap => Some(i.rem_euclid(n) as usize),
            }
        };
        for i2 in -reach..(dims[2] as i64 + reach) {
            let w2 = phi(g[2] - i2 as f64);
            if w2 == 0.0 {
                continue;
            }
            for i1 in -reach..(dims[1] as i64 + reach) {
                let w1 = phi(g[1] - i1 as f64);
                if w1 == 0.0 {
                    continue;
                }
                for i0 in -reach..(dims[0] as i64 + reach) {
                    let w0 = phi(g[0] - i0 as f64);
                    if w0 == 0.0 {
                        continue;
                    }
                    if let (Some(j0), Some(j1), Some(j2)) = (
                        map(i0, dims[0], p.edges[0]),
                        map(i1, dims[1], p.edges[1]),
                        map(i2, dims[2], p.edges[2]),
                    ) {
                        acc += data[j0 + dims[0] * (j1 + dims[1] * j2)] * ((w0 * w1 * w2) as f32);
                    }
                }
            }
        }
        if conj { acc.conj() } else { acc }
    }

    fn oblique_plane<T: Sample>(
        dims: [usize; 3],
        edges: [Edge; 3],
        fill: T,
        herm: Option<[f64; 3]>,
    ) -> PlaneSampling<T> {
        let n = dims.map(|d| d as f64);
        PlaneSampling {
            origin: [-1.3, -0.7, 0.35 * n[2]],
            step_u: [0.61, 0.23, 0.11],
            step_v: [-0.17, 0.57, 0.19],
            size: [13, 11],
            edges,
            domain: [[-2.0, n[0] + 1.0], [-2.0, n[1] + 1.0], [-2.0, n[2] + 1.0]],
            fill,
            hermitian_centre: herm,
        }
    }

    #[test]
    fn real_samples_match_naive_for_every_kernel_and_edge() {
        let dims = [7, 6, 5];
        let mut rng = StdRng::seed_from_u64(1);
        let data: Vec<f32> = (0..dims.iter().product())
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let grid = Grid3::new(&data, dims);
        for k in kernels() {
            for edge in [Edge::Zero, Edge::Clamp, Edge::Wrap] {
                let plane = oblique_plane(dims, [edge; 3], -9.0f32, None);
                let mut out = vec![0.0f32; 13 * 11];
                resample_plane(&grid, &k, &plane, &mut out, None);
                for b in 0..11 {
                    for a in 0..13 {
                        let want = naive(&data, dims, &k, &plane, a, b);
                        let got = out[a + 13 * b];
                        // f32 accumulation of at most 16^3 products of magnitude <= 1: 1e-5 absolute.
                        assert!(
                            (got - want).abs() < 1e-5,
                            "{} {edge:?} ({a},{b}): {got} vs {want}",
                            k.name()
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn complex_samples_match_naive_with_hermitian_symmetry() {
        let dims = [6, 8, 7];
        let mut rng = StdRng::seed_from_u64(2);
        let data: Vec<Complex<f32>> = (0..dims.iter().product())
            .map(|_| Complex::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)))
            .collect();
        let grid = Grid3::new(&data, dims);
        for k in kernels() {
            let plane = oblique_plane(
                dims,
                [Edge::Clamp, Edge::Wrap, Edge::Wrap],
                Complex::new(0.0, 0.0),
                Some([2.0, 0.0, 0.0]),
            );
            let mut out = vec![Complex::default(); 13 * 11];
            resample_plane(&grid, &k, &plane, &mut out, None);
            let mut reflected = 0;
            for b in 0..11 {
                for a in 0..13 {
                    reflected += usize::from(plane.point(a, b)[0] < 2.0);
                    let want = naive(&data, dims, &k, &plane, a, b);
                    let got = out[a + 13 * b];
                    assert!(
                        (got - want).norm() < 1e-5,
                        "{} ({a},{b}): {got} vs {want}",
                        k.name()
                    );
                }
            }
            assert!(
                reflected > 10,
                "the test plane must exercise the reflected half"
            );
        }
    }

    /// The brute-force twin of the jet: the value and `sum_a dir[a] d/dg_a` from the kernel's own
    /// `eval` and `deriv` over an extended index range.
    fn naive_jet<T: Sample>(
        data: &[T],
        dims: [usize; 3],
        k: &KernelSpec,
        p: &PlaneSampling<T>,
        dir: [f64; 3],
        a: usize,
        b: usize,
    ) -> Option<(T, T)> {
        let mut g = p.point(a, b);
        let mut conj = false;
        if let Some(c) = p.hermitian_centre
            && g[0] < c[0]
        {
            g = [0, 1, 2].map(|i| 2.0 * c[i] - g[i]);
            conj = true;
        }
        if (0..3).any(|i| !(g[i] >= p.domain[i][0] && g[i] <= p.domain[i][1])) {
            return None;
        }
        struct E(f64, bool);
        impl WithKernel for E {
            type Output = f64;
            fn run<K: Kernel>(self, k: K) -> f64 {
                if self.1 {
                    k.deriv(self.0)
                } else {
                    k.eval(self.0)
                }
            }
        }
        let phi = |z: f64| k.with(E(z, false));
        let dphi = |z: f64| k.with(E(z, true));
        let map = |i: i64, n: usize, e: Edge| -> Option<usize> {
            let n = n as i64;
            match e {
                Edge::Zero => (0..n).contains(&i).then_some(i as usize),
                Edge::Clamp => Some(i.clamp(0, n - 1) as usize),
                Edge::Wrap => Some(i.rem_euclid(n) as usize),
            }
        };
        let reach = 20i64;
        let (mut v, mut d) = (T::default(), T::default());
        for i2 in -reach..(dims[2] as i64 + reach) {
            for i1 in -reach..(dims[1] as i64 + reach) {
                for i0 in -reach..(dims[0] as i64 + reach) {
                    let z = [g[0] - i0 as f64, g[1] - i1 as f64, g[2] - i2 as f64];
                    let w = z.map(phi);
                    let dw = z.map(dphi);
                    let value = w[0] * w[1] * w[2];
                    let deriv = dir[0] * dw[0] * w[1] * w[2]
                        + dir[1] * w[0] * dw[1] * w[2]
                        + dir[2] * w[0] * w[1] * dw[2];
                    if value == 0.0 && deriv == 0.0 {
                        continue;
                    }
                    if let (Some(j0), Some(j1), Some(j2)) = (
                        map(i0, dims[0], p.edges[0]),
                        map(i1, dims[1], p.edges[1]),
                        map(i2, dims[2], p.edges[2]),
                    ) {
                        let x = data[j0 + dims[0] * (j1 + dims[1] * j2)];
                        v += x * (value as f32);
                        d += x * (deriv as f32);
                    }
                }
            }
        }
        Some(if conj {
            (v.conj(), d.conj() * -1.0)
        } else {
            (v, d)
        })
    }

    #[test]
    fn jets_match_naive_with_hermitian_symmetry_and_edges() {
        let dims = [7, 8, 6];
        let mut rng = StdRng::seed_from_u64(7);
        let data: Vec<Complex<f32>> = (0..dims.iter().product())
            .map(|_| Complex::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)))
            .collect();
        let grid = Grid3::new(&data, dims);
        let dir = [0.7, -1.3, 0.4];
        let fill = Complex::new(-5.0, 2.0);
        for k in kernels() {
            for edges in [
                [Edge::Clamp, Edge::Wrap, Edge::Wrap],
                [Edge::Zero, Edge::Clamp, Edge::Wrap],
            ] {
                let plane = oblique_plane(dims, edges, fill, Some([2.0, 0.0, 0.0]));
                let mut values = vec![Complex::default(); 13 * 11];
                resample_plane(&grid, &k, &plane, &mut values, None);
                for simd in [None, Avx2::detect(&crate::Limits::system())] {
                    // The finish sees each point's place and both parts.
                    let mut both = vec![(Complex::default(), Complex::default()); 13 * 11];
                    let mut out = vec![Complex::default(); 13 * 11];
                    let finish = |a: usize, b: usize, v: Complex<f32>, d: Complex<f32>| {
                        // Encodes the place so a misplaced point fails.
                        v + d * 1e3 + Complex::new((a + 13 * b) as f32 * 1e6, 0.0)
                    };
                    resample_plane_jet(&grid, &k, &plane, dir, &finish, &mut out, simd);
                    for b in 0..11 {
                        for a in 0..13 {
                            let i = a + 13 * b;
                            let Some((v, d)) = naive_jet(&data, dims, &k, &plane, dir, a, b) else {
                                assert_eq!(out[i], fill, "fill at ({a},{b})");
                                continue;
                            };
                            both[i] = (v, d);
                            // Decode: the place term is exact in f32 only roughly; compare the
                            // derivative through the residue.
                            let got = out[i] - Complex::new(i as f32 * 1e6, 0.0);
                            let want = values[i] + d * 1e3;
                            // Gridding kernels' derivative weights come from their polynomials
                            // (a few 1e-6 from the analytic derivative), times 1e3 here; a place
                            // term up to 1.4e8 leaves f32 steps of 16.
                            let bound = 16.0 + 0.2 + 1e3 * 5e-5 * d.norm().max(1.0);
                            assert!(
                                (got - want).norm() < bound,
                                "{} {edges:?} ({a},{b}): {got} vs {want}",
                                k.name()
                            );
                        }
                    }
                    assert!(both.iter().any(|(_, d)| d.norm() > 0.1) || k.width() == 1);
                }
            }
        }
    }

    #[test]
    fn jet_values_are_the_plain_bits_and_derivatives_match_naive() {
        // Without a place term: the value part must be resample_plane's bits, the derivative
        // the naive twin's within the weights' rounding.
        let dims = [9, 7, 8];
        let mut rng = StdRng::seed_from_u64(8);
        let data: Vec<f32> = (0..dims.iter().product())
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let grid = Grid3::new(&data, dims);
        let dir = [-0.3, 0.9, 1.1];
        for k in kernels() {
            let plane = oblique_plane(dims, [Edge::Wrap; 3], 0.0f32, None);
            let mut plain = vec![0.0f32; 13 * 11];
            resample_plane(&grid, &k, &plane, &mut plain, None);
            let mut value = vec![0.0f32; 13 * 11];
            let mut deriv = vec![0.0f32; 13 * 11];
            resample_plane_jet(&grid, &k, &plane, dir, &|_, _, v, _| v, &mut value, None);
            resample_plane_jet(&grid, &k, &plane, dir, &|_, _, _, d| d, &mut deriv, None);
            assert_eq!(
                plain.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                value.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                "{}",
                k.name()
            );
            for b in 0..11 {
                for a in 0..13 {
                    let got = deriv[a + 13 * b];
                    let Some((_, d)) = naive_jet(&data, dims, &k, &plane, dir, a, b) else {
                        assert_eq!(got, 0.0, "the fill");
                        continue;
                    };
                    assert!(
                        (got - d).abs() < 2e-4,
                        "{} ({a},{b}): {got} vs {d}",
                        k.name()
                    );
                }
            }
        }
    }

    #[test]
    fn wide_vector_compilation_is_bit_identical() {
        // The AVX2 compilation of the loop must not change a single bit (no FMA, no reassociation).
        let Some(proof) = Avx2::detect(&crate::Limits::system()) else {
            eprintln!("SKIPPED: no AVX2 on this CPU, so there is no second compilation to compare");
            return;
        };
        let dims = [11, 9, 10];
        let mut rng = StdRng::seed_from_u64(3);
        let data: Vec<Complex<f32>> = (0..dims.iter().product())
            .map(|_| Complex::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)))
            .collect();
        let real: Vec<f32> = data.iter().map(|c| c.re).collect();
        // Besides the usual kernels, the widths whose complex lines end in a short last chunk
        // (the jet's one-pass tail): w = 5 and 6, and w = 2 whose one chunk is short.
        let short_tails = [(5, 1.5), (6, 1.25)].map(|(w, s)| {
            KernelSpec::ExpSemicircle(ExpSemicircle::for_oversampling(w, s).unwrap())
        });
        for k in kernels().into_iter().chain(short_tails) {
            let plane = oblique_plane(
                dims,
                [Edge::Clamp, Edge::Wrap, Edge::Zero],
                Complex::new(0.0, 0.0),
                Some([3.0, 0.0, 0.0]),
            );
            struct Both<'a, T: Sample>(&'a Grid3<'a, T>, &'a PlaneSampling<T>, Avx2);
            impl<T: Sample + PartialEq + std::fmt::Debug> WithKernel for Both<'_, T> {
                type Output = ();
                fn run<K: Kernel>(self, kernel: K) {
                    let n = self.1.size[0] * self.1.size[1];
                    let (mut narrow, mut wide) = (vec![T::default(); n], vec![T::default(); n]);
                    let keep = |_: usize, _: usize, v: T| v;
                    // The jet's derivative enters the output, so its bits are compared too.
                    let jet = Jet {
                        dir: [0.7, -1.3, 0.4],
                    };
                    let mix = |_: usize, _: usize, (v, d): (T, T)| v + d * 0.37;
                    fill_band::<T, K, MAX_WIDTH, _, _, _>(
                        self.0,
                        &kernel,
                        self.1,
                        0,
                        &mut narrow,
                        Portable,
                        Value,
                        &keep,
                    );
                    wide::band_wide::<T, K, MAX_WIDTH, _, _>(
                        self.0, &kernel, self.1, 0, &mut wide, self.2, Value, &keep,
                    );
                    assert_eq!(narrow, wide);
                    fill_band::<T, K, MAX_WIDTH, _, _, _>(
                        self.0,
                        &kernel,
                        self.1,
                        0,
                        &mut narrow,
                        Portable,
                        jet,
                        &mix,
                    );
                    wide::band_wide::<T, K, MAX_WIDTH, _, _>(
                        self.0, &kernel, self.1, 0, &mut wide, self.2, jet, &mix,
                    );
                    assert_eq!(narrow, wide);
                    // And the constant-width fast path of the kernels' own widths.
                    fn exact<T: Sample + PartialEq + std::fmt::Debug, K: Kernel, const W: usize>(
                        g: &Grid3<'_, T>,
                        k: &K,
                        p: &PlaneSampling<T>,
                        out: [&mut [T]; 2],
                        proof: Avx2,
                    ) {
                        let [narrow, wide] = out;
                        let keep = |_: usize, _: usize, v: T| v;
                        fill_band::<T, K, W, _, _, _>(g, k, p, 0, narrow, Portable, Value, &keep);
                        wide::band_wide::<T, K, W, _, _>(g, k, p, 0, wide, proof, Value, &keep);
                        assert_eq!(&*narrow, &*wide);
                        let jet = Jet {
                            dir: [0.7, -1.3, 0.4],
                        };
                        let mix = |_: usize, _: usize, (v, d): (T, T)| v + d * 0.37;
                        fill_band::<T, K, W, _, _, _>(g, k, p, 0, narrow, Portable, jet, &mix);
                        wide::band_wide::<T, K, W, _, _>(g, k, p, 0, wide, proof, jet, &mix);
                    }
                    let out = [&mut narrow[..], &mut wide[..]];
                    match kernel.width() {
                        1 => exact::<T, K, 1>(self.0, &kernel, self.1, out, self.2),
                        2 => exact::<T, K, 2>(self.0, &kernel, self.1, out, self.2),
                        4 => exact::<T, K, 4>(self.0, &kernel, self.1, out, self.2),
                        5 => exact::<T, K, 5>(self.0, &kernel, self.1, out, self.2),
                        6 => exact::<T, K, 6>(self.0, &kernel, self.1, out, self.2),
                        7 => exact::<T, K, 7>(self.0, &kernel, self.1, out, self.2),
                        8 => exact::<T, K, 8>(self.0, &kernel, self.1, out, self.2),
                        w => panic!("add width {w} to this test"),
                    }
                    assert_eq!(narrow, wide);
                }
            }
            k.with(Both(&Grid3::new(&data, dims), &plane, proof));
            let real_plane = PlaneSampling {
                fill: 0.0f32,
                hermitian_centre: None,
                origin: plane.origin,
                step_u: plane.step_u,
                step_v: plane.step_v,
                size: plane.size,
                edges: plane.edges,
                domain: plane.domain,
            };
            k.with(Both(&Grid3::new(&real, dims), &real_plane, proof));
        }
    }

    #[test]
    fn interior_fast_path_is_bit_identical_to_the_tap_lists() {
        let dims = [12, 10, 11];
        let mut rng = StdRng::seed_from_u64(4);
        let data: Vec<Complex<f32>> = (0..dims.iter().product())
            .map(|_| Complex::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)))
            .collect();
        let grid = Grid3::new(&data, dims);
        let edges = [Edge::Clamp, Edge::Wrap, Edge::Wrap];
        let es = ExpSemicircle::for_oversampling(4, 2.0).unwrap();
        let mut fast = 0;
        for _ in 0..2000 {
            // Wrapped axes reach a period beyond either end, as negative frequencies do.
            let g = [
                rng.random_range(-1.0..12.0),
                rng.random_range(-14.0..14.0),
                rng.random_range(-15.0..15.0),
            ];
            let general = interpolate_general::<_, _, 4>(&grid, &es, edges, g);
            if let Some((base, w)) =
                interior_plan::<_, _, 4, _, Value>(&grid, &es, edges, g, Portable)
            {
                let v = interior_taps(&grid, base, &w);
                fast += 1;
                assert_eq!(v, general, "at {g:?}");
            }
            let lin = interpolate_general::<_, _, 2>(&grid, &Linear, edges, g);
            if let Some((base, w)) =
                interior_plan::<_, _, 2, _, Value>(&grid, &Linear, edges, g, Portable)
            {
                let v = interior_taps(&grid, base, &w);
                assert_eq!(v, lin, "linear at {g:?}");
            }
        }
        assert!(fast > 500, "the fast path must take many points ({fast})");
    }

    #[test]
    fn trilinear_reproduces_linear_functions() {
        let dims = [9, 8, 7];
        let f = |x: f64, y: f64, z: f64| 0.5 + 0.25 * x - 0.125 * y + 0.0625 * z;
        let mut data = vec![0.0f32; 9 * 8 * 7];
        for i2 in 0..7 {
            for i1 in 0..8 {
                for i0 in 0..9 {
                    {
                        data[i0 + 9 * (i1 + 8 * i2)] = f(i0 as f64, i1 as f64, i2 as f64) as f32;
                    }
                }
            }
        }
        let grid = Grid3::new(&data, dims);
        let plane = PlaneSampling {
            origin: [0.3, 0.2, 0.1],
            step_u: [0.37, 0.29, 0.13],
            step_v: [0.11, 0.31, 0.27],
            size: [20, 20],
            edges: [Edge::Clamp; 3],
            domain: [[0.0, 8.0], [0.0, 7.0], [0.0, 6.0]],
            fill: f32::NAN,
            hermitian_centre: None,
        };
        let mut out = vec![0.0f32; 400];
        resample_plane(&grid, &KernelSpec::Linear, &plane, &mut out, None);
        let mut inside = 0;
        for b in 0..20 {
            for a in 0..20 {
                let g = plane.point(a, b);
                let got = out[a + 20 * b];
                if got.is_nan() {
                    assert!((0..3).any(|i| g[i] > plane.domain[i][1]));
                    continue;
                }
                inside += 1;
                let want = f(g[0], g[1], g[2]) as f32;
                // Weights and values are f32: a few ulps of values up to ~3.
                assert!(
                    (got - want).abs() < 2e-6,
                    "({a},{b}) at {g:?}: {got} vs {want}"
                );
            }
        }
        assert!(inside > 100);
    }

    #[test]
    fn zero_weight_taps_do_not_spread_nan() {
        let mut data = vec![1.0f32; 27];
        data[13] = f32::NAN; // the centre voxel (1, 1, 1)
        let grid = Grid3::new(&data, [3, 3, 3]);
        let plane = PlaneSampling {
            origin: [0.0, 0.0, 1.0],
            step_u: [1.0, 0.0, 0.0],
            step_v: [0.0, 1.0, 0.0],
            size: [3, 3],
            edges: [Edge::Clamp; 3],
            domain: [[0.0, 2.0]; 3],
            fill: 0.0,
            hermitian_centre: None,
        };
        let mut out = vec![0.0f32; 9];
        resample_plane(&grid, &KernelSpec::Linear, &plane, &mut out, None);
        assert!(out[4].is_nan());
        assert_eq!(out.iter().filter(|v| v.is_nan()).count(), 1, "{out:?}");
    }

    #[test]
    fn a_planes_footprint_counts_its_taps_lines_and_pages() {
        // A 16^3 f32 grid, a plane between slices 3 and 4 with points between voxels: trilinear
        // reads 8 samples a point, all of slices 3 and 4 together, 2048 contiguous bytes.
        let n = 16;
        let data = vec![1.0f32; n * n * n];
        let grid = Grid3::new(&data, [n; 3]);
        let plane = PlaneSampling {
            origin: [0.5, 0.5, 3.5],
            step_u: [1.0, 0.0, 0.0],
            step_v: [0.0, 1.0, 0.0],
            size: [n - 1, n - 1],
            edges: [Edge::Zero; 3],
            domain: [[0.0, (n - 1) as f64]; 3],
            fill: 0.0,
            hermitian_centre: None,
        };
        let f = plane_footprint(&grid, &KernelSpec::Linear, &plane);
        assert_eq!(f.points, 225);
        assert_eq!(f.taps, 225 * 8);
        // The lines and pages of the two slices at their real addresses.
        let first = data.as_ptr() as usize + 3 * n * n * 4;
        let last = first + 2 * n * n * 4 - 1;
        assert_eq!(f.lines as usize, last / 64 - first / 64 + 1);
        assert_eq!(f.pages as usize, last / 4096 - first / 4096 + 1);
        assert!(f.line_bytes() >= 2048 && f.line_bytes() <= 2048 + 64);
        // Outside the domain nothing is read; a point on a voxel reads one sample.
        let outside = PlaneSampling {
            origin: [-3.0, 0.0, 0.0],
            size: [2, 1],
            ..plane
        };
        assert_eq!(
            plane_footprint(&grid, &KernelSpec::Linear, &outside),
            Footprint::default()
        );
        let hit = PlaneSampling {
            origin: [2.0, 2.0, 2.0],
            size: [1, 1],
            ..plane
        };
        let f = plane_footprint(&grid, &KernelSpec::Linear, &hit);
        assert_eq!((f.points, f.taps, f.lines, f.pages), (1, 1, 1, 1));
    }
}
