//! The workstation window (eframe/egui). Glue only: the state, its commands and the render jobs
//! live in the UI-free `ffp-view` crate; this module draws the state and turns input into commands.
//!
//! - [`app`]: the [`WorkstationApp`] and its frame: panels, keys, dropped files, the cine clock.
//! - [`browser`]: the "Open…" file browser window.
//! - [`panes`]: the image panes (projection, comparison, stereo, MPR) and their mouse handling.
//! - [`side`]: the side panel's controls.
//! - [`theme`]: the calm dark look.

mod app;
mod browser;
mod panes;
mod side;
#[cfg(test)]
mod tests;
mod theme;

pub use app::WorkstationApp;

/// Opens the workstation window on `input` and runs it until the window closes.
///
/// # Errors
/// If no window can be opened (no display, no OpenGL).
pub fn run(input: &str) -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("ffp workstation")
            .with_inner_size([1280.0, 800.0])
            .with_min_inner_size([640.0, 400.0])
            .with_drag_and_drop(true),
        ..eframe::NativeOptions::default()
    };
    let input = input.to_owned();
    let limits = crate::input::limits()?;
    eframe::run_native(
        "ffp workstation",
        options,
        Box::new(move |cc| {
            Ok(Box::new(WorkstationApp::with_limits(
                &cc.egui_ctx,
                Some(&input),
                limits,
            )))
        }),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the workstation window: {e}"))
}
