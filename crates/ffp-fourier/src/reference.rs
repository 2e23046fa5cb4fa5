//! The exact discrete answer of CONVENTIONS.md by direct summation in f64: the slow, obviously right
//! twin of the Fourier projector, for tests and reports on small volumes.
//!
//! Cost `O(N^3 M1 M2)` for the plane plus `O(M1 M2 (M1 + M2))` for the separable inverse DFT.

use num_complex::Complex;
use rayon::prelude::*;

use ffp_core::{Dims, ImageLattice, Rotation, Spacing, Volume};

use crate::cue::{Cue, half_diagonal_mm};

/// The plane frequencies of index `a` for an axis of `m` pixels of spacing `p`: `a / (m p)`, `a` in
/// `[-floor(m/2), m - floor(m/2))`.
fn freqs(m: usize, p: f64) -> Vec<(i64, f64)> {
    let f = (m / 2) as i64;
    (0..m as i64)
        .map(|i| (i - f, (i - f) as f64 / (m as f64 * p)))
        .collect()
}

/// The exact band-limited projection, row-major `M2 x M1`, value x mm. NaN voxels count as 0.
#[must_use]
pub fn exact_projection(
    volume: &Volume<f32>,
    rotation: &Rotation,
    lattice: &ImageLattice,
) -> Vec<f64> {
    exact_cued_projection(volume, rotation, lattice, &Cue::none())
}

/// The exact depth-cued and shaded projection of [`crate::cue`]: the plane of the voxels weighted
/// by `w(r3 . x_i)`, times the light's `1 + 2 pi i S (l1 q1 + l2 q2)`, plus `S l3 C / (2 R)` times
/// the plain plane, then the same inverse DFT. A plain `cue` is [`exact_projection`].
///
/// # Panics
/// If `cue` does not validate ([`Cue::validate`]).
#[must_use]
pub fn exact_cued_projection(
    volume: &Volume<f32>,
    rotation: &Rotation,
    lattice: &ImageLattice,
    cue: &Cue,
) -> Vec<f64> {
    let cue = cue
        .validate()
        .unwrap_or_else(|e| panic!("the reference's cue: {e}"));
    let r = half_diagonal_mm(volume.dims().get(), volume.spacing().mm());
    let r3 = rotation.view_dir();
    let (strength, l) = cue
        .light
        .map_or((0.0, [0.0; 3]), |l| (l.strength, l.direction));
    let plain_part = strength * l[2] * cue.depth_cue / (2.0 * r);
    let [m1, m2] = lattice.size();
    let [p1, p2] = lattice.pixel_mm();
    let d = volume.spacing().mm();
    let n = volume.dims().get();
    let (r1, r2) = (rotation.u_axis(), rotation.v_axis());
    let fa = freqs(m1, p1);
    let fb = freqs(m2, p2);
    let tau = -2.0 * std::f64::consts::PI;
    // Each voxel's position, its weighted value and its plain value.
    let voxels: Vec<([f64; 3], f64, f64)> = (0..volume.dims().len())
        .filter_map(|k| {
            let v = volume.data()[k];
            if v == 0.0 || v.is_nan() {
                return None;
            }
            let i = [k % n[0], (k / n[0]) % n[1], k / (n[0] * n[1])];
            let x = volume.position_mm(i);
            let t = r3[0] * x[0] + r3[1] * x[1] + r3[2] * x[2];
            Some((x, f64::from(v) * cue.weight(t, r), f64::from(v)))
        })
        .collect();
    let vol = volume.spacing().voxel_volume_mm3();
    // F on the plane, indexed [b][a].
    let plane: Vec<Complex<f64>> = fb
        .par_iter()
        .flat_map_iter(|&(_, qb)| {
            let voxels = &voxels;
            fa.iter().map(move |&(_, qa)| {
                let k = [0, 1, 2].map(|c| qa * r1[c] + qb * r2[c]);
                if (0..3).any(|c| k[c].abs() > 0.5 / d[c] * (1.0 + 1e-12)) {
                    return Complex::new(0.0, 0.0);
                }
                let (mut acc, mut plain) = (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0));
                for (x, v, p) in voxels {
                    let e =
                        Complex::from_polar(1.0, tau * (k[0] * x[0] + k[1] * x[1] + k[2] * x[2]));
                    acc += e * *v;
                    if plain_part != 0.0 {
                        plain += e * *p;
                    }
                }
                let light = 2.0 * std::f64::consts::PI * strength * (l[0] * qa + l[1] * qb);
                (acc * Complex::new(1.0, light) + plain * plain_part) * vol
            })
        })
        .collect();
    // Inverse 2D DFT, separable: first over a for each pixel column u, then over b.
    let su: Vec<f64> = (0..m1).map(|u| lattice.position_mm(u, 0)[0]).collect();
    let sv: Vec<f64> = (0..m2).map(|v| lattice.position_mm(0, v)[1]).collect();
    let norm = 1.0 / (m1 as f64 * p1 * m2 as f64 * p2);
    let partial: Vec<Complex<f64>> = (0..m2)
        .into_par_iter()
        .flat_map_iter(|bi| {
            let (plane, fa, su) = (&plane, &fa, &su);
            su.iter().map(move |&s1| {
                let mut acc = Complex::new(0.0, 0.0);
                for (ai, &(_, qa)) in fa.iter().enumerate() {
                    acc += plane[bi * m1 + ai] * Complex::from_polar(1.0, -tau * qa * s1);
                }
                acc
            })
        })
        .collect();
    (0..m2)
        .into_par_iter()
        .flat_map_iter(|v| {
            let (partial, fb) = (&partial, &fb);
            let s2 = sv[v];
            (0..m1).map(move |u| {
                let mut acc = Complex::new(0.0, 0.0);
                for (bi, &(_, qb)) in fb.iter().enumerate() {
                    acc += partial[bi * m1 + u] * Complex::from_polar(1.0, -tau * qb * s2);
                }
                acc.re * norm
            })
        })
        .collect()
}

/// A textured elliptic slab that fills its short third axis, 1 mm voxels: cropped to its support,
/// half its mass lies on the transformed box's faces, where deapodization is largest. The
/// calibration's and the tests' hardest object for a small oversampling.
///
/// # Panics
/// If a dimension is zero.
#[must_use]
pub fn axis_filling_slab(n: [usize; 3]) -> Volume<f32> {
    let dims = Dims::new(n).unwrap_or_else(|e| panic!("slab dimensions {n:?}: {e}"));
    let c = dims.centre();
    Volume::from_fn(dims, Spacing::isotropic_mm(1.0), |i| {
        let x = (i[0] as f64 - c[0] as f64) / (n[0] as f64 * 0.5);
        let y = (i[1] as f64 - c[1] as f64) / (n[1] as f64 * 0.5);
        let hash = ((i[0] * 73_856_093) ^ (i[1] * 19_349_663) ^ (i[2] * 83_492_791)) % 1000;
        if x * x / 0.7 + y * y / 0.5 < 1.0 {
            1.0 + 0.1 * hash as f32 / 1000.0
        } else {
            0.0
        }
    })
    .unwrap_or_else(|e| panic!("slab {n:?}: {e}"))
}

/// The ball of radius `sqrt(0.2) n` voxels centred in an `n^3` volume of 1 mm voxels, of value 1, or
/// with `textured` a hash texture of 1 to 3 (no frequency special): the timing examples' object.
///
/// # Panics
/// If `n` is zero.
#[must_use]
pub fn timing_ball(n: usize, textured: bool) -> Volume<f32> {
    let dims = Dims::new([n; 3]).unwrap_or_else(|e| panic!("ball of {n}^3: {e}"));
    Volume::from_fn(dims, Spacing::isotropic_mm(1.0), |i| {
        let r2: f64 = i.iter().map(|&x| (x as f64 / n as f64 - 0.5).powi(2)).sum();
        match (r2 < 0.2, textured) {
            (false, _) => 0.0,
            (true, false) => 1.0,
            (true, true) => 1.0 + 0.5 * ((i[0] * 7 + i[1] * 3 + i[2]) % 5) as f32,
        }
    })
    .unwrap_or_else(|e| panic!("ball of {n}^3: {e}"))
}
