//! The workstation app: one egui frame reads the state, draws it, and dispatches commands.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use egui::{Color32, ColorImage, Key, RichText, TextureHandle, TextureOptions};

use ffp_io::Window;
use ffp_view::display::colorize;
use ffp_view::{
    Command, FileBrowser, Frame, JobKind, Level, LutKind, Mode, MprPane, PaneId, Source,
    StandardView, Workstation, frame_window,
};

use super::{browser, panes, side, theme};

/// How long the pointer must rest during a drag before the full-quality image is rendered.
pub const STILL_AFTER: Duration = Duration::from_millis(150);

/// What a texture was made from, so it is rebuilt only when the pixels, window or LUT change.
#[derive(Clone, Copy, PartialEq)]
struct TextureKey {
    data: usize,
    len: usize,
    window: [u64; 2],
    lut: LutKind,
}

/// Textures of the panes, by slot name.
#[derive(Default)]
pub struct Textures {
    slots: HashMap<&'static str, (TextureKey, TextureHandle)>,
    rgba: Vec<u8>,
    /// Time spent colorizing and uploading this frame, ms.
    pub upload_ms: f64,
}

impl Textures {
    /// The texture of `frame` in `slot`, made or updated as needed.
    pub fn get(
        &mut self,
        ctx: &egui::Context,
        slot: &'static str,
        frame: &Frame,
        window: Window,
        lut: LutKind,
    ) -> TextureHandle {
        let key = TextureKey {
            data: Arc::as_ptr(&frame.data).cast::<f32>() as usize,
            len: frame.data.len(),
            window: [window.center.to_bits(), window.width.to_bits()],
            lut,
        };
        if let Some((k, h)) = self.slots.get(slot)
            && *k == key
        {
            return h.clone();
        }
        let t = Instant::now();
        colorize(&frame.data, window, lut, &mut self.rgba);
        let image = ColorImage::from_rgba_unmultiplied(frame.lattice.size(), &self.rgba);
        let handle = match self.slots.get_mut(slot) {
            Some((k, h)) => {
                h.set(image, TextureOptions::LINEAR);
                *k = key;
                h.clone()
            }
            None => {
                let h = ctx.load_texture(slot, image, TextureOptions::LINEAR);
                self.slots.insert(slot, (key, h.clone()));
                h
            }
        };
        self.upload_ms += t.elapsed().as_secs_f64() * 1e3;
        handle
    }
}

/// The pointer's drag, for the arcball and for "the mouse stopped".
#[derive(Default)]
pub struct DragTrack {
    /// When the pointer last moved during the drag.
    pub last_move: Option<Instant>,
}

/// The workstation window's state: the model plus what only the screen needs.
pub struct WorkstationApp {
    /// The model (state and background jobs).
    pub ws: Workstation,
    /// Pane textures.
    pub textures: Textures,
    /// The "Open" field.
    pub open_text: String,
    /// Where exports go.
    pub export_dir: String,
    /// The MPR pane "Export pane PNG" takes when the mouse is over no pane.
    pub export_mpr: MprPane,
    /// The MPR pane under the mouse in the last frame (the E key exports it).
    pub hovered_mpr: Option<MprPane>,
    /// The "Open…" file browser, while its window is open.
    pub browser: Option<FileBrowser>,
    /// Drag bookkeeping.
    pub drag: DragTrack,
    /// Our own work in the last frame, ms (the 50 ms budget is checked against this).
    pub ui_ms: f64,
    /// The worst frame so far, ms.
    pub worst_ui_ms: f64,
    last_tick: Option<Instant>,
}

impl WorkstationApp {
    /// A new app whose jobs run within `limits`; opens `input` (if given) in the background.
    pub fn with_limits(ctx: &egui::Context, input: Option<&str>, limits: ffp_core::Limits) -> Self {
        theme::apply(ctx);
        let repaint = ctx.clone();
        let mut ws = Workstation::with_limits(Arc::new(move || repaint.request_repaint()), limits);
        let open_text = input.unwrap_or(Source::DEFAULT).to_owned();
        if let Some(i) = input {
            ws.dispatch(Command::Open(Source::parse(i)));
        }
        Self {
            ws,
            textures: Textures::default(),
            open_text,
            export_dir: std::env::temp_dir().display().to_string(),
            export_mpr: MprPane::Oblique,
            hovered_mpr: None,
            browser: None,
            drag: DragTrack::default(),
            ui_ms: 0.0,
            worst_ui_ms: 0.0,
            last_tick: None,
        }
    }

    /// Exports the pane [`PaneId::for_export`] picks (the hovered MPR pane, else the chosen one)
    /// into the export folder.
    pub fn export_pane(&mut self, hovered: Option<MprPane>) {
        let s = &self.ws.state;
        let pane = PaneId::for_export(s, hovered, self.export_mpr);
        let path = std::path::PathBuf::from(&self.export_dir).join(pane.export_file_name(s));
        self.send(Command::ExportPane { pane, path });
    }

    /// Dispatches a command to the model.
    pub fn send(&mut self, c: Command) {
        self.ws.dispatch(c);
    }

    /// Draws one frame.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let start = Instant::now();
        self.textures.upload_ms = 0.0;
        self.ws.pump();
        let ctx = ui.ctx().clone();
        self.keys(&ctx);
        self.dropped_files(&ctx);
        self.cine_clock(&ctx);

        egui::Panel::top("top").show(ui, |ui| self.top_bar(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.status_bar(ui));
        egui::Panel::right("controls")
            .resizable(false)
            .exact_size(310.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    ui.set_max_width(290.0);
                    ui.spacing_mut().combo_width = 110.0;
                    side::controls(self, ui);
                });
            });
        egui::CentralPanel::no_frame()
            .frame(egui::Frame::NONE.fill(theme::VIEW_BG))
            .show(ui, |ui| match self.ws.state.mode {
                Mode::Projection => panes::projection(self, ui),
                Mode::Mpr => panes::mpr(self, ui),
            });
        browser::window(self, &ctx);

        if self.ws.state.jobs.busy() {
            // Progress bars move between job events too.
            ctx.request_repaint_after(Duration::from_millis(100));
        }
        self.ui_ms = start.elapsed().as_secs_f64() * 1e3;
        self.worst_ui_ms = self.worst_ui_ms.max(self.ui_ms);
    }

    /// Opens the "Open…" browser at the folder of the current input.
    pub fn open_browser(&mut self) {
        self.browser = Some(FileBrowser::new(&browser::start_dir(&self.open_text)));
    }

    fn keys(&mut self, ctx: &egui::Context) {
        // Ctrl+O before the single keys, and consumed, so that it is not also O (oblique view).
        if ctx.input_mut(|i| i.consume_key(egui::Modifiers::COMMAND, Key::O)) {
            self.open_browser();
        }
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let pressed = |k: Key| ctx.input(|i| i.key_pressed(k));
        if self.browser.is_some() {
            // The browser is modal enough: Esc closes it, and keys do not change the view behind.
            if pressed(Key::Escape) {
                self.browser = None;
            }
            return;
        }
        let views = [
            (Key::A, StandardView::Axial),
            (Key::C, StandardView::Coronal),
            (Key::S, StandardView::Sagittal),
            (Key::O, StandardView::Oblique),
        ];
        for (k, v) in views {
            if pressed(k) {
                self.send(Command::StandardView(v));
            }
        }
        if pressed(Key::R) {
            self.send(Command::Refine);
        }
        if pressed(Key::F) {
            self.send(Command::FlipCompare);
        }
        if pressed(Key::M) {
            let m = match self.ws.state.mode {
                Mode::Projection => Mode::Mpr,
                Mode::Mpr => Mode::Projection,
            };
            self.send(Command::SetMode(m));
        }
        if pressed(Key::Space) {
            let on = !self.ws.state.cine.playing;
            self.send(Command::PlayCine(on));
        }
        if pressed(Key::Escape) {
            self.send(Command::CancelAll);
        }
        if pressed(Key::E) {
            let hovered = self.hovered_mpr;
            self.export_pane(hovered);
        }
        if pressed(Key::Num0) {
            self.send(Command::ResetZoom);
        }
        if pressed(Key::Plus) || pressed(Key::Equals) {
            self.send(Command::Zoom(1.25));
        }
        if pressed(Key::Minus) {
            self.send(Command::Zoom(0.8));
        }
    }

    fn dropped_files(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        let path = dropped
            .iter()
            .map(|f| f.path().to_path_buf())
            .find(|p| !p.as_os_str().is_empty());
        if let Some(path) = path {
            self.open_text = path.display().to_string();
            self.send(Command::Open(Source::File(path)));
        }
    }

    fn cine_clock(&mut self, ctx: &egui::Context) {
        let now = Instant::now();
        if self.ws.state.cine.playing {
            if let Some(t) = self.last_tick {
                let dt_s = (now - t).as_secs_f64();
                self.send(Command::Tick { dt_s });
            }
            self.last_tick = Some(now);
            ctx.request_repaint_after(Duration::from_millis(10));
        } else {
            self.last_tick = None;
        }
    }

    fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.label(RichText::new("ffp").strong().color(theme::ACCENT));
            let label = ui.label("Input");
            let edit = ui
                .add(
                    egui::TextEdit::singleline(&mut self.open_text)
                        .desired_width(320.0)
                        .hint_text("phantom:shepp-logan:128 or a file / DICOM folder"),
                )
                .labelled_by(label.id);
            let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(Key::Enter));
            if ui.button("Open").clicked() || enter {
                let s = Source::parse(&self.open_text);
                self.send(Command::Open(s));
            }
            if ui
                .button("Open…")
                .on_hover_text("Browse for a volume file or DICOM folder (Ctrl+O)")
                .clicked()
            {
                self.open_browser();
            }
            ui.separator();
            let mode = self.ws.state.mode;
            if ui
                .selectable_label(mode == Mode::Projection, "Projection")
                .clicked()
            {
                self.send(Command::SetMode(Mode::Projection));
            }
            if ui.selectable_label(mode == Mode::Mpr, "MPR").clicked() {
                self.send(Command::SetMode(Mode::Mpr));
            }
            ui.separator();
            if let Some(l) = &self.ws.state.loaded {
                let d = l.volume.dims().get();
                let s = l.volume.spacing().mm();
                ui.label(
                    RichText::new(format!(
                        "{}  {}x{}x{}  {:.2}x{:.2}x{:.2} mm  {}",
                        l.source.label(),
                        d[0],
                        d[1],
                        d[2],
                        s[0],
                        s[1],
                        s[2],
                        l.format
                    ))
                    .color(theme::DIM),
                );
            } else if self.ws.state.loading.is_none() {
                ui.label(
                    RichText::new("no volume: type a phantom or a path, or drop a file")
                        .color(theme::DIM),
                );
            }
        });
    }

    fn status_bar(&mut self, ui: &mut egui::Ui) {
        let s = &self.ws.state;
        // Jobs with progress and cancel.
        let mut cancel = None;
        for kind in JobKind::ALL {
            let j = s.jobs.get(kind);
            if j.running && kind != JobKind::Live && kind != JobKind::Mpr {
                ui.horizontal(|ui| {
                    ui.label(kind.name());
                    let bar = match j.progress {
                        Some(p) => egui::ProgressBar::new(p).show_percentage(),
                        None => egui::ProgressBar::new(0.0).animate(true),
                    };
                    ui.add(bar.desired_width(220.0));
                    if ui.button(format!("Cancel {}", kind.name())).clicked() {
                        cancel = Some(kind);
                    }
                });
            }
        }
        if let Some(src) = &s.loading {
            ui.label(format!("opening {}", src.label()));
        }
        let mut dismiss = false;
        if !s.messages.is_empty() {
            ui.horizontal_wrapped(|ui| {
                if let Some(m) = s.messages.last() {
                    let color = match m.level {
                        Level::Error => theme::ERROR,
                        Level::Info => theme::DIM,
                    };
                    ui.label(RichText::new(&m.text).color(color));
                }
                dismiss = ui.small_button("Dismiss").clicked();
            });
        }
        ui.horizontal_wrapped(|ui| {
            ui.label(RichText::new(status_line(&self.ws, self.ui_ms)).monospace());
        });
        if let Some(k) = cancel {
            self.send(Command::Cancel(k));
        }
        if dismiss {
            self.send(Command::DismissMessages);
        }
    }
}

impl eframe::App for WorkstationApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        WorkstationApp::ui(self, ui);
    }
}

/// The always-visible line: angles, method, frame time, accuracy, the depth cue and light (and
/// which spectrum and panes show them), what was skipped.
#[must_use]
pub fn status_line(ws: &Workstation, ui_ms: f64) -> String {
    let s = &ws.state;
    let a = s.view.angles;
    let mut parts = vec![format!(
        "rot {:.1}, {:.1}, {:.1} deg",
        a.alpha_deg, a.beta_deg, a.gamma_deg
    )];
    parts.push(format!("method {}", s.method.name()));
    // The frame time of each pane on the screen (the refined one follows a drag at half
    // resolution too).
    let timed = |f: &Frame| {
        let [m1, m2] = f.lattice.size();
        format!(
            "{} {:.1} ms {}x{}{}",
            f.method,
            f.ms,
            m1,
            m2,
            if f.preview { " (preview)" } else { "" }
        )
    };
    if let Some(f) = s.images.live.first() {
        parts.push(timed(f));
    }
    if let Some(f) = s.images.refined.first() {
        parts.push(format!("refined {}", timed(f)));
    }
    match &s.spectrum_info {
        Some(i) => {
            let r = &i.report;
            let predicted = i
                .predicted_error
                .map_or(String::new(), |e| format!(", predicted {e:.1e}"));
            let skipped =
                100.0 * r.voxels_skipped as f64 / s.volume().map_or(1.0, |v| v.dims().len() as f64);
            parts.push(format!(
                "tol {:.0e}: {} w{} x{:.2}{predicted}, prepared {:.0} ms, {skipped:.0}% voxels outside support skipped",
                i.settings.tolerance, r.kernel, r.width, r.sigma, r.prepare_ms
            ));
        }
        None => parts.push(format!("tol {:.0e}", s.ffp.tolerance)),
    }
    if let Some(cue) = ffp_view::cue::status(s) {
        parts.push(cue);
    }
    if let Some(f) = s.images.live.first().filter(|f| !f.skipped.is_empty()) {
        parts.push(f.skipped.clone());
    }
    parts.push(format!("ui {ui_ms:.1} ms"));
    parts.join("  |  ")
}

/// The window a frame is shown with in the app.
pub fn window_of(app: &WorkstationApp, f: &Frame) -> Window {
    frame_window(&app.ws.state, f)
}

/// Text colour for a pane caption.
pub const CAPTION: Color32 = Color32::from_gray(210);
