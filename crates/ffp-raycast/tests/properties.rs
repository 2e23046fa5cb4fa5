//! Invariants on random volumes and views (proptest).
#![allow(clippy::unwrap_used)]

mod common;

use common::rotation;
use ffp_core::{Dims, ImageLattice, Spacing, Volume};
use ffp_raycast::{
    Interpolation, RayCaster, RayMethod, RayOptions, Sampling, SamplingOptions, Skipping,
    SlabOptions,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng, rngs::StdRng};

/// A sparse volume: a few bright boxes and lines on a background, some negative, some NaN, so that
/// bricks of every kind (zero, low, high, NaN) occur.
fn sparse_volume(dims: [usize; 3], d: [f64; 3], seed: u64, nan: bool) -> Volume<f32> {
    let mut rng = StdRng::seed_from_u64(seed);
    let n = dims[0] * dims[1] * dims[2];
    let mut data = vec![0.0f32; n];
    for _ in 0..6 {
        let lo = dims.map(|m| rng.random_range(0..m));
        let len = dims.map(|m| rng.random_range(1..=m.div_ceil(3)));
        let value = rng.random_range(-2.0f32..10.0);
        for i2 in lo[2]..(lo[2] + len[2]).min(dims[2]) {
            for i1 in lo[1]..(lo[1] + len[1]).min(dims[1]) {
                for i0 in lo[0]..(lo[0] + len[0]).min(dims[0]) {
                    data[i0 + dims[0] * (i1 + dims[1] * i2)] = value + rng.random_range(0.0..0.5);
                }
            }
        }
    }
    if nan {
        for _ in 0..n / 50 {
            data[rng.random_range(0..n)] = f32::NAN;
        }
    }
    Volume::from_vec(Dims::new(dims).unwrap(), Spacing::new(d).unwrap(), data).unwrap()
}

/// Textbook trilinear interpolation at continuous index g, clamped into the centre box; `None` if a
/// NaN voxel's tap has nonzero weight, or would have within `NAN_BAND` of `g`.
///
/// The band: the caster computes a node's position from the rotation in its own order of f64
/// operations, so on a voxel plane it may land ~1e-15 to either side of the position computed
/// here, and a NaN neighbour then has weight ~1e-16 there (the sample is missing) and 0 here. Such
/// a sample is ambiguous, not wrong either way; 1e-9 is far above that rounding and far below
/// any weight that moves a sample by the test's 1e-4 tolerance.
fn textbook(vol: &Volume<f32>, g: [f64; 3]) -> Option<f64> {
    const NAN_BAND: f64 = 1e-9;
    let n = vol.dims().get();
    let mut acc = 0.0;
    for i2 in 0..n[2] {
        for i1 in 0..n[1] {
            for i0 in 0..n[0] {
                let offsets = [i0, i1, i2].map(|i| i as f64);
                let offsets = [0, 1, 2].map(|q| (g[q] - offsets[q]).abs());
                let v = vol.at([i0, i1, i2]);
                if v.is_nan() && offsets.iter().all(|&o| o < 1.0 + NAN_BAND) {
                    return None;
                }
                let w: f64 = offsets.iter().map(|o| (1.0 - o).max(0.0)).product();
                if w > 0.0 {
                    acc += w * f64::from(v);
                }
            }
        }
    }
    Some(acc)
}

fn angles() -> impl Strategy<Value = [f64; 3]> {
    prop_oneof![
        [-180.0..180.0f64, -180.0..180.0f64, -180.0..180.0f64],
        // Axis-aligned and 45-degree views, where rays run along faces and edges.
        (0..8i32, 0..8i32, 0..8i32).prop_map(|(a, b, c)| [a, b, c].map(|x| f64::from(x) * 45.0)),
    ]
}

/// The body of `mip_bounds_every_sample` (documented there) for one input.
fn mip_bounds(seed: u64, a: [f64; 3], nan: bool, dims: [usize; 3]) -> Result<(), TestCaseError> {
    let d = [1.0, 0.8, 1.3];
    let vol = sparse_volume(dims, d, seed, nan);
    let stats = vol.stats();
    let caster = RayCaster::new(&vol).unwrap();
    let r = rotation(a);
    let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
    let mip = caster
        .render(&r, &lattice, &RayOptions::new(RayMethod::Mip))
        .unwrap()
        .data;
    let minip = caster
        .render(&r, &lattice, &RayOptions::new(RayMethod::Minip))
        .unwrap()
        .data;
    let c = vol.dims().centre();
    let dir = [0, 1, 2].map(|x| r.view_dir()[x] / d[x]);
    let ax = (0..3)
        .max_by(|&x, &y| dir[x].abs().total_cmp(&dir[y].abs()))
        .unwrap();
    let [m1, m2] = lattice.size();
    for v in 0..m2 {
        for u in 0..m1 {
            let i = u + m1 * v;
            prop_assert!(
                mip[i] >= stats.min && mip[i] <= stats.max,
                "mip {} {stats:?}",
                mip[i]
            );
            prop_assert!(
                minip[i] >= stats.min && minip[i] <= stats.max,
                "minip {} {stats:?}",
                minip[i]
            );
            let s = lattice.position_mm(u, v);
            let x = r.world_from_view(s[0], s[1], 0.0);
            let g0 = [0, 1, 2].map(|k| c[k] as f64 + x[k] / d[k]);
            for k in 0..dims[ax] {
                let t = (k as f64 - g0[ax]) / dir[ax];
                let g = [0, 1, 2].map(|q| g0[q] + t * dir[q]);
                if (0..3).any(|q| g[q] < -1e-9 || g[q] > (dims[q] - 1) as f64 + 1e-9) {
                    continue;
                }
                let g = [0, 1, 2].map(|q| g[q].clamp(0.0, (dims[q] - 1) as f64));
                if let Some(f) = textbook(&vol, g) {
                    prop_assert!(
                        f64::from(mip[i]) >= f - 1e-4,
                        "({u},{v}) k={k}: mip {} < {f}",
                        mip[i]
                    );
                    prop_assert!(
                        f64::from(minip[i]) <= f + 1e-4,
                        "({u},{v}) k={k}: minip {} > {f}",
                        minip[i]
                    );
                }
            }
        }
    }
    Ok(())
}

/// A NaN voxel beside a node that lies on a voxel plane (rotation by 45 degrees): the caster's
/// position rounds to the NaN's side, the reference's to the plane (first drawn by proptest in CI).
#[test]
fn mip_bounds_beside_a_nan_on_a_voxel_plane() {
    mip_bounds(232, [90.0, 45.0, 135.0], true, [10, 6, 8]).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Skipping changes no bit of any image: every method, both samplings, whole rays and slabs.
    #[test]
    fn skipping_is_invisible(seed in 0u64..1000, a in angles(), nan in any::<bool>(),
                             dims in [3usize..28, 3usize..28, 1usize..20],
                             step in prop_oneof![Just(None), (0.2..1.5f64).prop_map(Some)],
                             slab in prop_oneof![Just(None), (0.0..12.0f64, -6.0..6.0f64).prop_map(Some)]) {
        let vol = sparse_volume(dims, [1.0, 0.8, 1.3], seed, nan);
        let caster = RayCaster::new(&vol).unwrap();
        let r = rotation(a);
        let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
        let sampling = step.map_or(Sampling::Slices, Sampling::StepMm);
        for method in RayMethod::ALL {
            let render = |skipping| {
                let s = SamplingOptions { sampling, skipping, ..Default::default() };
                match slab {
                    None => caster.render(&r, &lattice, &RayOptions { method, sampling: s }),
                    Some((thickness_mm, depth_mm)) => caster.render_slab(
                        &r, &lattice, &SlabOptions { thickness_mm, depth_mm, mode: method }, &s),
                }
                .unwrap()
            };
            let on = render(Skipping::Bricks);
            let off = render(Skipping::Off);
            prop_assert_eq!(off.stats.samples_skipped, 0);
            prop_assert_eq!(on.stats.samples_due(), off.stats.samples);
            for (i, (x, y)) in on.data.iter().zip(&off.data).enumerate() {
                prop_assert!(x.to_bits() == y.to_bits(), "{method} pixel {i}: {x} vs {y}");
            }
        }
    }

    /// MIP is at least every sample on its ray (the trilinear interpolant where the ray crosses the
    /// dominant axis's voxel planes inside the centre box, computed here from the geometry), and
    /// MinIP at most; both within the volume's range. Tolerance: the caster's f32 lerps, 1e-5 of
    /// the values' scale (10).
    #[test]
    fn mip_bounds_every_sample(seed in 0u64..1000, a in angles(), nan in any::<bool>(),
                               dims in [2usize..12, 2usize..12, 1usize..10]) {
        mip_bounds(seed, a, nan, dims)?;
    }

    /// 360-degree turns and full slabs: a slab thicker than the volume's support is the whole ray,
    /// bit for bit for sum (the caster then uses the same uniform rule).
    #[test]
    fn full_slab_is_the_whole_ray(seed in 0u64..1000, a in angles()) {
        let vol = sparse_volume([9, 8, 7], [1.0, 0.8, 1.3], seed, false);
        let caster = RayCaster::new(&vol).unwrap();
        let r = rotation(a);
        let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
        for method in RayMethod::ALL {
            let whole = caster.render(&r, &lattice, &RayOptions::new(method)).unwrap();
            let slab = caster.render_slab(&r, &lattice,
                &SlabOptions { thickness_mm: 1000.0, depth_mm: 3.0, mode: method },
                &SamplingOptions::default()).unwrap();
            for (x, y) in whole.data.iter().zip(&slab.data) {
                prop_assert!(x.to_bits() == y.to_bits(), "{method}: {x} vs {y}");
            }
        }
        let turned = rotation([a[0] + 360.0, a[1] - 360.0, a[2] + 720.0]);
        let p = caster.render(&r, &lattice, &RayOptions::new(RayMethod::Sum)).unwrap();
        let q = caster.render(&turned, &lattice, &RayOptions::new(RayMethod::Sum)).unwrap();
        prop_assert_eq!(p.data, q.data);
    }
}

#[test]
fn cubic_never_skips_and_matches_trilinear_on_axis_views() {
    let vol = sparse_volume([10, 9, 8], [1.0; 3], 3, false);
    let caster = RayCaster::new(&vol).unwrap();
    let lattice = ImageLattice::new([10, 9], [1.0, 1.0]).unwrap();
    for method in RayMethod::ALL {
        let cubic = SamplingOptions {
            interpolation: Interpolation::Cubic,
            ..Default::default()
        };
        let a = caster
            .render(
                &rotation([0.0; 3]),
                &lattice,
                &RayOptions {
                    method,
                    sampling: cubic,
                },
            )
            .unwrap();
        let b = caster
            .render(&rotation([0.0; 3]), &lattice, &RayOptions::new(method))
            .unwrap();
        assert_eq!(a.stats.samples_skipped, 0);
        // Both interpolate: at voxel centres they read the voxels (f64 vs f32 arithmetic: 1e-6).
        for (x, y) in a.data.iter().zip(&b.data) {
            assert!(
                (x - y).abs() <= 1e-6 * x.abs().max(1.0),
                "{method}: {x} vs {y}"
            );
        }
    }
}

/// The brick tests back off after repeated failures and carry that wait to the next ray of a row;
/// a volume long enough for the wait to reach its cap (noise everywhere, zero slabs at both ends,
/// a few bright vessels) still gives the same bits with and without skipping.
#[test]
fn skipping_with_backoff_is_invisible_on_long_noisy_rays() {
    let dims = [70, 61, 180];
    let mut rng = StdRng::seed_from_u64(7);
    let data: Vec<f32> = (0..dims.iter().product::<usize>())
        .map(|i| {
            let z = i / (dims[0] * dims[1]);
            if !(24..156).contains(&z) {
                0.0
            } else if i % 997 < 3 {
                50.0
            } else {
                rng.random_range(0.0..1.0)
            }
        })
        .collect();
    let vol = Volume::from_vec(Dims::new(dims).unwrap(), Spacing::isotropic_mm(1.0), data).unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    for a in [[5.0, 7.0, 3.0], [30.0, 20.0, 10.0]] {
        let r = rotation(a);
        let lattice = ImageLattice::covering(&vol, &r, None).unwrap();
        for method in RayMethod::ALL {
            let render = |skipping| {
                let s = SamplingOptions {
                    skipping,
                    ..Default::default()
                };
                caster
                    .render(
                        &r,
                        &lattice,
                        &RayOptions {
                            method,
                            sampling: s,
                        },
                    )
                    .unwrap()
            };
            let (on, off) = (render(Skipping::Bricks), render(Skipping::Off));
            assert_eq!(on.stats.samples_due(), off.stats.samples);
            if method != RayMethod::Mean {
                assert!(on.stats.samples_skipped > 0, "{method}: nothing skipped");
            }
            assert!(
                on.data
                    .iter()
                    .zip(&off.data)
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
                "{method} at {a:?}"
            );
        }
    }
}
