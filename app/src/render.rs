//! `ffp render` and `ffp cine`: the command line's options turned into the library's [`Method`]
//! and [`View`], and the library's reports turned into `--json`. Preparing and rendering are the
//! library's ([`ffp_engine::Renderer`]), the very code the workstation runs.

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};

use ffp_core::{Angles, ImageLattice, KernelSpec, Rotation, Volume};
use ffp_engine::{Control, Method, PrepareDetails, Renderer, View, ViewDetails, ViewReport};
use ffp_fourier::{Accuracy, KernelFamily, PrepareOptions, Preprocess};
use ffp_raycast::{Interpolation, RayMethod, RayOptions, Sampling, SamplingOptions, Skipping};

use crate::cli::{FfpKernel, Interp, Method as MethodArg, MethodArgs, SlabMode, ViewArgs};
use crate::input::progress_bar;
use crate::parse;

/// The image-space kernel of `--interp`.
#[must_use]
pub fn interp_kernel(interp: Interp) -> KernelSpec {
    match interp {
        Interp::Nearest => KernelSpec::Nearest,
        Interp::Linear => KernelSpec::Linear,
        Interp::Cubic => KernelSpec::Cubic,
    }
}

/// The Fourier projector's accuracy request from the command line: `--tol` alone picks everything;
/// `--kernel` (with `--width`, `--oversample`, `--no-deapodize`) fixes the setting; `--oversample`
/// alone keeps the tolerance's exponential-of-semicircle kernel, as wide as the calibration table
/// says that oversampling needs for the tolerance.
pub fn accuracy(args: &MethodArgs) -> Result<Accuracy> {
    let tol = args.tol.unwrap_or(1e-3);
    let Some(kernel) = args.kernel else {
        if args.width.is_some() || args.no_deapodize {
            bail!("--width and --no-deapodize go with --kernel (es, kb, linear, cubic)");
        }
        return Ok(match args.oversample {
            None => Accuracy::Tolerance(tol),
            Some(sigma) => Accuracy::Manual {
                family: KernelFamily::ExpSemicircle,
                width: Some(ffp_fourier::accuracy::width_for(tol, sigma).map_or(6, |(w, _)| w)),
                sigma,
                deapodize: true,
            },
        });
    };
    if args.tol.is_some() {
        bail!("--tol picks the kernel itself; give either --tol or --kernel");
    }
    let family = match kernel {
        FfpKernel::Paper => {
            if args.width.is_some() || args.oversample.is_some() || args.no_deapodize {
                bail!(
                    "--kernel paper is the 1992 method exactly: no --width, --oversample or --no-deapodize"
                );
            }
            return Ok(Accuracy::Paper);
        }
        FfpKernel::Es => KernelFamily::ExpSemicircle,
        FfpKernel::Kb => KernelFamily::KaiserBessel,
        FfpKernel::Linear => KernelFamily::Linear,
        FfpKernel::Cubic => KernelFamily::Cubic,
    };
    Ok(Accuracy::Manual {
        family,
        width: args.width,
        sigma: args.oversample.unwrap_or(2.0),
        deapodize: !args.no_deapodize,
    })
}

/// The library method of the command line's options, after refusing options that do not
/// apply to the method chosen.
pub fn method(args: &MethodArgs, view: &ViewArgs) -> Result<Method> {
    let ffp_only = args.tol.is_some()
        || args.kernel.is_some()
        || args.oversample.is_some()
        || args.threshold.is_some()
        || args.background.is_some()
        || args.hu
        || args.no_crop;
    if ffp_only && args.method != MethodArg::Ffp {
        bail!(
            "--tol, --kernel, --oversample, --threshold, --background, --hu and --no-crop apply to --method ffp only"
        );
    }
    let ray_only = args.ray_step.is_some() || args.no_skip;
    let ray_method = matches!(
        args.method,
        MethodArg::Sum | MethodArg::Mip | MethodArg::Minip | MethodArg::Mean
    );
    if ray_only && !ray_method && args.slab.is_none() {
        bail!(
            "--ray-step and --no-skip apply to the ray caster (--method sum, mip, minip, mean, or mpr with --slab)"
        );
    }
    if args.band_limit && args.method != MethodArg::Sum {
        bail!("--band-limit applies to --method sum (a transparent projection, as ffp's)");
    }
    if args.slab.is_some() && args.method != MethodArg::Mpr {
        bail!("--slab applies to --method mpr");
    }
    Ok(match args.method {
        MethodArg::Mpr => match args.slab {
            Some(thickness_mm) => Method::Slab {
                thickness_mm,
                mode: match args.slab_mode {
                    SlabMode::Sum => RayMethod::Sum,
                    SlabMode::Mip => RayMethod::Mip,
                    SlabMode::Minip => RayMethod::Minip,
                    SlabMode::Mean => RayMethod::Mean,
                },
                sampling: sampling_options(args)?,
            },
            None => Method::Mpr(interp_kernel(args.interp)),
        },
        MethodArg::Ffp => {
            if view.depth != 0.0 {
                bail!("--depth has no meaning for a transparent projection (--method ffp)");
            }
            let memory_budget = match &args.memory {
                Some(t) => Some(
                    ffp_core::memory::parse_bytes(t)
                        .with_context(|| format!("--memory '{t}' is not a byte count"))?,
                ),
                None => None,
            };
            Method::Ffp(PrepareOptions {
                accuracy: accuracy(args)?,
                preprocess: Preprocess {
                    threshold: args.threshold,
                    background: args.background,
                    hounsfield: args.hu,
                },
                crop_to_support: !args.no_crop,
                memory_budget,
                ..PrepareOptions::default()
            })
        }
        MethodArg::Sum | MethodArg::Mip | MethodArg::Minip | MethodArg::Mean => {
            if view.depth != 0.0 {
                bail!(
                    "--depth has no meaning for a whole-ray projection; use --method mpr --slab MM --depth T"
                );
            }
            let method = match args.method {
                MethodArg::Sum => RayMethod::Sum,
                MethodArg::Mip => RayMethod::Mip,
                MethodArg::Minip => RayMethod::Minip,
                _ => RayMethod::Mean,
            };
            let sampling = sampling_options(args)?;
            if args.band_limit {
                Method::SumBandLimited(sampling)
            } else {
                Method::Ray(RayOptions { method, sampling })
            }
        }
    })
}

/// Prepares the renderer of the command line's method for `volume`, with a progress bar, and
/// its `--json` account.
pub fn prepare(
    volume: std::sync::Arc<Volume<f32>>,
    args: &MethodArgs,
    view: &ViewArgs,
) -> Result<(Renderer, Value)> {
    let method = method(args, view)?;
    let limits = crate::input::limits()?;
    let bar = progress_bar(if matches!(method, Method::Ffp(_)) {
        "spectrum"
    } else {
        "preparing"
    });
    let control = Control::with_progress({
        let bar = bar.clone();
        move |f| bar.set_position((f * 1000.0) as u64)
    });
    let renderer = Renderer::prepare(volume, method, &limits, &control);
    bar.finish_and_clear();
    let renderer = renderer?;
    let details = prepare_json(&renderer, args);
    Ok((renderer, details))
}

fn prepare_json(renderer: &Renderer, args: &MethodArgs) -> Value {
    match (&renderer.prepare_report().details, renderer.method()) {
        (
            PrepareDetails::Ffp {
                report: r,
                predicted_error,
            },
            _,
        ) => json!({
            "kernel": r.kernel,
            "kernel_width": r.width,
            "oversampling": r.sigma,
            "tolerance": r.tolerance,
            "predicted_error": predicted_error,
            "deapodize": r.deapodize,
            "crop": {"lo": r.crop.lo, "size": r.crop.size},
            "voxels_skipped": r.voxels_skipped,
            "padded": r.padded,
            "spectrum_stored": r.stored,
            "spectrum_bytes": r.spectrum_bytes,
            "full_spectrum_bytes": r.full_spectrum_bytes,
            "spectrum_bytes_saved": r.full_spectrum_bytes.saturating_sub(r.spectrum_bytes),
            "row_ffts_run": r.ffts.iter().map(|c| c.run).sum::<u64>(),
            "row_ffts_skipped": r.ffts.iter().map(|c| c.skipped).sum::<u64>(),
        }),
        (_, Method::Mpr(kernel)) => json!({"interp": kernel.name()}),
        (
            _,
            Method::Slab {
                thickness_mm, mode, ..
            },
        ) => {
            json!({"slab_mm": thickness_mm, "slab_mode": mode.name(), "interp": args.interp_name()})
        }
        (_, Method::Ray(RayOptions { sampling, .. }) | Method::SumBandLimited(sampling)) => {
            json!({
                "interp": args.interp_name(),
                "sampling": match sampling.sampling {
                    Sampling::Slices => "slices".to_owned(),
                    Sampling::StepMm(h) => format!("step {h} mm"),
                },
                "skipping": sampling.skipping == Skipping::Bricks,
                "band_limit": args.band_limit,
            })
        }
        (_, Method::Ffp(_)) => json!({}),
    }
}

/// The ray caster's sampling options from the command line.
fn sampling_options(args: &MethodArgs) -> Result<SamplingOptions> {
    let interpolation = match args.interp {
        Interp::Linear => Interpolation::Trilinear,
        Interp::Cubic => Interpolation::Cubic,
        Interp::Nearest => {
            bail!("the ray caster interpolates linearly or cubically, not by nearest neighbour")
        }
    };
    let sampling = match args.ray_step {
        None => Sampling::Slices,
        Some(h) if h.is_finite() && h > 0.0 => Sampling::StepMm(h),
        Some(h) => bail!("--ray-step {h} must be a positive number of mm"),
    };
    let skipping = if args.no_skip {
        Skipping::Off
    } else {
        Skipping::Bricks
    };
    Ok(SamplingOptions {
        sampling,
        interpolation,
        skipping,
    })
}

/// A view's `--json` account: what it computed and skipped.
pub fn view_json(report: &ViewReport) -> Value {
    match &report.details {
        ViewDetails::Ffp(r) => json!({
            "computed_size": r.computed_size,
            "plane_samples": r.plane_samples,
            "mirrored_samples_skipped": r.mirrored_samples,
            "taps_per_sample": r.taps_per_sample,
            "extract_ms": r.extract_ms,
            "fft_ms": r.fft_ms,
        }),
        ViewDetails::Rays { stats, band_limit } => {
            let mut v = json!({
                "rays": stats.rays,
                "rays_missed": stats.rays_missed,
                "samples": stats.samples,
                "samples_skipped": stats.samples_skipped,
                "skipped_fraction": stats.skipped_fraction(),
                "missed_fraction": stats.missed_fraction(),
            });
            if let Some(b) = band_limit {
                v["band_limit"] = json!({
                    "factor": b.factor,
                    "computed_size": b.computed_size,
                    "rendered_size": b.rendered_size,
                });
            }
            v
        }
        ViewDetails::Mpr => json!({}),
    }
}

impl MethodArgs {
    fn interp_name(&self) -> &'static str {
        match self.interp {
            Interp::Nearest => "nearest",
            Interp::Linear => "linear",
            Interp::Cubic => "cubic",
        }
    }
}

/// The rotation and lattice of the command line.
pub fn geometry(volume: &Volume<f32>, view: &ViewArgs) -> Result<(Angles, Rotation, ImageLattice)> {
    let [a, b, c] = parse::triple(&view.rot, "--rot")?;
    let angles = Angles::new(a, b, c)?;
    let rotation = Rotation::from_angles(angles);
    let pixel = view.pixel.as_deref().map(parse::pixel).transpose()?;
    let lattice = match view.size.as_deref() {
        Some(s) => {
            let size = parse::image_size(s)?;
            ImageLattice::new(size, pixel.unwrap_or([volume.spacing().min_mm(); 2]))?
        }
        None => ImageLattice::covering(volume, &rotation, pixel)?,
    };
    Ok((angles, rotation, lattice))
}

/// The library view of the command line's geometry, at its depth.
pub fn view_of(rotation: Rotation, lattice: ImageLattice, view: &ViewArgs) -> View {
    View::new(rotation, lattice).at_depth(view.depth)
}
