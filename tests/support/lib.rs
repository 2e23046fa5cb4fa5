//! Shared helpers of the cross-crate integration tests and benchmarks.

/// Relative L2 error `||got - want|| / ||want||`, in f64.
#[must_use]
pub fn rel_l2(got: &[f32], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len(), "image sizes differ");
    let (mut num, mut den) = (0.0, 0.0);
    for (g, w) in got.iter().zip(want) {
        num += (f64::from(*g) - w).powi(2);
        den += w * w;
    }
    (num / den.max(f64::MIN_POSITIVE)).sqrt()
}
