//! The 3D Shepp-Logan head phantom.
//!
//! Geometry: the ten ellipsoids of the three-dimensional Shepp-Logan phantom in A. C. Kak and
//! M. Slaney, *Principles of Computerized Tomographic Imaging*, IEEE Press 1988, p. 102 (their 3D
//! extension of L. A. Shepp and B. F. Logan, "The Fourier reconstruction of a head section", IEEE
//! Trans. Nucl. Sci. 21, 1974). Intensities: the high-contrast values of H. Yu, Y. Ye and G. Wang,
//! "Katsevich-type algorithms for variable radius spiral cone-beam CT", Proc. SPIE 5535, 2004
//! (1, -0.8, -0.2, ...), so that the inside reads 0.2 and the ventricles 0 rather than Kak & Slaney's
//! original 1.02 and 1.0 (2, -0.98, -0.02, ...), which are all but invisible on a display. A
//! transparent projection is linear in the intensities, so either table tests a renderer equally well.
//! Another common 3D variant, Schabel's "modified Shepp-Logan" (MATLAB `phantom3d`, Toft's 2D
//! contrast), differs in geometry; it is not this one.
//!
//! The table's coordinates `(X, Y, Z)` in `[-1, 1]^3` are placed at absolute `scale (X, -Y, -Z)` (a
//! half turn about the first axis), so that the axial projection (all angles zero, row 0 at the top of
//! the picture) shows the familiar textbook image: the large bright ellipse at the top and the three
//! small ones at the bottom.

use glam::{DMat3, DVec3};

use crate::ellipsoid::{Ellipsoid, EllipsoidSet};
use crate::frame::Frame;

/// `(a, b, c, x0, y0, z0, phi_deg, intensity)`: semi-axes along the table's `(X, Y, Z)` before the
/// rotation by `phi` about `Z`, the centre, the rotation, and the additive intensity.
const TABLE: [[f64; 8]; 10] = [
    [0.6900, 0.920, 0.900, 0.00, 0.000, 0.000, 0.0, 1.0],
    [0.6624, 0.874, 0.880, 0.00, 0.000, 0.000, 0.0, -0.8],
    [0.4100, 0.160, 0.210, -0.22, 0.000, -0.250, 108.0, -0.2],
    [0.3100, 0.110, 0.220, 0.22, 0.000, -0.250, 72.0, -0.2],
    [0.2100, 0.250, 0.500, 0.00, 0.350, -0.250, 0.0, 0.2],
    [0.0460, 0.046, 0.046, 0.00, 0.100, -0.250, 0.0, 0.2],
    [0.0460, 0.023, 0.020, -0.08, -0.650, -0.250, 0.0, 0.1],
    [0.0460, 0.023, 0.020, 0.06, -0.650, -0.250, 90.0, 0.1],
    [0.0560, 0.040, 0.100, 0.06, -0.105, 0.625, 90.0, 0.2],
    [0.0560, 0.056, 0.100, 0.00, 0.100, 0.625, 0.0, -0.2],
];

/// The phantom placed in `frame`.
#[must_use]
pub fn shepp_logan(frame: &Frame) -> EllipsoidSet {
    // The half turn about the first axis that puts the table's +Y at the top of the axial picture.
    let flip = DMat3::from_diagonal(DVec3::new(1.0, -1.0, -1.0));
    let ellipsoids = TABLE
        .iter()
        .map(|&[a, b, c, x0, y0, z0, phi, intensity]| {
            let orientation = flip * DMat3::from_rotation_z(phi.to_radians());
            Ellipsoid::new(
                frame.mm_from_normalized(flip * DVec3::new(x0, y0, z0)),
                DVec3::new(a, b, c) * frame.scale_mm(),
                // A proper rotation again: the flip has determinant +1.
                orientation,
                intensity,
            )
        })
        .collect();
    EllipsoidSet::new(ellipsoids, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::AnalyticProjection;
    use ffp_core::{Dims, Spacing};

    #[test]
    fn textbook_values() {
        let frame = Frame::new(Dims::new([64; 3]).unwrap(), Spacing::isotropic_mm(1.0));
        let p = shepp_logan(&frame);
        let s = frame.scale_mm();
        let at = |x: f64, y: f64, z: f64| p.value_mm(DVec3::new(x, y, z) * s);
        // Brain 1 - 0.8; the skull shell 1; ventricles 0; the bright ellipse 0.4; outside 0.
        assert!((at(0.0, 0.0, 0.5) - 0.2).abs() < 1e-12);
        assert!((at(0.0, 0.9, 0.0) - 1.0).abs() < 1e-12);
        assert!(at(0.22, 0.0, 0.25).abs() < 1e-12);
        // Table (0, 0.35, -0.25) sits at absolute (0, -0.35, +0.25): top of the axial picture.
        assert!((at(0.0, -0.35, 0.25) - 0.4).abs() < 1e-12);
        assert_eq!(at(0.0, 0.0, 0.95), 0.0);
    }
}
