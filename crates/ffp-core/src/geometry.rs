//! View geometry exactly as `CONVENTIONS.md` states it.
//!
//! Angles `(alpha, beta, gamma)` in degrees give `R = R1(alpha) R2(beta) R3(gamma)` in the seed paper's
//! row-vector convention; the rows `r1, r2, r3` of `R` are the image's u axis, v axis and the viewing
//! direction in absolute (mm) coordinates. The point at image coordinates `(s1, s2)` and depth `t` is
//! `x = s1 r1 + s2 r2 + t r3`.
//!
//! The paper's scaling matrices are `S_S = diag(d1, d2, d3)` (mm per sample) and
//! `S_R = diag(p1, p2, 1)` (mm per image unit; depth is measured in mm). In the row-vector
//! convention an image point `y = (u, v, t)` (pixel units, depth in mm, relative to the centre) lands
//! at sample index `i = y T` with `T = S_R R S_S^-1`. By the linear transformation theorem of the
//! Fourier transform, a plane frequency `nu` (cycles per image unit) corresponds to the sample
//! frequency `kappa = nu T^-T` (cycles per sample), and spectra scale by `|det T^-1|`.

use glam::{DMat3, DVec3};

use crate::{CoreError, Result, Spacing};

/// View angles in degrees, validated finite.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Angles {
    /// Rotation about the first axis, degrees.
    pub alpha_deg: f64,
    /// Rotation about the second axis, degrees.
    pub beta_deg: f64,
    /// Rotation about the third axis, degrees.
    pub gamma_deg: f64,
}

impl Angles {
    /// Validated angles.
    ///
    /// # Errors
    /// [`CoreError::BadAngles`] if any is not finite.
    pub fn new(alpha_deg: f64, beta_deg: f64, gamma_deg: f64) -> Result<Self> {
        let a = [alpha_deg, beta_deg, gamma_deg];
        if a.iter().all(|x| x.is_finite()) {
            Ok(Self {
                alpha_deg,
                beta_deg,
                gamma_deg,
            })
        } else {
            Err(CoreError::BadAngles(a))
        }
    }

    /// The three angles as an array.
    #[must_use]
    pub fn to_array(self) -> [f64; 3] {
        [self.alpha_deg, self.beta_deg, self.gamma_deg]
    }
}

/// `(cos, sin)` of an angle in degrees, exact at multiples of 90 degrees so that axis-aligned views
/// are exactly axis-aligned (`f64::sin(PI)` is 1.2e-16, not 0).
#[must_use]
pub fn cos_sin_deg(angle_deg: f64) -> (f64, f64) {
    let r = angle_deg.rem_euclid(360.0);
    if r == 0.0 {
        (1.0, 0.0)
    } else if r == 90.0 {
        (0.0, 1.0)
    } else if r == 180.0 {
        (-1.0, 0.0)
    } else if r == 270.0 {
        (0.0, -1.0)
    } else {
        let (s, c) = r.to_radians().sin_cos();
        (c, s)
    }
}

/// A rotation given by its rows `r1, r2, r3` (u axis, v axis, viewing direction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotation {
    rows: [DVec3; 3],
}

impl Rotation {
    /// `R = R1(alpha) R2(beta) R3(gamma)` from CONVENTIONS.md.
    #[must_use]
    pub fn from_angles(angles: Angles) -> Self {
        let (ca, sa) = cos_sin_deg(angles.alpha_deg);
        let (cb, sb) = cos_sin_deg(angles.beta_deg);
        let (cc, sc) = cos_sin_deg(angles.gamma_deg);
        let r1 = paper_matrix([[1.0, 0.0, 0.0], [0.0, ca, sa], [0.0, -sa, ca]]);
        let r2 = paper_matrix([[cb, 0.0, -sb], [0.0, 1.0, 0.0], [sb, 0.0, cb]]);
        let r3 = paper_matrix([[cc, sc, 0.0], [-sc, cc, 0.0], [0.0, 0.0, 1.0]]);
        Self::from_paper_matrix(r1 * r2 * r3)
    }

    /// Rotation from a matrix in the paper's element order (`m.row(i)` is `r_{i+1}`).
    #[must_use]
    pub fn from_paper_matrix(m: DMat3) -> Self {
        Self {
            rows: [m.row(0), m.row(1), m.row(2)],
        }
    }

    /// A rotation from its rows `r1` (u axis), `r2` (v axis), `r3` (viewing direction) in
    /// absolute coordinates. Rows orthonormal to 1e-12 are kept as they are (so
    /// `from_rows(r.rows())` is `r` exactly); others are re-orthonormalized (Gram-Schmidt from
    /// `r3`, then `r1`), so that the rounding of a matrix computed elsewhere (a viewer's camera)
    /// does not reach the renderers.
    ///
    /// # Errors
    /// [`CoreError::NotARotation`] unless the rows are orthonormal to within 1e-6 with
    /// determinant +1 (a mirror is not a view).
    pub fn from_rows(rows: [[f64; 3]; 3]) -> Result<Self> {
        let [a, b, c] = rows.map(DVec3::from_array);
        let bad = || CoreError::NotARotation(rows);
        if !rows.iter().flatten().all(|x| x.is_finite()) {
            return Err(bad());
        }
        let tol = 1e-6;
        let unit = [a, b, c].iter().all(|v| (v.length() - 1.0).abs() < tol);
        let orthogonal = a.dot(b).abs() < tol && a.dot(c).abs() < tol && b.dot(c).abs() < tol;
        if !(unit && orthogonal && a.cross(b).dot(c) > 0.0) {
            return Err(bad());
        }
        let exact = [a, b, c]
            .iter()
            .all(|v| (v.length_squared() - 1.0).abs() < 1e-12)
            && a.dot(b).abs() < 1e-12
            && a.dot(c).abs() < 1e-12
            && b.dot(c).abs() < 1e-12;
        if exact {
            return Ok(Self { rows: [a, b, c] });
        }
        let r3 = c.normalize_or_zero();
        let r1 = (a - r3 * a.dot(r3)).normalize_or_zero();
        let r2 = r3.cross(r1);
        Ok(Self { rows: [r1, r2, r3] })
    }

    /// The identity: u along the first array axis, v along the second, rays along the third.
    #[must_use]
    pub fn identity() -> Self {
        Self {
            rows: [DVec3::X, DVec3::Y, DVec3::Z],
        }
    }

    /// The image u axis in absolute coordinates.
    #[must_use]
    pub fn u_axis(&self) -> DVec3 {
        self.rows[0]
    }

    /// The image v axis in absolute coordinates.
    #[must_use]
    pub fn v_axis(&self) -> DVec3 {
        self.rows[1]
    }

    /// The viewing (ray) direction in absolute coordinates.
    #[must_use]
    pub fn view_dir(&self) -> DVec3 {
        self.rows[2]
    }

    /// The rows `r1, r2, r3`.
    #[must_use]
    pub fn rows(&self) -> [DVec3; 3] {
        self.rows
    }

    /// `R` as a matrix with the paper's element order (`m.row(i)` is `r_{i+1}`).
    #[must_use]
    pub fn paper_matrix(&self) -> DMat3 {
        DMat3::from_cols(self.rows[0], self.rows[1], self.rows[2]).transpose()
    }

    /// This view after turning the object by `angle_deg` about the image's v axis (the screen's
    /// vertical): rows `c r1 + s r3`, `r2`, `c r3 - s r1` (`c, s` the angle's cosine and sine), so
    /// that at +90 degrees the rays run along `-r1`: from an anterior view, the view from the
    /// patient's left. Exact at multiples of 90 degrees ([`cos_sin_deg`]).
    #[must_use]
    pub fn turned_about_v(&self, angle_deg: f64) -> Self {
        let (c, s) = cos_sin_deg(angle_deg);
        let [r1, r2, r3] = self.rows;
        Self {
            rows: [c * r1 + s * r3, r2, c * r3 - s * r1],
        }
    }

    /// Absolute position of image coordinates `(s1, s2)` mm at depth `t` mm.
    #[must_use]
    pub fn world_from_view(&self, s1: f64, s2: f64, t: f64) -> DVec3 {
        s1 * self.rows[0] + s2 * self.rows[1] + t * self.rows[2]
    }

    /// Image coordinates `(s1, s2, t)` of an absolute position.
    #[must_use]
    pub fn view_from_world(&self, x: DVec3) -> DVec3 {
        DVec3::new(
            self.rows[0].dot(x),
            self.rows[1].dot(x),
            self.rows[2].dot(x),
        )
    }
}

/// The angles of a rotation: the inverse of `R = R1(alpha) R2(beta) R3(gamma)`, with `beta` in
/// `[-90, 90]` and, at gimbal lock (`beta = +-90`), `gamma = 0`.
///
/// Multiplied out, `R[0][2] = -sin b`, `R[0][0] = cos b cos c`, `R[0][1] = cos b sin c`,
/// `R[1][2] = sin a cos b` and `R[2][2] = cos a cos b`. At `sin b = 1`, `R[1][0] = sin(a - c)` and
/// `R[1][1] = cos(a - c)`; at `sin b = -1`, `R[1][0] = -sin(a + c)` and `R[1][1] = cos(a + c)`.
#[must_use]
pub fn angles_of(rotation: &Rotation) -> Angles {
    let m = rotation.paper_matrix();
    let e = |i: usize, j: usize| m.row(i)[j];
    let sb = (-e(0, 2)).clamp(-1.0, 1.0);
    let (a, b, c) = if sb.abs() < 1.0 - 1e-12 {
        (e(1, 2).atan2(e(2, 2)), sb.asin(), e(0, 1).atan2(e(0, 0)))
    } else if sb > 0.0 {
        (e(1, 0).atan2(e(1, 1)), std::f64::consts::FRAC_PI_2, 0.0)
    } else {
        ((-e(1, 0)).atan2(e(1, 1)), -std::f64::consts::FRAC_PI_2, 0.0)
    };
    Angles {
        alpha_deg: tidy_deg(a.to_degrees()),
        beta_deg: tidy_deg(b.to_degrees()),
        gamma_deg: tidy_deg(c.to_degrees()),
    }
}

/// Rounds angles within 1e-9 degree of a whole number to it, so that turning back to a standard
/// view lands on exact multiples of 90 degrees (which ffp-core evaluates exactly).
#[must_use]
pub fn tidy_deg(x: f64) -> f64 {
    let r = x.round();
    let x = if (x - r).abs() < 1e-9 { r } else { x };
    if x == 0.0 { 0.0 } else { x }
}

/// Coordinates within this of an integer are snapped to it by [`snap`]: 1e-9 voxel, far below any
/// interpolation error.
pub const SNAP: f64 = 1e-9;

/// `x` snapped to the nearest integer if it lies within [`SNAP`] of it. The candidate integer is
/// `(x + 1.5 2^52) - 1.5 2^52`, the nearest integer for `|x| < 2^51` in two additions (ties go to
/// even, unlike libm's `round`, a call here; a tie is half a voxel from any integer, where both
/// leave `x` unchanged). For larger `|x|`, NaN and infinities the candidate is `x` itself or
/// differs from it by at least an ulp of `x`, far more than [`SNAP`], so `x` is returned as is.
#[inline(always)]
#[must_use]
pub fn snap(x: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    // The sign keeps -0.0 (and values a hair below 0) snapping to -0.0, as `round` does.
    let r = ((x + MAGIC) - MAGIC).copysign(x);
    if (x - r).abs() < SNAP { r } else { x }
}

/// Builds a `DMat3` whose `(i, j)` element is `m[i][j]`, so that the paper's formulas read as written.
#[must_use]
pub fn paper_matrix(m: [[f64; 3]; 3]) -> DMat3 {
    DMat3::from_cols_array_2d(&m).transpose()
}

/// The row-vector product `v M` of the paper's convention.
#[must_use]
pub fn row_times(v: DVec3, m: DMat3) -> DVec3 {
    m.transpose() * v
}

/// The paper's view transform for one volume spacing, image pixel spacing and rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewTransform {
    /// The rotation `R`.
    pub rotation: Rotation,
    /// Voxel spacing `(d1, d2, d3)` mm.
    pub spacing: Spacing,
    /// Pixel spacing `(p1, p2)` mm.
    pub pixel_mm: [f64; 2],
}

impl ViewTransform {
    /// The view of `rotation` on pixels of `pixel_mm` through a volume of `spacing`.
    #[must_use]
    pub fn new(rotation: Rotation, spacing: Spacing, pixel_mm: [f64; 2]) -> Self {
        Self {
            rotation,
            spacing,
            pixel_mm,
        }
    }

    /// The paper's `T = S_R R S_S^-1` (`S_R = diag(p1, p2, 1)`, `S_S = diag(d1, d2, d3)`): image
    /// units (row vector `(u, v, t)`, pixels and mm) to voxel index offsets. Its rows are
    /// [`ViewTransform::voxel_steps`] and `r3 / d`.
    #[must_use]
    pub fn t(&self) -> DMat3 {
        let s_r = DMat3::from_diagonal(DVec3::new(self.pixel_mm[0], self.pixel_mm[1], 1.0));
        let s_s = DMat3::from_diagonal(DVec3::from_array(self.spacing.mm()));
        s_r * self.rotation.paper_matrix() * s_s.inverse()
    }

    /// `T^-T = S_R^-1 R S_S`: plane frequency (cycles per image unit, row vector) to voxel
    /// frequency (cycles per sample). Its rows, times the padded size over the image size, are
    /// [`ViewTransform::kspace_steps`].
    #[must_use]
    pub fn t_inv_transpose(&self) -> DMat3 {
        let s_r = DMat3::from_diagonal(DVec3::new(self.pixel_mm[0], self.pixel_mm[1], 1.0));
        let s_s = DMat3::from_diagonal(DVec3::from_array(self.spacing.mm()));
        s_r.inverse() * self.rotation.paper_matrix() * s_s
    }

    /// The continuous voxel index of the view point `(s1, s2, t)` mm, for a volume whose centre
    /// voxel `floor(n / 2)` is `centre`: `centre + x / d` with `x = s1 r1 + s2 r2 + t r3`
    /// (CONVENTIONS.md). MPR and slabs sample their planes here.
    #[must_use]
    pub fn voxel_from_view(&self, s_mm: [f64; 2], t_mm: f64, centre: [usize; 3]) -> [f64; 3] {
        let d = self.spacing.mm();
        let x = self.rotation.world_from_view(s_mm[0], s_mm[1], t_mm);
        [0, 1, 2].map(|a| centre[a] as f64 + x[a] / d[a])
    }

    /// The voxel index steps of one pixel along u and along v: `p1 r1 / d` and `p2 r2 / d`, the
    /// first two rows of [`ViewTransform::t`].
    #[must_use]
    pub fn voxel_steps(&self) -> [[f64; 3]; 2] {
        let d = self.spacing.mm();
        let [p1, p2] = self.pixel_mm;
        let (r1, r2) = (self.rotation.u_axis(), self.rotation.v_axis());
        [
            [0, 1, 2].map(|a| p1 * r1[a] / d[a]),
            [0, 1, 2].map(|a| p2 * r2[a] / d[a]),
        ]
    }

    /// The steps, in the coordinates of a spectrum zero-padded to `padded`, of one frequency
    /// sample of an `M1 x M2` image along u and along v: `kappa = nu T^-T` scaled by the padded
    /// size, `r1 d L / (M1 p1)` and `r2 d L / (M2 p2)` componentwise. Fourier projection
    /// samples its central plane here.
    #[must_use]
    pub fn kspace_steps(&self, size: [usize; 2], padded: [usize; 3]) -> [[f64; 3]; 2] {
        let d = self.spacing.mm();
        let [p1, p2] = self.pixel_mm;
        let (m1, m2) = (size[0] as f64, size[1] as f64);
        let (r1, r2) = (self.rotation.u_axis(), self.rotation.v_axis());
        [
            [0, 1, 2].map(|k| r1[k] / (m1 * p1) * d[k] * padded[k] as f64),
            [0, 1, 2].map(|k| r2[k] / (m2 * p2) * d[k] * padded[k] as f64),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng, rngs::StdRng};

    #[test]
    fn from_rows_keeps_rotations_and_refuses_the_rest() {
        let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
        let rows = r.rows().map(|v| v.to_array());
        assert_eq!(Rotation::from_rows(rows).unwrap(), r);
        // A camera's rounding (1e-8) is cleaned to orthonormal rows near the input.
        let mut near = rows;
        near[0][1] += 1e-8;
        let cleaned = Rotation::from_rows(near).unwrap().rows();
        for (a, b) in cleaned.iter().zip(r.rows()) {
            assert!((*a - b).length() < 1e-7);
        }
        assert!((cleaned[0].dot(cleaned[1])).abs() < 1e-15);
        // A mirror, a scaled matrix and NaN are not rotations.
        let mut mirror = rows;
        mirror[0] = mirror[0].map(|x| -x);
        assert!(Rotation::from_rows(mirror).is_err());
        let scaled = rows.map(|row| row.map(|x| 2.0 * x));
        assert!(Rotation::from_rows(scaled).is_err());
        let mut nan = rows;
        nan[2][2] = f64::NAN;
        assert!(Rotation::from_rows(nan).is_err());
    }

    /// The definition `snap` replaces: libm's `round`, then the same window.
    fn snap_by_round(x: f64) -> f64 {
        let r = x.round();
        if (x - r).abs() < SNAP { r } else { x }
    }

    #[test]
    fn snap_agrees_with_rounding_everywhere() {
        let same = |x: f64| {
            let (a, b) = (snap(x), snap_by_round(x));
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "{x:e}: {a:e} vs {b:e}"
            );
        };
        let mut cases = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            2.5,
            -3.5,
            0.499_999_999_999_999_94,
            1.0 - 1e-10,
            -1.0 + 1e-10,
            7.0 + 0.9e-9,
            7.0 + 1.1e-9,
            (1u64 << 51) as f64 + 0.5,
            (1u64 << 52) as f64 + 1.0,
            1e300,
            -1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut rng = StdRng::seed_from_u64(7);
        for _ in 0..100_000 {
            let base = f64::from(rng.random_range(-5000i32..5000));
            let scale = 10f64.powi(rng.random_range(-12i32..1));
            cases.push(base + scale * rng.random_range(-1.0..1.0));
        }
        for x in cases {
            same(x);
        }
    }

    fn assert_mat_eq(a: DMat3, b: [[f64; 3]; 3], tol: f64) {
        for (i, row) in b.iter().enumerate() {
            for (j, want) in row.iter().enumerate() {
                let got = a.row(i)[j];
                assert!(
                    (got - want).abs() <= tol,
                    "element ({i},{j}): got {got}, want {want}\n{a}"
                );
            }
        }
    }

    #[test]
    fn single_axis_rotations_by_hand() {
        // alpha = 90: R1 = [[1,0,0],[0,0,1],[0,-1,0]]
        let r = Rotation::from_angles(Angles::new(90.0, 0.0, 0.0).unwrap());
        assert_mat_eq(
            r.paper_matrix(),
            [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
            0.0,
        );
        let r = Rotation::from_angles(Angles::new(0.0, 90.0, 0.0).unwrap());
        assert_mat_eq(
            r.paper_matrix(),
            [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
            0.0,
        );
        let r = Rotation::from_angles(Angles::new(0.0, 0.0, 90.0).unwrap());
        assert_mat_eq(
            r.paper_matrix(),
            [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
            0.0,
        );
    }

    #[test]
    fn three_angle_rotation_by_hand() {
        // R1(30) R2(20) R3(10) multiplied out by hand from the conventions' matrices.
        let (c1, s1) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let (c2, s2) = (20f64.to_radians().cos(), 20f64.to_radians().sin());
        let (c3, s3) = (10f64.to_radians().cos(), 10f64.to_radians().sin());
        let want = [
            [c2 * c3, c2 * s3, -s2],
            [s1 * s2 * c3 - c1 * s3, s1 * s2 * s3 + c1 * c3, s1 * c2],
            [c1 * s2 * c3 + s1 * s3, c1 * s2 * s3 - s1 * c3, c1 * c2],
        ];
        let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
        assert_mat_eq(r.paper_matrix(), want, 1e-15);
        // Orthonormal rows, determinant +1.
        let m = r.paper_matrix();
        assert!((m * m.transpose() - DMat3::IDENTITY).abs_diff_eq(DMat3::ZERO, 1e-15));
        assert!((m.determinant() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn zero_angles_are_identity() {
        let r = Rotation::from_angles(Angles::default());
        assert_eq!(r, Rotation::identity());
    }

    #[test]
    fn rotation_by_360_is_identity() {
        let r = Rotation::from_angles(Angles::new(360.0, -720.0, 360.0).unwrap());
        assert_eq!(r, Rotation::identity());
    }

    #[test]
    fn rejects_non_finite_angles() {
        assert!(Angles::new(f64::NAN, 0.0, 0.0).is_err());
        assert!(Angles::new(0.0, f64::INFINITY, 0.0).is_err());
    }

    #[test]
    fn named_transforms_are_the_papers_t_and_t_inverse_transpose() {
        for (angles, d, p) in [
            ([30.0, 20.0, 10.0], [1.0, 1.0, 1.0], [1.0, 1.0]),
            ([-47.0, 88.0, 133.0], [0.3, 0.3, 5.0], [0.3, 0.7]),
            ([0.0, 90.0, 0.0], [0.9, 1.1, 2.5], [0.5, 0.5]),
        ] {
            let rotation =
                Rotation::from_angles(Angles::new(angles[0], angles[1], angles[2]).unwrap());
            let vt = ViewTransform::new(rotation, Spacing::new(d).unwrap(), p);
            let numeric = vt.t().inverse().transpose();
            assert!(
                vt.t_inv_transpose().abs_diff_eq(numeric, 1e-12),
                "{angles:?}"
            );
            // Voxel steps are T's rows; a view point is centre + (u, v, t) T.
            let t = vt.t();
            for (k, step) in vt.voxel_steps().iter().enumerate() {
                let row = t.row(k);
                assert!(
                    (DVec3::from_array(*step) - row).length() < 1e-12,
                    "{angles:?}"
                );
            }
            let (u, v, depth) = (3.0, -2.0, 1.5);
            let g = vt.voxel_from_view([u * p[0], v * p[1]], depth, [4, 5, 6]);
            let want = row_times(DVec3::new(u, v, depth), t) + DVec3::new(4.0, 5.0, 6.0);
            assert!((DVec3::from_array(g) - want).length() < 1e-12, "{angles:?}");
            // k-space steps are T^-T's rows times L / M.
            let (size, padded) = ([24, 30], [40, 36, 50]);
            let tit = vt.t_inv_transpose();
            for (k, step) in vt.kspace_steps(size, padded).iter().enumerate() {
                let want = tit.row(k)
                    * DVec3::new(padded[0] as f64, padded[1] as f64, padded[2] as f64)
                    / size[k] as f64;
                assert!(
                    (DVec3::from_array(*step) - want).length() < 1e-12,
                    "{angles:?}"
                );
            }
            // Phase invariance: nu . y == kappa . i (cycles), the linear transformation theorem.
            let nu = DVec3::new(0.11, -0.27, 0.0);
            let i = row_times(DVec3::new(u, v, depth), t);
            let kappa = row_times(nu, tit);
            assert!((nu.dot(DVec3::new(u, v, depth)) - kappa.dot(i)).abs() < 1e-12);
        }
    }
}
