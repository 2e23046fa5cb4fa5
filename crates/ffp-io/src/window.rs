//! Window/level and colour look-up: how float pixels become 8- or 16-bit picture values.
//!
//! A value `x` maps to `t = (x - (center - width / 2)) / width`, clamped to `[0, 1]`, then through
//! the [`Lut`]. A zero width is a threshold at `center` (`x > center` is white). NaN pixels are
//! missing data: they become 0 (black) and are counted in the [`WriteSummary`](crate::WriteSummary).

use std::fmt;
use std::sync::Arc;

/// A display window in the data's units: the range `center +- width / 2` spans black to white.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// Value shown as mid-gray.
    pub center: f64,
    /// Width of the value range from black to white (`>= 0`; `0` thresholds at `center`).
    pub width: f64,
}

impl Window {
    /// The window from `lo` (black) to `hi` (white).
    #[must_use]
    pub fn from_range(lo: f64, hi: f64) -> Self {
        Self {
            center: 0.5 * (lo + hi),
            width: hi - lo,
        }
    }

    /// The automatic window: the minimum to the maximum of the finite values.
    ///
    /// Min..max, not percentiles, because projections (`ffp`, `sum`, `mip`) are smooth and have no
    /// outliers to clip, the result is exact and reproducible, and every pixel stays distinguishable.
    /// Use [`Window::percentiles`] for noisy data. An image without finite values gets `{0, 0}`;
    /// a constant image gets width 0 and so shows black.
    #[must_use]
    pub fn auto(data: &[f32]) -> Self {
        let (lo, hi) = data
            .iter()
            .filter(|v| v.is_finite())
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        if lo > hi {
            Self::from_range(0.0, 0.0)
        } else {
            Self::from_range(f64::from(lo), f64::from(hi))
        }
    }

    /// The window from the `lo_pct` to the `hi_pct` percentile (0..100) of the finite values, by
    /// nearest rank, e.g. `percentiles(data, 0.5, 99.5)` clips the brightest and darkest 0.5 %.
    #[must_use]
    pub fn percentiles(data: &[f32], lo_pct: f64, hi_pct: f64) -> Self {
        let finite: Vec<f32> = data.iter().copied().filter(|v| v.is_finite()).collect();
        Self::percentiles_of_finite(finite, lo_pct, hi_pct)
    }

    /// [`Window::percentiles`] of values that are all finite, reordered in place.
    pub(crate) fn percentiles_of_finite(mut finite: Vec<f32>, lo_pct: f64, hi_pct: f64) -> Self {
        if finite.is_empty() {
            return Self::from_range(0.0, 0.0);
        }
        let n = finite.len();
        let rank = |pct: f64| -> usize {
            let r = (pct.clamp(0.0, 100.0) / 100.0 * (n - 1) as f64).round();
            (r as usize).min(n - 1)
        };
        let (lo_rank, hi_rank) = (rank(lo_pct.min(hi_pct)), rank(lo_pct.max(hi_pct)));
        let lo = *finite.select_nth_unstable_by(lo_rank, f32::total_cmp).1;
        let hi = *finite.select_nth_unstable_by(hi_rank, f32::total_cmp).1;
        Self::from_range(f64::from(lo), f64::from(hi))
    }

    /// True when the window can be used: finite center, finite non-negative width.
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.center.is_finite() && self.width.is_finite() && self.width >= 0.0
    }

    /// Maps `x` into `[0, 1]`, or `None` for NaN (missing).
    #[must_use]
    #[inline]
    pub fn unit(&self, x: f32) -> Option<f64> {
        if x.is_nan() {
            return None;
        }
        let x = f64::from(x);
        if self.width > 0.0 {
            Some(((x - (self.center - 0.5 * self.width)) / self.width).clamp(0.0, 1.0))
        } else if x > self.center {
            Some(1.0)
        } else {
            Some(0.0)
        }
    }
}

/// How the window is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum WindowChoice {
    /// [`Window::auto`]: min..max of the finite values (of all frames together, for a stack, so a
    /// cine does not flicker).
    #[default]
    Auto,
    /// [`Window::percentiles`] with these two percentiles (of all frames together, for a stack).
    Percentiles(f64, f64),
    /// This window.
    Fixed(Window),
}

impl WindowChoice {
    /// The window this choice gives for these pixels.
    #[must_use]
    pub fn resolve(&self, data: &[f32]) -> Window {
        match *self {
            Self::Auto => Window::auto(data),
            Self::Percentiles(lo, hi) => Window::percentiles(data, lo, hi),
            Self::Fixed(w) => w,
        }
    }
}

/// A colour map from the windowed value `t` in `[0, 1]` to a colour.
pub type ColorMap = Arc<dyn Fn(f64) -> [u8; 3] + Send + Sync>;

/// The look-up table applied after the window.
#[derive(Clone, Default)]
pub enum Lut {
    /// Linear gray: `t` is the gray level (8- or 16-bit).
    #[default]
    Gray,
    /// A colour map: pictures become 8-bit RGB (PNG) or a 255-colour palette (GIF).
    Rgb(ColorMap),
}

impl Lut {
    /// A colour map from a function.
    pub fn rgb(f: impl Fn(f64) -> [u8; 3] + Send + Sync + 'static) -> Self {
        Self::Rgb(Arc::new(f))
    }
}

impl fmt::Debug for Lut {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Gray => f.write_str("Gray"),
            Self::Rgb(_) => f.write_str("Rgb(..)"),
        }
    }
}

/// `t` in `[0, 1]` to 8 bits, rounding to nearest.
#[inline]
#[must_use]
pub(crate) fn to_u8(t: f64) -> u8 {
    (t * 255.0).round() as u8
}

/// `t` in `[0, 1]` to 16 bits, rounding to nearest.
#[inline]
#[must_use]
pub(crate) fn to_u16(t: f64) -> u16 {
    (t * 65535.0).round() as u16
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_is_min_max_of_finite() {
        let w = Window::auto(&[f32::NAN, -2.0, 6.0, 1.0]);
        assert_eq!(w, Window::from_range(-2.0, 6.0));
        assert_eq!(w.unit(-2.0), Some(0.0));
        assert_eq!(w.unit(6.0), Some(1.0));
        assert_eq!(w.unit(2.0), Some(0.5));
        assert_eq!(w.unit(f32::NAN), None);
        assert_eq!(w.unit(100.0), Some(1.0));
    }

    #[test]
    fn constant_and_empty_images_are_black() {
        let w = Window::auto(&[3.0; 5]);
        assert_eq!(w.unit(3.0), Some(0.0));
        let w = Window::auto(&[f32::NAN; 2]);
        assert_eq!(w, Window::from_range(0.0, 0.0));
    }

    #[test]
    fn percentiles_clip_outliers() {
        let mut data: Vec<f32> = (0..=100).map(|i| i as f32).collect();
        data.push(1e6);
        data.push(f32::NAN);
        // 102 finite values: rank of 1% is round(0.01 * 101) = 1, of 99% is round(0.99*101) = 100.
        let w = Window::percentiles(&data, 1.0, 99.0);
        assert_eq!(w, Window::from_range(1.0, 100.0));
    }

    #[test]
    fn quantization_rounds() {
        assert_eq!(to_u8(0.0), 0);
        assert_eq!(to_u8(1.0), 255);
        assert_eq!(to_u8(0.5), 128);
        assert_eq!(to_u16(1.0), 65535);
    }
}
