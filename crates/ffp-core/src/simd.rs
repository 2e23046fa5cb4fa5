//! The one gate of the project's AVX2 code: the plane resampler's band loop and kernel weights,
//! and the ray caster's tiles of eight rays. Both paths give the portable code's bits (tested);
//! the gate only decides which runs.

use crate::Limits;

/// Proof that this CPU runs AVX2 and that the caller allowed it ([`Limits::avx2`]). Only
/// [`Avx2::detect`] makes one, so code that takes an `Avx2` may use AVX2 instructions.
#[derive(Debug, Clone, Copy)]
pub struct Avx2 {
    _detected: (),
}

impl Avx2 {
    /// AVX2, if this CPU has it (detected once, at run time) and `limits.avx2` allows it.
    #[must_use]
    pub fn detect(limits: &Limits) -> Option<Self> {
        (limits.avx2 && cpu_has_avx2()).then_some(Self { _detected: () })
    }
}

#[cfg(target_arch = "x86_64")]
fn cpu_has_avx2() -> bool {
    static HAS: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *HAS.get_or_init(|| std::arch::is_x86_feature_detected!("avx2"))
}

#[cfg(not(target_arch = "x86_64"))]
fn cpu_has_avx2() -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_turn_avx2_off() {
        let off = Limits {
            avx2: false,
            ..Limits::system()
        };
        assert!(Avx2::detect(&off).is_none());
        #[cfg(target_arch = "x86_64")]
        assert_eq!(
            Avx2::detect(&Limits::system()).is_some(),
            std::arch::is_x86_feature_detected!("avx2")
        );
    }
}
