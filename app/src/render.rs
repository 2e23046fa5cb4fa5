//! `ffp render` and `ffp cine`: one renderer per method behind one interface, so that the cine, the
//! single view and the workstation share the same setup and reports.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};

use ffp_core::mpr::{Mpr, MprOptions};
use ffp_core::{Angles, ImageLattice, KernelSpec, Rotation, Volume};
use ffp_fourier::{Accuracy, KernelFamily, PrepareOptions, Preprocess, Projector, Spectrum};

use ffp_raycast::{
    Interpolation, RayCaster, RayMethod, RayOptions, RayStats, Sampling, SamplingOptions, Skipping,
    SlabOptions,
};

use crate::cli::{FfpKernel, Interp, Method, MethodArgs, SlabMode, ViewArgs};
use crate::input::progress_bar;
use crate::parse;

/// The one-time part of a renderer: what every view of the volume shares.
pub enum Prepared<'v> {
    /// An MPR slicer (options boxed: a gridding kernel carries its tap polynomials inline).
    Mpr(Mpr<'v>, Box<MprOptions>),
    /// A Fourier spectrum.
    Ffp(Box<Spectrum>),
    /// A ray caster for whole rays (and whether to band-limit its image to the pixels).
    Ray(RayCaster<'v>, RayOptions, bool),
    /// A ray caster for a thick slab (MPR with `--slab`).
    Slab(RayCaster<'v>, SlabOptions, SamplingOptions),
}

/// A renderer ready for views (borrows its [`Prepared`]).
pub enum Active<'p, 'v> {
    /// MPR.
    Mpr(&'p Mpr<'v>, &'p MprOptions),
    /// Fourier projection.
    Ffp(Box<Projector<'p>>),
    /// Ray casting (whole rays or a slab).
    Ray(&'p Prepared<'v>),
}

/// A rendered view and what it reports.
pub struct View {
    /// Pixels, row-major `M2 x M1`.
    pub image: Vec<f32>,
    /// Time of this view, ms.
    pub view_ms: f64,
    /// Method-specific facts for `--json`.
    pub details: Value,
}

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

/// Builds the one-time part of the renderer for `method`.
pub fn prepare<'v>(
    volume: &'v Volume<f32>,
    args: &MethodArgs,
    view: &ViewArgs,
) -> Result<(Prepared<'v>, f64, Value)> {
    let start = Instant::now();
    let ffp_only = args.tol.is_some()
        || args.kernel.is_some()
        || args.oversample.is_some()
        || args.threshold.is_some()
        || args.background.is_some()
        || args.hu
        || args.no_crop;
    if ffp_only && args.method != Method::Ffp {
        bail!(
            "--tol, --kernel, --oversample, --threshold, --background, --hu and --no-crop apply to --method ffp only"
        );
    }
    let ray_only = args.ray_step.is_some() || args.no_skip;
    let ray_method = matches!(
        args.method,
        Method::Sum | Method::Mip | Method::Minip | Method::Mean
    );
    if ray_only && !ray_method && args.slab.is_none() {
        bail!(
            "--ray-step and --no-skip apply to the ray caster (--method sum, mip, minip, mean, or mpr with --slab)"
        );
    }
    if args.band_limit && args.method != Method::Sum {
        bail!("--band-limit applies to --method sum (a transparent projection, as ffp's)");
    }
    if args.slab.is_some() && args.method != Method::Mpr {
        bail!("--slab applies to --method mpr");
    }
    match args.method {
        Method::Mpr if args.slab.is_some() => {
            let thickness_mm = args.slab.unwrap_or(0.0);
            let mode = match args.slab_mode {
                SlabMode::Sum => RayMethod::Sum,
                SlabMode::Mip => RayMethod::Mip,
                SlabMode::Minip => RayMethod::Minip,
                SlabMode::Mean => RayMethod::Mean,
            };
            let slab = SlabOptions {
                thickness_mm,
                depth_mm: view.depth,
                mode,
            };
            let sampling = sampling_options(args)?;
            let caster = RayCaster::new(volume)?;
            let details = json!({"slab_mm": thickness_mm, "slab_mode": mode.name(), "interp": args.interp_name()});
            Ok((
                Prepared::Slab(caster, slab, sampling),
                start.elapsed().as_secs_f64() * 1e3,
                details,
            ))
        }
        Method::Mpr => {
            let opts = MprOptions {
                depth_mm: view.depth,
                kernel: interp_kernel(args.interp),
            };
            let mpr = Mpr::new(volume);
            Ok((
                Prepared::Mpr(mpr, Box::new(opts)),
                start.elapsed().as_secs_f64() * 1e3,
                json!({"interp": opts.kernel.name()}),
            ))
        }
        Method::Ffp => {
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
            let options = PrepareOptions {
                accuracy: accuracy(args)?,
                preprocess: Preprocess {
                    threshold: args.threshold,
                    background: args.background,
                    hounsfield: args.hu,
                },
                crop_to_support: !args.no_crop,
                memory_budget,
            };
            let bar = progress_bar("spectrum");
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let spectrum = Spectrum::prepare(
                volume,
                &options,
                &|f| bar.set_position((f * 1000.0) as u64),
                &AtomicBool::new(false),
            );
            bar.finish_and_clear();
            let spectrum = spectrum?;
            let r = spectrum.report();
            let details = json!({
                "kernel": r.kernel,
                "kernel_width": r.width,
                "oversampling": r.sigma,
                "tolerance": r.tolerance,
                "predicted_error": spectrum.setting().predicted_error,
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
            });
            let prepare_ms = r.prepare_ms;
            Ok((Prepared::Ffp(Box::new(spectrum)), prepare_ms, details))
        }
        Method::Sum | Method::Mip | Method::Minip | Method::Mean => {
            if view.depth != 0.0 {
                bail!(
                    "--depth has no meaning for a whole-ray projection; use --method mpr --slab MM --depth T"
                );
            }
            let method = match args.method {
                Method::Sum => RayMethod::Sum,
                Method::Mip => RayMethod::Mip,
                Method::Minip => RayMethod::Minip,
                _ => RayMethod::Mean,
            };
            let options = RayOptions {
                method,
                sampling: sampling_options(args)?,
            };
            let caster = RayCaster::new(volume)?;
            let details = json!({
                "interp": args.interp_name(),
                "sampling": match options.sampling.sampling {
                    Sampling::Slices => "slices".to_owned(),
                    Sampling::StepMm(h) => format!("step {h} mm"),
                },
                "skipping": options.sampling.skipping == Skipping::Bricks,
                "band_limit": args.band_limit,
            });
            Ok((
                Prepared::Ray(caster, options, args.band_limit),
                start.elapsed().as_secs_f64() * 1e3,
                details,
            ))
        }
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

fn ray_details(stats: &RayStats) -> Value {
    json!({
        "rays": stats.rays,
        "rays_missed": stats.rays_missed,
        "samples": stats.samples,
        "samples_skipped": stats.samples_skipped,
        "skipped_fraction": stats.skipped_fraction(),
        "missed_fraction": stats.missed_fraction(),
    })
}

impl<'v> Prepared<'v> {
    /// A renderer for views.
    #[must_use]
    pub fn activate(&self) -> Active<'_, 'v> {
        match self {
            Self::Mpr(m, o) => Active::Mpr(m, o),
            Self::Ffp(s) => Active::Ffp(Box::new(Projector::new(s))),
            Self::Ray(..) | Self::Slab(..) => Active::Ray(self),
        }
    }
}

impl Active<'_, '_> {
    /// Renders one view.
    pub fn render(&mut self, rotation: &Rotation, lattice: &ImageLattice) -> Result<View> {
        let start = Instant::now();
        Ok(match self {
            Self::Ray(Prepared::Ray(caster, options, false)) => {
                let img = caster.render(rotation, lattice, options)?;
                View {
                    image: img.data,
                    view_ms: start.elapsed().as_secs_f64() * 1e3,
                    details: ray_details(&img.stats),
                }
            }
            Self::Ray(Prepared::Ray(caster, options, true)) => {
                let mut stats = RayStats::default();
                let (image, report) = ffp_fourier::bandlimit::band_limited(
                    caster.volume(),
                    rotation,
                    lattice,
                    |fine| -> Result<Vec<f32>> {
                        let img = caster.render(rotation, fine, options)?;
                        stats = img.stats;
                        Ok(img.data)
                    },
                )?;
                let mut details = ray_details(&stats);
                details["band_limit"] = json!({
                    "factor": report.factor,
                    "computed_size": report.computed_size,
                    "rendered_size": report.rendered_size,
                });
                View {
                    image,
                    view_ms: start.elapsed().as_secs_f64() * 1e3,
                    details,
                }
            }
            Self::Ray(Prepared::Slab(caster, slab, sampling)) => {
                let img = caster.render_slab(rotation, lattice, slab, sampling)?;
                View {
                    image: img.data,
                    view_ms: start.elapsed().as_secs_f64() * 1e3,
                    details: ray_details(&img.stats),
                }
            }
            Self::Ray(_) => bail!("internal: a ray renderer over a non-ray preparation"),
            Self::Mpr(m, o) => {
                let image = m.render(rotation, lattice, o)?;
                View {
                    image,
                    view_ms: start.elapsed().as_secs_f64() * 1e3,
                    details: json!({}),
                }
            }
            Self::Ffp(p) => {
                let (image, r) = p.render_image(rotation, lattice)?;
                View {
                    image,
                    view_ms: r.view_ms,
                    details: json!({
                        "computed_size": r.computed_size,
                        "plane_samples": r.plane_samples,
                        "mirrored_samples_skipped": r.mirrored_samples,
                        "taps_per_sample": r.taps_per_sample,
                        "extract_ms": r.extract_ms,
                        "fft_ms": r.fft_ms,
                    }),
                }
            }
        })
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
