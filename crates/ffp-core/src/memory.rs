//! Memory accounting: every large allocation is checked against a limit before it is made.

use crate::{CoreError, Result};

/// Formats a byte count for humans (binary units), e.g. `1.50 GiB`.
#[must_use]
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{value:.2} {}", UNITS[unit])
    }
}

/// What one request may use: the memory budget every large allocation is checked against before
/// it is made, and the worker threads of a render.
///
/// The caller passes it in; nothing in the library reads the environment. [`Limits::system`] (the
/// [`Default`]) takes the memory the operating system says is available (`MemAvailable` in
/// `/proc/meminfo`, 8 GiB where that is unknown) and rayon's global pool; the command line maps
/// `--memory` and the `FFP_MEMORY_LIMIT` variable onto [`Limits::with_memory`].
///
/// ```
/// use ffp_core::Limits;
/// let limits = Limits::system().with_memory(64 << 20);
/// assert!(limits.check("a small buffer", 1 << 20).is_ok());
/// let err = limits.alloc("a large buffer", 1 << 30, 0.0f32).unwrap_err();
/// assert!(err.to_string().contains("a large buffer"), "{err}");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Bytes one request may allocate.
    pub memory_bytes: u64,
    /// Worker threads for rendering; `None` runs on rayon's global pool (one thread per core
    /// unless `RAYON_NUM_THREADS` says otherwise, which is rayon's rule, not ours).
    pub threads: Option<std::num::NonZeroUsize>,
    /// Whether AVX2 code may run where the CPU has it (default true; the images are the same
    /// bits either way, only the speed differs). The command line maps `FFP_NO_AVX2` onto it.
    pub avx2: bool,
}

impl Default for Limits {
    fn default() -> Self {
        Self::system()
    }
}

impl Limits {
    /// The memory the system has available now and rayon's global pool.
    #[must_use]
    pub fn system() -> Self {
        Self {
            memory_bytes: available_memory().unwrap_or(8 << 30),
            threads: None,
            avx2: true,
        }
    }

    /// These limits with a memory budget of `bytes`.
    #[must_use]
    pub fn with_memory(self, bytes: u64) -> Self {
        Self {
            memory_bytes: bytes,
            ..self
        }
    }

    /// These limits with `threads` worker threads (`None`: rayon's global pool).
    #[must_use]
    pub fn with_threads(self, threads: Option<std::num::NonZeroUsize>) -> Self {
        Self { threads, ..self }
    }

    /// Checks that `needed` bytes for `what` fit the memory budget.
    ///
    /// # Errors
    /// [`CoreError::TooMuchMemory`] naming `what` and both byte counts.
    pub fn check(&self, what: &str, needed: u64) -> Result<()> {
        if needed > self.memory_bytes {
            return Err(CoreError::TooMuchMemory {
                what: what.to_owned(),
                needed,
                needed_h: human_bytes(needed),
                limit_h: human_bytes(self.memory_bytes),
            });
        }
        Ok(())
    }

    /// Allocates a vector of `count` copies of `value` after checking the budget, and without
    /// aborting the process when the allocator refuses.
    ///
    /// # Errors
    /// [`CoreError::TooMuchMemory`] when the request exceeds the budget or the allocator fails.
    pub fn alloc<T: Clone>(&self, what: &str, count: usize, value: T) -> Result<Vec<T>> {
        let needed = bytes_for::<T>(count);
        self.check(what, needed)?;
        let mut v = Vec::new();
        v.try_reserve_exact(count)
            .map_err(|_| CoreError::TooMuchMemory {
                what: what.to_owned(),
                needed,
                needed_h: human_bytes(needed),
                limit_h: "memory the allocator could give".to_owned(),
            })?;
        advise_huge_pages(&v);
        v.resize(count, value);
        Ok(v)
    }
}

impl Limits {
    /// [`Limits::alloc`] of `count` zeros of `f32`, from the allocator's zeroed memory: a large
    /// buffer comes as fresh zero pages, touched first by whoever writes it, instead of being
    /// written twice (the zeros, then the data). For outputs handed to another owner (a NumPy
    /// array) that cannot be reused.
    ///
    /// # Errors
    /// [`CoreError::TooMuchMemory`] naming `what`, over the budget or refused by the allocator.
    pub fn alloc_zeroed_f32(&self, what: &str, count: usize) -> Result<Vec<f32>> {
        let needed = bytes_for::<f32>(count);
        self.check(what, needed)?;
        let refused = || CoreError::TooMuchMemory {
            what: what.to_owned(),
            needed,
            needed_h: human_bytes(needed),
            limit_h: "memory the allocator could give".to_owned(),
        };
        if count == 0 {
            return Ok(Vec::new());
        }
        let layout = std::alloc::Layout::array::<f32>(count).map_err(|_| refused())?;
        #[allow(unsafe_code)]
        // SAFETY: `layout` has a non-zero size (count > 0, f32 is 4 bytes). The pointer, when not
        // null, is memory of the global allocator with exactly this layout (what
        // `Vec::from_raw_parts` requires of a `Vec<f32>` of capacity `count`), and all of its
        // `count` elements are initialized: all-zero bits are the f32 0.0.
        let v = unsafe {
            let ptr = std::alloc::alloc_zeroed(layout).cast::<f32>();
            if ptr.is_null() {
                return Err(refused());
            }
            Vec::from_raw_parts(ptr, count, count)
        };
        Ok(v)
    }
}

fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Parses `123`, `64K`, `512M`, `4G` (binary multiples) into bytes.
#[must_use]
pub fn parse_bytes(text: &str) -> Option<u64> {
    let t = text.trim();
    let (num, shift) = match t.chars().last()?.to_ascii_uppercase() {
        'K' => (&t[..t.len() - 1], 10),
        'M' => (&t[..t.len() - 1], 20),
        'G' => (&t[..t.len() - 1], 30),
        'T' => (&t[..t.len() - 1], 40),
        _ => (t, 0),
    };
    num.trim().parse::<u64>().ok()?.checked_mul(1u64 << shift)
}

/// Bytes for `count` elements of type `T`, or `u64::MAX` when that overflows.
#[must_use]
pub fn bytes_for<T>(count: usize) -> u64 {
    (count as u64).saturating_mul(std::mem::size_of::<T>() as u64)
}

/// Asks the memory system for the cache line holding `data[index]`, to be read soon. A hint: it
/// changes no value, and an index past the end costs at most a wasted line. The one prefetch of
/// the project (the plane resampler's stencils, the ray caster's chord ends).
#[inline(always)]
pub fn prefetch<T>(data: &[T], index: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        let line = data.as_ptr().wrapping_add(index);
        #[allow(unsafe_code)]
        // SAFETY: SSE is part of the x86-64 baseline, and a prefetch reads nothing: it cannot
        // fault even on an address outside `data`.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                line.cast::<i8>(),
            );
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (data, index);
}

/// Buffers at least this large are offered 2 MiB pages.
const HUGE_PAGE_MIN_BYTES: usize = 8 << 20;

/// Asks the kernel to back the whole 2 MiB-aligned part of `v`'s (still untouched) buffer with
/// transparent huge pages, where the system leaves that to the program (`madvise` mode, the usual
/// default). Volumes and spectra are read along every axis: a ray or a k-space plane steps a slice
/// (256 KiB to 1 MiB) at a time, so with 4 KiB pages nearly every sample is a TLB miss. A hint only:
/// it changes no value, and where it is refused the buffer keeps ordinary pages.
fn advise_huge_pages<T>(v: &Vec<T>) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let bytes = v.capacity().saturating_mul(std::mem::size_of::<T>());
        if bytes < HUGE_PAGE_MIN_BYTES {
            return;
        }
        let start = v.as_ptr() as usize;
        let lo = start.next_multiple_of(HUGE);
        let hi = (start + bytes) / HUGE * HUGE;
        if hi > lo {
            #[allow(unsafe_code)]
            // SAFETY: `lo..hi` lies inside the allocation `v` owns, and MADV_HUGEPAGE only
            // changes how the kernel backs those pages, never their contents or their mapping.
            unsafe {
                libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeroed_buffers_are_zeros_within_the_budget() {
        let l = Limits::system().with_memory(1 << 20);
        let v = l.alloc_zeroed_f32("a test buffer", 1000).unwrap();
        assert_eq!(v.len(), 1000);
        assert!(v.iter().all(|x| x.to_bits() == 0));
        assert!(l.alloc_zeroed_f32("a test buffer", 0).unwrap().is_empty());
        let e = l.alloc_zeroed_f32("a big buffer", 1 << 20).unwrap_err();
        assert!(
            e.to_string().contains("a big buffer needs 4194304 bytes"),
            "{e}"
        );
    }

    #[test]
    fn large_buffers_offered_huge_pages_hold_their_values() {
        // Past the huge-page threshold and not a multiple of 2 MiB, so the advice covers only
        // the aligned middle.
        let count = (HUGE_PAGE_MIN_BYTES + 12_345) / 4;
        let v = Limits::with_memory(Limits::system(), u64::MAX)
            .alloc("test buffer", count, 1.5f32)
            .unwrap();
        assert_eq!(v.len(), count);
        assert!(v.iter().all(|&x| x == 1.5));
    }

    #[test]
    fn parses_suffixes() {
        assert_eq!(parse_bytes("64K"), Some(64 << 10));
        assert_eq!(parse_bytes("4G"), Some(4 << 30));
        assert_eq!(parse_bytes("17"), Some(17));
        assert_eq!(parse_bytes("x"), None);
        assert_eq!(parse_bytes(""), None);
    }

    #[test]
    fn human_units() {
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(3 << 30), "3.00 GiB");
    }

    #[test]
    fn refuses_absurd_request() {
        let err = Limits::system()
            .alloc::<f32>("test", usize::MAX / 8, 0.0)
            .unwrap_err();
        assert!(matches!(err, CoreError::TooMuchMemory { .. }), "{err}");
    }
}
