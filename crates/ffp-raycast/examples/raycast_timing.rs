//! One ray-cast view of a built-in phantom, timed: for comparing variants of the marching loops
//! (wall clock here, or instruction counts under `valgrind --tool=callgrind
//! --toggle-collect='*render_impl*'`).
//!
//! `cargo run --release -p ffp-raycast --example raycast_timing -- PHANTOM N METHOD SKIP IMAGE REPS
//! [ANGLES]` with METHOD `sum|mip|minip|mean|slab20|light` (`light`: the light term of a shaded
//! sum alone, `RayCaster::render_light_into` with the light 1,1,1 at 1 mm and no depth cue),
//! SKIP `skip|noskip`, IMAGE `default|NxN|512|half` (`half`: the default at half resolution, the window's
//! preview),
//! ANGLES `alpha,beta,gamma` in degrees (default `30,20,10`, whose rays run mostly along the third
//! array axis; `0,70,0` along the first, `70,0,0` along the second). REPS = 0 stops before
//! rendering, so that the instructions of one render are the difference of two runs.
#![allow(clippy::unwrap_used, clippy::expect_used)] // example code

use std::time::Instant;

use ffp_core::{Angles, Control, Dims, ImageLattice, Rotation, Spacing};
use ffp_phantom::Phantom;
use ffp_raycast::{
    RayCaster, RayMethod, RayOptions, SamplingOptions, Shading, Skipping, SlabOptions,
};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or_else(|| default.to_owned());
    let phantom = Phantom::from_name(&arg(0, "shepp-logan")).unwrap();
    let n: usize = arg(1, "128").parse().unwrap();
    let method = arg(2, "sum");
    let skipping = if arg(3, "skip") == "skip" {
        Skipping::Bricks
    } else {
        Skipping::Off
    };
    let image = arg(4, "NxN");
    let reps: usize = arg(5, "1").parse().unwrap();

    let vol = phantom
        .generate(Dims::new([n; 3]).unwrap(), Spacing::isotropic_mm(1.0))
        .unwrap();
    let caster = RayCaster::new(&vol).unwrap();
    let angles: Vec<f64> = arg(6, "30,20,10")
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    let rotation = Rotation::from_angles(Angles::new(angles[0], angles[1], angles[2]).unwrap());
    let lattice = match image.as_str() {
        "default" => ImageLattice::covering(&vol, &rotation, None).unwrap(),
        "512" => ImageLattice::new([512, 512], [n as f64 / 512.0; 2]).unwrap(),
        "half" => ImageLattice::covering(&vol, &rotation, None)
            .unwrap()
            .scaled(0.5)
            .unwrap(),
        _ => ImageLattice::new([n, n], [1.0, 1.0]).unwrap(),
    };
    let sampling = SamplingOptions {
        skipping,
        ..Default::default()
    };
    let mut out = vec![0.0f32; lattice.len()];
    if reps == 0 {
        // Setup only: the baseline that instruction counts of a render are taken against.
        return;
    }
    let mut best = f64::INFINITY;
    let mut total = 0.0;
    let mut stats = None;
    for _ in 0..reps {
        let start = Instant::now();
        let st = if method == "slab20" {
            let slab = SlabOptions {
                thickness_mm: 20.0,
                depth_mm: 0.0,
                mode: RayMethod::Mip,
            };
            caster.render_slab_into(
                &rotation,
                &lattice,
                &slab,
                &sampling,
                &mut out,
                &Control::none(),
            )
        } else if method == "light" {
            let light = Shading::new([1.0 / 3f64.sqrt(); 3]);
            caster.render_light_into(
                &rotation,
                &lattice,
                &sampling,
                &light,
                &mut out,
                &Control::none(),
            )
        } else {
            let options = RayOptions {
                method: method.parse().unwrap(),
                sampling,
            };
            caster.render_into(&rotation, &lattice, &options, &mut out, &Control::none())
        }
        .unwrap();
        let took = start.elapsed().as_secs_f64();
        best = best.min(took);
        total += took;
        stats = Some(st);
    }
    let st = stats.unwrap();
    let checksum: f64 = out.iter().map(|&x| f64::from(x)).sum();
    println!(
        "{} {n} {method} {skipping:?} {image} {}x{}: best {:.1} ms, mean {:.1} ms, {} samples, {:.1}% skipped, checksum {checksum:.9e}",
        phantom.name(),
        lattice.size()[0],
        lattice.size()[1],
        best * 1e3,
        total / reps as f64 * 1e3,
        st.samples,
        100.0 * st.skipped_fraction(),
    );
}
