//! Interpolation kernels behind one abstraction, with their Fourier transforms for deapodization.
//!
//! A kernel `phi(z)` of support width `w` samples interpolates a grid `g` at a continuous coordinate
//! `x` as `sum_i phi(x - i) g[i]` over the `w` taps `i = ceil(x - w/2) ..`. Weights are computed once
//! per axis per sample (separable: the 3D weight is the product), never once per tap.
//!
//! - [`Nearest`] and [`Linear`] are the classic image-space choices; [`Linear`] on all three axes is
//!   trilinear interpolation, the seed paper's k-space interpolator.
//! - [`Cubic`] is Keys' cubic convolution with `a = -1/2` (Catmull-Rom). It is interpolating (it
//!   returns the samples at the grid points, so MPR at a voxel plane reproduces the array), needs no
//!   prefilter (unlike the cubic B-spline), and reproduces quadratics, so it is third-order accurate
//!   where trilinear is second.
//! - [`ExpSemicircle`] (`exp(beta (sqrt(1 - (2z/w)^2) - 1))`, Barnett et al.'s FINUFFT kernel) and
//!   [`KaiserBessel`] are gridding kernels: not interpolating, but nearly band-limited, so that after
//!   dividing the volume by their Fourier transform (deapodization) and oversampling the grid, the
//!   error of a plane sample falls exponentially with `w`.

use crate::simd::Avx2;
use crate::{CoreError, Result};

/// The widest kernel supported, in taps per axis.
pub const MAX_WIDTH: usize = 16;

/// The first tap `ceil(x - width / 2)` of a kernel of `width` taps at coordinate `x`, as a float
/// (exact): the one rule of every kernel's weights and of the resampler's prefetch.
#[inline(always)]
#[must_use]
pub fn first_tap(x: f64, width: usize) -> f64 {
    (x - 0.5 * width as f64).ceil()
}

/// An interpolation kernel on a unit-spaced grid.
pub trait Kernel: Copy + Send + Sync {
    /// Number of taps per axis.
    fn width(&self) -> usize;

    /// The kernel at offset `z` (samples); zero for `|z| >= width / 2`.
    fn eval(&self, z: f64) -> f64;

    /// Writes the `width()` tap weights for continuous coordinate `x` into `out` and returns the
    /// index of the first tap, `ceil(x - width / 2)`.
    #[inline(always)]
    fn weights(&self, x: f64, out: &mut [f32; MAX_WIDTH]) -> i64 {
        let w = self.width();
        let start = first_tap(x, w);
        let mut z = x - start;
        for o in out.iter_mut().take(w) {
            *o = self.eval(z) as f32;
            z -= 1.0;
        }
        start as i64
    }

    /// [`Kernel::weights`] into exactly `W` slots, for callers that know `W == width()` at compile
    /// time (the resampler's fast path): the same values, without the unused slots' work.
    #[inline(always)]
    fn weights_exact<const W: usize>(&self, x: f64, out: &mut [f32; W]) -> i64 {
        let mut raw = [0.0f32; MAX_WIDTH];
        let start = self.weights(x, &mut raw);
        out.copy_from_slice(&raw[..W]);
        start
    }

    /// [`Kernel::weights_exact`] for the three coordinates of a point at once (a polynomial kernel
    /// evaluates them side by side, three independent chains), with the three first taps. The same
    /// values as three separate calls.
    #[inline(always)]
    fn weights3_exact<const W: usize>(&self, g: [f64; 3], out: &mut [[f32; W]; 3]) -> [i64; 3] {
        let [o0, o1, o2] = out;
        [
            self.weights_exact::<W>(g[0], o0),
            self.weights_exact::<W>(g[1], o1),
            self.weights_exact::<W>(g[2], o2),
        ]
    }

    /// [`Kernel::weights3_exact`] in AVX2 registers where the kernel has a vector path (the
    /// polynomial kernels): the same operations lane by lane, so the same values. `avx2` proves
    /// that this CPU has AVX2 and the caller allowed it ([`Avx2::detect`]).
    #[doc(hidden)]
    #[inline(always)]
    fn weights3_exact_avx2<const W: usize>(
        &self,
        g: [f64; 3],
        out: &mut [[f32; W]; 3],
        avx2: Avx2,
    ) -> [i64; 3] {
        let _ = avx2;
        self.weights3_exact(g, out)
    }

    /// The derivative `phi'(z)` on the same half-open support (0 outside it). Where the kernel has
    /// a corner (the triangle at 0) it is the derivative from the right for `z > 0` and from the
    /// left for `z <= 0`, so that the derivative weights of every point add up to 0.
    fn deriv(&self, z: f64) -> f64;

    /// [`Kernel::weights_exact`] with the derivative weights `phi'(x - i)` of the same taps
    /// (`d/dx` of the interpolant at `x` is their sum against the taps), for the three
    /// coordinates of a point: the values are those of [`Kernel::weights3_exact`].
    #[inline(always)]
    fn jet_weights3_exact<const W: usize>(
        &self,
        g: [f64; 3],
        out: &mut [[f32; W]; 3],
        dw: &mut [[f32; W]; 3],
    ) -> [i64; 3] {
        let start = self.weights3_exact::<W>(g, out);
        for ((d, &x), &s) in dw.iter_mut().zip(&g).zip(&start) {
            let mut z = x - s as f64;
            for d in d.iter_mut() {
                *d = self.deriv(z) as f32;
                z -= 1.0;
            }
        }
        start
    }

    /// [`Kernel::jet_weights3_exact`] in AVX2 registers where the kernel has a vector path, with
    /// the same values (as [`Kernel::weights3_exact_avx2`]).
    #[doc(hidden)]
    #[inline(always)]
    fn jet_weights3_exact_avx2<const W: usize>(
        &self,
        g: [f64; 3],
        out: &mut [[f32; W]; 3],
        dw: &mut [[f32; W]; 3],
        avx2: Avx2,
    ) -> [i64; 3] {
        let _ = avx2;
        self.jet_weights3_exact(g, out, dw)
    }

    /// Fourier transform `int phi(z) exp(-2 pi i xi z) dz` at `xi` cycles per sample (real: the
    /// kernels are even). The default integrates numerically, exactly enough for deapodization:
    /// composite 16-point Gauss-Legendre on each unit interval of the support, whose ends are the
    /// kernels' knots.
    fn fourier(&self, xi: f64) -> f64 {
        let (nodes, weights) = gauss_legendre_16();
        let half = 0.5 * self.width() as f64;
        let mut sum = 0.0;
        for j in 0..self.width() {
            let a = -half + j as f64;
            for (t, wt) in nodes.iter().zip(weights.iter()) {
                let z = a + 0.5 * (t + 1.0);
                sum += 0.5 * wt * self.eval(z) * (2.0 * std::f64::consts::PI * xi * z).cos();
            }
        }
        sum
    }
}

/// Nearest-neighbour: one tap, the box of width 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Nearest;

impl Kernel for Nearest {
    fn width(&self) -> usize {
        1
    }
    #[inline(always)]
    fn eval(&self, z: f64) -> f64 {
        // Half-open box (-1/2, 1/2]: a point exactly between two samples takes the lower one, never
        // both, matching the tap `ceil(x - 1/2)` of `weights`.
        if z > -0.5 && z <= 0.5 { 1.0 } else { 0.0 }
    }
    /// 0: the box is flat wherever it is differentiable (a depth cue or shading needs a smooth
    /// kernel, and the Fourier projector refuses this one for them).
    fn deriv(&self, _z: f64) -> f64 {
        0.0
    }
    #[inline(always)]
    fn weights(&self, x: f64, out: &mut [f32; MAX_WIDTH]) -> i64 {
        out[0] = 1.0;
        first_tap(x, 1) as i64
    }
    fn fourier(&self, xi: f64) -> f64 {
        sinc(xi)
    }
}

/// Linear interpolation (the triangle of width 2); trilinear on three axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Linear;

impl Kernel for Linear {
    fn width(&self) -> usize {
        2
    }
    #[inline(always)]
    fn eval(&self, z: f64) -> f64 {
        (1.0 - z.abs()).max(0.0)
    }
    #[inline(always)]
    fn deriv(&self, z: f64) -> f64 {
        // Taps of `weights` sit at z in (0, 1] and (-1, 0]: -1 and +1, the one-sided difference.
        if z > 0.0 && z <= 1.0 {
            -1.0
        } else if z > -1.0 && z <= 0.0 {
            1.0
        } else {
            0.0
        }
    }
    #[inline(always)]
    fn weights(&self, x: f64, out: &mut [f32; MAX_WIDTH]) -> i64 {
        let start = first_tap(x, 2);
        let f = x - start; // in (0, 1]
        out[0] = (1.0 - f) as f32;
        out[1] = f as f32;
        start as i64
    }
    fn fourier(&self, xi: f64) -> f64 {
        let s = sinc(xi);
        s * s
    }
}

/// Keys' cubic convolution kernel with `a = -1/2` (Catmull-Rom), width 4.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Cubic;

impl Kernel for Cubic {
    fn width(&self) -> usize {
        4
    }
    #[inline(always)]
    fn eval(&self, z: f64) -> f64 {
        let z = z.abs();
        if z < 1.0 {
            (1.5 * z - 2.5) * z * z + 1.0
        } else if z < 2.0 {
            ((-0.5 * z + 2.5) * z - 4.0) * z + 2.0
        } else {
            0.0
        }
    }
    #[inline(always)]
    fn deriv(&self, z: f64) -> f64 {
        let (a, sign) = (z.abs(), z.signum());
        if a < 1.0 {
            sign * (4.5 * a - 5.0) * a
        } else if a < 2.0 {
            sign * ((-1.5 * a + 5.0) * a - 4.0)
        } else {
            0.0
        }
    }
}

/// The weight methods of a [`Kernel`] whose weights come from its `taps: TapPolynomials` of
/// `width` taps (exponential of semicircle, Kaiser-Bessel).
macro_rules! tap_polynomial_weights {
    () => {
        #[inline(always)]
        fn weights(&self, x: f64, out: &mut [f32; MAX_WIDTH]) -> i64 {
            self.taps.weights(self.width, x, &mut out[..self.width])
        }
        #[inline(always)]
        fn weights3_exact<const W: usize>(&self, g: [f64; 3], out: &mut [[f32; W]; 3]) -> [i64; 3] {
            self.taps.weights3_exact(self.width, g, out, None)
        }
        #[inline(always)]
        fn weights3_exact_avx2<const W: usize>(
            &self,
            g: [f64; 3],
            out: &mut [[f32; W]; 3],
            avx2: Avx2,
        ) -> [i64; 3] {
            self.taps.weights3_exact(self.width, g, out, Some(avx2))
        }
        #[inline(always)]
        fn jet_weights3_exact<const W: usize>(
            &self,
            g: [f64; 3],
            out: &mut [[f32; W]; 3],
            dw: &mut [[f32; W]; 3],
        ) -> [i64; 3] {
            self.taps.jet_weights3_exact(self.width, g, out, dw, None)
        }
        #[inline(always)]
        fn jet_weights3_exact_avx2<const W: usize>(
            &self,
            g: [f64; 3],
            out: &mut [[f32; W]; 3],
            dw: &mut [[f32; W]; 3],
            avx2: Avx2,
        ) -> [i64; 3] {
            self.taps
                .jet_weights3_exact(self.width, g, out, dw, Some(avx2))
        }
    };
}

/// The exponential of semicircle kernel `exp(beta (sqrt(1 - (2z/w)^2) - 1))` on `|z| < w/2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpSemicircle {
    width: usize,
    beta: f64,
    inv_half: f64,
    taps: TapPolynomials,
}

impl ExpSemicircle {
    /// A kernel of `width` taps and shape parameter `beta`.
    ///
    /// # Errors
    /// [`CoreError::BadKernel`] unless `2 <= width <= MAX_WIDTH` and `beta` is positive and finite.
    pub fn new(width: usize, beta: f64) -> Result<Self> {
        check_width(width, beta)?;
        let mut k = Self {
            width,
            beta,
            inv_half: 2.0 / width as f64,
            taps: TapPolynomials::zero(),
        };
        k.taps = TapPolynomials::fit(&k);
        Ok(k)
    }

    /// FINUFFT's rule for oversampling `sigma`: `beta = 0.97 pi (1 - 1/(2 sigma)) w`
    /// (`2.30 w` at `sigma = 2`).
    ///
    /// # Errors
    /// As [`ExpSemicircle::new`], or if `sigma <= 1`.
    pub fn for_oversampling(width: usize, sigma: f64) -> Result<Self> {
        if !(sigma.is_finite() && sigma > 1.0) {
            return Err(CoreError::BadKernel(format!(
                "oversampling {sigma} must exceed 1"
            )));
        }
        let beta = if (sigma - 2.0).abs() < 1e-12 {
            2.30 * width as f64
        } else {
            0.97 * std::f64::consts::PI * (1.0 - 0.5 / sigma) * width as f64
        };
        Self::new(width, beta)
    }

    /// The shape parameter.
    #[must_use]
    pub fn beta(&self) -> f64 {
        self.beta
    }
}

impl Kernel for ExpSemicircle {
    fn width(&self) -> usize {
        self.width
    }
    #[inline(always)]
    fn eval(&self, z: f64) -> f64 {
        // Support (-w/2, w/2], half-open like the taps `ceil(x - w/2) ..` of `weights`: the kernel
        // steps from exp(-beta) to 0 at its edge, and each point must see that step on one side only.
        let t = z * self.inv_half;
        if t > -1.0 && t <= 1.0 {
            (self.beta * ((1.0 - t * t).max(0.0).sqrt() - 1.0)).exp()
        } else {
            0.0
        }
    }
    fn deriv(&self, z: f64) -> f64 {
        let t = z * self.inv_half;
        let r = (1.0 - t * t).max(0.0).sqrt();
        if t > -1.0 && t <= 1.0 && r > 0.0 {
            self.eval(z) * self.beta * (-t / r) * self.inv_half
        } else {
            0.0
        }
    }
    tap_polynomial_weights!();
}

/// The Kaiser-Bessel kernel `I0(beta sqrt(1 - (2z/w)^2)) / I0(beta)` on `|z| < w/2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KaiserBessel {
    width: usize,
    beta: f64,
    inv_half: f64,
    inv_i0_beta: f64,
    taps: TapPolynomials,
}

impl KaiserBessel {
    /// A kernel of `width` taps and shape parameter `beta`.
    ///
    /// # Errors
    /// [`CoreError::BadKernel`] unless `2 <= width <= MAX_WIDTH` and `beta` is positive and finite.
    pub fn new(width: usize, beta: f64) -> Result<Self> {
        check_width(width, beta)?;
        let mut k = Self {
            width,
            beta,
            inv_half: 2.0 / width as f64,
            inv_i0_beta: 1.0 / bessel_i0(beta),
            taps: TapPolynomials::zero(),
        };
        k.taps = TapPolynomials::fit(&k);
        Ok(k)
    }

    /// Beatty et al.'s rule `beta = pi sqrt(t^2 - 0.8)`, `t = w (1 - 1/(2 sigma))`.
    ///
    /// # Errors
    /// As [`KaiserBessel::new`], or if `sigma <= 1`.
    pub fn for_oversampling(width: usize, sigma: f64) -> Result<Self> {
        if !(sigma.is_finite() && sigma > 1.0) {
            return Err(CoreError::BadKernel(format!(
                "oversampling {sigma} must exceed 1"
            )));
        }
        let t = width as f64 * (1.0 - 0.5 / sigma);
        Self::new(width, std::f64::consts::PI * (t * t - 0.8).max(0.01).sqrt())
    }
}

impl Kernel for KaiserBessel {
    fn width(&self) -> usize {
        self.width
    }
    #[inline(always)]
    fn eval(&self, z: f64) -> f64 {
        // Half-open support (-w/2, w/2], as for the exponential of semicircle.
        let t = z * self.inv_half;
        if t > -1.0 && t <= 1.0 {
            bessel_i0(self.beta * (1.0 - t * t).max(0.0).sqrt()) * self.inv_i0_beta
        } else {
            0.0
        }
    }
    fn deriv(&self, z: f64) -> f64 {
        let t = z * self.inv_half;
        let r = (1.0 - t * t).max(0.0).sqrt();
        if t > -1.0 && t <= 1.0 && r > 0.0 {
            // d/dz I0(beta r) = I1(beta r) beta dr/dz, dr/dz = -t / r * 2 / w.
            bessel_i1(self.beta * r) * self.beta * (-t / r) * self.inv_half * self.inv_i0_beta
        } else {
            0.0
        }
    }
    tap_polynomial_weights!();
}

/// Highest polynomial degree of the tap approximations.
const TAP_DEGREE: usize = 15;

/// The degree of the tap polynomials of a kernel of `w` taps: `w + 4`, capped at [`TAP_DEGREE`].
const fn degree_for(w: usize) -> usize {
    if w + 4 < TAP_DEGREE {
        w + 4
    } else {
        TAP_DEGREE
    }
}

/// Per-tap polynomial approximations of a gridding kernel, so that a sample's `w` weights cost
/// `w * (degree + 1)` fused multiply-adds instead of `w` exponentials or Bessel series (the approach
/// of FINUFFT's "Horner" kernels). Tap `j` of coordinate `x` has weight `phi(t + w/2 - 1 - j)` with
/// `t = x - ceil(x - w/2) - (w/2 - 1)` in `(0, 1]`; each tap's weight is a Chebyshev interpolant in
/// `t` of degree [`TAP_DEGREE`], converted to monomials in `s = 2t - 1`. Its error is far below the
/// f32 weights it produces (tested).
#[derive(Debug, Clone, Copy, PartialEq)]
struct TapPolynomials {
    /// `coef[k][j]`: coefficient of `s^(degree - k)` for tap `j` (Horner order, tap-minor so the
    /// inner loop runs over taps); rows past `degree` are unused.
    coef: [[f64; MAX_WIDTH]; TAP_DEGREE + 1],
    /// `dcoef[k][j]`: coefficient of `s^(degree - 1 - k)` in the derivative of tap `j`'s polynomial
    /// with respect to the coordinate `x` (`2 d/ds`), in the same order; rows past `degree - 1`
    /// are unused.
    dcoef: [[f64; MAX_WIDTH]; TAP_DEGREE + 1],
    /// The degree used: `w + 4` (capped), enough for the smooth interior taps, where a fit of degree
    /// `w + 3` already reaches FINUFFT's accuracy; only `degree + 1` rows of `w` taps are evaluated.
    degree: usize,
    /// `coef` packed for three coordinates at once, for `w <= PACKED / 3`: row `k` holds tap `j`'s
    /// coefficient at lanes `j`, `w + j` and `2 w + j` (zero past `3 w`), so the three coordinates'
    /// `3 w` weights fill `ceil(3 w / 4)` AVX2 registers instead of three registers each of
    /// `ceil(w / 4)` (at `w = 5`: 4 instead of 6).
    coef3: [[f64; PACKED]; TAP_DEGREE + 1],
    /// `dcoef` packed as `coef3`.
    dcoef3: [[f64; PACKED]; TAP_DEGREE + 1],
}

/// Lanes of a packed coefficient row ([`TapPolynomials::coef3`]): three coordinates of up to 8 taps.
const PACKED: usize = 24;

impl TapPolynomials {
    fn zero() -> Self {
        Self {
            coef: [[0.0; MAX_WIDTH]; TAP_DEGREE + 1],
            dcoef: [[0.0; MAX_WIDTH]; TAP_DEGREE + 1],
            degree: 0,
            coef3: [[0.0; PACKED]; TAP_DEGREE + 1],
            dcoef3: [[0.0; PACKED]; TAP_DEGREE + 1],
        }
    }

    fn fit<K: Kernel>(kernel: &K) -> Self {
        let w = kernel.width();
        let degree = degree_for(w);
        let n = degree + 1;
        // t_mono[k][p]: coefficient of s^p in the Chebyshev polynomial T_k.
        let mut t_mono = vec![vec![0.0f64; n]; n];
        t_mono[0][0] = 1.0;
        t_mono[1][1] = 1.0;
        for k in 2..n {
            for p in 0..n {
                let shifted = if p > 0 {
                    2.0 * t_mono[k - 1][p - 1]
                } else {
                    0.0
                };
                t_mono[k][p] = shifted - t_mono[k - 2][p];
            }
        }
        let half_w = 0.5 * w as f64;
        let angle =
            |k: usize, i: usize| std::f64::consts::PI * k as f64 * (i as f64 + 0.5) / n as f64;
        let nodes: Vec<f64> = (0..n).map(|i| angle(1, i).cos()).collect();
        let mut poly = Self::zero();
        for j in 0..w {
            // Chebyshev coefficients from values at the Chebyshev points of the first kind.
            let values: Vec<f64> = nodes
                .iter()
                .map(|s| kernel.eval(0.5 * (s + 1.0) + half_w - 1.0 - j as f64))
                .collect();
            let mut mono = vec![0.0f64; n];
            for (k, t_k) in t_mono.iter().enumerate() {
                let c: f64 = values
                    .iter()
                    .enumerate()
                    .map(|(i, v)| v * angle(k, i).cos())
                    .sum::<f64>()
                    * if k == 0 { 1.0 } else { 2.0 }
                    / n as f64;
                for (m, t) in mono.iter_mut().zip(t_k) {
                    *m += c * t;
                }
            }
            for (p, m) in mono.iter().enumerate() {
                poly.coef[degree - p][j] = *m;
                if p > 0 {
                    // d/dx s^p = 2 p s^(p - 1), since s = 2t - 1 and t moves with x.
                    poly.dcoef[degree - p][j] = 2.0 * p as f64 * m;
                }
            }
        }
        poly.degree = degree;
        if 3 * w <= PACKED {
            for (packed, rows) in [
                (&mut poly.coef3, &poly.coef),
                (&mut poly.dcoef3, &poly.dcoef),
            ] {
                for (p, row) in packed.iter_mut().zip(rows) {
                    for a in 0..3 {
                        p[a * w..(a + 1) * w].copy_from_slice(&row[..w]);
                    }
                }
            }
        }
        poly
    }

    /// The `out.len()` weights (`w`, or fewer) of a kernel of `w` taps at `x`, and the first tap.
    #[inline(always)]
    fn weights(&self, w: usize, x: f64, out: &mut [f32]) -> i64 {
        let (start, s) = Self::offset(w, x);
        // Horner over whole vectors of lanes (4 f64 are one AVX2 register) so the loop vectorizes;
        // the lanes past `w` hold zero coefficients and cost nothing but their slot. With `out` of
        // a constant length (the resampler's fast path) the choice is made at compile time.
        let lanes = out.len();
        if lanes <= 4 {
            Self::horner::<4>(&self.coef[..=self.degree], s, out);
        } else if lanes <= 8 {
            Self::horner::<8>(&self.coef[..=self.degree], s, out);
        } else {
            Self::horner::<MAX_WIDTH>(&self.coef[..=self.degree], s, out);
        }
        start as i64
    }

    /// [`TapPolynomials::weights`] of three coordinates into exactly `W` slots each. When `W` is the
    /// kernel's width `w` the degree is known at compile time too, so Horner's loop has a constant
    /// trip count and unrolls, and one pass over the coefficient rows feeds three independent
    /// chains (the resampler's interior path, where the weights are most of a point's arithmetic),
    /// in AVX2 registers when `avx2` is given. Lane by lane the operations of three separate
    /// evaluations, so the same bits either way.
    #[inline(always)]
    fn weights3_exact<const W: usize>(
        &self,
        w: usize,
        g: [f64; 3],
        out: &mut [[f32; W]; 3],
        avx2: Option<Avx2>,
    ) -> [i64; 3] {
        if w != W {
            let [o0, o1, o2] = out;
            return [
                self.weights(w, g[0], o0),
                self.weights(w, g[1], o1),
                self.weights(w, g[2], o2),
            ];
        }
        let (start, s) = Self::offsets3::<W>(g);
        match avx2 {
            Some(proof) if 3 * W <= PACKED => {
                Self::horner3_packed_avx2::<W>(&self.coef3[..=degree_for(W)], s, out, proof);
            }
            _ => Self::horner3_exact::<W>(&self.coef[..=degree_for(W)], s, out, avx2),
        }
        start
    }

    /// [`TapPolynomials::weights3_exact`] with the derivative weights `phi'(x - i)` of the same
    /// taps in `dw` (from the derivative of each tap's polynomial, one degree lower).
    #[inline(always)]
    fn jet_weights3_exact<const W: usize>(
        &self,
        w: usize,
        g: [f64; 3],
        out: &mut [[f32; W]; 3],
        dw: &mut [[f32; W]; 3],
        avx2: Option<Avx2>,
    ) -> [i64; 3] {
        if w != W {
            let start = self.weights3_exact(w, g, out, avx2);
            for (d, x) in dw.iter_mut().zip(g) {
                self.deriv_weights(w, x, d);
            }
            return start;
        }
        let (start, s) = Self::offsets3::<W>(g);
        match avx2 {
            Some(proof) if 3 * W <= PACKED => {
                Self::horner3_packed_avx2::<W>(&self.coef3[..=degree_for(W)], s, out, proof);
                Self::horner3_packed_avx2::<W>(&self.dcoef3[..degree_for(W)], s, dw, proof);
            }
            _ => {
                Self::horner3_exact::<W>(&self.coef[..=degree_for(W)], s, out, avx2);
                Self::horner3_exact::<W>(&self.dcoef[..degree_for(W)], s, dw, avx2);
            }
        }
        start
    }

    /// The first taps and polynomial variables of three coordinates, for `W` taps.
    #[inline(always)]
    fn offsets3<const W: usize>(g: [f64; 3]) -> ([i64; 3], [f64; 3]) {
        let offsets = g.map(|x| Self::offset(W, x));
        (offsets.map(|o| o.0 as i64), offsets.map(|o| o.1))
    }

    /// [`TapPolynomials::horner3_on`] over the fewest lanes (4, 8 or 16) that hold `W` taps.
    #[inline(always)]
    fn horner3_exact<const W: usize>(
        rows: &[[f64; MAX_WIDTH]],
        s: [f64; 3],
        out: &mut [[f32; W]; 3],
        avx2: Option<Avx2>,
    ) {
        if W <= 4 {
            Self::horner3_on::<4, W>(rows, s, out, avx2);
        } else if W <= 8 {
            Self::horner3_on::<8, W>(rows, s, out, avx2);
        } else {
            Self::horner3_on::<MAX_WIDTH, W>(rows, s, out, avx2);
        }
    }

    /// The `out.len()` derivative weights of a kernel of `w` taps at `x`, and the first tap.
    #[inline(always)]
    fn deriv_weights(&self, w: usize, x: f64, out: &mut [f32]) -> i64 {
        let (start, s) = Self::offset(w, x);
        let rows = &self.dcoef[..self.degree];
        let lanes = out.len();
        if lanes <= 4 {
            Self::horner::<4>(rows, s, out);
        } else if lanes <= 8 {
            Self::horner::<8>(rows, s, out);
        } else {
            Self::horner::<MAX_WIDTH>(rows, s, out);
        }
        start as i64
    }

    /// [`TapPolynomials::horner3`], or its AVX2 twin when `avx2` is given.
    #[inline(always)]
    fn horner3_on<const L: usize, const W: usize>(
        rows: &[[f64; MAX_WIDTH]],
        s: [f64; 3],
        out: &mut [[f32; W]; 3],
        avx2: Option<Avx2>,
    ) {
        match avx2 {
            Some(proof) => Self::horner3_avx2::<L, W>(rows, s, out, proof),
            None => Self::horner3::<L, W>(rows, s, out),
        }
    }

    /// [`TapPolynomials::horner3`] with 4 lanes per AVX register: per lane the same multiply, then
    /// add, in f64, and the same rounding to f32 (round to nearest), so the same bits. The compiler
    /// left to itself evaluates the portable loop 2 lanes at a time.
    #[inline(always)]
    #[allow(unsafe_code)]
    fn horner3_avx2<const L: usize, const W: usize>(
        rows: &[[f64; MAX_WIDTH]],
        s: [f64; 3],
        out: &mut [[f32; W]; 3],
        avx2: Avx2,
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{
                __m128, _mm256_add_pd, _mm256_cvtpd_ps, _mm256_loadu_pd, _mm256_mul_pd,
                _mm256_set1_pd, _mm256_setzero_pd,
            };
            let _ = avx2;
            let quads = L / 4;
            // SAFETY (every block here): an `Avx2` exists only where AVX2 was detected on
            // this CPU; the loads read `row[4 q .. 4 q + 4]`, bounds-checked slices.
            let mut acc = [[unsafe { _mm256_setzero_pd() }; MAX_WIDTH / 4]; 3];
            let sv = s.map(|x| unsafe { _mm256_set1_pd(x) });
            for row in rows {
                for q in 0..quads {
                    let c = unsafe { _mm256_loadu_pd(row[4 * q..4 * q + 4].as_ptr()) };
                    for (acc, &sv) in acc.iter_mut().zip(&sv) {
                        acc[q] = unsafe { _mm256_add_pd(_mm256_mul_pd(acc[q], sv), c) };
                    }
                }
            }
            for (o, acc) in out.iter_mut().zip(&acc) {
                let mut lanes = [0.0f32; MAX_WIDTH];
                for (q, &a) in acc.iter().enumerate().take(quads) {
                    let v: __m128 = unsafe { _mm256_cvtpd_ps(a) };
                    lanes[4 * q..4 * q + 4].copy_from_slice(&bytemuck::cast::<__m128, [f32; 4]>(v));
                }
                o.copy_from_slice(&lanes[..W]);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = avx2;
            Self::horner3::<L, W>(rows, s, out);
        }
    }

    /// [`TapPolynomials::horner3`] on packed rows ([`TapPolynomials::coef3`], `3 W <= PACKED`):
    /// the three coordinates' taps side by side, lane `a W + j` evaluating tap `j` at `s[a]`. Per
    /// lane the same multiply, then add, in f64, and the same rounding to f32, so the same bits as
    /// the portable path, in fewer registers where `W` is not a multiple of 4.
    #[inline(always)]
    #[allow(unsafe_code)]
    fn horner3_packed_avx2<const W: usize>(
        rows: &[[f64; PACKED]],
        s: [f64; 3],
        out: &mut [[f32; W]; 3],
        avx2: Avx2,
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{
                __m128, _mm256_add_pd, _mm256_cvtpd_ps, _mm256_loadu_pd, _mm256_mul_pd,
                _mm256_set_pd, _mm256_setzero_pd,
            };
            let _ = avx2;
            let quads = (3 * W).div_ceil(4);
            // The variable of lane `l`: its coordinate's (lanes past `3 W` hold zero coefficients
            // and take the last coordinate's).
            let var = |l: usize| s[(l / W).min(2)];
            // SAFETY (every block here): an `Avx2` exists only where AVX2 was detected on this
            // CPU; the loads read `row[4 q .. 4 q + 4]` with `4 q + 4 <= PACKED`, bounds-checked.
            let sv: [_; PACKED / 4] = std::array::from_fn(|q| unsafe {
                _mm256_set_pd(var(4 * q + 3), var(4 * q + 2), var(4 * q + 1), var(4 * q))
            });
            let mut acc = [unsafe { _mm256_setzero_pd() }; PACKED / 4];
            for row in rows {
                for q in 0..quads {
                    let c = unsafe { _mm256_loadu_pd(row[4 * q..4 * q + 4].as_ptr()) };
                    acc[q] = unsafe { _mm256_add_pd(_mm256_mul_pd(acc[q], sv[q]), c) };
                }
            }
            let mut lanes = [0.0f32; PACKED];
            for (q, &a) in acc.iter().enumerate().take(quads) {
                let v: __m128 = unsafe { _mm256_cvtpd_ps(a) };
                lanes[4 * q..4 * q + 4].copy_from_slice(&bytemuck::cast::<__m128, [f32; 4]>(v));
            }
            for (a, o) in out.iter_mut().enumerate() {
                o.copy_from_slice(&lanes[a * W..(a + 1) * W]);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            // No `Avx2` exists off x86-64; the same per-lane operations for completeness.
            let _ = avx2;
            let mut acc = [0.0f64; PACKED];
            for row in rows {
                for (l, a) in acc.iter_mut().enumerate().take(3 * W) {
                    *a = *a * s[l / W] + row[l];
                }
            }
            for (a, o) in out.iter_mut().enumerate() {
                for (o, &v) in o.iter_mut().zip(&acc[a * W..]) {
                    *o = v as f32;
                }
            }
        }
    }

    /// Horner over `L` lanes for three variables at once, the first `W <= L` lanes to `out`.
    #[inline(always)]
    fn horner3<const L: usize, const W: usize>(
        rows: &[[f64; MAX_WIDTH]],
        s: [f64; 3],
        out: &mut [[f32; W]; 3],
    ) {
        let mut acc = [[0.0f64; L]; 3];
        for row in rows {
            // Callers take L <= MAX_WIDTH, the row's length, so the conversion cannot fail.
            #[allow(clippy::expect_used)]
            let c: &[f64; L] = row[..L].try_into().expect("L <= MAX_WIDTH coefficients");
            for (acc, &s) in acc.iter_mut().zip(&s) {
                for j in 0..L {
                    // Not `mul_add`, as in `horner`.
                    acc[j] = acc[j] * s + c[j];
                }
            }
        }
        for (o, a) in out.iter_mut().zip(&acc) {
            for (o, &a) in o.iter_mut().zip(a) {
                *o = a as f32;
            }
        }
    }

    /// The first tap of `x` and the polynomial variable `s = 2t - 1` of the type's docs.
    #[inline(always)]
    fn offset(w: usize, x: f64) -> (f64, f64) {
        let start = first_tap(x, w);
        (start, 2.0 * (x - start - (0.5 * w as f64 - 1.0)) - 1.0)
    }

    #[inline(always)]
    fn horner<const L: usize>(rows: &[[f64; MAX_WIDTH]], s: f64, out: &mut [f32]) {
        let mut acc = [0.0f64; L];
        for row in rows {
            // Callers take L <= MAX_WIDTH, the row's length, so the conversion cannot fail.
            #[allow(clippy::expect_used)]
            let c: &[f64; L] = row[..L].try_into().expect("L <= MAX_WIDTH coefficients");
            for j in 0..L {
                // Not `mul_add`: without a target FMA unit it is a slow libm call.
                acc[j] = acc[j] * s + c[j];
            }
        }
        for (o, a) in out.iter_mut().zip(acc) {
            *o = a as f32;
        }
    }
}

fn check_width(width: usize, beta: f64) -> Result<()> {
    if !(2..=MAX_WIDTH).contains(&width) {
        return Err(CoreError::BadKernel(format!(
            "width {width} must be 2 to {MAX_WIDTH}"
        )));
    }
    if !(beta.is_finite() && beta > 0.0) {
        return Err(CoreError::BadKernel(format!(
            "beta {beta} must be positive and finite"
        )));
    }
    Ok(())
}

/// A kernel chosen at run time. The resampler is generic over [`Kernel`]; [`KernelSpec::with`]
/// hands the concrete kernel to a generic function so each one gets its own compiled loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KernelSpec {
    /// [`Nearest`].
    Nearest,
    /// [`Linear`] (trilinear in 3D).
    Linear,
    /// [`Cubic`] (Keys, `a = -1/2`).
    Cubic,
    /// [`ExpSemicircle`].
    ExpSemicircle(ExpSemicircle),
    /// [`KaiserBessel`].
    KaiserBessel(KaiserBessel),
}

/// A generic operation over any kernel, for [`KernelSpec::with`].
pub trait WithKernel {
    /// The result.
    type Output;
    /// Runs with the concrete kernel.
    fn run<K: Kernel>(self, kernel: K) -> Self::Output;
}

impl KernelSpec {
    /// Calls `op` with the concrete kernel.
    pub fn with<O: WithKernel>(&self, op: O) -> O::Output {
        match *self {
            Self::Nearest => op.run(Nearest),
            Self::Linear => op.run(Linear),
            Self::Cubic => op.run(Cubic),
            Self::ExpSemicircle(k) => op.run(k),
            Self::KaiserBessel(k) => op.run(k),
        }
    }

    /// Taps per axis.
    #[must_use]
    pub fn width(&self) -> usize {
        match self {
            Self::Nearest => 1,
            Self::Linear => 2,
            Self::Cubic => 4,
            Self::ExpSemicircle(k) => k.width,
            Self::KaiserBessel(k) => k.width,
        }
    }

    /// The kernel's Fourier transform at `xi` cycles per sample.
    #[must_use]
    pub fn fourier(&self, xi: f64) -> f64 {
        match self {
            Self::Nearest => Nearest.fourier(xi),
            Self::Linear => Linear.fourier(xi),
            Self::Cubic => Cubic.fourier(xi),
            Self::ExpSemicircle(k) => k.fourier(xi),
            Self::KaiserBessel(k) => k.fourier(xi),
        }
    }

    /// A short name for reports: `nearest`, `linear`, `cubic`, `es(w=6,beta=13.8)`, `kb(...)`.
    #[must_use]
    pub fn name(&self) -> String {
        match self {
            Self::Nearest => "nearest".into(),
            Self::Linear => "linear".into(),
            Self::Cubic => "cubic".into(),
            Self::ExpSemicircle(k) => format!("es(w={},beta={:.3})", k.width, k.beta),
            Self::KaiserBessel(k) => format!("kb(w={},beta={:.3})", k.width, k.beta),
        }
    }
}

/// The modified Bessel function `I1` by its power series (as [`bessel_i0`]).
#[must_use]
pub fn bessel_i1(x: f64) -> f64 {
    let q = 0.25 * x * x;
    let mut term = 0.5 * x;
    let mut sum = term;
    let mut k = 1.0;
    while term.abs() > 1e-17 * sum.abs() {
        term *= q / (k * (k + 1.0));
        sum += term;
        k += 1.0;
    }
    sum
}

/// `sin(pi x) / (pi x)`.
#[must_use]
pub fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0
    } else {
        let px = std::f64::consts::PI * x;
        px.sin() / px
    }
}

/// The modified Bessel function `I0` by its power series (converges for all arguments; used only
/// with `x` below about 60, where 1e-15 relative accuracy takes fewer than 100 terms).
#[must_use]
pub fn bessel_i0(x: f64) -> f64 {
    let q = 0.25 * x * x;
    let mut term = 1.0;
    let mut sum = 1.0;
    let mut k = 1.0;
    while term > 1e-17 * sum {
        term *= q / (k * k);
        sum += term;
        k += 1.0;
    }
    sum
}

/// Nodes and weights of 16-point Gauss-Legendre quadrature on `[-1, 1]`.
fn gauss_legendre_16() -> ([f64; 16], [f64; 16]) {
    const X: [f64; 8] = [
        0.095_012_509_837_637_44,
        0.281_603_550_779_258_9,
        0.458_016_777_657_227_4,
        0.617_876_244_402_643_8,
        0.755_404_408_355_003,
        0.865_631_202_387_831_7,
        0.944_575_023_073_232_6,
        0.989_400_934_991_649_9,
    ];
    const W: [f64; 8] = [
        0.189_450_610_455_068_5,
        0.182_603_415_044_923_6,
        0.169_156_519_395_002_5,
        0.149_595_988_816_576_7,
        0.124_628_971_255_533_9,
        0.095_158_511_682_492_78,
        0.062_253_523_938_647_89,
        0.027_152_459_411_754_09,
    ];
    let mut x = [0.0; 16];
    let mut w = [0.0; 16];
    for i in 0..8 {
        x[2 * i] = -X[i];
        x[2 * i + 1] = X[i];
        w[2 * i] = W[i];
        w[2 * i + 1] = W[i];
    }
    (x, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_kernels() -> Vec<KernelSpec> {
        vec![
            KernelSpec::Nearest,
            KernelSpec::Linear,
            KernelSpec::Cubic,
            KernelSpec::ExpSemicircle(ExpSemicircle::for_oversampling(6, 2.0).unwrap()),
            KernelSpec::ExpSemicircle(ExpSemicircle::for_oversampling(5, 1.25).unwrap()),
            KernelSpec::KaiserBessel(KaiserBessel::for_oversampling(7, 2.0).unwrap()),
        ]
    }

    struct WeightsOf(f64);
    impl WithKernel for WeightsOf {
        type Output = (i64, Vec<f64>, Vec<f64>);
        fn run<K: Kernel>(self, k: K) -> Self::Output {
            let mut w = [0.0f32; MAX_WIDTH];
            let start = k.weights(self.0, &mut w);
            let direct = (0..k.width())
                .map(|j| k.eval(self.0 - (start + j as i64) as f64))
                .collect();
            (
                start,
                w[..k.width()].iter().map(|&x| f64::from(x)).collect(),
                direct,
            )
        }
    }

    /// The kernel's value at the edge of its support (0 for the image-space kernels).
    fn edge_value(spec: &KernelSpec) -> f64 {
        struct Edge;
        impl WithKernel for Edge {
            type Output = f64;
            fn run<K: Kernel>(self, k: K) -> f64 {
                k.eval(0.5 * k.width() as f64)
            }
        }
        match spec {
            KernelSpec::ExpSemicircle(_) | KernelSpec::KaiserBessel(_) => spec.with(Edge),
            _ => 0.0,
        }
    }

    #[test]
    fn weights_match_pointwise_evaluation() {
        for spec in all_kernels() {
            for x in [-3.7, -0.5, 0.0, 0.25, 0.5, 1.0, 2.999, 17.3] {
                let (start, fast, direct) = spec.with(WeightsOf(x));
                let span = (
                    x - start as f64,
                    x - start as f64 - spec.width() as f64 + 1.0,
                );
                // Every tap lies within half the width of x.
                let half = 0.5 * f64::from(u32::try_from(spec.width()).unwrap());
                assert!(
                    span.0 <= half && span.1 > -half - 1e-12,
                    "{} x={x} start={start}",
                    spec.name()
                );
                // The gridding kernels' tap polynomials are exact to f32 rounding except next to the
                // support's edge, where the semicircle's square root is not smooth; there the error is
                // below the kernel's edge value, which is below the kernel's own aliasing error.
                let bound = 1e-6 + edge_value(&spec);
                for (a, b) in fast.iter().zip(&direct) {
                    assert!(
                        (a - b).abs() < bound,
                        "{} at x={x}: {fast:?} vs {direct:?}",
                        spec.name()
                    );
                }
            }
        }
    }

    #[test]
    fn interpolating_kernels_are_exact_at_grid_points() {
        for spec in [KernelSpec::Nearest, KernelSpec::Linear, KernelSpec::Cubic] {
            let (start, w, _) = spec.with(WeightsOf(5.0));
            for (j, wj) in w.iter().enumerate() {
                let i = start + i64::try_from(j).unwrap();
                assert_eq!(*wj, if i == 5 { 1.0 } else { 0.0 }, "{}", spec.name());
            }
        }
    }

    #[test]
    fn partition_of_unity_for_image_kernels() {
        for spec in [KernelSpec::Nearest, KernelSpec::Linear, KernelSpec::Cubic] {
            for x in [0.1, 0.5, 0.77, -2.3] {
                let (_, w, _) = spec.with(WeightsOf(x));
                assert!(
                    (w.iter().sum::<f64>() - 1.0).abs() < 1e-6,
                    "{}",
                    spec.name()
                );
            }
        }
    }

    #[test]
    fn fourier_transforms_against_closed_forms() {
        // The triangle's closed form is sinc^2; the default quadrature must agree with it.
        #[derive(Clone, Copy)]
        struct QuadratureTriangle;
        impl Kernel for QuadratureTriangle {
            fn width(&self) -> usize {
                2
            }
            fn eval(&self, z: f64) -> f64 {
                Linear.eval(z)
            }
            fn deriv(&self, z: f64) -> f64 {
                Linear.deriv(z)
            }
        }
        for xi in [0.0, 0.1, 0.37, 0.5, 1.3] {
            let quad = QuadratureTriangle.fourier(xi);
            assert!((quad - sinc(xi).powi(2)).abs() < 1e-14, "xi={xi}");
        }
        // Keys' kernel integrates to 1 (it interpolates constants).
        assert!((Cubic.fourier(0.0) - 1.0).abs() < 1e-14);
        // Kaiser-Bessel: w / I0(b) * sinh(sqrt(b^2 - (pi w xi)^2)) / sqrt(b^2 - (pi w xi)^2).
        let (w, b) = (6.0f64, 14.0f64);
        let kb = KaiserBessel::new(6, b).unwrap();
        for xi in [0.0, 0.05, 0.2, 0.31] {
            let s = (b * b - (std::f64::consts::PI * w * xi).powi(2)).sqrt();
            let closed = w / bessel_i0(b) * s.sinh() / s;
            let got = kb.fourier(xi);
            assert!(
                (got - closed).abs() < 1e-9 * closed.abs(),
                "xi={xi}: {got} vs {closed}"
            );
        }
    }

    #[test]
    fn tap_polynomials_match_the_kernel() {
        for w in 2..=MAX_WIDTH {
            for sigma in [1.25, 2.0] {
                let es = ExpSemicircle::for_oversampling(w, sigma).unwrap();
                let kb = KaiserBessel::for_oversampling(w, sigma).unwrap();
                for i in 0..=200 {
                    let x = 3.0 + f64::from(i) / 200.0;
                    for k in [KernelSpec::ExpSemicircle(es), KernelSpec::KaiserBessel(kb)] {
                        let (_, fast, direct) = k.with(WeightsOf(x));
                        // f32 output: half an ulp of 1 is 6e-8; near the support's edge the fit
                        // error stays below the kernel's edge value (see above).
                        let bound = 2e-7 + edge_value(&k);
                        for (a, b) in fast.iter().zip(&direct) {
                            assert!(
                                (a - b).abs() < bound,
                                "{} w={w} x={x}: {a} vs {b}",
                                k.name()
                            );
                        }
                    }
                }
            }
        }
    }

    /// The AVX2 Horner path gives the portable path's bits at every width (4, 8 and 16 lanes).
    #[test]
    fn avx2_weights_are_the_portable_bits() {
        #[cfg(target_arch = "x86_64")]
        {
            let Some(proof) = Avx2::detect(&crate::Limits::system()) else {
                eprintln!("SKIPPED: no AVX2 on this CPU, so there is no second path to compare");
                return;
            };
            fn same<K: Kernel, const W: usize>(k: &K, proof: Avx2) {
                for i in 0..=300 {
                    let x = -7.0 + f64::from(i) * 0.0737;
                    let g = [x, 2.5 - x, 0.3 * x + 1.0 / 3.0];
                    let (mut a, mut b) = ([[0.0f32; W]; 3], [[0.0f32; W]; 3]);
                    let sa = k.weights3_exact::<W>(g, &mut a);
                    let sb = k.weights3_exact_avx2::<W>(g, &mut b, proof);
                    assert_eq!(sa, sb);
                    assert_eq!(
                        a.map(|r| r.map(f32::to_bits)),
                        b.map(|r| r.map(f32::to_bits))
                    );
                    let (mut da, mut db) = ([[0.0f32; W]; 3], [[0.0f32; W]; 3]);
                    let ja = k.jet_weights3_exact::<W>(g, &mut a, &mut da);
                    let jb = k.jet_weights3_exact_avx2::<W>(g, &mut b, &mut db, proof);
                    assert_eq!((ja, sa), (jb, sb));
                    assert_eq!(
                        (
                            a.map(|r| r.map(f32::to_bits)),
                            da.map(|r| r.map(f32::to_bits))
                        ),
                        (
                            b.map(|r| r.map(f32::to_bits)),
                            db.map(|r| r.map(f32::to_bits))
                        )
                    );
                }
            }
            macro_rules! widths {
                ($($w:literal)*) => {$(
                    for sigma in [1.25, 2.0] {
                        same::<_, $w>(&ExpSemicircle::for_oversampling($w, sigma).unwrap(), proof);
                        same::<_, $w>(&KaiserBessel::for_oversampling($w, sigma).unwrap(), proof);
                    }
                )*};
            }
            widths!(2 3 4 5 6 7 8 9 13 16);
        }
    }

    /// Derivative weights of a point `x`: the jet's (fast path at the kernel's width) and the
    /// kernel's analytic `deriv` at each tap.
    struct DerivOf(f64);
    impl WithKernel for DerivOf {
        type Output = (Vec<f64>, Vec<f64>, Vec<f64>);
        fn run<K: Kernel>(self, k: K) -> Self::Output {
            fn jet<K: Kernel, const W: usize>(k: &K, x: f64) -> (Vec<f64>, i64) {
                let (mut w, mut dw) = ([[0.0f32; W]; 3], [[0.0f32; W]; 3]);
                let s = k.jet_weights3_exact::<W>([x, x + 0.5, -x], &mut w, &mut dw);
                let mut plain = [[0.0f32; W]; 3];
                // The values are the plain weights' bits.
                assert_eq!(k.weights3_exact::<W>([x, x + 0.5, -x], &mut plain), s);
                assert_eq!(plain, w);
                (dw[0].iter().map(|&d| f64::from(d)).collect(), s[0])
            }
            let (fast, start) = match k.width() {
                1 => jet::<K, 1>(&k, self.0),
                2 => jet::<K, 2>(&k, self.0),
                4 => jet::<K, 4>(&k, self.0),
                5 => jet::<K, 5>(&k, self.0),
                6 => jet::<K, 6>(&k, self.0),
                7 => jet::<K, 7>(&k, self.0),
                w => panic!("add width {w}"),
            };
            let z = |j: usize| self.0 - (start + j as i64) as f64;
            let analytic = (0..k.width()).map(|j| k.deriv(z(j))).collect();
            // Central differences of the kernel itself, away from its corners.
            let h = 1e-6;
            let numeric = (0..k.width())
                .map(|j| (k.eval(z(j) + h) - k.eval(z(j) - h)) / (2.0 * h))
                .collect();
            (fast, analytic, numeric)
        }
    }

    #[test]
    fn derivative_weights_are_the_kernels_derivative() {
        for spec in all_kernels() {
            for x in [-3.7, -0.45, 0.25, 0.6, 1.3, 2.999, 17.3] {
                let (fast, analytic, numeric) = spec.with(DerivOf(x));
                // The image kernels interpolate constants, so their derivative weights add up to
                // 0 (the gridding kernels' sum ripples at their aliasing level instead).
                if edge_value(&spec) == 0.0 {
                    let sum: f64 = fast.iter().sum();
                    assert!(sum.abs() < 1e-6, "{} x={x}: sum {sum}", spec.name());
                }
                let (start, _, _) = spec.with(WeightsOf(x));
                let half = 0.5 * spec.width() as f64;
                for (j, ((f, a), n)) in fast.iter().zip(&analytic).zip(&numeric).enumerate() {
                    let z = x - (start + j as i64) as f64;
                    if half - z.abs() < 0.05 && edge_value(&spec) > 0.0 {
                        // The semicircle's derivative is singular at the support's edge, where the
                        // kernel is about its edge value exp(-beta): the polynomial stays bounded
                        // and small there, which is all a sum of taps needs.
                        let bound = 1e3 * edge_value(&spec);
                        assert!(f.abs() < bound, "{} x={x}: edge tap {f}", spec.name());
                        continue;
                    }
                    // f32 weights of a derivative polynomial one degree below the values' fit,
                    // whose error near the edge is of the order of the kernel's edge value.
                    assert!(
                        (f - a).abs() < 2e-5 + edge_value(&spec),
                        "{} x={x}: fast {fast:?} analytic {analytic:?}",
                        spec.name()
                    );
                    assert!(
                        (a - n).abs() < 1e-4,
                        "{} x={x}: analytic {analytic:?} numeric {numeric:?}",
                        spec.name()
                    );
                }
            }
        }
    }

    #[test]
    fn bessel_i1_is_the_derivative_of_i0() {
        for x in [0.0, 0.3, 2.0, 9.5, 30.0] {
            let h = 1e-5 * (1.0 + x);
            let numeric = (bessel_i0(x + h) - bessel_i0(x - h)) / (2.0 * h);
            let i1 = bessel_i1(x);
            assert!(
                (i1 - numeric).abs() < 1e-7 * (1.0 + i1),
                "x={x}: {i1} vs {numeric}"
            );
        }
    }

    #[test]
    fn bessel_i0_known_values() {
        assert!((bessel_i0(0.0) - 1.0).abs() < 1e-16);
        assert!((bessel_i0(1.0) - 1.266_065_877_752_008_4).abs() < 1e-15);
        assert!((bessel_i0(10.0) - 2_815.716_628_466_254).abs() < 1e-9);
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(ExpSemicircle::new(1, 2.0).is_err());
        assert!(ExpSemicircle::new(17, 2.0).is_err());
        assert!(ExpSemicircle::new(4, f64::NAN).is_err());
        assert!(ExpSemicircle::for_oversampling(4, 1.0).is_err());
        assert!(KaiserBessel::new(4, -1.0).is_err());
    }
}
