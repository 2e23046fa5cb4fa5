//! Renders a few views of one prepared spectrum, for instruction-count profiling of the per-view path:
//! `valgrind --tool=callgrind target/release/examples/one_view 128 1e-3 VIEWS`; the difference of two
//! view counts is the per-view cost.
#![allow(clippy::unwrap_used)] // a developer tool
use std::sync::atomic::AtomicBool;

use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume};
use ffp_fourier::{Accuracy, PrepareOptions, Projector, Spectrum};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(128);
    let tol: f64 = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1e-3);
    #[allow(clippy::cast_precision_loss)]
    let v = Volume::from_fn(
        Dims::new([n; 3]).unwrap(),
        Spacing::isotropic_mm(1.0),
        |i| {
            let r2: f64 = i.iter().map(|&x| (x as f64 / n as f64 - 0.5).powi(2)).sum();
            if r2 < 0.2 { 1.0 } else { 0.0 }
        },
    )
    .unwrap();
    let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
    let lattice = ImageLattice::covering(&v, &r, None).unwrap();
    let opts = PrepareOptions {
        accuracy: Accuracy::Tolerance(tol),
        ..Default::default()
    };
    let s = Spectrum::prepare(&v, &opts, &|_| {}, &AtomicBool::new(false)).unwrap();
    let mut p = Projector::new(&s);
    let mut out = vec![0.0; lattice.len()];
    let views: usize = std::env::args()
        .nth(3)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    for _ in 0..views {
        let rep = p.render(&r, &lattice, &mut out);
        println!("{:.2} ms (extract {:.2})", rep.view_ms, rep.extract_ms);
    }
}
