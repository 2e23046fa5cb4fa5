//! Progress by rows for a running render: the caster reads the caller's [`Control`] before each
//! row of pixels and reports the fraction of rows done after each.

use std::sync::atomic::{AtomicUsize, Ordering};

use ffp_core::Control;

/// Counts rows done across threads and reports the fraction.
pub(crate) struct RowCounter<'c> {
    control: &'c Control,
    done: AtomicUsize,
    total: usize,
}

impl<'c> RowCounter<'c> {
    pub(crate) fn new(control: &'c Control, total: usize) -> Self {
        Self {
            control,
            done: AtomicUsize::new(0),
            total: total.max(1),
        }
    }

    /// One more row done.
    pub(crate) fn row_done(&self) {
        if self.control.reports() {
            let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
            self.control.report(done as f32 / self.total as f32);
        }
    }
}
