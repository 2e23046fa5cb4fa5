//! How far an image is from a reference: the one relative L2 of the project (the report, the
//! accuracy rule's calibration and the tests all use it).

/// Relative L2 error `||got - want|| / ||want||`, summed in f64. When the reference is all zeros,
/// the absolute norm `||got||` (so an all-zero answer scores 0). Non-finite pixels make it
/// non-finite.
///
/// # Panics
/// If the two images differ in length.
#[must_use]
pub fn rel_l2(got: &[f32], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len(), "image and reference differ in size");
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (&g, &w) in got.iter().zip(want) {
        num += (f64::from(g) - w).powi(2);
        den += w * w;
    }
    if den > 0.0 {
        (num / den).sqrt()
    } else {
        num.sqrt()
    }
}

/// The pixel where `got` and `want` differ most, and by how much (for test messages).
#[must_use]
pub fn worst_pixel(got: &[f32], want: &[f64]) -> (usize, f64) {
    got.iter()
        .zip(want)
        .map(|(&g, &w)| (f64::from(g) - w).abs())
        .enumerate()
        .fold(
            (0, 0.0),
            |best, (i, e)| if e > best.1 { (i, e) } else { best },
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_and_absolute_by_hand() {
        assert!((rel_l2(&[3.0, 4.0], &[0.0, 8.0]) - (9.0f64 + 16.0).sqrt() / 8.0).abs() < 1e-15);
        assert_eq!(rel_l2(&[3.0, 4.0], &[0.0, 0.0]), 5.0);
        assert_eq!(rel_l2(&[0.0], &[0.0]), 0.0);
        assert!(rel_l2(&[f32::NAN], &[1.0]).is_nan());
        assert_eq!(worst_pixel(&[1.0, 5.0, 2.0], &[1.0, 1.0, 1.0]), (1, 4.0));
    }
}
