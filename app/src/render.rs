//! `ffp render` and `ffp cine`: the command line's options turned into the library's
//! [`MethodRequest`] and [`View`]. The mapping from options to a method, preparing, rendering and
//! the `--json` accounts are the library's ([`ffp_engine::request`], [`ffp_engine::json`]), the
//! very code the workstation and the Python package run.

use anyhow::{Context, Result};

use ffp_core::{Angles, ImageLattice, Rotation, Volume};
use ffp_engine::ct::CtGuess;
use ffp_engine::request::{FfpKernel, Interp, MethodName, SlabMode};
use ffp_engine::{Control, HuDecision, Method, MethodRequest, Renderer, Spelling, View};
use ffp_fourier::Cue;

use crate::cli::{self, MethodArgs, ViewArgs};
use crate::input::progress_bar;
use crate::parse;

/// The library's request of the command line's method options.
pub fn request(args: &MethodArgs) -> Result<MethodRequest> {
    let memory = match &args.memory {
        Some(t) => Some(
            ffp_core::memory::parse_bytes(t)
                .with_context(|| format!("--memory '{t}' is not a byte count"))?,
        ),
        None => None,
    };
    Ok(MethodRequest {
        method: match args.method {
            cli::Method::Ffp => MethodName::Ffp,
            cli::Method::Sum => MethodName::Sum,
            cli::Method::Mip => MethodName::Mip,
            cli::Method::Minip => MethodName::Minip,
            cli::Method::Mean => MethodName::Mean,
            cli::Method::Mpr => MethodName::Mpr,
        },
        tol: args.tol,
        kernel: args.kernel.map(|k| match k {
            cli::FfpKernel::Es => FfpKernel::Es,
            cli::FfpKernel::Kb => FfpKernel::Kb,
            cli::FfpKernel::Linear => FfpKernel::Linear,
            cli::FfpKernel::Cubic => FfpKernel::Cubic,
            cli::FfpKernel::Paper => FfpKernel::Paper,
        }),
        width: args.width,
        oversample: args.oversample,
        no_deapodize: args.no_deapodize,
        no_crop: args.no_crop,
        threshold: args.threshold,
        background: args.background,
        hu: args.hu,
        no_hu: args.no_hu,
        memory,
        interp: match args.interp {
            cli::Interp::Nearest => Interp::Nearest,
            cli::Interp::Linear => Interp::Linear,
            cli::Interp::Cubic => Interp::Cubic,
        },
        slab: args.slab,
        slab_mode: match args.slab_mode {
            cli::SlabMode::Sum => SlabMode::Sum,
            cli::SlabMode::Mip => SlabMode::Mip,
            cli::SlabMode::Minip => SlabMode::Minip,
            cli::SlabMode::Mean => SlabMode::Mean,
        },
        ray_step: args.ray_step,
        band_limit: args.band_limit,
        no_skip: args.no_skip,
        depth_cue: args.depth_cue,
        light: args
            .light
            .as_deref()
            .map(|l| parse::triple(l, "--light"))
            .transpose()?,
        shade: args.shade,
    })
}

/// The depth cue and light of the command line's views of `volume`.
pub fn cue(args: &MethodArgs, volume: &Volume<f32>) -> Result<Cue> {
    Ok(request(args)?.cue(volume.spacing().min_mm(), Spelling::Cli)?)
}

/// Prepares the renderer of the command line's method for `volume`, with a progress bar: the
/// Hounsfield mapping on for a CT (`ct`) and a transparent method unless `--no-hu`, said on
/// standard error when the default turned it on.
pub fn prepare(
    volume: std::sync::Arc<Volume<f32>>,
    args: &MethodArgs,
    view: &ViewArgs,
    ct: &CtGuess,
) -> Result<(Renderer, HuDecision)> {
    let (request, hu) = request(args)?.for_volume(ct);
    let method: Method = request.method(view.depth, Spelling::Cli)?;
    if hu.on && !args.hu {
        eprintln!(
            "ffp: {}: Hounsfield units mapped to attenuation (--no-hu keeps them)",
            hu.why
        );
    }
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
    let renderer = Renderer::prepare_request(
        volume,
        &request,
        view.depth,
        Spelling::Cli,
        &limits,
        &control,
    );
    bar.finish_and_clear();
    Ok((renderer?, hu))
}

/// An anatomical view of the command line (`--view`): the view, how the volume lies in the
/// patient (after [`ffp_engine::Loaded::to_ras`]) and its rotation.
pub struct Anatomical {
    /// The side of the patient the viewer is at.
    pub view: ffp_engine::AnatomicalView,
    /// The volume's patient frame, now in RAS+ order.
    pub anatomy: ffp_engine::Anatomy,
    /// The view's rotation in the (reordered) volume's array frame.
    pub rotation: Rotation,
}

/// The anatomical view of `--view`, if given: puts `input`'s volume in RAS+ order first (the
/// same anatomy, however stored, gives the same picture); a source without orientation keeps its
/// array axes as RAS+, said on standard error.
pub fn anatomical(input: &mut ffp_engine::Loaded, view: &ViewArgs) -> Result<Option<Anatomical>> {
    let Some(side) = view.anatomical else {
        return Ok(None);
    };
    let anatomy = input
        .to_ras(&crate::input::limits()?)
        .with_context(|| format!("--view {}", side.name()))?;
    if anatomy.assumed {
        eprintln!(
            "ffp: {} has no patient orientation: --view {} takes its array axes as RAS+",
            input.source.label(),
            side.name()
        );
    }
    let rotation = anatomy
        .rotation(side)
        .with_context(|| format!("--view {}", side.name()))?;
    Ok(Some(Anatomical {
        view: side,
        anatomy,
        rotation,
    }))
}

/// The start rotation and its angles: the anatomical view's, or `--rot`'s.
pub fn start(view: &ViewArgs, anatomical: Option<&Anatomical>) -> Result<(Rotation, Angles)> {
    Ok(match anatomical {
        Some(a) => (a.rotation, ffp_core::geometry::angles_of(&a.rotation)),
        None => {
            let angles = angles(view)?;
            (Rotation::from_angles(angles), angles)
        }
    })
}

/// The start angles of the command line.
pub fn angles(view: &ViewArgs) -> Result<Angles> {
    let [a, b, c] = parse::triple(&view.rot, "--rot")?;
    Ok(Angles::new(a, b, c)?)
}

/// The lattice of views at `rotations` from `--size` and `--pixel` ([`ffp_engine::lattice_for`]).
pub fn lattice(
    volume: &Volume<f32>,
    rotations: &[Rotation],
    view: &ViewArgs,
) -> Result<ImageLattice> {
    let pixel = view.pixel.as_deref().map(parse::pixel).transpose()?;
    let size = view.size.as_deref().map(parse::image_size).transpose()?;
    Ok(ffp_engine::lattice_for(volume, rotations, size, pixel)?)
}

/// The library view of the command line's geometry, at its depth, with its cue.
pub fn view_of(rotation: Rotation, lattice: ImageLattice, view: &ViewArgs, cue: Cue) -> View {
    View::new(rotation, lattice)
        .at_depth(view.depth)
        .with_cue(cue)
}
