//! Error norms, mass, and robust per-view timing.

use std::time::Instant;

pub use ffp_core::metrics::rel_l2;

/// The image's mass `sum P p1 p2` in f64.
#[must_use]
pub fn image_mass(p: &[f32], pixel_mm: [f64; 2]) -> f64 {
    p.iter().map(|&x| f64::from(x)).sum::<f64>() * pixel_mm[0] * pixel_mm[1]
}

/// Relative mass error `|m - m_ref| / |m_ref|`, or the absolute error when `m_ref` is 0.
#[must_use]
pub fn mass_error(m: f64, m_ref: f64) -> f64 {
    if m_ref == 0.0 {
        m.abs()
    } else {
        (m - m_ref).abs() / m_ref.abs()
    }
}

/// Whether every pixel is finite.
#[must_use]
pub fn all_finite(p: &[f32]) -> bool {
    p.iter().all(|x| x.is_finite())
}

/// The median of `xs` (mean of the middle two for an even count); NaN for none.
#[must_use]
pub fn median(xs: &[f64]) -> f64 {
    let mut v: Vec<f64> = xs.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// How many timed runs follow the warm-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Repeats {
    /// Runs when one view is fast.
    pub fast: usize,
    /// Runs when the warm-up took longer than [`Repeats::SLOW_MS`] (slow settings are stable and the
    /// report's run time matters).
    pub slow: usize,
}

impl Repeats {
    /// A warm-up slower than this gets [`Repeats::slow`] runs.
    pub const SLOW_MS: f64 = 1500.0;
}

/// Median wall time (ms) of `f` over the timed runs after one untimed warm-up (which creates plans,
/// faults pages in and fills caches).
pub fn time_view(repeats: Repeats, mut f: impl FnMut()) -> f64 {
    let t = Instant::now();
    f();
    time_after_warm_up(repeats, t.elapsed().as_secs_f64() * 1e3, f)
}

/// Median wall time (ms) of the timed runs of `f`, the warm-up having been done by the caller in
/// `warm_ms`.
pub fn time_after_warm_up(repeats: Repeats, warm_ms: f64, mut f: impl FnMut()) -> f64 {
    let runs = if warm_ms > Repeats::SLOW_MS {
        repeats.slow
    } else {
        repeats.fast
    }
    .max(1);
    let times: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    median(&times)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn norms() {
        assert_eq!(rel_l2(&[1.0, 2.0], &[1.0, 2.0]), 0.0);
        // ||(0, 1)|| / ||(3, 4)|| = 1 / 5.
        assert!((rel_l2(&[3.0, 5.0], &[3.0, 4.0]) - 0.2).abs() < 1e-15);
        assert_eq!(rel_l2(&[0.0, 0.0], &[0.0, 0.0]), 0.0);
        assert!((rel_l2(&[3.0, 4.0], &[0.0, 0.0]) - 5.0).abs() < 1e-15);
        assert!(rel_l2(&[f32::NAN], &[1.0]).is_nan());
        assert!((mass_error(1.1, 1.0) - 0.1).abs() < 1e-12);
        assert_eq!(mass_error(0.5, 0.0), 0.5);
        assert!((image_mass(&[1.0, 2.0], [0.5, 2.0]) - 3.0).abs() < 1e-15);
    }

    #[test]
    fn medians_and_timing() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
        let mut calls = 0;
        let t = time_view(Repeats { fast: 3, slow: 1 }, || calls += 1);
        assert_eq!(calls, 4, "one warm-up and three timed runs");
        assert!(t >= 0.0);
    }
}
