//! Axis-aligned views against plain reductions along an array axis.
//!
//! With the view along an array axis and pixels one voxel wide, every ray runs along a voxel column
//! and every node sits exactly on a voxel (its in-plane fractions are exactly 0), so each sample is
//! the voxel itself: `mip`/`minip` must equal the plain max/min bit for bit, and `sum` the f64 sum of
//! the column (in increasing index, the caster's order) times the slice spacing; the only difference
//! allowed is the last bit of `1 / (1 / d)` against `d`, so sums are compared to 1 ulp of the f32
//! result. `mean` is the trapezoid mean of the column (the exact mean of its linear interpolant),
//! to f32 rounding (4 ulps: the caster weighs the ends by rounded chord lengths).
#![allow(clippy::unwrap_used)]

mod common;

use common::rotation;
use ffp_core::{Dims, ImageLattice, Rotation, Spacing, Volume};
use ffp_raycast::{RayCaster, RayMethod, RayOptions, Sampling, SamplingOptions, Skipping};

fn ramp(dims: [usize; 3], d: [f64; 3], nan_every: usize) -> Volume<f32> {
    Volume::from_fn(Dims::new(dims).unwrap(), Spacing::new(d).unwrap(), |i| {
        let k = i[0] * 7 + i[1] * 131 + i[2] * 1009;
        if nan_every > 0 && k % nan_every == 3 {
            f32::NAN
        } else {
            (k % 97) as f32 * 0.37 - 9.0
        }
    })
    .unwrap()
}

/// The array axis (and sign) a unit axis vector points along.
fn axis_of(v: glam::DVec3) -> (usize, f64) {
    let a = v.abs().max_position();
    assert!((v[a].abs() - 1.0).abs() < 1e-15, "not axis-aligned: {v}");
    (a, v[a].signum())
}

struct Expect {
    sum: f64,
    max: f32,
    min: f32,
    mean: f64,
    hit: bool,
}

/// Plain reductions along the viewing axis for pixel `(u, v)` of a lattice whose pixels are voxels.
fn column(vol: &Volume<f32>, r: &Rotation, lattice: &ImageLattice, u: usize, v: usize) -> Expect {
    let n = vol.dims().get();
    let d = vol.spacing().mm();
    let c = vol.dims().centre();
    let (au, su) = axis_of(r.u_axis());
    let (av, sv) = axis_of(r.v_axis());
    let (aw, _) = axis_of(r.view_dir());
    let s = lattice.position_mm(u, v);
    let mut idx = [0i64; 3];
    idx[au] = c[au] as i64 + (su * s[0] / d[au]).round() as i64;
    idx[av] = c[av] as i64 + (sv * s[1] / d[av]).round() as i64;
    let inside = |a: usize| idx[a] >= 0 && idx[a] < n[a] as i64;
    if !(inside(au) && inside(av)) {
        return Expect {
            sum: 0.0,
            max: f32::NAN,
            min: f32::NAN,
            mean: 0.0,
            hit: false,
        };
    }
    let mut e = Expect {
        sum: 0.0,
        max: f32::NEG_INFINITY,
        min: f32::INFINITY,
        mean: 0.0,
        hit: true,
    };
    let vals: Vec<f32> = (0..n[aw])
        .map(|k| {
            idx[aw] = k as i64;
            vol.at(idx.map(|x| x as usize))
        })
        .collect();
    for &x in &vals {
        if !x.is_nan() {
            e.sum += f64::from(x);
            e.max = e.max.max(x);
            e.min = e.min.min(x);
        }
    }
    e.sum *= d[aw];
    // Trapezoid mean over the valid samples, each weighing half of each neighbouring gap.
    if vals.len() == 1 {
        e.mean = f64::from(vals[0]);
    } else {
        let (mut num, mut den) = (0.0, 0.0);
        for (k, &x) in vals.iter().enumerate() {
            let w = if k == 0 || k + 1 == vals.len() {
                0.5
            } else {
                1.0
            };
            if !x.is_nan() {
                num += w * f64::from(x);
                den += w;
            }
        }
        e.mean = if den > 0.0 { num / den } else { 0.0 };
    }
    e
}

fn ulps(a: f32, b: f64) -> f64 {
    (f64::from(a) - b).abs() / (f64::from(f32::EPSILON) * b.abs().max(f64::from(f32::MIN_POSITIVE)))
}

fn check_view(vol: &Volume<f32>, angles: [f64; 3], sampling: Sampling) {
    let r = rotation(angles);
    let n = vol.dims().get();
    let d = vol.spacing().mm();
    let (au, _) = axis_of(r.u_axis());
    let (av, _) = axis_of(r.v_axis());
    // Two pixels of margin on each side: rays there miss (mip/minip/mean) or, one voxel out, graze
    // the zero-padded support (sum 0).
    let lattice = ImageLattice::new([n[au] + 4, n[av] + 4], [d[au], d[av]]).unwrap();
    let caster = RayCaster::new(vol).unwrap();
    let stats = vol.stats();
    for skipping in [Skipping::Bricks, Skipping::Off] {
        let opts = |method| RayOptions {
            method,
            sampling: SamplingOptions {
                sampling,
                skipping,
                ..Default::default()
            },
        };
        let sum = caster
            .render(&r, &lattice, &opts(RayMethod::Sum))
            .unwrap()
            .data;
        let mip = caster
            .render(&r, &lattice, &opts(RayMethod::Mip))
            .unwrap()
            .data;
        let minip = caster
            .render(&r, &lattice, &opts(RayMethod::Minip))
            .unwrap()
            .data;
        let mean = caster
            .render(&r, &lattice, &opts(RayMethod::Mean))
            .unwrap()
            .data;
        let [m1, m2] = lattice.size();
        for v in 0..m2 {
            for u in 0..m1 {
                let e = column(vol, &r, &lattice, u, v);
                let i = u + m1 * v;
                let ctx = format!("{angles:?} {sampling:?} {skipping:?} pixel ({u},{v})");
                match sampling {
                    Sampling::Slices => {
                        assert!(
                            ulps(sum[i], e.sum) <= 1.0,
                            "{ctx}: sum {} vs {}",
                            sum[i],
                            e.sum
                        );
                    }
                    // Steps of d/4 along the column: the trapezoid rule of the piecewise linear
                    // column, exact for a linear interpolant but for the f32 lerps (4 ulps).
                    Sampling::StepMm(_) => {
                        let tol = 1e-5 * e.sum.abs().max(1.0);
                        assert!(
                            (f64::from(sum[i]) - e.sum).abs() <= tol || !e.hit,
                            "{ctx}: sum {} vs {}",
                            sum[i],
                            e.sum
                        );
                    }
                }
                if e.hit {
                    assert_eq!(mip[i], e.max, "{ctx}: mip");
                    assert_eq!(minip[i], e.min, "{ctx}: minip");
                    assert!(
                        ulps(mean[i], e.mean) <= 4.0 || (f64::from(mean[i]) - e.mean).abs() < 1e-6,
                        "{ctx}: mean {} vs {}",
                        mean[i],
                        e.mean
                    );
                } else {
                    assert_eq!(sum[i], 0.0, "{ctx}");
                    assert_eq!(mip[i], stats.min, "{ctx}");
                    assert_eq!(minip[i], stats.max, "{ctx}");
                    assert_eq!(mean[i], 0.0, "{ctx}");
                }
            }
        }
    }
}

const VIEWS: [[f64; 3]; 6] = [
    [0.0, 0.0, 0.0],
    [90.0, 0.0, 0.0],
    [0.0, 90.0, 0.0],
    [0.0, 0.0, 90.0],
    [90.0, 90.0, 0.0],
    [180.0, 0.0, 270.0],
];

#[test]
fn axis_views_equal_plain_reductions() {
    let vol = ramp([13, 10, 7], [1.0, 1.0, 1.0], 0);
    for angles in VIEWS {
        check_view(&vol, angles, Sampling::Slices);
    }
}

#[test]
fn anisotropic_axis_views() {
    let vol = ramp([9, 12, 5], [0.7, 0.45, 2.5], 0);
    for angles in VIEWS {
        check_view(&vol, angles, Sampling::Slices);
    }
}

#[test]
fn nan_voxels_are_zero_for_sum_and_skipped_otherwise() {
    let vol = ramp([11, 9, 8], [1.0, 0.8, 1.3], 5);
    assert!(vol.stats().nan_count > 0);
    for angles in VIEWS {
        check_view(&vol, angles, Sampling::Slices);
    }
}

#[test]
fn one_voxel_thick_volume() {
    // Seen along its thin axis (one slice), and from the side (the slice seen edge-on).
    let vol = ramp([9, 7, 1], [1.0, 1.0, 3.0], 0);
    for angles in VIEWS {
        check_view(&vol, angles, Sampling::Slices);
    }
}

#[test]
fn step_marcher_on_axis_views() {
    let vol = ramp([7, 6, 5], [1.0, 1.0, 2.0], 0);
    for angles in [[0.0, 0.0, 0.0], [90.0, 0.0, 0.0], [0.0, 90.0, 0.0]] {
        check_view(&vol, angles, Sampling::StepMm(0.25));
    }
}
