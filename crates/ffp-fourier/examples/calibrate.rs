//! Measures the relative L2 error of every kernel width and oversampling against the direct DFT, the
//! data behind the tolerance rule of `accuracy.rs`. Run: `cargo run --release -p ffp-fourier --example calibrate`.
#![allow(clippy::unwrap_used)] // a calibration tool: a failure should stop it loudly

use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume};
use ffp_fourier::reference::{axis_filling_slab, exact_projection};
use ffp_fourier::{Accuracy, KernelFamily, PrepareOptions, Projector, Spectrum};

fn object(n: [usize; 3], d: [f64; 3]) -> Volume<f32> {
    let dims = Dims::new(n).unwrap();
    let c = dims.centre();
    Volume::from_fn(dims, Spacing::new(d).unwrap(), |i| {
        let x: Vec<f64> = (0..3)
            .map(|a| (i[a] as f64 - c[a] as f64) / (n[a] as f64 * 0.5))
            .collect();
        let ell = (x[0] - 0.1).powi(2) / 0.5 + (x[1] + 0.05).powi(2) / 0.3 + x[2].powi(2) / 0.6;
        let hash = ((i[0] * 73_856_093) ^ (i[1] * 19_349_663) ^ (i[2] * 83_492_791)) % 1000;
        (if ell < 1.0 {
            1.0 + 0.1 * hash as f64 / 1000.0
        } else {
            0.0
        }) as f32
    })
    .unwrap()
}

/// The exact answer of an axial view of 1 mm voxels on the voxel grid (pixel = voxel column), which
/// CONVENTIONS.md's exact discrete answer equals there: the plain f64 sum along axis 3. Large thin
/// volumes are calibrated this way, where the direct DFT would take hours.
fn axis_sum(v: &Volume<f32>, lattice: &ImageLattice) -> Vec<f64> {
    let n = v.dims().get();
    let c = v.dims().centre();
    let [m1, m2] = lattice.size();
    let f = lattice.centre();
    let mut out = vec![0.0f64; m1 * m2];
    for (k, o) in out.iter_mut().enumerate() {
        let i0 = (k % m1) as i64 - f[0] as i64 + c[0] as i64;
        let i1 = (k / m1) as i64 - f[1] as i64 + c[1] as i64;
        if (0..n[0] as i64).contains(&i0) && (0..n[1] as i64).contains(&i1) {
            let (i0, i1) = (i0 as usize, i1 as usize);
            *o = (0..n[2])
                .map(|i2| f64::from(v.data()[i0 + n[0] * (i1 + n[1] * i2)]))
                .sum();
        }
    }
    out
}

fn main() {
    let cases = [
        ([24, 24, 24], [1.0, 1.0, 1.0], [30.0, 20.0, 10.0], false),
        ([7, 11, 13], [1.0, 1.0, 1.0], [10.0, 50.0, 70.0], false),
        ([13, 11, 7], [0.9, 1.1, 1.6], [-47.0, 88.0, 133.0], false),
        ([48, 48, 4], [1.0, 1.0, 1.0], [30.0, 20.0, 10.0], true),
        ([48, 48, 4], [1.0, 1.0, 1.0], [0.0, 90.0, 0.0], true),
        ([48, 48, 4], [1.0, 1.0, 1.0], [-47.0, 88.0, 133.0], true),
        ([48, 48, 4], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0], true),
        ([64, 64, 4], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0], false),
        ([64, 64, 4], [1.0, 1.0, 1.0], [30.0, 20.0, 10.0], false),
        ([512, 512, 4], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0], true),
    ];
    for (n, d, a, is_slab) in cases {
        let v = if is_slab {
            axis_filling_slab(n)
        } else {
            object(n, d)
        };
        let r = Rotation::from_angles(Angles::new(a[0], a[1], a[2]).unwrap());
        let lattice = ImageLattice::covering(&v, &r, None).unwrap();
        let exact = if a == [0.0; 3] && d == [1.0; 3] {
            axis_sum(&v, &lattice)
        } else {
            exact_projection(&v, &r, &lattice)
        };
        let den: f64 = exact.iter().map(|x| x * x).sum::<f64>().sqrt();
        println!("case {n:?} {d:?} {a:?} image {:?}", lattice.size());
        for sigma in [1.25, 1.5, 2.0] {
            let mut line = format!("  sigma {sigma:4}:");
            for w in 2..=10 {
                let acc = Accuracy::Manual {
                    family: KernelFamily::ExpSemicircle,
                    width: Some(w),
                    sigma,
                    deapodize: true,
                };
                let s = Spectrum::prepare(
                    &v,
                    &PrepareOptions {
                        accuracy: acc,
                        crop_to_support: std::env::var("NOCROP").is_err(),
                        ..Default::default()
                    },
                    &ffp_core::Control::none(),
                )
                .unwrap();
                let (img, _) = Projector::new(&s).render_image(&r, &lattice).unwrap();
                let num: f64 = img
                    .iter()
                    .zip(&exact)
                    .map(|(g, w)| (f64::from(*g) - w).powi(2))
                    .sum::<f64>()
                    .sqrt();
                line += &format!(" w{w}={:.1e}", num / den);
            }
            println!("{line}");
        }
        for (name, acc) in [
            ("paper", Accuracy::Paper),
            (
                "linear s2 deapod",
                Accuracy::Manual {
                    family: KernelFamily::Linear,
                    width: None,
                    sigma: 2.0,
                    deapodize: true,
                },
            ),
        ] {
            let s = Spectrum::prepare(
                &v,
                &PrepareOptions {
                    accuracy: acc,
                    crop_to_support: std::env::var("NOCROP").is_err(),
                    ..Default::default()
                },
                &ffp_core::Control::none(),
            )
            .unwrap();
            let (img, _) = Projector::new(&s).render_image(&r, &lattice).unwrap();
            let num: f64 = img
                .iter()
                .zip(&exact)
                .map(|(g, w)| (f64::from(*g) - w).powi(2))
                .sum::<f64>()
                .sqrt();
            println!("  {name}: {:.2e}", num / den);
        }
    }
}
