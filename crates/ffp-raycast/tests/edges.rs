//! Edge cases: long rays (f32 drift), rays grazing edges and corners, tiny volumes, slabs, NaN, bad
//! arguments.
#![allow(clippy::unwrap_used)]

mod common;

use common::rotation;
use ffp_core::mpr::{Mpr, MprOptions};
use ffp_core::{Dims, ImageLattice, KernelSpec, Rotation, Spacing, Volume};
use ffp_raycast::{
    RayCaster, RayMethod, RayOptions, RaycastError, Sampling, SamplingOptions, SlabOptions,
};

fn opts(method: RayMethod, sampling: Sampling) -> RayOptions {
    RayOptions {
        method,
        sampling: SamplingOptions {
            sampling,
            ..Default::default()
        },
    }
}

/// A ray of 2^20 samples of 0.1 (not exact in binary): f32 accumulation drifts by about
/// `N eps / 4 ~ 3e-2` relative here (each add rounds at the sum's ulp, which grows to 2^-8 while the
/// addend 0.1 is tiny against it). The caster's f64 sum must stay at f32 output precision (1e-6).
#[test]
fn long_rays_do_not_drift() {
    let n3 = 4096;
    let vol = Volume::from_fn(
        Dims::new([1, 1, n3]).unwrap(),
        Spacing::isotropic_mm(1.0),
        |_| 0.1,
    )
    .unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    let lattice = ImageLattice::new([1, 1], [1.0, 1.0]).unwrap();
    let h = 1.0 / 256.0;
    let img = caster
        .render(
            &Rotation::identity(),
            &lattice,
            &opts(RayMethod::Sum, Sampling::StepMm(h)),
        )
        .unwrap();
    // The zero-padded interpolant is a hat in each lateral axis (1 at the centre ray) and 0.1 along
    // the column, falling linearly to 0 over the voxel beyond each end: integral 0.1 n3.
    let want = f64::from(0.1f32) * n3 as f64;
    let got = f64::from(img.data[0]);
    assert!((got / want - 1.0).abs() < 1e-6, "{got} vs {want}");
    // The same samples summed in f32 drift measurably.
    let samples = img.stats.samples;
    assert!(samples > 1 << 20);
    let mut naive = 0.0f32;
    for _ in 0..samples {
        naive += 0.1;
    }
    let naive = f64::from(naive) * h;
    assert!(
        (naive / want - 1.0).abs() > 1e-3,
        "f32 would not drift: {naive} vs {want}"
    );
}

/// A 2^3 volume seen at a three-angle view whose direction has components of mixed sign: the ray
/// through the voxel at the origin (the box's far corner) touches the centre box only there, so
/// mip, minip and mean read exactly that voxel; rays a hair away miss.
#[test]
fn rays_grazing_a_corner_and_an_edge() {
    let vol = Volume::from_vec(
        Dims::new([2, 2, 2]).unwrap(),
        Spacing::isotropic_mm(1.0),
        vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0],
    )
    .unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    let r = rotation([30.0, 20.0, 10.0]);
    let dir = r.view_dir();
    assert!(dir.x > 0.0 && dir.y < 0.0 && dir.z > 0.0);
    let one = ImageLattice::new([1, 1], [1.0, 1.0]).unwrap();
    for method in [RayMethod::Mip, RayMethod::Minip, RayMethod::Mean] {
        let img = caster.render(&r, &one, &RayOptions::new(method)).unwrap();
        assert_eq!(img.data[0], 8.0, "{method}");
        assert_eq!(img.stats.rays_missed, 0);
    }
    // Pixels 0.5 mm away from the corner's ray miss (the corner's neighbourhood outside the box).
    let wide = ImageLattice::new([3, 3], [0.5, 0.5]).unwrap();
    let img = caster
        .render(&r, &wide, &RayOptions::new(RayMethod::Mip))
        .unwrap();
    assert_eq!(img.data[4], 8.0);
    assert!(img.stats.rays_missed > 0);
    // An axis view with rays along the box's edges: the edge column is read exactly.
    let lattice = ImageLattice::new([2, 2], [1.0, 1.0]).unwrap();
    let mip = caster
        .render(
            &Rotation::identity(),
            &lattice,
            &RayOptions::new(RayMethod::Mip),
        )
        .unwrap();
    assert_eq!(mip.data, vec![5.0, 6.0, 7.0, 8.0]);
}

/// A single voxel: its interpolant is the product of three hats, so the sum along a ray through its
/// centre is `int prod_a (1 - |t r3_a / d_a|)_+ dt`, computed here by 1e5-point midpoint quadrature
/// (error ~ 1e-10). The fine step marcher (h = 1e-3 mm) integrates the piecewise cubic with a
/// trapezoid error below `h^2 / 12 max|f''| L ~ 1e-6` of it, so 1e-5 is asserted; mip, minip and
/// mean read the voxel itself (the centre box is the voxel's point).
#[test]
fn a_single_voxel() {
    let vol = Volume::from_vec(
        Dims::new([1, 1, 1]).unwrap(),
        Spacing::new([1.0, 2.0, 0.5]).unwrap(),
        vec![3.0],
    )
    .unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    let r = rotation([30.0, 20.0, 10.0]);
    let one = ImageLattice::new([1, 1], [1.0, 1.0]).unwrap();
    let d = vol.spacing().mm();
    let dir = r.view_dir();
    let f = |t: f64| {
        3.0 * (0..3)
            .map(|a| (1.0 - (t * dir[a] / d[a]).abs()).max(0.0))
            .product::<f64>()
    };
    let reach = (0..3)
        .map(|a| d[a] / dir[a].abs())
        .fold(f64::INFINITY, f64::min);
    let m = 100_000u32;
    let want: f64 = (0..m)
        .map(|i| f(-reach + (f64::from(i) + 0.5) * 2.0 * reach / f64::from(m)))
        .sum::<f64>()
        * 2.0
        * reach
        / f64::from(m);
    let fine = caster
        .render(&r, &one, &opts(RayMethod::Sum, Sampling::StepMm(1e-3)))
        .unwrap();
    assert!(
        (f64::from(fine.data[0]) / want - 1.0).abs() < 1e-5,
        "{} vs {want}",
        fine.data[0]
    );
    for method in [RayMethod::Mip, RayMethod::Minip, RayMethod::Mean] {
        assert_eq!(
            caster
                .render(&r, &one, &RayOptions::new(method))
                .unwrap()
                .data[0],
            3.0
        );
    }
}

/// A slab of thickness 0 is the MPR slice (mip, minip and mean all read the interpolant at the
/// plane; points outside the centre box take the miss value, which for mip is MPR's fill, the
/// volume's minimum). ffp-core's resampler and the caster both interpolate in f32: 1e-5 of the
/// values' scale.
#[test]
fn thin_slab_is_mpr() {
    let dims = [20, 18, 16];
    let vol = Volume::from_fn(
        Dims::new(dims).unwrap(),
        Spacing::new([1.0, 0.9, 1.2]).unwrap(),
        |i| ((i[0] * 7 + i[1] * 13 + i[2] * 29) % 31) as f32 - 4.0,
    )
    .unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    let r = rotation([30.0, 20.0, 10.0]);
    let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
    for depth_mm in [0.0, 3.3, -5.0] {
        let mpr = Mpr::new(&vol)
            .render(
                &r,
                &lattice,
                &MprOptions {
                    depth_mm,
                    kernel: KernelSpec::Linear,
                },
            )
            .unwrap();
        let slab = caster
            .render_slab(
                &r,
                &lattice,
                &SlabOptions {
                    thickness_mm: 0.0,
                    depth_mm,
                    mode: RayMethod::Mip,
                },
                &SamplingOptions::default(),
            )
            .unwrap();
        for (i, (a, b)) in mpr.iter().zip(&slab.data).enumerate() {
            assert!(
                (a - b).abs() <= 1e-5 * 30.0,
                "depth {depth_mm} pixel {i}: mpr {a} slab {b}"
            );
        }
    }
}

/// Thick-slab reductions against a brute-force twin: the textbook interpolant on 4001 points across
/// the slab (max, min; the trapezoid mean and sum). The caster samples the slab at Joseph's nodes
/// and its two faces, so its max can miss a peak between nodes by the interpolant's variation over
/// half a node step, at most `L dt / 2` for a volume of Lipschitz constant `L` (voxel values 0..10
/// changing by at most 10 a voxel here: 5 dt); sums and means are trapezoid rules of a piecewise
/// cubic with kinks, off by at most `dt / 2` times the total variation over the slab's end gaps.
/// A smooth volume (a Gaussian, sigma 4 voxels) keeps those bounds small: `|f'| <= amp / (sigma
/// sqrt(e))` and `|f''| <= amp / sigma^2`.
#[test]
fn thick_slabs_against_brute_force() {
    let sigma = 4.0;
    let amp = 10.0;
    let dims = [32, 30, 28];
    let d = [1.0, 1.0, 1.0];
    let vol = Volume::from_fn(Dims::new(dims).unwrap(), Spacing::new(d).unwrap(), |i| {
        let x = [0, 1, 2].map(|a| i[a] as f64 - (dims[a] / 2) as f64 - [2.0, -1.0, 3.0][a]);
        (amp * (-(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) / (2.0 * sigma * sigma)).exp()) as f32
    })
    .unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    let r = rotation([30.0, 20.0, 10.0]);
    let lattice = ImageLattice::new([24, 24], [1.0, 1.0]).unwrap();
    let (thickness_mm, depth_mm) = (7.0, 1.5);
    let c = vol.dims().centre();
    let n = dims;
    let interp = |x: glam::DVec3| -> Option<f64> {
        let g = [0, 1, 2].map(|a| c[a] as f64 + x[a] / d[a]);
        if (0..3).any(|a| g[a] < 0.0 || g[a] > (n[a] - 1) as f64) {
            return None;
        }
        let i = [0, 1, 2].map(|a| (g[a].floor() as usize).min(n[a].saturating_sub(2)));
        let mut acc = 0.0;
        for corner in 0..8 {
            let mut w = 1.0;
            let mut idx = [0; 3];
            for a in 0..3 {
                let hi = corner >> a & 1;
                idx[a] = i[a] + hi;
                let f = g[a] - i[a] as f64;
                w *= if hi == 1 { f } else { 1.0 - f };
            }
            acc += w * f64::from(vol.at(idx));
        }
        Some(acc)
    };
    let dt = 1.0 / r.view_dir().abs().max_element();
    let deriv = amp / (sigma * std::f64::consts::E.sqrt());
    let curv = amp / (sigma * sigma);
    for mode in RayMethod::ALL {
        let img = caster
            .render_slab(
                &r,
                &lattice,
                &SlabOptions {
                    thickness_mm,
                    depth_mm,
                    mode,
                },
                &SamplingOptions::default(),
            )
            .unwrap();
        let [m1, m2] = lattice.size();
        for v in 0..m2 {
            for u in 0..m1 {
                let s = lattice.position_mm(u, v);
                let m = 4000;
                let pts: Vec<Option<f64>> = (0..=m)
                    .map(|j| {
                        let t = depth_mm - thickness_mm / 2.0 + thickness_mm * j as f64 / m as f64;
                        interp(r.world_from_view(s[0], s[1], t))
                    })
                    .collect();
                let vals: Vec<f64> = pts.iter().flatten().copied().collect();
                let got = f64::from(img.data[u + m1 * v]);
                let (want, tol) = match mode {
                    RayMethod::Mip => (
                        vals.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                        deriv * dt / 2.0 + curv * dt * dt / 8.0,
                    ),
                    RayMethod::Minip => (
                        vals.iter().copied().fold(f64::INFINITY, f64::min),
                        deriv * dt / 2.0 + curv * dt * dt / 8.0,
                    ),
                    // Trapezoid over the brute-force points: the slab integral (all points lie in
                    // the box for these pixels) to ~1e-7; the caster's trapezoid on its nodes errs by
                    // `(T dt^2 / 12) |f''|`.
                    RayMethod::Sum => {
                        let h = thickness_mm / m as f64;
                        let sum: f64 = pts
                            .iter()
                            .enumerate()
                            .map(|(j, p)| {
                                let w = if j == 0 || j == m { 0.5 } else { 1.0 };
                                w * p.unwrap_or(0.0)
                            })
                            .sum::<f64>()
                            * h;
                        (sum, thickness_mm * dt * dt / 12.0 * curv)
                    }
                    RayMethod::Mean => {
                        let sum: f64 = vals.iter().sum::<f64>() / vals.len().max(1) as f64;
                        (sum, dt * dt / 12.0 * curv)
                    }
                };
                if pts.iter().all(Option::is_some) {
                    assert!(
                        (got - want).abs() <= tol,
                        "{mode} ({u},{v}): {got} vs {want} (tol {tol:.3e})"
                    );
                }
            }
        }
    }
}

#[test]
fn nan_volume_and_misses() {
    let vol = Volume::from_vec(
        Dims::new([2, 2, 2]).unwrap(),
        Spacing::isotropic_mm(1.0),
        vec![f32::NAN; 8],
    )
    .unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    let lattice = ImageLattice::new([3, 3], [1.0, 1.0]).unwrap();
    for method in RayMethod::ALL {
        let img = caster
            .render(
                &rotation([10.0, 20.0, 30.0]),
                &lattice,
                &RayOptions::new(method),
            )
            .unwrap();
        assert!(
            img.data.iter().all(|&x| x == 0.0),
            "{method}: {:?}",
            img.data
        );
    }
}

#[test]
fn bad_arguments_are_errors() {
    let vol = Volume::zeros(Dims::new([4, 4, 4]).unwrap(), Spacing::isotropic_mm(1.0)).unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    let r = Rotation::identity();
    let lattice = ImageLattice::new([4, 4], [1.0, 1.0]).unwrap();
    for h in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = caster
            .render(&r, &lattice, &opts(RayMethod::Sum, Sampling::StepMm(h)))
            .unwrap_err();
        assert!(matches!(e, RaycastError::BadStep(_)), "{e}");
    }
    let e = caster
        .render(&r, &lattice, &opts(RayMethod::Sum, Sampling::StepMm(1e-12)))
        .unwrap_err();
    assert!(matches!(e, RaycastError::TooManySamples { .. }), "{e}");
    let e = caster
        .render_slab(
            &r,
            &lattice,
            &SlabOptions {
                thickness_mm: -1.0,
                depth_mm: 0.0,
                mode: RayMethod::Mip,
            },
            &SamplingOptions::default(),
        )
        .unwrap_err();
    assert!(matches!(e, RaycastError::BadSlab { .. }), "{e}");
    let mut short = vec![0.0; 3];
    let e = caster
        .render_into(
            &r,
            &lattice,
            &RayOptions::default(),
            &mut short,
            &ffp_core::Control::none(),
        )
        .unwrap_err();
    assert_eq!(e, RaycastError::OutputLength { want: 16, got: 3 });
}

/// A volume whose spacing came from a float32 header field (0.7 mm stored as 0.69999999), seen
/// along an array axis at its native size with pixels of exactly 0.7 mm: the edge rays run a hair
/// (1.7e-8 of their index) outside the box of centres and must still read the edge voxels, for
/// every method, along each of the three axes (and for the decimal spacing on either side).
#[test]
fn rays_within_rounding_of_a_face_belong_to_the_box() {
    let d32 = f64::from(0.7f32);
    for (d, p) in [(d32, 0.7), (0.7, d32), (f64::from(0.3f32), 0.3)] {
        for n in [8, 9, 255] {
            let dims = [n, n - 1, 5];
            let vol = Volume::from_fn(
                Dims::new(dims).unwrap(),
                Spacing::new([d; 3]).unwrap(),
                |i| (1 + (i[0] * 7 + i[1] * 13 + i[2] * 29) % 31) as f32,
            )
            .unwrap();
            let caster = RayCaster::new(&vol).unwrap();
            // Rays along axis 3 (identity), axis 1 (beta = 90) and axis 2 (alpha = 90).
            for (angles, image_axes) in [
                ([0.0, 0.0, 0.0], [0, 1]),
                ([0.0, 90.0, 0.0], [2, 1]),
                ([90.0, 0.0, 0.0], [0, 2]),
            ] {
                let r = rotation(angles);
                let size = image_axes.map(|a| dims[a]);
                let lattice = ImageLattice::new(size, [p, p]).unwrap();
                for method in [RayMethod::Mip, RayMethod::Minip, RayMethod::Mean] {
                    let img = caster
                        .render(&r, &lattice, &RayOptions::new(method))
                        .unwrap();
                    assert_eq!(
                        img.stats.rays_missed, 0,
                        "d {d} p {p} dims {dims:?} view {angles:?} {method}: {} rays missed",
                        img.stats.rays_missed
                    );
                }
            }
        }
    }
}

/// A step-sampled sum is the integral over the path inside the volume whatever the step: along a
/// column of 1s (whose zero-padded interpolant is 1 inside and ramps to 0 over the voxel beyond
/// each end, integral `n d`), each node stands for the part of the chord nearest to it, so the sum
/// errs by at most the two ramps' voxel, for steps from a third of a voxel to 1e39 mm. (Weighing
/// each node by the step gave 100 times the value at a step of 100 mm.)
#[test]
fn step_sums_integrate_the_chord_whatever_the_step() {
    for (n, d) in [(34usize, 1.0f64), (7, 0.7), (1, 2.0)] {
        let vol = Volume::from_fn(
            Dims::new([1, 1, n]).unwrap(),
            Spacing::isotropic_mm(d),
            |_| 1.0,
        )
        .unwrap();
        let caster = RayCaster::new(&vol).unwrap();
        let one = ImageLattice::new([1, 1], [d, d]).unwrap();
        let want = n as f64 * d;
        for h in [0.3 * d, d, 3.0 * d, 10.0, 100.0, 1e39] {
            for angles in [[0.0, 0.0, 0.0], [0.0, 0.0, 37.0]] {
                let img = caster
                    .render(
                        &rotation(angles),
                        &one,
                        &opts(RayMethod::Sum, Sampling::StepMm(h)),
                    )
                    .unwrap();
                let got = f64::from(img.data[0]);
                assert!(
                    (got - want).abs() <= d * (1.0 + 1e-6),
                    "n {n} d {d} step {h} {angles:?}: {got} vs {want}"
                );
            }
        }
    }
}
