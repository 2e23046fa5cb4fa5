//! Progress and cancel for a running render: what a workstation needs to keep a long refinement
//! interruptible without the caster knowing about threads or screens.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Hooks a render checks while it runs: a cancel flag, read before each row of pixels, and a
/// progress callback, called with the fraction of rows done (in `(0, 1]`, from any rayon thread).
#[derive(Clone, Copy)]
pub struct RenderControl<'a> {
    /// Set to `true` (from any thread) to stop the render; it then returns
    /// [`crate::RaycastError::Cancelled`].
    pub cancel: &'a AtomicBool,
    /// Called with the fraction of rows done after each row.
    pub progress: &'a (dyn Fn(f32) + Sync),
}

static NEVER: AtomicBool = AtomicBool::new(false);

fn no_progress(_: f32) {}

impl RenderControl<'static> {
    /// No cancel and no progress: what the plain `render*` functions use.
    #[must_use]
    pub fn none() -> Self {
        Self {
            cancel: &NEVER,
            progress: &no_progress,
        }
    }
}

impl<'a> RenderControl<'a> {
    /// A control from a cancel flag and a progress callback.
    #[must_use]
    pub fn new(cancel: &'a AtomicBool, progress: &'a (dyn Fn(f32) + Sync)) -> Self {
        Self { cancel, progress }
    }

    /// Whether the render has been asked to stop.
    pub(crate) fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

impl std::fmt::Debug for RenderControl<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RenderControl")
            .field("cancel", &self.cancel)
            .finish_non_exhaustive()
    }
}

/// Counts rows done across threads and reports the fraction.
pub(crate) struct RowCounter<'c, 'a> {
    control: &'c RenderControl<'a>,
    done: AtomicUsize,
    total: usize,
}

impl<'c, 'a> RowCounter<'c, 'a> {
    pub(crate) fn new(control: &'c RenderControl<'a>, total: usize) -> Self {
        Self {
            control,
            done: AtomicUsize::new(0),
            total: total.max(1),
        }
    }

    /// One more row done.
    #[allow(clippy::cast_precision_loss)]
    pub(crate) fn row_done(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        (self.control.progress)(done as f32 / self.total as f32);
    }
}
