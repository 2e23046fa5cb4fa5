//! The "Open…" window: an in-app file browser over `ffp_view::FileBrowser` (no native dialog, so no
//! GTK or portal is needed). It lists folders first, then the volume files the readers open, and
//! DICOM folders that open whole; choosing one dispatches the ordinary open command.

use std::path::PathBuf;

use egui::{Key, RichText};
use ffp_view::browse::EntryKind;
use ffp_view::{Command, Source};

use super::app::WorkstationApp;
use super::theme;

/// Where the browser starts: the folder of the current input if it names a file, else the working
/// folder.
pub fn start_dir(open_text: &str) -> PathBuf {
    let p = PathBuf::from(open_text.trim());
    let dir = if p.is_dir() {
        Some(p)
    } else {
        p.parent().filter(|d| d.is_dir()).map(PathBuf::from)
    };
    dir.filter(|d| !d.as_os_str().is_empty())
        .or_else(|| std::env::current_dir().ok())
        .unwrap_or_else(|| PathBuf::from("."))
}

/// Draws the browser window if it is open; opening a volume closes it.
pub fn window(app: &mut WorkstationApp, ctx: &egui::Context) {
    let Some(browser) = app.browser.as_mut() else {
        return;
    };
    let mut open: Option<PathBuf> = None;
    let mut close = false;
    egui::Window::new("Open volume")
        .collapsible(false)
        .resizable(true)
        .default_size([520.0, 420.0])
        .show(ctx, |ui| {
            ui.horizontal(|ui| {
                if ui.button("Up").clicked() {
                    browser.up();
                }
                let l = ui.label("Path");
                let edit = ui
                    .add(egui::TextEdit::singleline(&mut browser.path_text).desired_width(380.0))
                    .labelled_by(l.id);
                if edit.lost_focus() && ui.input(|i| i.key_pressed(Key::Enter)) {
                    open = browser.submit_path();
                }
            });
            ui.separator();
            if let Some(e) = &browser.error {
                ui.label(RichText::new(e).color(theme::ERROR));
            }
            let mut activated = None;
            egui::ScrollArea::vertical()
                .max_height(300.0)
                .auto_shrink([false, false])
                .show(ui, |ui| {
                    if browser.entries.is_empty() && browser.error.is_none() {
                        ui.label(
                            RichText::new("no folders or volume files here").color(theme::DIM),
                        );
                    }
                    for entry in &browser.entries {
                        let shown = match entry.kind {
                            EntryKind::Folder => format!("{}/", entry.name),
                            EntryKind::DicomFolder => format!("{}/  (DICOM)", entry.name),
                            EntryKind::StackFolder => format!("{}/  (TIFF stack)", entry.name),
                            EntryKind::ZarrStore => format!("{}/  (OME-Zarr)", entry.name),
                            EntryKind::Volume => entry.name.clone(),
                        };
                        let selected = browser.selected.as_ref() == Some(&entry.path);
                        let r = ui.selectable_label(selected, shown);
                        if r.clicked() {
                            browser.selected = Some(entry.path.clone());
                        }
                        if r.double_clicked() {
                            activated = Some(entry.clone());
                        }
                    }
                });
            if let Some(e) = activated {
                open = browser.activate(&e);
            }
            ui.separator();
            ui.horizontal(|ui| {
                let target = browser.open_target();
                if ui
                    .add_enabled(target.is_some(), egui::Button::new("Open selected"))
                    .clicked()
                {
                    open = target;
                }
                if ui.button("Cancel").clicked() {
                    close = true;
                }
            });
        });
    if let Some(path) = open {
        app.open_text = path.display().to_string();
        app.browser = None;
        app.send(Command::Open(Source::File(path)));
    } else if close {
        app.browser = None;
    }
}
