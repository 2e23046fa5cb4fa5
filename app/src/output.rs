//! Writing images and stacks with the picture options of the command line.

use std::path::Path;

use anyhow::Result;

use ffp_io::{ImageF32, ImageWriteOptions, Lut, PngDepth, Window, WindowChoice, WriteSummary};

use crate::cli::{LutArg, PictureArgs};
use crate::parse;

/// The seed paper's log-plus-linear display table: half logarithmic (to show faint structure next
/// to bright), half linear, `0.5 ln(1 + 99 t) / ln(100) + 0.5 t`.
#[must_use]
pub fn log_linear(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    0.5 * (1.0 + 99.0 * t).ln() / 100f64.ln() + 0.5 * t
}

/// A black-red-yellow-white heat map.
#[must_use]
#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
pub fn hot(t: f64) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0) * 3.0;
    let c = |x: f64| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    [c(t), c(t - 1.0), c(t - 2.0)]
}

/// Picture options from the command line.
pub fn picture_options(args: &PictureArgs, frame_delay_ms: u32) -> Result<ImageWriteOptions> {
    let window = if let Some(w) = &args.window {
        let [c, width] = parse::pair(w, "--window")?;
        if width <= 0.0 {
            anyhow::bail!("--window '{w}': the width must be positive");
        }
        WindowChoice::Fixed(Window::from_range(c - 0.5 * width, c + 0.5 * width))
    } else if let Some(p) = &args.percentiles {
        let [lo, hi] = parse::pair(p, "--percentiles")?;
        if !(0.0..=100.0).contains(&lo) || !(0.0..=100.0).contains(&hi) || lo >= hi {
            anyhow::bail!("--percentiles '{p}' must be LO,HI with 0 <= LO < HI <= 100");
        }
        WindowChoice::Percentiles(lo, hi)
    } else {
        WindowChoice::Auto
    };
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let lut = match args.lut {
        LutArg::Gray => Lut::Gray,
        LutArg::LogLinear => Lut::rgb(|t| {
            let g = (log_linear(t) * 255.0).round() as u8;
            [g, g, g]
        }),
        LutArg::Hot => Lut::rgb(hot),
    };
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_linear_is_monotone_from_0_to_1() {
        assert!(log_linear(0.0).abs() < 1e-12);
        assert!((log_linear(1.0) - 1.0).abs() < 1e-12);
        let mut last = -1.0;
        for i in 0..=100 {
            let v = log_linear(f64::from(i) / 100.0);
            assert!(v > last);
            last = v;
        }
        assert!(log_linear(0.05) > 0.3, "faint values are lifted");
    }
}
