//! The reports of a render as JSON: the objects the command line prints with `--json` and the
//! Python package returns as `Renderer.last_report`, built in one place so that their keys agree.

use serde_json::{Map, Value, json};

use ffp_core::{Angles, ImageLattice, Volume};
use ffp_fourier::Cue;
use ffp_raycast::{Interpolation, RayOptions, Sampling, Skipping};

use crate::{Method, PrepareDetails, Renderer, ViewDetails, ViewReport};

/// `min`, `max` (of the finite pixels), `sum` (f64) and `nan_count` of an image.
#[must_use]
pub fn image_stats(image: &[f32]) -> Value {
    let (mut lo, mut hi, mut sum, mut nan) = (f32::INFINITY, f32::NEG_INFINITY, 0.0f64, 0usize);
    for &x in image {
        if x.is_nan() {
            nan += 1;
        } else {
            lo = lo.min(x);
            hi = hi.max(x);
            sum += f64::from(x);
        }
    }
    json!({"min": lo, "max": hi, "sum": sum, "nan_count": nan})
}

/// `rot` (degrees), `size` and `pixel_mm` of a view's geometry.
#[must_use]
pub fn geometry(angles: Option<Angles>, lattice: &ImageLattice) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert(
        "rot".into(),
        angles.map_or(Value::Null, |a| json!(a.to_array())),
    );
    m.insert("size".into(), json!(lattice.size()));
    m.insert("pixel_mm".into(), json!(lattice.pixel_mm()));
    m
}

/// `dims` and `spacing` of the volume.
#[must_use]
pub fn volume(volume: &Volume<f32>) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("dims".into(), json!(volume.dims().get()));
    m.insert("spacing".into(), json!(volume.spacing().mm()));
    m
}

fn interp_name(interpolation: Interpolation) -> &'static str {
    match interpolation {
        Interpolation::Trilinear => "linear",
        Interpolation::Cubic => "cubic",
    }
}

/// What preparation did (the `prepare` object): the spectrum's kernel, crop and bytes for
/// Fourier projection; interpolation, sampling and skipping for the ray caster; the kernel of
/// MPR.
#[must_use]
pub fn prepare(renderer: &Renderer) -> Value {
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
                thickness_mm,
                mode,
                sampling,
            },
        ) => json!({
            "slab_mm": thickness_mm,
            "slab_mode": mode.name(),
            "interp": interp_name(sampling.interpolation),
        }),
        (_, m @ (Method::Ray(RayOptions { sampling, .. }) | Method::SumBandLimited(sampling))) => {
            json!({
                "interp": interp_name(sampling.interpolation),
                "sampling": match sampling.sampling {
                    Sampling::Slices => "slices".to_owned(),
                    Sampling::StepMm(h) => format!("step {h} mm"),
                },
                "skipping": sampling.skipping == Skipping::Bricks,
                "band_limit": matches!(m, Method::SumBandLimited(_)),
            })
        }
        (_, Method::Ffp(_)) => json!({}),
    }
}

/// What one view computed and skipped (the `view` object).
#[must_use]
pub fn view(report: &ViewReport) -> Value {
    match &report.details {
        ViewDetails::Ffp(r) => json!({
            "computed_size": r.computed_size,
            "plane_samples": r.plane_samples,
            "mirrored_samples_skipped": r.mirrored_samples,
            "taps_per_sample": r.taps_per_sample,
            "extract_ms": r.extract_ms,
            "fft_ms": r.fft_ms,
            "reorder_ms": r.reorder_ms,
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

/// The account of one rendered view, as `ffp render --json` prints it (without the output
/// file and the picture's window, which only the command line has): `method`, `input`, `dims`,
/// `spacing`, `prepare_ms`, `view_ms`, `image`, `prepare`, `view`, `rot`, `size`, `pixel_mm`,
/// and `depth_mm` for MPR and slabs.
#[must_use]
pub fn render(
    renderer: &Renderer,
    method_name: &str,
    input: &str,
    angles: Option<Angles>,
    depth_mm: f64,
    image: &crate::Image,
) -> Map<String, Value> {
    let mut m = view_account(
        renderer,
        method_name,
        input,
        angles,
        depth_mm,
        &image.lattice,
        &image.report,
    );
    m.insert("image".into(), image_stats(&image.data));
    m
}

/// [`render`]'s account but `image` (the pixels' statistics), for a caller that computes those
/// only when asked (the Python package, whose images go to NumPy without a copy).
#[must_use]
pub fn view_account(
    renderer: &Renderer,
    method_name: &str,
    input: &str,
    angles: Option<Angles>,
    depth_mm: f64,
    lattice: &ImageLattice,
    report: &ViewReport,
) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("method".into(), json!(method_name));
    m.insert("input".into(), json!(input));
    m.extend(volume(renderer.volume()));
    m.insert(
        "prepare_ms".into(),
        json!(renderer.prepare_report().prepare_ms),
    );
    m.insert("view_ms".into(), json!(report.view_ms));
    m.insert("prepare".into(), prepare(renderer));
    m.insert("view".into(), view(report));
    m.insert("cue".into(), cue(&report.cue));
    m.extend(geometry(angles, lattice));
    if renderer.method().has_depth() {
        m.insert("depth_mm".into(), json!(depth_mm));
    }
    m
}

/// The account of a stack of views, as `ffp cine --json` prints it (without the output file
/// and the turntable's axis and step): `method`, `input`, `dims`, `spacing`, `frames`,
/// `prepare_ms`, `view_ms` (the mean), `view_ms_each`, `prepare`, `rot` (the first view's),
/// `size`, `pixel_mm`, and the views' `cue`.
#[must_use]
pub fn stack(
    renderer: &Renderer,
    method_name: &str,
    input: &str,
    first_angles: Option<Angles>,
    lattice: &ImageLattice,
    view_ms_each: &[f64],
    view_cue: &Cue,
) -> Map<String, Value> {
    let mean = view_ms_each.iter().sum::<f64>() / view_ms_each.len().max(1) as f64;
    let mut m = Map::new();
    m.insert("method".into(), json!(method_name));
    m.insert("input".into(), json!(input));
    m.extend(volume(renderer.volume()));
    m.insert("frames".into(), json!(view_ms_each.len()));
    m.insert(
        "prepare_ms".into(),
        json!(renderer.prepare_report().prepare_ms),
    );
    m.insert("view_ms".into(), json!(mean));
    m.insert("view_ms_each".into(), json!(view_ms_each));
    m.insert("prepare".into(), prepare(renderer));
    m.insert("cue".into(), cue(view_cue));
    m.extend(geometry(first_angles, lattice));
    m
}

/// The depth cue and light of a view: `{"depth_cue": C, "light": null}` or with
/// `"light": {"direction": [l1, l2, l3], "shade_mm": S}` (the direction normalized).
#[must_use]
pub fn cue(c: &Cue) -> Value {
    json!({
        "depth_cue": c.depth_cue,
        "light": c.light.map(|l| json!({"direction": l.direction, "shade_mm": l.strength})),
    })
}
