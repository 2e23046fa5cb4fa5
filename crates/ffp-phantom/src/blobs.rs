//! The `blobs` phantom: eight anisotropic, rotated Gaussian blobs, a nearly band-limited object with
//! closed-form sum and maximum projections (this crate's own design).
//!
//! The layout follows from three requirements, in normalized units (the volume's shortest half-side
//! is 1; at the default `128^3` of 1 mm, one unit is 64 mm and a voxel is 1/64):
//!
//! - Band limit: standard deviations 0.035 to 0.065 (2.2 to 4.2 voxels at `128^3`), so the spectrum at
//!   the Nyquist frequency is below `exp(-2 pi^2 2.2^2 / 4) ~ 2e-11` of its peak: Fourier projection
//!   can be checked down to 1e-6 and beyond. At `64^3` the narrowest blob is 1.1 voxels wide, which is
//!   no longer band-limited to that level.
//! - No truncation: every blob centre is within 0.47 of the origin along each axis and its standard
//!   deviation along any axis is at most 0.065, so at the faces of the box of voxel centres (at
//!   `1 - 2/n` on the positive side, 0.969 for `n = 64`) every blob has fallen below
//!   `exp(-(0.969 - 0.47)^2 / (2 0.065^2)) ~ 1.6e-13` of its peak.
//! - Separation: the blobs sit near the corners of a cube of side 0.9, at least 0.88 apart, and no
//!   standard deviation exceeds 0.065 in any direction. Every point is at least 0.44 = 6.8 standard
//!   deviations from all blobs but the nearest, so every blob but the largest there is below
//!   `exp(-6.8^2 / 2) ~ 1.1e-10` of the largest amplitude, and the maximum of the sum along any ray
//!   exceeds the largest of the individual maxima (the closed form) by less than `7 x 1.1e-10 < 1e-9`
//!   of the largest amplitude. The tests check that against numerical maximization of the sum.

use glam::DVec3;

use crate::ellipsoid::orientation_zxz_deg;
use crate::frame::Frame;
use crate::gaussian::{BlobSet, GaussianBlob};

/// One blob of the table (normalized units).
struct Row {
    centre: [f64; 3],
    /// Standard deviations along the rotated axes.
    sigma: [f64; 3],
    /// Z-X-Z Euler angles of the axes, degrees.
    euler_deg: [f64; 3],
    amplitude: f64,
}

const fn row(centre: [f64; 3], sigma: [f64; 3], euler_deg: [f64; 3], amplitude: f64) -> Row {
    Row {
        centre,
        sigma,
        euler_deg,
        amplitude,
    }
}

const TABLE: [Row; 8] = [
    row(
        [-0.45, -0.44, -0.46],
        [0.065, 0.045, 0.035],
        [20.0, 35.0, 10.0],
        1.0,
    ),
    row(
        [0.46, -0.45, -0.44],
        [0.055, 0.040, 0.050],
        [-40.0, 70.0, 25.0],
        0.8,
    ),
    row(
        [-0.44, 0.46, -0.45],
        [0.050, 0.060, 0.038],
        [65.0, -30.0, 50.0],
        0.6,
    ),
    row(
        [0.45, 0.44, -0.46],
        [0.040, 0.040, 0.062],
        [10.0, 80.0, -60.0],
        0.9,
    ),
    row(
        [-0.46, -0.45, 0.44],
        [0.060, 0.036, 0.045],
        [-75.0, 45.0, 15.0],
        0.7,
    ),
    row(
        [0.44, -0.46, 0.45],
        [0.045, 0.058, 0.040],
        [30.0, -55.0, 80.0],
        0.5,
    ),
    row(
        [-0.45, 0.45, 0.46],
        [0.038, 0.050, 0.064],
        [50.0, 20.0, -35.0],
        0.85,
    ),
    row(
        [0.46, 0.44, 0.45],
        [0.058, 0.042, 0.048],
        [-20.0, -65.0, 40.0],
        0.65,
    ),
];

/// The phantom placed in `frame`.
#[must_use]
pub fn blobs(frame: &Frame) -> BlobSet {
    BlobSet::new(
        TABLE
            .iter()
            .map(|r| {
                let [phi, theta, psi] = r.euler_deg;
                GaussianBlob::new(
                    frame.mm_from_normalized(DVec3::from_array(r.centre)),
                    DVec3::from_array(r.sigma) * frame.scale_mm(),
                    orientation_zxz_deg(phi, theta, psi),
                    r.amplitude,
                )
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use ffp_core::{Dims, Spacing};

    /// The layout claims of the module docs, checked on the table itself.
    #[test]
    fn layout_meets_its_claims() {
        let frame = Frame::new(Dims::new([2; 3]).unwrap(), Spacing::isotropic_mm(1.0));
        // scale 1 mm: the blobs are in normalized units.
        let set = blobs(&frame);
        for b in set.blobs() {
            let cov = b.covariance_mm2();
            for a in 0..3 {
                let sd = cov.col(a)[a].sqrt();
                assert!(sd <= 0.065 + 1e-12, "axis sd {sd}");
                assert!(b.centre_mm()[a].abs() <= 0.47);
            }
            assert!(b.sigma_mm().min_element() >= 0.035 - 1e-12);
            assert!(b.sigma_mm().max_element() <= 0.065 + 1e-12);
        }
        let c: Vec<DVec3> = set.blobs().iter().map(GaussianBlob::centre_mm).collect();
        for (i, a) in c.iter().enumerate() {
            for b in &c[i + 1..] {
                assert!(a.distance(*b) >= 0.88, "{a} {b}");
            }
        }
    }
}
