//! Progress and cancel for long work (reading, preparing a spectrum, ray casting, a cine): one
//! handle every crate of ffp takes, cheap to clone and safe to share between threads.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

type Progress = Arc<dyn Fn(f32) + Send + Sync>;

/// A cancel flag and a progress callback, shared by every clone.
///
/// Work that takes one reads [`Control::is_cancelled`] at its checkpoints (a row of rays, a plane
/// of the 3D FFT, a chunk of a file) and stops with its crate's `Cancelled` error, and reports the
/// fraction done through [`Control::report`], from any thread. [`Control::part`] hands a share of
/// the range to a sub-task (one eye of a stereo pair, one frame of a cine), so that the caller
/// sees one fraction rising from 0 to 1 over the whole job.
///
/// ```
/// use std::sync::{Arc, Mutex};
/// use ffp_core::Control;
///
/// let seen = Arc::new(Mutex::new(Vec::new()));
/// let control = Control::with_progress({
///     let seen = Arc::clone(&seen);
///     move |f| seen.lock().unwrap().push(f)
/// });
/// control.part(1, 2).report(0.5); // half of the second half
/// assert_eq!(*seen.lock().unwrap(), [0.75]);
/// control.cancel();
/// assert!(control.part(0, 2).is_cancelled()); // every clone and part shares the flag
/// ```
#[derive(Clone)]
pub struct Control {
    cancel: Arc<AtomicBool>,
    progress: Option<Progress>,
    /// The part of the caller's range this control reports into.
    span: (f32, f32),
}

impl Default for Control {
    fn default() -> Self {
        Self::none()
    }
}

impl Control {
    /// No progress, and a flag nobody else holds (cancel it through this handle or a clone).
    #[must_use]
    pub fn none() -> Self {
        Self {
            cancel: Arc::new(AtomicBool::new(false)),
            progress: None,
            span: (0.0, 1.0),
        }
    }

    /// A control that tells `progress` the fraction done, in `[0, 1]`.
    #[must_use]
    pub fn with_progress(progress: impl Fn(f32) + Send + Sync + 'static) -> Self {
        Self {
            progress: Some(Arc::new(progress)),
            ..Self::none()
        }
    }

    /// This control with its cancel flag replaced by `flag` (shared with whoever else holds it).
    #[must_use]
    pub fn with_cancel_flag(self, flag: Arc<AtomicBool>) -> Self {
        Self {
            cancel: flag,
            ..self
        }
    }

    /// Asks the work to stop at its next checkpoint.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Whether the work has been asked to stop.
    #[must_use]
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// Reports that the fraction `done` (clamped to `[0, 1]`) of this control's work is done.
    pub fn report(&self, done: f32) {
        if let Some(p) = &self.progress {
            let (lo, hi) = self.span;
            p(lo + (hi - lo) * done.clamp(0.0, 1.0));
        }
    }

    /// Whether anyone listens to [`Control::report`] (work may skip counting when nobody does).
    #[must_use]
    pub fn reports(&self) -> bool {
        self.progress.is_some()
    }

    /// The control of part `k` of `n` equal parts: the same flag, and progress mapped into the
    /// `k`-th `1/n` of this control's range.
    #[must_use]
    pub fn part(&self, k: usize, n: usize) -> Self {
        let n = n.max(1) as f32;
        let (lo, hi) = self.span;
        let w = (hi - lo) / n;
        let a = lo + w * (k as f32).min(n);
        Self {
            cancel: Arc::clone(&self.cancel),
            progress: self.progress.clone(),
            span: (a, (a + w).min(hi)),
        }
    }
}

impl std::fmt::Debug for Control {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Control")
            .field("cancelled", &self.is_cancelled())
            .field("reports", &self.reports())
            .field("span", &self.span)
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn parts_cover_the_range_in_order_and_share_the_flag() {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let c = Control::with_progress({
            let seen = Arc::clone(&seen);
            move |f| {
                seen.lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
                    .push(f);
            }
        });
        for k in 0..4 {
            let p = c.part(k, 4);
            p.report(0.0);
            p.part(1, 2).report(1.0);
        }
        c.report(7.0);
        let got = seen
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone();
        assert_eq!(got, [0.0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1.0, 1.0]);
        assert!(!c.part(3, 4).is_cancelled());
        c.part(2, 4).cancel();
        assert!(c.is_cancelled());
        assert!(!Control::none().is_cancelled() && !Control::none().reports());
    }
}
