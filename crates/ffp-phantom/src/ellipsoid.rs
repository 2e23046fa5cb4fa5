//! Sums of constant-density ellipsoids and their exact projections.
//!
//! An ellipsoid with centre `c`, semi-axes `(a1, a2, a3)` along orthonormal directions `o1, o2, o3` is
//! the set `|U (x - c)| <= 1` with `U = diag(1/a) O^T`, which maps it onto the unit ball. On the ray
//! `x = o + t r` put `y0 = U (o - c)` and `e = U r`; then `|y0 + t e|^2 <= 1` between the roots of a
//! quadratic, and by Lagrange's identity its discriminant is `|e|^2 - |e x y0|^2`, so the chord is
//!
//! ```text
//! t_mid = -(e . y0) / |e|^2,   half = sqrt(|e|^2 - |e x y0|^2) / |e|^2,   chord = 2 half
//! ```
//!
//! with no cancellation between large terms for rays far from the centre. A rotated ellipsoid needs
//! nothing else: the rotation lives in `U`. The projection of a set is the sum of density x chord; the
//! maximum (and minimum) along a ray is exact too, because the function is piecewise constant along it.

use glam::{DMat3, DVec3};

use crate::analytic::{AnalyticProjection, DepthRange, Ray};
use crate::frame::VoxelRow;

/// One ellipsoid of constant (additive) density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    centre_mm: DVec3,
    semi_axes_mm: DVec3,
    /// `U = diag(1/a) O^T`: world offsets to the unit-ball frame.
    unit_from_world: DMat3,
    /// Half-sizes of the axis-aligned bounding box, for cheap rejection in point evaluation.
    half_box_mm: DVec3,
    density: f64,
}

impl Ellipsoid {
    /// An ellipsoid centred at `centre_mm` whose semi-axis `k` has length `semi_axes_mm[k]` along
    /// column `k` of `orientation` (a rotation matrix), adding `density` to every point inside.
    ///
    /// # Panics
    /// If a semi-axis is not positive and finite, or `orientation` is not orthonormal to 1e-9.
    #[must_use]
    pub fn new(centre_mm: DVec3, semi_axes_mm: DVec3, orientation: DMat3, density: f64) -> Self {
        assert!(
            semi_axes_mm.is_finite() && semi_axes_mm.min_element() > 0.0,
            "semi-axes must be positive and finite: {semi_axes_mm}"
        );
        assert!(
            (orientation.transpose() * orientation).abs_diff_eq(DMat3::IDENTITY, 1e-9),
            "orientation must be orthonormal: {orientation}"
        );
        let unit_from_world = DMat3::from_diagonal(semi_axes_mm.recip()) * orientation.transpose();
        // Row k of O diag(a) spans the ellipsoid's extent along world axis k.
        let scaled = orientation * DMat3::from_diagonal(semi_axes_mm);
        let half_box_mm = DVec3::new(
            scaled.row(0).length(),
            scaled.row(1).length(),
            scaled.row(2).length(),
        );
        Self {
            centre_mm,
            semi_axes_mm,
            unit_from_world,
            half_box_mm,
            density,
        }
    }

    /// Centre (mm).
    #[must_use]
    pub fn centre_mm(&self) -> DVec3 {
        self.centre_mm
    }

    /// Semi-axis lengths (mm).
    #[must_use]
    pub fn semi_axes_mm(&self) -> DVec3 {
        self.semi_axes_mm
    }

    /// The density added inside.
    #[must_use]
    pub fn density(&self) -> f64 {
        self.density
    }

    /// Volume `4/3 pi a1 a2 a3` (mm^3).
    #[must_use]
    pub fn volume_mm3(&self) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * self.semi_axes_mm.element_product()
    }

    /// Half-sizes of the axis-aligned box that holds the ellipsoid (mm).
    #[must_use]
    pub fn half_box_mm(&self) -> DVec3 {
        self.half_box_mm
    }

    /// Whether `x_mm` lies inside or on the surface.
    #[must_use]
    #[inline]
    pub fn contains(&self, x_mm: DVec3) -> bool {
        let w = x_mm - self.centre_mm;
        if w.abs().cmpgt(self.half_box_mm).any() {
            return false;
        }
        (self.unit_from_world * w).length_squared() <= 1.0
    }

    /// The quadratic form `|U (x - c)|^2`: below 1 inside, 1 on the surface.
    #[must_use]
    pub fn level(&self, x_mm: DVec3) -> f64 {
        (self.unit_from_world * (x_mm - self.centre_mm)).length_squared()
    }

    /// The depths `(t_in, t_out)` where `ray` enters and leaves, or `None` if it misses or only touches.
    #[must_use]
    pub fn chord(&self, ray: &Ray) -> Option<(f64, f64)> {
        self.chord_at_level(ray, 1.0)
    }

    /// The depths where `ray` crosses the level set `|U (x - c)|^2 = level` (the ellipsoid scaled by
    /// `sqrt(level)` about its centre).
    fn chord_at_level(&self, ray: &Ray, level: f64) -> Option<(f64, f64)> {
        let y0 = self.unit_from_world * (ray.origin_mm() - self.centre_mm);
        let e = self.unit_from_world * ray.dir();
        let e2 = e.length_squared();
        let disc = level * e2 - e.cross(y0).length_squared();
        if disc <= 0.0 {
            return None;
        }
        let t_mid = -e.dot(y0) / e2;
        let half = disc.sqrt() / e2;
        Some((t_mid - half, t_mid + half))
    }
}

/// A phantom made of additive ellipsoids on a constant background.
#[derive(Debug, Clone, PartialEq)]
pub struct EllipsoidSet {
    ellipsoids: Vec<Ellipsoid>,
    background: f64,
}

impl EllipsoidSet {
    /// The function `background + sum of the densities of the ellipsoids that contain x`.
    #[must_use]
    pub fn new(ellipsoids: Vec<Ellipsoid>, background: f64) -> Self {
        Self {
            ellipsoids,
            background,
        }
    }

    /// The ellipsoids.
    #[must_use]
    pub fn ellipsoids(&self) -> &[Ellipsoid] {
        &self.ellipsoids
    }

    /// Adds the densities of the ellipsoids containing each voxel of `row` to `acc`, in table order,
    /// with the same point test as [`AnalyticProjection::value_mm`] (so `background + acc[i]` equals
    /// it bit for bit), testing only the voxels near each ellipsoid's chord of the row.
    pub(crate) fn add_row(&self, row: &VoxelRow<'_>, acc: &mut [f64]) {
        let Some(line) = Ray::new(DVec3::new(0.0, row.y, row.z), DVec3::X) else {
            return;
        };
        for e in &self.ellipsoids {
            // Voxels outside a slightly larger level set are outside, voxels inside a slightly
            // smaller one are inside: the margin of 1e-9 in the level dwarfs its rounding error
            // (~1e-15), so only the few voxels between the two need the point test.
            let Some((t0, t1)) = e.chord_at_level(&line, 1.0 + 1e-9) else {
                continue;
            };
            let inside = e
                .chord_at_level(&line, 1.0 - 1e-9)
                .map_or(0..0, |(s0, s1)| row.index_range_within(s0, s1));
            for i in row.index_range(t0, t1) {
                if inside.contains(&i) || e.contains(row.at(i)) {
                    acc[i] += e.density;
                }
            }
        }
    }

    /// The chords of `ray` clipped to `[lo, hi]`, as `(t_in, t_out, density)`, only those of positive
    /// length.
    fn clipped_chords(&self, ray: &Ray, lo: f64, hi: f64) -> Vec<(f64, f64, f64)> {
        self.ellipsoids
            .iter()
            .filter_map(|e| {
                let (t0, t1) = e.chord(ray)?;
                let (t0, t1) = (t0.max(lo), t1.min(hi));
                (t1 > t0).then_some((t0, t1, e.density))
            })
            .collect()
    }

    /// The smallest and largest value of the function along `ray` over `depth`, exactly: along a line
    /// the function is constant between consecutive chord ends, so it is evaluated once on every such
    /// piece (at its midpoint, which makes the values at the surfaces themselves, a set of measure
    /// zero, irrelevant). The background counts wherever no chord covers part of the range.
    #[must_use]
    pub fn ray_extremes(&self, ray: &Ray, depth: Option<DepthRange>) -> (f64, f64) {
        let (lo, hi) = DepthRange::bounds(depth);
        let chords = self.clipped_chords(ray, lo, hi);
        let mut ends: Vec<f64> = chords.iter().flat_map(|&(a, b, _)| [a, b]).collect();
        ends.sort_by(f64::total_cmp);
        let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut visit = |value: f64| {
            min = min.min(value);
            max = max.max(value);
        };
        match (ends.first(), ends.last()) {
            (Some(&first), Some(&last)) => {
                if lo < first || last < hi {
                    visit(self.background);
                }
            }
            _ => visit(self.background),
        }
        for pair in ends.windows(2) {
            if pair[1] > pair[0] {
                let mid = 0.5 * (pair[0] + pair[1]);
                let inside: f64 = chords
                    .iter()
                    .filter(|&&(a, b, _)| a < mid && mid < b)
                    .map(|&(_, _, d)| d)
                    .sum();
                visit(self.background + inside);
            }
        }
        (min, max)
    }
}

impl AnalyticProjection for EllipsoidSet {
    fn value_mm(&self, x_mm: DVec3) -> f64 {
        self.background
            + self
                .ellipsoids
                .iter()
                .filter(|e| e.contains(x_mm))
                .map(|e| e.density)
                .sum::<f64>()
    }

    fn background(&self) -> f64 {
        self.background
    }

    fn mass(&self) -> f64 {
        self.ellipsoids
            .iter()
            .map(|e| e.density * e.volume_mm3())
            .sum()
    }

    fn ray_sum(&self, ray: &Ray, depth: Option<DepthRange>) -> f64 {
        let (lo, hi) = DepthRange::bounds(depth);
        self.ellipsoids
            .iter()
            .filter_map(|e| {
                let (t0, t1) = e.chord(ray)?;
                Some(e.density * (t1.min(hi) - t0.max(lo)).max(0.0))
            })
            .sum()
    }

    /// Exact (see [`EllipsoidSet::ray_extremes`]).
    fn ray_max(&self, ray: &Ray, depth: Option<DepthRange>) -> f64 {
        self.ray_extremes(ray, depth).1
    }
}

/// A rotation matrix from intrinsic Z-X-Z Euler angles in degrees (columns are the rotated axes).
#[must_use]
pub fn orientation_zxz_deg(phi: f64, theta: f64, psi: f64) -> DMat3 {
    DMat3::from_euler(
        glam::EulerRot::ZXZ,
        phi.to_radians(),
        theta.to_radians(),
        psi.to_radians(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tilted() -> Ellipsoid {
        Ellipsoid::new(
            DVec3::new(3.0, -2.0, 1.0),
            DVec3::new(9.0, 4.0, 2.5),
            orientation_zxz_deg(35.0, 50.0, -20.0),
            1.5,
        )
    }

    /// The slow twin of `chord`: bisection on the point test `level(x) = 1`, which uses neither the
    /// quadratic's coefficients nor the discriminant.
    fn chord_by_bisection(e: &Ellipsoid, ray: &Ray) -> Option<(f64, f64)> {
        // A fine scan finds one inside sample (chords shorter than the step would be missed and show
        // up as a disagreement), then bisection walks to each surface crossing.
        let reach = e.semi_axes_mm().max_element() * 2.0 + ray.origin_mm().distance(e.centre_mm());
        let n = 200_000;
        let step = 2.0 * reach / f64::from(n);
        let inside = (0..=n)
            .map(|k| -reach + f64::from(k) * step)
            .find(|&t| e.level(ray.at(t)) < 1.0)?;
        let root = |mut a: f64, mut b: f64| {
            // level(a) < 1 <= level(b), or the reverse; keep the sign change bracketed.
            let a_in = e.level(ray.at(a)) < 1.0;
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if (e.level(ray.at(m)) < 1.0) == a_in {
                    a = m;
                } else {
                    b = m;
                }
            }
            0.5 * (a + b)
        };
        Some((root(inside, -reach), root(inside, reach)))
    }

    #[test]
    fn chord_matches_bisection_on_rotated_ellipsoid() {
        let e = tilted();
        let (mut hits, mut misses) = (0, 0);
        let dir = DVec3::new(0.3, -0.2, 1.0).normalize_or_zero();
        let (b1, b2) = dir.any_orthonormal_pair();
        for (i, j) in (-4..=4).flat_map(|i| (-4..=4).map(move |j| (i, j))) {
            // A 9 x 9 grid of parallel rays 2.1 mm apart across the ellipsoid's shadow and beyond.
            let offset = 2.1 * (f64::from(i) * b1 + f64::from(j) * b2);
            let ray = Ray::new(e.centre_mm() + offset - 30.0 * dir, dir).unwrap();
            let want = chord_by_bisection(&e, &ray);
            let got = e.chord(&ray);
            match (got, want) {
                (Some(g), Some(w)) => {
                    hits += 1;
                    // Bisection to 2^-200 of the bracket leaves only rounding of `level` near the
                    // surface: |d level / dt| >= ~1e-3 per mm on these rays, level is exact to ~1e-16,
                    // so the roots agree to ~1e-12 mm; 1e-9 mm leaves room for grazing rays.
                    assert!((g.0 - w.0).abs() < 1e-9, "ray {i},{j}: {g:?} vs {w:?}");
                    assert!((g.1 - w.1).abs() < 1e-9, "ray {i},{j}: {g:?} vs {w:?}");
                }
                (None, None) => misses += 1,
                other => panic!("ray {i},{j}: hit disagreement {other:?}"),
            }
        }
        assert!(hits >= 10 && misses >= 10, "{hits} hits, {misses} misses");
    }

    #[test]
    fn sphere_chord_by_hand() {
        let s = Ellipsoid::new(DVec3::ZERO, DVec3::splat(5.0), DMat3::IDENTITY, 2.0);
        // Offset 3 from the centre: half chord 4.
        let ray = Ray::new(DVec3::new(3.0, 0.0, -100.0), DVec3::Z).unwrap();
        let (a, b) = s.chord(&ray).unwrap();
        assert!(
            (a - 96.0).abs() < 1e-12 && (b - 104.0).abs() < 1e-12,
            "{a} {b}"
        );
        let set = EllipsoidSet::new(vec![s], 0.0);
        assert!((set.ray_sum(&ray, None) - 16.0).abs() < 1e-12);
        let slab = DepthRange::new(100.0, 200.0).ok();
        assert!((set.ray_sum(&ray, slab) - 8.0).abs() < 1e-12);
        assert!(
            s.chord(&Ray::new(DVec3::new(5.0, 0.0, 0.0), DVec3::Z).unwrap())
                .is_none()
        );
    }

    #[test]
    fn extremes_of_nested_set_by_hand() {
        // A ball of 1 with a hole of -0.75 and a bright spot of +2 off the axis of the test ray.
        let set = EllipsoidSet::new(
            vec![
                Ellipsoid::new(DVec3::ZERO, DVec3::splat(10.0), DMat3::IDENTITY, 1.0),
                Ellipsoid::new(DVec3::ZERO, DVec3::splat(3.0), DMat3::IDENTITY, -0.75),
                Ellipsoid::new(
                    DVec3::new(6.0, 0.0, 0.0),
                    DVec3::splat(1.0),
                    DMat3::IDENTITY,
                    2.0,
                ),
            ],
            -1.0,
        );
        let ray = Ray::new(DVec3::new(0.0, 0.0, -50.0), DVec3::Z).unwrap();
        assert_eq!(set.ray_extremes(&ray, None), (-1.0, 0.0));
        // A slab inside the hole sees only the hole.
        let hole = DepthRange::new(49.0, 51.0).ok();
        assert_eq!(set.ray_extremes(&ray, hole), (-0.75, -0.75));
        let bright = Ray::new(DVec3::new(6.0, 0.0, -50.0), DVec3::Z).unwrap();
        assert_eq!(set.ray_extremes(&bright, None), (-1.0, 2.0));
        let miss = Ray::new(DVec3::new(60.0, 0.0, 0.0), DVec3::Z).unwrap();
        assert_eq!(set.ray_extremes(&miss, None), (-1.0, -1.0));
        // Point values agree with the pieces.
        assert_eq!(set.value_mm(DVec3::ZERO), -0.75);
        assert_eq!(set.value_mm(DVec3::new(6.0, 0.0, 0.5)), 2.0);
        assert_eq!(set.value_mm(DVec3::new(0.0, 5.0, 0.0)), 0.0);
    }

    #[test]
    fn bounding_box_holds_the_ellipsoid() {
        let e = tilted();
        // Points on the surface: c + O diag(a) n for unit n.
        let scaled = e.unit_from_world.inverse();
        for k in 0..500 {
            let z = -1.0 + 2.0 * (f64::from(k) + 0.5) / 500.0;
            let phi = f64::from(k) * 2.399_963;
            let n = DVec3::new(
                (1.0 - z * z).sqrt() * phi.cos(),
                (1.0 - z * z).sqrt() * phi.sin(),
                z,
            );
            let w = scaled * n;
            assert!((e.level(e.centre_mm() + w) - 1.0).abs() < 1e-12);
            assert!(
                w.abs().cmple(e.half_box_mm() + 1e-12).all(),
                "{w} {}",
                e.half_box_mm()
            );
        }
    }
}
