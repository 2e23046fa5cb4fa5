//! Volumes: dimensions, spacing and samples in the conventions' layout.
//!
//! Element `A[i1, i2, i3]` is stored at `i1 + n1 * (i2 + n2 * i3)` (first index fastest), and voxel
//! `i` sits at `x_a = (i_a - floor(n_a / 2)) * d_a` millimetres, so voxel `floor(n / 2)` is the origin.

use rayon::prelude::*;

use crate::memory::{Limits, bytes_for};
use crate::{CoreError, Result};

/// Validated volume dimensions `(n1, n2, n3)`: none is zero and their product fits in `usize`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Dims([usize; 3]);

impl Dims {
    /// Validates dimensions.
    ///
    /// # Errors
    /// [`CoreError::ZeroDimension`] or [`CoreError::DimensionOverflow`].
    pub fn new(n: [usize; 3]) -> Result<Self> {
        if n.contains(&0) {
            return Err(CoreError::ZeroDimension(n[0], n[1], n[2]));
        }
        n[0].checked_mul(n[1])
            .and_then(|p| p.checked_mul(n[2]))
            .ok_or(CoreError::DimensionOverflow(n[0], n[1], n[2]))?;
        Ok(Self(n))
    }

    /// The three sizes.
    #[must_use]
    pub fn get(self) -> [usize; 3] {
        self.0
    }

    /// Number of voxels.
    #[must_use]
    pub fn len(self) -> usize {
        self.0[0] * self.0[1] * self.0[2]
    }

    /// Always false: validated dimensions hold at least one voxel.
    #[must_use]
    pub fn is_empty(self) -> bool {
        false
    }

    /// Linear index of `(i1, i2, i3)`.
    #[must_use]
    #[inline]
    pub fn index(self, i: [usize; 3]) -> usize {
        i[0] + self.0[0] * (i[1] + self.0[1] * i[2])
    }

    /// The array index of the origin voxel, `floor(n / 2)` per axis.
    #[must_use]
    pub fn centre(self) -> [usize; 3] {
        self.0.map(|n| n / 2)
    }

    /// Bytes needed to hold one element of type `T` per voxel.
    #[must_use]
    pub fn bytes_for<T>(self) -> u64 {
        bytes_for::<T>(self.len())
    }
}

impl std::fmt::Display for Dims {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}x{}", self.0[0], self.0[1], self.0[2])
    }
}

/// Validated voxel spacing in millimetres: positive and finite on every axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spacing([f64; 3]);

impl Spacing {
    /// Validates a spacing.
    ///
    /// # Errors
    /// [`CoreError::BadSpacing`] unless every component is positive and finite.
    pub fn new(d_mm: [f64; 3]) -> Result<Self> {
        if d_mm.iter().all(|d| d.is_finite() && *d > 0.0) {
            Ok(Self(d_mm))
        } else {
            Err(CoreError::BadSpacing(d_mm))
        }
    }

    /// 1 mm on every axis.
    #[must_use]
    pub fn isotropic_mm(d: f64) -> Self {
        Self([d; 3])
    }

    /// The three spacings in mm.
    #[must_use]
    pub fn mm(self) -> [f64; 3] {
        self.0
    }

    /// The smallest spacing, in mm.
    #[must_use]
    pub fn min_mm(self) -> f64 {
        self.0[0].min(self.0[1]).min(self.0[2])
    }

    /// Voxel volume `d1 d2 d3` in mm^3.
    #[must_use]
    pub fn voxel_volume_mm3(self) -> f64 {
        self.0[0] * self.0[1] * self.0[2]
    }
}

/// Memory another owner keeps alive and lends to a [`Volume`] read-only: a NumPy array held by
/// the Python package, a memory map. The owner promises that the slice stays valid and unchanged
/// while it is shared.
pub type SharedSamples<T> = std::sync::Arc<dyn AsRef<[T]> + Send + Sync>;

/// Where a volume's samples live.
#[derive(Clone)]
enum Samples<T> {
    /// The volume's own vector.
    Owned(Vec<T>),
    /// Borrowed from another owner, without a copy.
    Shared(SharedSamples<T>),
}

impl<T> Samples<T> {
    fn as_slice(&self) -> &[T] {
        match self {
            Self::Owned(v) => v,
            Self::Shared(s) => (**s).as_ref(),
        }
    }
}

/// A 3D volume of samples with spacing. `T` is `f32` for image-space data.
///
/// Construction validates dimensions, memory and (for `f32`) values, so kernels that take a
/// `Volume` need no checks of their own. The samples are the volume's own vector
/// ([`Volume::from_vec`]) or another owner's memory ([`Volume::from_shared`]); either way they
/// are read-only.
#[derive(Clone)]
pub struct Volume<T> {
    dims: Dims,
    spacing: Spacing,
    data: Samples<T>,
}

impl<T> std::fmt::Debug for Volume<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Volume")
            .field("dims", &self.dims)
            .field("spacing", &self.spacing)
            .field("shared", &matches!(self.data, Samples::Shared(_)))
            .finish_non_exhaustive()
    }
}

impl<T: PartialEq> PartialEq for Volume<T> {
    fn eq(&self, other: &Self) -> bool {
        self.dims == other.dims
            && self.spacing == other.spacing
            && self.data.as_slice() == other.data.as_slice()
    }
}

impl<T> Volume<T> {
    /// Dimensions.
    #[must_use]
    pub fn dims(&self) -> Dims {
        self.dims
    }

    /// Voxel spacing.
    #[must_use]
    pub fn spacing(&self) -> Spacing {
        self.spacing
    }

    /// Samples in the conventions' order.
    #[must_use]
    pub fn data(&self) -> &[T] {
        self.data.as_slice()
    }

    /// Whether the samples are another owner's memory ([`Volume::from_shared`]).
    #[must_use]
    pub fn is_shared(&self) -> bool {
        matches!(self.data, Samples::Shared(_))
    }

    /// Takes the samples out: the volume's own vector, or a copy of shared samples.
    #[must_use]
    pub fn into_data(self) -> Vec<T>
    where
        T: Clone,
    {
        match self.data {
            Samples::Owned(v) => v,
            Samples::Shared(s) => (*s).as_ref().to_vec(),
        }
    }

    /// The absolute position (mm) of voxel `i`: `(i_a - floor(n_a/2)) * d_a`.
    #[must_use]
    pub fn position_mm(&self, i: [usize; 3]) -> [f64; 3] {
        let c = self.dims.centre();
        let d = self.spacing.mm();
        [0, 1, 2].map(|a| (i[a] as f64 - c[a] as f64) * d[a])
    }

    /// The box spanned by the voxel centres, `(min, max)` corners in absolute mm.
    #[must_use]
    pub fn centre_box_mm(&self) -> ([f64; 3], [f64; 3]) {
        let n = self.dims.get();
        (
            self.position_mm([0, 0, 0]),
            self.position_mm([n[0] - 1, n[1] - 1, n[2] - 1]),
        )
    }
}

impl Volume<f32> {
    /// Wraps samples in a volume, rejecting infinite values (NaN is allowed and means missing).
    ///
    /// # Errors
    /// [`CoreError::LengthMismatch`] or [`CoreError::InfiniteValue`].
    pub fn from_vec(dims: Dims, spacing: Spacing, data: Vec<f32>) -> Result<Self> {
        check_samples(dims, &data)?;
        Ok(Self {
            dims,
            spacing,
            data: Samples::Owned(data),
        })
    }

    /// Wraps another owner's samples without copying them (a NumPy array's memory), after the
    /// same checks as [`Volume::from_vec`].
    ///
    /// # Errors
    /// [`CoreError::LengthMismatch`] or [`CoreError::InfiniteValue`].
    pub fn from_shared(dims: Dims, spacing: Spacing, data: SharedSamples<f32>) -> Result<Self> {
        check_samples(dims, (*data).as_ref())?;
        Ok(Self {
            dims,
            spacing,
            data: Samples::Shared(data),
        })
    }

    /// Builds a volume by evaluating `f(i1, i2, i3)` at every voxel, in parallel over slices.
    ///
    /// # Errors
    /// [`CoreError::TooMuchMemory`] before allocating (against the memory the system has
    /// available, [`Limits::system`]; readers and phantoms check their caller's budget first), or [`CoreError::InfiniteValue`] if `f`
    /// returns an infinite value.
    pub fn from_fn<F>(dims: Dims, spacing: Spacing, f: F) -> Result<Self>
    where
        F: Fn([usize; 3]) -> f32 + Sync,
    {
        let n = dims.get();
        let mut data = Limits::system().alloc("volume", dims.len(), 0.0_f32)?;
        data.par_chunks_mut(n[0])
            .enumerate()
            .for_each(|(row, out)| {
                let (i2, i3) = (row % n[1], row / n[1]);
                for (i1, v) in out.iter_mut().enumerate() {
                    *v = f([i1, i2, i3]);
                }
            });
        Self::from_vec(dims, spacing, data)
    }

    /// A volume of zeros, after checking the memory it needs against [`Limits::system`].
    ///
    /// # Errors
    /// [`CoreError::TooMuchMemory`].
    pub fn zeros(dims: Dims, spacing: Spacing) -> Result<Self> {
        Ok(Self {
            dims,
            spacing,
            data: Samples::Owned(Limits::system().alloc("volume", dims.len(), 0.0)?),
        })
    }

    /// Sample at an array index. NaN means missing.
    ///
    /// # Panics
    /// If the index is outside the volume.
    #[must_use]
    #[inline]
    pub fn at(&self, i: [usize; 3]) -> f32 {
        self.data()[self.dims.index(i)]
    }

    /// Statistics of the finite samples (computed in parallel, sums in f64).
    #[must_use]
    pub fn stats(&self) -> VolumeStats {
        let identity = || VolumeStats {
            min: f32::INFINITY,
            max: f32::NEG_INFINITY,
            sum: 0.0,
            nan_count: 0,
        };
        self.data()
            .par_chunks(1 << 16)
            .map(|chunk| {
                let mut s = identity();
                for &v in chunk {
                    if v.is_nan() {
                        s.nan_count += 1;
                    } else {
                        s.min = s.min.min(v);
                        s.max = s.max.max(v);
                        s.sum += f64::from(v);
                    }
                }
                s
            })
            .reduce(identity, |a, b| VolumeStats {
                min: a.min.min(b.min),
                max: a.max.max(b.max),
                sum: a.sum + b.sum,
                nan_count: a.nan_count + b.nan_count,
            })
    }

    /// `sum over voxels of A * d1 d2 d3` (NaN as 0): the mass every transparent projection of the
    /// whole volume must integrate to.
    #[must_use]
    pub fn mass(&self) -> f64 {
        self.stats().sum * self.spacing.voxel_volume_mm3()
    }
}

/// One sample a voxel, none infinite (NaN is allowed and means missing).
fn check_samples(dims: Dims, data: &[f32]) -> Result<()> {
    if data.len() != dims.len() {
        return Err(CoreError::LengthMismatch {
            dims: dims.get(),
            want: dims.len(),
            got: data.len(),
        });
    }
    if let Some(k) = data.par_iter().position_first(|v| v.is_infinite()) {
        let n = dims.get();
        return Err(CoreError::InfiniteValue {
            index: [k % n[0], (k / n[0]) % n[1], k / (n[0] * n[1])],
            value: data[k],
        });
    }
    Ok(())
}

/// Value statistics of a volume, NaN voxels excluded from all but `nan_count`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeStats {
    /// Smallest finite value (`+inf` if every voxel is NaN).
    pub min: f32,
    /// Largest finite value (`-inf` if every voxel is NaN).
    pub max: f32,
    /// Sum of finite values, in f64.
    pub sum: f64,
    /// Number of NaN (missing) voxels.
    pub nan_count: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dims_validation() {
        assert!(matches!(
            Dims::new([0, 4, 4]),
            Err(CoreError::ZeroDimension(..))
        ));
        assert!(matches!(
            Dims::new([usize::MAX, 2, 1]),
            Err(CoreError::DimensionOverflow(..))
        ));
        let d = Dims::new([3, 4, 5]).unwrap();
        assert_eq!(d.len(), 60);
        assert_eq!(d.index([1, 2, 3]), 1 + 3 * (2 + 4 * 3));
        assert_eq!(d.centre(), [1, 2, 2]);
    }

    #[test]
    fn spacing_validation() {
        assert!(Spacing::new([1.0, 0.0, 1.0]).is_err());
        assert!(Spacing::new([1.0, f64::NAN, 1.0]).is_err());
        assert!(Spacing::new([1.0, f64::INFINITY, 1.0]).is_err());
        assert!(Spacing::new([0.3, 0.3, 5.0]).is_ok());
    }

    #[test]
    fn rejects_infinite_counts_nan() {
        let d = Dims::new([2, 2, 2]).unwrap();
        let s = Spacing::isotropic_mm(1.0);
        let mut data = vec![1.0; 8];
        data[5] = f32::INFINITY;
        let err = Volume::from_vec(d, s, data.clone()).unwrap_err();
        assert_eq!(
            err,
            CoreError::InfiniteValue {
                index: [1, 0, 1],
                value: f32::INFINITY
            }
        );
        data[5] = f32::NAN;
        data[6] = -3.0;
        let v = Volume::from_vec(d, s, data).unwrap();
        let st = v.stats();
        assert_eq!((st.nan_count, st.min, st.max), (1, -3.0, 1.0));
        assert!((st.sum - 3.0).abs() < 1e-12);
    }

    #[test]
    fn shared_samples_are_not_copied_and_checked_alike() {
        let d = Dims::new([2, 2, 2]).unwrap();
        let s = Spacing::isotropic_mm(1.0);
        let samples: std::sync::Arc<Vec<f32>> =
            std::sync::Arc::new((0..8).map(|k| k as f32).collect());
        let v = Volume::from_shared(d, s, samples.clone()).unwrap();
        assert!(v.is_shared());
        assert_eq!(v.data().as_ptr(), samples.as_ptr());
        assert_eq!(v, Volume::from_vec(d, s, samples.to_vec()).unwrap());
        assert_eq!(v.clone().into_data(), *samples);
        let bad: std::sync::Arc<Vec<f32>> = std::sync::Arc::new(vec![0.0, f32::NEG_INFINITY]);
        assert!(matches!(
            Volume::from_shared(d, s, bad),
            Err(CoreError::LengthMismatch { .. })
        ));
    }

    #[test]
    fn length_mismatch() {
        let d = Dims::new([2, 2, 2]).unwrap();
        assert!(matches!(
            Volume::from_vec(d, Spacing::isotropic_mm(1.0), vec![0.0; 7]),
            Err(CoreError::LengthMismatch { .. })
        ));
    }

    #[test]
    fn positions_follow_conventions() {
        let d = Dims::new([4, 5, 1]).unwrap();
        let v = Volume::zeros(d, Spacing::new([0.5, 2.0, 3.0]).unwrap()).unwrap();
        assert_eq!(v.position_mm([0, 0, 0]), [-1.0, -4.0, 0.0]);
        assert_eq!(v.position_mm([2, 2, 0]), [0.0, 0.0, 0.0]);
        assert_eq!(v.position_mm([3, 4, 0]), [0.5, 4.0, 0.0]);
    }

    #[test]
    fn from_fn_layout() {
        let d = Dims::new([3, 4, 5]).unwrap();
        let v = Volume::from_fn(d, Spacing::isotropic_mm(1.0), |i| {
            (i[0] + 10 * i[1] + 100 * i[2]) as f32
        })
        .unwrap();
        assert_eq!(v.at([2, 3, 4]), 432.0);
        assert_eq!(v.data()[d.index([1, 2, 3])], 321.0);
    }
}
