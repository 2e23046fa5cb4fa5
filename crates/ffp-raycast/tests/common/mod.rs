//! Volumes with analytic projections, built here (the tests do not depend on ffp-phantom), and the
//! error measures the tests share.
#![allow(clippy::unwrap_used, dead_code)]

use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume};
use glam::DVec3;

pub fn rotation(a: [f64; 3]) -> Rotation {
    Rotation::from_angles(Angles::new(a[0], a[1], a[2]).unwrap())
}

/// World position (mm) of voxel `i`.
pub fn world(vol_dims: [usize; 3], d: [f64; 3], i: [usize; 3]) -> DVec3 {
    DVec3::from_array([0, 1, 2].map(|a| (i[a] as f64 - (vol_dims[a] / 2) as f64) * d[a]))
}

/// An isotropic Gaussian blob `amp exp(-|x - c|^2 / (2 sigma^2))`, sampled at the voxel centres.
#[derive(Debug, Clone, Copy)]
pub struct Blob {
    pub centre: DVec3,
    pub sigma: f64,
    pub amp: f64,
}

impl Blob {
    pub fn at(&self, x: DVec3) -> f64 {
        self.amp * (-(x - self.centre).length_squared() / (2.0 * self.sigma * self.sigma)).exp()
    }
    /// Its projection along `r3` at image point `(s1, s2)`: `amp sigma sqrt(2 pi) exp(-rho^2/(2 sigma^2))`.
    pub fn projection(&self, r: &Rotation, s: [f64; 2]) -> f64 {
        let c = r.view_from_world(self.centre);
        let rho2 = (s[0] - c.x).powi(2) + (s[1] - c.y).powi(2);
        self.amp
            * self.sigma
            * (2.0 * std::f64::consts::PI).sqrt()
            * (-rho2 / (2.0 * self.sigma * self.sigma)).exp()
    }
    /// Its maximum along the ray of `(s1, s2)`.
    pub fn ray_max(&self, r: &Rotation, s: [f64; 2]) -> f64 {
        let c = r.view_from_world(self.centre);
        let rho2 = (s[0] - c.x).powi(2) + (s[1] - c.y).powi(2);
        self.amp * (-rho2 / (2.0 * self.sigma * self.sigma)).exp()
    }
}

pub fn blob_volume(dims: [usize; 3], d: [f64; 3], blobs: &[Blob]) -> Volume<f32> {
    Volume::from_fn(Dims::new(dims).unwrap(), Spacing::new(d).unwrap(), |i| {
        let x = world(dims, d, i);
        blobs.iter().map(|b| b.at(x)).sum::<f64>() as f32
    })
    .unwrap()
}

/// An ellipsoid of semi-axes `axes` (mm, along the array axes) and density `value`.
#[derive(Debug, Clone, Copy)]
pub struct Ellipsoid {
    pub centre: DVec3,
    pub axes: DVec3,
    pub value: f64,
}

impl Ellipsoid {
    pub fn contains(&self, x: DVec3) -> bool {
        ((x - self.centre) / self.axes).length_squared() <= 1.0
    }
    /// Chord length of the line `x0 + t dir` (`|dir| = 1`) through it, times the density.
    pub fn chord(&self, x0: DVec3, dir: DVec3) -> f64 {
        let p = (x0 - self.centre) / self.axes;
        let q = dir / self.axes;
        let (a, b, c) = (q.dot(q), 2.0 * p.dot(q), p.dot(p) - 1.0);
        let disc = b * b - 4.0 * a * c;
        if disc <= 0.0 {
            0.0
        } else {
            self.value * disc.sqrt() / a
        }
    }
    pub fn mass(&self) -> f64 {
        self.value * 4.0 / 3.0 * std::f64::consts::PI * self.axes.x * self.axes.y * self.axes.z
    }
}

/// Partial-volume voxelization: each voxel is the mean over `ss^3` sub-points of its cell, so the
/// volume's mass matches the ellipsoids' up to the sub-sampling's O(1/ss^2) error.
pub fn ellipsoid_volume(
    dims: [usize; 3],
    d: [f64; 3],
    ells: &[Ellipsoid],
    ss: usize,
) -> Volume<f32> {
    Volume::from_fn(Dims::new(dims).unwrap(), Spacing::new(d).unwrap(), |i| {
        let x = world(dims, d, i);
        let mut acc = 0.0;
        for a in 0..ss {
            for b in 0..ss {
                for c in 0..ss {
                    let off = DVec3::new(
                        ((a as f64 + 0.5) / ss as f64 - 0.5) * d[0],
                        ((b as f64 + 0.5) / ss as f64 - 0.5) * d[1],
                        ((c as f64 + 0.5) / ss as f64 - 0.5) * d[2],
                    );
                    acc += ells
                        .iter()
                        .filter(|e| e.contains(x + off))
                        .map(|e| e.value)
                        .sum::<f64>();
                }
            }
        }
        (acc / (ss * ss * ss) as f64) as f32
    })
    .unwrap()
}

/// `(rel L2, max abs error, worst pixel)` of an image against a reference.
pub fn errors(got: &[f32], want: &[f64]) -> (f64, f64, usize) {
    let (mut num, mut den, mut worst, mut at) = (0.0, 0.0, 0.0, 0);
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let e = (f64::from(*g) - w).abs();
        num += e * e;
        den += w * w;
        if e > worst {
            worst = e;
            at = i;
        }
    }
    ((num / den.max(f64::MIN_POSITIVE)).sqrt(), worst, at)
}

/// Reference image of an analytic function of the pixel's image coordinates.
pub fn reference(lattice: &ImageLattice, f: impl Fn([f64; 2]) -> f64) -> Vec<f64> {
    let [m1, m2] = lattice.size();
    let mut out = Vec::with_capacity(m1 * m2);
    for v in 0..m2 {
        for u in 0..m1 {
            out.push(f(lattice.position_mm(u, v)));
        }
    }
    out
}

/// `sum over pixels of P p1 p2`.
pub fn image_mass(img: &[f32], lattice: &ImageLattice) -> f64 {
    let [p1, p2] = lattice.pixel_mm();
    img.iter().map(|&x| f64::from(x)).sum::<f64>() * p1 * p2
}
