//! The output image lattice: `M1 x M2` pixels of spacing `(p1, p2)` mm, pixel `(u, v)` at
//! `s1 = (u - floor(M1/2)) p1`, `s2 = (v - floor(M2/2)) p2`.

use crate::{CoreError, Result, Rotation, Volume};

/// An image lattice. Validated: at least one pixel, positive finite spacing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageLattice {
    size: [usize; 2],
    pixel_mm: [f64; 2],
}

impl ImageLattice {
    /// Validates a lattice of `size = [M1, M2]` pixels of `pixel_mm = [p1, p2]`.
    ///
    /// # Errors
    /// [`CoreError::BadImageSize`] or [`CoreError::BadPixelSpacing`].
    pub fn new(size: [usize; 2], pixel_mm: [f64; 2]) -> Result<Self> {
        if size.contains(&0) || size[0].checked_mul(size[1]).is_none() {
            return Err(CoreError::BadImageSize(size[0], size[1]));
        }
        if !pixel_mm.iter().all(|p| p.is_finite() && *p > 0.0) {
            return Err(CoreError::BadPixelSpacing(pixel_mm[0], pixel_mm[1]));
        }
        Ok(Self { size, pixel_mm })
    }

    /// The default lattice of CONVENTIONS.md: pixel spacing as given (by default the smallest voxel
    /// spacing), and just enough pixels, rounded up to FFT-friendly sizes, that the image covers the
    /// projection of the whole volume box. The box is the support of the trilinear interpolant that
    /// every renderer integrates, the voxel centres widened by one voxel on each side, so transparent
    /// projections at the default size conserve mass.
    ///
    /// # Errors
    /// [`CoreError::BadPixelSpacing`] if `pixel_mm` is given and invalid.
    pub fn covering<T>(
        volume: &Volume<T>,
        rotation: &Rotation,
        pixel_mm: Option<[f64; 2]>,
    ) -> Result<Self> {
        let p = pixel_mm.unwrap_or([volume.spacing().min_mm(); 2]);
        if !p.iter().all(|x| x.is_finite() && *x > 0.0) {
            return Err(CoreError::BadPixelSpacing(p[0], p[1]));
        }
        let (lo, hi) = volume.centre_box_mm();
        let d = volume.spacing().mm();
        let lo = [0, 1, 2].map(|a| lo[a] - d[a]);
        let hi = [0, 1, 2].map(|a| hi[a] + d[a]);
        Self::new(covering_box_size(lo, hi, rotation, p), p)
    }

    /// `[M1, M2]`.
    #[must_use]
    pub fn size(&self) -> [usize; 2] {
        self.size
    }

    /// Number of pixels, `M1 M2`.
    #[must_use]
    pub fn len(&self) -> usize {
        self.size[0] * self.size[1]
    }

    /// Always false: a validated lattice has at least one pixel.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// `[p1, p2]` in mm.
    #[must_use]
    pub fn pixel_mm(&self) -> [f64; 2] {
        self.pixel_mm
    }

    /// `[floor(M1/2), floor(M2/2)]`: the pixel at image coordinate 0.
    #[must_use]
    pub fn centre(&self) -> [usize; 2] {
        self.size.map(|m| m / 2)
    }

    /// Image coordinates `(s1, s2)` in mm of pixel `(u, v)`.
    #[must_use]
    #[allow(clippy::cast_precision_loss)]
    pub fn position_mm(&self, u: usize, v: usize) -> [f64; 2] {
        let c = self.centre();
        [
            (u as f64 - c[0] as f64) * self.pixel_mm[0],
            (v as f64 - c[1] as f64) * self.pixel_mm[1],
        ]
    }

    /// The same lattice with other sizes and spacings scaled by `factor` (a preview at `factor < 1`
    /// covers the same field with fewer, coarser pixels).
    ///
    /// # Errors
    /// [`CoreError::BadImageSize`] if the factor is not positive.
    #[allow(
        clippy::cast_precision_loss,
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss
    )]
    pub fn scaled(&self, factor: f64) -> Result<Self> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(CoreError::BadImageSize(0, 0));
        }
        let size = self
            .size
            .map(|m| next_fft_size(((m as f64 * factor).ceil() as usize).max(1)));
        let pixel_mm = [0, 1].map(|a| self.pixel_mm[a] * self.size[a] as f64 / size[a] as f64);
        Self::new(size, pixel_mm)
    }
}

/// `[M1, M2]` of the smallest FFT-friendly centred lattice of spacing `pixel_mm` that covers the
/// projection of the axis-aligned box `[lo_mm, hi_mm]` (absolute mm) seen with `rotation`.
#[must_use]
pub fn covering_box_size(
    lo_mm: [f64; 3],
    hi_mm: [f64; 3],
    rotation: &Rotation,
    pixel_mm: [f64; 2],
) -> [usize; 2] {
    let mut range = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
    for corner in 0..8 {
        let x = glam::DVec3::from_array([0, 1, 2].map(|a| {
            if corner >> a & 1 == 0 {
                lo_mm[a]
            } else {
                hi_mm[a]
            }
        }));
        let s = rotation.view_from_world(x);
        for (axis, r) in range.iter_mut().enumerate() {
            r[0] = r[0].min(s[axis]);
            r[1] = r[1].max(s[axis]);
        }
    }
    [0, 1].map(|a| covering_size(range[a][0], range[a][1], pixel_mm[a]))
}

/// The smallest FFT-friendly `M` (see [`next_fft_size`]) whose centred lattice of spacing `p` covers
/// `[lo, hi]` mm: `floor(M/2) p >= -lo` and `(M - 1 - floor(M/2)) p >= hi`.
#[must_use]
#[allow(
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_precision_loss
)]
pub fn covering_size(lo: f64, hi: f64, p: f64) -> usize {
    // A hair of slack so that a box edge exactly on a pixel does not add a pixel from rounding.
    let eps = 1e-9;
    let neg = ((-lo / p) - eps).ceil().max(0.0) as usize;
    let pos = ((hi / p) - eps).ceil().max(0.0) as usize;
    let mut m = next_fft_size((neg + pos + 1).max(1));
    loop {
        let c = m / 2;
        if c >= neg && m - 1 - c >= pos {
            return m;
        }
        m = next_fft_size(m + 1);
    }
}

/// The smallest `m' >= m` whose prime factors are 2, 3 and 5 only (sizes rustfft handles fastest).
#[must_use]
pub fn next_fft_size(m: usize) -> usize {
    (m.max(1)..)
        .find(|&k| {
            let mut r = k;
            for f in [2, 3, 5] {
                while r % f == 0 {
                    r /= f;
                }
            }
            r == 1
        })
        .unwrap_or(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Angles, Dims, Spacing};

    #[test]
    fn fft_sizes() {
        assert_eq!(next_fft_size(1), 1);
        assert_eq!(next_fft_size(7), 8);
        assert_eq!(next_fft_size(97), 100);
        assert_eq!(next_fft_size(128), 128);
        assert_eq!(next_fft_size(257), 270);
    }

    #[test]
    fn pixel_positions() {
        let l = ImageLattice::new([5, 4], [0.5, 2.0]).unwrap();
        assert_eq!(l.position_mm(0, 0), [-1.0, -4.0]);
        assert_eq!(l.position_mm(2, 2), [0.0, 0.0]);
        assert_eq!(l.position_mm(4, 3), [1.0, 2.0]);
    }

    #[test]
    fn rejects_bad_lattices() {
        assert!(ImageLattice::new([0, 4], [1.0, 1.0]).is_err());
        assert!(ImageLattice::new([4, 4], [0.0, 1.0]).is_err());
        assert!(ImageLattice::new([4, 4], [1.0, f64::NAN]).is_err());
    }

    #[test]
    fn default_covers_projected_box() {
        let v =
            Volume::zeros(Dims::new([64, 64, 64]).unwrap(), Spacing::isotropic_mm(1.0)).unwrap();
        let axial = ImageLattice::covering(&v, &Rotation::identity(), None).unwrap();
        // Centres -32..31 widened by a voxel: -33..32 needs 33 and 32 pixels each side -> 66 -> 72.
        assert_eq!(axial.size(), [72, 72]);
        let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
        let oblique = ImageLattice::covering(&v, &r, None).unwrap();
        assert!(
            oblique.size()[0] > 72 && oblique.size()[0] <= 120,
            "{:?}",
            oblique.size()
        );
    }
}
