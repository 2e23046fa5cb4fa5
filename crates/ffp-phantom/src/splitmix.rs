//! SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014):
//! a tiny generator written out here so that phantoms stay identical across dependency updates, and
//! whose output at any position can be computed directly, which makes per-voxel noise a pure function of
//! the voxel index (the same for any thread count or evaluation order).

const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The SplitMix64 finalizer: a bijective 64-bit mix.
#[must_use]
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Output number `k` (0-based) of the stream seeded by `seed`, computed directly.
#[must_use]
#[inline]
pub fn at(seed: u64, k: u64) -> u64 {
    mix64(seed.wrapping_add(k.wrapping_add(1).wrapping_mul(GOLDEN_GAMMA)))
}

/// An approximately standard normal number from one 64-bit output: the sum of its four 16-bit
/// quarters as uniforms (Irwin-Hall of order 4, scaled to unit variance). Its tails end at
/// `+-2 sqrt(3)`, which is harmless for image noise and much cheaper than Box-Muller.
#[must_use]
#[inline]
pub fn normal_from(bits: u64) -> f64 {
    let quarter = |s: u32| f64::from(((bits >> s) & 0xFFFF) as u16) + 0.5;
    let sum = (quarter(0) + quarter(16) + quarter(32) + quarter(48)) / 65536.0;
    // Four U(0,1) have mean 2 and variance 4/12.
    (sum - 2.0) * 3f64.sqrt()
}

/// A sequential SplitMix64 stream, for building deterministic scenes.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A stream seeded by `seed`.
    #[must_use]
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        mix64(self.state)
    }

    /// A uniform number in `[0, 1)` with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A uniform number in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direct_access_equals_the_stream() {
        let mut s = SplitMix64::new(42);
        for k in 0..10 {
            assert_eq!(s.next_u64(), at(42, k));
        }
    }

    #[test]
    fn known_first_output() {
        // The reference implementation seeded with 0 starts with 0xE220A8397B1DCDAF.
        assert_eq!(SplitMix64::new(0).next_u64(), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn normals_have_unit_moments() {
        let n = 200_000u64;
        let (mut s1, mut s2) = (0.0, 0.0);
        for k in 0..n {
            let x = normal_from(at(7, k));
            s1 += x;
            s2 += x * x;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // Standard errors: 1/sqrt(n) = 2.2e-3 for the mean, sqrt(2/n) ~ 3.2e-3 for the variance
        // (about 3e-3 for this light-tailed law); 5 standard errors.
        assert!(mean.abs() < 0.011, "{mean}");
        assert!((var - 1.0).abs() < 0.016, "{var}");
    }
}
