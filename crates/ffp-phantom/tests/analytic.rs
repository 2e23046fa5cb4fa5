//! The closed-form projections against brute-force integration of the phantom *function* along the
//! same rays, at an oblique view with all three angles nonzero, anisotropic pixels and an anisotropic
//! volume; and the mass of each projection against the analytic volume integral.

// Helpers outside #[test] functions unwrap too: a test whose setup fails should stop loudly.
#![allow(clippy::unwrap_used)]

use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume};
use ffp_phantom::{AnalyticProjection, DepthRange, Ellipsoid, EllipsoidSet, Phantom, Ray, Scene};

/// 64 x 64 x 48 voxels of 1 x 1 x 1.25 mm: the scale is min(64, 64, 60) / 2 = 30 mm.
fn scene(phantom: Phantom) -> (Scene, Volume<f32>) {
    let dims = Dims::new([64, 64, 48]).unwrap();
    let spacing = Spacing::new([1.0, 1.0, 1.25]).unwrap();
    (
        phantom.scene(dims, spacing),
        Volume::zeros(dims, spacing).unwrap(),
    )
}

fn oblique() -> Rotation {
    Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap())
}

/// The default-size lattice for the volume with anisotropic 0.7 x 1.3 mm pixels.
fn lattice(volume: &Volume<f32>) -> ImageLattice {
    ImageLattice::covering(volume, &oblique(), Some([0.7, 1.3])).unwrap()
}

/// A spread-out subset of the lattice's pixels.
fn some_pixels(lattice: &ImageLattice) -> Vec<(usize, usize)> {
    let [m1, m2] = lattice.size();
    (0..m2)
        .step_by(3)
        .flat_map(|v| (0..m1).step_by(5).map(move |u| (u, v)))
        .collect()
}

/// The phantoms lie in the normalized cube, so within `sqrt 3 * scale` of the origin, and every
/// pixel ray passes closest to the origin at t = 0.
fn reach_mm(scene: &Scene) -> f64 {
    3f64.sqrt() * scene.frame().scale_mm() * 1.01
}

/// The slow twin of the ellipsoid chord sums: integrates a piecewise-constant `f` over `[lo, hi]` by
/// sampling every `h` and bisecting every interval whose end values differ down to 1e-10 mm, where
/// the rest is taken by the trapezoid rule. Returns the integral and the sum of the jumps' sizes.
/// It misses only features shorter than `h` along the ray that start and end between two samples.
fn integrate_piecewise_constant(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, h: f64) -> (f64, f64) {
    fn piece(f: &dyn Fn(f64) -> f64, a: f64, fa: f64, b: f64, fb: f64) -> (f64, f64) {
        if fa == fb {
            (fa * (b - a), 0.0)
        } else if b - a < 1e-10 {
            (0.5 * (fa + fb) * (b - a), (fb - fa).abs())
        } else {
            let m = 0.5 * (a + b);
            let fm = f(m);
            let (i1, j1) = piece(f, a, fa, m, fm);
            let (i2, j2) = piece(f, m, fm, b, fb);
            (i1 + i2, j1 + j2)
        }
    }
    let n = ((hi - lo) / h).ceil() as u32;
    let at = |k: u32| lo + (hi - lo) * f64::from(k) / f64::from(n);
    let (mut total, mut jumps) = (0.0, 0.0);
    let mut fa = f(lo);
    for k in 1..=n {
        let fb = f(at(k));
        let (i, j) = piece(f, at(k - 1), fa, at(k), fb);
        total += i;
        jumps += j;
        fa = fb;
    }
    (total, jumps)
}

fn check_ellipsoid_sums(phantom: Phantom, depth: Option<DepthRange>) {
    let (scene, volume) = scene(phantom);
    let exact = scene.analytic().unwrap();
    let lattice = lattice(&volume);
    let rotation = oblique();
    let image = exact.analytic_sum(&rotation, &lattice, depth);
    let reach = reach_mm(&scene);
    let (lo, hi) = DepthRange::bounds(depth);
    let (lo, hi) = (lo.max(-reach), hi.min(reach));
    let bg = exact.background();
    let (mut worst, mut hits) = (0.0f64, 0);
    for (u, v) in some_pixels(&lattice) {
        let ray = Ray::through_pixel(&rotation, &lattice, u, v);
        let f = |t: f64| exact.value_mm(ray.at(t)) - bg;
        let (numeric, jumps) = integrate_piecewise_constant(&f, lo, hi, 0.02);
        let got = image[u + lattice.size()[0] * v];
        // Each jump is located to 1e-10 mm, so it contributes at most |jump| x 1e-10 of error; the
        // ~1e4 samples' summation adds ~1e4 x 1.1e-16 of the integral (bounded via the largest value
        // of |f - bg|, 4000 HU for the CT head, times the length).
        let tol = 1e-10 * jumps + 1e-11 * 4000.0 * (hi - lo);
        let err = (got - numeric).abs();
        assert!(
            err <= tol,
            "{phantom} pixel ({u},{v}): analytic {got}, numeric {numeric}, error {err:e} > {tol:e}"
        );
        worst = worst.max(err);
        hits += usize::from(numeric.abs() > 0.0);
    }
    assert!(hits > 50, "{phantom}: only {hits} rays cross the object");
    println!("{phantom} {depth:?}: worst |analytic - numeric| = {worst:e}");
}

#[test]
fn shepp_logan_sum_matches_brute_force() {
    check_ellipsoid_sums(Phantom::SheppLogan, None);
}

#[test]
fn shepp_logan_slab_sum_matches_brute_force() {
    check_ellipsoid_sums(Phantom::SheppLogan, DepthRange::new(-7.5, 11.0).ok());
}

#[test]
fn ct_head_sum_matches_brute_force() {
    check_ellipsoid_sums(Phantom::CtHead, None);
    check_ellipsoid_sums(Phantom::CtHead, DepthRange::new(-30.0, 4.0).ok());
}

fn check_ellipsoid_mips(phantom: Phantom, depth: Option<DepthRange>) {
    let (scene, volume) = scene(phantom);
    let exact = scene.analytic().unwrap();
    let lattice = lattice(&volume);
    let rotation = oblique();
    let image = exact.analytic_mip(&rotation, &lattice, depth);
    let reach = reach_mm(&scene);
    let (lo, hi) = DepthRange::bounds(depth);
    let (lo, hi) = (lo.max(-reach), hi.min(reach));
    let h = 0.02;
    let n = ((hi - lo) / h).ceil() as u32;
    let mut above_background = 0;
    for (u, v) in some_pixels(&lattice) {
        let ray = Ray::through_pixel(&rotation, &lattice, u, v);
        // Dense samples at the centres of n equal pieces of [lo, hi]; with no range given, the
        // samples beyond the object see the background, as the whole line does.
        let dense = (0..n)
            .map(|k| exact.value_mm(ray.at(lo + (hi - lo) * (f64::from(k) + 0.5) / f64::from(n))))
            .fold(f64::NEG_INFINITY, f64::max);
        let got = image[u + lattice.size()[0] * v];
        // The function takes finitely many values, each computed with the same sums in the same
        // order, so the two agree unless the maximum lives on a piece shorter than h (a grazing
        // chord), which these rays do not have; 1e-9 only absorbs rounding.
        assert!(
            (got - dense).abs() <= 1e-9 * got.abs().max(1.0),
            "{phantom} pixel ({u},{v}): analytic MIP {got}, dense {dense}"
        );
        above_background += usize::from(got > exact.background());
    }
    assert!(above_background > 50, "{phantom}: {above_background}");
}

#[test]
fn ellipsoid_mips_match_dense_sampling() {
    check_ellipsoid_mips(Phantom::SheppLogan, None);
    check_ellipsoid_mips(Phantom::CtHead, None);
    check_ellipsoid_mips(Phantom::CtHead, DepthRange::new(-12.0, 20.0).ok());
}

/// Trapezoid rule; for a Gaussian of width w on an interval reaching far into both tails its error is
/// ~2 exp(-2 pi^2 w^2 / h^2) (Poisson summation).
fn trapezoid(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, h: f64) -> f64 {
    let n = ((hi - lo) / h).ceil() as u32;
    let step = (hi - lo) / f64::from(n);
    let inner: f64 = (1..n).map(|k| f(lo + f64::from(k) * step)).sum();
    step * (inner + 0.5 * (f(lo) + f(hi)))
}

/// Composite Simpson rule, error <= (hi - lo) h^4 max|f''''| / 180.
fn simpson(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, h: f64) -> f64 {
    let n = 2 * ((hi - lo) / (2.0 * h)).ceil() as u32;
    let step = (hi - lo) / f64::from(n);
    let inner: f64 = (1..n)
        .map(|k| f(lo + f64::from(k) * step) * if k % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    step / 3.0 * (inner + f(lo) + f(hi))
}

/// Smallest blob standard deviation of the `blobs` table (normalized), times the scale.
fn sigma_min_mm(scene: &Scene) -> f64 {
    0.035 * scene.frame().scale_mm()
}

#[test]
fn blob_sums_match_quadrature() {
    let (scene, volume) = scene(Phantom::Blobs);
    let exact = scene.analytic().unwrap();
    let lattice = lattice(&volume);
    let rotation = oblique();
    let reach = reach_mm(&scene);
    let sigma = sigma_min_mm(&scene);
    let slab = DepthRange::new(-7.5, 11.0).unwrap();
    let full = exact.analytic_sum(&rotation, &lattice, None);
    let sliced = exact.analytic_sum(&rotation, &lattice, Some(slab));
    let peak = full.iter().copied().fold(0.0, f64::max);
    assert!(peak > 1.0, "{peak}");
    for (u, v) in some_pixels(&lattice) {
        let ray = Ray::through_pixel(&rotation, &lattice, u, v);
        let f = |t: f64| exact.value_mm(ray.at(t));
        let k = u + lattice.size()[0] * v;
        // Whole line: every blob's 1D width along any ray is >= sigma_min, so at h = sigma_min / 6
        // the trapezoid error is ~exp(-2 pi^2 36) = 0; beyond the reach every blob is below 1e-12 of
        // its peak (module docs of `blobs`) and falling, so the cut tails are < 1e-12 of the peak
        // projection. 1e-9 of the image maximum is the accuracy promised.
        let numeric = trapezoid(&f, -reach, reach, sigma / 6.0);
        assert!(
            (full[k] - numeric).abs() <= 1e-9 * peak,
            "pixel ({u},{v}): analytic {}, numeric {numeric}",
            full[k]
        );
        // Slab: Simpson at h = 2e-3 mm, error <= 18.5 mm h^4 max|f''''| / 180 with
        // |f''''| <= 3 a / sigma^4 <= 3 / 1.05^4 = 2.5 per mm^4: 4e-12, far below 1e-9 of the peak.
        let numeric = simpson(&f, slab.near_mm(), slab.far_mm(), 2e-3);
        assert!(
            (sliced[k] - numeric).abs() <= 1e-9 * peak,
            "slab pixel ({u},{v}): analytic {}, numeric {numeric}",
            sliced[k]
        );
    }
}

/// The maximum of `f` on `[lo, hi]` by dense sampling at step `h` and golden-section refinement
/// around the best sample. Exact to rounding when the best sample lies in the basin of the global
/// maximum, which holds when `h` is well below the width of every peak.
fn maximize(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, h: f64) -> f64 {
    let n = ((hi - lo) / h).ceil() as u32;
    let step = (hi - lo) / f64::from(n);
    let best = (0..=n)
        .map(|k| lo + f64::from(k) * step)
        .max_by(|&a, &b| f(a).total_cmp(&f(b)))
        .unwrap();
    let (mut a, mut b) = ((best - step).max(lo), (best + step).min(hi));
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..100 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if f(c) > f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    f(best).max(f(0.5 * (a + b)))
}

#[test]
fn blob_mip_matches_numerical_maximization() {
    let (scene, volume) = scene(Phantom::Blobs);
    let exact = scene.analytic().unwrap();
    let lattice = lattice(&volume);
    let rotation = oblique();
    let reach = reach_mm(&scene);
    let sigma = sigma_min_mm(&scene);
    for depth in [None, DepthRange::new(-7.5, 11.0).ok()] {
        let image = exact.analytic_mip(&rotation, &lattice, depth);
        let (lo, hi) = DepthRange::bounds(depth);
        let (lo, hi) = (lo.max(-reach), hi.min(reach));
        let mut bright = 0;
        for (u, v) in some_pixels(&lattice) {
            let ray = Ray::through_pixel(&rotation, &lattice, u, v);
            // Step sigma_min / 8: every peak along the ray is sampled within 1/16 of its width, in
            // its own basin.
            let numeric = maximize(&|t| exact.value_mm(ray.at(t)), lo, hi, sigma / 8.0);
            let got = image[u + lattice.size()[0] * v];
            // The closed form is the largest individual maximum: never above the maximum of the
            // sum, and below it by less than 7 x 1.1e-10 of the largest amplitude (1.0) by the
            // layout of `blobs`.
            assert!(
                got <= numeric * (1.0 + 1e-12) + 1e-300,
                "pixel ({u},{v}): {got} > {numeric}"
            );
            assert!(
                numeric - got <= 1e-9,
                "pixel ({u},{v}): analytic {got}, numeric {numeric}"
            );
            bright += usize::from(got > 0.1);
        }
        assert!(bright > 5, "{bright} rays near a blob");
    }
}

/// Rays aimed straight through pairs of blobs (the case where the closed-form MIP could be wrong),
/// from every direction between blob centres.
#[test]
fn blob_mip_holds_on_rays_through_two_blobs() {
    let (scene, _) = scene(Phantom::Blobs);
    let exact = scene.analytic().unwrap();
    let reach = reach_mm(&scene);
    let sigma = sigma_min_mm(&scene);
    let centres: Vec<_> = ffp_phantom::blobs::blobs(scene.frame())
        .blobs()
        .iter()
        .map(ffp_phantom::GaussianBlob::centre_mm)
        .collect();
    for (i, a) in centres.iter().enumerate() {
        for b in &centres[i + 1..] {
            // The line through both centres, offset a little to avoid any symmetry.
            let ray = Ray::new(*a + glam::DVec3::new(0.3, -0.2, 0.1), *b - *a).unwrap();
            let ray = Ray::new(ray.at(-ray.dir().dot(ray.origin_mm())), ray.dir()).unwrap();
            let numeric = maximize(&|t| exact.value_mm(ray.at(t)), -reach, reach, sigma / 8.0);
            let got = exact.ray_max(&ray, None);
            assert!(got <= numeric * (1.0 + 1e-12));
            assert!(numeric - got <= 1e-9, "{got} vs {numeric}");
        }
    }
}

/// `sum over pixels of P p1 p2` against the analytic volume integral.
fn projected_mass(exact: &dyn AnalyticProjection, lattice: &ImageLattice) -> f64 {
    let image = exact.analytic_sum(&oblique(), lattice, None);
    let [p1, p2] = lattice.pixel_mm();
    image.iter().sum::<f64>() * p1 * p2
}

#[test]
fn blob_projection_holds_the_mass() {
    let (scene, volume) = scene(Phantom::Blobs);
    let exact = scene.analytic().unwrap();
    // Pixels of 0.35 x 0.65 mm against in-plane widths >= sigma_min = 1.05 mm: the lattice sum of a
    // Gaussian errs by ~2 exp(-2 pi^2 (1.05 / 0.65)^2) = 8e-23 (Poisson summation), and the image
    // covers the whole projection, so only the rounding of ~1e5 terms remains.
    let lattice = ImageLattice::covering(&volume, &oblique(), Some([0.35, 0.65])).unwrap();
    let mass = projected_mass(exact, &lattice);
    let want = exact.mass();
    assert!((mass - want).abs() <= 1e-11 * want, "{mass} vs {want}");
    // And the sampled volume holds it too: point samples of these smooth blobs on the 1 x 1 x 1.25
    // mm grid sum to the integral to the same aliasing level (exp(-2 pi^2 (1.05/1.25)^2) ~ 1e-6 at
    // worst along the coarsest axis), plus float32 rounding (2^-24 relative per voxel).
    let generated = scene.generate().unwrap().mass();
    assert!(
        (generated - want).abs() <= 1e-5 * want,
        "{generated} vs {want}"
    );
}

/// The lattice sum of a projected ellipsoid of smallest semi-axis `b` misses its integral by
/// `O((p/b)^2 log(b/p))` relative: the profile has a square-root edge, the weighted lattice-point
/// problem's critical case (weight exponent (d-1)/2 in d = 2), whose error is O(log R) cells for a
/// shadow R = b/p cells across. The bound takes constant 1 (each ellipsoid of both tables stays
/// within a tenth of it at pixel sizes from 0.2 to 0.5 mm).
fn lattice_sum_bound(e: &Ellipsoid, p_mm: f64) -> f64 {
    let r = e.semi_axes_mm().min_element() / p_mm;
    (1.0 + r.ln().max(0.0)) / (r * r)
}

#[test]
fn ellipsoid_projections_hold_the_mass() {
    for phantom in [Phantom::SheppLogan, Phantom::CtHead] {
        let (scene, volume) = scene(phantom);
        let set = match phantom {
            Phantom::SheppLogan => ffp_phantom::shepp_logan::shepp_logan(scene.frame()),
            _ => ffp_phantom::ct_head::ct_head(scene.frame()),
        };
        let pixel = [0.175, 0.325];
        let p = pixel[1];
        let lattice = ImageLattice::covering(&volume, &oblique(), Some(pixel)).unwrap();
        // Each ellipsoid alone, against its own 4/3 pi a b c density ...
        let mut tolerance = 0.0;
        for (k, e) in set.ellipsoids().iter().enumerate() {
            let alone = EllipsoidSet::new(vec![*e], 0.0);
            let want = e.density() * e.volume_mm3();
            let got = projected_mass(&alone, &lattice);
            let tol = lattice_sum_bound(e, p) * want.abs();
            assert!(
                (got - want).abs() <= tol,
                "{phantom} ellipsoid {k}: {got} vs {want} (tolerance {tol})"
            );
            tolerance += tol;
        }
        // ... and the whole phantom, whose lattice sum is the sum of theirs.
        let exact = scene.analytic().unwrap();
        let mass = projected_mass(exact, &lattice);
        let want = exact.mass();
        assert!(
            (mass - want).abs() <= tolerance,
            "{phantom}: {mass} vs {want} (tolerance {tolerance})"
        );
        println!(
            "{phantom}: relative mass error {:e}, tolerance {:e}",
            (mass - want) / want,
            tolerance / want.abs()
        );
    }
}

#[test]
fn slabs_add_up_to_the_whole_line() {
    for phantom in [Phantom::SheppLogan, Phantom::CtHead, Phantom::Blobs] {
        let (scene, volume) = scene(phantom);
        let exact = scene.analytic().unwrap();
        let lattice = lattice(&volume);
        let rotation = oblique();
        let whole = exact.analytic_sum(&rotation, &lattice, None);
        let parts: Vec<Vec<f64>> = [(f64::NEG_INFINITY, -3.0), (-3.0, 8.5), (8.5, f64::INFINITY)]
            .into_iter()
            .map(|(a, b)| exact.analytic_sum(&rotation, &lattice, DepthRange::new(a, b).ok()))
            .collect();
        let peak = whole.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for k in 0..whole.len() {
            let sum = parts[0][k] + parts[1][k] + parts[2][k];
            // Interval lengths and erf differences add exactly up to rounding.
            assert!(
                (sum - whole[k]).abs() <= 1e-12 * peak,
                "{phantom} pixel {k}"
            );
        }
    }
}

#[test]
fn slices_are_the_function_on_the_plane() {
    let (scene, volume) = scene(Phantom::CtHead);
    let exact = scene.analytic().unwrap();
    let lattice = lattice(&volume);
    let rotation = oblique();
    let slice = exact.analytic_slice(&rotation, &lattice, 4.0);
    for (u, v) in some_pixels(&lattice) {
        let [s1, s2] = lattice.position_mm(u, v);
        let x = rotation.world_from_view(s1, s2, 4.0);
        assert_eq!(slice[u + lattice.size()[0] * v], exact.value_mm(x));
    }
    assert!(slice.iter().any(|&x| x > 1000.0) && slice.contains(&-1000.0));
}
