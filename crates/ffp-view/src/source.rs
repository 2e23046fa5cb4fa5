//! Where a volume comes from: the library's [`Source`] and [`Loaded`], which the command line
//! uses too; the engine loads on a background thread with [`Source::load`].

pub use ffp_engine::{Loaded, Source};
