//! Generation speed of every built-in phantom, and of its analytic projection where it has one.
//!
//! `cargo bench -p ffp-phantom --bench generate`; sizes 128^3 and 256^3 (the vessels phantom also at
//! 512^3, the size the task asks to stay fast).

// A benchmark whose setup fails has nothing to measure; stopping loudly is the right response.
#![allow(clippy::unwrap_used)]

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing};
use ffp_phantom::Phantom;

fn generation(c: &mut Criterion) {
    let mut group = c.benchmark_group("generate");
    group.sample_size(10);
    for phantom in Phantom::ALL {
        let mut sizes = vec![128, 256];
        if phantom == Phantom::Vessels {
            sizes.push(512);
        }
        for n in sizes {
            let dims = Dims::new([n; 3]).unwrap();
            group.bench_with_input(BenchmarkId::new(phantom.name(), n), &dims, |b, &dims| {
                b.iter(|| phantom.generate(dims, Spacing::isotropic_mm(1.0)).unwrap());
            });
        }
    }
    group.finish();
}

fn analytic(c: &mut Criterion) {
    let mut group = c.benchmark_group("analytic_sum");
    group.sample_size(10);
    let rotation = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
    let lattice = ImageLattice::new([256, 256], [1.0, 1.0]).unwrap();
    for phantom in Phantom::ALL {
        let scene = phantom.scene(Dims::new([256; 3]).unwrap(), Spacing::isotropic_mm(1.0));
        if let Some(exact) = scene.analytic() {
            group.bench_function(phantom.name(), |b| {
                b.iter(|| exact.analytic_sum(&rotation, &lattice, None));
            });
        }
    }
    group.finish();
}

criterion_group!(benches, generation, analytic);
criterion_main!(benches);
