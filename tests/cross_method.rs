//! Cross-crate checks: Fourier projection and ray casting against the analytic projections of the
//! built-in phantoms, and against each other.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test code: a failed unwrap is a failed test

use ffp_core::{Angles, ImageLattice, Rotation, Spacing};
use ffp_fourier::{Accuracy, PrepareOptions, Projector, Spectrum};
use ffp_phantom::{Phantom, spec::parse_size};
use ffp_raycast::{RayCaster, RayMethod, RayOptions};
use ffp_suite::rel_l2;

fn scene(name: &str, size: &str, d: [f64; 3]) -> ffp_phantom::Scene {
    Phantom::from_name(name)
        .unwrap()
        .scene(parse_size(size).unwrap(), Spacing::new(d).unwrap())
}

fn ffp_view(v: &ffp_core::Volume<f32>, tol: f64, r: &Rotation, l: &ImageLattice) -> Vec<f32> {
    let opts = PrepareOptions {
        accuracy: Accuracy::Tolerance(tol),
        ..PrepareOptions::default()
    };
    let s = Spectrum::prepare(v, &opts, &ffp_core::Control::none()).unwrap();
    Projector::new(&s).render_image(r, l).unwrap().0
}

#[test]
fn ffp_matches_analytic_blobs_at_anisotropic_spacing() {
    // 160 x 160 x 107 voxels of 1 x 1 x 1.5 mm: a 160 mm cube in which the narrowest blob is still
    // 1.9 voxels wide along the coarse axis (spectrum below 1e-7 at its Nyquist frequency).
    let s = scene("blobs", "160x160x107", [1.0, 1.0, 1.5]);
    let v = s.generate().unwrap();
    let analytic = s.analytic().unwrap();
    for angles in [[30.0, 20.0, 10.0], [-47.0, 88.0, 133.0], [0.0, 90.0, 0.0]] {
        let r = Rotation::from_angles(Angles::new(angles[0], angles[1], angles[2]).unwrap());
        let l = ImageLattice::covering(&v, &r, None).unwrap();
        let want = analytic.analytic_sum(&r, &l, None);
        let got = ffp_view(&v, 1e-6, &r, &l);
        let err = rel_l2(&got, &want);
        // The blobs are sampled at several voxels per standard deviation, so their band-limited
        // interpolant differs from the continuous Gaussians by far less than 1e-4 (the sampling
        // floor); the projector adds at most its tolerance.
        assert!(err < 1e-4, "{angles:?}: {err:.3e}");
    }
}

#[test]
fn ray_sum_and_ffp_agree_on_band_limited_blobs() {
    let s = scene("blobs", "128", [1.0, 1.0, 1.0]);
    let v = s.generate().unwrap();
    let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
    let l = ImageLattice::covering(&v, &r, None).unwrap();
    let ffp = ffp_view(&v, 1e-5, &r, &l);
    let ray = RayCaster::new(&v)
        .unwrap()
        .render(&r, &l, &RayOptions::new(RayMethod::Sum))
        .unwrap();
    let ffp64: Vec<f64> = ffp.iter().map(|&x| f64::from(x)).collect();
    let err = rel_l2(&ray.data, &ffp64);
    // The two integrate different interpolants of the same samples. Projecting the trilinear
    // interpolant blurs the band-limited projection by the voxels' projected triangle footprints,
    // variance 1/6 voxel^2 per axis; on Gaussians of standard deviation >= 2.2 voxels that changes
    // the image by at most about (1/6) / 2.2^2 = 3.4 % (FFP-NOTES measured 0.7 to 1.4 % on CT).
    assert!(err < 3.4e-2, "{err:.3e}");
    assert!(
        err > 1e-4,
        "the two interpolants must differ measurably: {err:.3e}"
    );
}

#[test]
fn transparent_projections_conserve_mass_on_shepp_logan() {
    let s = scene("shepp-logan", "48", [1.0, 1.0, 1.0]);
    let v = s.generate().unwrap();
    let mass = v.mass();
    let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
    let l = ImageLattice::covering(&v, &r, None).unwrap();
    let total = |img: &[f32]| img.iter().map(|&x| f64::from(x)).sum::<f64>();
    let ffp = ffp_view(&v, 1e-3, &r, &l);
    assert!(
        (total(&ffp) - mass).abs() < 1e-6 * mass,
        "ffp {} vs {mass}",
        total(&ffp)
    );
    let ray = RayCaster::new(&v)
        .unwrap()
        .render(&r, &l, &RayOptions::new(RayMethod::Sum))
        .unwrap();
    // Joseph's sum conserves mass up to the lattice's aliasing of hard-edged voxel footprints.
    assert!(
        (total(&ray.data) - mass).abs() < 1e-3 * mass,
        "sum {} vs {mass}",
        total(&ray.data)
    );
}

/// At pixels coarser than the voxels Fourier projection gives the band-limited projection and
/// the ray caster point-samples: they differ by aliasing, not by either's error. Band-limited,
/// the ray-cast sum meets the Fourier view again, within the two interpolants' difference.
#[test]
fn band_limited_ray_sum_matches_ffp_at_coarse_pixels() {
    // The blobs of `ray_sum_and_ffp_agree_on_band_limited_blobs`, whose bound this shares.
    let s = scene("blobs", "128", [1.0, 1.0, 1.0]);
    let v = s.generate().unwrap();
    let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
    let caster = RayCaster::new(&v).unwrap();
    let options = RayOptions::new(RayMethod::Sum);
    for pixel in [6.0, 4.0] {
        let l = ImageLattice::covering(&v, &r, Some([pixel, pixel])).unwrap();
        let ffp: Vec<f64> = ffp_view(&v, 1e-5, &r, &l)
            .iter()
            .map(|&x| f64::from(x))
            .collect();
        let point = caster.render(&r, &l, &options).unwrap().data;
        let (banded, report) = ffp_fourier::bandlimit::band_limited(
            &v,
            &r,
            &l,
            &ffp_core::Limits::system(),
            |fine| -> Result<Vec<f32>, Box<dyn std::error::Error>> {
                Ok(caster.render(&r, fine, &options)?.data)
            },
        )
        .unwrap();
        assert!(report.factor.iter().all(|&k| k >= 3), "{report:?}");
        let aliased = rel_l2(&point, &ffp);
        let err = rel_l2(&banded, &ffp);
        // The same bound as at fine pixels (the trilinear footprints' blur, at most 3.4 %).
        assert!(err < 3.4e-2, "pixel {pixel}: band-limited {err:.3e}");
        // Point-sampled, these smooth blobs alias by 5 % at 4 mm and 25 % at 6 mm (measured;
        // 74 % on the smaller blobs of 32^3): several times the band-limited difference.
        assert!(
            aliased > 4.0 * err,
            "pixel {pixel}: point-sampled {aliased:.3e}, band-limited {err:.3e}"
        );
    }
}
