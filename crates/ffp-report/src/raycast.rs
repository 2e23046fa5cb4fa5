//! Section 11: the ray caster against the memory floor.
//!
//! The hybrid workflow refines with the ray caster (MIP, Joseph sums, slabs), so its frame time
//! decides whether the refinement can follow the mouse. This section times the ray caster over
//! the peers' turntable (the 24 views after the first of 25 from (30, 20, 10) turning beta, as
//! `scripts/peers/run_peers.py` times RTK), on RTK's N x N image at 1 mm and on the default image
//! covering every view, the preview at half resolution in each direction, and the 20 mm slab MIP
//! on 512^2 pixels; each case on the AVX2 path and on the portable one (AVX2 switched off, as
//! `FFP_NO_AVX2` does), with the samples it took and skipped and the voxel bytes it stands for
//! against this machine's read bandwidth.

use std::time::Instant;

use ffp_core::{Angles, Control, ImageLattice, Limits, Rotation, Volume};
use ffp_raycast::{RayCaster, RayMethod, RayOptions, RayStats, SamplingOptions, SlabOptions};

use crate::measure::median;
use crate::peers::PeersFile;
use crate::tradeoff::VIEW_DEG;
use crate::{Context, Result};

/// Views of the peers' turntable, the first a warm-up (`TURNTABLE` of `run_peers.py`).
pub const TURNTABLE: usize = 25;

/// Volume sizes the section measures, whatever `--max-size` says (the targets are at these).
pub const SIZES: [usize; 2] = [256, 512];

/// One case: a method on one image over the turntable, on one code path.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CaseRow {
    /// N of the N^3 volume.
    pub size: usize,
    /// `mip`, `sum` (Joseph), `preview mip`, `slab 20 mm mip` of Shepp-Logan, `vessels mip`.
    pub case: String,
    /// `NxN` (RTK's image), `default` (covering every view), `half default`, `512x512`.
    pub image_name: String,
    /// Pixels.
    pub image: [usize; 2],
    /// `avx2` or `portable`.
    pub path: String,
    /// Median ms per view over the turntable (the first view not counted).
    pub view_ms: f64,
    /// Median samples taken per view.
    pub samples: f64,
    /// Median fraction of the samples due that bricks skipped.
    pub skipped: f64,
    /// Median samples due per view (what a caster without skipping takes).
    pub samples_due: f64,
    /// 4 bytes a sample due (each stands for one voxel read where pixels and slices are a
    /// voxel apart) per view time, as a fraction of the read bandwidth.
    pub bandwidth_fraction: f64,
    /// RTK's median per view over the same views and image (peers file), s.
    pub rtk_s: Option<f64>,
}

/// Section 11's results.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RayFloor {
    /// Per size, case and path.
    pub rows: Vec<CaseRow>,
    /// Read bandwidth, bytes per second ([`crate::newangle::read_bandwidth`]).
    pub bandwidth: f64,
    /// Whether this CPU has AVX2 (without it both paths are the portable one).
    pub avx2: bool,
    /// Sizes skipped, and why.
    pub notes: Vec<String>,
}

/// What one case renders.
enum Kind {
    Whole(RayMethod),
    Slab20,
}

fn rtk(peers: Option<&PeersFile>, n: usize, method: RayMethod) -> Option<f64> {
    let name = match method {
        RayMethod::Sum => "RTK Joseph forward projector, turntable",
        RayMethod::Mip => "RTK maximum intensity projection, turntable",
        _ => return None,
    };
    peers?
        .peers
        .iter()
        .find(|p| p.size == n && p.peer == name)
        .and_then(|p| p.s_per_view)
}

/// The turntable's views, then one pass over them (the first untimed), ms per view and stats.
fn time_views(
    caster: &RayCaster<'_>,
    views: &[Rotation],
    lattice: &ImageLattice,
    kind: &Kind,
) -> Result<(Vec<f64>, Vec<RayStats>)> {
    let mut out = vec![0.0f32; lattice.len()];
    let sampling = SamplingOptions::default();
    let mut ms = Vec::new();
    let mut stats = Vec::new();
    for (i, r) in views.iter().enumerate() {
        let t = Instant::now();
        let st = match kind {
            Kind::Whole(method) => caster.render_into(
                r,
                lattice,
                &RayOptions::new(*method),
                &mut out,
                &Control::none(),
            )?,
            Kind::Slab20 => caster.render_slab_into(
                r,
                lattice,
                &SlabOptions {
                    thickness_mm: 20.0,
                    depth_mm: 0.0,
                    mode: RayMethod::Mip,
                },
                &sampling,
                &mut out,
                &Control::none(),
            )?,
        };
        if i > 0 {
            ms.push(t.elapsed().as_secs_f64() * 1e3);
            stats.push(st);
        }
    }
    Ok((ms, stats))
}

fn measure_size(
    ctx: &Context,
    n: usize,
    peers: Option<&PeersFile>,
    out: &mut RayFloor,
) -> Result<()> {
    let start = Angles::new(VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2])?;
    let frames = if ctx.quick { 3 } else { TURNTABLE };
    let views = ffp_engine::turntable(start, 2, 360.0 / TURNTABLE as f64, frames)?;
    let avx2 = ffp_core::simd::Avx2::detect(&Limits::system()).is_some();
    let paths: Vec<(&str, Limits)> = if avx2 {
        vec![
            ("avx2", Limits::system()),
            (
                "portable",
                Limits {
                    avx2: false,
                    ..Limits::system()
                },
            ),
        ]
    } else {
        vec![("portable", Limits::system())]
    };
    // Shepp-Logan for every case; the vessels phantom (thin bright vessels in a dim background,
    // where skipping has less to skip) for the MIP an angiography reader refines with.
    for phantom in ["shepp-logan", "vessels"] {
        let volume: Volume<f32> = crate::cued::phantom(phantom, n)?;
        let square = ImageLattice::new([n, n], [1.0, 1.0])?;
        let cases: Vec<(&str, &str, ImageLattice, Kind)> = if phantom == "vessels" {
            vec![("vessels mip", "NxN", square, Kind::Whole(RayMethod::Mip))]
        } else {
            let default = ffp_engine::covering_all(&volume, &views, None)?;
            let half = default.scaled(0.5)?;
            let slab = ImageLattice::new([512, 512], [n as f64 / 512.0; 2])?;
            vec![
                ("mip", "NxN", square, Kind::Whole(RayMethod::Mip)),
                ("sum", "NxN", square, Kind::Whole(RayMethod::Sum)),
                ("mip", "default", default, Kind::Whole(RayMethod::Mip)),
                ("sum", "default", default, Kind::Whole(RayMethod::Sum)),
                (
                    "preview mip",
                    "half default",
                    half,
                    Kind::Whole(RayMethod::Mip),
                ),
                ("slab 20 mm mip", "512x512", slab, Kind::Slab20),
            ]
        };
        for (path, limits) in &paths {
            ctx.say(&format!("ray caster: {phantom} {n}^3, {path} path"));
            let caster = RayCaster::with_limits(&volume, *limits)?;
            for (case, image_name, lattice, kind) in &cases {
                let (ms, stats) = time_views(&caster, &views, lattice, kind)?;
                let due: Vec<f64> = stats.iter().map(|s| s.samples_due() as f64).collect();
                let taken: Vec<f64> = stats.iter().map(|s| s.samples as f64).collect();
                let skipped: Vec<f64> = stats.iter().map(RayStats::skipped_fraction).collect();
                let view_ms = median(&ms);
                let samples_due = median(&due);
                out.rows.push(CaseRow {
                    size: n,
                    case: (*case).to_owned(),
                    image_name: (*image_name).to_owned(),
                    image: lattice.size(),
                    path: (*path).to_owned(),
                    view_ms,
                    samples: median(&taken),
                    skipped: median(&skipped),
                    samples_due,
                    bandwidth_fraction: 4.0 * samples_due / (view_ms * 1e-3) / out.bandwidth,
                    rtk_s: match (kind, *image_name, phantom) {
                        (Kind::Whole(m), "NxN", "shepp-logan") => rtk(peers, n, *m),
                        _ => None,
                    },
                });
            }
        }
    }
    Ok(())
}

/// Runs the section at `sizes` (the report's are [`SIZES`]); 32 only, three views, when quick.
/// A size above 256 that fails (memory) is a note, not an error.
///
/// # Errors
/// A volume that cannot be made at 256 or below, or a render that fails.
pub fn run(ctx: &Context, sizes: &[usize], peers: Option<&PeersFile>) -> Result<RayFloor> {
    let sizes: Vec<usize> = if ctx.quick { vec![32] } else { sizes.to_vec() };
    ctx.say("ray caster: the read bandwidth");
    let bandwidth = crate::newangle::read_bandwidth(if ctx.quick { 1 << 26 } else { 1 << 30 });
    let mut out = RayFloor {
        bandwidth,
        avx2: ffp_core::simd::Avx2::detect(&Limits::system()).is_some(),
        ..RayFloor::default()
    };
    for n in sizes {
        match measure_size(ctx, n, peers, &mut out) {
            Err(e) if n > 256 => out.notes.push(format!("{n}^3 skipped: {e}")),
            r => r?,
        }
    }
    Ok(out)
}

/// The markdown of section 11 and its headlines.
#[must_use]
pub fn section(r: &RayFloor, peers: Option<&PeersFile>) -> (String, Vec<String>) {
    use std::fmt::Write as _;

    use crate::table::{Table, ms, ratio};
    let mut md = String::new();
    let _ = writeln!(md, "## 11. The ray caster against the memory floor\n");
    let _ = writeln!(
        md,
        "The ray caster refines what Fourier projection shows (MIP, Joseph sums, slabs), so its frame time \
         decides whether the refinement follows the mouse. Shepp-Logan N^3 at 1 mm (and the vessels \
         phantom for MIP, whose dim background leaves bricks less to skip), the views `scripts/peers/run_peers.py` \
         times RTK on: 25 from ({}, {}, {}) turning beta by 14.4 degrees, the first a warm-up, medians over the other 24. \
         Images: RTK's NxN at 1 mm, the default image covering every view, the preview at half resolution in each \
         direction (what the window's refined pane shows while a drag moves it), and 512^2 pixels for the 20 mm slab \
         through the centre. Each case on the AVX2 path (eight rays a register) and on the portable one (AVX2 switched \
         off, ray by ray){}; both give the same image bit for bit. \"At bandwidth\" is 4 bytes a sample due (the samples \
         a caster without skipping takes, each standing for one voxel read) per view time, against this machine's read \
         bandwidth of {:.1} GB/s; skipping lets a view beat it. RTK's times are from the peers file ({}), over the same \
         views and NxN image.\n",
        VIEW_DEG[0],
        VIEW_DEG[1],
        VIEW_DEG[2],
        if r.avx2 {
            ""
        } else {
            " (this CPU has no AVX2, so only the portable path ran)"
        },
        r.bandwidth * 1e-9,
        peers.map_or_else(|| "none given".to_owned(), |p| format!("run {}", p.date)),
    );
    let mut t = Table::new(&[
        ">N",
        "case",
        "image",
        "path",
        ">ms per view",
        ">samples taken",
        ">skipped",
        ">at bandwidth",
        ">RTK ms",
        ">RTK / ours",
    ]);
    for c in &r.rows {
        let rtk_ms = c.rtk_s.map(|s| s * 1e3);
        t.row(vec![
            c.size.to_string(),
            c.case.clone(),
            format!("{} {}x{}", c.image_name, c.image[0], c.image[1]),
            c.path.clone(),
            ms(c.view_ms),
            format!("{:.2e}", c.samples),
            format!("{:.0}%", 100.0 * c.skipped),
            format!("{:.0}%", 100.0 * c.bandwidth_fraction),
            rtk_ms.map_or_else(|| "-".to_owned(), ms),
            rtk_ms.map_or_else(|| "-".to_owned(), |x| ratio(x / c.view_ms)),
        ]);
    }
    let _ = writeln!(md, "{}", t.to_markdown());
    for note in &r.notes {
        let _ = writeln!(md, "- {note}");
    }
    let mut headlines = Vec::new();
    let find = |n: usize, case: &str, image: &str, path: &str| {
        r.rows
            .iter()
            .find(|c| c.size == n && c.case == case && c.image_name == image && c.path == path)
    };
    let fast = if r.avx2 { "avx2" } else { "portable" };
    for n in SIZES {
        let (Some(mip), Some(sum)) = (find(n, "mip", "NxN", fast), find(n, "sum", "NxN", fast))
        else {
            continue;
        };
        let against = |c: &CaseRow| {
            c.rtk_s.map_or(String::new(), |s| {
                format!(" ({} RTK's)", ratio(s * 1e3 / c.view_ms))
            })
        };
        let mut line = format!(
            "Ray casting {n}^3 over the peers' turntable, NxN image: MIP {} ms{} and Joseph sum {} ms{} per view",
            ms(mip.view_ms),
            against(mip),
            ms(sum.view_ms),
            against(sum),
        );
        if let Some(p) = find(n, "preview mip", "half default", fast) {
            let _ = write!(line, "; preview MIP {} ms", ms(p.view_ms));
        }
        if let Some(s) = find(n, "slab 20 mm mip", "512x512", fast) {
            let _ = write!(line, "; 20 mm slab MIP on 512^2 {} ms", ms(s.view_ms));
        }
        line.push('.');
        headlines.push(line);
    }
    let _ = writeln!(md);
    for h in &headlines {
        let _ = writeln!(md, "{h}\n");
    }
    (md, headlines)
}
