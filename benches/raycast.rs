//! Ray casting: per-view time of `sum` (Joseph), `mip`, `minip` and `mean`, with and without brick
//! skipping, on the built-in `shepp-logan` and `vessels` phantoms (ffp-phantom) at the oblique view
//! 30,20,10; and the thick-slab MIP of 20 mm at a 512^2 image, at that view and at 0,70,0.
//!
//! `cargo bench --bench raycast` runs 128^3 and 256^3; `FFP_BENCH_512=1` adds 512^3 (0.5 GB a
//! volume), where the slab case is the target. Throughput is in samples due per second (the
//! samples a caster without skipping takes); each case also prints its skipped and missed fractions.
//! Images: `default` is the conventions' covering lattice; `NxN` is N^2 pixels of 1 mm, the image
//! PEERS.md's RTK figures use; `half` is the default at half resolution in each direction, the
//! window's preview of the refined pane during a drag. `ffp report`'s section 11 times the same
//! cases over the peers' turntable, on the AVX2 and the portable path.
//!
//! Each case also prints its best of five renders as samples per second and as a fraction of this
//! machine's memory bandwidth, measured first (all threads reading a 1 GiB buffer): the voxel
//! bytes a render streams are taken as 4 bytes a sample due, since with pixels and slices one
//! voxel apart each sample stands for one voxel of the volume (every case but the slab below
//! 512^3, whose 512^2 image samples the volume more finely, so that its figure overstates the
//! bytes). A fraction near 1 would mean the caster runs at memory speed; the taps themselves
//! (16 bytes a sample) come mostly from cache, as neighbouring rays share them.
#![allow(clippy::unwrap_used, missing_docs)]

use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume};
use ffp_phantom::Phantom;
use ffp_raycast::{RayCaster, RayMethod, RayOptions, SamplingOptions, Skipping, SlabOptions};

fn phantom(name: &str, n: usize) -> Volume<f32> {
    Phantom::from_name(name)
        .unwrap()
        .generate(Dims::new([n; 3]).unwrap(), Spacing::isotropic_mm(1.0))
        .unwrap()
}

/// The best of `reps` calls of `f`, in seconds.
fn best_of(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Prints a case's best of five as samples due per second and as a fraction of `bandwidth`.
fn report_rate(label: &str, samples_due: u64, bandwidth: f64, render: impl FnMut()) {
    let secs = best_of(5, render);
    let rate = samples_due as f64 / secs;
    eprintln!(
        "{label}: best of 5 {:.2} ms, {:.3} G samples/s, {:.2} GB/s of voxels = {:.1}% of the {:.1} GB/s read bandwidth",
        secs * 1e3,
        rate * 1e-9,
        4.0 * rate * 1e-9,
        100.0 * 4.0 * rate / bandwidth,
        bandwidth * 1e-9
    );
}

fn skip_name(skipping: Skipping) -> &'static str {
    if skipping == Skipping::Bricks {
        "skip"
    } else {
        "noskip"
    }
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
    let bandwidth = ffp_report::newangle::read_bandwidth(1 << 30);
    eprintln!("read bandwidth: {:.1} GB/s", bandwidth * 1e-9);
    for n in sizes() {
        for name in ["shepp-logan", "vessels"] {
            let vol = phantom(name, n);
            let caster = RayCaster::new(&vol).unwrap();
            let default = ImageLattice::covering(&vol, &rotation, None).unwrap();
            let square = ImageLattice::new([n, n], [1.0, 1.0]).unwrap();
            let mut group = c.benchmark_group(format!("raycast/{name}/{n}"));
            group
                .sample_size(10)
                .warm_up_time(Duration::from_millis(500))
                .measurement_time(Duration::from_secs(2));
            // Every method with and without skipping at the default image, and `sum` on the N^2
            // image of the RTK comparison.
            // The window's preview while a drag moves the refined pane: the default image at half
            // resolution in each direction.
            let half = default.scaled(0.5).unwrap();
            let mut cases = vec![
                (RayMethod::Sum, Skipping::Bricks, "NxN", square),
                (RayMethod::Sum, Skipping::Off, "NxN", square),
                (RayMethod::Mip, Skipping::Bricks, "NxN", square),
                (RayMethod::Mip, Skipping::Bricks, "half", half),
            ];
            for method in RayMethod::ALL {
                for skipping in [Skipping::Bricks, Skipping::Off] {
                    cases.push((method, skipping, "default", default));
                }
            }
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
                    .render_into(
                        &rotation,
                        &lattice,
                        &options,
                        &mut out,
                        &ffp_core::Control::none(),
                    )
                    .unwrap();
                group.throughput(Throughput::Elements(stats.samples_due()));
                let id = format!("{method}/{}/{image}", skip_name(skipping));
                eprintln!(
                    "{name}/{n} {id}: {}x{} image, {:.1}% samples skipped, {:.1}% rays missed",
                    lattice.size()[0],
                    lattice.size()[1],
                    100.0 * stats.skipped_fraction(),
                    100.0 * stats.missed_fraction()
                );
                report_rate(
                    &format!("{name}/{n} {id}"),
                    stats.samples_due(),
                    bandwidth,
                    || {
                        caster
                            .render_into(
                                &rotation,
                                &lattice,
                                &options,
                                &mut out,
                                &ffp_core::Control::none(),
                            )
                            .unwrap();
                    },
                );
                group.bench_function(BenchmarkId::from_parameter(id), |b| {
                    b.iter(|| {
                        caster
                            .render_into(
                                &rotation,
                                &lattice,
                                &options,
                                &mut out,
                                &ffp_core::Control::none(),
                            )
                            .unwrap()
                    });
                });
            }
            // Thick-slab MIP of 20 mm through the centre, on a 512^2 image of the volume's spacing
            // (at 512^3 this is the target case; smaller volumes leave part of it empty),
            // at the oblique view and at 0,70,0, whose rays run 20 degrees off the array's first
            // axis: there the slices' taps are not adjacent in memory, and each ray's nodes are
            // swept ray by ray instead of eight rays at a time.
            let slab_lattice = ImageLattice::new([512, 512], [n as f64 / 512.0; 2]).unwrap();
            let along_x = Rotation::from_angles(Angles::new(0.0, 70.0, 0.0).unwrap());
            for (view, slab_rotation) in [("", rotation), ("-0,70,0", along_x)] {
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
                    let render = |out: &mut [f32]| {
                        caster
                            .render_slab_into(
                                &slab_rotation,
                                &slab_lattice,
                                &slab,
                                &sampling,
                                out,
                                &ffp_core::Control::none(),
                            )
                            .unwrap()
                    };
                    let mut out = vec![0.0f32; slab_lattice.len()];
                    let stats = render(&mut out);
                    group.throughput(Throughput::Elements(stats.samples_due()));
                    let id = format!("slab20-mip{view}/{}/512x512", skip_name(skipping));
                    eprintln!(
                        "{name}/{n} {id}: {:.1}% samples skipped",
                        100.0 * stats.skipped_fraction()
                    );
                    report_rate(
                        &format!("{name}/{n} {id}"),
                        stats.samples_due(),
                        bandwidth,
                        || {
                            render(&mut out);
                        },
                    );
                    group.bench_function(BenchmarkId::from_parameter(id), |b| {
                        b.iter(|| render(&mut out));
                    });
                }
            }
            group.finish();
        }
    }
}

criterion_group!(benches, bench_views);
criterion_main!(benches);
