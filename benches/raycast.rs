//! Ray casting: per-view time of `sum` (Joseph), `mip`, `minip` and `mean`, with and without brick
//! skipping, on a Shepp-Logan-like volume of ellipsoids and a sparse vessel-like volume, at the
//! oblique view 30,20,10; and the thick-slab MIP of 20 mm at a 512^2 (or N^2) image.
//!
//! `cargo bench --bench raycast` runs 128^3 and 256^3; `FFP_BENCH_512=1` adds 512^3 (0.5 GB a
//! volume). Throughput is in samples due per second (the samples a caster without skipping takes).
//! Images: `default` is the conventions' covering lattice; `NxN` is N^2 pixels of 1 mm, the image
//! PEERS.md's RTK figures use. The phantoms are built here (ffp-phantom was not committed when this
//! was written): ellipsoids of the 3D Shepp-Logan table, voxelized by centre test, and 40 random
//! tubes of radius 0.8 to 2.5 voxels on a zero background.
#![allow(
    clippy::cast_precision_loss,
    clippy::cast_possible_truncation,
    clippy::unwrap_used,
    missing_docs
)]

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume};
use ffp_raycast::{RayCaster, RayMethod, RayOptions, SamplingOptions, Skipping, SlabOptions};
use rand::{Rng, SeedableRng, rngs::StdRng};

/// 3D Shepp-Logan (Kak-Slaney densities, Yu-Ye-Wang geometry): centre, semi-axes (fractions of
/// the half-size), rotation about axis 3 (degrees), density.
const SHEPP_LOGAN: [([f64; 3], [f64; 3], f64, f64); 10] = [
    ([0.0, 0.0, 0.0], [0.69, 0.92, 0.81], 0.0, 1.0),
    ([0.0, -0.0184, 0.0], [0.6624, 0.874, 0.78], 0.0, -0.8),
    ([0.22, 0.0, 0.0], [0.11, 0.31, 0.22], -18.0, -0.2),
    ([-0.22, 0.0, 0.0], [0.16, 0.41, 0.28], 18.0, -0.2),
    ([0.0, 0.35, -0.15], [0.21, 0.25, 0.41], 0.0, 0.1),
    ([0.0, 0.1, 0.25], [0.046, 0.046, 0.05], 0.0, 0.1),
    ([0.0, -0.1, 0.25], [0.046, 0.046, 0.05], 0.0, 0.1),
    ([-0.08, -0.605, 0.0], [0.046, 0.023, 0.05], 0.0, 0.1),
    ([0.0, -0.605, 0.0], [0.023, 0.023, 0.02], 0.0, 0.1),
    ([0.06, -0.605, 0.0], [0.023, 0.046, 0.02], 0.0, 0.1),
];

fn shepp_logan(n: usize) -> Volume<f32> {
    let half = n as f64 / 2.0;
    Volume::from_fn(
        Dims::new([n; 3]).unwrap(),
        Spacing::isotropic_mm(1.0),
        |i| {
            let x = i.map(|k| (k as f64 - half) / half);
            let mut v = 0.0;
            for (c, a, phi, rho) in SHEPP_LOGAN {
                let (s, co) = phi.to_radians().sin_cos();
                let (dx, dy, dz) = (x[0] - c[0], x[1] - c[1], x[2] - c[2]);
                let (u, w) = (co * dx + s * dy, -s * dx + co * dy);
                if (u / a[0]).powi(2) + (w / a[1]).powi(2) + (dz / a[2]).powi(2) <= 1.0 {
                    v += rho;
                }
            }
            v as f32
        },
    )
    .unwrap()
}

/// Sparse tubes: random walks of 40 segments each, drawn as capsules into a zero volume.
fn vessels(n: usize) -> Volume<f32> {
    let mut rng = StdRng::seed_from_u64(7);
    let nf = n as f64;
    let mut data = vec![0.0f32; n * n * n];
    for _ in 0..40 {
        let mut p = [0; 3].map(|_| rng.random_range(0.2 * nf..0.8 * nf));
        let radius = rng.random_range(0.8..2.5) * nf / 256.0 + 0.5;
        let value = rng.random_range(0.5f32..1.0);
        let mut dir = [0; 3].map(|_| rng.random_range(-1.0..1.0f64));
        for _ in 0..40 {
            for d in &mut dir {
                *d += rng.random_range(-0.4..0.4);
            }
            let len = dir.iter().map(|d| d * d).sum::<f64>().sqrt().max(1e-9);
            let step = nf / 60.0;
            let q = [0, 1, 2].map(|a| (p[a] + dir[a] / len * step).clamp(2.0, nf - 3.0));
            // Capsule from p to q.
            let lo = [0, 1, 2].map(|a| (p[a].min(q[a]) - radius - 1.0).max(0.0) as usize);
            let hi = [0, 1, 2].map(|a| ((p[a].max(q[a]) + radius + 1.0) as usize).min(n - 1));
            let seg = [0, 1, 2].map(|a| q[a] - p[a]);
            let seg2 = seg.iter().map(|s| s * s).sum::<f64>().max(1e-12);
            for i2 in lo[2]..=hi[2] {
                for i1 in lo[1]..=hi[1] {
                    for i0 in lo[0]..=hi[0] {
                        let x = [i0 as f64, i1 as f64, i2 as f64];
                        let t = ((0..3).map(|a| (x[a] - p[a]) * seg[a]).sum::<f64>() / seg2)
                            .clamp(0.0, 1.0);
                        let d2: f64 = (0..3).map(|a| (x[a] - p[a] - t * seg[a]).powi(2)).sum();
                        if d2 <= radius * radius {
                            let k = i0 + n * (i1 + n * i2);
                            data[k] = data[k].max(value);
                        }
                    }
                }
            }
            p = q;
        }
    }
    Volume::from_vec(Dims::new([n; 3]).unwrap(), Spacing::isotropic_mm(1.0), data).unwrap()
}

fn sizes() -> Vec<usize> {
    if std::env::var_os("FFP_BENCH_512").is_some() {
        vec![128, 256, 512]
    } else {
        vec![128, 256]
    }
}

fn bench_views(c: &mut Criterion) {
    let rotation = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
    for n in sizes() {
        for (name, vol) in [("shepp-logan", shepp_logan(n)), ("vessels", vessels(n))] {
            let caster = RayCaster::new(&vol).unwrap();
            let default = ImageLattice::covering(&vol, &rotation, None).unwrap();
            let square = ImageLattice::new([n, n], [1.0, 1.0]).unwrap();
            let mut group = c.benchmark_group(format!("raycast/{name}/{n}"));
            group
                .sample_size(10)
                .warm_up_time(Duration::from_millis(500))
                .measurement_time(Duration::from_secs(2));
            let cases: [(RayMethod, Skipping, &str, ImageLattice); 9] = [
                (RayMethod::Sum, Skipping::Bricks, "NxN", square),
                (RayMethod::Sum, Skipping::Off, "NxN", square),
                (RayMethod::Sum, Skipping::Bricks, "default", default),
                (RayMethod::Mip, Skipping::Bricks, "default", default),
                (RayMethod::Mip, Skipping::Off, "default", default),
                (RayMethod::Mip, Skipping::Bricks, "NxN", square),
                (RayMethod::Minip, Skipping::Bricks, "default", default),
                (RayMethod::Minip, Skipping::Off, "default", default),
                (RayMethod::Mean, Skipping::Off, "default", default),
            ];
            for (method, skipping, image, lattice) in cases {
                let options = RayOptions {
                    method,
                    sampling: SamplingOptions {
                        skipping,
                        ..Default::default()
                    },
                };
                let mut out = vec![0.0f32; lattice.len()];
                let stats = caster
                    .render_into(&rotation, &lattice, &options, &mut out)
                    .unwrap();
                group.throughput(Throughput::Elements(stats.samples_due()));
                let id = format!(
                    "{method}/{}/{image}",
                    if skipping == Skipping::Bricks {
                        "skip"
                    } else {
                        "noskip"
                    }
                );
                eprintln!(
                    "{name}/{n} {id}: {}x{} image, {:.1}% samples skipped, {:.1}% rays missed",
                    lattice.size()[0],
                    lattice.size()[1],
                    100.0 * stats.skipped_fraction(),
                    100.0 * stats.missed_fraction()
                );
                group.bench_function(BenchmarkId::from_parameter(id), |b| {
                    b.iter(|| {
                        caster
                            .render_into(&rotation, &lattice, &options, &mut out)
                            .unwrap()
                    });
                });
            }
            // Thick-slab MIP of 20 mm through the centre, on a 512^2 image of the volume's spacing
            // (at 512^3 this is the target case; smaller volumes leave part of it empty).
            let slab_lattice = ImageLattice::new([512, 512], [n as f64 / 512.0; 2]).unwrap();
            for skipping in [Skipping::Bricks, Skipping::Off] {
                let slab = SlabOptions {
                    thickness_mm: 20.0,
                    depth_mm: 0.0,
                    mode: RayMethod::Mip,
                };
                let sampling = SamplingOptions {
                    skipping,
                    ..Default::default()
                };
                let mut out = vec![0.0f32; slab_lattice.len()];
                let stats = caster
                    .render_slab_into(&rotation, &slab_lattice, &slab, &sampling, &mut out)
                    .unwrap();
                group.throughput(Throughput::Elements(stats.samples_due()));
                let id = format!(
                    "slab20-mip/{}/512x512",
                    if skipping == Skipping::Bricks {
                        "skip"
                    } else {
                        "noskip"
                    }
                );
                eprintln!(
                    "{name}/{n} {id}: {:.1}% samples skipped",
                    100.0 * stats.skipped_fraction()
                );
                group.bench_function(BenchmarkId::from_parameter(id), |b| {
                    b.iter(|| {
                        caster
                            .render_slab_into(&rotation, &slab_lattice, &slab, &sampling, &mut out)
                            .unwrap()
                    });
                });
            }
            group.finish();
        }
    }
}

criterion_group!(benches, bench_views);
criterion_main!(benches);
