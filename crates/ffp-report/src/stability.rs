//! Section 3: stability on stiff and extreme cases, float32 against a float64 reference.

use ffp_core::{Angles, Dims, ImageLattice, Rotation, Spacing, Volume};
use ffp_fourier::Preprocess;
use ffp_fourier::reference::{exact_cued_projection, exact_projection};
use ffp_phantom::Phantom;
use ffp_raycast::{RayCaster, RayMethod, RayOptions};

use crate::measure::{Repeats, all_finite, image_mass, mass_error, rel_l2};
use crate::method::{Method, measure};
use crate::{Context, Result};

/// The tolerance asked of Fourier projection in every case, and so the error bound.
pub const CASE_TOL: f64 = 1e-3;

/// The bound on the relative mass error. The zero frequency is set to the exact voxel sum (in f64,
/// rounded to f32: 6e-8), and the 2D inverse FFT adds float32 rounding of about
/// `eps * log2(M1 M2)` (6e-8 x 20 = 1.2e-6) to the image's sum; 1e-5 leaves a factor of 8.
pub const MASS_BOUND: f64 = 1e-5;

/// The float64 reference of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reference {
    /// CONVENTIONS.md's exact discrete answer by direct summation in f64.
    Direct,
    /// An axis-aligned view with pixels on the voxel grid: the exact answer is `d3` times the plain
    /// f64 sum along the third axis, zero-padded (the DFT samples alias nothing).
    AxisSum,
}

struct Case {
    name: String,
    volume: Volume<f32>,
    angles: [f64; 3],
    preprocess: Preprocess,
    reference: Reference,
    /// An image size other than the default covering one, with pixels of the smallest spacing.
    image: Option<[usize; 2]>,
    /// Whether refusing the case with an error is the right answer (no float32 image can hold it:
    /// detected and reported counts as a pass, a silent inf/NaN image as a failure).
    refusal_ok: bool,
    /// What the case is for and what to expect.
    note: String,
}

/// One row of the stability table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StabilityRow {
    /// Case.
    pub case: String,
    /// Volume dims.
    pub dims: [usize; 3],
    /// Spacing, mm.
    pub spacing: [f64; 3],
    /// View, degrees.
    pub angles: [f64; 3],
    /// Image size.
    pub image: [usize; 2],
    /// The f64 reference used.
    pub reference: String,
    /// `ffp --tol 1e-3` relative L2 error against the f64 reference.
    pub ffp_error: f64,
    /// `ffp` relative mass error (the reference's mass: sum of voxels x voxel volume, f64).
    pub ffp_mass_error: f64,
    /// Whether every `ffp` pixel is finite.
    pub ffp_finite: bool,
    /// Whether `ffp` refused the case with an error (the error is in `note`).
    pub ffp_refused: bool,
    /// Joseph ray-cast sum: relative mass error.
    pub sum_mass_error: f64,
    /// Whether every ray-cast pixel is finite.
    pub sum_finite: bool,
    /// The f64 sum of the (preprocessed) voxels.
    pub voxel_sum: f64,
    /// Share of the error's energy at the unpaired Nyquist column `a = -M1/2` or row `b = -M2/2`
    /// of the image's 2D DFT (only computed for failing cases; 0 otherwise).
    pub nyquist_share: f64,
    /// The relative L2 error of the depth-cued and shaded view (`--depth-cue 0.7 --light 1,1,1`,
    /// section 9's cue) at `CASE_TOL` against the direct DFT of its definition: `None` where the
    /// reference is the axis sum (no cued counterpart) or the case is refused.
    pub cued_error: Option<f64>,
    /// Pass: finite, error <= `CASE_TOL`, mass error <= `MASS_BOUND`, and the cued error (where
    /// measured) finite and <= `CASE_TOL`.
    pub pass: bool,
    /// Explanation.
    pub note: String,
}

/// A hard-edged, textured ellipsoid (all frequencies present), the object of the calibration runs.
fn textured(n: [usize; 3], d: [f64; 3], scale: f32) -> Result<Volume<f32>> {
    let dims = Dims::new(n)?;
    let c = dims.centre();
    Ok(Volume::from_fn(dims, Spacing::new(d)?, |i| {
        let x: Vec<f64> = (0..3)
            .map(|a| (i[a] as f64 - c[a] as f64) / (n[a] as f64 * 0.5).max(0.5))
            .collect();
        let ell = (x[0] - 0.1).powi(2) / 0.5 + (x[1] + 0.05).powi(2) / 0.3 + x[2].powi(2) / 0.6;
        let hash = ((i[0] * 73_856_093) ^ (i[1] * 19_349_663) ^ (i[2] * 83_492_791)) % 1000;
        if ell < 1.0 {
            scale * (1.0 + 0.1 * hash as f32 / 1000.0)
        } else {
            0.0
        }
    })?)
}

/// A textured volume with a value profile that is nonzero over a whole thin axis: for 512x512x4 and
/// 1xNxN, where the ellipsoid's normalized coordinates would cut almost everything.
fn slab(n: [usize; 3]) -> Result<Volume<f32>> {
    let dims = Dims::new(n)?;
    let c = dims.centre();
    Ok(Volume::from_fn(dims, Spacing::isotropic_mm(1.0), |i| {
        let (a, b) = if n[0] == 1 { (1, 2) } else { (0, 1) };
        let x = (i[a] as f64 - c[a] as f64) / (n[a] as f64 * 0.5);
        let y = (i[b] as f64 - c[b] as f64) / (n[b] as f64 * 0.5);
        let hash = ((i[0] * 73_856_093) ^ (i[1] * 19_349_663) ^ (i[2] * 83_492_791)) % 1000;
        if x * x / 0.7 + y * y / 0.5 < 1.0 {
            1.0 + 0.1 * hash as f32 / 1000.0
        } else {
            0.0
        }
    })?)
}

fn with(volume: &Volume<f32>, f: impl Fn([usize; 3], f32) -> f32 + Sync) -> Result<Volume<f32>> {
    let n = volume.dims().get();
    Ok(Volume::from_fn(volume.dims(), volume.spacing(), |i| {
        f(i, volume.data()[i[0] + n[0] * (i[1] + n[1] * i[2])])
    })?)
}

fn cases(quick: bool) -> Result<Vec<Case>> {
    let oblique = [30.0, 20.0, 10.0];
    let n = if quick { 16 } else { 32 };
    let base = textured([n; 3], [1.0; 3], 1.0)?;
    let case = |name: &str, volume: Volume<f32>, angles: [f64; 3], note: &str| Case {
        name: name.to_owned(),
        volume,
        angles,
        preprocess: Preprocess::default(),
        reference: Reference::Direct,
        image: None,
        refusal_ok: false,
        note: note.to_owned(),
    };
    let mut v = Vec::new();
    let (i0, i1, i2) = (n * 5 / 8, n / 3, n / 2 + 1);
    v.push(case(
        "single bright voxel",
        with(&base, |i, _| if i == [i0, i1, i2] { 1000.0 } else { 0.0 })?,
        oblique,
        "a flat spectrum: every frequency at full weight, the kernel's worst case",
    ));
    v.push(case(
        "1e6:1 dynamic range",
        with(&base, |i, x| {
            if (0..3).all(|a| (n / 2..n / 2 + 2).contains(&i[a])) {
                1e6
            } else {
                x
            }
        })?,
        oblique,
        "a 2x2x2 block of 1e6 in a textured object of about 1; the error is relative to the whole image",
    ));
    let hn = if quick { 24 } else { 40 };
    let head =
        Phantom::from_name("ct-head")?.generate(Dims::new([hn; 3])?, Spacing::isotropic_mm(1.0))?;
    v.push(case(
        "ct-head with metal insert, raw HU",
        head.clone(),
        oblique,
        "HU as given: air is -1000, so the whole box is projected (a milky image) with a hard step at the volume's faces",
    ));
    v.push(Case {
        name: "ct-head with metal insert, --hu mapping".to_owned(),
        volume: head,
        angles: oblique,
        preprocess: Preprocess {
            hounsfield: true,
            ..Preprocess::default()
        },
        reference: Reference::Direct,
        image: None,
        refusal_ok: false,
        note: "max(HU + 1000, 0) / 1000 before the transform; the reference is the direct DFT of the mapped volume".to_owned(),
    });
    let (an, az) = if quick { (24, 4) } else { (48, 8) };
    v.push(case(
        "spacing 0.3 x 0.3 x 5 mm",
        textured([an, an, az], [0.3, 0.3, 5.0], 1.0)?,
        oblique,
        "oblique view of a strongly anisotropic volume: plane points beyond the Nyquist box of axis 3 must be zero",
    ));
    let big = if quick { 64 } else { 512 };
    v.push(Case {
        name: format!("{big}x{big}x4 volume, axial view"),
        volume: slab([big, big, 4])?,
        angles: [0.0, 0.0, 0.0],
        preprocess: Preprocess::default(),
        reference: Reference::AxisSum,
        image: None,
        refusal_ok: false,
        note: "a thin wide volume; the f64 reference is the plain sum along axis 3".to_owned(),
    });
    v.push(case(
        "64x64x4 volume, oblique",
        slab([64, 64, 4])?,
        oblique,
        "a thin volume seen obliquely: a short axis of 4 samples",
    ));
    let thin = if quick { 32 } else { 64 };
    v.push(case(
        &format!("1x{thin}x{thin} volume, oblique"),
        slab([1, thin, thin])?,
        oblique,
        "a single slice: one sample along axis 1",
    ));
    v.push(case(
        "prime sizes 31x37x41",
        textured(
            if quick { [7, 11, 13] } else { [31, 37, 41] },
            [1.0; 3],
            1.0,
        )?,
        [-47.0, 88.0, 133.0],
        "odd prime FFT lengths at a steep oblique view",
    ));
    for (label, angles, note) in [
        ("angle 0", [0.0, 0.0, 0.0], "axis-aligned"),
        (
            "angle 45",
            [45.0, 45.0, 0.0],
            "two 45-degree turns: plane along cube diagonals",
        ),
        (
            "angle 90",
            [90.0, 0.0, 0.0],
            "a quarter turn: axes permuted",
        ),
        (
            "beta = 90 (gimbal lock)",
            [30.0, 90.0, 10.0],
            "alpha and gamma act about the same axis",
        ),
        (
            "1e-7 degrees",
            [1e-7, 1e-7, 1e-7],
            "sines of 1.7e-9 rad: no catastrophic rounding",
        ),
    ] {
        v.push(case(label, base.clone(), angles, note));
    }
    // The reproducer of a defect found by this report: a 16^3 object seen axially on a 20 x 20 image
    // of 1 mm pixels puts the plane column a = -10 exactly on the Nyquist box boundary k1 = -1/(2 d1).
    let mut nyq = case(
        "plane on the Nyquist boundary (16^3, 20x20 image, angle 0)",
        textured([16; 3], [1.0; 3], 1.0)?,
        [0.0, 0.0, 0.0],
        "an even image whose unpaired column a = -M1/2 has k1 = -1/(2 d1) exactly, the box's edge",
    );
    nyq.image = Some([20, 20]);
    v.push(nyq);
    v.push(case(
        "large values 1e30",
        textured([n; 3], [1.0; 3], 1e30)?,
        oblique,
        "the textured object scaled by 1e30: voxel sums stay below float32's 3.4e38",
    ));
    let mut limit = case(
        "near the float32 limit 1e37",
        textured([n; 3], [1.0; 3], 1e37)?,
        oblique,
        "the voxel sum exceeds f32::MAX: the projector must refuse with an error or scale, never return inf/NaN silently",
    );
    limit.refusal_ok = true;
    v.push(limit);
    v.push(case(
        "tiny values 1e-35",
        textured([n; 3], [1.0; 3], 1e-35)?,
        oblique,
        "projections of about 4e-34, a hundred times float32's bound for them (2^8 x 1.2e-38): \
         rendered like values of 1, scaled",
    ));
    // Refused since d3ffe26 (CONVENTIONS.md: projections within 2^8 of float32's smallest
    // normal); before, it rendered at 3e-4 and passed.
    let mut tiny = case(
        "tiny values 1e-38",
        textured([n; 3], [1.0; 3], 1e-38)?,
        oblique,
        "near the smallest normal float32 (1.2e-38): projections would be subnormal, so the \
         projector must refuse with the reason, never return a silently inaccurate image",
    );
    tiny.refusal_ok = true;
    v.push(tiny);
    v.push(case(
        "all-zero volume",
        with(&base, |_, _| 0.0)?,
        oblique,
        "the image must be exactly 0 (errors are absolute here)",
    ));
    v.push(case(
        "constant volume",
        with(&base, |_, _| 1.0)?,
        oblique,
        "a hard step at every face of the box",
    ));
    v.push(case(
        "NaN mask",
        with(&base, |i, x| if i[0] > n * 5 / 8 { f32::NAN } else { x })?,
        oblique,
        "NaN voxels (a processed map's mask) count as 0",
    ));
    Ok(v)
}

/// The volume the f64 reference is computed from: the projector's own preprocessing applied.
fn reference_volume(case: &Case) -> Result<Volume<f32>> {
    if case.preprocess.is_identity() {
        Ok(case.volume.clone())
    } else {
        let p = case.preprocess;
        with(&case.volume, |_, x| p.apply(x))
    }
}

/// `d3` times the f64 sum along axis 3, placed on the lattice (pixel `u` at voxel
/// `u - floor(M1/2) + floor(n1/2)`), for an axis-aligned view with `p = (d1, d2)`.
fn axis_sum(volume: &Volume<f32>, lattice: &ImageLattice) -> Vec<f64> {
    let n = volume.dims().get();
    let d = volume.spacing().mm();
    let [m1, m2] = lattice.size();
    let [f1, f2] = lattice.centre();
    let mut out = vec![0.0; m1 * m2];
    for v in 0..m2 {
        for u in 0..m1 {
            let (Some(i1), Some(i2)) = (
                (u + n[0] / 2).checked_sub(f1),
                (v + n[1] / 2).checked_sub(f2),
            ) else {
                continue;
            };
            if i1 >= n[0] || i2 >= n[1] {
                continue;
            }
            let s: f64 = (0..n[2])
                .map(|i3| volume.at([i1, i2, i3]))
                .filter(|x| !x.is_nan())
                .map(f64::from)
                .sum();
            out[v * m1 + u] = s * d[2];
        }
    }
    out
}

/// The share of `||P - P_ref||^2` that sits at the unpaired Nyquist frequencies of the image's 2D
/// DFT (column `a = -M1/2` for even `M1`, row `b = -M2/2` for even `M2`): where plane points lie on
/// the volume's Nyquist box boundary. A direct separable DFT, `O(M1 M2 (M1 + M2))`.
#[must_use]
pub fn nyquist_share(p: &[f32], r: &[f64], size: [usize; 2]) -> f64 {
    let [m1, m2] = size;
    let diff: Vec<f64> = p.iter().zip(r).map(|(&a, &b)| f64::from(a) - b).collect();
    let total: f64 = diff.iter().map(|x| x * x).sum::<f64>() * (m1 * m2) as f64;
    if total == 0.0 {
        return 0.0;
    }
    let tau = -2.0 * std::f64::consts::PI;
    // DFT along u for every row, then along v: energies |D(a, b)|^2 (Parseval: sum = M1 M2 ||d||^2).
    let mut rows = vec![(0.0f64, 0.0f64); m1 * m2];
    for v in 0..m2 {
        for a in 0..m1 {
            let (mut re, mut im) = (0.0, 0.0);
            for u in 0..m1 {
                let ph = tau * (a * u) as f64 / m1 as f64;
                re += diff[v * m1 + u] * ph.cos();
                im += diff[v * m1 + u] * ph.sin();
            }
            rows[v * m1 + a] = (re, im);
        }
    }
    let mut nyq = 0.0;
    for b in 0..m2 {
        for a in 0..m1 {
            let on = (m1 % 2 == 0 && a == m1 / 2) || (m2 % 2 == 0 && b == m2 / 2);
            if !on {
                continue;
            }
            let (mut re, mut im) = (0.0, 0.0);
            for v in 0..m2 {
                let ph = tau * (b * v) as f64 / m2 as f64;
                let (x, y) = rows[v * m1 + a];
                re += x * ph.cos() - y * ph.sin();
                im += x * ph.sin() + y * ph.cos();
            }
            nyq += re * re + im * im;
        }
    }
    nyq / total
}

/// Runs section 3.
///
/// # Errors
/// A renderer error other than a case's own failure (those become FAIL rows).
pub fn run(ctx: &Context) -> Result<Vec<StabilityRow>> {
    let mut rows = Vec::new();
    for case in cases(ctx.quick)? {
        ctx.say(&format!("stability: {}", case.name));
        let rotation =
            Rotation::from_angles(Angles::new(case.angles[0], case.angles[1], case.angles[2])?);
        let lattice = match case.image {
            Some(size) => ImageLattice::new(size, [case.volume.spacing().min_mm(); 2])?,
            None => ImageLattice::covering(&case.volume, &rotation, None)?,
        };
        let refvol = reference_volume(&case)?;
        let reference = match case.reference {
            Reference::Direct => exact_projection(&refvol, &rotation, &lattice),
            Reference::AxisSum => axis_sum(&refvol, &lattice),
        };
        let mass_ref = refvol.mass();
        let pixel = lattice.pixel_mm();
        let ffp = measure(
            &case.volume,
            &rotation,
            &lattice,
            &Method::tol(CASE_TOL),
            case.preprocess,
            Repeats { fast: 0, slow: 0 },
        );
        let (ffp_error, ffp_mass_error, ffp_finite, ffp_note, ffp_image) = match ffp {
            Ok(m) => (
                rel_l2(&m.image, &reference),
                mass_error(image_mass(&m.image, pixel), mass_ref),
                all_finite(&m.image),
                String::new(),
                Some(m.image),
            ),
            Err(e) => (f64::NAN, f64::NAN, false, format!("refused: {e}"), None),
        };
        let ray = RayCaster::new(&refvol)
            .and_then(|c| c.render(&rotation, &lattice, &RayOptions::new(RayMethod::Sum)));
        let (sum_mass_error, sum_finite) = match ray {
            Ok(img) => (
                mass_error(image_mass(&img.data, pixel), mass_ref),
                all_finite(&img.data),
            ),
            Err(_) => (f64::NAN, false),
        };
        let refused = ffp_image.is_none();
        let mut cued_note = String::new();
        let cued_error = match (case.reference, refused) {
            (Reference::Direct, false) => Some(
                cued_error(&refvol, &rotation, &lattice).unwrap_or_else(|e| {
                    cued_note = format!("the cued view was refused: {e}");
                    f64::NAN
                }),
            ),
            _ => None,
        };
        let cued_ok = cued_error.is_none_or(|e| e <= CASE_TOL);
        let pass = (ffp_finite && ffp_error <= CASE_TOL && ffp_mass_error <= MASS_BOUND && cued_ok)
            || (refused && case.refusal_ok);
        let nyquist_share = match (&ffp_image, pass) {
            (Some(img), false) if ffp_finite => nyquist_share(img, &reference, lattice.size()),
            _ => 0.0,
        };
        let mut note = case.note.clone();
        for extra in [&ffp_note, &cued_note] {
            if !extra.is_empty() {
                note = format!("{note}; {extra}");
            }
        }
        rows.push(StabilityRow {
            case: case.name.clone(),
            dims: case.volume.dims().get(),
            spacing: case.volume.spacing().mm(),
            angles: case.angles,
            image: lattice.size(),
            reference: match case.reference {
                Reference::Direct => "direct DFT (f64)".to_owned(),
                Reference::AxisSum => "axis sum (f64)".to_owned(),
            },
            ffp_error,
            ffp_mass_error,
            ffp_finite,
            ffp_refused: refused,
            sum_mass_error,
            sum_finite,
            voxel_sum: refvol.stats().sum,
            nyquist_share,
            cued_error,
            pass,
            note,
        });
    }
    Ok(rows)
}

/// The error of the case's depth-cued and shaded view against the direct DFT of its definition
/// (NaN for an image that is not finite).
fn cued_error(volume: &Volume<f32>, rotation: &Rotation, lattice: &ImageLattice) -> Result<f64> {
    let cue = crate::cued::cue(Some(volume.spacing().min_mm()));
    let reference = exact_cued_projection(volume, rotation, lattice, &cue);
    let spectrum = crate::cued::prepare(volume, CASE_TOL, true)?;
    let mut out = vec![0.0f32; lattice.len()];
    ffp_fourier::Projector::new(&spectrum).render_cued(rotation, lattice, &cue, &mut out)?;
    Ok(if all_finite(&out) {
        rel_l2(&out, &reference)
    } else {
        f64::NAN
    })
}

/// Why a failing row fails, for the report.
#[must_use]
pub fn explain(row: &StabilityRow) -> String {
    let mut why = Vec::new();
    if !row.ffp_finite {
        why.push(format!(
            "the float32 image holds inf or NaN: the voxel sum (the zero frequency, here {:.1e}) and the low \
             frequencies of the padded volume exceed f32::MAX = 3.4e38 inside the 3D FFT, which \
             overflows to inf, and the 2D inverse FFT then spreads inf - inf = NaN over the image. \
             Spectrum::prepare neither detects nor prevents it (it returns Ok), so the projector \
             yields a non-finite image without an error; the fix belongs in ffp-fourier (scale the \
             volume by a power of two before the FFT and back after the view, or refuse with an \
             error when the f64 voxel sum times the deapodization gain exceeds f32::MAX)",
            row.voxel_sum
        ));
    }
    if row.ffp_error.is_finite() && row.ffp_error > CASE_TOL {
        why.push(format!(
            "error {:.1e} exceeds the tolerance {CASE_TOL:.0e} asked for",
            row.ffp_error
        ));
        if row.nyquist_share > 0.5 {
            why.push(format!(
                "{:.0}% of the error's energy sits at the unpaired Nyquist column/row of the image \
                 (a = -M1/2 or b = -M2/2), whose plane points lie exactly on the volume's Nyquist box \
                 boundary |k1| = 1/(2 d1) at this near-axial view. CONVENTIONS.md's exact answer keeps \
                 boundary points (the reference allows 1e-12 relative slack); ffp-fourier's domain \
                 test (resample_plane's inclusive `[lo, hi]` with no slack, hi = h + L0/2) drops or \
                 keeps them depending on the last bit of `origin + u * step` \
                 (e.g. -10 * 24/20 = -12.000000000000002), so a whole column of samples is zeroed. \
                 An ffp-fourier defect, not a float32 one: widen the Nyquist-box domain by a relative \
                 1e-12 (as the reference does) or compute the boundary column's index exactly",
                100.0 * row.nyquist_share
            ));
        }
    }
    if let Some(e) = row.cued_error
        && (e.is_nan() || e > CASE_TOL)
    {
        why.push(format!(
            "the depth-cued and shaded view errs {e:.1e}, beyond the tolerance {CASE_TOL:.0e}"
        ));
    }
    if row.ffp_mass_error.is_finite() && row.ffp_mass_error > MASS_BOUND {
        why.push(format!(
            "mass error {:.1e} exceeds {MASS_BOUND:.0e}",
            row.ffp_mass_error
        ));
    }
    if why.is_empty() {
        why.push("the projector refused the case".to_owned());
    }
    why.join("; ")
}
