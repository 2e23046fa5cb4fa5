//! Section 8: what Python and Dask cost, read from the JSON `benches/python/bench_python.py`
//! writes (`docs/report/python.json`): the Python call's overhead over the engine's own view
//! time, and the throughput of a two-worker Dask cluster against one process on two threads.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::{ReportError, Result};

/// The Python call's overhead, per view.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct Overhead {
    /// Views of the turntable.
    pub views: u64,
    /// The median wall time of the same views rendered by `Renderer::render_with` called from
    /// Rust in the same process, ms.
    pub rust_call_ms_median: f64,
    /// The engine's median view time, ms.
    pub view_ms_median: f64,
    /// The median wall time of `Renderer.render` in Python, ms.
    pub python_call_ms_median: f64,
    /// Median of (Python call - Rust call), ms.
    pub overhead_ms_median: f64,
    /// `overhead_ms_median / rust_call_ms_median`.
    pub overhead_fraction: f64,
    /// `(python_call_ms_median - view_ms_median) / view_ms_median`.
    pub over_engine_view_ms_fraction: f64,
    /// `render_many`'s wall time per view, ms.
    pub render_many_ms_per_view: f64,
    /// The engine's mean view time in that `render_many`, ms.
    pub render_many_engine_ms_per_view: f64,
    /// `render_many`'s overhead as a fraction of the engine's time.
    pub render_many_overhead_fraction: f64,
    /// The image size `[M1, M2]`.
    pub size: [u64; 2],
}

/// Dask against one process.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct DaskCost {
    /// Views a batch.
    pub views: u64,
    /// Views a task.
    pub chunk: u64,
    /// The cluster.
    pub cluster: String,
    /// The in-process reference.
    pub in_process: String,
    /// In-process views a second (prepared, warmed).
    pub in_process_views_per_s: f64,
    /// The cluster's views a second (prepared, warmed).
    pub dask_views_per_s: f64,
    /// `dask_views_per_s / in_process_views_per_s`.
    pub throughput_ratio: f64,
    /// In-process preparation, s.
    pub in_process_prepare_s: f64,
    /// In-process prepare plus render, s.
    pub end_to_end_in_process_s: f64,
    /// `ffp.dask.render_many` from scatter to gather, s.
    pub end_to_end_dask_s: f64,
    /// `end_to_end_in_process_s / end_to_end_dask_s`.
    pub end_to_end_ratio: f64,
    /// The stacks were equal.
    pub bit_for_bit: bool,
    /// Timed batches (the median is shown).
    pub repeats: u64,
}

/// The benchmark's file.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct PythonFile {
    /// When it ran (UTC).
    pub date: String,
    /// The git commit.
    #[serde(default)]
    pub commit: String,
    /// CPU and cores.
    pub machine: String,
    /// CPython's version.
    pub python: String,
    /// The volume (`phantom:shepp-logan:256`).
    pub volume: String,
    /// The method.
    pub method: String,
    /// Python's overhead.
    pub overhead: Overhead,
    /// Dask's cost.
    pub dask: DaskCost,
}

/// Reads the benchmark's file.
///
/// # Errors
/// [`ReportError::Io`] if unreadable, [`ReportError::Python`] if it is not such a file.
pub fn read(path: &Path) -> Result<PythonFile> {
    let text = crate::read_text(path)?;
    parse(&text).map_err(|reason| ReportError::Python {
        path: path.to_path_buf(),
        reason,
    })
}

/// Parses the benchmark's JSON; the error says what is wrong.
///
/// # Errors
/// The reason, when the text is not JSON of this shape or a time is not a positive number.
pub fn parse(text: &str) -> std::result::Result<PythonFile, String> {
    let f: PythonFile = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let times = [
        f.overhead.view_ms_median,
        f.overhead.python_call_ms_median,
        f.dask.in_process_views_per_s,
        f.dask.dask_views_per_s,
        f.dask.end_to_end_dask_s,
    ];
    if !times.iter().all(|t| t.is_finite() && *t > 0.0) {
        return Err("a time or a rate that is not a positive number".to_owned());
    }
    Ok(f)
}

/// The markdown of section 8.
#[must_use]
pub fn section(file: Option<&PythonFile>, path: Option<&Path>) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## 8. Python and Dask\n");
    let Some(f) = file else {
        let _ = writeln!(
            md,
            "No Python benchmark file was found (`--python FILE.json`), so this section is empty. \
             To fill it: `scripts/test.sh` (installs the package into `.venv`), then \
             `.venv/bin/python benches/python/bench_python.py`, which writes `docs/report/python.json`.\n"
        );
        return md;
    };
    let o = &f.overhead;
    let d = &f.dask;
    let _ = writeln!(
        md,
        "From `{}` (written by `benches/python/bench_python.py` on {}, commit {}, {}, CPython {}). \
         {}, `{}`, default image {} x {}, one run.\n",
        path.map(|p| p.display().to_string()).unwrap_or_default(),
        f.date,
        if f.commit.is_empty() { "?" } else { &f.commit },
        f.machine,
        f.python,
        f.volume,
        f.method,
        o.size[0],
        o.size[1]
    );
    let _ = writeln!(
        md,
        "**Python's overhead.** Over a turntable of {} new angles, `Renderer.render` takes {:.2} ms \
         a view in Python against {:.2} ms for the same call made from Rust in the same process \
         (each view both ways, interleaved): {:.3} ms more, **{:.1} %** of a view (medians; the \
         limit asked for is 5 %). Against the engine's own `view_ms` ({:.2} ms, which leaves \
         out the image's allocation) the Python call is {:.1} % slower. The overhead is the \
         hand-off to a kept render thread that leaves the GIL free and watches for Ctrl-C, the \
         lattice and the NumPy wrap of the pixels (no copy; the report is built when read). In \
         one `render_many` of the same views: {:.2} ms a view against the engine's {:.2} ms \
         ({:.1} %).\n",
        o.views,
        o.python_call_ms_median,
        o.rust_call_ms_median,
        o.overhead_ms_median,
        100.0 * o.overhead_fraction,
        o.view_ms_median,
        100.0 * o.over_engine_view_ms_fraction,
        o.render_many_ms_per_view,
        o.render_many_engine_ms_per_view,
        100.0 * o.render_many_overhead_fraction
    );
    let _ = writeln!(
        md,
        "**What Dask costs.** {} views, {} a task, on `{}` against `{}` in this process, each side \
         prepared and warmed by one batch, median of {} batches: {:.0} views/s on the cluster \
         against {:.0} views/s in one process, **{:.0} %** of its throughput (the limit asked for \
         is at least 80 %). End to end (sending the volume to both workers, preparing on each, \
         rendering, gathering) `ffp.dask.render_many` takes {:.2} s against {:.2} s for one \
         process's preparation on two threads and its batch ({:.0} %): the workers prepare in \
         parallel but on one thread each. The stacks were {} bit for bit.\n",
        d.views,
        d.chunk,
        d.cluster,
        d.in_process,
        d.repeats,
        d.dask_views_per_s,
        d.in_process_views_per_s,
        100.0 * d.throughput_ratio,
        d.end_to_end_dask_s,
        d.end_to_end_in_process_s,
        100.0 * d.end_to_end_ratio,
        if d.bit_for_bit { "equal" } else { "NOT equal" }
    );
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = r#"{"date": "2026-12-19 21:00 UTC", "commit": "abc", "machine": "cpu, 2 cores",
      "python": "3.11.7", "ffp": "0.1.0", "volume": "phantom:shepp-logan:256", "method": "ffp tol=1e-3",
      "overhead": {"views": 64, "rust_call_ms_median": 5.0, "over_engine_view_ms_fraction": 0.03, "view_ms_median": 5.0, "python_call_ms_median": 5.1,
        "overhead_ms_median": 0.1, "overhead_fraction": 0.02, "render_many_ms_per_view": 5.05,
        "render_many_engine_ms_per_view": 5.0, "render_many_overhead_fraction": 0.01, "size": [384, 384]},
      "dask": {"views": 64, "chunk": 32, "cluster": "LocalCluster", "in_process": "Renderer",
        "in_process_views_per_s": 200.0, "dask_views_per_s": 190.0, "throughput_ratio": 0.95,
        "in_process_prepare_s": 1.0, "end_to_end_in_process_s": 1.3, "end_to_end_dask_s": 2.5,
        "end_to_end_ratio": 0.52, "bit_for_bit": true, "repeats": 3}}"#;

    #[test]
    fn parses_the_benchmarks_file_and_writes_the_section() {
        let f = parse(SAMPLE).expect("a benchmark file");
        let md = section(Some(&f), Some(Path::new("docs/report/python.json")));
        assert!(md.contains("**2.0 %**"), "{md}");
        assert!(md.contains("**95 %**"), "{md}");
        assert!(md.contains("bit for bit"));
        assert!(section(None, None).contains("bench_python.py"));
    }

    #[test]
    fn refuses_what_is_not_a_benchmark_file() {
        assert!(parse("{}").is_err());
        let negative = SAMPLE.replace("\"view_ms_median\": 5.0", "\"view_ms_median\": -1");
        assert!(parse(&negative).is_err());
    }
}
