//! Commands, effects, and the pure function that applies one to the state.
//!
//! [`apply`] does no I/O and starts no thread: it changes the state and returns the [`Effect`]s
//! (render this, prepare that, cancel the other) that the [`crate::Engine`] carries out. Job results
//! come back as [`Command::Job`] and go through `apply` too, which is where stale ones are dropped.

use std::path::PathBuf;
use std::sync::Arc;

use glam::DVec3;

use ffp_core::anatomy::AnatomicalView;
use ffp_core::{Angles, ImageLattice, Rotation, Volume};
use ffp_fourier::{Cue, PrepareOptions, Preprocess, Spectrum};
use ffp_io::Window;
use ffp_raycast::RayMethod;

use crate::ViewError;
use crate::arcball::{StandardView, angles_of, drag_rotation, turned};
use crate::cue::{CueSettings, light_dragged, renders};
use crate::display::{LutKind, Preset, WindowSetting, WindowTarget, dragged_window};
use crate::source::{Loaded, Source};
use crate::state::{
    Compare, FfpSettings, Frame, JobKind, Level, LiveMethod, Mode, MprPane, PREVIEW_BUDGET_MS,
    SpectrumInfo, State, adapt_preview_scale,
};

/// Which pane an export takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PaneId {
    /// The live projection (the left eye in stereo).
    Live,
    /// The ray-cast refinement.
    Refined,
    /// One MPR pane.
    Mpr(MprPane),
}

impl PaneId {
    /// The pane an "export pane" request takes. In MPR mode: the pane under the mouse if there is
    /// one (a key pressed over a pane), else the `chosen` one. In projection mode: the refinement
    /// when it is shown beside the live view and exists, else the live view.
    #[must_use]
    pub fn for_export(state: &State, hovered: Option<MprPane>, chosen: MprPane) -> Self {
        match (state.mode, state.compare, state.images.refined.is_empty()) {
            (Mode::Mpr, ..) => Self::Mpr(hovered.unwrap_or(chosen)),
            (_, Compare::Refined, false) => Self::Refined,
            _ => Self::Live,
        }
    }

    /// The file name an export of this pane gets (`ffp-mip.png`, `ffp-mpr-axial.png`, ...).
    #[must_use]
    pub fn export_file_name(self, state: &State) -> String {
        match self {
            Self::Live => format!("ffp-{}.png", state.method.name()),
            Self::Refined => format!("ffp-refined-{}.png", state.refine_method.name()),
            Self::Mpr(p) => format!("ffp-mpr-{}.png", p.name().to_lowercase()),
        }
    }
}

/// What the user (or a finished job) asks for.
#[derive(Debug, Clone)]
pub enum Command {
    /// Open a volume (in the background).
    Open(Source),
    /// Set the view angles.
    SetAngles(Angles),
    /// Jump to a standard view.
    StandardView(StandardView),
    /// Jump to an anatomical view of a patient scan (ignored, with a message, for a volume
    /// without orientation).
    AnatomicalView(AnatomicalView),
    /// An arcball drag between two points in normalized pane coordinates (`x` right, `y` down, the
    /// unit circle the ball): previews while dragging.
    Rotate {
        /// Where the pointer was.
        from: [f64; 2],
        /// Where it is.
        to: [f64; 2],
    },
    /// The drag ended or the pointer stopped: render at full quality.
    EndDrag,
    /// Multiply the zoom.
    Zoom(f64),
    /// Move the image by fractions of its fitted size.
    Pan([f64; 2]),
    /// Zoom 1, no pan.
    ResetZoom,
    /// The live renderer.
    SetMethod(LiveMethod),
    /// The refinement's ray method.
    SetRefineMethod(RayMethod),
    /// Ray-cast the current view in the background.
    Refine,
    /// Live, refined or side by side.
    SetCompare(Compare),
    /// Cycle live -> refined -> side by side.
    FlipCompare,
    /// Fourier tolerance (re-prepares).
    SetTolerance(f64),
    /// Threshold before the transform (re-prepares).
    SetThreshold(Option<f32>),
    /// Background removal before the transform (re-prepares).
    SetBackground(Option<f32>),
    /// Hounsfield mapping before the transform (re-prepares).
    SetHounsfield(bool),
    /// Projection or MPR screen.
    SetMode(Mode),
    /// Set a window.
    SetWindow {
        /// Which images.
        target: WindowTarget,
        /// The setting.
        setting: WindowSetting,
    },
    /// A window/level drag by screen pixels, starting from the window on the screen.
    DragWindow {
        /// Which images.
        target: WindowTarget,
        /// Right: wider.
        dx: f64,
        /// Down: higher level.
        dy: f64,
    },
    /// A CT preset for the value window.
    ApplyPreset(Preset),
    /// The look-up table.
    SetLut(LutKind),
    /// Set the crosshair (absolute mm).
    SetCursor([f64; 3]),
    /// Point at image coordinates `s_mm` of an MPR pane: the crosshair moves there in that plane.
    PointInPane {
        /// The pane.
        pane: MprPane,
        /// Image coordinates `(s1, s2)`, mm.
        s_mm: [f64; 2],
    },
    /// Scroll an MPR pane through its slices.
    ScrollPane {
        /// The pane.
        pane: MprPane,
        /// Slices (positive: along the pane's viewing direction).
        steps: i32,
    },
    /// Thick-slab thickness, mm (0: off).
    SetSlab(f64),
    /// How the slab is reduced.
    SetSlabMode(RayMethod),
    /// The depth cue `C`, 0 to 1 (turning it on prepares a spectrum for cued views in the
    /// background if the one on hand is not).
    SetDepthCue(f64),
    /// The light on or off (on, as the depth cue, prepares a spectrum for cued views).
    SetLight(bool),
    /// The light's direction in view coordinates (normalized; it follows the camera).
    SetLightDirection([f64; 3]),
    /// The shading strength, mm.
    SetShade(f64),
    /// A drag that moves the light instead of the volume, between two arcball points as
    /// [`Command::Rotate`]; switches the light on. Previews while dragging.
    DragLight {
        /// Where the pointer was.
        from: [f64; 2],
        /// Where it is.
        to: [f64; 2],
    },
    /// The stereo pair on or off.
    SetStereo(bool),
    /// Angle between the eyes, degrees.
    SetStereoSeparation(f64),
    /// Cine turntable on or off.
    PlayCine(bool),
    /// Degrees per cine frame.
    SetCineStep(f64),
    /// The angle that turns (1, 2, 3).
    SetCineAxis(u8),
    /// Time passed (the UI sends this every frame while the cine plays).
    Tick {
        /// Seconds since the last tick.
        dt_s: f64,
    },
    /// Export a pane to a picture (PNG, or any format of `ffp_io::write_image`).
    ExportPane {
        /// Which pane.
        pane: PaneId,
        /// The file.
        path: PathBuf,
    },
    /// Export a turntable of the live method to an animated GIF (or a stack format).
    ExportCine {
        /// The file.
        path: PathBuf,
        /// Number of frames.
        frames: usize,
    },
    /// Cancel a kind of job.
    Cancel(JobKind),
    /// Cancel every running job.
    CancelAll,
    /// Clear the messages.
    DismissMessages,
    /// A job reported.
    Job(JobEvent),
}

/// What the live renderer uses.
#[derive(Debug, Clone)]
pub enum Renderer {
    /// Fourier projection of this spectrum (of this volume).
    Ffp(Arc<Volume<f32>>, Arc<Spectrum>),
    /// Ray casting of this volume.
    Ray(Arc<Volume<f32>>, RayMethod),
}

/// One MPR pane to render.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaneRequest {
    /// Which pane.
    pub pane: MprPane,
    /// Its orientation.
    pub rotation: Rotation,
    /// Depth of its plane, mm.
    pub depth_mm: f64,
}

/// Work for the engine.
#[derive(Debug, Clone)]
pub enum Effect {
    /// Read or generate a volume.
    Load {
        /// Request number.
        generation: u64,
        /// What.
        source: Source,
    },
    /// Prepare a spectrum.
    Prepare {
        /// Request number.
        generation: u64,
        /// Of this volume.
        volume: Arc<Volume<f32>>,
        /// With these options.
        options: PrepareOptions,
        /// The settings behind the options (returned with the result).
        settings: FfpSettings,
    },
    /// Render the live projection.
    Project {
        /// Request number.
        generation: u64,
        /// How.
        renderer: Renderer,
        /// One rotation, or two for a stereo pair.
        views: Vec<Rotation>,
        /// On this lattice.
        lattice: ImageLattice,
        /// Whether this is a drag preview.
        preview: bool,
        /// The depth cue and light (what the method renders of them).
        cue: Cue,
    },
    /// Ray-cast the views on the same lattice as the live image.
    Refine {
        /// Request number.
        generation: u64,
        /// Of this volume.
        volume: Arc<Volume<f32>>,
        /// The live view's rotations.
        views: Vec<Rotation>,
        /// The live full-quality lattice, or while a drag moves the view its preview at
        /// [`crate::state::REFINE_PREVIEW_SCALE`].
        lattice: ImageLattice,
        /// MIP, sum, MinIP or mean.
        method: RayMethod,
        /// The depth cue and light (what the method renders of them).
        cue: Cue,
        /// Whether this is a drag preview.
        preview: bool,
    },
    /// Render MPR panes.
    Mpr {
        /// Request number.
        generation: u64,
        /// Of this volume.
        volume: Arc<Volume<f32>>,
        /// The panes.
        panes: Vec<PaneRequest>,
        /// On this lattice.
        lattice: ImageLattice,
        /// Thick slab `(thickness mm, reduction)`, or plain slices.
        slab: Option<(f64, RayMethod)>,
    },
    /// Stop a job (its result, if any, is already stale in the state).
    Cancel {
        /// Which kind.
        kind: JobKind,
        /// The generation that was running.
        generation: u64,
    },
    /// Write one picture.
    ExportPicture {
        /// Request number.
        generation: u64,
        /// The file.
        path: PathBuf,
        /// The image.
        frame: Frame,
        /// Its window.
        window: Window,
        /// Its table.
        lut: LutKind,
    },
    /// Render and write a turntable.
    ExportCine {
        /// Request number.
        generation: u64,
        /// The file.
        path: PathBuf,
        /// How.
        renderer: Renderer,
        /// One rotation per frame.
        views: Vec<Rotation>,
        /// On this lattice.
        lattice: ImageLattice,
        /// The depth cue and light (what the method renders of them).
        cue: Cue,
        /// Fixed window, or `None` for one auto window over all frames.
        window: Option<Window>,
        /// Its table.
        lut: LutKind,
        /// Delay between frames, ms.
        frame_delay_ms: u32,
    },
}

/// What a job reports.
#[derive(Debug, Clone)]
pub enum JobEvent {
    /// Progress in `[0, 1]`.
    Progress {
        /// Which kind.
        kind: JobKind,
        /// Which request.
        generation: u64,
        /// Done so far.
        fraction: f32,
    },
    /// A volume was loaded.
    Loaded {
        /// Which request.
        generation: u64,
        /// The volume, or why not.
        result: Result<Box<Loaded>, Arc<ViewError>>,
    },
    /// A spectrum was prepared.
    Prepared {
        /// Which request.
        generation: u64,
        /// The settings it was asked with.
        settings: FfpSettings,
        /// The spectrum, or why not.
        result: Result<Arc<Spectrum>, Arc<ViewError>>,
    },
    /// The live projection was rendered.
    Projected {
        /// Which request.
        generation: u64,
        /// One frame per view, or why not.
        result: Result<Vec<Frame>, Arc<ViewError>>,
    },
    /// A refinement finished.
    Refined {
        /// Which request.
        generation: u64,
        /// One frame per view, or why not.
        result: Result<Vec<Frame>, Arc<ViewError>>,
    },
    /// MPR panes were rendered.
    MprRendered {
        /// Which request.
        generation: u64,
        /// One frame per pane, or why not.
        result: Result<Vec<Frame>, Arc<ViewError>>,
    },
    /// An export finished.
    Exported {
        /// Which request.
        generation: u64,
        /// The file written, or why not.
        result: Result<PathBuf, Arc<ViewError>>,
    },
}

/// Applies one command: changes `state` and returns the work to do. Pure: no I/O, no threads, no
/// clocks (time comes in with [`Command::Tick`]).
pub fn apply(state: &mut State, command: Command) -> Vec<Effect> {
    let mut fx = Vec::new();
    match command {
        Command::Open(source) => {
            cancel_into(state, JobKind::Load, &mut fx);
            let generation = state.jobs.start(JobKind::Load);
            state.loading = Some(source.clone());
            fx.push(Effect::Load { generation, source });
        }
        Command::SetAngles(angles) => {
            state.view.angles = angles;
            view_changed(state, &mut fx);
        }
        Command::StandardView(v) => {
            state.view.angles = v.angles();
            state.view.dragging = false;
            view_changed(state, &mut fx);
        }
        Command::AnatomicalView(v) => match state.anatomical_rotation(v) {
            Some(r) => {
                state.view.angles = angles_of(&r);
                state.view.dragging = false;
                view_changed(state, &mut fx);
            }
            None => state.say(
                Level::Error,
                format!(
                    "no {} view: this volume has no patient orientation (its views are in array axes)",
                    v.name()
                ),
            ),
        },
        Command::Rotate { from, to } => {
            let q = drag_rotation(from, to);
            let r = turned(&state.view.rotation(), q);
            state.view.angles = angles_of(&r);
            state.view.dragging = true;
            view_changed(state, &mut fx);
        }
        Command::EndDrag => {
            if state.view.dragging {
                state.view.dragging = false;
                request_live(state, &mut fx);
                if refine_follows(state) {
                    follow_refine(state, &mut fx);
                }
            }
        }
        Command::Zoom(f) => {
            if f.is_finite() && f > 0.0 {
                let old = state.full_lattice();
                state.view.zoom = (state.view.zoom * f).clamp(0.25, 16.0);
                if state.full_lattice() != old {
                    view_changed(state, &mut fx);
                }
            }
        }
        Command::Pan(d) => {
            if d.iter().all(|x| x.is_finite()) {
                state.view.pan = [0, 1].map(|a| (state.view.pan[a] + d[a]).clamp(-2.0, 2.0));
            }
        }
        Command::ResetZoom => {
            let old = state.full_lattice();
            state.fit_zoom = state.view_fit_zoom();
            state.view.zoom = state.fit_zoom;
            state.view.pan = [0.0, 0.0];
            if state.full_lattice() != old {
                view_changed(state, &mut fx);
            }
        }
        Command::SetMethod(m) => {
            if state.method != m {
                state.method = m;
                // A new method is new content: older images of the old method are stale.
                state.jobs.invalidate(JobKind::Live);
                state.images.live.clear();
                request_live(state, &mut fx);
            }
        }
        Command::SetRefineMethod(m) => {
            if state.refine_method != m {
                state.refine_method = m;
                invalidate_refine(state, &mut fx);
            }
        }
        Command::Refine => {
            cancel_into(state, JobKind::Refine, &mut fx);
            state.images.refined.clear();
            if !request_refine(state, false, &mut fx) {
                state.say(Level::Error, "nothing to refine: no volume is loaded");
            }
        }
        Command::SetCompare(c) => state.compare = c,
        Command::FlipCompare => state.compare = state.compare.next(),
        Command::SetTolerance(t) => {
            if t.is_finite() && t > 0.0 {
                set_ffp(
                    state,
                    FfpSettings {
                        tolerance: t,
                        ..state.ffp
                    },
                    &mut fx,
                );
            }
        }
        Command::SetThreshold(t) => set_ffp(
            state,
            FfpSettings {
                threshold: t.filter(|x| x.is_finite()),
                ..state.ffp
            },
            &mut fx,
        ),
        Command::SetBackground(b) => set_ffp(
            state,
            FfpSettings {
                background: b.filter(|x| x.is_finite()),
                ..state.ffp
            },
            &mut fx,
        ),
        Command::SetHounsfield(h) => {
            set_ffp(
                state,
                FfpSettings {
                    hounsfield: h,
                    ..state.ffp
                },
                &mut fx,
            );
            // A ray-cast sum or mean reads the mapped volume or the raw one: new content.
            let mapped = |m: RayMethod| matches!(m, RayMethod::Sum | RayMethod::Mean);
            if matches!(state.method, LiveMethod::Ray(m) if mapped(m)) {
                state.jobs.invalidate(JobKind::Live);
                state.images.live.clear();
                request_live(state, &mut fx);
            }
            if mapped(state.refine_method) {
                invalidate_refine(state, &mut fx);
            }
        }
        Command::SetMode(m) => {
            if state.mode != m {
                state.mode = m;
                match m {
                    Mode::Mpr => request_mpr(state, &mut fx),
                    Mode::Projection => {
                        if state.images.live.is_empty() || state.view.dragging {
                            state.view.dragging = false;
                        }
                        request_live(state, &mut fx);
                    }
                }
            }
        }
        Command::SetWindow { target, setting } => *state.window_mut(target) = setting,
        Command::DragWindow { target, dx, dy } => {
            if dx.is_finite() && dy.is_finite() {
                let current = shown_window(state, target);
                *state.window_mut(target) = WindowSetting::Fixed(dragged_window(current, dx, dy));
            }
        }
        Command::ApplyPreset(p) => {
            state.value_window = p.window().map_or(WindowSetting::Auto, WindowSetting::Fixed);
        }
        Command::SetLut(l) => state.lut = l,
        Command::SetCursor(p) => {
            if p.iter().all(|x| x.is_finite()) {
                state.mpr.cursor_mm = state.clamp_to_volume(p);
                request_mpr(state, &mut fx);
            }
        }
        Command::PointInPane { pane, s_mm } => {
            if s_mm.iter().all(|x| x.is_finite()) {
                let r = pane.rotation(&state.view.rotation(), state.patient().as_ref());
                let depth = r.view_dir().dot(DVec3::from_array(state.mpr.cursor_mm));
                let p = r.world_from_view(s_mm[0], s_mm[1], depth).to_array();
                state.mpr.cursor_mm = state.clamp_to_volume(p);
                request_mpr(state, &mut fx);
            }
        }
        Command::ScrollPane { pane, steps } => {
            let dir = pane
                .rotation(&state.view.rotation(), state.patient().as_ref())
                .view_dir();
            let step = state.slice_step_mm(dir);
            let p = DVec3::from_array(state.mpr.cursor_mm) + f64::from(steps) * step * dir;
            state.mpr.cursor_mm = state.clamp_to_volume(p.to_array());
            request_mpr(state, &mut fx);
        }
        Command::SetSlab(mm) => {
            if mm.is_finite() && mm >= 0.0 && mm != state.mpr.slab_mm {
                state.mpr.slab_mm = mm;
                request_mpr(state, &mut fx);
            }
        }
        Command::SetSlabMode(m) => {
            if m != state.mpr.slab_mode {
                state.mpr.slab_mode = m;
                if state.mpr.slab_mm > 0.0 {
                    request_mpr(state, &mut fx);
                }
            }
        }
        Command::SetDepthCue(depth_cue) => set_cue(
            state,
            CueSettings {
                depth_cue,
                ..state.cue
            },
            &mut fx,
        ),
        Command::SetLight(light) => set_cue(state, CueSettings { light, ..state.cue }, &mut fx),
        Command::SetLightDirection(direction) => set_cue(
            state,
            CueSettings {
                direction,
                ..state.cue
            },
            &mut fx,
        ),
        Command::SetShade(mm) => set_cue(
            state,
            CueSettings {
                shade_mm: Some(mm),
                ..state.cue
            },
            &mut fx,
        ),
        Command::DragLight { from, to } => {
            // Pointer positions, not typed values: a non-finite one is no drag.
            if from.iter().chain(&to).all(|x| x.is_finite()) {
                let direction = light_dragged(state.cue.direction, from, to);
                state.view.dragging = true;
                set_cue(
                    state,
                    CueSettings {
                        light: true,
                        direction,
                        ..state.cue
                    },
                    &mut fx,
                );
            }
        }
        Command::SetStereo(on) => {
            if state.stereo.on != on {
                state.stereo.on = on;
                view_changed(state, &mut fx);
            }
        }
        Command::SetStereoSeparation(deg) => {
            if deg.is_finite() && deg.abs() <= 30.0 && deg != state.stereo.separation_deg {
                state.stereo.separation_deg = deg;
                if state.stereo.on {
                    view_changed(state, &mut fx);
                }
            }
        }
        Command::PlayCine(on) => {
            let stopped = state.cine.playing && !on;
            state.cine.playing = on;
            state.cine.pending_s = 0.0;
            // The refined pane followed the turning view in preview: now it rests.
            if stopped && refine_follows(state) {
                follow_refine(state, &mut fx);
            }
        }
        Command::SetCineStep(s) => {
            if s.is_finite() && s != 0.0 && s.abs() <= 90.0 {
                state.cine.step_deg = s;
            }
        }
        Command::SetCineAxis(a) => {
            if (1..=3).contains(&a) {
                state.cine.axis = a;
            }
        }
        Command::Tick { dt_s } => {
            if state.cine.playing && dt_s.is_finite() && dt_s > 0.0 {
                state.cine.pending_s += dt_s;
                let period = 1.0 / state.cine.fps.max(1.0);
                let mut turns = 0u32;
                // A nanosecond of slack, so that ticks adding up to a period in decimal count.
                while state.cine.pending_s >= period - 1e-9 {
                    state.cine.pending_s -= period;
                    turns += 1;
                }
                // After a long stall, skip ahead rather than queue a burst of frames.
                state.cine.pending_s = state.cine.pending_s.min(period);
                if turns > 0 {
                    let mut a = state.view.angles.to_array();
                    let i = usize::from(state.cine.axis.clamp(1, 3) - 1);
                    a[i] = (a[i] + f64::from(turns) * state.cine.step_deg).rem_euclid(360.0);
                    state.view.angles = Angles {
                        alpha_deg: a[0],
                        beta_deg: a[1],
                        gamma_deg: a[2],
                    };
                    view_changed(state, &mut fx);
                }
            }
        }
        Command::ExportPane { pane, path } => export_pane(state, pane, path, &mut fx),
        Command::ExportCine { path, frames } => export_cine(state, path, frames, &mut fx),
        Command::Cancel(kind) => {
            if state.jobs.get(kind).running {
                cancel_into(state, kind, &mut fx);
                state.say(Level::Info, format!("{} cancelled", kind.name()));
            }
        }
        Command::CancelAll => {
            for kind in JobKind::ALL {
                if state.jobs.get(kind).running {
                    cancel_into(state, kind, &mut fx);
                    state.say(Level::Info, format!("{} cancelled", kind.name()));
                }
            }
            if state.loading.is_some() && !state.jobs.get(JobKind::Load).running {
                state.loading = None;
            }
        }
        Command::DismissMessages => state.messages.clear(),
        Command::Job(event) => on_job(state, event, &mut fx),
    }
    fx
}

/// The window on the screen for `target`: the fixed one, or the auto window of the image shown.
#[must_use]
pub fn shown_window(state: &State, target: WindowTarget) -> Window {
    let range = state
        .images
        .live
        .iter()
        .chain(&state.images.refined)
        .chain(&state.images.mpr)
        .filter(|f| f.target == target)
        .find_map(|f| f.range);
    state.window(target).resolve(range)
}

/// The window a frame is shown with.
#[must_use]
pub fn frame_window(state: &State, frame: &Frame) -> Window {
    state.window(frame.target).resolve(frame.range)
}

fn cancel_into(state: &mut State, kind: JobKind, fx: &mut Vec<Effect>) {
    if let Some(generation) = state.jobs.invalidate(kind) {
        fx.push(Effect::Cancel { kind, generation });
    }
    if kind == JobKind::Load {
        state.loading = None;
    }
}

/// The view moved: a new live image (preview while dragging), the refinement follows where its
/// pane is on the screen (at half resolution while dragging) and is stale elsewhere, and the
/// oblique MPR pane follows.
fn view_changed(state: &mut State, fx: &mut Vec<Effect>) {
    if refine_follows(state) {
        follow_refine(state, fx);
    } else {
        invalidate_refine(state, fx);
    }
    request_live(state, fx);
    if state.mode == Mode::Mpr {
        request_mpr(state, fx);
    }
}

/// Whether the refined pane follows the view: it is on the screen (refined or side by side) in
/// projection mode.
fn refine_follows(state: &State) -> bool {
    state.mode == Mode::Projection && state.compare != Compare::Live
}

/// A refinement of the view as it is now, as the live pane's progressive images: a preview while
/// a drag or the cine moves the view, the full lattice when it rests. A running full-resolution refinement is of an
/// older view and long, so it is cancelled; a running preview is short and is left to finish and
/// show (a newer result still replaces it, and the worker takes only the newest request).
fn follow_refine(state: &mut State, fx: &mut Vec<Effect>) {
    let running = *state.jobs.get(JobKind::Refine);
    if running.running && !state.refine_preview {
        fx.push(Effect::Cancel {
            kind: JobKind::Refine,
            generation: running.generation,
        });
    }
    let preview = state.view.dragging || state.cine.playing;
    request_refine(state, preview, fx);
}

/// Asks for a refinement of the current views (at the preview lattice if `preview`); false if
/// there is no volume to cast rays through.
fn request_refine(state: &mut State, preview: bool, fx: &mut Vec<Effect>) -> bool {
    let method = state.refine_method;
    let lattice = if preview {
        state.refine_preview_lattice()
    } else {
        state.full_lattice()
    };
    let (Some(volume), Some(lattice)) = (state.ray_volume(method), lattice) else {
        return false;
    };
    let generation = state.jobs.start(JobKind::Refine);
    state.refine_preview = preview;
    fx.push(Effect::Refine {
        generation,
        volume,
        views: state.view_rotations(),
        lattice,
        method,
        cue: refine_cue(state),
        preview,
    });
    true
}

fn invalidate_refine(state: &mut State, fx: &mut Vec<Effect>) {
    cancel_into(state, JobKind::Refine, fx);
    state.images.refined.clear();
}

fn request_live(state: &mut State, fx: &mut Vec<Effect>) {
    if state.mode != Mode::Projection {
        return;
    }
    let preview = state.view.dragging;
    let lattice = if preview {
        state.preview_lattice()
    } else {
        state.full_lattice()
    };
    let Some(lattice) = lattice else { return };
    let renderer = match state.method {
        LiveMethod::Ffp => match (state.volume(), &state.spectrum) {
            (Some(v), Some(s)) => Renderer::Ffp(Arc::clone(v), Arc::clone(s)),
            // Preparing: the image comes when the spectrum does.
            _ => return,
        },
        LiveMethod::Ray(m) => match state.ray_volume(m) {
            Some(v) => Renderer::Ray(v, m),
            None => return,
        },
    };
    let generation = state.jobs.start(JobKind::Live);
    fx.push(Effect::Project {
        generation,
        renderer,
        views: state.view_rotations(),
        lattice,
        preview,
        cue: live_cue(state),
    });
}

/// The cue of the live pane's (and the cine's) views: what the live method renders of it.
fn live_cue(state: &State) -> Cue {
    renders(state.method, &state.view_cue()).0
}

/// The cue of the refinement's views: what its ray method renders of it.
fn refine_cue(state: &State) -> Cue {
    renders(LiveMethod::Ray(state.refine_method), &state.view_cue()).0
}

/// New cue settings, validated: a refused value is a message and changes nothing. The views whose
/// cue changes are rendered again (the live pane, progressively, as a drag does) or made stale
/// (the refinement). Turning the cue on prepares a spectrum for cued views in the background,
/// unless the one on hand or the one being prepared is; meanwhile the views use the one on hand.
/// Turning it off prepares nothing: a spectrum for cued views meets the tolerance on plain views
/// too (its setting's plain prediction is at most its cued one).
fn set_cue(state: &mut State, settings: CueSettings, fx: &mut Vec<Effect>) {
    let settings = match settings.validated() {
        Ok(s) => s,
        Err(e) => {
            state.say(Level::Error, e);
            return;
        }
    };
    if settings == state.cue {
        return;
    }
    let (was_plain, live, refine) = (
        state.view_cue().is_plain(),
        live_cue(state),
        refine_cue(state),
    );
    state.cue = settings;
    if was_plain && !state.view_cue().is_plain() {
        let coming = state.jobs.get(JobKind::Prepare).running && state.ffp.cued;
        if !state.spectrum_cued() && !coming {
            request_prepare(state, fx);
        }
    }
    if live_cue(state) != live {
        request_live(state, fx);
    }
    if refine_cue(state) != refine {
        invalidate_refine(state, fx);
    }
}

fn request_mpr(state: &mut State, fx: &mut Vec<Effect>) {
    if state.mode != Mode::Mpr {
        return;
    }
    let (Some(volume), Some(lattice)) = (state.volume().cloned(), state.base_lattice()) else {
        return;
    };
    let view = state.view.rotation();
    let cursor = DVec3::from_array(state.mpr.cursor_mm);
    let panes = MprPane::ALL
        .iter()
        .map(|&pane| {
            let rotation = pane.rotation(&view, state.patient().as_ref());
            PaneRequest {
                pane,
                rotation,
                depth_mm: rotation.view_dir().dot(cursor),
            }
        })
        .collect();
    let slab = (state.mpr.slab_mm > 0.0).then_some((state.mpr.slab_mm, state.mpr.slab_mode));
    let generation = state.jobs.start(JobKind::Mpr);
    fx.push(Effect::Mpr {
        generation,
        volume,
        panes,
        lattice,
        slab,
    });
}

/// Prepares the spectrum of the settings asked for, for cued views when the cue is on.
fn request_prepare(state: &mut State, fx: &mut Vec<Effect>) {
    cancel_into(state, JobKind::Prepare, fx);
    let Some(volume) = state.volume().cloned() else {
        return;
    };
    state.ffp.cued = !state.view_cue().is_plain();
    let generation = state.jobs.start(JobKind::Prepare);
    fx.push(Effect::Prepare {
        generation,
        volume,
        options: state.ffp.prepare_options(),
        settings: state.ffp,
    });
}

fn set_ffp(state: &mut State, settings: FfpSettings, fx: &mut Vec<Effect>) {
    if settings != state.ffp {
        state.ffp = settings;
        request_prepare(state, fx);
    }
}

fn export_pane(state: &mut State, pane: PaneId, path: PathBuf, fx: &mut Vec<Effect>) {
    let frame = match pane {
        PaneId::Live => state.images.live.first(),
        PaneId::Refined => state.images.refined.first(),
        PaneId::Mpr(p) => state.images.mpr.get(p.index()),
    };
    let Some(frame) = frame.cloned() else {
        state.say(
            Level::Error,
            "nothing to export: that pane has no image yet",
        );
        return;
    };
    let window = frame_window(state, &frame);
    let generation = state.jobs.start(JobKind::Export);
    fx.push(Effect::ExportPicture {
        generation,
        path,
        frame,
        window,
        lut: state.lut,
    });
}

fn export_cine(state: &mut State, path: PathBuf, frames: usize, fx: &mut Vec<Effect>) {
    if frames == 0 || frames > 3600 {
        state.say(Level::Error, "a cine has 1 to 3600 frames");
        return;
    }
    let ray = match state.method {
        LiveMethod::Ray(m) => state.ray_volume(m).map(|v| Renderer::Ray(v, m)),
        LiveMethod::Ffp => None,
    };
    let renderer = match (state.method, &state.spectrum, state.volume(), ray) {
        (LiveMethod::Ffp, Some(s), Some(v), _) => Renderer::Ffp(Arc::clone(v), Arc::clone(s)),
        (LiveMethod::Ray(_), _, _, Some(r)) => r,
        _ => {
            state.say(
                Level::Error,
                "nothing to export yet: the volume is not ready",
            );
            return;
        }
    };
    let Some(lattice) = state.base_lattice() else {
        return;
    };
    let start = state.view.angles.to_array();
    let i = usize::from(state.cine.axis.clamp(1, 3) - 1);
    let step = 360.0 / frames as f64;
    let views = (0..frames)
        .map(|k| {
            let mut a = start;
            let turn = step * k as f64;
            a[i] += turn;
            Rotation::from_angles(Angles {
                alpha_deg: a[0],
                beta_deg: a[1],
                gamma_deg: a[2],
            })
        })
        .collect();
    let target = state.method.window_target();
    let window = match state.window(target) {
        WindowSetting::Fixed(w) => Some(*w),
        WindowSetting::Auto => None,
    };
    cancel_into(state, JobKind::Export, fx);
    let generation = state.jobs.start(JobKind::Export);
    let frame_delay_ms = (1000.0 / state.cine.fps.max(1.0)).round() as u32;
    fx.push(Effect::ExportCine {
        generation,
        path,
        renderer,
        views,
        lattice,
        cue: live_cue(state),
        window,
        lut: state.lut,
        frame_delay_ms,
    });
}

/// Accepts a result of an exact kind: only the latest request counts.
fn accept_exact(state: &mut State, kind: JobKind, generation: u64) -> bool {
    let s = state.jobs.get_mut(kind);
    if generation == s.generation && s.running {
        s.running = false;
        s.progress = None;
        true
    } else {
        s.dropped += 1;
        false
    }
}

/// Accepts a result of a progressive kind: newer than what is shown and not older than the floor.
fn accept_progressive(state: &mut State, kind: JobKind, generation: u64) -> bool {
    let s = state.jobs.get_mut(kind);
    if generation >= s.floor && generation > s.shown {
        s.shown = generation;
        if generation == s.generation {
            s.running = false;
            s.progress = None;
        }
        true
    } else {
        s.dropped += 1;
        false
    }
}

fn report_error(state: &mut State, what: &str, e: &ViewError) {
    if !e.is_cancel() {
        state.say(Level::Error, format!("{what}: {e}"));
    }
}

fn on_job(state: &mut State, event: JobEvent, fx: &mut Vec<Effect>) {
    match event {
        JobEvent::Progress {
            kind,
            generation,
            fraction,
        } => {
            let s = state.jobs.get_mut(kind);
            if s.generation == generation && s.running {
                s.progress = Some(fraction.clamp(0.0, 1.0));
            }
        }
        JobEvent::Loaded { generation, result } => {
            if !accept_exact(state, JobKind::Load, generation) {
                return;
            }
            state.loading = None;
            match result {
                Ok(loaded) => {
                    state.jobs.get_mut(JobKind::Load).last_ms = Some(loaded.load_ms);
                    for n in &loaded.notes {
                        state.say(Level::Info, n.clone());
                    }
                    // A CT's transparent projections map HU to attenuation from the start;
                    // anything else starts without (the setting is the volume's, not sticky).
                    state.ffp.hounsfield = loaded.ct.is_ct;
                    if loaded.ct.is_ct {
                        state.say(
                            Level::Info,
                            format!(
                                "a CT ({}): Hounsfield units mapped to attenuation for ffp, sum \
                                 and mean (untick \"Hounsfield to attenuation\" to keep them)",
                                loaded.ct.why
                            ),
                        );
                    }
                    state.attenuation = None;
                    state.loaded = Some(*loaded);
                    // A patient scan (loaded in RAS+ order) opens on the anterior view, as a
                    // chest radiograph is hung; anything else keeps the view it had.
                    let anterior = state.anatomical_rotation(AnatomicalView::Anterior);
                    if let Some(r) = anterior {
                        state.view.angles = angles_of(&r);
                        state.say(
                            Level::Info,
                            "a patient scan: first view anterior (the patient's right on the \
                             image's left); the View buttons name the other sides",
                        );
                    }
                    state.spectrum = None;
                    state.spectrum_info = None;
                    state.images = crate::state::Images::default();
                    state.mpr.cursor_mm = [0.0; 3];
                    state.projection_window = WindowSetting::Auto;
                    // Fill the pane with the object in this view, not with its box (a CT's air
                    // mapped away).
                    state.object_box = state.volume().map(|v| {
                        crate::state::object_box(
                            v,
                            &Preprocess {
                                hounsfield: state.ffp.hounsfield,
                                ..Preprocess::default()
                            },
                        )
                    });
                    state.fit_zoom = state.view_fit_zoom();
                    state.view.zoom = state.fit_zoom;
                    state.view.pan = [0.0; 2];
                    state.view.dragging = false;
                    for k in [JobKind::Live, JobKind::Refine, JobKind::Mpr] {
                        cancel_into(state, k, fx);
                    }
                    if state.base_lattice().is_none() {
                        // Spacings so far apart (1e10 x 1e-30 mm) that no image of the smallest
                        // one covers the volume: say so instead of showing nothing.
                        let s = state.volume().map(|v| v.spacing().mm()).unwrap_or_default();
                        state.say(
                            Level::Error,
                            format!(
                                "cannot show this volume: an image of pixels of its smallest spacing ({:?} mm) covering it would have more than {} pixels",
                                s.iter().copied().fold(f64::INFINITY, f64::min),
                                ffp_core::lattice::MAX_IMAGE_PIXELS
                            ),
                        );
                    }
                    request_prepare(state, fx);
                    request_live(state, fx);
                    request_mpr(state, fx);
                }
                Err(e) => report_error(state, "cannot open", &e),
            }
        }
        JobEvent::Prepared {
            generation,
            settings,
            result,
        } => {
            if !accept_exact(state, JobKind::Prepare, generation) {
                return;
            }
            match result {
                Ok(spectrum) => {
                    state.jobs.get_mut(JobKind::Prepare).last_ms =
                        Some(spectrum.report().prepare_ms);
                    state.spectrum_info = Some(SpectrumInfo {
                        settings,
                        report: spectrum.report().clone(),
                        predicted_error: spectrum.setting().predicted_error,
                    });
                    state.spectrum = Some(spectrum);
                    if state.method == LiveMethod::Ffp {
                        // Images of the old spectrum are superseded by this request.
                        state.jobs.invalidate(JobKind::Live);
                        request_live(state, fx);
                    }
                }
                Err(e) => report_error(state, "cannot prepare the Fourier projection", &e),
            }
        }
        JobEvent::Projected { generation, result } => {
            if !accept_progressive(state, JobKind::Live, generation) {
                return;
            }
            match result {
                Ok(frames) => {
                    let ms: f64 = frames.iter().map(|f| f.ms).sum();
                    let preview = frames.first().is_some_and(|f| f.preview);
                    if preview {
                        state.view.preview_scale =
                            adapt_preview_scale(state.view.preview_scale, ms, PREVIEW_BUDGET_MS);
                    }
                    state.jobs.get_mut(JobKind::Live).last_ms = Some(ms);
                    state.images.live = frames;
                }
                Err(e) => report_error(state, "cannot render the projection", &e),
            }
        }
        JobEvent::Refined { generation, result } => {
            // Progressive, as the live pane: while a drag moves the view, each finished preview
            // is shown until a newer one replaces it.
            if !accept_progressive(state, JobKind::Refine, generation) {
                return;
            }
            match result {
                Ok(frames) => {
                    state.jobs.get_mut(JobKind::Refine).last_ms =
                        Some(frames.iter().map(|f| f.ms).sum());
                    state.images.refined = frames;
                    if state.compare == Compare::Live {
                        state.compare = Compare::SideBySide;
                    }
                }
                Err(e) => report_error(state, "cannot ray-cast the view", &e),
            }
        }
        JobEvent::MprRendered { generation, result } => {
            if !accept_progressive(state, JobKind::Mpr, generation) {
                return;
            }
            match result {
                Ok(frames) => {
                    state.jobs.get_mut(JobKind::Mpr).last_ms =
                        Some(frames.iter().map(|f| f.ms).sum());
                    state.images.mpr = frames;
                }
                Err(e) => report_error(state, "cannot render the MPR panes", &e),
            }
        }
        JobEvent::Exported { generation, result } => {
            if !accept_exact(state, JobKind::Export, generation) {
                return;
            }
            match result {
                Ok(path) => state.say(Level::Info, format!("saved {}", path.display())),
                Err(e) => report_error(state, "cannot export", &e),
            }
        }
    }
}
