//! The reference ray caster of ffp: `sum`, `mip`, `minip` and `mean` projections and thick-slab MPR,
//! on exactly the geometry and pixel lattice of `CONVENTIONS.md`, so that its images line up pixel
//! for pixel with Fourier projection and MPR.
//!
//! The ray of pixel `(u, v)` is `t -> s1 r1 + s2 r2 + t r3` (mm). The continuous volume is the
//! trilinear interpolant of the voxels (or, on request, Keys' cubic):
//!
//! - `sum` integrates it with voxels beyond the array taken as 0, so its support reaches one voxel
//!   beyond the box of voxel centres; NaN voxels count as 0. Value x mm.
//! - `mip`, `minip` and `mean` use only points inside the box of voxel centres; `mean` divides the
//!   integral over that chord by the chord's length. A sample whose nonzero-weight taps touch a NaN
//!   voxel is missing and is skipped (mean: dropped with its quadrature weight).
//! - A ray that misses (or whose every sample is missing) is 0 for `sum` and `mean`, the volume's
//!   minimum for `mip` and its maximum for `minip`.
//!
//! # Quadrature
//!
//! By default ([`Sampling::Slices`]) a ray is sampled where it crosses the voxel planes of its
//! dominant axis `a` (largest `|r3_a| / d_a`). On those planes the trilinear interpolant is the
//! bilinear interpolant of one slice, so a sample costs 4 taps: this is Joseph's projector. For the
//! whole-ray `sum` every crossing weighs `dt = d_a / |r3_a|`, which is the trapezoid rule on the
//! uniform partition of the line by those planes (the interpolant is 0 on the planes `-1` and `n_a`).
//! So Joseph's sum is the exact line integral of the trilinear interpolant up to the trapezoid error
//! `-(dt^2 / 12) int f''(t) dt` per ray (exact where `f` is linear between crossings, e.g. on
//! axis-aligned rays), and it conserves mass exactly in the continuous detector: integrated over
//! `(s1, s2)`, slice `k`'s term is `d_a` times the integral of its bilinear interpolant over the plane,
//! which is `d_a d_b d_c sum(slice k)`. On a pixel lattice the same holds up to the lattice's aliasing
//! of the projected voxel footprints, which vanishes for smooth (near band-limited) volumes.
//! [`Sampling::StepMm`] samples trilinearly at `t = j h` instead, and its `sum` weighs those nodes and
//! the chord's two ends by the trapezoid rule on the chord, so that it is the integral over the path
//! inside the volume whatever the step (a step longer than the chord gives the trapezoid of its ends
//! and the one node between them, not one sample times the step).
//!
//! `mip`, `minip`, `mean` and slabs that cut the support use the same nodes inside their interval
//! `[ta, tb]` plus the interval's two ends; `mean` and slab `sum` weigh them by the trapezoid rule on
//! that partition, so a chord shorter than a step still counts, and a ray grazing a corner samples
//! that corner.
//!
//! Sums accumulate in f64 (samples are f32), so rays of millions of samples do not drift.
//!
//! # Skipping
//!
//! With [`Skipping::Bricks`] (the default), 8^3-cell bricks with their value bounds let MIP skip
//! every brick whose maximum cannot raise the ray's current value, MinIP likewise, and `sum` skip
//! bricks of zeros. The image is bit-for-bit the image without skipping: bounds are padded beyond
//! the lookups' rounding, and sums skip only exact zeros. [`RayStats`] reports what was skipped.
//! Where tests keep failing (a noisy background, whose every brick holds a value above the ray's
//! running maximum) they back off: after two failures in a row the next 1, 2, 4 .. 32 groups of 8
//! slices are swept untested in one call, and the wait carries over to the next ray of the row.
//! Which groups are tested changes the work only, never the image.
//!
//! # Speed (measured, 2-core shared machine)
//!
//! The Joseph loop steps fixed-point in-plane coordinates (one integer add a node and axis, no
//! float-to-int casts) and keeps the NaN fallback outside the loop; bricks are tested once per
//! group of 8 slices. Instructions of one 30,20,10 view at 128^3 (`valgrind --tool=callgrind`,
//! `RAYON_NUM_THREADS=1`, `examples/raycast_timing.rs`, render minus setup), before -> after:
//! shepp-logan `sum` 128^2 no skipping 180M -> 153M, with skipping 202M -> 150M; vessels `mip` at
//! the default image with skipping 320M -> 247M (without: 223M -> 186M); shepp-logan `mip` with
//! skipping 185M -> 143M; the 20 mm slab MIP on a 512^2 image 1201M -> 1016M. Inside the array the
//! nodes then run without the clamps (about 12% more). Each ray's Joseph constants and interior
//! run are computed once per run and shared by its brick tests and sub-sweeps, and `snap` rounds
//! without a libm call; at 512^3 this took the 20 mm slab MIP from 674 to 559 M instructions per
//! render and shepp-logan MIP at 256^3 from 771 to about 620 M, images unchanged bit for bit.
//! A slab's chord ends are prefetched 8 rays ahead (a third of a slab render waited on them).
//! Criterion's means (`FFP_BENCH_512=1 cargo bench --bench raycast`, 2026-12-12 third session,
//! three runs within an hour; the machine's noise moves means by up to 1.5x while the best times
//! stay put): 256^3 shepp-logan `sum` on 256^2 39 and 52 ms with skipping; vessels `mip` at the
//! default image with skipping 53, 72 and 64 ms (without: 54, 56, 51; the timing example over 30
//! renders: best 48 ms both ways, means 58 to 71 ms); 512^3 `sum` on 512^2 286 to 330 ms; the
//! 20 mm slab MIP on 512^2 through 512^3 30 and 39 ms (shepp-logan) and 36 ms twice (vessels),
//! best of 15 in the timing example 27-29 and 32-34 ms. Its 262144 short rays still spend about
//! four fifths of their ~2200 instructions on set-up (ray position, clipping, chord ends). In
//! the peers run (medians of 24 turntable views), RTK's Joseph and MIP filters took 59 and 71 ms
//! at 256^3 (ours 45 and 31) and 568 and 565 ms at 512^3 (ours 419 and 228).
//!
//! ```
//! use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume};
//! use ffp_raycast::{RayCaster, RayMethod, RayOptions};
//!
//! let dims = Dims::new([24, 24, 24])?;
//! let volume = Volume::from_fn(dims, Spacing::isotropic_mm(1.0), |i| {
//!     let r2: f64 = i.iter().map(|&x| (x as f64 - 12.0).powi(2)).sum();
//!     (-r2 / 18.0).exp() as f32
//! })?;
//! let rotation = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0)?);
//! let lattice = ImageLattice::covering(&volume, &rotation, None)?;
//! let caster = RayCaster::new(&volume)?;
//! let sum = caster.render(&rotation, &lattice, &RayOptions::new(RayMethod::Sum))?;
//! let mass: f64 = sum.data.iter().map(|&p| f64::from(p)).sum();
//! assert!((mass - volume.mass()).abs() < 1e-4 * volume.mass());
//! let mip = caster.render(&rotation, &lattice, &RayOptions::new(RayMethod::Mip))?;
//! assert!(mip.data.iter().all(|&p| p <= 1.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod bricks;
mod caster;
mod clip;
pub mod control;
pub mod error;
mod march;
pub mod options;
mod sampler;
pub mod stats;
#[cfg(target_arch = "x86_64")]
mod tile;

pub use caster::{MAX_SAMPLES_PER_RAY, RayCaster};
pub use control::RenderControl;
pub use error::{RaycastError, Result};
pub use options::{
    Interpolation, RayMethod, RayOptions, Sampling, SamplingOptions, Skipping, SlabOptions,
    UnknownMethod,
};
pub use stats::{RayImage, RayStats};
