//! Fast Fourier Projection: preparation, per-view time and preview time against volume size and
//! accuracy, on the Shepp-Logan phantom and the default image size.
//!
//! A user's every frame is a new angle, so the per-view figures are timed over new angles:
//! `turntable/N/SETTING` renders the next of 64 views turning beta through a full circle, and
//! `random/N/SETTING` the next of 64 seeded random orientations, each iteration a new plane through
//! the spectrum (on one lattice covering all of them). `view-repeated/N/SETTING` renders the one
//! oblique view 30,20,10 again and again: its spectrum lines stay in cache, so it is the
//! warm-cache figure, not the cost of a view. `preview/N` is the half-size image of that view.
//!
//! `cargo bench --bench fourier` runs 64^3 to 256^3; `FFP_BENCH_512=1` adds 512^3 (about 2 GB).

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};

use ffp_core::{Angles, ImageLattice, Rotation, Volume};
use ffp_fourier::{Accuracy, PrepareOptions, Projector, Spectrum};
use ffp_phantom::{Phantom, spec::parse_size};

fn settings() -> Vec<(&'static str, Accuracy)> {
    vec![
        ("tol1e-2", Accuracy::Tolerance(1e-2)),
        ("tol1e-3", Accuracy::Tolerance(1e-3)),
        ("tol1e-4", Accuracy::Tolerance(1e-4)),
        ("tol1e-6", Accuracy::Tolerance(1e-6)),
        ("paper", Accuracy::Paper),
    ]
}

fn volume(n: usize) -> Volume<f32> {
    let dims = parse_size(&n.to_string()).expect("size");
    Phantom::from_name("shepp-logan")
        .expect("phantom")
        .generate(dims, ffp_core::Spacing::isotropic_mm(1.0))
        .expect("volume")
}

/// The lattice covering the volume at every rotation.
fn covering_all(v: &Volume<f32>, rotations: &[Rotation]) -> ImageLattice {
    let mut size = [1, 1];
    for r in rotations {
        let l = ImageLattice::covering(v, r, None).expect("lattice");
        size = [size[0].max(l.size()[0]), size[1].max(l.size()[1])];
    }
    ImageLattice::new(size, [v.spacing().min_mm(); 2]).expect("lattice")
}

fn bench(c: &mut Criterion) {
    let mut sizes = vec![64, 128, 256];
    if std::env::var_os("FFP_BENCH_512").is_some() {
        sizes.push(512);
    }
    let rotation = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).expect("angles"));
    let [(_, turn), (_, random)] = ffp_report::newangle::angle_sets(64).expect("angles");
    for n in sizes {
        let v = volume(n);
        let lattice = ImageLattice::covering(&v, &rotation, None).expect("lattice");
        let preview = lattice.scaled(0.5).expect("preview lattice");
        let mut group = c.benchmark_group("ffp");
        group
            .sample_size(10)
            .warm_up_time(Duration::from_millis(300))
            .measurement_time(Duration::from_secs(2));
        for (name, accuracy) in settings() {
            let options = PrepareOptions {
                accuracy,
                ..PrepareOptions::default()
            };
            group.throughput(Throughput::Elements(v.dims().len() as u64));
            group.bench_function(BenchmarkId::new(format!("prepare/{n}"), name), |b| {
                b.iter(|| {
                    Spectrum::prepare(&v, &options, &ffp_core::Control::none()).expect("prepare")
                });
            });
            let spectrum =
                Spectrum::prepare(&v, &options, &ffp_core::Control::none()).expect("prepare");
            let mut projector = Projector::new(&spectrum);
            let mut out = vec![0.0f32; lattice.len()];
            group.throughput(Throughput::Elements(lattice.len() as u64));
            for (label, rotations) in [("turntable", &turn), ("random", &random)] {
                let all = covering_all(&v, rotations);
                let mut frame = vec![0.0f32; all.len()];
                let mut next = 0;
                group.throughput(Throughput::Elements(all.len() as u64));
                group.bench_function(BenchmarkId::new(format!("{label}/{n}"), name), |b| {
                    b.iter(|| {
                        next = (next + 1) % rotations.len();
                        projector
                            .render(&rotations[next], &all, &mut frame)
                            .expect("view")
                    });
                });
            }
            group.throughput(Throughput::Elements(lattice.len() as u64));
            group.bench_function(BenchmarkId::new(format!("view-repeated/{n}"), name), |b| {
                b.iter(|| {
                    projector
                        .render(&rotation, &lattice, &mut out)
                        .expect("view")
                });
            });
            let mut small = vec![0.0f32; preview.len()];
            let mut preview_projector = Projector::new(&spectrum);
            group.throughput(Throughput::Elements(preview.len() as u64));
            group.bench_function(BenchmarkId::new(format!("preview/{n}"), name), |b| {
                b.iter(|| {
                    preview_projector
                        .render(&rotation, &preview, &mut small)
                        .expect("preview")
                });
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
