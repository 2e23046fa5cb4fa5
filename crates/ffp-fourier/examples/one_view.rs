//! Renders a few views of one prepared spectrum, for instruction-count profiling of the per-view path:
//! `valgrind --tool=callgrind target/release/examples/one_view 128 1e-3 VIEWS`; the difference of two
//! view counts is the per-view cost. With `FFP_CUED=1` the spectrum is prepared for cued views and
//! the views are depth-cued and shaded (`--depth-cue 0.7 --light 1,1,1 --shade 1`).
#![allow(clippy::unwrap_used)] // a developer tool

use ffp_core::{Angles, ImageLattice, Rotation};
use ffp_fourier::reference::timing_ball;
use ffp_fourier::{Accuracy, Cue, Light, PrepareOptions, Projector, Spectrum};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(128);
    let tol: f64 = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1e-3);
    let v = timing_ball(n, false);
    let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
    let lattice = ImageLattice::covering(&v, &r, None).unwrap();
    let cued = std::env::var_os("FFP_CUED").is_some();
    let cue = if cued {
        Cue {
            depth_cue: 0.7,
            light: Some(Light {
                direction: Light::DEFAULT_DIRECTION,
                strength: 1.0,
            }),
        }
    } else {
        Cue::none()
    };
    let opts = PrepareOptions {
        accuracy: Accuracy::Tolerance(tol),
        depth_cue: cued,
        ..Default::default()
    };
    let s = Spectrum::prepare(&v, &opts, &ffp_core::Control::none()).unwrap();
    eprintln!("{}", s.report().kernel);
    let mut p = Projector::new(&s);
    let mut out = vec![0.0; lattice.len()];
    let views: usize = std::env::args()
        .nth(3)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    for _ in 0..views {
        let rep = p.render_cued(&r, &lattice, &cue, &mut out).unwrap();
        println!("{:.2} ms (extract {:.2})", rep.view_ms, rep.extract_ms);
    }
}
