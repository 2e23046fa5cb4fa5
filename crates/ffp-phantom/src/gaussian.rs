//! Anisotropic Gaussian blobs and their exact projections.
//!
//! A blob is `g(x) = a exp(-|U (x - c)|^2 / 2)` with `U = diag(1/sigma) O^T`, i.e. covariance
//! `Sigma = O diag(sigma^2) O^T`. On the ray `x = o + t r` put `y0 = U (o - c)` and `e = U r`; then
//! `|y0 + t e|^2 = |e|^2 (t - t*)^2 + q` with
//!
//! ```text
//! t* = -(e . y0) / |e|^2,    q = |e x y0|^2 / |e|^2   (Lagrange's identity, no cancellation),
//! ```
//!
//! so along the ray the blob is a 1D Gaussian of peak `a exp(-q/2)` at `t*` and width `1/|e|`:
//!
//! ```text
//! integral over all t  = a exp(-q/2) sqrt(2 pi) / |e|
//! integral over [t0,t1] = a exp(-q/2) sqrt(pi/2) / |e| (erf(z1) - erf(z0)),  z = |e| (t - t*) / sqrt 2
//! max over [t0, t1]     = a exp(-(q + |e|^2 (t_c - t*)^2) / 2),  t_c = t* clamped to [t0, t1]
//! ```
//!
//! and the volume integral is `a (2 pi)^(3/2) sqrt(det Sigma) = a (2 pi)^(3/2) sigma1 sigma2 sigma3`.

use glam::{DMat3, DVec3};

use crate::analytic::{AnalyticProjection, DepthRange, Ray};
use crate::frame::VoxelRow;

/// One Gaussian blob.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussianBlob {
    centre_mm: DVec3,
    sigma_mm: DVec3,
    /// `U = diag(1/sigma) O^T`.
    unit_from_world: DMat3,
    amplitude: f64,
}

/// A blob seen along one ray: `peak exp(-|e|^2 (t - t_star)^2 / 2)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlobOnRay {
    /// The largest value on the whole line.
    pub peak: f64,
    /// Depth (mm) of that largest value.
    pub t_star_mm: f64,
    /// `|e|`, the inverse of the 1D standard deviation along the ray (1/mm).
    pub inv_width_per_mm: f64,
}

impl BlobOnRay {
    /// The value at depth `t_mm`.
    #[must_use]
    pub fn at(&self, t_mm: f64) -> f64 {
        let z = self.inv_width_per_mm * (t_mm - self.t_star_mm);
        self.peak * (-0.5 * z * z).exp()
    }

    /// The integral over `[lo, hi]` (ends may be infinite).
    #[must_use]
    pub fn integral(&self, lo: f64, hi: f64) -> f64 {
        let k = self.inv_width_per_mm / std::f64::consts::SQRT_2;
        let z0 = k * (lo - self.t_star_mm);
        let z1 = k * (hi - self.t_star_mm);
        self.peak * (std::f64::consts::PI / 2.0).sqrt() / self.inv_width_per_mm * erf_diff(z0, z1)
    }

    /// The maximum over `[lo, hi]`: at `t*` clamped into the range.
    #[must_use]
    pub fn max(&self, lo: f64, hi: f64) -> f64 {
        self.at(self.t_star_mm.clamp(lo, hi))
    }
}

/// `erf(b) - erf(a)` for `a <= b`, through `erfc` in the tails so that two values near +-1 never
/// cancel.
fn erf_diff(a: f64, b: f64) -> f64 {
    if a >= 0.0 {
        libm::erfc(a) - libm::erfc(b)
    } else if b <= 0.0 {
        libm::erfc(-b) - libm::erfc(-a)
    } else {
        libm::erf(b) + libm::erf(-a)
    }
}

impl GaussianBlob {
    /// A blob centred at `centre_mm` with standard deviation `sigma_mm[k]` along column `k` of
    /// `orientation` (a rotation matrix) and peak value `amplitude`.
    ///
    /// # Panics
    /// If a sigma is not positive and finite, `amplitude` is not finite, or `orientation` is not
    /// orthonormal to 1e-9.
    #[must_use]
    pub fn new(centre_mm: DVec3, sigma_mm: DVec3, orientation: DMat3, amplitude: f64) -> Self {
        assert!(
            sigma_mm.is_finite() && sigma_mm.min_element() > 0.0,
            "sigmas must be positive and finite: {sigma_mm}"
        );
        assert!(amplitude.is_finite(), "amplitude must be finite");
        assert!(
            (orientation.transpose() * orientation).abs_diff_eq(DMat3::IDENTITY, 1e-9),
            "orientation must be orthonormal: {orientation}"
        );
        Self {
            centre_mm,
            sigma_mm,
            unit_from_world: DMat3::from_diagonal(sigma_mm.recip()) * orientation.transpose(),
            amplitude,
        }
    }

    /// Centre (mm).
    #[must_use]
    pub fn centre_mm(&self) -> DVec3 {
        self.centre_mm
    }

    /// Standard deviations along the principal axes (mm).
    #[must_use]
    pub fn sigma_mm(&self) -> DVec3 {
        self.sigma_mm
    }

    /// Peak value.
    #[must_use]
    pub fn amplitude(&self) -> f64 {
        self.amplitude
    }

    /// The covariance `Sigma = O diag(sigma^2) O^T` (mm^2).
    #[must_use]
    pub fn covariance_mm2(&self) -> DMat3 {
        let u = self.unit_from_world;
        (u.transpose() * u).inverse()
    }

    /// The value at `x_mm`.
    #[must_use]
    #[inline]
    pub fn value_mm(&self, x_mm: DVec3) -> f64 {
        let y = self.unit_from_world * (x_mm - self.centre_mm);
        self.amplitude * (-0.5 * y.length_squared()).exp()
    }

    /// The volume integral `a (2 pi)^(3/2) sigma1 sigma2 sigma3` (value x mm^3).
    #[must_use]
    pub fn mass(&self) -> f64 {
        self.amplitude * (2.0 * std::f64::consts::PI).powf(1.5) * self.sigma_mm.element_product()
    }

    /// The blob restricted to `ray`, in closed form.
    #[must_use]
    pub fn on_ray(&self, ray: &Ray) -> BlobOnRay {
        let y0 = self.unit_from_world * (ray.origin_mm() - self.centre_mm);
        let e = self.unit_from_world * ray.dir();
        let e2 = e.length_squared();
        let q = e.cross(y0).length_squared() / e2;
        BlobOnRay {
            peak: self.amplitude * (-0.5 * q).exp(),
            t_star_mm: -e.dot(y0) / e2,
            inv_width_per_mm: e2.sqrt(),
        }
    }
}

/// A phantom made of Gaussian blobs on a zero background.
#[derive(Debug, Clone, PartialEq)]
pub struct BlobSet {
    blobs: Vec<GaussianBlob>,
}

impl BlobSet {
    /// The sum of `blobs`.
    ///
    /// # Panics
    /// If an amplitude is not positive: [`AnalyticProjection::ray_max`] relies on every blob being
    /// nonnegative.
    #[must_use]
    pub fn new(blobs: Vec<GaussianBlob>) -> Self {
        assert!(
            blobs.iter().all(|b| b.amplitude > 0.0),
            "blob amplitudes must be positive"
        );
        Self { blobs }
    }

    /// The blobs.
    #[must_use]
    pub fn blobs(&self) -> &[GaussianBlob] {
        &self.blobs
    }
}

impl BlobSet {
    /// Adds the blobs' values at the voxels of `row` to `acc`. Along a row a blob is a 1D Gaussian
    /// `P exp(-u^2 / 2)` with `u` in arithmetic progression of step `h`, so neighbours follow
    /// `f_{i+1} = f_i r_i`, `r_{i+1} = r_i exp(-h^2)` (and the mirror image going left): two
    /// multiplications per voxel instead of an exponential. Each block of [`BLOCK`] voxels starts
    /// from an exact value at its voxel nearest the peak and walks outwards, where values only fall,
    /// so nothing underflows before it should; the relative rounding error stays below about
    /// `BLOCK^2 eps / 2 ~ 1e-12`, far below float32 resolution.
    pub(crate) fn add_row(&self, row: &VoxelRow<'_>, acc: &mut [f64]) {
        let n = row.xs.len();
        let step = if n > 1 { row.xs[1] - row.xs[0] } else { 1.0 };
        let Some(line) = Ray::new(DVec3::new(0.0, row.y, row.z), DVec3::X) else {
            return;
        };
        for blob in &self.blobs {
            let on = blob.on_ray(&line);
            let h = on.inv_width_per_mm * step;
            let decay = (-h * h).exp();
            let nearest = ((on.t_star_mm - row.xs[0]) / step)
                .round()
                .clamp(0.0, (n - 1) as f64) as usize;
            for b0 in (0..n).step_by(BLOCK) {
                let b1 = (b0 + BLOCK).min(n);
                let k = nearest.clamp(b0, b1 - 1);
                let u = on.inv_width_per_mm * (row.xs[k] - on.t_star_mm);
                let start = on.peak * (-0.5 * u * u).exp();
                if start == 0.0 {
                    // Underflow at the block's largest value: the whole block is below 1e-308.
                    continue;
                }
                let (mut value, mut ratio) = (start, (-u * h - 0.5 * h * h).exp());
                for a in &mut acc[k..b1] {
                    *a += value;
                    value *= ratio;
                    ratio *= decay;
                }
                let (mut value, mut ratio) = (start, (u * h - 0.5 * h * h).exp());
                for a in acc[b0..k].iter_mut().rev() {
                    value *= ratio;
                    ratio *= decay;
                    *a += value;
                }
            }
        }
    }
}

/// Voxels per block of the Gaussian recurrence in [`BlobSet::add_row`].
const BLOCK: usize = 128;

impl AnalyticProjection for BlobSet {
    fn value_mm(&self, x_mm: DVec3) -> f64 {
        self.blobs.iter().map(|b| b.value_mm(x_mm)).sum()
    }

    fn background(&self) -> f64 {
        0.0
    }

    fn mass(&self) -> f64 {
        self.blobs.iter().map(GaussianBlob::mass).sum()
    }

    fn ray_sum(&self, ray: &Ray, depth: Option<DepthRange>) -> f64 {
        let (lo, hi) = DepthRange::bounds(depth);
        self.blobs
            .iter()
            .map(|b| b.on_ray(ray).integral(lo, hi))
            .sum()
    }

    /// The largest of the blobs' individual maxima on the ray, in closed form. This is the maximum of
    /// the sum when the blobs are far enough apart that wherever one is near its maximum the others
    /// are negligible; the built-in `blobs` phantom is laid out so that the difference stays below
    /// 1e-9 of the largest amplitude (its tests check that against a numerical maximization of the
    /// sum). It is a lower bound of the true maximum in every case, the blobs being positive.
    fn ray_max(&self, ray: &Ray, depth: Option<DepthRange>) -> f64 {
        let (lo, hi) = DepthRange::bounds(depth);
        self.blobs
            .iter()
            .map(|b| b.on_ray(ray).max(lo, hi))
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ellipsoid::orientation_zxz_deg;

    fn blob() -> GaussianBlob {
        GaussianBlob::new(
            DVec3::new(1.0, -2.0, 0.5),
            DVec3::new(1.5, 3.0, 0.8),
            orientation_zxz_deg(40.0, 65.0, -15.0),
            0.7,
        )
    }

    fn rays() -> impl Iterator<Item = Ray> {
        (0..25).map(|k| {
            let k = f64::from(k);
            Ray::new(
                DVec3::new(-3.0 + 0.25 * k, 2.0 - 0.2 * k, -7.0 + 0.1 * k),
                DVec3::new(0.3 - 0.02 * k, 0.5, 1.0),
            )
            .unwrap()
        })
    }

    /// Trapezoid rule with step `h` over `[lo, hi]`. For a Gaussian of width `w` on a wide enough
    /// interval its error is `~2 exp(-2 pi^2 w^2 / h^2)` (Poisson summation), i.e. none at `h = w/4`.
    fn trapezoid(f: impl Fn(f64) -> f64, lo: f64, hi: f64, h: f64) -> f64 {
        let n = ((hi - lo) / h).ceil() as usize;
        let h = (hi - lo) / n as f64;
        let inner: f64 = (1..n).map(|k| f(lo + k as f64 * h)).sum();
        h * (inner + 0.5 * (f(lo) + f(hi)))
    }

    #[test]
    fn line_integral_matches_quadrature() {
        let b = blob();
        for ray in rays() {
            let on = b.on_ray(&ray);
            // The 1D width along the ray is at least the smallest sigma (0.8 mm); 60 mm either side
            // of the closest approach is > 70 widths, beyond which the tail is below 1e-1000.
            let numeric = trapezoid(|t| b.value_mm(ray.at(t)), -60.0, 60.0, 0.05);
            let exact = on.integral(f64::NEG_INFINITY, f64::INFINITY);
            // Quadrature error ~exp(-2 pi^2 (0.8 / 0.05)^2), i.e. only rounding of ~2400 terms
            // (~1e-13 relative) remains; 1e-9 is the accuracy the phantom promises.
            assert!(
                (numeric - exact).abs() <= 1e-9 * exact.max(1e-300),
                "{numeric} vs {exact}"
            );
            // Finite ranges, including ones far in a tail where erf differences would cancel.
            for (lo, hi) in [
                (-1.0, 2.0),
                (on.t_star_mm + 3.0, 60.0),
                (-60.0, on.t_star_mm - 4.0),
            ] {
                let numeric = trapezoid(|t| b.value_mm(ray.at(t)), lo, hi, 1e-3);
                let exact = on.integral(lo, hi);
                // Trapezoid on a finite interval: error <= (hi - lo) h^2 max|f''| / 12 with
                // |f''| <= peak |e|^2 <= 0.7 / 0.8^2: 120 * 1e-6 * 1.1 / 12 ~ 1.1e-5 absolute,
                // so compare with that bound plus relative rounding.
                let bound = (hi - lo) * 1e-6 * 0.7 / 0.64 / 12.0 + 1e-12 * exact.abs();
                assert!(
                    (numeric - exact).abs() <= bound,
                    "[{lo}, {hi}]: {numeric} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn tail_integrals_keep_relative_accuracy() {
        // Both ends 7 and 8 widths out: erf(b) - erf(a) would be pure cancellation noise.
        let on = BlobOnRay {
            peak: 1.0,
            t_star_mm: 0.0,
            inv_width_per_mm: 1.0,
        };
        let got = on.integral(7.0, 8.0);
        // sqrt(pi/2) (erfc(7/sqrt2) - erfc(8/sqrt2)), evaluated with mpmath at 40 digits.
        let want = 3.206_454_945_164_579e-12;
        assert!((got - want).abs() < 1e-12 * want, "{got:e}");
        assert!((on.integral(-8.0, -7.0) - want).abs() < 1e-12 * want);
    }

    #[test]
    fn ray_maximum_matches_dense_sampling() {
        let b = blob();
        for ray in rays() {
            let on = b.on_ray(&ray);
            // Dense samples never exceed the closed-form maximum, and the best one is within
            // max|f''| h^2 / 8 of it (h = 1e-3 mm, |f''| <= peak |e|^2).
            let best = (0..120_000)
                .map(|k| b.value_mm(ray.at(-60.0 + f64::from(k) * 1e-3)))
                .fold(0.0, f64::max);
            let exact = on.max(f64::NEG_INFINITY, f64::INFINITY);
            let bound = exact * on.inv_width_per_mm.powi(2) * 1e-6 / 8.0;
            assert!(best <= exact * (1.0 + 1e-14), "{best} > {exact}");
            assert!(exact - best <= bound + 1e-15, "{best} vs {exact}");
        }
    }

    #[test]
    fn mass_and_covariance() {
        let b = blob();
        let cov = b.covariance_mm2();
        let det = cov.determinant();
        let want = 0.7 * (2.0 * std::f64::consts::PI).powf(1.5) * det.sqrt();
        assert!((b.mass() - want).abs() < 1e-12 * want);
        // Sigma^-1 = U^T U: the value at c + v is a exp(-v^T Sigma^-1 v / 2).
        let v = DVec3::new(0.4, -0.9, 0.3);
        let direct = 0.7 * (-0.5 * v.dot(cov.inverse() * v)).exp();
        assert!((b.value_mm(b.centre_mm() + v) - direct).abs() < 1e-14);
    }
}
