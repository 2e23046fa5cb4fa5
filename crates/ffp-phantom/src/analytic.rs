//! Exact projections of analytic phantoms: the references every renderer is measured against.
//!
//! The ray of pixel `(u, v)` is `t -> s1 r1 + s2 r2 + t r3` (CONVENTIONS.md), with `t` over all reals
//! or over a [`DepthRange`]. A transparent projection integrates `f - background` along it (value x mm),
//! so that phantoms with a nonzero background (air at -1000 HU) have finite projections; a MIP takes the
//! maximum of `f` itself. Images are `Vec<f64>` in row-major order: `M2` rows of `M1` columns, pixel
//! `(u, v)` at index `u + M1 v`.

use ffp_core::{ImageLattice, Rotation};
use glam::DVec3;
use rayon::prelude::*;

use crate::PhantomError;

/// A straight line `t -> origin + t dir` with a unit direction, `t` in mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    origin_mm: DVec3,
    dir: DVec3,
}

impl Ray {
    /// A ray through `origin_mm` along `dir` (normalized here); `None` if `dir` is zero or not finite.
    #[must_use]
    pub fn new(origin_mm: DVec3, dir: DVec3) -> Option<Self> {
        dir.try_normalize().map(|dir| Self { origin_mm, dir })
    }

    /// The ray of pixel `(u, v)` of `lattice` seen with `rotation`: origin `s1 r1 + s2 r2`, direction
    /// `r3`.
    #[must_use]
    pub fn through_pixel(rotation: &Rotation, lattice: &ImageLattice, u: usize, v: usize) -> Self {
        let [s1, s2] = lattice.position_mm(u, v);
        Self {
            origin_mm: rotation.world_from_view(s1, s2, 0.0),
            dir: rotation.view_dir(),
        }
    }

    /// The point at depth `t = 0`.
    #[must_use]
    pub fn origin_mm(&self) -> DVec3 {
        self.origin_mm
    }

    /// The unit direction.
    #[must_use]
    pub fn dir(&self) -> DVec3 {
        self.dir
    }

    /// The point at depth `t_mm`.
    #[must_use]
    pub fn at(&self, t_mm: f64) -> DVec3 {
        self.origin_mm + t_mm * self.dir
    }
}

/// A depth interval `[near, far]` (mm along the viewing direction) that limits a projection to a slab.
/// Ends may be infinite; `None` in the projection methods means the whole line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthRange {
    near_mm: f64,
    far_mm: f64,
}

impl DepthRange {
    /// The whole line, `(-inf, inf)`.
    pub const ALL: Self = Self {
        near_mm: f64::NEG_INFINITY,
        far_mm: f64::INFINITY,
    };

    /// A validated range.
    ///
    /// # Errors
    /// [`PhantomError::BadDepthRange`] if an end is NaN or `near_mm >= far_mm`.
    pub fn new(near_mm: f64, far_mm: f64) -> Result<Self, PhantomError> {
        // `<` is false for NaN, so this rejects NaN ends too.
        if near_mm < far_mm {
            Ok(Self { near_mm, far_mm })
        } else {
            Err(PhantomError::BadDepthRange(near_mm, far_mm))
        }
    }

    /// The near end (mm).
    #[must_use]
    pub fn near_mm(&self) -> f64 {
        self.near_mm
    }

    /// The far end (mm).
    #[must_use]
    pub fn far_mm(&self) -> f64 {
        self.far_mm
    }

    /// `[near, far]` of an optional range, the whole line for `None`.
    #[must_use]
    pub fn bounds(range: Option<Self>) -> (f64, f64) {
        let r = range.unwrap_or(Self::ALL);
        (r.near_mm, r.far_mm)
    }
}

/// A phantom with closed-form projections, placed in absolute coordinates (mm).
pub trait AnalyticProjection: Sync {
    /// The phantom function at an absolute position (mm). Generated volumes are this function sampled
    /// at the voxel centres.
    fn value_mm(&self, x_mm: DVec3) -> f64;

    /// The value the phantom takes outside a bounded support; transparent projections integrate
    /// `f - background`.
    fn background(&self) -> f64;

    /// The exact volume integral of `f - background` over all space (value x mm^3): what the transparent
    /// projection of the whole object integrates to over the image plane.
    fn mass(&self) -> f64;

    /// The exact line integral of `f - background` along `ray` over `depth` (value x mm).
    fn ray_sum(&self, ray: &Ray, depth: Option<DepthRange>) -> f64;

    /// The maximum of `f` along `ray` over `depth` (value); each phantom documents how exact it is.
    fn ray_max(&self, ray: &Ray, depth: Option<DepthRange>) -> f64;

    /// The transparent projection on `lattice` seen with `rotation` (value x mm), row-major.
    fn analytic_sum(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        depth: Option<DepthRange>,
    ) -> Vec<f64> {
        per_pixel(rotation, lattice, |ray| self.ray_sum(ray, depth))
    }

    /// The maximum intensity projection on `lattice` seen with `rotation` (value), row-major.
    fn analytic_mip(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        depth: Option<DepthRange>,
    ) -> Vec<f64> {
        per_pixel(rotation, lattice, |ray| self.ray_max(ray, depth))
    }

    /// The oblique slice (MPR) at depth `depth_mm`: `f` at `s1 r1 + s2 r2 + depth r3`, row-major.
    fn analytic_slice(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        depth_mm: f64,
    ) -> Vec<f64> {
        per_pixel(rotation, lattice, |ray| self.value_mm(ray.at(depth_mm)))
    }
}

/// Evaluates `f` on the ray of every pixel of `lattice`, in parallel over rows; row-major output.
pub fn per_pixel<F>(rotation: &Rotation, lattice: &ImageLattice, f: F) -> Vec<f64>
where
    F: Fn(&Ray) -> f64 + Sync,
{
    let [m1, _] = lattice.size();
    let mut image = vec![0.0; lattice.len()];
    image.par_chunks_mut(m1).enumerate().for_each(|(v, row)| {
        for (u, out) in row.iter_mut().enumerate() {
            *out = f(&Ray::through_pixel(rotation, lattice, u, v));
        }
    });
    image
}

#[cfg(test)]
mod tests {
    use super::*;
    use ffp_core::Angles;

    #[test]
    fn pixel_rays_follow_conventions() {
        let rotation = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
        let lattice = ImageLattice::new([5, 4], [0.5, 2.0]).unwrap();
        let ray = Ray::through_pixel(&rotation, &lattice, 4, 0);
        // s1 = (4 - 2) 0.5 = 1, s2 = (0 - 2) 2 = -4.
        let want = rotation.u_axis() - 4.0 * rotation.v_axis();
        assert!((ray.origin_mm() - want).length() < 1e-15);
        assert!((ray.dir() - rotation.view_dir()).length() < 1e-15);
        assert!((ray.at(3.0) - want - 3.0 * rotation.view_dir()).length() < 1e-14);
    }

    #[test]
    fn depth_ranges_validate() {
        assert!(DepthRange::new(-1.0, 1.0).is_ok());
        assert!(DepthRange::new(f64::NEG_INFINITY, 0.0).is_ok());
        assert!(DepthRange::new(1.0, 1.0).is_err());
        assert!(DepthRange::new(2.0, 1.0).is_err());
        assert!(DepthRange::new(f64::NAN, 1.0).is_err());
        assert_eq!(DepthRange::bounds(None), (f64::NEG_INFINITY, f64::INFINITY));
    }

    #[test]
    fn ray_new_rejects_zero_direction() {
        assert!(Ray::new(DVec3::ZERO, DVec3::ZERO).is_none());
        let r = Ray::new(DVec3::ONE, DVec3::new(0.0, 3.0, 4.0)).unwrap();
        assert!((r.dir().length() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn per_pixel_is_row_major() {
        let lattice = ImageLattice::new([3, 2], [1.0, 1.0]).unwrap();
        let img = per_pixel(&Rotation::identity(), &lattice, |ray| {
            ray.origin_mm().x + 10.0 * ray.origin_mm().y
        });
        // u = 0..3 -> s1 = -1, 0, 1; v = 0..2 -> s2 = -1, 0.
        assert_eq!(img, vec![-11.0, -10.0, -9.0, -1.0, 0.0, 1.0]);
    }
}
