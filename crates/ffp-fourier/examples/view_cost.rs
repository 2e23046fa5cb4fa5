//! Measures the per-view cost of every width and oversampling `--tol` can choose, for
//! [`ffp_fourier::accuracy::VIEW_COST`]: `cargo run --release -p ffp-fourier --example view_cost`.
//!
//! A view reads a plane of the spectrum that the last view did not, so its cost is mostly the
//! memory traffic of that plane's stencils, which grows with the oversampling as much as with the
//! width. Each setting renders a turntable of `FRAMES` views (beta stepping by 360/FRAMES degrees,
//! as `ffp cine` does) of a 256^3 ball on a 256^2 image; the cost is the median view time, and the
//! printed table is the median over `ROUNDS` rounds that visit the settings in turn (so that a
//! slow spell of this shared machine spreads over all of them), relative to w=4, sigma=2.
//!
//! With `FFP_CUED=1` it measures depth-cued and shaded views as well (`--depth-cue 0.7 --light
//! 1,1,1`, the value and its derivative from the same taps), alternating with the plain ones, and
//! prints their table relative to the same plain reference, for
//! [`ffp_fourier::accuracy::VIEW_COST_CUED`] (the cost of spectra prepared for cued views).
#![allow(clippy::unwrap_used, clippy::needless_range_loop)] // a developer tool; tables indexed [cue][sigma][width]

use ffp_core::{Angles, ImageLattice, Rotation};
use ffp_fourier::accuracy::{MIN_WIDTH, SIGMAS};
use ffp_fourier::reference::timing_ball;
use ffp_fourier::{Accuracy, Cue, KernelFamily, Light, PrepareOptions, Projector, Spectrum};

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
    let cued = std::env::var_os("FFP_CUED").is_some();
    let mut cues = vec![Cue::none()];
    if cued {
        cues.push(Cue {
            depth_cue: 0.7,
            light: Some(Light {
                direction: Light::DEFAULT_DIRECTION,
                strength: 1.0,
            }),
        });
    }
    // times[cue][sigma][width]: one median per round.
    let mut times = vec![vec![vec![Vec::new(); WIDTHS]; SIGMAS.len()]; cues.len()];
    let mut out = vec![0.0f32; lattice.len()];
    for round in 0..ROUNDS {
        for (si, &sigma) in SIGMAS.iter().enumerate() {
            for wi in 0..WIDTHS {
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
                for (ci, cue) in cues.iter().enumerate() {
                    let mut each = Vec::with_capacity(FRAMES);
                    for k in 0..=FRAMES {
                        let beta = 20.0 + 360.0 * k as f64 / FRAMES as f64;
                        let r = Rotation::from_angles(Angles::new(30.0, beta, 10.0).unwrap());
                        let rep = p.render_cued(&r, &lattice, cue, &mut out).unwrap();
                        if k > 0 {
                            each.push(rep.view_ms);
                        }
                    }
                    times[ci][si][wi].push(median(each));
                }
            }
            eprintln!("round {round} sigma {sigma} done");
        }
    }
    let ms: Vec<Vec<Vec<f64>>> = times
        .into_iter()
        .map(|table| {
            table
                .into_iter()
                .map(|row| row.into_iter().map(median).collect())
                .collect()
        })
        .collect();
    let reference = ms[0][SIGMAS.len() - 1][4 - MIN_WIDTH];
    for (table, name) in ms.iter().zip(["VIEW_COST", "cued views"]) {
        println!("median view ms ({name}), {n}^3 ball, {n}^2 image, widths {MIN_WIDTH}..:");
        for (sigma, row) in SIGMAS.iter().zip(table) {
            let cells: Vec<String> = row.iter().map(|t| format!("{t:.2}")).collect();
            println!("  sigma {sigma}: {}", cells.join(" "));
        }
        println!("relative to plain w=4, sigma=2 ({name}):");
        for row in table {
            let cells: Vec<String> = row
                .iter()
                .map(|t| format!("{:.2}", t / reference))
                .collect();
            println!("    [{}],", cells.join(", "));
        }
    }
}
