//! Analytic references: Gaussian blobs (sum and MIP), ellipsoid chords, and the mass invariant.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use ffp_core::{Dims, ImageLattice, Spacing, Volume};
use ffp_raycast::{RayCaster, RayMethod, RayOptions, Sampling, SamplingOptions};
use glam::DVec3;
use rand::{Rng, SeedableRng, rngs::StdRng};

fn opts(method: RayMethod, sampling: Sampling) -> RayOptions {
    RayOptions {
        method,
        sampling: SamplingOptions {
            sampling,
            ..Default::default()
        },
    }
}

const OBLIQUE: [f64; 3] = [30.0, 20.0, 10.0];

/// Trilinear (bilinear on Joseph's slices) interpolation of a sampled smooth function errs by
/// `-(h^2/2) x (1 - x) f''` per axis, which averages `-(h^2/12) f''` over a cell. Along an oblique
/// ray the in-plane fractions sweep their cells, so the projection errs by about
/// `(h^2/12) int (f_bb + f_cc) dt`; for a Gaussian of width `sigma` that is at most
/// `2 / (12 sigma^2) = 1 / (6 sigma^2)` of the projection (at its centre, h = 1 voxel).
#[test]
fn gaussian_blob_sums_match_the_analytic_projection() {
    for (dims, d, sigma_mm) in [
        ([48, 48, 48], [1.0; 3], 3.0),
        ([48, 48, 48], [1.0; 3], 5.0),
        // Faces at least 3.6 sigma from the centre, so the analytic projection's tails beyond the
        // array are below 2e-4 of it.
        ([48, 64, 32], [0.8, 0.7, 1.5], 5.0),
    ] {
        let blob = Blob {
            centre: DVec3::new(1.3, -0.7, 2.1),
            sigma: sigma_mm,
            amp: 2.0,
        };
        let vol = blob_volume(dims, d, &[blob]);
        let caster = RayCaster::new(&vol).unwrap();
        let r = rotation(OBLIQUE);
        let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
        let want = reference(&lattice, |s| blob.projection(&r, s));
        // The widest voxel sets the interpolation error.
        let sigma_vox = sigma_mm / d.iter().copied().fold(0.0, f64::max);
        let tol = 1.0 / (6.0 * sigma_vox * sigma_vox);
        for sampling in [Sampling::Slices, Sampling::StepMm(0.4)] {
            let img = caster
                .render(&r, &lattice, &opts(RayMethod::Sum, sampling))
                .unwrap();
            let (l2, worst, at) = errors(&img.data, &want);
            assert!(
                l2 < tol,
                "{dims:?} sigma {sigma_mm} {sampling:?}: rel L2 {l2:.3e} >= {tol:.3e}; worst {worst:.3e} at {at}"
            );
        }
    }
}

/// The MIP of a Gaussian along a ray is `amp exp(-rho^2 / (2 sigma^2))`. The caster's maximum lies
/// below it by the in-plane interpolation error at the peak, at most `(h^2/8) |f''| = amp/(8 sigma^2)`
/// per in-plane axis, plus the miss of the peak between nodes `dt` apart,
/// `(dt^2/8) amp / sigma^2`; above it by nothing (interpolation of a concave cap undershoots).
#[test]
fn gaussian_blob_mip() {
    let sigma = 4.0;
    let blob = Blob {
        centre: DVec3::new(-2.2, 1.6, 0.4),
        sigma,
        amp: 3.0,
    };
    let vol = blob_volume([40, 40, 40], [1.0; 3], &[blob]);
    let caster = RayCaster::new(&vol).unwrap();
    let r = rotation(OBLIQUE);
    let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
    let want = reference(&lattice, |s| blob.ray_max(&r, s));
    let dt = 1.0 / r.view_dir().abs().max_element();
    let tol = blob.amp * (2.0 / 8.0 + dt * dt / 8.0) / (sigma * sigma);
    for sampling in [Sampling::Slices, Sampling::StepMm(0.5)] {
        let img = caster
            .render(&r, &lattice, &opts(RayMethod::Mip, sampling))
            .unwrap();
        let (_, worst, at) = errors(&img.data, &want);
        assert!(
            worst < tol,
            "{sampling:?}: worst {worst:.3e} >= {tol:.3e} at {at}"
        );
    }
}

/// Ellipsoid chords against the ray sum. The volume is the partial-volume voxelization (4^3
/// sub-samples a voxel), which with the trilinear interpolant blurs the surface over about one
/// voxel; the projection of a body of radius R (voxels) then differs from the sharp chord function
/// in a rim about 1.5 voxels wide where the chord is ~ 2 sqrt(2 R e), by about sqrt(R/2) per pixel,
/// which makes a relative L2 error of about sqrt(3/4) / R (rim energy 6 pi R^2 c^2 with c ~ 1/2
/// against the total 2 pi R^4). So rays must agree to 1/R_min in relative L2, and the masses (mass of
/// the voxelized body against the analytic volume) to the sub-sampling's 1/ss^2 of the rim share.
#[test]
fn ellipsoid_chord_sums() {
    let ells = [
        Ellipsoid {
            centre: DVec3::new(0.5, -1.2, 0.8),
            axes: DVec3::new(14.0, 9.0, 11.0),
            value: 1.0,
        },
        Ellipsoid {
            centre: DVec3::new(3.0, 2.0, -1.0),
            axes: DVec3::new(4.0, 5.0, 6.0),
            value: 0.5,
        },
    ];
    let vol = ellipsoid_volume([40, 40, 40], [1.0; 3], &ells, 4);
    let want_mass: f64 = ells.iter().map(Ellipsoid::mass).sum();
    assert!(
        (vol.mass() / want_mass - 1.0).abs() < 1e-3,
        "{} vs {want_mass}",
        vol.mass()
    );
    let caster = RayCaster::new(&vol).unwrap();
    for angles in [OBLIQUE, [0.0, 0.0, 0.0], [-47.0, 61.0, 133.0]] {
        let r = rotation(angles);
        let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
        let want = reference(&lattice, |s| {
            let x0 = r.world_from_view(s[0], s[1], 0.0);
            ells.iter().map(|e| e.chord(x0, r.view_dir())).sum()
        });
        let img = caster
            .render(&r, &lattice, &RayOptions::new(RayMethod::Sum))
            .unwrap();
        let (l2, worst, at) = errors(&img.data, &want);
        let tol = 1.0 / 9.0;
        assert!(
            l2 < tol,
            "{angles:?}: rel L2 {l2:.3e}; worst {worst:.3e} at {at}"
        );
    }
}

/// Joseph's sum is exactly mass-conserving in the continuous detector (crate docs). On a pixel
/// lattice, slice k's term is a Riemann sum of its bilinear interpolant on the lattice mapped into
/// the slice; for a rotation about the second axis by `beta`, that map is `x = s1 / cos(beta) + k
/// tan(beta)`, `y = s2`, so with `p1 = d1 cos(beta)` and `p2 = d2` the mapped lattice has unit
/// spacing, where every phase of the hat sums to exactly 1: the lattice sum equals the mass on any
/// volume, up to f32 arithmetic: lerps of at most 4 ulps (4.8e-7) a sample and pixels rounded to
/// 2^-24, all of one sign at worst, so 5.5e-7 of the total.
#[test]
fn joseph_conserves_mass_exactly_on_a_commensurate_lattice() {
    let mut rng = StdRng::seed_from_u64(4);
    let dims = [21, 17, 19];
    let d = [0.9, 1.1, 1.3];
    let vol = Volume::from_fn(Dims::new(dims).unwrap(), Spacing::new(d).unwrap(), |_| 0.0).unwrap();
    let data: Vec<f32> = (0..vol.dims().len())
        .map(|_| rng.random_range(0.0..10.0))
        .collect();
    let vol = Volume::from_vec(vol.dims(), vol.spacing(), data).unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    // |tan beta| < d1 / d3 keeps the third axis dominant, so Joseph slices along it.
    for beta in [17.0f64, 33.0, -25.0] {
        let r = rotation([0.0, beta, 0.0]);
        let dir = r.view_dir();
        assert!(dir.z.abs() / d[2] > dir.x.abs() / d[0]);
        let p1 = d[0] * beta.to_radians().cos();
        let lattice = ImageLattice::covering(&vol, &r, Some([p1, d[1]])).unwrap();
        let img = caster
            .render(&r, &lattice, &RayOptions::new(RayMethod::Sum))
            .unwrap();
        let rel = image_mass(&img.data, &lattice) / vol.mass() - 1.0;
        assert!(rel.abs() < 5.5e-7, "beta {beta}: mass rel error {rel:.3e}");
    }
}

/// Mass at a three-angle oblique view of a smooth volume. By Poisson summation the lattice sum is
/// the continuous integral (the mass, exactly, for Joseph) plus the image's spectrum at the nonzero
/// points `j` of the dual lattice. Joseph's image spectrum at `j` is the volume's periodic spectrum
/// at the 3D frequency `kappa = (j1 r1 / p1 + j2 r2 / p2) d` (cycles/voxel) times the bilinear
/// kernel's `sinc^2` on the two in-plane axes; for a Gaussian blob, `|F(kappa)| / F(0)` is
/// `sum_m exp(-2 pi^2 sigma^2 |kappa - m|^2)`. The test computes that bound over the dual points and
/// asserts the mass error stays within it, plus 5.5e-7 for f32 arithmetic (as in the test above). The step marcher adds the
/// depth quadrature's aliasing, the same sum at `kappa = (l / h) r3 d`, with `sinc^2` on all axes.
#[test]
fn oblique_mass_within_the_poisson_bound() {
    let sigma = 5.0;
    let blob = Blob {
        centre: DVec3::new(1.3, -0.7, 2.1),
        sigma,
        amp: 2.0,
    };
    // 64^3: the blob is below 1e-9 of its peak at the faces, so truncation does not matter.
    let vol = blob_volume([64, 64, 64], [1.0; 3], &[blob]);
    let caster = RayCaster::new(&vol).unwrap();
    let r = rotation(OBLIQUE);
    let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
    let sinc = |x: f64| {
        if x.abs() < 1e-12 {
            1.0
        } else {
            (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
        }
    };
    let periodic = |k: DVec3| {
        let mut acc = 0.0;
        for m0 in -3..=3 {
            for m1 in -3..=3 {
                for m2 in -3..=3 {
                    let m = DVec3::new(f64::from(m0), f64::from(m1), f64::from(m2));
                    acc += (-2.0
                        * std::f64::consts::PI.powi(2)
                        * sigma
                        * sigma
                        * (k - m).length_squared())
                    .exp();
                }
            }
        }
        acc
    };
    let dominant = r.view_dir().abs().max_position();
    let [p1, p2] = lattice.pixel_mm();
    let mut joseph_bound = 0.0;
    let mut trilinear_bound = 0.0;
    for j1 in -6i32..=6 {
        for j2 in -6i32..=6 {
            if (j1, j2) == (0, 0) {
                continue;
            }
            let k = r.u_axis() * (f64::from(j1) / p1) + r.v_axis() * (f64::from(j2) / p2);
            let f = periodic(k);
            let all: f64 = (0..3).map(|a| sinc(k[a]).powi(2)).product();
            joseph_bound += f * all / sinc(k[dominant]).powi(2).max(1e-300);
            trilinear_bound += f * all;
        }
    }
    let h = 0.5;
    let mut depth_bound = 0.0;
    for l in 1..=8 {
        let k = r.view_dir() * (f64::from(l) / h);
        depth_bound += 2.0 * periodic(k) * (0..3).map(|a| sinc(k[a]).powi(2)).product::<f64>();
    }
    for (sampling, bound) in [
        (Sampling::Slices, joseph_bound),
        (Sampling::StepMm(h), trilinear_bound + depth_bound),
    ] {
        let img = caster
            .render(&r, &lattice, &opts(RayMethod::Sum, sampling))
            .unwrap();
        let rel = image_mass(&img.data, &lattice) / vol.mass() - 1.0;
        assert!(
            rel.abs() <= bound + 5.5e-7,
            "{sampling:?}: mass rel error {rel:.3e}, bound {bound:.3e}"
        );
    }
}

/// Joseph against the converged trilinear line integral (the step marcher at h = 0.1 voxel, whose
/// own depth-quadrature error is 100 times smaller). Joseph is the trapezoid rule of that integral
/// on the partition by the dominant axis's planes, `dt` apart; its error is bounded by
/// `(dt^2/12) int |f_tt| dt`, at most `dt^2 / (12 sigma^2)` of the projection for a Gaussian, and
/// twice that leaves room for the interpolant's kinks (its f'' is only piecewise continuous).
#[test]
fn joseph_agrees_with_the_fine_marcher() {
    let sigma = 3.0;
    let blobs = [
        Blob {
            centre: DVec3::new(1.3, -0.7, 2.1),
            sigma,
            amp: 2.0,
        },
        Blob {
            centre: DVec3::new(-6.0, 4.0, -3.0),
            sigma: 2.0 * sigma,
            amp: -0.5,
        },
    ];
    let vol = blob_volume([40, 40, 40], [1.0; 3], &blobs);
    let caster = RayCaster::new(&vol).unwrap();
    for angles in [OBLIQUE, [-47.0, 61.0, 133.0]] {
        let r = rotation(angles);
        let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
        let joseph = caster
            .render(&r, &lattice, &opts(RayMethod::Sum, Sampling::Slices))
            .unwrap();
        let fine = caster
            .render(&r, &lattice, &opts(RayMethod::Sum, Sampling::StepMm(0.1)))
            .unwrap();
        let want: Vec<f64> = fine.data.iter().map(|&x| f64::from(x)).collect();
        let (l2, worst, at) = errors(&joseph.data, &want);
        let dt = 1.0 / r.view_dir().abs().max_element();
        let tol = dt * dt / (6.0 * sigma * sigma);
        assert!(
            l2 < tol,
            "{angles:?}: rel L2 {l2:.3e} >= {tol:.3e}; worst {worst:.3e} at {at}"
        );
    }
}
