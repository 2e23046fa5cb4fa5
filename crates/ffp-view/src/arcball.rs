//! Arcball rotation and the standard views, in the geometry of CONVENTIONS.md.
//!
//! The view frame `(s1, s2, t)` has `s1` to the right, `s2` down the screen (image row `v` grows
//! downward) and `t` into the screen; it is right-handed (`r1 x r2 = r3`). A world point `x` has view
//! coordinates `y = M x` where `M`'s rows are `r1, r2, r3`. To make the object turn on the screen by a
//! rotation `Q` of view space, the new rows are those of `Q M`.

use glam::{DMat3, DVec3};

pub use ffp_core::geometry::{angles_of, tidy_deg};
use ffp_core::{Angles, Rotation};

/// The standard views, with the angles that give them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StandardView {
    /// Rays along the third array axis; u along the first, v along the second.
    Axial,
    /// Rays along the second array axis; u along the first, v against the third (so the third axis,
    /// superior in RAS files, points up the screen).
    Coronal,
    /// Rays along the first array axis; u along the second, v against the third.
    Sagittal,
    /// The oblique view (30, 20, 10) used throughout the project's examples.
    Oblique,
}

impl StandardView {
    /// All standard views in display order.
    pub const ALL: [Self; 4] = [Self::Axial, Self::Coronal, Self::Sagittal, Self::Oblique];

    /// `(alpha, beta, gamma)` in degrees.
    #[must_use]
    pub fn angles(self) -> Angles {
        let [a, b, c] = match self {
            Self::Axial => [0.0, 0.0, 0.0],
            Self::Coronal => [-90.0, 0.0, 0.0],
            Self::Sagittal => [-90.0, 0.0, 90.0],
            Self::Oblique => [30.0, 20.0, 10.0],
        };
        Angles {
            alpha_deg: a,
            beta_deg: b,
            gamma_deg: c,
        }
    }

    /// Its name for the screen.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Axial => "Axial",
            Self::Coronal => "Coronal",
            Self::Sagittal => "Sagittal",
            Self::Oblique => "Oblique",
        }
    }
}

/// A point of the pane in normalized coordinates (`x` right, `y` down, the unit circle the arcball)
/// lifted onto the unit sphere's front half (toward the viewer, `t < 0`); outside the circle it is
/// the nearest point of the rim, so dragging beyond the ball spins about the view axis.
#[must_use]
pub fn sphere_point(p: [f64; 2]) -> DVec3 {
    let (x, y) = (p[0], p[1]);
    let r2 = x * x + y * y;
    if r2 <= 1.0 {
        DVec3::new(x, y, -(1.0 - r2).sqrt())
    } else {
        let r = r2.sqrt();
        DVec3::new(x / r, y / r, 0.0)
    }
}

/// The view-space rotation that carries the arcball point under `from` to the one under `to`
/// (identity for a drag too short to define an axis).
#[must_use]
pub fn drag_rotation(from: [f64; 2], to: [f64; 2]) -> DMat3 {
    let (a, b) = (sphere_point(from), sphere_point(to));
    let axis = a.cross(b);
    let len = axis.length();
    if len < 1e-12 {
        return DMat3::IDENTITY;
    }
    let angle = len.atan2(a.dot(b));
    DMat3::from_axis_angle(axis / len, angle)
}

/// The rotation after turning the object on the screen by the view-space rotation `q`.
#[must_use]
pub fn turned(rotation: &Rotation, q: DMat3) -> Rotation {
    Rotation::from_paper_matrix(orthonormalized(q * rotation.paper_matrix()))
}

/// The rotation after turning the object by `angle_deg` about the screen's vertical (v) axis: the
/// eyes of a stereo pair.
#[must_use]
pub fn turned_about_vertical(rotation: &Rotation, angle_deg: f64) -> Rotation {
    rotation.turned_about_v(angle_deg)
}

/// Removes the rounding drift of many composed rotations (Gram-Schmidt on the rows).
#[must_use]
pub fn orthonormalized(m: DMat3) -> DMat3 {
    let r1 = m.row(0).normalize_or(DVec3::X);
    let r2 = (m.row(1) - r1 * r1.dot(m.row(1))).normalize_or(DVec3::Y);
    let r3 = r1.cross(r2);
    DMat3::from_cols(r1, r2, r3).transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Rotation, b: &Rotation, tol: f64) -> bool {
        a.paper_matrix().abs_diff_eq(b.paper_matrix(), tol)
    }

    #[test]
    fn angles_round_trip() {
        for a in [-170.0, -90.0, -30.0, 0.0, 45.0, 90.0, 179.0] {
            for b in [-89.0, -45.0, 0.0, 20.0, 89.5] {
                for c in [-120.0, 0.0, 10.0, 90.0] {
                    let r = Rotation::from_angles(Angles::new(a, b, c).unwrap());
                    let back = Rotation::from_angles(angles_of(&r));
                    // Angles to matrix to angles is a few float roundings: 1e-12 is far above them.
                    assert!(close(&r, &back, 1e-12), "{a} {b} {c}: {:?}", angles_of(&r));
                }
            }
        }
    }

    #[test]
    fn angles_at_gimbal_lock() {
        for (a, b, c) in [(30.0, 90.0, 10.0), (30.0, -90.0, 10.0), (0.0, 90.0, 0.0)] {
            let r = Rotation::from_angles(Angles::new(a, b, c).unwrap());
            let back = Rotation::from_angles(angles_of(&r));
            assert!(close(&r, &back, 1e-12), "{a} {b} {c}");
        }
    }

    #[test]
    fn standard_views_have_the_documented_axes() {
        let r = Rotation::from_angles(StandardView::Coronal.angles());
        assert!(r.u_axis().abs_diff_eq(DVec3::X, 0.0));
        assert!(r.v_axis().abs_diff_eq(-DVec3::Z, 0.0));
        let r = Rotation::from_angles(StandardView::Sagittal.angles());
        assert!(r.u_axis().abs_diff_eq(DVec3::Y, 0.0));
        assert!(r.v_axis().abs_diff_eq(-DVec3::Z, 0.0));
        assert!(r.view_dir().abs_diff_eq(-DVec3::X, 0.0));
    }

    #[test]
    fn dragging_right_moves_the_front_point_right() {
        let q = drag_rotation([0.0, 0.0], [0.1, 0.0]);
        let front = DVec3::new(0.0, 0.0, -1.0);
        let moved = q * front;
        assert!(moved.x > 0.09 && moved.y.abs() < 1e-12, "{moved}");
        // And the world point on the front of the view turns with the screen.
        let r0 = Rotation::identity();
        let r1 = turned(&r0, q);
        let world = r0.world_from_view(0.0, 0.0, -1.0);
        assert!((r1.view_from_world(world) - moved).length() < 1e-12);
    }

    #[test]
    fn drag_there_and_back_is_identity() {
        let r0 = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
        let there = turned(&r0, drag_rotation([0.1, -0.2], [0.5, 0.3]));
        let back = turned(&there, drag_rotation([0.5, 0.3], [0.1, -0.2]));
        assert!(close(&r0, &back, 1e-12));
        assert!(!close(&r0, &there, 1e-3));
    }

    #[test]
    fn a_full_turn_about_vertical_is_identity() {
        let r0 = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
        let mut r = r0;
        for _ in 0..36 {
            r = turned_about_vertical(&r, 10.0);
        }
        assert!(close(&r0, &r, 1e-12));
        // From the axial view a turn about the vertical is a turn in beta.
        let r = turned_about_vertical(&Rotation::identity(), 30.0);
        let a = angles_of(&r);
        assert!((a.beta_deg.abs() - 30.0).abs() < 1e-9, "{a:?}");
    }
}
