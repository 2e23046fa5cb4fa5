//! The cost of depth-cued and shaded Fourier views against plain ones at the same tolerance, over
//! new angles (a 64-view turntable turning beta, as in `benches/fourier.rs`), on the Shepp-Logan
//! phantom at the default image.
//!
//! - `plain/N/tolE`: plain views of the plain spectrum (what `ffp render --tol E` does);
//! - `cued/N/tolE`: views with `--depth-cue 0.7 --light 1,1,1 --shade 1` of the spectrum prepared
//!   for depth-cued views (the setting whose depth-cued error meets `E`), what
//!   `ffp render --tol E --depth-cue 0.7 --light 1,1,1` does;
//! - `cued-plain-spectrum/N/tolE`: the same cued views of the plain spectrum, which splits the
//!   cost between reading the derivative with the value and the wider setting.
//!
//! Before criterion's runs it prints `cued/plain` as the ratio of medians of the two turntables
//! measured alternately in one run (the figure: at most 2). `cargo bench --bench cued`
//! runs 256^3; `FFP_BENCH_512=1` adds 512^3.

use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};

use ffp_core::{Angles, ImageLattice, Rotation, Volume};
use ffp_fourier::{Accuracy, Cue, Light, PrepareOptions, Projector, Spectrum};
use ffp_phantom::{Phantom, spec::parse_size};

fn volume(n: usize) -> Volume<f32> {
    let dims = parse_size(&n.to_string()).expect("size");
    Phantom::from_name("shepp-logan")
        .expect("phantom")
        .generate(dims, ffp_core::Spacing::isotropic_mm(1.0))
        .expect("volume")
}

fn turntable() -> Vec<Rotation> {
    (0..64)
        .map(|k| {
            Rotation::from_angles(Angles::new(0.0, 360.0 * k as f64 / 64.0, 0.0).expect("angles"))
        })
        .collect()
}

fn covering_all(v: &Volume<f32>, rotations: &[Rotation]) -> ImageLattice {
    let mut size = [1, 1];
    for r in rotations {
        let l = ImageLattice::covering(v, r, None).expect("lattice");
        size = [size[0].max(l.size()[0]), size[1].max(l.size()[1])];
    }
    ImageLattice::new(size, [v.spacing().min_mm(); 2]).expect("lattice")
}

fn prepare(v: &Volume<f32>, tol: f64, depth_cue: bool) -> Spectrum {
    let options = PrepareOptions {
        accuracy: Accuracy::Tolerance(tol),
        depth_cue,
        ..PrepareOptions::default()
    };
    Spectrum::prepare(v, &options, &ffp_core::Control::none()).expect("prepare")
}

fn cue() -> Cue {
    Cue {
        depth_cue: 0.7,
        light: Some(Light {
            direction: Light::DEFAULT_DIRECTION,
            strength: 1.0,
        }),
    }
}

/// Median ms per view of each projector over `rounds` alternating passes of the turntable.
fn medians(
    runs: &mut [(&mut Projector<'_>, Cue)],
    rotations: &[Rotation],
    lattice: &ImageLattice,
    rounds: usize,
) -> Vec<f64> {
    let mut out = vec![0.0f32; lattice.len()];
    let mut times = vec![Vec::new(); runs.len()];
    for _ in 0..rounds {
        for (k, (projector, cue)) in runs.iter_mut().enumerate() {
            for r in rotations {
                let t = Instant::now();
                projector
                    .render_cued(r, lattice, cue, &mut out)
                    .expect("view");
                times[k].push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
    }
    times
        .into_iter()
        .map(|mut t| {
            t.sort_by(f64::total_cmp);
            t[t.len() / 2]
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut sizes = vec![256];
    if std::env::var_os("FFP_BENCH_512").is_some() {
        sizes.push(512);
    }
    let rotations = turntable();
    for n in sizes {
        let v = volume(n);
        let lattice = covering_all(&v, &rotations);
        let mut group = c.benchmark_group("cued");
        group
            .sample_size(10)
            .warm_up_time(Duration::from_millis(300))
            .measurement_time(Duration::from_secs(2))
            .throughput(Throughput::Elements(lattice.len() as u64));
        for tol in [1e-2, 1e-3, 1e-4] {
            let plain = prepare(&v, tol, false);
            let cued = prepare(&v, tol, true);
            let mut p_plain = Projector::new(&plain);
            let mut p_cued = Projector::new(&cued);
            let mut p_mixed = Projector::new(&plain);
            let m = medians(
                &mut [(&mut p_plain, Cue::none()), (&mut p_cued, cue())],
                &rotations,
                &lattice,
                3,
            );
            eprintln!(
                "cued/{n}/tol{tol:e}: plain {} {:.2} ms, cued {} {:.2} ms per view: cued/plain {:.2}",
                plain.report().kernel,
                m[0],
                cued.report().kernel,
                m[1],
                m[1] / m[0]
            );
            let mut frame = vec![0.0f32; lattice.len()];
            for (label, projector, view_cue) in [
                ("plain", &mut p_plain, Cue::none()),
                ("cued", &mut p_cued, cue()),
                ("cued-plain-spectrum", &mut p_mixed, cue()),
            ] {
                let mut next = 0;
                group.bench_function(
                    BenchmarkId::new(format!("{label}/{n}"), format!("tol{tol:e}")),
                    |b| {
                        b.iter(|| {
                            next = (next + 1) % rotations.len();
                            projector
                                .render_cued(&rotations[next], &lattice, &view_cue, &mut frame)
                                .expect("view")
                        });
                    },
                );
            }
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
