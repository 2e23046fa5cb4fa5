//! The Fourier projector against its independent references: the direct f64 DTFT of CONVENTIONS.md,
//! plain sums along an axis, and exact invariants.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test code: a failed unwrap is a failed test

use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume};
use ffp_fourier::accuracy::width_for;
use ffp_fourier::reference::{axis_filling_slab, exact_projection};
use ffp_fourier::{Accuracy, KernelFamily, PrepareOptions, Projector, Spectrum};

/// The relative L2 error and the pixel where the images differ most (for messages).
fn rel_l2(got: &[f32], want: &[f64]) -> (f64, usize) {
    let (worst, _) = ffp_core::metrics::worst_pixel(got, want);
    (ffp_core::metrics::rel_l2(got, want), worst)
}

/// A test object with hard edges (an off-centre ellipsoid), smooth structure (a Gaussian), and
/// random texture, so that every frequency is present.
fn object(n: [usize; 3], d: [f64; 3]) -> Volume<f32> {
    let dims = Dims::new(n).unwrap();
    let c = dims.centre();
    Volume::from_fn(dims, Spacing::new(d).unwrap(), |i| {
        let x: Vec<f64> = (0..3)
            .map(|a| (i[a] as f64 - c[a] as f64) / (n[a] as f64 * 0.5))
            .collect();
        let ell = (x[0] - 0.1).powi(2) / 0.5 + (x[1] + 0.05).powi(2) / 0.3 + x[2].powi(2) / 0.6;
        let gauss = (-(x[0] * x[0] + (x[1] - 0.2).powi(2) + x[2] * x[2]) * 6.0).exp();
        let hash = ((i[0] * 73_856_093) ^ (i[1] * 19_349_663) ^ (i[2] * 83_492_791)) % 1000;
        let v = if ell < 1.0 {
            1.0 + 0.1 * hash as f64 / 1000.0
        } else {
            0.0
        } + 2.0 * gauss;
        v as f32
    })
    .unwrap()
}

fn render(
    v: &Volume<f32>,
    accuracy: Accuracy,
    angles: [f64; 3],
    pixel: Option<[f64; 2]>,
) -> (Vec<f32>, Vec<f64>) {
    let opts = PrepareOptions {
        accuracy,
        ..PrepareOptions::default()
    };
    let s = Spectrum::prepare(v, &opts, &ffp_core::Control::none()).unwrap();
    let r = Rotation::from_angles(Angles::new(angles[0], angles[1], angles[2]).unwrap());
    let lattice = ImageLattice::covering(v, &r, pixel).unwrap();
    let (img, _) = Projector::new(&s).render_image(&r, &lattice).unwrap();
    (img, exact_projection(v, &r, &lattice))
}

#[test]
fn meets_requested_tolerance_against_direct_dft() {
    let cases = [
        ([16, 16, 16], [1.0, 1.0, 1.0], [30.0, 20.0, 10.0], None),
        (
            [13, 11, 7],
            [0.9, 1.1, 1.6],
            [-47.0, 88.0, 133.0],
            Some([0.8, 1.2]),
        ),
        ([12, 9, 10], [0.5, 0.5, 1.5], [0.0, 90.0, 0.0], None),
    ];
    for (n, d, angles, pixel) in cases {
        let v = object(n, d);
        for tol in [
            1e-1,
            1e-2,
            1e-3,
            1e-4,
            1e-5,
            1e-6,
            ffp_fourier::accuracy::FLOAT32_FLOOR,
        ] {
            let (img, exact) = render(&v, Accuracy::Tolerance(tol), angles, pixel);
            let (err, worst) = rel_l2(&img, &exact);
            assert!(
                err <= tol,
                "{n:?} {d:?} {angles:?} tol {tol}: error {err:.3e}, worst pixel {worst}: {} vs {}",
                img[worst],
                exact[worst]
            );
        }
    }
}

/// Without the guard voxels around the support this object erred by up to 1.8e-3 at `--tol 1e-3`
/// (and 6.9e-3 with the memory-lean w = 5, sigma = 1.25); with them `--tol 1e-3` and the settings
/// a tight memory budget falls back to meet the tolerance (7.3e-4 at w = 5, sigma = 1.25: such
/// slabs are among the calibration objects and set that row of the table).
#[test]
fn objects_filling_an_axis_meet_the_tolerance() {
    let v = axis_filling_slab([48, 48, 4]);
    for angles in [[30.0, 20.0, 10.0], [0.0, 90.0, 0.0], [-47.0, 88.0, 133.0]] {
        let (img, exact) = render(&v, Accuracy::Tolerance(1e-3), angles, None);
        let (err, _) = rel_l2(&img, &exact);
        assert!(err <= 1e-3, "{angles:?} tol 1e-3: error {err:.3e}");
        // The settings a tight memory budget falls back to at this tolerance.
        for sigma in [1.5, 1.25] {
            let (w, _) = width_for(1e-3, sigma).unwrap();
            let manual = Accuracy::Manual {
                family: KernelFamily::ExpSemicircle,
                width: Some(w),
                sigma,
                deapodize: true,
            };
            let (img, exact) = render(&v, manual, angles, None);
            let (err, _) = rel_l2(&img, &exact);
            assert!(
                err <= 1e-3,
                "{angles:?} w {w} sigma {sigma}: error {err:.3e}"
            );
        }
    }
}

#[test]
fn paper_method_is_far_less_accurate() {
    let v = object([16, 16, 16], [1.0; 3]);
    let (img, exact) = render(&v, Accuracy::Paper, [30.0, 20.0, 10.0], None);
    let (paper, _) = rel_l2(&img, &exact);
    let (img, exact) = render(&v, Accuracy::Tolerance(1e-3), [30.0, 20.0, 10.0], None);
    let (ours, _) = rel_l2(&img, &exact);
    assert!(
        paper > 1e-2 && ours < paper / 10.0,
        "paper {paper:.3e}, ours {ours:.3e}"
    );
}

#[test]
fn axis_aligned_view_is_the_plain_sum() {
    let (n, d) = ([10, 9, 7], [1.0, 1.0, 2.5]);
    let v = object(n, d);
    let r = Rotation::identity();
    let lattice = ImageLattice::new([n[0], n[1]], [d[0], d[1]]).unwrap();
    let opts = PrepareOptions {
        accuracy: Accuracy::Tolerance(1e-5),
        ..PrepareOptions::default()
    };
    let s = Spectrum::prepare(&v, &opts, &ffp_core::Control::none()).unwrap();
    let (img, _) = Projector::new(&s).render_image(&r, &lattice).unwrap();
    let want: Vec<f64> = (0..n[0] * n[1])
        .map(|k| {
            (0..n[2])
                .map(|i3| f64::from(v.at([k % n[0], k / n[0], i3])))
                .sum::<f64>()
                * d[2]
        })
        .collect();
    // The band-limited interpolant at the voxel positions is the samples, so the projection at pixels
    // on voxel columns is exactly the sum: only the requested tolerance separates them.
    let (err, _) = rel_l2(&img, &want);
    assert!(err < 1e-5, "error {err:.3e}");
}

#[test]
fn mass_is_conserved_to_float_precision() {
    let v = object([15, 12, 9], [0.7, 1.0, 1.3]);
    let mass = v.mass();
    for tol in [1e-1, 1e-3] {
        for angles in [[30.0, 20.0, 10.0], [0.0, 0.0, 0.0], [90.0, 45.0, -60.0]] {
            let (img, _) = render(&v, Accuracy::Tolerance(tol), angles, None);
            let p = v.spacing().min_mm();
            let total: f64 = img.iter().map(|&x| f64::from(x)).sum::<f64>() * p * p;
            assert!(
                (total - mass).abs() <= 1e-6 * mass,
                "tol {tol} {angles:?}: {total} vs {mass}"
            );
        }
    }
}

#[test]
fn rotation_by_360_degrees_is_the_same_view() {
    let v = object([12, 12, 12], [1.0; 3]);
    let (a, _) = render(&v, Accuracy::Tolerance(1e-3), [30.0, 20.0, 10.0], None);
    let (b, _) = render(&v, Accuracy::Tolerance(1e-3), [390.0, 380.0, -350.0], None);
    let (err, _) = rel_l2(&a, &b.iter().map(|&x| f64::from(x)).collect::<Vec<_>>());
    // Angles differ by exact multiples of 360; only the last bits of sin/cos can differ.
    assert!(err < 1e-6, "{err:e}");
}

#[test]
fn a_sphere_looks_the_same_from_everywhere() {
    let n = 17;
    let dims = Dims::new([n; 3]).unwrap();
    let v = Volume::from_fn(dims, Spacing::isotropic_mm(1.0), |i| {
        let r2: f64 = i.iter().map(|&x| (x as f64 - 8.0).powi(2)).sum();
        // A smooth radial bump, nearly band-limited so that its samples' interpolant is near-isotropic.
        (-r2 / 8.0).exp() as f32
    })
    .unwrap();
    let lattice = ImageLattice::new([32, 32], [1.0, 1.0]).unwrap();
    let opts = PrepareOptions {
        accuracy: Accuracy::Tolerance(1e-4),
        ..PrepareOptions::default()
    };
    let s = Spectrum::prepare(&v, &opts, &ffp_core::Control::none()).unwrap();
    let mut p = Projector::new(&s);
    let (front, _) = p.render_image(&Rotation::identity(), &lattice).unwrap();
    let front64: Vec<f64> = front.iter().map(|&x| f64::from(x)).collect();
    for angles in [
        [37.0, 0.0, 0.0],
        [0.0, 71.0, 0.0],
        [13.0, -29.0, 161.0],
        [90.0, 90.0, 90.0],
    ] {
        let r = Rotation::from_angles(Angles::new(angles[0], angles[1], angles[2]).unwrap());
        let (img, _) = p.render_image(&r, &lattice).unwrap();
        let (err, _) = rel_l2(&img, &front64);
        // A Gaussian of sigma 2 voxels is band-limited to about 1e-4 at the voxels' Nyquist frequency,
        // so its interpolant differs from a rotated copy by about that much.
        assert!(err < 2e-3, "{angles:?}: {err:.3e}");
    }
}

/// A single bright voxel has a flat spectrum: the unpaired column `a = -M1/2` of an even image
/// carries as much as any, so a wrong phase there (it once took the pixel-order shift twice) shows
/// at full weight, where smooth objects hide it.
#[test]
fn a_single_bright_voxel_meets_the_tolerance() {
    let dims = Dims::new([16, 16, 16]).unwrap();
    let v = Volume::from_fn(dims, Spacing::isotropic_mm(1.0), |i| {
        if i == [9, 7, 8] { 1.0 } else { 0.0 }
    })
    .unwrap();
    for angles in [[30.0, 20.0, 10.0], [45.0, 45.0, 0.0]] {
        for pixel in [None, Some([0.9, 1.1])] {
            let (img, exact) = render(&v, Accuracy::Tolerance(1e-3), angles, pixel);
            let (err, worst) = rel_l2(&img, &exact);
            assert!(
                err <= 1e-3,
                "{angles:?} {pixel:?}: error {err:.3e} at pixel {worst}"
            );
        }
    }
}

#[test]
fn thin_and_prime_volumes() {
    for (n, angles) in [
        ([1, 9, 8], [20.0, 30.0, 40.0]),
        ([7, 11, 13], [10.0, 50.0, 70.0]),
        ([5, 3, 1], [0.0, 0.0, 33.0]),
    ] {
        let v = object(n, [1.0; 3]);
        let (img, exact) = render(&v, Accuracy::Tolerance(1e-4), angles, None);
        let (err, _) = rel_l2(&img, &exact);
        assert!(err <= 1e-4, "{n:?}: {err:.3e}");
    }
}

#[test]
fn zoomed_view_does_not_wrap() {
    let v = object([16, 16, 16], [1.0; 3]);
    let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
    let small = ImageLattice::new([12, 10], [0.5, 0.5]).unwrap();
    let s = Spectrum::prepare(&v, &PrepareOptions::default(), &ffp_core::Control::none()).unwrap();
    let mut p = Projector::new(&s);
    let (img, report) = p.render_image(&r, &small).unwrap();
    assert!(report.computed_size[0] > 12);
    // The same pixels of a covering image computed directly.
    let big = ImageLattice::new(report.computed_size, [0.5, 0.5]).unwrap();
    let exact = exact_projection(&v, &r, &big);
    let [bm1, bm2] = report.computed_size;
    let want: Vec<f64> = (0..10)
        .flat_map(|vv| (0..12).map(move |u| (u, vv)))
        .map(|(u, vv)| exact[(vv + bm2 / 2 - 5) * bm1 + u + bm1 / 2 - 6])
        .collect();
    let (err, _) = rel_l2(&img, &want);
    assert!(err < 1e-3, "{err:.3e}");
}

#[test]
fn plane_points_on_the_nyquist_box_boundary_are_kept() {
    // An axial view of 1 mm voxels on a 20 x 20 image of 1 mm: the unpaired column a = -10 has
    // k1 = -1/(2 d1) exactly, on the Nyquist box's face, where rounding of the plane coordinate must
    // not decide whether the column is kept (the report's stability case found 2.7e-2 error here).
    let v = object([14, 14, 14], [1.0; 3]);
    let r = Rotation::identity();
    // At sigma 1.5 the 14 voxels and their two guard voxels are padded to 24, and the column sits
    // at -10 * 24/20, which is -12.000000000000002 in floating point. Width 6 there: predicted
    // error 5.6e-5.
    let lattice = ImageLattice::new([20, 20], [1.0, 1.0]).unwrap();
    let opts = PrepareOptions {
        accuracy: Accuracy::Manual {
            family: KernelFamily::ExpSemicircle,
            width: Some(6),
            sigma: 1.5,
            deapodize: true,
        },
        ..PrepareOptions::default()
    };
    let s = Spectrum::prepare(&v, &opts, &ffp_core::Control::none()).unwrap();
    assert_eq!(s.report().padded[0], 24);
    let (img, _) = Projector::new(&s).render_image(&r, &lattice).unwrap();
    let (err, _) = rel_l2(&img, &exact_projection(&v, &r, &lattice));
    assert!(err <= 1e-4, "{err:.3e}");
}

#[test]
fn huge_and_tiny_values_are_scaled_not_overflowed() {
    let v = object([16, 16, 16], [1.0; 3]);
    let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
    let lattice = ImageLattice::covering(&v, &r, None).unwrap();
    let exact = exact_projection(&v, &r, &lattice);
    // 1e35: the voxel sum (about 1e38 x the deapodization gain) would overflow float32 inside an
    // unscaled FFT; line integrals (at most 3 x 28 mm x 1e35) still fit.
    for scale in [1e35f32, 1e-35f32] {
        let scaled = Volume::from_vec(
            v.dims(),
            v.spacing(),
            v.data().iter().map(|x| x * scale).collect(),
        )
        .unwrap();
        let opts = PrepareOptions {
            accuracy: Accuracy::Tolerance(1e-3),
            ..PrepareOptions::default()
        };
        let s = Spectrum::prepare(&scaled, &opts, &ffp_core::Control::none()).unwrap();
        let (img, _) = Projector::new(&s).render_image(&r, &lattice).unwrap();
        assert!(
            img.iter().all(|x| x.is_finite()),
            "scale {scale:e}: non-finite pixels"
        );
        let want: Vec<f64> = exact.iter().map(|x| x * f64::from(scale)).collect();
        let (err, _) = rel_l2(&img, &want);
        assert!(err <= 1e-3, "scale {scale:e}: {err:.3e}");
    }
    // 1e37: projections would exceed float32: a clear error, not an image of inf and NaN.
    let huge = Volume::from_vec(
        v.dims(),
        v.spacing(),
        v.data().iter().map(|x| x * 1e37).collect(),
    )
    .unwrap();
    let err = Spectrum::prepare(
        &huge,
        &PrepareOptions::default(),
        &ffp_core::Control::none(),
    )
    .unwrap_err();
    assert!(
        matches!(err, ffp_fourier::FourierError::Overflow { .. }),
        "{err}"
    );
    assert!(err.to_string().contains("float32"), "{err}");
}

/// One projector over many views keeps plans and buffers per computed size; coming back to a
/// size reuses them, and the image must be the very one a fresh projector renders.
#[test]
fn a_projector_reused_across_sizes_gives_fresh_results() {
    let v = object([14, 11, 9], [1.0, 1.2, 0.9]);
    let opts = PrepareOptions {
        accuracy: Accuracy::Tolerance(1e-3),
        ..PrepareOptions::default()
    };
    let s = Spectrum::prepare(&v, &opts, &ffp_core::Control::none()).unwrap();
    let lattice = ImageLattice::new([12, 12], [1.0, 1.0]).unwrap();
    let views: Vec<Rotation> = [[0.0, 0.0, 0.0], [30.0, 45.0, 10.0], [80.0, -20.0, 55.0]]
        .iter()
        .map(|a| Rotation::from_angles(Angles::new(a[0], a[1], a[2]).unwrap()))
        .collect();
    let mut shared = Projector::new(&s);
    let sizes: std::collections::BTreeSet<[usize; 2]> = views
        .iter()
        .map(|r| shared.computed_size(r, &lattice).unwrap())
        .collect();
    assert!(
        sizes.len() > 1,
        "the views must need different computed sizes"
    );
    for round in 0..2 {
        for r in &views {
            let (got, _) = shared.render_image(r, &lattice).unwrap();
            let (fresh, _) = Projector::new(&s).render_image(r, &lattice).unwrap();
            assert!(
                got.iter()
                    .zip(&fresh)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "round {round}"
            );
        }
    }
}
