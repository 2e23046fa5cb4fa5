//! `ffp report`: regenerates `docs/REPORT.md` and its plots on this machine.
//!
//! The report measures, in one run: (1) error against per-view run time for Fourier projection at
//! every setting and for ray casting at several steps and kernels, against the exact discrete answer
//! of CONVENTIONS.md and against analytic projections; (2) time and memory against N with fitted
//! exponents; (3) float32 stability on stiff and extreme cases against float64 references; (4) the
//! speed of Fourier projection against ray casting at the seed paper's Table 1 sizes and at today's;
//! (5) the outside peers (RTK, VTK, scipy, FINUFFT), read from the JSON of
//! `scripts/peers/run_peers.py`; (6) guided fuzzing of the readers and number syntaxes, read from the
//! JSON of `scripts/fuzz/run.sh`; (7) at pixels coarser than the voxels, the ray caster's
//! point-sampled and band-limited sums against Fourier projection's band-limited answer; (8) what
//! the Python package and Dask cost, read from the JSON of `benches/python/bench_python.py`; (9)
//! depth-cued and shaded Fourier projection: error against time, cost against plain views over new
//! angles, and pictures; (10) Fourier projection at new angles: turntable, random and repeated
//! views, each split into gather, FFT and reorder, the spectrum bytes a plane reads against the
//! read bandwidth, and batches; (11) the ray caster over the peers' turntable (MIP, Joseph sum,
//! preview, 20 mm slab) on its AVX2 and portable paths, against the read bandwidth and RTK.
//!
//! ```no_run
//! use ffp_report::{ReportOptions, run};
//! let summary = run(&ReportOptions::quick("target/REPORT.md"), &|msg| eprintln!("{msg}"))?;
//! println!("{} s", summary.total_s);
//! # Ok::<(), ffp_report::ReportError>(())
//! ```

pub mod aliasing;
pub mod cued;
pub mod document;
pub mod fit;
pub mod fuzz;
pub mod machine;
pub mod measure;
pub mod method;
pub mod newangle;
pub mod pareto;
pub mod peers;
pub mod plot;
pub mod python;
pub mod raycast;
pub mod scaling;
pub mod speed;
pub mod stability;
pub mod table;
pub mod tradeoff;

use std::path::{Path, PathBuf};
use std::time::Instant;

use thiserror::Error;

/// What can stop a report. Each variant says whose fault it is.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ReportError {
    /// The file system: the output path (the caller's argument) or the disk.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The caller's argument: a size or option the report cannot use.
    #[error("bad report option: {0}")]
    BadOption(String),
    /// The peers file (the caller's argument, written by the peers script) is not a peers file.
    #[error("{}: not a peers file: {reason}", path.display())]
    Peers {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The fuzzing file (the caller's argument, written by the fuzzing script) is not one.
    #[error("{}: not a fuzzing file: {reason}", path.display())]
    Fuzz {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The Python benchmark's file (written by `benches/python/bench_python.py`) is not one.
    #[error("{}: not a Python benchmark file: {reason}", path.display())]
    Python {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Drawing a plot failed (usually the output folder cannot be written).
    #[error("plot {}: {reason}", path.display())]
    Plot {
        /// The plot file.
        path: PathBuf,
        /// The drawing backend's message.
        reason: String,
    },
    /// Writing the report, its data or a plot failed (the output path, or the disk); the previous
    /// file, if any, is left as it was.
    #[error(transparent)]
    Output(#[from] ffp_io::IoError),
    /// The engine refused a picture's volume or view.
    #[error(transparent)]
    Engine(#[from] ffp_engine::EngineError),
    /// A core value was refused (a resource limit, or a bug in the report's cases).
    #[error(transparent)]
    Core(#[from] ffp_core::CoreError),
    /// The Fourier projector refused a setting or ran out of memory.
    #[error(transparent)]
    Fourier(#[from] ffp_fourier::FourierError),
    /// The ray caster refused a setting or ran out of memory.
    #[error(transparent)]
    Raycast(#[from] ffp_raycast::RaycastError),
    /// A phantom could not be generated (a resource limit).
    #[error(transparent)]
    Phantom(#[from] ffp_phantom::PhantomError),
}

/// The text of an input file of the report (peers, fuzzing, Python figures).
pub(crate) fn read_text(path: &std::path::Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Result alias of the report crate.
pub type Result<T, E = ReportError> = std::result::Result<T, E>;

/// What to regenerate and how.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportOptions {
    /// The markdown file; plots and data go to the folder `report/` beside it.
    pub out: PathBuf,
    /// Small sizes only: a smoke test in seconds (the numbers mean little).
    pub quick: bool,
    /// Largest N of an N^3 volume in sections 1, 2 and 4 (default 256; 512 needs about 6 GiB);
    /// section 10 always measures 256 and 512 ([`newangle::SIZES`]).
    pub max_size: usize,
    /// The peers JSON of `scripts/peers/run_peers.py`, if any.
    pub peers: Option<PathBuf>,
    /// The fuzzing JSON of `scripts/fuzz/run.sh`, if any.
    pub fuzz: Option<PathBuf>,
    /// The JSON of `benches/python/bench_python.py`, if any.
    pub python: Option<PathBuf>,
    /// The folder of the real MRI volumes (`../shared/data`), skipped with a note when absent.
    pub data_dir: Option<PathBuf>,
    /// The command line to print in the header.
    pub command: String,
}

impl ReportOptions {
    /// The default run writing `out`.
    #[must_use]
    pub fn new(out: impl Into<PathBuf>) -> Self {
        Self {
            out: out.into(),
            quick: false,
            max_size: 256,
            peers: None,
            fuzz: None,
            python: None,
            data_dir: None,
            command: "ffp report".to_owned(),
        }
    }

    /// The quick smoke-test run writing `out`.
    #[must_use]
    pub fn quick(out: impl Into<PathBuf>) -> Self {
        Self {
            quick: true,
            command: "ffp report --quick".to_owned(),
            ..Self::new(out)
        }
    }

    /// The folder of plots and data beside the markdown file.
    #[must_use]
    pub fn assets_dir(&self) -> PathBuf {
        self.out
            .parent()
            .unwrap_or_else(|| Path::new("."))
            .join("report")
    }
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct ReportSummary {
    /// The markdown file written.
    pub out: PathBuf,
    /// Plot and data files written.
    pub files: Vec<PathBuf>,
    /// Wall time of the whole run, s.
    pub total_s: f64,
    /// The headline figures, one line each (as in the report's summary).
    pub headlines: Vec<String>,
    /// Stability cases that failed their bound.
    pub failures: Vec<String>,
}

/// Shared state of one run.
pub struct Context<'a> {
    /// Quick mode.
    pub quick: bool,
    progress: &'a dyn Fn(&str),
    start: Instant,
}

impl<'a> Context<'a> {
    /// A run's context: `quick` sizes, `progress` receiving one line per step.
    #[must_use]
    pub fn new(quick: bool, progress: &'a dyn Fn(&str)) -> Self {
        Self {
            quick,
            progress,
            start: Instant::now(),
        }
    }

    /// Reports progress with the elapsed time.
    pub fn say(&self, msg: &str) {
        (self.progress)(&format!(
            "[{:6.1} s] {msg}",
            self.start.elapsed().as_secs_f64()
        ));
    }
}

/// The sizes of one run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sizes {
    /// Section 1.
    pub tradeoff: Vec<usize>,
    /// Section 2.
    pub scaling: Vec<usize>,
    /// Section 4, `N x N` images.
    pub table1: Vec<usize>,
    /// Section 4, default images.
    pub today: Vec<usize>,
}

impl Sizes {
    /// The sizes for `quick` or a full run up to `max_size`.
    #[must_use]
    pub fn for_run(quick: bool, max_size: usize) -> Self {
        if quick {
            return Self {
                tradeoff: vec![24],
                scaling: vec![16, 24, 32, 48],
                table1: vec![32],
                today: vec![],
            };
        }
        let upto = |v: &[usize]| v.iter().copied().filter(|&n| n <= max_size).collect();
        Self {
            tradeoff: upto(&[64, 128, 256, 512]),
            scaling: upto(&[32, 48, 64, 96, 128, 192, 256, 384, 512]),
            table1: upto(&[64, 128, 256]),
            today: upto(&[256, 512]),
        }
    }
}

/// Regenerates the report: runs every section, draws the plots, writes the markdown and
/// `report/data.json`. `progress` receives one line per step.
///
/// # Errors
/// [`ReportError::BadOption`] for a `max_size` below 32; file, plot and renderer errors.
pub fn run(opts: &ReportOptions, progress: &dyn Fn(&str)) -> Result<ReportSummary> {
    if !opts.quick && opts.max_size < 64 {
        return Err(ReportError::BadOption(format!(
            "--max-size {} is below 64, the smallest size of the full report (use --quick)",
            opts.max_size
        )));
    }
    let ctx = Context::new(opts.quick, progress);
    let machine = machine::Machine::probe();
    let sizes = Sizes::for_run(opts.quick, opts.max_size);
    let assets = opts.assets_dir();
    std::fs::create_dir_all(&assets).map_err(|source| ReportError::Io {
        path: assets.clone(),
        source,
    })?;
    // The report takes minutes: a folder that cannot take it is refused now, not at the end.
    drop(ffp_io::OutputFile::create(&opts.out)?);
    let peers = match &opts.peers {
        Some(p) if p.exists() => Some(peers::read(p)?),
        _ => None,
    };
    let fuzz = match &opts.fuzz {
        Some(p) if p.exists() => Some(fuzz::read(p)?),
        _ => None,
    };
    let python = match &opts.python {
        Some(p) if p.exists() => Some(python::read(p)?),
        _ => None,
    };
    let mut results = document::Results {
        tradeoff: tradeoff::run(&ctx, &sizes.tradeoff)?,
        scaling: scaling::run(&ctx, &sizes.scaling)?,
        stability: stability::run(&ctx)?,
        speed: speed::run(
            &ctx,
            &sizes.table1,
            &sizes.today,
            if opts.quick {
                None
            } else {
                opts.data_dir.as_deref()
            },
        )?,
        peers,
        fuzz,
        aliasing: aliasing::run(&ctx)?,
        python,
        cued: cued::run(
            &ctx,
            if opts.quick {
                None
            } else {
                opts.data_dir.as_deref()
            },
            &assets,
        )?,
        new_angles: newangle::run(&ctx, &newangle::SIZES)?,
        ray_floor: raycast::RayFloor::default(),
    };
    results.ray_floor = raycast::run(&ctx, &raycast::SIZES, results.peers.as_ref())?;
    ctx.say("plots and markdown");
    let mut files = document::plots(&results, &assets)?;
    files.extend(results.cued.pictures.iter().map(|p| p.file.clone()));
    let data_path = assets.join("data.json");
    let data = serde_json::json!({
        "machine": machine,
        "options": {"quick": opts.quick, "max_size": opts.max_size, "command": opts.command},
        "tradeoff": results.tradeoff,
        "scaling": results.scaling,
        "stability": results.stability,
        "speed": results.speed,
        "peers": results.peers,
        "fuzz": results.fuzz,
        "aliasing": results.aliasing,
        "python": results.python,
        "cued": results.cued,
        "new_angles": results.new_angles,
        "ray_floor": results.ray_floor,
    });
    write(
        &data_path,
        &serde_json::to_string_pretty(&data).unwrap_or_default(),
    )?;
    let total_s = ctx.start.elapsed().as_secs_f64();
    let doc = document::markdown(&results, &machine, opts, total_s, &files);
    write(&opts.out, &doc.text)?;
    let mut all = files;
    all.push(data_path);
    Ok(ReportSummary {
        out: opts.out.clone(),
        files: all,
        total_s,
        headlines: doc.headlines,
        failures: results
            .stability
            .iter()
            .filter(|r| !r.pass)
            .map(|r| r.case.clone())
            .collect(),
    })
}

/// Writes atomically ([`ffp_io::OutputFile`]): a failed run leaves the previous report whole.
fn write(path: &Path, text: &str) -> Result<()> {
    Ok(ffp_io::write_file(path, text.as_bytes())?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_that_cannot_be_written_is_refused_before_the_runs() {
        let dir = std::env::temp_dir().join(format!("ffp-report-refuse-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("REPORT.md")).unwrap();
        let steps = std::cell::Cell::new(0);
        let err = run(&ReportOptions::quick(dir.join("REPORT.md")), &|_| {
            steps.set(steps.get() + 1);
        })
        .unwrap_err();
        assert!(matches!(err, ReportError::Output(_)), "{err}");
        assert!(err.to_string().contains("is a folder"), "{err}");
        // Every section reports its steps: the refusal came before the first.
        assert_eq!(steps.get(), 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
