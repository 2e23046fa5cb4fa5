//! Power-law fits: least squares on log-log axes.

/// `y = prefactor * x^exponent`, fitted by least squares on `(ln x, ln y)`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PowerFit {
    /// The exponent: the slope on log-log axes.
    pub exponent: f64,
    /// The prefactor `y(1)`.
    pub prefactor: f64,
    /// Coefficient of determination of the log-log line.
    pub r_squared: f64,
}

/// Fits `y = c x^p` to the points with positive finite coordinates; `None` with fewer than two such
/// points or when all `x` are equal.
#[must_use]
pub fn power_fit(points: &[(f64, f64)]) -> Option<PowerFit> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if logs.len() < 2 {
        return None;
    }
    let n = logs.len() as f64;
    let mx = logs.iter().map(|p| p.0).sum::<f64>() / n;
    let my = logs.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = logs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = logs.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let r_squared = if syy > 0.0 {
        (sxy * sxy) / (sxx * syy)
    } else {
        1.0
    };
    Some(PowerFit {
        exponent: slope,
        prefactor: intercept.exp(),
        r_squared,
    })
}

impl PowerFit {
    /// The fitted value at `x`.
    #[must_use]
    pub fn at(&self, x: f64) -> f64 {
        self.prefactor * x.powf(self.exponent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_an_exact_power_law() {
        let pts: Vec<(f64, f64)> = [32.0, 64.0, 128.0, 256.0]
            .iter()
            .map(|&x: &f64| (x, 3.0 * x.powf(2.5)))
            .collect();
        let f = power_fit(&pts).unwrap();
        // Exact data: only rounding in ln/exp, a few ulps of values near 1e6.
        assert!((f.exponent - 2.5).abs() < 1e-12, "{f:?}");
        assert!((f.prefactor - 3.0).abs() < 1e-9, "{f:?}");
        assert!((f.r_squared - 1.0).abs() < 1e-12);
        assert!((f.at(512.0) - 3.0 * 512f64.powf(2.5)).abs() < 1e-6 * f.at(512.0));
    }

    #[test]
    fn ignores_unusable_points_and_refuses_too_few() {
        assert!(power_fit(&[(1.0, 1.0)]).is_none());
        assert!(power_fit(&[(2.0, 1.0), (2.0, 3.0)]).is_none());
        let f = power_fit(&[(1.0, 1.0), (0.0, 5.0), (2.0, 4.0), (4.0, f64::NAN)]).unwrap();
        assert!((f.exponent - 2.0).abs() < 1e-12);
    }

    #[test]
    fn noisy_slope_is_the_least_squares_one() {
        // ln y = 0, 1.1, 1.9 at ln x = 0, 1, 2: slope = sum dx dy / sum dx^2 = (1.9 - 0) / 2 = 0.95.
        let e = std::f64::consts::E;
        let f = power_fit(&[(1.0, 1.0), (e, 1.1f64.exp()), (e * e, 1.9f64.exp())]).unwrap();
        assert!((f.exponent - 0.95).abs() < 1e-12, "{f:?}");
        assert!(f.r_squared < 1.0 && f.r_squared > 0.9);
    }
}
