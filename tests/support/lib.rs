//! Shared helpers of the cross-crate integration tests and benchmarks.

pub use ffp_core::metrics::rel_l2;
