//! Quick per-phase timing of one view, for profiling (the figures of record come from `cargo bench`).
#![allow(clippy::unwrap_used)] // a developer tool
use std::time::Instant;

use ffp_core::{Angles, ImageLattice, Rotation};
use ffp_fourier::reference::timing_ball;
use ffp_fourier::{Accuracy, KernelFamily, PrepareOptions, Projector, Spectrum};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(256);
    let v = timing_ball(n, false);
    // FFP_VIEW="a,b,c" (degrees) picks another view.
    let view: Vec<f64> = std::env::var("FFP_VIEW")
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
        .filter(|v: &Vec<f64>| v.len() == 3)
        .unwrap_or_else(|| vec![30.0, 20.0, 10.0]);
    let r = Rotation::from_angles(Angles::new(view[0], view[1], view[2]).unwrap());
    let lattice = match std::env::args()
        .nth(2)
        .and_then(|s| s.parse::<usize>().ok())
    {
        Some(m) => ImageLattice::new([m, m], [1.0, 1.0]).unwrap(),
        None => ImageLattice::covering(&v, &r, None).unwrap(),
    };
    // FFP_SIGMA: the oversampling of the manual settings (default 2).
    let sigma: f64 = std::env::var("FFP_SIGMA")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2.0);
    for (name, acc) in [
        ("paper", Accuracy::Paper),
        (
            "linear s2",
            Accuracy::Manual {
                family: KernelFamily::Linear,
                width: None,
                sigma,
                deapodize: true,
            },
        ),
        ("tol 1e-2", Accuracy::Tolerance(1e-2)),
        (
            "es3",
            Accuracy::Manual {
                family: KernelFamily::ExpSemicircle,
                width: Some(3),
                sigma,
                deapodize: true,
            },
        ),
        (
            "es4",
            Accuracy::Manual {
                family: KernelFamily::ExpSemicircle,
                width: Some(4),
                sigma,
                deapodize: true,
            },
        ),
        (
            "es5",
            Accuracy::Manual {
                family: KernelFamily::ExpSemicircle,
                width: Some(5),
                sigma,
                deapodize: true,
            },
        ),
        (
            "es6",
            Accuracy::Manual {
                family: KernelFamily::ExpSemicircle,
                width: Some(6),
                sigma,
                deapodize: true,
            },
        ),
        ("tol 1e-3", Accuracy::Tolerance(1e-3)),
        ("tol 1e-6", Accuracy::Tolerance(1e-6)),
    ] {
        // Optional third argument: only the settings whose name contains it; fourth: views timed.
        if let Some(only) = std::env::args().nth(3)
            && !name.contains(only.as_str())
        {
            continue;
        }
        let t = Instant::now();
        let s = Spectrum::prepare(
            &v,
            &PrepareOptions {
                accuracy: acc,
                ..Default::default()
            },
            &ffp_core::Control::none(),
        )
        .unwrap();
        let prep = t.elapsed().as_secs_f64() * 1e3;
        let mut p = Projector::new(&s);
        let _ = p.render_image(&r, &lattice).unwrap();
        let mut best = f64::INFINITY;
        let mut ex = 0.0;
        let mut computed = [0, 0];
        let reps: usize = std::env::args()
            .nth(4)
            .and_then(|s| s.parse().ok())
            .unwrap_or(5);
        // FFP_TURN set: a turntable instead (beta steps by 360/reps degrees, as `ffp cine`), whose
        // views each read a new plane of the spectrum; the median is printed as well.
        let turn = std::env::var_os("FFP_TURN").is_some();
        let mut each = Vec::with_capacity(reps);
        for k in 0..reps {
            let rk = if turn {
                let beta = view[1] + 360.0 * k as f64 / reps as f64;
                Rotation::from_angles(Angles::new(view[0], beta, view[2]).unwrap())
            } else {
                r
            };
            let (_, rep) = p.render_image(&rk, &lattice).unwrap();
            each.push(rep.view_ms);
            if rep.view_ms < best {
                best = rep.view_ms;
                ex = rep.extract_ms;
                computed = rep.computed_size;
            }
        }
        each.sort_by(f64::total_cmp);
        let median = each.get(each.len() / 2).copied().unwrap_or(f64::NAN);
        println!(
            "{name:10} {} prep {prep:7.1} ms  view {best:6.2} ms (extract {ex:6.2}, median \
             {median:6.2})  image {:?} computed {computed:?}",
            s.report().kernel,
            lattice.size()
        );
    }
}
