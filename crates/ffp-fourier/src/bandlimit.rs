//! The band limit of a pixel lattice, applied to an image rendered on a finer one.
//!
//! At pixels coarser than the voxels, Fourier projection gives the *band-limited* projection:
//! CONVENTIONS.md's exact answer keeps the plane frequencies `k = a / (M1 p1) r1 + b / (M2 p2) r2`
//! with `a` in `[-floor(M1/2), M1 - floor(M1/2))` (likewise `b`) and nothing finer, so a pixel is
//! the projection low-passed at the lattice's Nyquist frequency, the smooth (area-averaged) value.
//! A ray caster point-samples: at 4 mm pixels through 1 mm voxels its pixels alias the finer
//! detail, and the two images differ by that aliasing (a relative L2 of 0.59 on the blobs phantom
//! at 4 mm pixels), not by either method's error.
//!
//! [`band_limit`] gives a point-sampling renderer the same band limit: render on a lattice `K1 x K2`
//! times finer (pixels `p_a / K_a`, no coarser than the voxels; [`fine_lattice`] picks it), whose
//! pixel centres include every coarse one; take its 2D DFT, which approximates the continuous
//! projection's transform up to the fine lattice's own aliasing; keep the coarse lattice's
//! frequencies; and transform back on the coarse lattice. The result is CONVENTIONS.md's band-limited
//! answer computed from ray-cast samples: the mass `sum P p1 p2` is the fine image's exactly, and
//! an image that is already band-limited to the coarse lattice is returned at its coarse samples.

use std::sync::Arc;

use num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use ffp_core::{CoreError, ImageLattice, Limits, Rotation, Volume};

use crate::{FourierError, Result};

type C64 = Complex<f64>;

/// The finer lattice on which to render for the band limit of `coarse`: factors
/// `K_a = ceil(p_a / finest_mm)` (at least 1) and the lattice of `M_a K_a` pixels of `p_a / K_a` mm.
/// Its pixel `K_a u + (floor(M_a K_a / 2) - K_a floor(M_a / 2))` sits exactly on coarse pixel `u`.
///
/// # Errors
/// [`CoreError::BadPixelSpacing`] for a `finest_mm` that is not positive and finite,
/// [`CoreError::ImageTooLarge`] if the fine lattice would have too many pixels.
pub fn fine_lattice(coarse: &ImageLattice, finest_mm: f64) -> Result<([usize; 2], ImageLattice)> {
    if !(finest_mm.is_finite() && finest_mm > 0.0) {
        return Err(CoreError::BadPixelSpacing(finest_mm, finest_mm).into());
    }
    let p = coarse.pixel_mm();
    let m = coarse.size();
    let mut factor = [1usize; 2];
    for a in 0..2 {
        // A hair of slack, so that a pixel of exactly K voxels gives K, not K + 1.
        let k = (p[a] / finest_mm * (1.0 - 1e-12)).ceil().max(1.0);
        if k > ffp_core::lattice::MAX_IMAGE_PIXELS as f64 {
            return Err(CoreError::ImageTooLarge {
                pixels: [m[0] as f64 * k, m[1] as f64 * k],
                limit: ffp_core::lattice::MAX_IMAGE_PIXELS,
            }
            .into());
        }
        factor[a] = k as usize;
    }
    let size = [0, 1].map(|a| m[a].saturating_mul(factor[a]));
    let pixel = [0, 1].map(|a| p[a] / factor[a] as f64);
    Ok((factor, ImageLattice::new(size, pixel)?))
}

/// Applies the band limit of the `coarse` lattice to `fine`, an image (row-major, `M2 K2` rows of
/// `M1 K1`) rendered on the lattice [`fine_lattice`] gives for it with `factor = [K1, K2]`, and
/// returns the coarse image (row-major, `M2` rows of `M1`).
///
/// # Errors
/// [`CoreError::OutputLength`] if `fine` is not one value per fine pixel,
/// [`CoreError::TooMuchMemory`] if the transforms' buffers do not fit.
pub fn band_limit(
    fine: &[f32],
    factor: [usize; 2],
    coarse: &ImageLattice,
    limits: &Limits,
) -> Result<Vec<f32>> {
    let [m1, m2] = coarse.size();
    let [k1, k2] = factor;
    let (n1, n2) = (m1 * k1, m2 * k2);
    if fine.len() != n1 * n2 {
        return Err(CoreError::OutputLength {
            m1: n1,
            m2: n2,
            got: fine.len(),
        }
        .into());
    }
    let bytes = ((n1 * n2 + m1 * m2) as u64).saturating_mul(16);
    limits.check("the band limit's transforms", bytes)?;
    let mut planner = FftPlanner::<f64>::new();

    // The fine image with its centre pixel (floor(N/2) on each axis) moved to index 0, so that the
    // DFT's phases are those of the conventions' centred image coordinates.
    let (c1, c2) = (n1 / 2, n2 / 2);
    let mut grid = limits.alloc("the band limit's transforms", n1 * n2, C64::default())?;
    for (v, row) in fine.chunks_exact(n1).enumerate() {
        let dst = ((v + n2 - c2) % n2) * n1;
        for (u, &x) in row.iter().enumerate() {
            grid[dst + (u + n1 - c1) % n1] = C64::new(f64::from(x), 0.0);
        }
    }
    fft_2d(
        &mut grid,
        [n1, n2],
        &planner.plan_fft_forward(n1),
        &planner.plan_fft_forward(n2),
    );

    // The coarse lattice's frequencies a in [-floor(M1/2), M1 - floor(M1/2)), b likewise; the DFT
    // index of frequency a is a mod N on the fine grid and a mod M on the coarse one.
    let (f1, f2) = (m1 / 2, m2 / 2);
    let mut band = limits.alloc("the band limit's transforms", m1 * m2, C64::default())?;
    let norm = 1.0 / (n1 * n2) as f64;
    for jb in 0..m2 {
        let b = jb as i64 - f2 as i64;
        let src_row = b.rem_euclid(n2 as i64) as usize * n1;
        let dst_row = b.rem_euclid(m2 as i64) as usize * m1;
        for ja in 0..m1 {
            let a = ja as i64 - f1 as i64;
            band[dst_row + a.rem_euclid(m1 as i64) as usize] =
                grid[src_row + a.rem_euclid(n1 as i64) as usize] * norm;
        }
    }
    drop(grid);
    fft_2d(
        &mut band,
        [m1, m2],
        &planner.plan_fft_inverse(m1),
        &planner.plan_fft_inverse(m2),
    );

    // Back to the conventions' pixel order; the real part, as the exact answer takes it (the
    // unpaired Nyquist row and column of an even size have no conjugate partner).
    let mut out = limits.alloc("the band-limited image", m1 * m2, 0.0f32)?;
    for (v, row) in out.chunks_exact_mut(m1).enumerate() {
        let src = ((v + m2 - f2) % m2) * m1;
        for (u, x) in row.iter_mut().enumerate() {
            *x = band[src + (u + m1 - f1) % m1].re as f32;
        }
    }
    Ok(out)
}

/// What [`band_limited`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BandLimitReport {
    /// `[K1, K2]`: how many times finer the rendered lattice was along each image axis.
    pub factor: [usize; 2],
    /// `[M1, M2]` of the coarse lattice band-limited (the request, widened to cover the volume's
    /// projection so that nothing beyond the field wraps in, as Fourier projection does).
    pub computed_size: [usize; 2],
    /// `[M1 K1, M2 K2]`: the lattice rendered.
    pub rendered_size: [usize; 2],
}

/// Renders `lattice` band-limited: `render` is called once with the fine lattice (pixels no coarser
/// than the volume's smallest spacing, covering the volume's projection seen with `rotation` as
/// well as the request), its image is band-limited to the lattice's pixels by [`band_limit`], and
/// the request's field is cut out, centred as Fourier projection centres it.
///
/// # Errors
/// Whatever `render` returns, and the errors of [`fine_lattice`] and [`band_limit`].
pub fn band_limited<E: From<FourierError>>(
    volume: &Volume<f32>,
    rotation: &Rotation,
    lattice: &ImageLattice,
    limits: &Limits,
    render: impl FnOnce(&ImageLattice) -> std::result::Result<Vec<f32>, E>,
) -> std::result::Result<(Vec<f32>, BandLimitReport), E> {
    let req = lattice.size();
    let pixel = lattice.pixel_mm();
    let cover =
        ImageLattice::covering(volume, rotation, Some(pixel)).map_err(FourierError::from)?;
    let size = [0, 1].map(|a| req[a].max(cover.size()[a]));
    let wide = ImageLattice::new(size, pixel).map_err(FourierError::from)?;
    let (factor, fine) = fine_lattice(&wide, volume.spacing().min_mm())?;
    let image = render(&fine)?;
    let full = band_limit(&image, factor, &wide, limits)?;
    let report = BandLimitReport {
        factor,
        computed_size: size,
        rendered_size: fine.size(),
    };
    if size == req {
        return Ok((full, report));
    }
    let [m1, m2] = req;
    let off = [size[0] / 2 - m1 / 2, size[1] / 2 - m2 / 2];
    let mut out = limits
        .alloc("the band-limited image", m1 * m2, 0.0f32)
        .map_err(FourierError::from)?;
    for (v, row) in out.chunks_exact_mut(m1).enumerate() {
        let src = (v + off[1]) * size[0] + off[0];
        row.copy_from_slice(&full[src..src + m1]);
    }
    Ok((out, report))
}

/// In-place 2D DFT of a row-major `n[1] x n[0]` grid: rows with `row`, then columns with `col`.
fn fft_2d(data: &mut [C64], n: [usize; 2], row: &Arc<dyn Fft<f64>>, col: &Arc<dyn Fft<f64>>) {
    let [n1, n2] = n;
    for r in data.chunks_exact_mut(n1) {
        row.process(r);
    }
    let mut column = vec![C64::default(); n2];
    for j in 0..n1 {
        for (i, c) in column.iter_mut().enumerate() {
            *c = data[i * n1 + j];
        }
        col.process(&mut column);
        for (i, c) in column.iter().enumerate() {
            data[i * n1 + j] = *c;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trigonometric polynomial inside the coarse band, sampled on the fine lattice, comes back
    /// as its samples on the coarse lattice; the mass is kept exactly.
    #[test]
    fn band_limited_images_come_back_at_their_coarse_samples() {
        for (m, p, finest) in [
            ([12, 10], [4.0, 3.0], 1.0),
            ([9, 7], [2.5, 2.5], 1.0),
            ([8, 8], [1.0, 1.0], 1.0),
            ([15, 6], [3.0, 1.5], 0.7),
        ] {
            let coarse = ImageLattice::new(m, p).unwrap();
            let (factor, fine) = fine_lattice(&coarse, finest).unwrap();
            assert!(fine.pixel_mm().iter().all(|&q| q <= finest + 1e-12));
            // Frequencies strictly inside the coarse band (cycles per mm).
            let (fa, fb) = (1.0 / (m[0] as f64 * p[0]), 2.0 / (m[1] as f64 * p[1]));
            let f = |s: [f64; 2]| {
                let t = std::f64::consts::TAU;
                3.0 + (t * fa * s[0]).cos() + 0.5 * (t * (fa * s[0] + fb * s[1])).sin()
            };
            let sample = |l: &ImageLattice| -> Vec<f32> {
                let [w, h] = l.size();
                (0..h)
                    .flat_map(|v| (0..w).map(move |u| (u, v)))
                    .map(|(u, v)| f(l.position_mm(u, v)) as f32)
                    .collect()
            };
            let got = band_limit(&sample(&fine), factor, &coarse, &Limits::system()).unwrap();
            let want = sample(&coarse);
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 1e-5, "{m:?} {p:?}: {g} vs {w}");
            }
        }
    }

    #[test]
    fn mass_is_kept_and_aliasing_removed() {
        // One bright fine pixel (a point): band-limited it spreads, but keeps its mass.
        let coarse = ImageLattice::new([8, 6], [4.0, 4.0]).unwrap();
        let (factor, fine) = fine_lattice(&coarse, 1.0).unwrap();
        assert_eq!(factor, [4, 4]);
        let [w, h] = fine.size();
        let mut img = vec![0.0f32; w * h];
        img[7 * w + 13] = 16.0;
        let got = band_limit(&img, factor, &coarse, &Limits::system()).unwrap();
        let mass = |v: &[f32], q: f64| v.iter().map(|&x| f64::from(x)).sum::<f64>() * q * q;
        // Computed in f64 and rounded to float32 once per pixel.
        assert!((mass(&got, 4.0) - mass(&img, 1.0)).abs() < 1e-6 * mass(&img, 1.0));
        // The coarse pixels sit on every fourth fine one (offset 0 here): point-sampling them
        // would miss the point at fine column 13 entirely; the band limit does not.
        assert!(got.iter().any(|&x| x > 0.1));
    }

    #[test]
    fn rejects_bad_requests() {
        let coarse = ImageLattice::new([8, 6], [4.0, 4.0]).unwrap();
        assert!(fine_lattice(&coarse, 0.0).is_err());
        assert!(fine_lattice(&coarse, f64::NAN).is_err());
        assert!(fine_lattice(&coarse, 1e-30).is_err());
        assert!(band_limit(&[0.0; 7], [4, 4], &coarse, &Limits::system()).is_err());
    }
}
