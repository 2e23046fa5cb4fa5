//! The workstation model of ffp, with no UI: the state as plain data, the commands that change it
//! through one pure function, and the background jobs that render what it asks for.
//!
//! ```text
//!  UI ──Command──▶ apply(&mut State, Command) ──Vec<Effect>──▶ Engine (threads)
//!   ▲                   ▲                                          │
//!   └──── reads State ──┴──────── Command::Job(JobEvent) ◀─────────┘
//! ```
//!
//! - [`State`]: the loaded volume and its source, the view angles (arcball, standard views), zoom
//!   and pan, the live method and the Fourier tolerance and preprocessing, the refinement, windows
//!   and presets, the LUT, the MPR crosshair and slab, the depth cue and light ([`cue`]), the stereo
//!   pair, the cine, and the images.
//! - [`apply`]: pure; returns [`Effect`]s. Results come back as [`Command::Job`], and `apply`
//!   drops stale ones by generation ([`JobStatus`]).
//! - [`Engine`]: carries out effects off the UI thread with progress and cancel; live previews at
//!   an adaptive fraction of the full lattice while dragging, full quality when the drag ends (the
//!   seed paper's two-pass display); refinement by ray casting on the same rotation and lattice as
//!   the Fourier image, so the two line up pixel for pixel.
//! - [`Workstation`]: the state and the engine together.
//!
//! ```
//! use std::{sync::Arc, time::Duration};
//! use ffp_view::{Command, Source, Workstation};
//!
//! let mut ws = Workstation::new(Arc::new(|| {}));
//! ws.dispatch(Command::Open(Source::parse("phantom:shepp-logan:32")));
//! assert!(ws.settle(Duration::from_secs(60)));
//! assert!(ws.state.spectrum.is_some());
//! assert_eq!(ws.state.images.live.len(), 1);
//! ws.dispatch(Command::Refine);
//! assert!(ws.settle(Duration::from_secs(60)));
//! let (ffp, mip) = (&ws.state.images.live[0], &ws.state.images.refined[0]);
//! assert_eq!(ffp.lattice, mip.lattice);
//! assert_eq!(ffp.rotation, mip.rotation);
//! ```

pub mod apply;
pub mod arcball;
pub mod browse;
pub mod cue;
pub mod display;
pub mod engine;
pub mod error;
pub mod source;
pub mod state;
pub mod workstation;

pub use apply::{
    Command, Effect, JobEvent, PaneId, PaneRequest, Renderer, apply, frame_window, shown_window,
};
pub use arcball::StandardView;
pub use browse::FileBrowser;
pub use cue::CueSettings;
pub use display::{LutKind, Preset, WindowSetting, WindowTarget};
pub use engine::{Engine, Waker};
pub use error::ViewError;
pub use ffp_core::anatomy::{AnatomicalView, EdgeLetters, PatientFrame};
pub use source::{Loaded, Source};
pub use state::{
    Compare, FfpSettings, Frame, JobKind, JobStatus, Level, LiveMethod, Mode, MprPane, State,
};
pub use workstation::Workstation;

#[cfg(test)]
mod apply_tests;
