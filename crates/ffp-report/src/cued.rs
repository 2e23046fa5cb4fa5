//! Section 9: depth-cued and shaded Fourier projection (CONVENTIONS.md, "Depth cue and shading"):
//! error against time at each tolerance against the direct DFT of the definition, the cost of a
//! cued view against a plain one over new angles, the stability cases rerun with the cue on
//! (in section 3's rows), and pictures of the phantoms and a real head.

use std::path::{Path, PathBuf};
use std::time::Instant;

use ffp_core::{Angles, Control, ImageLattice, Limits, Rotation, Spacing, Volume};
use ffp_engine::{Method, RayMethod, Renderer, Source, View};
use ffp_fourier::reference::{exact_cued_projection, exact_projection};
use ffp_fourier::{Accuracy, Cue, Light, PrepareOptions, Projector, Spectrum};
use ffp_phantom::Phantom;

use crate::measure::{median, rel_l2};
use crate::tradeoff::VIEW_DEG;
use crate::{Context, Result};

/// The depth cue of every cued view of the section.
pub const DEPTH_CUE: f64 = 0.7;

/// The tolerances of the section.
pub const TOLERANCES: [f64; 3] = [1e-2, 1e-3, 1e-4];

/// The section's depth cue alone, or with the default light at `strength` mm.
#[must_use]
pub fn cue(strength: Option<f64>) -> Cue {
    Cue {
        depth_cue: DEPTH_CUE,
        light: strength.map(|strength| Light {
            direction: Light::DEFAULT_DIRECTION,
            strength,
        }),
    }
}

/// Error and time of depth-cued views at one tolerance.
#[derive(Debug, Clone, serde::Serialize)]
pub struct AccuracyRow {
    /// N of the N^3 volume.
    pub size: usize,
    /// Phantom.
    pub phantom: String,
    /// The tolerance asked for.
    pub tol: f64,
    /// The plain spectrum's setting.
    pub plain_setting: String,
    /// The setting of the spectrum prepared for depth-cued views.
    pub cued_setting: String,
    /// Relative L2 error of the plain view against its direct DFT.
    pub plain_error: f64,
    /// Relative L2 error of the depth-cued view against its direct DFT.
    pub depth_error: f64,
    /// Relative L2 error of the depth-cued and shaded view against its direct DFT.
    pub shaded_error: f64,
    /// Relative L2 error of the depth-cued view by the other method the issue names, three more
    /// spectra: `(1 - C/2) P[f] - C/(2R) sum_a r3_a P[x_a f]` from plain views of the plain
    /// setting (four spectra, four views).
    pub three_spectra_error: f64,
    /// Median plain view, ms.
    pub plain_ms: f64,
    /// Median depth-cued and shaded view, ms.
    pub cued_ms: f64,
}

/// The cost of cued views against plain ones over a turntable at one tolerance.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CostRow {
    /// N of the N^3 volume.
    pub size: usize,
    /// Views of the turntable.
    pub views: usize,
    /// Image size.
    pub image: [usize; 2],
    /// The tolerance.
    pub tol: f64,
    /// The plain spectrum's setting.
    pub plain_setting: String,
    /// The cued spectrum's setting.
    pub cued_setting: String,
    /// Median plain view of the plain spectrum, ms.
    pub plain_ms: f64,
    /// Median depth-cued and shaded view of the cued spectrum, ms.
    pub cued_ms: f64,
    /// The same cued views of the plain spectrum (the derivative's own cost), ms.
    pub cued_plain_spectrum_ms: f64,
    /// `cued_ms / plain_ms`.
    pub ratio: f64,
}

/// One picture of the section.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Picture {
    /// The volume.
    pub volume: String,
    /// What is rendered.
    pub what: String,
    /// The PNG file.
    pub file: PathBuf,
}

/// Section 9's results.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Cued {
    /// Error against time.
    pub accuracy: Vec<AccuracyRow>,
    /// Cost against plain views.
    pub cost: Vec<CostRow>,
    /// Pictures.
    pub pictures: Vec<Picture>,
    /// Volumes whose pictures were skipped, and why.
    pub skipped: Vec<String>,
}

/// A spectrum of `volume` at `tol`, prepared for depth-cued views or not.
pub fn prepare(volume: &Volume<f32>, tol: f64, depth_cue: bool) -> Result<Spectrum> {
    let options = PrepareOptions {
        accuracy: Accuracy::Tolerance(tol),
        depth_cue,
        ..PrepareOptions::default()
    };
    Ok(Spectrum::prepare(volume, &options, &Control::none())?)
}

/// One view of `projector` with `cue` into `out`: the view's time in ms.
fn view_into(
    projector: &mut Projector<'_>,
    rotation: &Rotation,
    lattice: &ImageLattice,
    cue: &Cue,
    out: &mut [f32],
) -> Result<f64> {
    let t = Instant::now();
    projector.render_cued(rotation, lattice, cue, out)?;
    Ok(t.elapsed().as_secs_f64() * 1e3)
}

/// One view of `projector` with `cue`: the image and the view's time in ms.
fn view(
    projector: &mut Projector<'_>,
    rotation: &Rotation,
    lattice: &ImageLattice,
    cue: &Cue,
) -> Result<(Vec<f32>, f64)> {
    let mut out = vec![0.0f32; lattice.len()];
    let ms = view_into(projector, rotation, lattice, cue, &mut out)?;
    Ok((out, ms))
}

/// The median time of `runs` views (after one warm-up), ms.
fn timed(
    projector: &mut Projector<'_>,
    rotation: &Rotation,
    lattice: &ImageLattice,
    cue: &Cue,
    runs: usize,
) -> Result<f64> {
    let mut out = vec![0.0f32; lattice.len()];
    view_into(projector, rotation, lattice, cue, &mut out)?;
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        times.push(view_into(projector, rotation, lattice, cue, &mut out)?);
    }
    Ok(median(&times))
}

/// The phantom `name` at `n^3`, 1 mm voxels.
pub(crate) fn phantom(name: &str, n: usize) -> Result<Volume<f32>> {
    Ok(Phantom::from_name(name)?
        .generate(ffp_core::Dims::new([n; 3])?, Spacing::isotropic_mm(1.0))?)
}

/// The depth-cued view from plain views of `f` (`plain`, given) and of the three volumes
/// `x_a f` (`x` in mm from the volume's centre, as the depth cue's `t = r3 . x`), each at `tol`:
/// `(1 - C/2) P[f] - C/(2R) sum_a r3_a P[x_a f]`.
fn three_spectra(
    volume: &Volume<f32>,
    rotation: &Rotation,
    lattice: &ImageLattice,
    tol: f64,
    plain: &[f32],
) -> Result<Vec<f32>> {
    let r = ffp_fourier::cue::half_diagonal_mm(volume.dims().get(), volume.spacing().mm());
    let r3 = rotation.view_dir().to_array();
    let n = volume.dims().get();
    let mut out: Vec<f64> = plain
        .iter()
        .map(|&p| (1.0 - 0.5 * DEPTH_CUE) * f64::from(p))
        .collect();
    for (a, &r3a) in r3.iter().enumerate() {
        let weighted = Volume::from_fn(volume.dims(), volume.spacing(), |i| {
            let v = volume.data()[i[0] + n[0] * (i[1] + n[1] * i[2])];
            (f64::from(v) * volume.position_mm(i)[a]) as f32
        })?;
        let spectrum = prepare(&weighted, tol, false)?;
        let (p, _) = view(
            &mut Projector::new(&spectrum),
            rotation,
            lattice,
            &Cue::none(),
        )?;
        for (o, &p) in out.iter_mut().zip(&p) {
            *o -= DEPTH_CUE / (2.0 * r) * r3a * f64::from(p);
        }
    }
    Ok(out.into_iter().map(|x| x as f32).collect())
}

/// Error against time at each of [`TOLERANCES`], against `exact_cued_projection`.
fn accuracy(ctx: &Context, n: usize) -> Result<Vec<AccuracyRow>> {
    let rotation = Rotation::from_angles(Angles::new(VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2])?);
    let mut rows = Vec::new();
    for name in ["shepp-logan", "blobs"] {
        let volume = phantom(name, n)?;
        let lattice = ImageLattice::covering(&volume, &rotation, None)?;
        let strength = volume.spacing().min_mm();
        ctx.say(&format!("cued: direct DFTs of {name} {n}^3"));
        let exact_plain = exact_projection(&volume, &rotation, &lattice);
        let exact_depth = exact_cued_projection(&volume, &rotation, &lattice, &cue(None));
        let exact_shaded =
            exact_cued_projection(&volume, &rotation, &lattice, &cue(Some(strength)));
        for tol in TOLERANCES {
            ctx.say(&format!("cued: {name} {n}^3 at --tol {tol:e}"));
            let plain = prepare(&volume, tol, false)?;
            let cued = prepare(&volume, tol, true)?;
            let mut p_plain = Projector::new(&plain);
            let mut p_cued = Projector::new(&cued);
            let runs = if ctx.quick { 1 } else { 5 };
            let (plain_img, _) = view(&mut p_plain, &rotation, &lattice, &Cue::none())?;
            let (depth_img, _) = view(&mut p_cued, &rotation, &lattice, &cue(None))?;
            let shaded = cue(Some(strength));
            let (shaded_img, _) = view(&mut p_cued, &rotation, &lattice, &shaded)?;
            let three = three_spectra(&volume, &rotation, &lattice, tol, &plain_img)?;
            rows.push(AccuracyRow {
                size: n,
                phantom: name.to_owned(),
                tol,
                plain_setting: plain.report().kernel.clone(),
                cued_setting: cued.report().kernel.clone(),
                plain_error: rel_l2(&plain_img, &exact_plain),
                depth_error: rel_l2(&depth_img, &exact_depth),
                shaded_error: rel_l2(&shaded_img, &exact_shaded),
                three_spectra_error: rel_l2(&three, &exact_depth),
                plain_ms: timed(&mut p_plain, &rotation, &lattice, &Cue::none(), runs)?,
                cued_ms: timed(&mut p_cued, &rotation, &lattice, &shaded, runs)?,
            });
        }
    }
    Ok(rows)
}

/// Plain against cued views over a turntable of new angles, measured alternately (as
/// `benches/cued.rs` does), at each of [`TOLERANCES`].
fn cost(ctx: &Context, n: usize, views: usize) -> Result<Vec<CostRow>> {
    let volume = phantom("shepp-logan", n)?;
    let rotations =
        ffp_engine::turntable(Angles::new(0.0, 0.0, 0.0)?, 2, 360.0 / views as f64, views)?;
    let lattice = ffp_engine::covering_all(&volume, &rotations, None)?;
    let size = lattice.size();
    let mut out = vec![0.0f32; lattice.len()];
    let shaded = cue(Some(volume.spacing().min_mm()));
    let rounds = if ctx.quick { 1 } else { 3 };
    let mut rows = Vec::new();
    for tol in TOLERANCES {
        ctx.say(&format!(
            "cued: {views}-view turntable of {n}^3 at --tol {tol:e}"
        ));
        let plain = prepare(&volume, tol, false)?;
        let cued = prepare(&volume, tol, true)?;
        let mut runs = [
            (Projector::new(&plain), Cue::none(), Vec::new()),
            (Projector::new(&cued), shaded, Vec::new()),
            (Projector::new(&plain), shaded, Vec::new()),
        ];
        for _ in 0..rounds {
            for (projector, cue, times) in &mut runs {
                for r in &rotations {
                    times.push(view_into(projector, r, &lattice, cue, &mut out)?);
                }
            }
        }
        let [plain_ms, cued_ms, cued_plain_spectrum_ms] = runs.map(|(_, _, t)| median(&t));
        rows.push(CostRow {
            size: n,
            views,
            image: size,
            tol,
            plain_setting: plain.report().kernel.clone(),
            cued_setting: cued.report().kernel.clone(),
            plain_ms,
            cued_ms,
            cued_plain_spectrum_ms,
            ratio: cued_ms / plain_ms,
        });
    }
    Ok(rows)
}

/// Plain, depth-cued and shaded pictures of `volume` from `angles`, Fourier and ray-cast, into
/// `dir`.
fn pictures_of(
    label: &str,
    volume: std::sync::Arc<Volume<f32>>,
    angles: [f64; 3],
    dir: &Path,
    out: &mut Vec<Picture>,
) -> Result<()> {
    let rotation = Rotation::from_angles(Angles::new(angles[0], angles[1], angles[2])?);
    let limits = Limits::system();
    let control = Control::none();
    let lattice = ImageLattice::covering(&volume, &rotation, None)?;
    let strength = volume.spacing().min_mm();
    let view = View::new(rotation, lattice);
    let mut ffp = Renderer::prepare(
        volume.clone(),
        Method::Ffp(PrepareOptions {
            accuracy: Accuracy::Tolerance(1e-3),
            depth_cue: true,
            ..PrepareOptions::default()
        }),
        &limits,
        &control,
    )?;
    let mut sum = Renderer::prepare(volume, Method::ray(RayMethod::Sum), &limits, &control)?;
    let cases: [(&str, &str, Cue, bool); 5] = [
        ("plain", "ffp", Cue::none(), false),
        ("depth", "ffp --depth-cue 0.7", cue(None), false),
        (
            "shaded",
            "ffp --depth-cue 0.7 --light 1,1,1",
            cue(Some(strength)),
            false,
        ),
        (
            "sum-depth",
            "sum --depth-cue 0.7 (ray cast)",
            cue(None),
            true,
        ),
        (
            "sum-shaded",
            "sum --depth-cue 0.7 --light 1,1,1 (ray cast)",
            cue(Some(strength)),
            true,
        ),
    ];
    for (tag, what, c, ray) in cases {
        let renderer = if ray { &mut sum } else { &mut ffp };
        let image = renderer.render(&view.with_cue(c))?;
        let file = dir.join(format!("cued-{label}-{tag}.png"));
        ffp_io::picture::write_png(
            &file,
            &image.into_io(),
            &ffp_io::ImageWriteOptions {
                window: ffp_io::window::WindowChoice::Percentiles(0.5, 99.5),
                ..Default::default()
            },
        )?;
        out.push(Picture {
            volume: label.to_owned(),
            what: what.to_owned(),
            file,
        });
    }
    Ok(())
}

/// Runs the section: accuracy at 64^3 (the direct DFT), cost over a 64-view turntable of 256^3,
/// pictures of the vessels phantom and of the first real head volume of `data_dir` (skipped with
/// a note when absent), the PNGs into `assets`.
///
/// # Errors
/// A renderer's or writer's error.
pub fn run(ctx: &Context, data_dir: Option<&Path>, assets: &Path) -> Result<Cued> {
    let (n_acc, n_cost, views, n_pic) = if ctx.quick {
        (20, 32, 8, 32)
    } else {
        (64, 256, 64, 160)
    };
    let mut result = Cued {
        accuracy: accuracy(ctx, n_acc)?,
        cost: cost(ctx, n_cost, views)?,
        ..Cued::default()
    };
    ctx.say("cued: pictures");
    pictures_of(
        "vessels",
        phantom("vessels", n_pic)?.into(),
        VIEW_DEG,
        assets,
        &mut result.pictures,
    )?;
    let head = data_dir.map(|d| d.join("mni_icbm152_t1_tal_nlin_sym_09a_converted.nii.gz"));
    match head {
        Some(path) if path.exists() && !ctx.quick => {
            let source = Source::parse(&path.to_string_lossy());
            let loaded = source.load(&ffp_engine::ReadOptions::default(), &Control::none())?;
            pictures_of(
                "mni-head",
                loaded.volume,
                [90.0, 90.0, 0.0],
                assets,
                &mut result.pictures,
            )?;
        }
        Some(path) if !ctx.quick => result
            .skipped
            .push(format!("{}: not found", path.display())),
        _ => result
            .skipped
            .push("the real head volume (quick mode, or no data folder)".to_owned()),
    }
    Ok(result)
}

/// The section's markdown, and the headline of its cost figure at `--tol 1e-3`.
#[must_use]
pub fn section(r: &Cued, rel: &dyn Fn(&Path) -> String) -> (String, Option<String>) {
    use std::fmt::Write as _;

    use crate::table::{Table, ms, ratio, sci};
    let mut md = String::new();
    let _ = writeln!(md, "## 9. Depth cue and shading in the Fourier domain\n");
    let _ = writeln!(
        md,
        "The depth-cued view (`--depth-cue {DEPTH_CUE}`) weighs each point by `w(t) = 1 - C (t + R) / (2 R)` \
         along its ray and the shaded one (`--light 1,1,1 --shade S`, S the smallest voxel spacing) adds \
         `S L . grad f`, as CONVENTIONS.md defines them. Both come from the same plane of the spectrum as the \
         plain view: the value and its derivative along the view direction, read from the same taps \
         (the gridding kernel's derivative), then a per-sample factor. A spectrum prepared for cued views \
         (a depth cue or light given) takes the setting whose cued error meets `--tol`: the derivative weighs each \
         alias replica by its depth, up to `2 sigma - 1` times more (`accuracy::derivative_factor`); the \
         settings are priced by the cued views' own cost table (`accuracy::VIEW_COST_CUED`: a jet's tap \
         costs more than a plain one, so a narrower kernel at a larger oversampling wins).\n"
    );
    let _ = writeln!(
        md,
        "**Error against time** (view ({}, {}, {}), the covering image; errors are relative L2 against the \
         direct DFT of each definition, `reference::exact_cued_projection`; times are medians of one view \
         repeated):\n",
        VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2]
    );
    let mut t = Table::new(&[
        ">N",
        "phantom",
        ">tol",
        "plain setting",
        "cued setting",
        ">plain error",
        ">depth-cued error",
        ">shaded error",
        ">three-spectra error",
        ">plain ms",
        ">cued ms",
    ]);
    for a in &r.accuracy {
        t.row(vec![
            a.size.to_string(),
            a.phantom.clone(),
            format!("{:.0e}", a.tol),
            a.plain_setting.clone(),
            a.cued_setting.clone(),
            sci(a.plain_error),
            sci(a.depth_error),
            sci(a.shaded_error),
            sci(a.three_spectra_error),
            ms(a.plain_ms),
            ms(a.cued_ms),
        ]);
    }
    let _ = writeln!(md, "{}", t.to_markdown());
    let met = r
        .accuracy
        .iter()
        .all(|a| a.depth_error <= a.tol && a.shaded_error <= a.tol);
    let _ = writeln!(
        md,
        "{}\n",
        if met {
            "Every cued view meets the tolerance asked for."
        } else {
            "**Some cued view misses its tolerance** (see the rows above)."
        }
    );
    let _ = writeln!(
        md,
        "The three-spectra column is the issue's other method, the depth-cued view from precomputed spectra \
         of `x_a f` (`(1 - C/2) P[f] - C/(2R) sum_a r3_a P[x_a f]`, plain views of the plain setting). \
         It needs four spectra (four times the memory: a 512^3 volume at `--tol 1e-3` would not fit the \
         default budget) and four gathers per view; the jet reads one spectrum once with a second partial \
         sum per line, so ffp uses the jet and prepares no extra spectra.\n"
    );
    let _ = writeln!(
        md,
        "**Cost over new angles** (Shepp-Logan, a turntable turning beta, one image covering every view; \
         plain views of the plain spectrum, depth-cued and shaded views of the cued spectrum, and the same \
         cued views of the plain spectrum, which isolates reading the derivative from the wider setting; \
         medians of {} passes measured alternately):\n",
        if r.cost.iter().any(|c| c.size >= 256) {
            "three"
        } else {
            "the"
        }
    );
    let mut t = Table::new(&[
        ">N",
        ">views",
        "image",
        ">tol",
        "plain setting",
        "cued setting",
        ">plain ms",
        ">cued ms",
        ">cued / plain",
        ">cued views of the plain spectrum, ms",
    ]);
    for c in &r.cost {
        t.row(vec![
            c.size.to_string(),
            c.views.to_string(),
            format!("{}x{}", c.image[0], c.image[1]),
            format!("{:.0e}", c.tol),
            c.plain_setting.clone(),
            c.cued_setting.clone(),
            ms(c.plain_ms),
            ms(c.cued_ms),
            ratio(c.ratio),
            ms(c.cued_plain_spectrum_ms),
        ]);
    }
    let _ = writeln!(md, "{}", t.to_markdown());
    let headline = r
        .cost
        .iter()
        .find(|c| (c.tol - 1e-3).abs() < 1e-12)
        .map(|c| {
            format!(
                "A depth-cued and shaded {}^3 view at `--tol 1e-3` costs {} a plain one over new angles \
                 ({} against {} ms; issue target at most 2x).",
                c.size,
                ratio(c.ratio),
                ms(c.cued_ms),
                ms(c.plain_ms)
            )
        });
    if let Some(h) = &headline {
        let _ = writeln!(md, "{h}\n");
    }
    let _ = writeln!(
        md,
        "**Pictures** (`--tol 1e-3`; each picture windowed to its own 0.5-99.5 percentiles; the ray-cast \
         `sum --depth-cue` casts rays through the depth-weighted voxels, the reference of the depth-cued \
         Fourier view, and with `--light` adds the light along the gradient of its own interpolant, \
         the reference of the shaded one):\n"
    );
    let mut volumes: Vec<&str> = r.pictures.iter().map(|p| p.volume.as_str()).collect();
    volumes.dedup();
    for v in volumes {
        let row: Vec<&Picture> = r.pictures.iter().filter(|p| p.volume == v).collect();
        let head: Vec<String> = row.iter().map(|p| format!("`{}`", p.what)).collect();
        let _ = writeln!(md, "{v}:\n");
        let _ = writeln!(md, "| {} |", head.join(" | "));
        let _ = writeln!(md, "|{}", "---|".repeat(row.len()));
        let cells: Vec<String> = row
            .iter()
            .map(|p| format!("![{}]({})", p.what, rel(&p.file)))
            .collect();
        let _ = writeln!(md, "| {} |\n", cells.join(" | "));
    }
    for s in &r.skipped {
        let _ = writeln!(md, "Skipped: {s}.\n");
    }
    (md, headline)
}
