//! Measures the per-view cost of every width and oversampling `--tol` can choose, for
//! [`ffp_fourier::accuracy::VIEW_COST`]: `cargo run --release -p ffp-fourier --example view_cost`.
//!
//! A view reads a plane of the spectrum that the last view did not, so its cost is mostly the
//! memory traffic of that plane's stencils, which grows with the oversampling as much as with the
//! width. Each setting renders a turntable of `FRAMES` views (beta stepping by 360/FRAMES degrees,
//! as `ffp cine` does) of a 256^3 ball on a 256^2 image; the cost is the median view time, and the
//! printed table is the median over `ROUNDS` rounds that visit the settings in turn (so that a
//! slow spell of this shared machine spreads over all of them), relative to w=4, sigma=2.
#![allow(clippy::unwrap_used)] // a developer tool

use ffp_core::{Angles, ImageLattice, Rotation};
use ffp_fourier::accuracy::{MIN_WIDTH, SIGMAS};
use ffp_fourier::reference::timing_ball;
use ffp_fourier::{Accuracy, KernelFamily, PrepareOptions, Projector, Spectrum};

const FRAMES: usize = 25;
const ROUNDS: usize = 5;
const WIDTHS: usize = 9;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(256);
    let v = timing_ball(n, true);
    let lattice = ImageLattice::new([n, n], [1.0, 1.0]).unwrap();
    let mut times = vec![vec![Vec::new(); WIDTHS]; SIGMAS.len()];
    for round in 0..ROUNDS {
        for (si, &sigma) in SIGMAS.iter().enumerate() {
            for (wi, t) in times[si].iter_mut().enumerate() {
                let s = Spectrum::prepare(
                    &v,
                    &PrepareOptions {
                        accuracy: Accuracy::Manual {
                            family: KernelFamily::ExpSemicircle,
                            width: Some(wi + MIN_WIDTH),
                            sigma,
                            deapodize: true,
                        },
                        ..Default::default()
                    },
                    &ffp_core::Control::none(),
                )
                .unwrap();
                let mut p = Projector::new(&s);
                let mut each = Vec::with_capacity(FRAMES);
                for k in 0..=FRAMES {
                    let beta = 20.0 + 360.0 * k as f64 / FRAMES as f64;
                    let r = Rotation::from_angles(Angles::new(30.0, beta, 10.0).unwrap());
                    let (_, rep) = p.render_image(&r, &lattice).unwrap();
                    if k > 0 {
                        each.push(rep.view_ms);
                    }
                }
                t.push(median(each));
            }
            eprintln!("round {round} sigma {sigma} done");
        }
    }
    let ms: Vec<Vec<f64>> = times
        .into_iter()
        .map(|row| row.into_iter().map(median).collect())
        .collect();
    let reference = ms[SIGMAS.len() - 1][4 - MIN_WIDTH];
    println!("median view ms, {n}^3 ball, {n}^2 image, widths {MIN_WIDTH}..:");
    for (sigma, row) in SIGMAS.iter().zip(&ms) {
        let cells: Vec<String> = row.iter().map(|t| format!("{t:.2}")).collect();
        println!("  sigma {sigma}: {}", cells.join(" "));
    }
    println!("relative to w=4, sigma=2 (VIEW_COST):");
    for row in &ms {
        let cells: Vec<String> = row
            .iter()
            .map(|t| format!("{:.2}", t / reference))
            .collect();
        println!("    [{}],", cells.join(", "));
    }
}
