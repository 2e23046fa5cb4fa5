//! The light term of a shaded `sum` (`RayCaster::render_light_into`): closed forms, skipping,
//! a zero light, bad requests.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use ffp_core::{Control, Dims, ImageLattice, Rotation, Spacing, Volume};
use ffp_raycast::{
    Interpolation, RayCaster, RaycastError, Sampling, SamplingOptions, Shading, Skipping,
};
use glam::DVec3;

fn light_term(
    caster: &RayCaster<'_>,
    r: &Rotation,
    lattice: &ImageLattice,
    sampling: SamplingOptions,
    shading: &Shading,
) -> (Vec<f32>, ffp_raycast::RayStats) {
    let mut out = vec![f32::NAN; lattice.len()];
    let stats = caster
        .render_light_into(r, lattice, &sampling, shading, &mut out, &Control::none())
        .unwrap();
    (out, stats)
}

/// The depth cue's weight as `Shading` takes it: `w(t) = 1 - C (t + R) / (2 R)`.
fn cue_weight(c: f64, half_diagonal: f64) -> [f64; 2] {
    [1.0 - 0.5 * c, -c / (2.0 * half_diagonal)]
}

fn half_diagonal(n: [usize; 3], d: [f64; 3]) -> f64 {
    0.5 * (0..3)
        .map(|a| (n[a] as f64 * d[a]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// A linear ramp `f = a . x + b` is its own trilinear interpolant inside the box of voxel
/// centres, so there the gradient is `a`; on the first and last slice of the dominant axis and on
/// the planes -1 and n just beyond, the derivative along that axis is the face rule's central
/// difference with the voxels beyond the array 0. So a ray whose every node lies inside the box
/// across the other two axes has the light term, in closed form,
/// `|dt| sum_{k = -1..=n} w(t_k) [S L_b a_b + S L_c a_c (0 <= k < n) + S L_ax (F(k+1) - F(k-1)) / (2 d_ax)]`
/// with `F(j)` the ramp on slice `j` at the node's in-plane point (0 beyond the array), which is
/// `a_ax` inside. Each node's term is rounded to float32 once (2^-24 of it), so the image agrees
/// to a few 2^-24 of the sum of the terms' magnitudes.
#[test]
fn a_linear_ramp_has_the_closed_form() {
    let n = [20, 18, 7];
    let d = [1.0, 0.8, 1.2];
    let a = DVec3::new(0.3, -0.2, 0.25);
    let b = 5.0;
    let vol = Volume::from_fn(Dims::new(n).unwrap(), Spacing::new(d).unwrap(), |i| {
        (a.dot(world(n, d, i)) + b) as f32
    })
    .unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    let r = rotation([12.0, -9.0, 20.0]);
    let r3 = r.view_dir();
    let ax = 2;
    assert!((0..2).all(|i| r3[i].abs() / d[i] < r3[ax].abs() / d[ax]));
    let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
    let big_r = half_diagonal(n, d);
    let c = 0.6;
    let weight = cue_weight(c, big_r);
    let strength = 1.3;
    let l = DVec3::new(0.4, -0.7, 0.6).normalize_or_zero();
    let shading = Shading {
        light_mm: (l * strength).to_array(),
        depth_weight: weight,
    };
    let rows = r.rows();
    let light = rows[0] * shading.light_mm[0]
        + rows[1] * shading.light_mm[1]
        + rows[2] * shading.light_mm[2];
    let centre = [0, 1, 2].map(|i| (n[i] / 2) as f64);
    let dt = d[ax] / r3[ax].abs();
    for sampling in [
        SamplingOptions::default(),
        SamplingOptions {
            skipping: Skipping::Off,
            ..Default::default()
        },
    ] {
        let (img, _) = light_term(&caster, &r, &lattice, sampling, &shading);
        let mut checked = 0;
        for v in 0..lattice.size()[1] {
            for u in 0..lattice.size()[0] {
                let [s1, s2] = lattice.position_mm(u, v);
                let x0 = rows[0] * s1 + rows[1] * s2;
                let mut want = 0.0;
                let mut magnitude = 0.0;
                let mut inside = true;
                for k in -1..=n[ax] as i64 {
                    let t = ((k as f64 - centre[ax]) * d[ax] - x0[ax]) / r3[ax];
                    let x = x0 + r3 * t;
                    let g = [0, 1, 2].map(|i| centre[i] + x[i] / d[i]);
                    inside &= (0..3)
                        .filter(|&i| i != ax)
                        .all(|i| g[i] > 1e-6 && g[i] < (n[i] - 1) as f64 - 1e-6);
                    let slice = |j: i64| {
                        if (0..n[ax] as i64).contains(&j) {
                            a.dot(x) + b + a[ax] * (j - k) as f64 * d[ax]
                        } else {
                            0.0
                        }
                    };
                    let mut grad = (slice(k + 1) - slice(k - 1)) / (2.0 * d[ax]) * light[ax];
                    if (0..n[ax] as i64).contains(&k) {
                        grad += (0..3)
                            .filter(|&i| i != ax)
                            .map(|i| a[i] * light[i])
                            .sum::<f64>();
                    }
                    let term = dt * (weight[0] + weight[1] * t) * grad;
                    want += term;
                    magnitude += term.abs();
                }
                if !inside {
                    continue;
                }
                checked += 1;
                let got = f64::from(img[u + lattice.size()[0] * v]);
                let tol = 8.0 * f64::from(f32::EPSILON) * magnitude;
                assert!(
                    (got - want).abs() <= tol,
                    "pixel ({u}, {v}): {got} vs {want} (tol {tol:.2e})"
                );
            }
        }
        assert!(checked > 50, "only {checked} rays inside");
    }
}

/// For a Gaussian blob the exact light term is
/// `S [w(c3) (l1 dP/ds1 + l2 dP/ds2) + l3 (C / (2 R)) P]`: along every ray the blob is symmetric
/// about the depth `c3` of its centre, so `P_C = w(c3) P`, and `integral w df/dt dt = C/(2R) P`.
///
/// The ray caster takes the trilinear interpolant's gradient, whose error sets the tolerance.
/// Where the rays cross voxel centres (an axis-aligned view) it is the central difference of
/// the voxels, which errs by `(h^2 / 6) f'''`; for the derivative of a Gaussian of width `sigma`
/// voxels that is `sqrt(15/4) / (6 sigma^2)` of it in L2 (the weighted moments
/// `<(3x - x^3)^2> = 15/8` against `<x^2> = 1/2`), in any direction. Along an oblique ray the
/// nodes' fractions sweep their cells and the first-order part of the cell-wise slope averages
/// out to the same order. The light's component along `r3` errs by as much in absolute terms
/// (the same gradient), though its exact sum, `C/(2R) P`, is small: so against the image of the
/// in-plane light `(l1, l2)` the error is that fraction times `|l| / |(l1, l2)|`. (A view whose
/// nodes keep their fractions along the ray, such as 45 degrees about an array axis, does not
/// average and errs to first order: twice this.) Keys' cubic, whose gradient is continuous and
/// more accurate, meets the same bound by a wide margin.
#[test]
fn a_gaussian_blob_has_the_closed_form() {
    for (dims, d, sigma_mm) in [
        ([48, 48, 48], [1.0; 3], 4.0),
        ([48, 64, 32], [0.8, 0.7, 1.5], 5.0),
    ] {
        let blob = Blob {
            centre: DVec3::new(1.3, -0.7, 2.1),
            sigma: sigma_mm,
            amp: 2.0,
        };
        let vol = blob_volume(dims, d, &[blob]);
        let caster = RayCaster::new(&vol).unwrap();
        let r = rotation([30.0, 20.0, 10.0]);
        let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
        let big_r = half_diagonal(dims, d);
        let c = 0.7;
        let weight = cue_weight(c, big_r);
        let strength = 1.5;
        let l = DVec3::new(0.5, -0.6, 0.62).normalize_or_zero();
        let centre = r.view_from_world(blob.centre);
        let w3 = weight[0] + weight[1] * centre.z;
        let want = reference(&lattice, |s| {
            let p = blob.projection(&r, s);
            let sigma2 = sigma_mm * sigma_mm;
            let (d1, d2) = (
                -(s[0] - centre.x) / sigma2 * p,
                -(s[1] - centre.y) / sigma2 * p,
            );
            strength * (w3 * (l.x * d1 + l.y * d2) + l.z * c / (2.0 * big_r) * p)
        });
        // The widest voxel sets the interpolation error.
        let sigma_vox = sigma_mm / d.iter().copied().fold(0.0, f64::max);
        let tol = (15.0f64 / 4.0).sqrt() / (6.0 * sigma_vox * sigma_vox) / l.x.hypot(l.y);
        let shading = Shading {
            light_mm: (l * strength).to_array(),
            depth_weight: weight,
        };
        for (sampling, interpolation) in [
            (Sampling::Slices, Interpolation::Trilinear),
            (Sampling::StepMm(0.4), Interpolation::Trilinear),
            (Sampling::Slices, Interpolation::Cubic),
        ] {
            let options = SamplingOptions {
                sampling,
                interpolation,
                ..Default::default()
            };
            let (img, _) = light_term(&caster, &r, &lattice, options, &shading);
            let (l2, worst, at) = errors(&img, &want);
            assert!(
                l2 < tol,
                "{dims:?} sigma {sigma_mm} {sampling:?} {interpolation:?}: rel L2 {l2:.3e} >= {tol:.3e}; worst {worst:.3e} at {at}"
            );
        }
    }
}

/// A volume of zeros but for single voxels on either side of brick faces (cells 8 b: voxels
/// 7, 8, 9, 15, 16, 17, ...) and a box: skipping zero bricks must keep every node whose
/// derivative reads one of them, including nodes a voxel beyond their own brick (the face rule's
/// central difference), for every sampling, axis-aligned and oblique.
#[test]
fn skipping_bricks_changes_nothing() {
    let n = [41, 34, 27];
    let mut data = vec![0.0f32; n[0] * n[1] * n[2]];
    let at = |i: [usize; 3]| i[0] + n[0] * (i[1] + n[1] * i[2]);
    for (k, p) in [
        [7, 20, 13],
        [16, 9, 8],
        [25, 15, 17],
        [33, 24, 9],
        [20, 7, 24],
        [12, 31, 15],
        [8, 16, 7],
    ]
    .iter()
    .enumerate()
    {
        data[at(*p)] = 1.0 + k as f32;
    }
    for i2 in 2..5 {
        for i1 in 25..30 {
            for i0 in 30..36 {
                data[at([i0, i1, i2])] = -2.5;
            }
        }
    }
    data[at([3, 3, 3])] = f32::NAN;
    let vol = Volume::from_vec(
        Dims::new(n).unwrap(),
        Spacing::new([1.0, 0.9, 1.1]).unwrap(),
        data,
    )
    .unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    let shading = Shading {
        light_mm: [0.6, -0.5, 0.7],
        depth_weight: [0.8, -0.01],
    };
    let mut skipped = 0;
    for angles in [
        [0.0, 0.0, 0.0],
        [90.0, 0.0, 0.0],
        [0.0, 90.0, 0.0],
        [30.0, 20.0, 10.0],
        [-50.0, 70.0, 15.0],
    ] {
        let r = rotation(angles);
        // Pixels of the voxels' size put axis-aligned rays on faces of the cells in-plane too.
        let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
        for (sampling, interpolation) in [
            (Sampling::Slices, Interpolation::Trilinear),
            (Sampling::StepMm(0.7), Interpolation::Trilinear),
            (Sampling::Slices, Interpolation::Cubic),
        ] {
            let options = |skipping| SamplingOptions {
                sampling,
                interpolation,
                skipping,
            };
            let (on, st) = light_term(&caster, &r, &lattice, options(Skipping::Bricks), &shading);
            let (off, so) = light_term(&caster, &r, &lattice, options(Skipping::Off), &shading);
            for (i, (x, y)) in on.iter().zip(&off).enumerate() {
                assert_eq!(
                    x.to_bits(),
                    y.to_bits(),
                    "{angles:?} {sampling:?} {interpolation:?} pixel {i}: {x} vs {y}"
                );
            }
            assert!(off.iter().any(|&x| x != 0.0));
            assert_eq!(st.samples_due(), so.samples_due());
            assert_eq!(so.samples_skipped, 0);
            skipped += st.samples_skipped;
        }
    }
    assert!(skipped > 0, "nothing was skipped: the test tested nothing");
}

/// A light of strength 0 adds nothing: the term is 0 at every pixel.
#[test]
fn no_light_is_no_term() {
    let vol = blob_volume(
        [20, 18, 16],
        [1.0; 3],
        &[Blob {
            centre: DVec3::ZERO,
            sigma: 3.0,
            amp: 1.0,
        }],
    );
    let caster = RayCaster::new(&vol).unwrap();
    let r = rotation([30.0, 20.0, 10.0]);
    let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
    let shading = Shading {
        light_mm: [0.0; 3],
        depth_weight: [0.7, -0.02],
    };
    let (img, stats) = light_term(&caster, &r, &lattice, SamplingOptions::default(), &shading);
    assert!(img.iter().all(|&x| x == 0.0));
    assert!(stats.samples > 0);
    // And a light gives a signed picture: faces towards it brighten, away from it darken.
    let (lit, _) = light_term(
        &caster,
        &r,
        &lattice,
        SamplingOptions::default(),
        &Shading::new([1.0, 0.0, 0.0]),
    );
    assert!(lit.iter().any(|&x| x > 0.0) && lit.iter().any(|&x| x < 0.0));
}

#[test]
fn bad_requests_are_errors() {
    let vol = Volume::from_fn(
        Dims::new([6, 5, 4]).unwrap(),
        Spacing::isotropic_mm(1.0),
        |i| {
            if i[0] == 2 { 3e36 } else { 0.0 }
        },
    )
    .unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    let r = Rotation::identity();
    let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
    let mut out = vec![0.0; lattice.len()];
    let render = |shading: Shading, out: &mut [f32]| {
        caster.render_light_into(
            &r,
            &lattice,
            &SamplingOptions::default(),
            &shading,
            out,
            &Control::none(),
        )
    };
    for bad in [
        Shading::new([f64::NAN, 0.0, 0.0]),
        Shading::new([0.0, f64::INFINITY, 0.0]),
        Shading {
            light_mm: [1.0, 0.0, 0.0],
            depth_weight: [1.0, f64::NAN],
        },
    ] {
        let e = render(bad, &mut out).unwrap_err();
        assert!(matches!(e, RaycastError::BadShading { .. }), "{e}");
    }
    // Sums of the values fit float32 (3e36 over a path of 14 mm); the derivative lit at 100 mm
    // along a path of 14 mm, up to 3e36 x 100 x 2 x 14 = 8e39, does not.
    let e = render(Shading::new([100.0, 0.0, 0.0]), &mut out).unwrap_err();
    assert!(matches!(e, RaycastError::Overflow { .. }), "{e}");
    let e = render(Shading::new([1e-3, 0.0, 0.0]), &mut out[..3]).unwrap_err();
    assert!(matches!(e, RaycastError::OutputLength { .. }), "{e}");
}
