//! The output image lattice: `M1 x M2` pixels of spacing `(p1, p2)` mm, pixel `(u, v)` at
//! `s1 = (u - floor(M1/2)) p1`, `s2 = (v - floor(M2/2)) p2`.

use crate::{CoreError, Result, Rotation, Volume};

/// The most pixels an image lattice may have, `2^28` (1 GiB of `f32`). Far beyond any display, it
/// bounds every per-view buffer and loop, so that a request such as a pixel of `1e-30` mm gives an
/// error at once instead of a search or an allocation that never ends.
pub const MAX_IMAGE_PIXELS: usize = 1 << 28;

/// The largest size [`next_fft_size`] searches from, `2^32`: above it the 2-3-5-smooth numbers
/// thin out so that the search would run for hours. No lattice reaches it ([`MAX_IMAGE_PIXELS`]).
pub const MAX_FFT_SIZE: usize = 1 << 32;

/// An image lattice. Validated: at least one pixel, at most [`MAX_IMAGE_PIXELS`], positive finite
/// spacing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageLattice {
    size: [usize; 2],
    pixel_mm: [f64; 2],
}

impl ImageLattice {
    /// Validates a lattice of `size = [M1, M2]` pixels of `pixel_mm = [p1, p2]`.
    ///
    /// # Errors
    /// [`CoreError::BadImageSize`], [`CoreError::ImageTooLarge`] or [`CoreError::BadPixelSpacing`].
    pub fn new(size: [usize; 2], pixel_mm: [f64; 2]) -> Result<Self> {
        if size.contains(&0) {
            return Err(CoreError::BadImageSize(size[0], size[1]));
        }
        if size[0]
            .checked_mul(size[1])
            .is_none_or(|n| n > MAX_IMAGE_PIXELS)
        {
            return Err(CoreError::ImageTooLarge {
                pixels: [size[0] as f64, size[1] as f64],
                limit: MAX_IMAGE_PIXELS,
            });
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
    /// [`CoreError::BadPixelSpacing`] if `pixel_mm` is given and invalid,
    /// [`CoreError::ImageTooLarge`] if the covering image would have more than
    /// [`MAX_IMAGE_PIXELS`] pixels (pixels far finer than the volume).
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
        Self::new(covering_box_size(lo, hi, rotation, p)?, p)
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
    /// [`CoreError::BadImageSize`] if the factor is not positive, [`CoreError::ImageTooLarge`] if
    /// the scaled lattice would have more than [`MAX_IMAGE_PIXELS`] pixels.
    pub fn scaled(&self, factor: f64) -> Result<Self> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(CoreError::BadImageSize(0, 0));
        }
        let want = self.size.map(|m| (m as f64 * factor).ceil().max(1.0));
        let too_large = CoreError::ImageTooLarge {
            pixels: want,
            limit: MAX_IMAGE_PIXELS,
        };
        if want[0] * want[1] > MAX_IMAGE_PIXELS as f64 {
            return Err(too_large);
        }
        // Each side is at most MAX_IMAGE_PIXELS here, so the casts are exact.
        let [Some(m1), Some(m2)] = want.map(|m| next_fft_size(m as usize)) else {
            return Err(too_large);
        };
        let size = [m1, m2];
        let pixel_mm = [0, 1].map(|a| self.pixel_mm[a] * self.size[a] as f64 / size[a] as f64);
        Self::new(size, pixel_mm)
    }
}

/// `[M1, M2]` of the smallest FFT-friendly centred lattice of spacing `pixel_mm` that covers the
/// projection of the axis-aligned box `[lo_mm, hi_mm]` (absolute mm) seen with `rotation`.
///
/// # Errors
/// [`CoreError::ImageTooLarge`] if that lattice would have more than [`MAX_IMAGE_PIXELS`]
/// pixels; the errors of [`covering_size`] if the box or the spacing is not finite.
pub fn covering_box_size(
    lo_mm: [f64; 3],
    hi_mm: [f64; 3],
    rotation: &Rotation,
    pixel_mm: [f64; 2],
) -> Result<[usize; 2]> {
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
    let m1 = covering_size(range[0][0], range[0][1], pixel_mm[0])?;
    let m2 = covering_size(range[1][0], range[1][1], pixel_mm[1])?;
    if m1.saturating_mul(m2) > MAX_IMAGE_PIXELS {
        return Err(CoreError::ImageTooLarge {
            pixels: [m1 as f64, m2 as f64],
            limit: MAX_IMAGE_PIXELS,
        });
    }
    Ok([m1, m2])
}

/// The smallest FFT-friendly `M` (see [`next_fft_size`]) whose centred lattice of spacing `p` covers
/// `[lo, hi]` mm: `floor(M/2) p >= -lo` and `(M - 1 - floor(M/2)) p >= hi`.
///
/// # Errors
/// [`CoreError::ImageTooLarge`] if `M` would exceed [`MAX_IMAGE_PIXELS`] (the pixel count is
/// worked out in `f64` first, so a spacing of `1e-30` mm cannot overflow it),
/// [`CoreError::NotFinite`] or [`CoreError::BadPixelSpacing`] if `lo`, `hi` or `p` is not finite
/// (or `p` not positive).
pub fn covering_size(lo: f64, hi: f64, p: f64) -> Result<usize> {
    if !(p.is_finite() && p > 0.0) {
        return Err(CoreError::BadPixelSpacing(p, p));
    }
    for (what, value) in [
        ("the extent's low end (mm)", lo),
        ("the extent's high end (mm)", hi),
    ] {
        if !value.is_finite() {
            return Err(CoreError::NotFinite { what, value });
        }
    }
    // A hair of slack so that a box edge exactly on a pixel does not add a pixel from rounding.
    let eps = 1e-9;
    let neg = ((-lo / p) - eps).ceil().max(0.0);
    let pos = ((hi / p) - eps).ceil().max(0.0);
    let count = neg + pos + 1.0;
    let too_large = CoreError::ImageTooLarge {
        pixels: [count, 1.0],
        limit: MAX_IMAGE_PIXELS,
    };
    if count.is_nan() || count > MAX_IMAGE_PIXELS as f64 {
        return Err(too_large);
    }
    // All three are whole numbers of at most 2^28 here: the casts are exact.
    let (neg, pos) = (neg as usize, pos as usize);
    let mut m = next_fft_size(neg + pos + 1).ok_or(too_large.clone())?;
    loop {
        let c = m / 2;
        if c >= neg && m - 1 - c >= pos {
            return Ok(m);
        }
        m = next_fft_size(m + 1).ok_or(too_large.clone())?;
    }
}

/// The smallest `m' >= m` whose prime factors are 2, 3 and 5 only (sizes rustfft handles fastest),
/// or `None` if `m` exceeds [`MAX_FFT_SIZE`]. Such numbers lie within a few percent of each other
/// at the sizes an image or a padded volume takes, so the search is short.
#[must_use]
pub fn next_fft_size(m: usize) -> Option<usize> {
    if m > MAX_FFT_SIZE {
        return None;
    }
    (m.max(1)..=2 * MAX_FFT_SIZE).find(|&k| {
        let mut r = k;
        for f in [2, 3, 5] {
            while r % f == 0 {
                r /= f;
            }
        }
        r == 1
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Angles, Dims, Spacing};

    #[test]
    fn fft_sizes() {
        assert_eq!(next_fft_size(1), Some(1));
        assert_eq!(next_fft_size(7), Some(8));
        assert_eq!(next_fft_size(97), Some(100));
        assert_eq!(next_fft_size(128), Some(128));
        assert_eq!(next_fft_size(257), Some(270));
        assert_eq!(next_fft_size(MAX_FFT_SIZE), Some(MAX_FFT_SIZE));
        assert_eq!(next_fft_size(MAX_FFT_SIZE + 1), None);
        assert_eq!(next_fft_size(usize::MAX), None);
    }

    #[test]
    fn absurd_pixel_spacings_are_refused_at_once() {
        // Each of these once saturated the pixel count to usize::MAX and then searched forever.
        for p in [1e-30, 1e-300, f64::MIN_POSITIVE, 5e-324] {
            let err = covering_size(-16.0, 16.0, p).unwrap_err();
            assert!(matches!(err, CoreError::ImageTooLarge { .. }), "{err}");
        }
        assert!(covering_size(f64::NEG_INFINITY, 1.0, 1.0).is_err());
        assert!(covering_size(-1.0, f64::NAN, 1.0).is_err());
        let v =
            Volume::zeros(Dims::new([32, 32, 32]).unwrap(), Spacing::isotropic_mm(1.0)).unwrap();
        let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
        for p in [1e-6, 1e-30] {
            let err = ImageLattice::covering(&v, &r, Some([p, p])).unwrap_err();
            assert!(matches!(err, CoreError::ImageTooLarge { .. }), "{err}");
        }
        // Far from the limit on one side, beyond it in the product.
        let err = ImageLattice::covering(&v, &r, Some([1e-5, 1e-2])).unwrap_err();
        assert!(matches!(err, CoreError::ImageTooLarge { .. }), "{err}");
        // The largest lattice allowed, and one pixel more.
        assert!(ImageLattice::new([1, MAX_IMAGE_PIXELS], [1.0, 1.0]).is_ok());
        assert!(ImageLattice::new([2, MAX_IMAGE_PIXELS / 2 + 1], [1.0, 1.0]).is_err());
        assert!(ImageLattice::new([usize::MAX, 2], [1.0, 1.0]).is_err());
        let l = ImageLattice::new([1 << 14, 1 << 14], [1.0, 1.0]).unwrap();
        assert!(l.scaled(1.01).is_err());
        assert!(l.scaled(1e300).is_err());
        assert_eq!(l.scaled(0.5).unwrap().size(), [1 << 13, 1 << 13]);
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
