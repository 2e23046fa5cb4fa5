//! Writing images and stacks with the picture options of the command line.

use std::path::Path;

use anyhow::Result;

use ffp_io::{
    ImageF32, ImageWriteOptions, OutputKind, OutputShape, PngDepth, Window, WindowChoice,
    WriteSummary,
};
use ffp_view::display::LutKind;

use crate::cli::{LutArg, PictureArgs};
use crate::parse;

/// Picture options from the command line.
pub fn picture_options(args: &PictureArgs, frame_delay_ms: u32) -> Result<ImageWriteOptions> {
    let window = if let Some(w) = &args.window {
        let [c, width] = parse::pair(w, "--window")?;
        if width <= 0.0 {
            anyhow::bail!("--window '{w}': the width must be positive");
        }
        if !((c - 0.5 * width).is_finite() && (c + 0.5 * width).is_finite()) {
            anyhow::bail!("--window '{w}': the window's ends CENTER -+ WIDTH/2 must be finite");
        }
        // The centre and width as given: `from_range` would add the two ends, which overflows
        // for a centre and width near 1e308.
        WindowChoice::Fixed(Window { center: c, width })
    } else if let Some(p) = &args.percentiles {
        let [lo, hi] = parse::pair(p, "--percentiles")?;
        if !(0.0..=100.0).contains(&lo) || !(0.0..=100.0).contains(&hi) || lo >= hi {
            anyhow::bail!("--percentiles '{p}' must be LO,HI with 0 <= LO < HI <= 100");
        }
        WindowChoice::Percentiles(lo, hi)
    } else {
        WindowChoice::Auto
    };
    // The workstation's tables, so that a picture from the command line looks like the window.
    let lut = match args.lut {
        LutArg::Gray => LutKind::Gray,
        LutArg::LogLinear => LutKind::LogLinear,
        LutArg::Hot => LutKind::Hot,
    }
    .to_io();
    Ok(ImageWriteOptions {
        window,
        lut,
        png_depth: if args.png16 {
            PngDepth::Sixteen
        } else {
            PngDepth::Eight
        },
        frame_delay_ms,
        limits: crate::input::limits()?,
    })
}

/// Writes one image.
pub fn write_image(
    path: &Path,
    size: [usize; 2],
    data: Vec<f32>,
    opts: &ImageWriteOptions,
) -> Result<WriteSummary> {
    let image = ImageF32::new(size, data)
        .ok_or_else(|| anyhow::anyhow!("internal: image size mismatch"))?;
    Ok(ffp_io::write_image(path, &image, opts)?)
}

/// Refuses, before anything is loaded or rendered, an output the writer would refuse at the end:
/// an extension of no format of `kind`, a folder that does not exist or cannot be written, a
/// target that is a folder.
pub fn check_path(path: &Path, kind: OutputKind) -> Result<()> {
    Ok(ffp_io::check_output_path(path, kind)?)
}

/// Refuses, before rendering, an image that cannot be written: what its format holds, the free
/// space for the file, the memory of its pixels and their encoding.
pub fn check_image(path: &Path, size: [usize; 2], opts: &ImageWriteOptions) -> Result<()> {
    let shape = OutputShape::Image(size);
    check_sized(path, shape, (size, 1), opts, "the image and its writing")
}

/// Refuses, before rendering the first frame, a cine that cannot be written: what its format
/// holds, the free space for the file (`.npy`, TIFF), and the memory of every frame with what the
/// writer needs besides (the frames are kept until all are rendered: a GIF shares one window).
pub fn check_cine(
    path: &Path,
    size: [usize; 2],
    frames: usize,
    opts: &ImageWriteOptions,
) -> Result<()> {
    let shape = OutputShape::Stack { size, frames };
    check_sized(
        path,
        shape,
        (size, frames),
        opts,
        "the cine frames and their writing",
    )
}

/// Refuses, before a phantom is generated, a volume file that cannot be written (NIfTI-1's
/// dimension limit, the free space).
pub fn check_volume(path: &Path, dims: [usize; 3]) -> Result<()> {
    ffp_io::check_output(
        path,
        OutputShape::Volume(dims),
        &ImageWriteOptions::default(),
    )?;
    Ok(())
}

/// [`ffp_io::check_output`], then the memory of `frames` images of `size` and the writer's.
fn check_sized(
    path: &Path,
    shape: OutputShape,
    (size, frames): ([usize; 2], usize),
    opts: &ImageWriteOptions,
    what: &str,
) -> Result<()> {
    let plan = ffp_io::check_output(path, shape, opts)?;
    let pixels = ffp_core::memory::bytes_for::<f32>(size[0].saturating_mul(size[1]));
    let needed = pixels
        .saturating_mul(frames as u64)
        .saturating_add(plan.writer_bytes);
    opts.limits.check(what, needed)?;
    Ok(())
}
