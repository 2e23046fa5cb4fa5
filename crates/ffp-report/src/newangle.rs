//! Section 10: Fourier projection at new angles, what a user's every frame costs.
//!
//! A drag, a cine and a batch each render a new plane through the spectrum, whose lines are then
//! not in any cache; a view repeated reads the lines the last one left there. This section times
//! `ffp --tol 1e-3` views over a turntable and over seeded random orientations, splits each view
//! into its gather, FFT and reorder, counts the spectrum's cache lines the plane reads
//! ([`ffp_fourier::Projector::footprint`]) against this machine's read bandwidth, times a batch
//! through the library's many-view call, and keeps the repeated view beside them, labelled as the
//! warm-cache figure it is.

use std::time::Instant;

use ffp_core::{Angles, Control, ImageLattice, Limits, Rotation, Volume};
use ffp_engine::{Renderer, View};
use ffp_fourier::{Accuracy, PrepareOptions, Projector, Spectrum};

use crate::measure::median;
use crate::peers::PeersFile;
use crate::tradeoff::VIEW_DEG;
use crate::{Context, Result};

/// The tolerance of the section: the default accuracy users see quoted.
pub const TOL: f64 = 1e-3;

/// One set of views of one volume.
#[derive(Debug, Clone, serde::Serialize)]
pub struct AngleRow {
    /// N of the N^3 Shepp-Logan volume.
    pub size: usize,
    /// `turntable`, `random` or `repeated (warm cache)`.
    pub angles: String,
    /// Views in the set.
    pub views: usize,
    /// The image (one lattice covering every view of the set).
    pub image: [usize; 2],
    /// The kernel and oversampling `--tol 1e-3` chose.
    pub setting: String,
    /// Bytes of the prepared spectrum.
    pub spectrum_bytes: u64,
    /// Median wall time per view, ms.
    pub view_ms: f64,
    /// Median plane gather, ms.
    pub gather_ms: f64,
    /// Median phase ramps and 2D inverse FFT, ms.
    pub fft_ms: f64,
    /// Median last transpose into the image, ms.
    pub reorder_ms: f64,
    /// Median bytes of the distinct cache lines of the spectrum a view's plane reads.
    pub line_bytes: u64,
    /// Median bytes the plane's kernel taps read (from the caches, lines shared by taps).
    pub tap_bytes: u64,
    /// `line_bytes` at the machine's read bandwidth, ms: the gather's floor from memory.
    pub floor_ms: f64,
}

/// A batch of views through [`Renderer::render_all`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct BatchRow {
    /// N of the N^3 volume.
    pub size: usize,
    /// Views of the turntable.
    pub views: usize,
    /// The image.
    pub image: [usize; 2],
    /// Wall time of the whole call, s.
    pub wall_s: f64,
    /// `views / wall_s`.
    pub views_per_s: f64,
}

/// Section 10's results.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct NewAngles {
    /// Per volume and set of angles.
    pub rows: Vec<AngleRow>,
    /// Batches.
    pub batches: Vec<BatchRow>,
    /// This machine's read bandwidth, bytes per second ([`read_bandwidth`]).
    pub bandwidth: f64,
    /// Sizes skipped, and why.
    pub notes: Vec<String>,
}

/// The sizes of a full run: the 256^3 and 512^3 (a 2.7 GB spectrum at `--tol 1e-3`),
/// whatever `--max-size` says of the other sections, whose every setting at 512^3 would not fit
/// the default memory budget.
pub const SIZES: [usize; 2] = [256, 512];

/// This machine's read bandwidth in bytes per second: the best of five passes of all threads
/// (rayon) summing a buffer of `u32` (integer sums vectorize, so memory bounds the pass). 1 GiB,
/// or 64 MiB for a quick run (which then measures the caches as much as memory).
#[must_use]
pub fn read_bandwidth(bytes: usize) -> f64 {
    use rayon::prelude::*;
    let data: Vec<u32> = (0..(bytes / 4) as u32).collect();
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let total = data
            .par_chunks(1 << 20)
            .map(|c| c.iter().fold(0u32, |a, &x| a.wrapping_add(x)))
            .reduce(|| 0, u32::wrapping_add);
        std::hint::black_box(total);
        best = best.min(t.elapsed().as_secs_f64());
    }
    (data.len() * 4) as f64 / best
}

/// `views` turntable rotations (beta through a full circle from 0, 0, 0) and as many seeded random
/// ones (each angle uniform in [0, 360) degrees, seed 21): the new angles of this section and of
/// `benches/fourier.rs`.
///
/// # Errors
/// None in practice (the angles are finite); the engine's turntable refuses a bad axis.
pub fn angle_sets(views: usize) -> Result<[(&'static str, Vec<Rotation>); 2]> {
    use rand::{Rng, SeedableRng, rngs::StdRng};
    let turn = ffp_engine::turntable(Angles::default(), 2, 360.0 / views as f64, views)?;
    let mut rng = StdRng::seed_from_u64(21);
    let random = (0..views)
        .map(|_| {
            let a = [0; 3].map(|_| rng.random_range(0.0..360.0));
            Ok(Rotation::from_angles(Angles::new(a[0], a[1], a[2])?))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok([("turntable", turn), ("random", random)])
}

/// Per-view figures of a set of views, gathered over the passes.
#[derive(Default)]
struct Timed {
    view: Vec<f64>,
    gather: Vec<f64>,
    fft: Vec<f64>,
    reorder: Vec<f64>,
}

fn pass(
    projector: &mut Projector<'_>,
    rotations: &[Rotation],
    lattice: &ImageLattice,
    out: &mut [f32],
    t: &mut Timed,
) -> Result<()> {
    for r in rotations {
        let v = projector.render(r, lattice, out)?;
        t.view.push(v.view_ms);
        t.gather.push(v.extract_ms);
        t.fft.push(v.fft_ms);
        t.reorder.push(v.reorder_ms);
    }
    Ok(())
}

fn measure_size(
    ctx: &Context,
    n: usize,
    views: usize,
    bandwidth: f64,
    out: &mut NewAngles,
) -> Result<()> {
    let volume: Volume<f32> = crate::cued::phantom("shepp-logan", n)?;
    ctx.say(&format!("new angles: {n}^3, prepare --tol {TOL:e}"));
    let options = PrepareOptions {
        accuracy: Accuracy::Tolerance(TOL),
        ..PrepareOptions::default()
    };
    let spectrum = Spectrum::prepare(&volume, &options, &Control::none())?;
    let report = spectrum.report();
    let setting = format!("{}, sigma {}", report.kernel, report.sigma);
    let oblique = Rotation::from_angles(Angles::new(VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2])?);
    let sets = angle_sets(views)?;
    let mut cases: Vec<(String, Vec<Rotation>, ImageLattice)> = Vec::new();
    for (name, rotations) in sets {
        let lattice = ffp_engine::covering_all(&volume, &rotations, None)?;
        cases.push((name.to_owned(), rotations, lattice));
    }
    // The warm-cache figure: the one oblique view, again and again.
    let repeated = vec![oblique; views];
    let lattice = ImageLattice::covering(&volume, &oblique, None)?;
    cases.push(("repeated (warm cache)".to_owned(), repeated, lattice));
    let rounds = if ctx.quick { 1 } else { 3 };
    let mut projector = Projector::new(&spectrum);
    let mut timed: Vec<Timed> = cases.iter().map(|_| Timed::default()).collect();
    let mut buffers: Vec<Vec<f32>> = cases.iter().map(|c| vec![0.0; c.2.len()]).collect();
    // One untimed pass plans every size; then the sets alternate, so that drift on this shared
    // machine falls on all of them alike.
    for ((_, rotations, lattice), buf) in cases.iter().zip(&mut buffers) {
        pass(
            &mut projector,
            rotations,
            lattice,
            buf,
            &mut Timed::default(),
        )?;
    }
    ctx.say(&format!(
        "new angles: {n}^3, {rounds} passes of {views} views per set"
    ));
    for _ in 0..rounds {
        for (((_, rotations, lattice), buf), t) in cases.iter().zip(&mut buffers).zip(&mut timed) {
            pass(&mut projector, rotations, lattice, buf, t)?;
        }
    }
    ctx.say(&format!("new angles: {n}^3, the planes' footprints"));
    for ((name, rotations, lattice), t) in cases.iter().zip(&timed) {
        let prints = rotations
            .iter()
            .map(|r| projector.footprint(r, lattice))
            .collect::<ffp_fourier::Result<Vec<_>>>()?;
        let lines: Vec<f64> = prints.iter().map(|f| f.line_bytes() as f64).collect();
        let taps: Vec<f64> = prints.iter().map(|f| (f.taps * 8) as f64).collect();
        let line_bytes = median(&lines) as u64;
        out.rows.push(AngleRow {
            size: n,
            angles: name.clone(),
            views,
            image: lattice.size(),
            setting: setting.clone(),
            spectrum_bytes: report.spectrum_bytes,
            view_ms: median(&t.view),
            gather_ms: median(&t.gather),
            fft_ms: median(&t.fft),
            reorder_ms: median(&t.reorder),
            line_bytes,
            tap_bytes: median(&taps) as u64,
            floor_ms: line_bytes as f64 / bandwidth * 1e3,
        });
    }
    drop(projector);
    // The batch: the library's many-view call over a turntable, as `ffp cine` and Python's
    // `render_many` make it.
    // 360 views of 256^3 (the batch); fewer of larger volumes, whose views cost more.
    let batch = if ctx.quick {
        16
    } else if n <= 256 {
        360
    } else {
        64
    };
    ctx.say(&format!("new angles: {n}^3, a batch of {batch} views"));
    let shared = std::sync::Arc::new(volume);
    let mut renderer = Renderer::with_spectrum(
        shared.clone(),
        std::sync::Arc::new(spectrum),
        &Limits::system(),
    )?;
    let views_all = View::turntable(&shared, batch)?;
    // Warm: plans for the batch's size.
    renderer.render_all(&views_all[..1], &Control::none())?;
    let t = Instant::now();
    let frames = renderer.render_all(&views_all, &Control::none())?;
    let wall_s = t.elapsed().as_secs_f64();
    out.batches.push(BatchRow {
        size: n,
        views: frames.len(),
        image: views_all[0].lattice.size(),
        wall_s,
        views_per_s: frames.len() as f64 / wall_s,
    });
    Ok(())
}

/// Runs the section on Shepp-Logan volumes of `sizes` (8 views of 32^3 in a quick run). A size
/// above 256 that fails (memory, most likely) is skipped with a note.
///
/// # Errors
/// A renderer's error at 256^3 or below.
pub fn run(ctx: &Context, sizes: &[usize]) -> Result<NewAngles> {
    let (sizes, views): (Vec<usize>, usize) = if ctx.quick {
        (vec![32], 8)
    } else {
        (sizes.to_vec(), 64)
    };
    ctx.say("new angles: the read bandwidth");
    let bandwidth = read_bandwidth(if ctx.quick { 1 << 26 } else { 1 << 30 });
    let mut out = NewAngles {
        bandwidth,
        ..NewAngles::default()
    };
    for n in sizes {
        match measure_size(ctx, n, views, bandwidth, &mut out) {
            Err(e) if n > 256 => out.notes.push(format!("{n}^3 skipped: {e}")),
            r => r?,
        }
    }
    Ok(out)
}

/// RTK's Joseph forward projector over our turntable views at `n`, s per view, from the peers
/// file.
fn rtk_turntable_s(peers: Option<&PeersFile>, n: usize) -> Option<f64> {
    peers?
        .peers
        .iter()
        .find(|p| p.size == n && p.peer == "RTK Joseph forward projector, turntable")
        .and_then(|p| p.s_per_view)
}

/// The section's markdown, and its headlines (the per-view cost over a turntable per size).
#[must_use]
pub fn section(r: &NewAngles, peers: Option<&PeersFile>) -> (String, Vec<String>) {
    use std::fmt::Write as _;

    use crate::table::{Table, bytes, ms, ratio};
    let mut md = String::new();
    let _ = writeln!(md, "## 10. Fourier projection at new angles\n");
    let _ = writeln!(
        md,
        "Every frame a user sees is a new angle: a new plane through the spectrum, whose lines no cache \
         holds yet. `ffp --tol {TOL:e}` views of Shepp-Logan over a turntable (beta through a full circle) \
         and over seeded random orientations, each set on one image covering all its views, and the one \
         oblique view ({}, {}, {}) repeated, whose spectrum lines stay cached: the warm-cache figure, not \
         a view's cost. Medians over the views of three passes, the sets alternating. A view is its plane \
         gather (the shared resampler), the phase ramps and 2D inverse FFT, and the transpose into the \
         image. \"Lines read\" counts the distinct 64-byte lines of the spectrum the plane's kernel taps \
         fall in (`Projector::footprint`); \"floor\" is those bytes at this machine's read bandwidth, \
         {:.1} GB/s (all threads summing 1 GiB, best of five).\n",
        VIEW_DEG[0],
        VIEW_DEG[1],
        VIEW_DEG[2],
        r.bandwidth * 1e-9
    );
    let mut t = Table::new(&[
        ">N",
        "angles",
        "image",
        "setting",
        ">spectrum",
        ">ms per view",
        ">gather ms",
        ">FFT ms",
        ">reorder ms",
        ">lines read",
        ">taps read",
        ">floor ms",
        ">gather at",
    ]);
    for a in &r.rows {
        let rate = a.line_bytes as f64 / (a.gather_ms * 1e-3);
        t.row(vec![
            a.size.to_string(),
            a.angles.clone(),
            format!("{}x{}", a.image[0], a.image[1]),
            a.setting.clone(),
            bytes(a.spectrum_bytes),
            ms(a.view_ms),
            ms(a.gather_ms),
            ms(a.fft_ms),
            ms(a.reorder_ms),
            bytes(a.line_bytes),
            bytes(a.tap_bytes),
            ms(a.floor_ms),
            format!("{:.0}% of bandwidth", 100.0 * rate / r.bandwidth),
        ]);
    }
    let _ = writeln!(md, "{}", t.to_markdown());
    let mut headlines = Vec::new();
    if !r.batches.is_empty() {
        let _ = writeln!(
            md,
            "**Batches** through the library's many-view call (`Renderer::render_all`, what `ffp cine` and \
             Python's `render_many` run), a turntable on one covering image, after one view that plans \
             the size; RTK's Joseph forward projector over our 24 turntable views from section 5's \
             peers file (another run):\n"
        );
        let mut t = Table::new(&[
            ">N",
            ">views",
            "image",
            ">wall s",
            ">views per s",
            ">ms per view",
            ">RTK ms per view",
            ">RTK / ours",
        ]);
        for b in &r.batches {
            let per = 1e3 / b.views_per_s;
            let rtk = rtk_turntable_s(peers, b.size);
            t.row(vec![
                b.size.to_string(),
                b.views.to_string(),
                format!("{}x{}", b.image[0], b.image[1]),
                format!("{:.2}", b.wall_s),
                format!("{:.0}", b.views_per_s),
                ms(per),
                rtk.map_or_else(|| "-".to_owned(), |s| ms(s * 1e3)),
                rtk.map_or_else(|| "-".to_owned(), |s| ratio(s * 1e3 / per)),
            ]);
        }
        let _ = writeln!(md, "{}", t.to_markdown());
    }
    for n in &r.notes {
        let _ = writeln!(md, "- {n}\n");
    }
    for a in r.rows.iter().filter(|a| a.angles == "turntable") {
        let warm = r
            .rows
            .iter()
            .find(|w| w.size == a.size && w.angles.starts_with("repeated"));
        let batch = r.batches.iter().find(|b| b.size == a.size);
        let mut line = format!(
            "A new {}^3 view at `--tol {TOL:e}` takes {} ms over a turntable (gather {} ms, FFT {} ms, \
             reorder {} ms; {} of spectrum lines read, {} ms at the read bandwidth)",
            a.size,
            ms(a.view_ms),
            ms(a.gather_ms),
            ms(a.fft_ms),
            ms(a.reorder_ms),
            bytes(a.line_bytes),
            ms(a.floor_ms),
        );
        if let Some(w) = warm {
            let _ = write!(
                line,
                "; the same view repeated (warm cache) {} ms",
                ms(w.view_ms)
            );
        }
        if let Some(b) = batch {
            let _ = write!(
                line,
                "; a batch of {} views {:.0} views/s",
                b.views, b.views_per_s
            );
        }
        line.push('.');
        let _ = writeln!(md, "{line}\n");
        headlines.push(line);
    }
    (md, headlines)
}
