//! Pictures for people: 8- and 16-bit PNG and animated GIF, after window/level and a LUT.

use ffp_core::Limits;
use std::borrow::Cow;
use std::path::Path;

use image::{ExtendedColorType, ImageEncoder, codecs::png::PngEncoder};

use crate::image::{ImageF32, check_size_fits, check_stack};
use crate::output::OutputFile;
use crate::window::{Lut, Window, WindowChoice, to_u8, to_u16};
use crate::{IoError, Result};

/// Bit depth of a PNG picture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PngDepth {
    /// 8 bits per channel.
    #[default]
    Eight,
    /// 16 bits per channel (gray only).
    Sixteen,
}

/// How float pixels become pictures. The float formats (`.npy`, `.tiff`) ignore these.
#[derive(Debug, Clone)]
pub struct ImageWriteOptions {
    /// Window/level (default: [`WindowChoice::Auto`], min..max of the finite values).
    pub window: WindowChoice,
    /// Look-up table after the window (default: linear gray).
    pub lut: Lut,
    /// PNG bit depth (default 8).
    pub png_depth: PngDepth,
    /// Delay between GIF frames in milliseconds (default 100, i.e. 10 frames a second); GIF
    /// stores hundredths of a second, so this is rounded to 10 ms.
    pub frame_delay_ms: u32,
    /// The memory budget of the writer's own buffers (default: [`Limits::system`]).
    pub limits: Limits,
}

impl Default for ImageWriteOptions {
    fn default() -> Self {
        Self {
            window: WindowChoice::Auto,
            lut: Lut::Gray,
            png_depth: PngDepth::Eight,
            frame_delay_ms: 100,
            limits: Limits::system(),
        }
    }
}

/// What a writer did with the pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriteSummary {
    /// NaN (missing) pixels over all frames: black in pictures, NaN in float files.
    pub nan_count: usize,
    /// The window applied, for pictures (`None` for float files, which keep the values).
    pub window: Option<Window>,
}

/// Resolves the window over all frames together, so the frames of a cine share one.
pub(crate) fn resolve_window(
    path: &Path,
    choice: &WindowChoice,
    frames: &[&ImageF32],
    limits: &Limits,
) -> Result<Window> {
    let window = match (choice, frames) {
        (_, [one]) => choice.resolve(one.data()),
        (WindowChoice::Auto, _) => {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for f in frames {
                let w = Window::auto(f.data());
                if f.data().iter().any(|v| v.is_finite()) {
                    lo = lo.min(w.center - 0.5 * w.width);
                    hi = hi.max(w.center + 0.5 * w.width);
                }
            }
            if lo > hi {
                Window::from_range(0.0, 0.0)
            } else {
                Window::from_range(lo, hi)
            }
        }
        (WindowChoice::Fixed(w), _) => *w,
        (WindowChoice::Percentiles(lo, hi), _) => {
            // One copy of the finite values to select from (not of all values, then again of
            // the finite ones), its memory checked first.
            let finite = frames
                .iter()
                .map(|f| f.data().iter().filter(|v| v.is_finite()).count())
                .sum();
            let mut all = limits
                .alloc("the percentile window", finite, 0.0_f32)
                .map_err(|e| IoError::from_core_in_write(path, e))?;
            let values = frames
                .iter()
                .flat_map(|f| f.data().iter().copied())
                .filter(|v| v.is_finite());
            for (out, v) in all.iter_mut().zip(values) {
                *out = v;
            }
            Window::percentiles_of_finite(all, *lo, *hi)
        }
    };
    if window.is_valid() {
        Ok(window)
    } else {
        Err(IoError::bad_argument(
            path,
            format!(
                "window center {:e} width {:e} must be finite with width >= 0",
                window.center, window.width
            ),
        ))
    }
}

/// Writes one image as PNG, row 0 at the top: 8- or 16-bit gray, or 8-bit RGB with a colour LUT;
/// atomically (see [`OutputFile`]).
///
/// # Errors
/// [`IoError::BadArgument`] for an invalid window or 16-bit with a colour LUT, [`IoError::Io`]
/// on write failure, [`IoError::Unsupported`] for sizes beyond `u32`.
pub fn write_png(path: &Path, image: &ImageF32, opts: &ImageWriteOptions) -> Result<WriteSummary> {
    check_size_fits(path, image.size(), u32::MAX as usize, "PNG")?;
    let window = resolve_window(path, &opts.window, &[image], &opts.limits)?;
    let mut nan_count = 0;
    let (bytes, color) = match (&opts.lut, opts.png_depth) {
        (Lut::Gray, PngDepth::Eight) => {
            let px = image
                .data()
                .iter()
                .map(|&x| {
                    window.unit(x).map_or_else(
                        || {
                            nan_count += 1;
                            0
                        },
                        to_u8,
                    )
                })
                .collect();
            (px, ExtendedColorType::L8)
        }
        (Lut::Gray, PngDepth::Sixteen) => {
            let mut px = Vec::with_capacity(2 * image.data().len());
            for &x in image.data() {
                let g = window.unit(x).map_or_else(
                    || {
                        nan_count += 1;
                        0
                    },
                    to_u16,
                );
                // The PNG encoder of `image` takes 16-bit samples in native byte order.
                px.extend_from_slice(&g.to_ne_bytes());
            }
            (px, ExtendedColorType::L16)
        }
        (Lut::Rgb(map), PngDepth::Eight) => {
            let mut px = Vec::with_capacity(3 * image.data().len());
            for &x in image.data() {
                let c = window.unit(x).map_or_else(
                    || {
                        nan_count += 1;
                        [0; 3]
                    },
                    |t| map(t),
                );
                px.extend_from_slice(&c);
            }
            (px, ExtendedColorType::Rgb8)
        }
        (Lut::Rgb(_), PngDepth::Sixteen) => {
            return Err(IoError::bad_argument(
                path,
                "16-bit PNG is gray only; use 8 bits with a colour LUT",
            ));
        }
    };
    let mut w = OutputFile::create(path)?;
    // check_size_fits bounds both sizes by u32::MAX.
    PngEncoder::new(&mut w)
        .write_image(&bytes, image.width() as u32, image.height() as u32, color)
        .map_err(|e| image_error(path, e))?;
    w.commit()?;
    Ok(WriteSummary {
        nan_count,
        window: Some(window),
    })
}

/// Writes frames as an animated GIF that loops forever, one window for all frames, atomically
/// (see [`OutputFile`]).
///
/// Gray uses a 256-level gray palette, so gray levels are exact (no dithering or colour
/// quantization); a colour LUT is sampled at 255 levels with palette entry 255 kept black for NaN.
///
/// # Errors
/// [`IoError::BadArgument`] for an empty stack, frames of different sizes or an invalid window;
/// [`IoError::Unsupported`] for frames larger than 65535 pixels a side; [`IoError::Io`] on write
/// failure.
pub fn write_gif(
    path: &Path,
    frames: &[&ImageF32],
    opts: &ImageWriteOptions,
) -> Result<WriteSummary> {
    let size = check_stack(path, frames)?;
    check_size_fits(path, size, usize::from(u16::MAX), "GIF")?;
    let window = resolve_window(path, &opts.window, frames, &opts.limits)?;
    let (palette, levels): (Vec<u8>, u8) = match &opts.lut {
        Lut::Gray => ((0..=255u8).flat_map(|g| [g, g, g]).collect(), 255),
        Lut::Rgb(map) => {
            let mut p: Vec<u8> = (0..255u8).flat_map(|k| map(f64::from(k) / 254.0)).collect();
            p.extend_from_slice(&[0, 0, 0]);
            (p, 254)
        }
    };
    let nan_index = if matches!(opts.lut, Lut::Gray) {
        0
    } else {
        255
    };
    let mut w = OutputFile::create(path)?;
    let mut nan_count = 0;
    {
        // check_size_fits bounds both sizes by u16::MAX.
        let (width, height) = (size[0] as u16, size[1] as u16);
        let mut encoder =
            ::gif::Encoder::new(&mut w, width, height, &palette).map_err(|e| gif_error(path, e))?;
        encoder
            .set_repeat(::gif::Repeat::Infinite)
            .map_err(|e| gif_error(path, e))?;
        let delay = u16::try_from(opts.frame_delay_ms.div_ceil(10).max(1)).unwrap_or(u16::MAX);
        for frame in frames {
            let indices: Vec<u8> = frame
                .data()
                .iter()
                .map(|&x| {
                    window.unit(x).map_or_else(
                        || {
                            nan_count += 1;
                            nan_index
                        },
                        |t| (t * f64::from(levels)).round() as u8,
                    )
                })
                .collect();
            let gif_frame = ::gif::Frame {
                width,
                height,
                delay,
                buffer: Cow::Owned(indices),
                ..::gif::Frame::default()
            };
            encoder
                .write_frame(&gif_frame)
                .map_err(|e| gif_error(path, e))?;
        }
    }
    w.commit()?;
    Ok(WriteSummary {
        nan_count,
        window: Some(window),
    })
}

fn image_error(path: &Path, e: image::ImageError) -> IoError {
    match e {
        image::ImageError::IoError(io) => IoError::io(path, "cannot write", io),
        other => IoError::unsupported(path, format!("PNG encoder: {other}")),
    }
}

fn gif_error(path: &Path, e: ::gif::EncodingError) -> IoError {
    match e {
        ::gif::EncodingError::Io(io) => IoError::io(path, "cannot write", io),
        other => IoError::unsupported(path, format!("GIF encoder: {other}")),
    }
}
