//! The report's markdown and plots, from the measured results.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::aliasing::{self, Aliasing};
use crate::fuzz::{self, FuzzFile};
use crate::machine::Machine;
use crate::pareto::pareto_front;
use crate::peers::{self, PeersFile};
use crate::plot::{LogLogChart, Marker, Series};
use crate::scaling::Scaling;
use crate::speed::Speed;
use crate::stability::{CASE_TOL, MASS_BOUND, StabilityRow};
use crate::table::{Table, bytes, ms, ratio, sci};
use crate::tradeoff::{REFERENCE_TOL, Tradeoff, TradeoffRow, VIEW_DEG};
use crate::{ReportOptions, Result};

/// Everything one run measured.
#[derive(Debug, Clone)]
pub struct Results {
    /// Section 1.
    pub tradeoff: Tradeoff,
    /// Section 2.
    pub scaling: Scaling,
    /// Section 3.
    pub stability: Vec<StabilityRow>,
    /// Section 4.
    pub speed: Speed,
    /// Section 5, when a peers file was given and exists.
    pub peers: Option<PeersFile>,
    /// Section 6, when a fuzzing file was given and exists.
    pub fuzz: Option<FuzzFile>,
    /// Section 7.
    pub aliasing: Aliasing,
    /// Section 8, when the Python benchmark's file exists.
    pub python: Option<crate::python::PythonFile>,
    /// Section 9.
    pub cued: crate::cued::Cued,
    /// Section 10.
    pub new_angles: crate::newangle::NewAngles,
    /// Section 11.
    pub ray_floor: crate::raycast::RayFloor,
}

/// The markdown and its headline lines.
#[derive(Debug, Clone)]
pub struct Document {
    /// The whole file.
    pub text: String,
    /// The summary's lines (for the README and the command's output).
    pub headlines: Vec<String>,
}

/// The suffix `scripts/peers/run_peers.py` gives a peer's row timed over our turntable views.
const TURNTABLE: &str = ", turntable";

fn tradeoff_plot_name(phantom: &str, n: usize) -> String {
    format!("tradeoff-{phantom}-{n}.svg")
}

/// Draws the plots into `dir`; returns the files.
///
/// # Errors
/// [`crate::ReportError::Plot`].
pub fn plots(r: &Results, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let mut keys: Vec<(usize, String)> = r
        .tradeoff
        .rows
        .iter()
        .map(|x| (x.size, x.phantom.clone()))
        .collect();
    keys.dedup();
    for (n, phantom) in keys {
        let rows: Vec<&TradeoffRow> = r
            .tradeoff
            .rows
            .iter()
            .filter(|x| x.size == n && x.phantom == phantom)
            .collect();
        let pts: Vec<(f64, f64)> = rows.iter().map(|x| (x.view_ms, x.err_exact)).collect();
        let front: Vec<(f64, f64)> = pareto_front(&pts).into_iter().map(|i| pts[i]).collect();
        let series = |fam: &str, color, marker| Series {
            label: if fam == "ffp" {
                "Fourier projection".to_owned()
            } else {
                "ray-cast sum".to_owned()
            },
            points: rows
                .iter()
                .filter(|x| x.family == fam)
                .map(|x| (x.view_ms, x.err_exact))
                .collect(),
            color,
            marker,
            line: false,
            labels: rows
                .iter()
                .filter(|x| x.family == fam)
                .map(|x| short_label(&x.method))
                .collect(),
        };
        let chart = LogLogChart {
            title: format!(
                "{phantom} {n}^3, view ({},{},{}): error against time",
                VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2]
            ),
            x_desc: "ms per view (median)".to_owned(),
            y_desc: format!("relative L2 error vs {}", rows[0].reference),
            series: vec![
                series("ffp", 0, Marker::Circle),
                series("ray", 1, Marker::Triangle),
            ],
            front,
        };
        let path = dir.join(tradeoff_plot_name(&phantom, n));
        chart.draw_svg(&path, (900, 600))?;
        files.push(path);
    }
    let s = &r.scaling;
    let line =
        |label: &str, color, marker, y: &dyn Fn(&crate::scaling::ScalingRow) -> f64| Series {
            label: label.to_owned(),
            points: s.rows.iter().map(|x| (x.size as f64, y(x))).collect(),
            color,
            marker,
            line: true,
            labels: vec![],
        };
    let fit_label = |name: &str, f: Option<crate::fit::PowerFit>| {
        f.map_or_else(
            || name.to_owned(),
            |f| format!("{name} (N^{:.2})", f.exponent),
        )
    };
    let chart = LogLogChart {
        title: "time against N (shepp-logan, default image, oblique view)".to_owned(),
        x_desc: "N (volume N^3)".to_owned(),
        y_desc: "ms".to_owned(),
        series: vec![
            line(
                &fit_label("ffp --tol 1e-3 per view", s.ffp_fit),
                0,
                Marker::Circle,
                &|x| x.ffp_view_ms,
            ),
            line(
                &fit_label("ray-cast sum per view", s.ray_fit),
                1,
                Marker::Triangle,
                &|x| x.ray_view_ms,
            ),
            line(
                &fit_label("ffp preparation (once)", s.prepare_fit),
                2,
                Marker::Cross,
                &|x| x.ffp_prepare_ms,
            ),
        ],
        front: vec![],
    };
    let path = dir.join("scaling-time.svg");
    chart.draw_svg(&path, (900, 600))?;
    files.push(path);
    let mib = 1024.0 * 1024.0;
    let chart = LogLogChart {
        title: "memory against N".to_owned(),
        x_desc: "N (volume N^3)".to_owned(),
        y_desc: "MiB".to_owned(),
        series: vec![
            line(
                &fit_label("half spectrum, --tol 1e-3", s.spectrum_fit),
                0,
                Marker::Circle,
                &|x| x.spectrum_bytes as f64 / mib,
            ),
            line("volume (f32)", 1, Marker::Triangle, &|x| {
                x.volume_bytes as f64 / mib
            }),
        ],
        front: vec![],
    };
    let path = dir.join("scaling-memory.svg");
    chart.draw_svg(&path, (900, 600))?;
    files.push(path);
    Ok(files)
}

/// A label short enough to print beside a point.
fn short_label(method: &str) -> String {
    method
        .replace("ffp --tol ", "")
        .replace("ffp paper (trilinear, sigma 1)", "paper")
        .replace("ffp trilinear, sigma 2 + deapod.", "trilin. s2")
        .replace("ray sum (Joseph slices, trilinear)", "Joseph")
        .replace("ray sum (Joseph slices, cubic)", "slices cubic")
        .replace("ray sum (step ", "")
        .replace(" mm, trilinear)", " mm")
}

fn find<'a>(
    rows: &'a [TradeoffRow],
    n: usize,
    phantom: &str,
    method: &str,
) -> Option<&'a TradeoffRow> {
    rows.iter()
        .find(|r| r.size == n && r.phantom == phantom && r.method == method)
}

/// Composes the markdown.
#[must_use]
pub fn markdown(
    r: &Results,
    machine: &Machine,
    opts: &ReportOptions,
    total_s: f64,
    files: &[PathBuf],
) -> Document {
    let mut md = String::new();
    let mut headlines = Vec::new();
    let rel = |p: &Path| {
        format!(
            "report/{}",
            p.file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        )
    };
    let _ = writeln!(md, "# ffp: accuracy, speed and stability report\n");
    let _ = writeln!(
        md,
        "Regenerated by `{}` (`cargo run --release -p ffp -- report`) on {}; every number below was \
         measured in this one run on this machine. Do not edit by hand.\n",
        opts.command, machine.date
    );
    let _ = writeln!(md, "| | |\n|---|---|");
    let _ = writeln!(
        md,
        "| machine | {} threads (nproc), {}, {} RAM |",
        machine.threads,
        machine.cpu,
        bytes(machine.memory_bytes)
    );
    let _ = writeln!(md, "| date | {} |", machine.date);
    let _ = writeln!(md, "| command | `{}` |", opts.command);
    let _ = writeln!(
        md,
        "| commit | {} |",
        machine.git_commit.as_deref().unwrap_or("unknown")
    );
    let _ = writeln!(
        md,
        "| total run time | {:.0} s ({:.1} min) |",
        total_s,
        total_s / 60.0
    );
    let _ = writeln!(
        md,
        "| load average at start | {} (other builds share the 2 cores: absolute times are noisy; ratios are measured in the same run, minutes apart at most) |",
        machine
            .load_at_start
            .map_or("unknown".to_owned(), |l| format!("{l:.2}"))
    );
    if opts.quick {
        let _ = writeln!(
            md,
            "\n**Quick mode**: tiny sizes for a smoke test; the figures mean little."
        );
    }
    let _ = writeln!(md);

    // Headlines.
    let n_top = r.tradeoff.rows.iter().map(|x| x.size).max().unwrap_or(0);
    if let (Some(f), Some(j)) = (
        find(&r.tradeoff.rows, n_top, "shepp-logan", "ffp --tol 1e-3"),
        find(
            &r.tradeoff.rows,
            n_top,
            "shepp-logan",
            "ray sum (Joseph slices, trilinear)",
        ),
    ) {
        headlines.push(format!(
            "Shepp-Logan {n_top}^3, oblique view, default image, the view repeated (warm cache): `ffp --tol 1e-3` {} ms per view at error {} against the exact discrete answer; Joseph ray-cast sum {} ms at error {}: {} faster and {} more accurate.",
            ms(f.view_ms), sci(f.err_exact), ms(j.view_ms), sci(j.err_exact),
            ratio(j.view_ms / f.view_ms), ratio(j.err_exact / f.err_exact)
        ));
    }
    if let (Some(f), Some(p)) = (
        find(&r.tradeoff.rows, n_top, "shepp-logan", "ffp --tol 1e-3"),
        find(
            &r.tradeoff.rows,
            n_top,
            "shepp-logan",
            "ffp paper (trilinear, sigma 1)",
        ),
    ) {
        headlines.push(format!(
            "The 1992 paper's trilinear Fourier projection: error {} at {} ms; `--tol 1e-3` meets {} at {} ms.",
            sci(p.err_exact), ms(p.view_ms), sci(f.err_exact), ms(f.view_ms)
        ));
    }
    if let (Some(a), Some(b)) = (r.scaling.ffp_fit, r.scaling.ray_fit) {
        headlines.push(format!(
            "Per-view time grows as N^{:.2} for Fourier projection and N^{:.2} for ray casting (theory: about 2 and 3).",
            a.exponent, b.exponent
        ));
    }
    if let Some(row) = r.speed.rows.iter().rfind(|x| x.case.starts_with("Table 1")) {
        headlines.push(format!(
            "Paper's Table 1 size {}^2 image of {}^3, the view repeated (warm cache): `ffp --tol 1e-3` {} ms per view, ray-cast sum {} ms ({}), MIP {} ms ({}).",
            row.image[0], row.dims[0], ms(row.ffp_ms), ms(row.sum_ms), ratio(row.sum_ms / row.ffp_ms),
            ms(row.mip_ms), ratio(row.mip_ms / row.ffp_ms)
        ));
    }
    let fails: Vec<&StabilityRow> = r.stability.iter().filter(|x| !x.pass).collect();
    headlines.push(format!(
        "Stability: {} of {} extreme cases pass (error <= {CASE_TOL:.0e}, mass <= {MASS_BOUND:.0e}, finite){}.",
        r.stability.len() - fails.len(),
        r.stability.len(),
        if fails.is_empty() {
            String::new()
        } else {
            format!(
                "; failing: {}",
                fails.iter().map(|x| x.case.as_str()).collect::<Vec<_>>().join(", ")
            )
        }
    ));
    if let Some(p) = &r.peers {
        if let Some((row, q)) = p
            .peers
            .iter()
            .rfind(|x| x.peer.starts_with("FINUFFT"))
            .and_then(|row| row.ratio.map(|q| (row, q)))
        {
            headlines.push(format!(
                "FINUFFT type 2 (eps 1e-3, one view per call), {}^3: {} s per view, {} the time of `ffp --tol 1e-3` in the same run.",
                row.size,
                row.s_per_view.map_or("-".into(), ms),
                ratio(q)
            ));
        }
        for row in p.peers.iter().filter(|x| {
            x.peer.starts_with("RTK Joseph") && !x.peer.ends_with(TURNTABLE) && x.size >= 256
        }) {
            if let Some(q) = row.ratio {
                headlines.push(format!(
                    "RTK's Joseph forward projector, {}^3: {} s per view, {} the time of `ffp --tol 1e-3` in the same run (images agree with our Joseph sum to {}).",
                    row.size,
                    row.s_per_view.map_or("-".into(), ms),
                    ratio(q),
                    row.rel_l2_vs_ours.map_or("-".into(), sci)
                ));
            }
            if let (Some(q), Some(tol), Some(s), Some(e), Some(e_rtk)) = (
                row.matched_ratio,
                row.matched_tol,
                row.matched_ffp_s_per_view,
                row.matched_ffp_rel_l2_vs_exact,
                row.rel_l2_vs_exact,
            ) {
                headlines.push(format!(
                    "At RTK's own accuracy ({} against the exact answer at {}^3), `ffp --tol {}` reaches {} in {} s per view: RTK takes {} its time (same run).",
                    sci(e_rtk),
                    row.size,
                    sci(tol),
                    sci(e),
                    ms(s),
                    ratio(q)
                ));
            }
        }
    }
    if let Some(p) = &r.peers {
        // Our ray caster against RTK over the same turntable views (medians).
        let time = |peer: &str, size: usize| {
            p.peers
                .iter()
                .find(|x| x.peer == peer && x.size == size)
                .and_then(|x| x.s_per_view)
        };
        let mut sizes: Vec<usize> = p
            .peers
            .iter()
            .map(|x| x.size)
            .filter(|&n| n >= 256)
            .collect();
        sizes.dedup();
        for n in sizes {
            if let (Some(sum), Some(mip), Some(rtk_sum), Some(rtk_mip)) = (
                time("ffp ray-cast sum (ours)", n),
                time("ffp ray-cast mip (ours)", n),
                time(&format!("RTK Joseph forward projector{TURNTABLE}"), n),
                time(&format!("RTK maximum intensity projection{TURNTABLE}"), n),
            ) {
                headlines.push(format!(
                    "Ray casting over the same 24 turntable views, {n}^3 (medians): our `sum` {} s and `mip` {} s per view against RTK's Joseph projector {} s ({}) and MIP filter {} s ({}).",
                    ms(sum),
                    ms(mip),
                    ms(rtk_sum),
                    ratio(rtk_sum / sum),
                    ms(rtk_mip),
                    ratio(rtk_mip / mip)
                ));
            }
        }
    }
    headlines.extend(aliasing::headline(&r.aliasing));
    let _ = writeln!(md, "## Summary\n");
    for h in &headlines {
        let _ = writeln!(md, "- {h}");
    }
    let _ = writeln!(md);

    // 1. Error against run time.
    let _ = writeln!(md, "## 1. Error against run time\n");
    let _ = writeln!(
        md,
        "View ({}, {}, {}) degrees, default image size (covers the projected box, no wrap-around), 1 mm voxels. \
         Time: median wall time per view over several runs of the same view after one warm-up (two runs when a view takes over 1.5 s), \
         so `ffp`'s spectrum lines stay cached: warm-cache times, which rank the settings; section 10 times new angles; \
         preparation (the spectrum for `ffp`, min/max bricks for ray casting) is shown apart and done once per volume. \
         Errors: relative L2 `||P - P_ref|| / ||P_ref||` against (a) the exact discrete answer of CONVENTIONS.md and \
         (b) the analytic projection of the continuous phantom.\n",
        VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2]
    );
    let _ = writeln!(
        md,
        "**The exact discrete answer** is the direct f64 DFT (`reference::exact_projection`) where (nonzero voxels) x (pixels) \
         is at most {:.1e} (about half a minute here); beyond that it is **Fourier projection at its float32 floor, `--tol {REFERENCE_TOL:.0e}`**, \
         which the ffp-fourier tests validate against the direct DFT at small sizes and which this run checks again:\n",
        crate::tradeoff::DIRECT_DFT_MAX_TERMS
    );
    let mut t = Table::new(&["volume", ">ffp --tol 5e-7 vs direct DFT", ">DFT time s"]);
    for c in &r.tradeoff.checks {
        t.row(vec![
            format!("{} {}^3", c.phantom, c.size),
            sci(c.difference),
            format!("{:.1}", c.dft_s),
        ]);
    }
    let _ = writeln!(md, "{}", t.to_markdown());
    let _ = writeln!(
        md,
        "So errors below about 1e-6 against the stand-in are at the float32 floor of both images. \
         Against the analytic projections every voxel-based method shares the voxelization floor (the point-sampled \
         hard edges of Shepp-Logan); Gaussian `blobs` are nearly band-limited and have almost none.\n"
    );
    for &(n, img) in &r.tradeoff.images {
        let _ = writeln!(md, "### {n}^3 (image {}x{})\n", img[0], img[1]);
        let mut t = Table::new(&[
            "phantom",
            "method",
            "setting chosen",
            ">prepare ms",
            ">ms per view",
            ">error vs exact",
            ">error vs analytic",
            "reference",
            "Pareto",
        ]);
        for phantom in ["blobs", "shepp-logan"] {
            let rows: Vec<&TradeoffRow> = r
                .tradeoff
                .rows
                .iter()
                .filter(|x| x.size == n && x.phantom == phantom)
                .collect();
            let pts: Vec<(f64, f64)> = rows.iter().map(|x| (x.view_ms, x.err_exact)).collect();
            let front = pareto_front(&pts);
            for (i, x) in rows.iter().enumerate() {
                t.row(vec![
                    x.phantom.clone(),
                    x.method.clone(),
                    x.detail.clone(),
                    ms(x.prepare_ms),
                    ms(x.view_ms),
                    sci(x.err_exact),
                    sci(x.err_analytic),
                    x.reference.clone(),
                    if front.contains(&i) {
                        "yes".into()
                    } else {
                        String::new()
                    },
                ]);
            }
        }
        let _ = writeln!(md, "{}", t.to_markdown());
        for phantom in ["blobs", "shepp-logan"] {
            let name = tradeoff_plot_name(phantom, n);
            if files
                .iter()
                .any(|f| f.file_name().is_some_and(|x| x.to_string_lossy() == name))
            {
                let _ = writeln!(
                    md,
                    "![{phantom} {n}^3: error against time](report/{name})\n"
                );
            }
        }
    }
    let _ = writeln!(
        md,
        "Reading the table: a ray caster's error against the exact discrete answer is the difference between the \
         trilinear and the band-limited interpolant (about 1%), which no step size removes; finer steps only cost \
         time. Fourier projection's error follows the tolerance asked for, at a per-view cost that grows only with \
         the kernel width. The Pareto column marks the settings that no other setting beats on both time and error \
         (against the exact answer).\n"
    );

    // 2. Scaling.
    let s = &r.scaling;
    let _ = writeln!(md, "## 2. Scaling with N\n");
    let _ = writeln!(
        md,
        "Shepp-Logan N^3, view ({}, {}, {}), default image (about 1.7 N on a side), `ffp --tol 1e-3` and Joseph ray-cast sum; \
         exponents are least-squares fits on log-log axes over N >= {}.\n",
        VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2], s.fit_from
    );
    let mut t = Table::new(&[
        ">N",
        "image",
        ">ffp prepare ms",
        ">ffp ms per view",
        ">ray sum ms per view",
        ">ray / ffp",
        ">spectrum",
        ">volume",
    ]);
    for x in &s.rows {
        t.row(vec![
            x.size.to_string(),
            format!("{}x{}", x.image[0], x.image[1]),
            ms(x.ffp_prepare_ms),
            ms(x.ffp_view_ms),
            ms(x.ray_view_ms),
            ratio(x.ray_view_ms / x.ffp_view_ms),
            bytes(x.spectrum_bytes),
            bytes(x.volume_bytes),
        ]);
    }
    let _ = writeln!(md, "{}", t.to_markdown());
    let mut t = Table::new(&["quantity", ">fitted exponent", ">R^2", "theory"]);
    for (name, f, theory) in [
        (
            "ffp time per view",
            s.ffp_fit,
            "2 (M^2 log M for the 2D FFT, M^2 w^3 for the gather)",
        ),
        (
            "ray-cast sum time per view",
            s.ray_fit,
            "3 (M^2 rays of N samples)",
        ),
        ("ffp preparation", s.prepare_fit, "3 (N^3 log N)"),
        ("spectrum bytes", s.spectrum_fit, "3"),
    ] {
        t.row(vec![
            name.to_owned(),
            f.map_or("-".into(), |f| format!("{:.2}", f.exponent)),
            f.map_or("-".into(), |f| format!("{:.3}", f.r_squared)),
            theory.to_owned(),
        ]);
    }
    let _ = writeln!(md, "{}", t.to_markdown());
    let _ = writeln!(
        md,
        "![time against N](report/scaling-time.svg)\n\n![memory against N](report/scaling-memory.svg)\n"
    );

    // 3. Stability.
    let _ = writeln!(md, "## 3. Stability on stiff and extreme cases\n");
    let _ = writeln!(
        md,
        "Each case renders `ffp --tol {CASE_TOL:.0e}` in float32 and compares it with a float64 reference: the direct \
         DFT of CONVENTIONS.md's exact answer (`reference::exact_projection`, f64 throughout), or for an axis-aligned \
         view on the voxel grid the plain f64 sum along the axis (which that exact answer equals there). \
         **Bound**: every pixel finite, relative L2 error <= {CASE_TOL:.0e} (the tolerance asked), and relative mass error \
         `|sum P p1 p2 - sum A d1 d2 d3| / |sum A d1 d2 d3|` <= {MASS_BOUND:.0e} (the zero frequency is the exact voxel sum \
         rounded to f32, 6e-8, and the 2D inverse FFT adds about eps log2(M1 M2) = 1.2e-6; absolute errors where the \
         reference is 0). The Joseph ray-cast sum's mass error and finiteness are shown beside it (not part of the \
         verdict). The cued error is the depth-cued and shaded view (`--depth-cue 0.7 --light 1,1,1 --shade d`, \
         section 9) at the same tolerance against the direct DFT of its definition \
         (`reference::exact_cued_projection`), part of the verdict; `-` where the reference is the axis sum. \
         Unless said otherwise the object is a hard-edged, textured ellipsoid (every frequency present).\n"
    );
    let mut t = Table::new(&[
        "case",
        "dims",
        "spacing mm",
        "view deg",
        "image",
        "reference",
        ">ffp error",
        ">ffp mass error",
        ">cued error",
        ">ray sum mass error",
        "verdict",
        "notes",
    ]);
    for x in &r.stability {
        t.row(vec![
            x.case.clone(),
            format!("{}x{}x{}", x.dims[0], x.dims[1], x.dims[2]),
            format!("{}x{}x{}", x.spacing[0], x.spacing[1], x.spacing[2]),
            format!("{},{},{}", x.angles[0], x.angles[1], x.angles[2]),
            format!("{}x{}", x.image[0], x.image[1]),
            x.reference.clone(),
            if x.ffp_refused {
                "refused with an error".to_owned()
            } else if x.ffp_finite {
                sci(x.ffp_error)
            } else {
                format!("{} (non-finite pixels)", sci(x.ffp_error))
            },
            sci(x.ffp_mass_error),
            x.cued_error.map_or("-".to_owned(), sci),
            if x.sum_finite {
                sci(x.sum_mass_error)
            } else {
                format!("{} (non-finite)", sci(x.sum_mass_error))
            },
            if x.pass {
                "pass".into()
            } else {
                "**FAIL**".into()
            },
            x.note.clone(),
        ]);
    }
    let _ = writeln!(md, "{}", t.to_markdown());
    if fails.is_empty() {
        let _ = writeln!(md, "Every case passes its bound.\n");
    } else {
        let _ = writeln!(md, "**Failing cases, explained**:\n");
        for x in &fails {
            let _ = writeln!(md, "- **{}**: {}", x.case, crate::stability::explain(x));
        }
        let _ = writeln!(md);
    }

    // 4. Speed.
    let _ = writeln!(
        md,
        "## 4. Speed: Fourier projection against ray casting, one run\n"
    );
    let _ = writeln!(
        md,
        "Shepp-Logan, view ({}, {}, {}); the seed paper's Table 1 sizes (N x N images at 1 mm of N^3 volumes; at these \
         sizes an oblique view's corners fall outside the image, as in the paper) and today's default image that covers \
         the whole projection. Median per view of the same view repeated after a warm-up (for `ffp` a warm-cache figure: \
         section 10 has views at new angles); `ffp` preparation once per volume, apart. Ray casting \
         uses Joseph's slices (trilinear, 4 taps a sample) with empty-brick skipping, 2 threads.\n",
        VIEW_DEG[0], VIEW_DEG[1], VIEW_DEG[2]
    );
    let mut t = Table::new(&[
        "case",
        "image",
        ">ffp prepare ms",
        ">ffp --tol 1e-3 ms",
        ">ffp paper ms",
        ">ray sum ms",
        ">ray MIP ms",
        ">sum / ffp",
        ">MIP / ffp",
    ]);
    for x in &r.speed.rows {
        t.row(vec![
            x.case.clone(),
            format!("{}x{}", x.image[0], x.image[1]),
            ms(x.ffp_prepare_ms),
            ms(x.ffp_ms),
            ms(x.paper_ms),
            ms(x.sum_ms),
            ms(x.mip_ms),
            ratio(x.sum_ms / x.ffp_ms),
            ratio(x.mip_ms / x.ffp_ms),
        ]);
    }
    let _ = writeln!(md, "{}", t.to_markdown());
    for n in &r.speed.notes {
        let _ = writeln!(md, "- {n}");
    }
    if !r.speed.notes.is_empty() {
        let _ = writeln!(md);
    }

    // 5. Peers.
    let _ = writeln!(md, "## 5. Outside peers\n");
    match &r.peers {
        Some(p) => {
            let _ = writeln!(
                md,
                "From `{}` (run by `scripts/peers/run_peers.py` on {}, {}; phantom {}, view {:?}). Each peer is lined up with \
                 CONVENTIONS.md as `docs/PEERS.md` explains, on the volume written by `ffp phantom`, and checked against \
                 `ffp render` images of the same file and view: \"rel. L2 vs ours\" compares with our image of the same kind \
                 (RTK Joseph with our Joseph `sum`, VTK and scipy with our `sum --ray-step 1` (the same 1 mm nodes), RTK MIP with our \
                 `mip`, FINUFFT with `ffp --tol 1e-3` on the same plane size), so small values mean the geometry lines up pixel for \
                 pixel; \"rel. L2 vs exact\" compares with `ffp --tol 5e-7`. \"ffp s per view (same run)\" is `ffp --tol 1e-3` \
                 timed by `ffp cine --json` in the same script run (median of 8 turntable views after the first); the next column \
                 divides by this report's own `ffp` time for the same image (a different run, so noisier).\n",
                opts.peers
                    .as_ref()
                    .map(|x| x.display().to_string())
                    .unwrap_or_default(),
                p.date,
                p.machine,
                p.phantom,
                p.view_deg
            );
            let own = |n: usize| {
                r.speed
                    .rows
                    .iter()
                    .find(|x| x.case.starts_with("Table 1") && x.dims[0] == n)
                    .map(|x| x.ffp_ms)
            };
            let _ = writeln!(md, "{}", peers::table(p, &own));
            if !p.versions.is_empty() {
                let v: Vec<String> = p.versions.iter().map(|(k, v)| format!("{k} {v}")).collect();
                let _ = writeln!(md, "Versions: {}.\n", v.join(", "));
            }
            for n in &p.notes {
                let _ = writeln!(md, "- {n}");
            }
            let _ = writeln!(md);
        }
        None => {
            let _ = writeln!(
                md,
                "No peers file was given or found (`--peers FILE.json`), so this section is empty. To fill it: \
                 `scripts/peers/setup.sh` (a Python venv with RTK, VTK, FINUFFT, scipy), then \
                 `$VENV/bin/python scripts/peers/run_peers.py --ffp target/release/ffp -o docs/report/peers.json`, \
                 then `ffp report --peers docs/report/peers.json`.\n"
            );
        }
    }
    // 6. Fuzzing.
    md.push_str(&fuzz::section(r.fuzz.as_ref(), opts.fuzz.as_deref()));
    // 7. Coarse pixels.
    md.push_str(&aliasing::section(&r.aliasing));
    // 8. Python and Dask.
    md.push_str(&crate::python::section(
        r.python.as_ref(),
        opts.python.as_deref(),
    ));
    // 9. Depth cue and shading.
    let (cued, cued_headline) = crate::cued::section(&r.cued, &|p: &Path| rel(p));
    md.push_str(&cued);
    headlines.extend(cued_headline);
    // 10. New angles.
    let (angles, angle_headlines) = crate::newangle::section(&r.new_angles, r.peers.as_ref());
    md.push_str(&angles);
    headlines.extend(angle_headlines);
    // 11. The ray caster.
    let (rays, ray_headlines) = crate::raycast::section(&r.ray_floor, r.peers.as_ref());
    md.push_str(&rays);
    headlines.extend(ray_headlines);
    let _ = writeln!(md, "## Files\n");
    for f in files {
        let _ = writeln!(md, "- [{}]({})", rel(f), rel(f));
    }
    let _ = writeln!(
        md,
        "- [report/data.json](report/data.json): every number above, machine-readable"
    );
    Document {
        text: md,
        headlines,
    }
}
