//! Depth-cued and shaded Fourier projection against the direct DFT of its definition
//! (`ffp_fourier::cue`), closed forms and exact invariants.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test code: a failed unwrap is a failed test

use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume};
use ffp_fourier::reference::{axis_filling_slab, exact_cued_projection};
use ffp_fourier::{Accuracy, Cue, Light, PrepareOptions, Projector, Spectrum};

fn object(n: [usize; 3], d: [f64; 3]) -> Volume<f32> {
    let dims = Dims::new(n).unwrap();
    let c = dims.centre();
    Volume::from_fn(dims, Spacing::new(d).unwrap(), |i| {
        let x: Vec<f64> = (0..3)
            .map(|a| (i[a] as f64 - c[a] as f64) / (n[a] as f64 * 0.5))
            .collect();
        let ell = (x[0] - 0.1).powi(2) / 0.5 + (x[1] + 0.05).powi(2) / 0.3 + x[2].powi(2) / 0.6;
        let gauss = (-(x[0] * x[0] + (x[1] - 0.2).powi(2) + (x[2] - 0.3).powi(2)) * 6.0).exp();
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

fn rotation(a: [f64; 3]) -> Rotation {
    Rotation::from_angles(Angles::new(a[0], a[1], a[2]).unwrap())
}

fn spectrum(v: &Volume<f32>, tol: f64) -> Spectrum {
    let opts = PrepareOptions {
        accuracy: Accuracy::Tolerance(tol),
        depth_cue: true,
        ..PrepareOptions::default()
    };
    Spectrum::prepare(v, &opts, &ffp_core::Control::none()).unwrap()
}

/// The cases: hard edges, texture and a Gaussian off the centre in depth; anisotropic spacing;
/// odd, even and prime sizes; axis-aligned views (the derivative along one grid axis); the slab
/// whose mass sits on the transformed box's faces; a single voxel; a zoomed view.
/// A volume, the view's angles and the pixel (default: the voxels').
type Case = (Volume<f32>, [f64; 3], Option<[f64; 2]>);

fn cases() -> Vec<Case> {
    let point = Volume::from_fn(
        Dims::new([12, 10, 9]).unwrap(),
        Spacing::isotropic_mm(1.0),
        |i| {
            if i == [3, 7, 2] { 1.0 } else { 0.0 }
        },
    )
    .unwrap();
    vec![
        (object([16, 16, 16], [1.0; 3]), [30.0, 20.0, 10.0], None),
        (object([16, 16, 16], [1.0; 3]), [90.0, 90.0, 0.0], None),
        (object([15, 17, 12], [1.0; 3]), [0.0, 0.0, 0.0], None),
        (
            object([20, 14, 16], [0.7, 1.0, 1.3]),
            [-60.0, 35.0, 120.0],
            None,
        ),
        (
            object([13, 11, 7], [1.0, 1.2, 2.0]),
            [10.0, 70.0, 40.0],
            Some([0.7, 0.8]),
        ),
        (axis_filling_slab([24, 20, 4]), [40.0, 30.0, 0.0], None),
        (axis_filling_slab([24, 20, 4]), [0.0, 0.0, 0.0], None),
        (point, [25.0, -40.0, 65.0], None),
    ]
}

fn lit(c: f64, direction: [f64; 3], strength: f64) -> Cue {
    Cue {
        depth_cue: c,
        light: Some(Light {
            direction,
            strength,
        }),
    }
}

#[test]
fn cued_and_shaded_views_meet_the_tolerance_against_the_direct_dft() {
    for (v, a, pixel) in cases() {
        let r = rotation(a);
        let lattice = ImageLattice::covering(&v, &r, pixel).unwrap();
        for tol in [1e-2, 1e-3, 1e-4] {
            let s = spectrum(&v, tol);
            let mut p = Projector::new(&s);
            for cue in [
                Cue::depth(1.0),
                Cue::depth(0.4),
                lit(0.7, [1.0, 1.0, 1.0], 1.0),
                lit(0.0, [-0.3, 1.0, 0.2], 2.0),
            ] {
                let (img, _) = p.render_image_cued(&r, &lattice, &cue).unwrap();
                let exact = exact_cued_projection(&v, &r, &lattice, &cue);
                let err = ffp_core::metrics::rel_l2(&img, &exact);
                assert!(
                    err <= tol,
                    "{:?} at {a:?}, tol {tol:e} ({}), {cue:?}: error {err:.3e}",
                    v.dims().get(),
                    s.report().kernel
                );
            }
        }
    }
}

#[test]
fn a_zero_cue_is_the_plain_view_bit_for_bit() {
    let v = object([16, 14, 12], [1.0, 1.1, 0.9]);
    let s = spectrum(&v, 1e-3);
    let r = rotation([30.0, 20.0, 10.0]);
    let lattice = ImageLattice::covering(&v, &r, None).unwrap();
    let mut p = Projector::new(&s);
    let (plain, _) = p.render_image(&r, &lattice).unwrap();
    for cue in [Cue::depth(0.0), lit(0.0, [1.0, 0.0, 0.0], 0.0)] {
        let (cued, _) = p.render_image_cued(&r, &lattice, &cue).unwrap();
        assert_eq!(
            plain.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            cued.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }
}

#[test]
fn a_gaussian_blob_weighs_the_depth_of_its_centre() {
    // Along any ray an isotropic Gaussian is symmetric about the depth of its centre p, so the
    // t-weighted integral is its plain integral times t = r3 . p, and P_C = w(r3 . p) P exactly.
    let n = 32;
    let centre = [3.0, -2.0, 4.5];
    let sd = 2.5;
    let v = Volume::from_fn(
        Dims::new([n; 3]).unwrap(),
        Spacing::isotropic_mm(1.0),
        |i| {
            let r2: f64 = (0..3)
                .map(|a| (i[a] as f64 - (n / 2) as f64 - centre[a]).powi(2))
                .sum();
            (-r2 / (2.0 * sd * sd)).exp() as f32
        },
    )
    .unwrap();
    let tol = 1e-3;
    let s = spectrum(&v, tol);
    let big_r = 0.5 * (3.0 * (n as f64).powi(2)).sqrt();
    let mut p = Projector::new(&s);
    for a in [[0.0, 0.0, 0.0], [30.0, 20.0, 10.0], [-70.0, 110.0, 45.0]] {
        let r = rotation(a);
        let lattice = ImageLattice::covering(&v, &r, None).unwrap();
        let (plain, _) = p.render_image(&r, &lattice).unwrap();
        let c = 0.8;
        let (cued, _) = p.render_image_cued(&r, &lattice, &Cue::depth(c)).unwrap();
        let r3 = r.view_dir();
        let t = r3[0] * centre[0] + r3[1] * centre[1] + r3[2] * centre[2];
        let w = Cue::depth(c).weight(t, big_r);
        let want: Vec<f64> = plain.iter().map(|&x| w * f64::from(x)).collect();
        let err = ffp_core::metrics::rel_l2(&cued, &want);
        // Both images are within tol of their exact answers; the sampled Gaussian's tails beyond
        // the box are below 1e-8.
        assert!(err < 2.0 * tol, "{a:?}: t = {t:.2}, w = {w:.3}: {err:.2e}");
        // And the weight is far from 1, so the test can fail.
        assert!((w - 1.0).abs() > 0.3 || (w - (1.0 - c)).abs() > 0.1);
    }
}

#[test]
fn front_and_back_views_are_no_longer_mirror_images() {
    let v = object([16, 16, 16], [1.0; 3]);
    let s = spectrum(&v, 1e-3);
    let mut p = Projector::new(&s);
    // The back view turns the front by 180 degrees about the image's v axis: r1 and r3 flip.
    let front = rotation([0.0, 0.0, 0.0]);
    let back = rotation([0.0, 180.0, 0.0]);
    assert!((back.view_dir()[2] + 1.0).abs() < 1e-12);
    let lattice = ImageLattice::new([24, 24], [1.0, 1.0]).unwrap();
    let mirror = |img: &[f32]| -> Vec<f64> {
        // Pixel u at s1 = u - 12 shows -s1 in the back view: column 24 - u (column 0 has no
        // partner and is 0 here: the object lies within columns 1..23).
        let mut out = vec![0.0; 24 * 24];
        for vr in 0..24 {
            for u in 1..24 {
                out[vr * 24 + u] = f64::from(img[vr * 24 + (24 - u)]);
            }
        }
        out
    };
    let mut differ = |c: f64| {
        let (f, _) = p
            .render_image_cued(&front, &lattice, &Cue::depth(c))
            .unwrap();
        let (b, _) = p
            .render_image_cued(&back, &lattice, &Cue::depth(c))
            .unwrap();
        ffp_core::metrics::rel_l2(&f, &mirror(&b))
    };
    let (plain, cued) = (differ(0.0), differ(0.9));
    assert!(plain < 2e-3, "plain views mirror: {plain}");
    assert!(cued > 0.05, "cued views differ: {cued}");
}

#[test]
fn a_cued_view_conserves_the_weighted_mass() {
    let v = object([15, 13, 11], [1.0, 0.8, 1.3]);
    let s = spectrum(&v, 1e-2);
    let mut p = Projector::new(&s);
    let big_r = ffp_fourier::cue::half_diagonal_mm([15, 13, 11], [1.0, 0.8, 1.3]);
    for a in [[30.0, 20.0, 10.0], [0.0, 90.0, 0.0]] {
        let r = rotation(a);
        let lattice = ImageLattice::covering(&v, &r, None).unwrap();
        let cue = Cue::depth(0.9);
        let (img, _) = p.render_image_cued(&r, &lattice, &cue).unwrap();
        let [p1, p2] = lattice.pixel_mm();
        let got: f64 = img.iter().map(|&x| f64::from(x)).sum::<f64>() * p1 * p2;
        let r3 = r.view_dir();
        let mut want = 0.0;
        for i2 in 0..11 {
            for i1 in 0..13 {
                for i0 in 0..15 {
                    let x = v.position_mm([i0, i1, i2]);
                    let t = r3[0] * x[0] + r3[1] * x[1] + r3[2] * x[2];
                    want += f64::from(v.at([i0, i1, i2])) * cue.weight(t, big_r);
                }
            }
        }
        want *= v.spacing().voxel_volume_mm3();
        // At a tolerance of 1e-2, still float precision: the zero frequency is exact.
        assert!((got - want).abs() < 1e-5 * want, "{a:?}: {got} vs {want}");
    }
}

#[test]
fn cues_without_meaning_are_refused() {
    let v = object([8, 8, 8], [1.0; 3]);
    let s = spectrum(&v, 1e-2);
    let r = rotation([10.0, 0.0, 0.0]);
    let lattice = ImageLattice::covering(&v, &r, None).unwrap();
    let mut p = Projector::new(&s);
    for cue in [
        Cue::depth(1.5),
        lit(0.5, [0.0; 3], 1.0),
        lit(0.5, [1.0, 0.0, 0.0], -1.0),
    ] {
        let e = p.render_image_cued(&r, &lattice, &cue).unwrap_err();
        assert!(matches!(e, ffp_fourier::FourierError::BadCue(_)), "{e}");
    }
    let opts = PrepareOptions {
        accuracy: Accuracy::Manual {
            family: ffp_fourier::KernelFamily::Linear,
            width: None,
            sigma: 2.0,
            deapodize: true,
        },
        ..PrepareOptions::default()
    };
    let linear = Spectrum::prepare(&v, &opts, &ffp_core::Control::none()).unwrap();
    // Trilinear differentiates (piecewise): a cue renders, if coarsely.
    assert!(
        Projector::new(&linear)
            .render_image_cued(&r, &lattice, &Cue::depth(0.5))
            .is_ok()
    );
}
