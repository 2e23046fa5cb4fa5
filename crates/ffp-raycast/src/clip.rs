//! Clipping a ray to an axis-aligned box (the slab method), so that rays cost only their chord and
//! rays that miss cost nothing.

/// Rays that miss a box by at most this much (mm of ray parameter) count as touching it, so that a
/// ray meant to graze an edge or a corner is not lost to rounding.
pub(crate) const TOUCH_MM: f64 = 1e-9;

/// A ray direction with its componentwise inverse, computed once per view so that clipping a ray
/// costs multiplications, not divisions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Direction {
    pub dir: [f64; 3],
    /// `1 / dir` (infinite where a component is 0; [`clip`] does not use those).
    pub inv: [f64; 3],
}

impl Direction {
    /// The direction `dir` with components too small to invert (subnormals, whose inverse
    /// overflows) set to 0: over any ray they move a point by less than 1e-290 voxel, and a
    /// finite inverse keeps [`clip`]'s face crossings free of `0 * inf`.
    pub fn new(dir: [f64; 3]) -> Self {
        let dir = dir.map(|x| if (1.0 / x).is_finite() { x } else { 0.0 });
        Self {
            dir,
            inv: dir.map(|x| 1.0 / x),
        }
    }
}

/// `a < b ? a : b`, the rule of x86's `minsd` and `minpd`. Unlike `f64::min`, whose sign of a
/// zero result is left open, it is one defined function of its operands, so that the tiles'
/// eight-lane setup and the ray-by-ray code take the same minimum, down to the sign of a zero.
#[inline(always)]
pub(crate) fn lesser(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// `a > b ? a : b`, the rule of x86's `maxsd` and `maxpd` (see [`lesser`]).
#[inline(always)]
pub(crate) fn greater(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// The parameter interval `[t0, t1]` over which `p + t dir` lies in the closed box `[lo, hi]`, or
/// `None`. A component of `dir` that is exactly 0 keeps the ray in or out of the box's slab on that
/// axis for all `t`. The face crossings are `(face - p) * (1 / dir)`, within an ulp or two of the
/// quotient; rays meant to touch a face are held by [`TOUCH_MM`].
#[inline]
pub(crate) fn clip(p: [f64; 3], d: &Direction, lo: [f64; 3], hi: [f64; 3]) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for a in 0..3 {
        if d.dir[a] == 0.0 {
            if !(p[a] >= lo[a] && p[a] <= hi[a]) {
                return None;
            }
        } else {
            let ta = (lo[a] - p[a]) * d.inv[a];
            let tb = (hi[a] - p[a]) * d.inv[a];
            t0 = greater(t0, lesser(ta, tb));
            t1 = lesser(t1, greater(ta, tb));
        }
    }
    if t0 <= t1 {
        Some((t0, t1))
    } else if t0 - t1 <= TOUCH_MM {
        let m = 0.5 * (t0 + t1);
        Some((m, m))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clips_hits_grazes_and_misses() {
        let (lo, hi) = ([0.0; 3], [4.0, 4.0, 4.0]);
        assert_eq!(
            clip([1.0, 1.0, -3.0], &Direction::new([0.0, 0.0, 1.0]), lo, hi),
            Some((3.0, 7.0))
        );
        assert_eq!(
            clip([1.0, 1.0, -3.0], &Direction::new([0.0, 0.0, -2.0]), lo, hi),
            Some((-3.5, -1.5))
        );
        // Along an edge of the box: inside (closed box).
        assert_eq!(
            clip([0.0, 4.0, 9.0], &Direction::new([0.0, 0.0, 1.0]), lo, hi),
            Some((-9.0, -5.0))
        );
        // Just outside a face.
        assert_eq!(
            clip([-1e-6, 1.0, 0.0], &Direction::new([0.0, 0.0, 1.0]), lo, hi),
            None
        );
        // Through a corner only: (4, 0, 0) with direction (1, 1, 0)... touches at t = 0.
        let c = clip([4.0, 0.0, 2.0], &Direction::new([1.0, 1.0, 0.0]), lo, hi).unwrap();
        assert_eq!(c, (0.0, 0.0));
        assert_eq!(
            clip([5.0, 0.0, 2.0], &Direction::new([1.0, 1.0, 0.0]), lo, hi),
            None
        );
    }

    #[test]
    fn subnormal_direction_components_count_as_zero() {
        let (lo, hi) = ([0.0; 3], [4.0, 4.0, 4.0]);
        let d = Direction::new([1e-310, -5e-324, 1.0]);
        assert_eq!(d.dir, [0.0, 0.0, 1.0]);
        // A ray in the face x = 0: an inverse of 1e310 = inf would make (0 - 0) * inf a NaN.
        assert_eq!(clip([0.0, 1.0, -3.0], &d, lo, hi), Some((3.0, 7.0)));
    }
}
