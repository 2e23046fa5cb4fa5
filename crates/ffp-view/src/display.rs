//! How float images become screen pixels: window/level with presets, and look-up tables, shared by
//! the screen and the exported pictures (so an exported PNG looks like the pane).

use ffp_io::{ImageWriteOptions, Lut, Window, WindowChoice};

/// A window setting: follow the image (min..max of its finite values) or a fixed window.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum WindowSetting {
    /// Min..max of the finite values of the image shown.
    #[default]
    Auto,
    /// A fixed window in the image's units.
    Fixed(Window),
}

impl WindowSetting {
    /// The window for an image whose finite values span `range` (`None`: no finite values).
    #[must_use]
    pub fn resolve(&self, range: Option<(f32, f32)>) -> Window {
        match *self {
            Self::Fixed(w) => w,
            Self::Auto => range.map_or(Window::from_range(0.0, 1.0), |(lo, hi)| {
                Window::from_range(f64::from(lo), f64::from(hi))
            }),
        }
    }
}

/// Which images a window applies to: their units differ, so each kind has its own window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WindowTarget {
    /// Transparent projections (`ffp`, `sum`): value x mm.
    Projection,
    /// Values of the volume: MIP, MinIP, mean and MPR (Hounsfield units for CT).
    Value,
}

/// CT window presets (Hounsfield units; they set the value window), plus "auto".
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// Min..max of the image.
    Auto,
    /// Brain: width 80, level 40.
    Brain,
    /// Soft tissue: width 400, level 40.
    SoftTissue,
    /// Lung: width 1500, level -600.
    Lung,
    /// Bone: width 1800, level 400.
    Bone,
}

impl Preset {
    /// Every preset, in menu order.
    pub const ALL: [Self; 5] = [
        Self::Auto,
        Self::Brain,
        Self::SoftTissue,
        Self::Lung,
        Self::Bone,
    ];

    /// The window, `None` for [`Preset::Auto`].
    #[must_use]
    pub fn window(self) -> Option<Window> {
        let (center, width) = match self {
            Self::Auto => return None,
            Self::Brain => (40.0, 80.0),
            Self::SoftTissue => (40.0, 400.0),
            Self::Lung => (-600.0, 1500.0),
            Self::Bone => (400.0, 1800.0),
        };
        Some(Window { center, width })
    }

    /// Its name on the screen.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "Auto",
            Self::Brain => "Brain",
            Self::SoftTissue => "Soft tissue",
            Self::Lung => "Lung",
            Self::Bone => "Bone",
        }
    }
}

/// Look-up tables after the window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LutKind {
    /// Linear gray.
    #[default]
    Gray,
    /// The seed paper's log-plus-linear table for projections (lifts faint structure).
    LogLinear,
    /// Black-red-yellow-white.
    Hot,
}

impl LutKind {
    /// Every table, in menu order.
    pub const ALL: [Self; 3] = [Self::Gray, Self::LogLinear, Self::Hot];

    /// Its name on the screen.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Gray => "Gray",
            Self::LogLinear => "Log + linear",
            Self::Hot => "Hot",
        }
    }

    /// The colour of the windowed value `t` in `[0, 1]`.
    #[must_use]
    pub fn map(self, t: f64) -> [u8; 3] {
        let q = |x: f64| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
        match self {
            Self::Gray => [q(t); 3],
            Self::LogLinear => [q(log_linear(t)); 3],
            Self::Hot => {
                let t = t.clamp(0.0, 1.0) * 3.0;
                [q(t), q(t - 1.0), q(t - 2.0)]
            }
        }
    }

    /// The same table for ffp-io's picture writers.
    #[must_use]
    pub fn to_io(self) -> Lut {
        match self {
            Self::Gray => Lut::Gray,
            other => Lut::rgb(move |t| other.map(t)),
        }
    }
}

/// The seed paper's log-plus-linear display table, `0.5 ln(1 + 99 t) / ln(100) + 0.5 t`: half
/// logarithmic, to show faint structure beside bright, half linear (the same formula as the command
/// line's `--lut log-linear`).
#[must_use]
pub fn log_linear(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    0.5 * (1.0 + 99.0 * t).ln() / 100f64.ln() + 0.5 * t
}

/// Min and max of the finite values, `None` if there are none.
#[must_use]
pub fn finite_range(data: &[f32]) -> Option<(f32, f32)> {
    let (lo, hi) = data
        .iter()
        .filter(|v| v.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    (lo <= hi).then_some((lo, hi))
}

/// Maps pixels to RGBA (`out` is cleared and refilled, 4 bytes a pixel). A 256-entry table makes
/// this a lookup per pixel, so a 1024^2 pane costs a few milliseconds. NaN (missing) is black.
pub fn colorize(data: &[f32], window: Window, lut: LutKind, out: &mut Vec<u8>) {
    let table: Vec<[u8; 3]> = (0..256).map(|i| lut.map(f64::from(i) / 255.0)).collect();
    out.clear();
    out.reserve(data.len() * 4);
    for &x in data {
        let rgb = window
            .unit(x)
            .map_or([0, 0, 0], |t| table[(t * 255.0).round() as usize]);
        out.extend_from_slice(&[rgb[0], rgb[1], rgb[2], 255]);
    }
}

/// The window after a window/level drag of `(dx, dy)` screen pixels: right widens (by a factor
/// `exp(dx / 200)`, so equal drags scale equally at any width), down raises the level by `dy / 200`
/// of the width (the image gets darker, as in common viewers).
#[must_use]
pub fn dragged_window(w: Window, dx: f64, dy: f64) -> Window {
    let width = if w.width > 0.0 { w.width } else { 1.0 };
    let new_width = (width * (dx / 200.0).exp()).max(1e-12);
    Window {
        center: w.center + dy / 200.0 * width,
        width: new_width,
    }
}

/// Picture options for exports that look like the pane: its window and table.
#[must_use]
pub fn export_options(window: Window, lut: LutKind, frame_delay_ms: u32) -> ImageWriteOptions {
    ImageWriteOptions {
        window: WindowChoice::Fixed(window),
        lut: lut.to_io(),
        frame_delay_ms,
        ..ImageWriteOptions::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_linear_runs_from_black_to_white_and_lifts_faint_values() {
        assert!(log_linear(0.0).abs() < 1e-12);
        assert!((log_linear(1.0) - 1.0).abs() < 1e-12);
        // 0.5 ln(5.95) / ln(100) + 0.025 = 0.219: a 5% value shows at 22% gray.
        assert!((log_linear(0.05) - 0.2186).abs() < 1e-3);
        assert_eq!(LutKind::LogLinear.map(0.0), [0; 3]);
        assert_eq!(LutKind::LogLinear.map(1.0), [255; 3]);
    }

    #[test]
    fn colorize_windows_and_blackens_nan() {
        let mut out = Vec::new();
        let w = Window::from_range(0.0, 10.0);
        colorize(
            &[0.0, 5.0, 10.0, 20.0, f32::NAN],
            w,
            LutKind::Gray,
            &mut out,
        );
        let gray: Vec<u8> = out.chunks(4).map(|p| p[0]).collect();
        assert_eq!(gray, [0, 128, 255, 255, 0]);
        assert!(out.chunks(4).all(|p| p[3] == 255));
    }

    #[test]
    fn auto_follows_the_image_and_presets_are_ct_windows() {
        assert_eq!(
            WindowSetting::Auto.resolve(Some((-2.0, 6.0))),
            Window::from_range(-2.0, 6.0)
        );
        assert_eq!(finite_range(&[f32::NAN, 3.0, -1.0]), Some((-1.0, 3.0)));
        assert_eq!(finite_range(&[f32::NAN]), None);
        let lung = Preset::Lung.window().unwrap();
        assert_eq!((lung.center, lung.width), (-600.0, 1500.0));
        assert!(Preset::Auto.window().is_none());
    }

    #[test]
    fn dragging_right_widens_and_down_raises_the_level() {
        let w = Window {
            center: 100.0,
            width: 50.0,
        };
        let d = dragged_window(w, 200.0, 0.0);
        assert!((d.width - 50.0 * std::f64::consts::E).abs() < 1e-9);
        let d = dragged_window(w, 0.0, 100.0);
        assert!((d.center - 125.0).abs() < 1e-9);
        let back = dragged_window(dragged_window(w, 37.0, 0.0), -37.0, 0.0);
        assert!((back.width - w.width).abs() < 1e-9);
    }
}
