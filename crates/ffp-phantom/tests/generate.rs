//! Generated volumes: layout, sampling, determinism, value ranges and memory refusal.

// Helpers outside #[test] functions unwrap too: a test whose setup fails should stop loudly.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeSet;

use ffp_core::{CoreError, Dims, Spacing, Volume};
use ffp_phantom::vessels::{NOISE_SIGMA, TISSUE};
use ffp_phantom::{Phantom, PhantomError, PhantomSpec};
use glam::DVec3;

fn anisotropic() -> (Dims, Spacing) {
    (
        Dims::new([40, 36, 28]).unwrap(),
        Spacing::new([0.8, 1.1, 1.5]).unwrap(),
    )
}

#[test]
fn volumes_have_the_asked_layout_and_sample_the_function_at_voxel_centres() {
    let (dims, spacing) = anisotropic();
    for phantom in Phantom::ALL {
        let scene = phantom.scene(dims, spacing);
        let volume = scene.generate().unwrap();
        assert_eq!(volume.dims(), dims);
        assert_eq!(volume.spacing(), spacing);
        for i in (0..40).step_by(3) {
            for j in (0..36).step_by(5) {
                for k in 0..28 {
                    let got = volume.at([i, j, k]);
                    // The row-by-row generation against point evaluation at the voxel, which for
                    // all but vessels is the phantom function at the core's own voxel position.
                    let alone = scene.voxel_value([i, j, k]) as f32;
                    if phantom != Phantom::Vessels {
                        let x = DVec3::from_array(volume.position_mm([i, j, k]));
                        assert_eq!(scene.voxel_value([i, j, k]), scene.value_mm(x));
                    }
                    if phantom == Phantom::Blobs {
                        // The row recurrence is exact to ~1e-12 relative: at most one float32
                        // rounding step apart.
                        assert!(
                            (got - alone).abs() <= f32::EPSILON * alone.abs() + 1e-38,
                            "{phantom} voxel {i},{j},{k}: {got} vs {alone}"
                        );
                    } else {
                        assert_eq!(got, alone, "{phantom} voxel {i},{j},{k}");
                    }
                }
            }
        }
    }
}

#[test]
fn ellipsoid_phantoms_equal_point_evaluation_at_every_voxel() {
    // Row filling skips the point test away from each ellipsoid's surface; every voxel must still
    // equal point evaluation bit for bit, at odd sizes and anisotropic spacing too.
    let dims = Dims::new([71, 60, 45]).unwrap();
    let spacing = Spacing::new([0.9, 1.1, 1.3]).unwrap();
    for phantom in [Phantom::SheppLogan, Phantom::CtHead, Phantom::CtHeadPadded] {
        let scene = phantom.scene(dims, spacing);
        let volume = scene.generate().unwrap();
        let mut mismatches = 0;
        for k in 0..45 {
            for j in 0..60 {
                for i in 0..71 {
                    let alone = scene.voxel_value([i, j, k]) as f32;
                    mismatches += usize::from(volume.at([i, j, k]).to_bits() != alone.to_bits());
                }
            }
        }
        assert_eq!(mismatches, 0, "{phantom}");
    }
}

#[test]
fn the_same_object_at_every_size() {
    // Normalized points land on the same phantom value whatever the grid, anisotropic included.
    let grids = [
        (Dims::new([64; 3]).unwrap(), Spacing::isotropic_mm(1.0)),
        (Dims::new([256; 3]).unwrap(), Spacing::isotropic_mm(0.5)),
        (
            Dims::new([300, 300, 96]).unwrap(),
            Spacing::new([0.7, 0.7, 1.4]).unwrap(),
        ),
    ];
    for phantom in Phantom::ALL {
        if phantom == Phantom::CtHeadPadded {
            continue; // its cylinder follows each grid's field of view by design
        }
        let scenes: Vec<_> = grids.iter().map(|&(d, s)| phantom.scene(d, s)).collect();
        for k in 0..200 {
            let t = f64::from(k);
            let p = DVec3::new((t * 0.37).sin(), (t * 0.71).cos(), (t * 1.13).sin()) * 0.8;
            let values: Vec<f64> = scenes
                .iter()
                .map(|s| s.value_mm(p * s.frame().scale_mm()))
                .collect();
            for v in &values[1..] {
                // Identical up to the rounding of the scaled coordinates.
                assert!(
                    (v - values[0]).abs() <= 1e-9 * values[0].abs().max(1.0),
                    "{phantom} at {p}: {values:?}"
                );
            }
        }
    }
}

#[test]
fn generation_is_deterministic_and_independent_of_threads() {
    let (dims, spacing) = anisotropic();
    for phantom in [Phantom::Vessels, Phantom::SheppLogan, Phantom::Blobs] {
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| phantom.generate(dims, spacing).unwrap())
        };
        let one = run(1);
        let three = run(3);
        let again = phantom.generate(dims, spacing).unwrap();
        // Bitwise: compare the bits so that even NaN-free data is compared exactly.
        let bits = |v: &Volume<f32>| v.data().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert!(bits(&one) == bits(&three), "{phantom}: 1 vs 3 threads");
        assert!(bits(&one) == bits(&again), "{phantom}: run to run");
    }
}

fn hu_values(volume: &Volume<f32>) -> BTreeSet<i32> {
    volume.data().iter().map(|&x| x as i32).collect()
}

#[test]
fn ct_head_spans_air_to_metal_with_exactly_its_regions() {
    let volume = PhantomSpec::parse("phantom:ct-head:96")
        .unwrap()
        .generate()
        .unwrap();
    // The regions nest without overlap, so only the table's values occur.
    let want: BTreeSet<i32> = [-1000, 8, 28, 38, 40, 65, 1200, 1500, 3000].into();
    assert_eq!(hu_values(&volume), want);
    assert!(volume.data().iter().all(|x| x.fract() == 0.0));
    let stats = volume.stats();
    assert_eq!((stats.min, stats.max), (-1000.0, 3000.0));
    // Air outside and at the corners.
    assert_eq!(volume.at([0, 0, 0]), -1000.0);
    // The same at anisotropic spacing (the metal insert is smaller than two voxels there, so it may
    // fall between voxel centres; the rest must be there).
    let (dims, spacing) = anisotropic();
    let aniso = Phantom::CtHead.generate(dims, spacing).unwrap();
    let values = hu_values(&aniso);
    assert!(values.is_subset(&want));
    for hu in [-1000, 28, 38, 40, 1200] {
        assert!(values.contains(&hu), "{hu} missing at anisotropic spacing");
    }
}

#[test]
fn padded_ct_head_has_padding_outside_the_circle_and_the_head_inside() {
    let dims = Dims::new([64, 64, 40]).unwrap();
    let spacing = Spacing::isotropic_mm(1.0);
    let padded = Phantom::CtHeadPadded.generate(dims, spacing).unwrap();
    let plain = Phantom::CtHead.generate(dims, spacing).unwrap();
    for k in 0..40 {
        // Slice corners lie outside the inscribed circle of radius 32 mm, the centre inside.
        assert_eq!(padded.at([0, 0, k]), -3024.0);
        assert_eq!(padded.at([63, 63, k]), -3024.0);
        assert_eq!(padded.at([32, 32, k]), plain.at([32, 32, k]));
    }
    let mut outside = 0;
    for (p, h) in padded.data().iter().zip(plain.data()) {
        if *p == -3024.0 {
            outside += 1;
            assert_eq!(*h, -1000.0, "padding over the head");
        } else {
            assert_eq!(p, h);
        }
    }
    // Outside the circle: 1 - pi/4 of each slice.
    let fraction = f64::from(outside) / padded.data().len() as f64;
    assert!(
        (fraction - (1.0 - std::f64::consts::FRAC_PI_4)).abs() < 0.01,
        "{fraction}"
    );
}

#[test]
fn vessels_are_bright_on_a_dim_noisy_background() {
    let dims = Dims::new([96; 3]).unwrap();
    let spacing = Spacing::isotropic_mm(1.0);
    let scene = Phantom::Vessels.scene(dims, spacing);
    let volume = scene.generate().unwrap();
    let data = volume.data();
    let stats = volume.stats();
    assert!(stats.min > 0.0 && stats.max > 0.8, "{stats:?}");
    // Row-by-row generation (tubes gathered per row) against point evaluation (tubes per grid
    // cell), every voxel, bit for bit.
    let [n1, n2, n3] = dims.get();
    for k in 0..n3 {
        for j in 0..n2 {
            for i in 0..n1 {
                let alone = scene.voxel_value([i, j, k]) as f32;
                assert_eq!(volume.at([i, j, k]), alone, "voxel {i},{j},{k}");
            }
        }
    }
    let bright = data.iter().filter(|&&x| x > 0.5).count() as f64 / data.len() as f64;
    // A sparse tree: well under 5% of the voxels, but some.
    assert!(bright > 1e-4 && bright < 0.05, "{bright}");
    // Noise: in the head's central region away from vessels the value is the Rician magnitude
    // |s + sigma (n1 + i n2)| of the tissue signal s ~ 0.1, whose expansion at SNR s / sigma = 5 gives
    // mean s + sigma^2 / (2 s) (next term sigma^4 / (8 s^3) ~ 2e-5) and standard deviation
    // sigma (1 + sigma^2 / (4 s^2)), at most 1.3% above sigma.
    let mut residuals = Vec::new();
    for k in 40..56 {
        for j in 40..56 {
            for i in 40..56 {
                let x = DVec3::from_array(volume.position_mm([i, j, k]));
                let s = scene.value_mm(x);
                if (s - TISSUE).abs() < 0.02 {
                    let expected = s + NOISE_SIGMA.powi(2) / (2.0 * s);
                    residuals.push(f64::from(volume.at([i, j, k])) - expected);
                }
            }
        }
    }
    let n = residuals.len() as f64;
    assert!(n > 2000.0, "{n}");
    let mean = residuals.iter().sum::<f64>() / n;
    let sd = (residuals.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt();
    // Five standard errors: sigma / sqrt(n) for the mean, sigma / sqrt(2 n) for the standard
    // deviation, plus the 1.3% Rician excess and the 2e-5 expansion remainder.
    assert!(
        mean.abs() < 5.0 * NOISE_SIGMA / n.sqrt() + 2e-5,
        "mean residual {mean}"
    );
    assert!(
        (sd - NOISE_SIGMA).abs() < 5.0 * NOISE_SIGMA / (2.0 * n).sqrt() + 0.013 * NOISE_SIGMA,
        "noise sd {sd}"
    );
}

#[test]
fn blobs_vanish_at_the_box_faces() {
    // Default size 128^3 of 1 mm: every face voxel is below 1e-12 of the largest peak (1.0).
    let volume = PhantomSpec::parse("phantom:blobs")
        .unwrap()
        .generate()
        .unwrap();
    let n = 128;
    let mut face_max = 0.0f32;
    for a in 0..n {
        for b in 0..n {
            for idx in [
                [0, a, b],
                [n - 1, a, b],
                [a, 0, b],
                [a, n - 1, b],
                [a, b, 0],
                [a, b, n - 1],
            ] {
                face_max = face_max.max(volume.at(idx));
            }
        }
    }
    assert!(face_max < 1e-12, "{face_max:e}");
    // The brightest blob (peak 1) is point-sampled at most half a voxel from its centre along each
    // axis, with sigmas >= 2.24 voxels: at least exp(-3 x 0.5^2 / (2 x 2.24^2)) = 0.928 of its peak.
    assert!(volume.stats().max > 0.928);
}

#[test]
fn refuses_volumes_that_do_not_fit_before_allocating() {
    let dims = Dims::new([100_000, 100_000, 1000]).unwrap();
    let err = Phantom::SheppLogan
        .generate(dims, Spacing::isotropic_mm(1.0))
        .unwrap_err();
    assert!(
        matches!(err, PhantomError::Core(CoreError::TooMuchMemory { .. })),
        "{err}"
    );
    assert!(err.to_string().contains("phantom volume"), "{err}");
}
