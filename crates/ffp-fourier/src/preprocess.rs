//! Optional clean-up of the volume before its transform, and the support it leaves.
//!
//! By default the volume is projected as given (NaN, missing, counts as 0). The seed paper removed a
//! background level and thresholded to cure "milky" projections of MR angiograms; CT is best mapped
//! from Hounsfield units to attenuation so that air and the scanner's padding outside the
//! reconstruction circle (-2048, -3024) become 0 and the step at the volume's faces does not ring.

use rayon::prelude::*;

use ffp_core::Volume;

/// What to do to each voxel before the transform, in this order: NaN to 0; `threshold`; `background`;
/// `hounsfield`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Preprocess {
    /// Values below this (input units) become 0.
    pub threshold: Option<f32>,
    /// This level (input units) is subtracted and negative results become 0.
    pub background: Option<f32>,
    /// Map Hounsfield units to attenuation relative to water: `max(HU + 1000, 0) / 1000`, so air and
    /// anything below it (scanner padding) is 0 and water is 1.
    pub hounsfield: bool,
}

impl Preprocess {
    /// Whether anything is done besides NaN to 0.
    #[must_use]
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }

    /// The value one voxel contributes to the transform.
    #[inline]
    #[must_use]
    pub fn apply(&self, v: f32) -> f32 {
        if v.is_nan() {
            return 0.0;
        }
        let mut x = v;
        if let Some(t) = self.threshold
            && x < t
        {
            x = 0.0;
        }
        if let Some(b) = self.background {
            x = (x - b).max(0.0);
        }
        if self.hounsfield {
            x = ((x + 1000.0) / 1000.0).max(0.0);
        }
        x
    }
}

/// An axis-aligned box of voxels: `lo` and `size` per axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CropBox {
    /// First voxel index per axis.
    pub lo: [usize; 3],
    /// Number of voxels per axis (at least 1).
    pub size: [usize; 3],
}

impl CropBox {
    /// The whole volume.
    #[must_use]
    pub fn whole(dims: [usize; 3]) -> Self {
        Self {
            lo: [0; 3],
            size: dims,
        }
    }

    /// Voxels in the box.
    #[must_use]
    pub fn len(&self) -> usize {
        self.size.iter().product()
    }

    /// Never empty.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The bounding box of the voxels that contribute (nonzero after `pre`); a single centre voxel when
/// none does, so that an all-zero volume still has a (zero) spectrum.
#[must_use]
pub fn support(volume: &Volume<f32>, pre: &Preprocess) -> CropBox {
    let n = volume.dims().get();
    let plane = n[0] * n[1];
    let found = volume
        .data()
        .par_chunks(plane)
        .enumerate()
        .filter_map(|(i2, slice)| {
            let mut lo = [usize::MAX; 2];
            let mut hi = [0usize; 2];
            for (k, &v) in slice.iter().enumerate() {
                if pre.apply(v) != 0.0 {
                    let (i0, i1) = (k % n[0], k / n[0]);
                    lo = [lo[0].min(i0), lo[1].min(i1)];
                    hi = [hi[0].max(i0), hi[1].max(i1)];
                }
            }
            (lo[0] != usize::MAX).then_some(([lo[0], lo[1], i2], [hi[0], hi[1], i2]))
        })
        .reduce_with(|a, b| {
            (
                [a.0[0].min(b.0[0]), a.0[1].min(b.0[1]), a.0[2].min(b.0[2])],
                [a.1[0].max(b.1[0]), a.1[1].max(b.1[1]), a.1[2].max(b.1[2])],
            )
        });
    match found {
        Some((lo, hi)) => CropBox {
            lo,
            size: [0, 1, 2].map(|a| hi[a] - lo[a] + 1),
        },
        None => CropBox {
            lo: volume.dims().centre(),
            size: [1; 3],
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ffp_core::{Dims, Spacing};

    #[test]
    fn order_of_operations() {
        let p = Preprocess {
            threshold: Some(10.0),
            background: Some(4.0),
            hounsfield: false,
        };
        assert_eq!(p.apply(9.0), 0.0);
        assert_eq!(p.apply(12.0), 8.0);
        assert_eq!(p.apply(f32::NAN), 0.0);
        let hu = Preprocess {
            hounsfield: true,
            ..Preprocess::default()
        };
        assert_eq!(hu.apply(-1000.0), 0.0);
        assert_eq!(hu.apply(-3024.0), 0.0);
        assert_eq!(hu.apply(0.0), 1.0);
        assert_eq!(hu.apply(3000.0), 4.0);
    }

    #[test]
    fn support_box() {
        let dims = Dims::new([8, 7, 6]).unwrap();
        let v = Volume::from_fn(dims, Spacing::isotropic_mm(1.0), |i| {
            if i == [2, 3, 1] || i == [5, 4, 4] {
                1.0
            } else {
                0.0
            }
        })
        .unwrap();
        let b = support(&v, &Preprocess::default());
        assert_eq!(
            b,
            CropBox {
                lo: [2, 3, 1],
                size: [4, 2, 4]
            }
        );
        let zero = Volume::zeros(dims, Spacing::isotropic_mm(1.0)).unwrap();
        assert_eq!(support(&zero, &Preprocess::default()).size, [1, 1, 1]);
    }
}
