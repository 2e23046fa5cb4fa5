//! Writing images and stacks with the picture options of the command line.

use std::path::Path;

use anyhow::Result;

use ffp_io::{ImageF32, ImageWriteOptions, PngDepth, Window, WindowChoice, WriteSummary};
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
