//! Depth cue and directional shading of a transparent projection, in the frequency domain
//! (Totsuka and Levoy 1993), with the same accuracy control as a plain view.
//!
//! # Definitions (CONVENTIONS.md)
//!
//! With `x = s1 r1 + s2 r2 + t r3` (mm), rays running towards `+t` and the viewer at
//! `t = -infinity`:
//!
//! - **Depth cue** `C` in `[0, 1]`: `P_C(s1, s2) = integral w(t) f(x) dt` with
//!   `w(t) = 1 - C (t + R) / (2 R)` and `R = 0.5 sqrt(sum_a (n_a d_a)^2)` mm, half the volume
//!   box's diagonal, the same for every view: the nearest possible point weighs 1, the farthest
//!   `1 - C`. Its exact discrete answer is the exact transparent projection of the voxels
//!   multiplied by `w(r3 . x_i)` at their centres.
//! - **Shading** with light direction `L = l1 r1 + l2 r2 + l3 r3` (unit, the way the light
//!   travels: `l3 > 0` is light coming from the viewer's side) and strength `S` mm: the
//!   projection of `w(t) (f + S L . grad f)`. Along a ray `integral w(t) d f / dt dt =
//!   (C / (2 R)) integral f dt` for a volume that vanishes at the ray's ends, so the image is
//!   `P_C + S (l1 dP_C/ds1 + l2 dP_C/ds2) + S l3 (C / (2 R)) P`, and its exact discrete answer is
//!   that of the band-limited image: on the plane, `(1 + 2 pi i S (l1 q1 + l2 q2)) P_C^ +
//!   S l3 (C / (2 R)) P^` at the plane frequency `(q1, q2)` (cycles per mm), then the inverse DFT
//!   of CONVENTIONS.md. A face turned towards the light (`L . grad f < 0` where the value falls
//!   outwards) brightens, one turned away darkens; the result is signed.
//!
//! # In k-space
//!
//! Multiplying the volume by the depth `t = r3 . x` is `(i / 2 pi)` times the derivative of its
//! spectrum along `r3`; the projector takes that derivative from the same kernel taps as the value
//! ([`ffp_core::resample::resample_plane_jet`]), so a cued view reads the spectrum once, as a
//! plain view does, and needs no more memory. Shading is a per-sample factor on the same plane.

use crate::{FourierError, Result};

/// What a view adds to the plain transparent projection: a linear depth cue and a directional
/// light. [`Cue::default`] is the plain projection.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cue {
    /// The depth cue `C` in `[0, 1]` (0: none).
    pub depth_cue: f64,
    /// Directional shading, if any.
    pub light: Option<Light>,
}

/// A directional light for [`Cue`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// The direction the light travels, in view coordinates `(l1, l2, l3)` (along `r1`, `r2`,
    /// `r3`); normalized by [`Cue::validate`].
    pub direction: [f64; 3],
    /// The strength `S`, mm: how far along the gradient the shading reaches.
    pub strength: f64,
}

impl Light {
    /// The default light: from the image's upper left and the viewer's side,
    /// `(1, 1, 1) / sqrt(3)` (rows run down the image, so `+l2` travels downwards).
    pub const DEFAULT_DIRECTION: [f64; 3] = [1.0, 1.0, 1.0];
}

impl Cue {
    /// The plain transparent projection.
    #[must_use]
    pub fn none() -> Self {
        Self::default()
    }

    /// A depth cue `c` alone.
    #[must_use]
    pub fn depth(c: f64) -> Self {
        Self {
            depth_cue: c,
            light: None,
        }
    }

    /// Whether this is the plain projection (which views render by the plain path, bit for bit).
    #[must_use]
    pub fn is_plain(&self) -> bool {
        self.depth_cue == 0.0 && self.light.is_none_or(|l| l.strength == 0.0)
    }

    /// Whether the view needs the spectrum's derivative along the viewing direction.
    #[must_use]
    pub fn needs_derivative(&self) -> bool {
        self.depth_cue != 0.0
    }

    /// The cue with its light normalized, after checking every number.
    ///
    /// # Errors
    /// [`FourierError::BadCue`] for a depth cue outside `[0, 1]`, a light direction of zero length
    /// or not finite, or a strength that is negative or not finite.
    pub fn validate(&self) -> Result<Self> {
        let c = self.depth_cue;
        if !(0.0..=1.0).contains(&c) {
            return Err(FourierError::BadCue(format!(
                "depth cue {c} must be between 0 and 1"
            )));
        }
        let light = match self.light {
            None => None,
            Some(l) => {
                let n = l.direction.iter().map(|x| x * x).sum::<f64>().sqrt();
                if !(n.is_finite() && n > 0.0) {
                    return Err(FourierError::BadCue(format!(
                        "light direction {:?} must be a finite, nonzero vector",
                        l.direction
                    )));
                }
                if !(l.strength.is_finite() && l.strength >= 0.0) {
                    return Err(FourierError::BadCue(format!(
                        "shading strength {} must be a non-negative number of mm",
                        l.strength
                    )));
                }
                Some(Light {
                    direction: l.direction.map(|x| x / n),
                    strength: l.strength,
                })
            }
        };
        Ok(Self {
            depth_cue: c,
            light,
        })
    }

    /// The weight `w(t)` at depth `t` mm for a volume of half diagonal `r` mm.
    #[must_use]
    pub fn weight(&self, t: f64, r: f64) -> f64 {
        1.0 - self.depth_cue * (t + r) / (2.0 * r)
    }
}

/// Half the diagonal of the box of `n` voxels of spacing `d` mm: the `R` of the depth cue.
#[must_use]
pub fn half_diagonal_mm(n: [usize; 3], d: [f64; 3]) -> f64 {
    0.5 * (0..3)
        .map(|a| (n[a] as f64 * d[a]).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_refuses_what_has_no_meaning() {
        assert!(Cue::depth(1.5).validate().is_err());
        assert!(Cue::depth(-0.1).validate().is_err());
        assert!(Cue::depth(f64::NAN).validate().is_err());
        let lit = |direction, strength| Cue {
            depth_cue: 0.5,
            light: Some(Light {
                direction,
                strength,
            }),
        };
        assert!(lit([0.0; 3], 1.0).validate().is_err());
        assert!(lit([f64::INFINITY, 0.0, 0.0], 1.0).validate().is_err());
        assert!(lit([1.0, 0.0, 0.0], -1.0).validate().is_err());
        assert!(lit([1.0, 0.0, 0.0], f64::NAN).validate().is_err());
        let ok = lit([3.0, 0.0, 4.0], 2.0).validate().unwrap();
        assert_eq!(ok.light.unwrap().direction, [0.6, 0.0, 0.8]);
        assert!(Cue::none().is_plain());
        assert!(lit([1.0, 0.0, 0.0], 0.0).validate().is_ok());
        assert!(!Cue::depth(0.2).is_plain());
    }

    #[test]
    fn weight_runs_from_one_to_one_minus_c() {
        let c = Cue::depth(0.7);
        assert!((c.weight(-5.0, 5.0) - 1.0).abs() < 1e-15);
        assert!((c.weight(5.0, 5.0) - 0.3).abs() < 1e-15);
        assert!((half_diagonal_mm([3, 4, 12], [1.0; 3]) - 6.5).abs() < 1e-15);
    }
}
