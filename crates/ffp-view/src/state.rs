//! The workstation state: plain data that the UI reads and [`crate::apply`] changes.

use std::sync::Arc;

use glam::DVec3;

use ffp_core::anatomy::{AnatomicalView, EdgeLetters, PatientFrame};
use ffp_core::lattice::covering_size;
use ffp_core::{Angles, ImageLattice, Rotation, Volume};
use ffp_fourier::{Accuracy, Cue, PrepareOptions, PrepareReport, Preprocess, Spectrum};
use ffp_raycast::RayMethod;

use crate::arcball::{StandardView, turned_about_vertical};
use crate::cue::CueSettings;
use crate::display::{LutKind, WindowSetting, WindowTarget};
use crate::source::{Loaded, Source};

/// Frame time the adaptive preview aims for while dragging, ms (leaves room in a 60 Hz frame for the
/// upload and the UI).
pub const PREVIEW_BUDGET_MS: f64 = 25.0;
/// The coarsest preview, as a fraction of the full lattice per axis.
pub const MIN_PREVIEW_SCALE: f64 = 0.125;
/// The refined pane's image while a drag moves it, as a fraction of the full lattice per axis:
/// half resolution in each direction, a quarter of the rays.
pub const REFINE_PREVIEW_SCALE: f64 = 0.5;
/// The most pixels per axis a zoomed full-quality image gets.
pub const MAX_IMAGE_SIDE: usize = 1024;

/// What renders the projection pane live.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LiveMethod {
    /// Fourier projection (transparent), from the prepared spectrum.
    Ffp,
    /// Ray casting with this method.
    Ray(RayMethod),
}

impl LiveMethod {
    /// The name on the screen and in `--method`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Ffp => "ffp",
            Self::Ray(m) => m.name(),
        }
    }

    /// Which window its images use.
    #[must_use]
    pub fn window_target(self) -> WindowTarget {
        ray_target(match self {
            Self::Ffp => RayMethod::Sum,
            Self::Ray(m) => m,
        })
    }
}

/// The window a ray method's images use: sums are projections, the rest are values.
#[must_use]
pub fn ray_target(m: RayMethod) -> WindowTarget {
    match m {
        RayMethod::Sum => WindowTarget::Projection,
        _ => WindowTarget::Value,
    }
}

/// Which screen the workstation shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The projection view.
    Projection,
    /// Four MPR panes.
    Mpr,
}

/// What the projection pane shows once a refinement exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compare {
    /// The live (Fourier) image.
    Live,
    /// The ray-cast refinement.
    Refined,
    /// Both, side by side, each with its time.
    SideBySide,
}

impl Compare {
    /// The next one in the flip cycle.
    #[must_use]
    pub fn next(self) -> Self {
        match self {
            Self::Live => Self::Refined,
            Self::Refined => Self::SideBySide,
            Self::SideBySide => Self::Live,
        }
    }
}

/// The four MPR panes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MprPane {
    /// Slices across the third array axis; of a patient scan, axial slices as they are read (seen
    /// from the feet: anterior up, the patient's right on the left).
    Axial,
    /// Slices across the second array axis; of a patient scan, coronal slices seen from the front.
    Coronal,
    /// Slices across the first array axis; of a patient scan, sagittal slices seen from the
    /// patient's left (anterior on the left).
    Sagittal,
    /// Slices across the projection's viewing direction.
    Oblique,
}

impl MprPane {
    /// All panes in screen order (left to right, top to bottom).
    pub const ALL: [Self; 4] = [Self::Axial, Self::Coronal, Self::Sagittal, Self::Oblique];

    /// The pane's slice orientation; the oblique pane follows the projection view. With a
    /// patient frame (a scan with orientation, in RAS+ order) the axial, coronal and sagittal
    /// panes are the inferior, anterior and left views, as clinical viewers show them.
    #[must_use]
    pub fn rotation(self, view: &Rotation, patient: Option<&PatientFrame>) -> Rotation {
        let anatomical = match self {
            Self::Axial => Some(AnatomicalView::Inferior),
            Self::Coronal => Some(AnatomicalView::Anterior),
            Self::Sagittal => Some(AnatomicalView::Left),
            Self::Oblique => None,
        };
        if let (Some(p), Some(a)) = (patient, anatomical)
            && let Ok(r) = p.rotation(a)
        {
            return r;
        }
        match self {
            Self::Axial => Rotation::from_angles(StandardView::Axial.angles()),
            Self::Coronal => Rotation::from_angles(StandardView::Coronal.angles()),
            Self::Sagittal => Rotation::from_angles(StandardView::Sagittal.angles()),
            Self::Oblique => *view,
        }
    }

    /// Its name on the screen.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Axial => "Axial",
            Self::Coronal => "Coronal",
            Self::Sagittal => "Sagittal",
            Self::Oblique => "Oblique",
        }
    }

    /// Its index in [`MprPane::ALL`].
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }
}

/// A rendered image with everything needed to show, compare and export it.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Pixels, row-major `M2` rows of `M1`.
    pub data: Arc<[f32]>,
    /// The lattice it was rendered on.
    pub lattice: ImageLattice,
    /// The rotation it was rendered at.
    pub rotation: Rotation,
    /// What made it (`ffp`, `mip`, `mpr`, `slab mip`, ...).
    pub method: String,
    /// Which window applies.
    pub target: WindowTarget,
    /// Min and max of its finite values.
    pub range: Option<(f32, f32)>,
    /// Render time, ms.
    pub ms: f64,
    /// Whether it is a preview (coarser lattice while dragging).
    pub preview: bool,
    /// What the renderer skipped, for the status line.
    pub skipped: String,
    /// The depth cue and light it was rendered with (plain for what takes none).
    pub cue: Cue,
}

/// Settings of the Fourier preparation; changing them re-prepares the spectrum in the background.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FfpSettings {
    /// Relative L2 error allowed against the exact discrete answer.
    pub tolerance: f64,
    /// Values below this become 0 before the transform.
    pub threshold: Option<f32>,
    /// This level is subtracted (negatives become 0) before the transform.
    pub background: Option<f32>,
    /// Map Hounsfield units to attenuation before the transform.
    pub hounsfield: bool,
    /// Prepared for depth-cued views ([`PrepareOptions::depth_cue`]): the tolerance then holds
    /// for cued views too (and still for plain ones). Set when a preparation starts while the cue
    /// is on, not by the user.
    pub cued: bool,
}

impl Default for FfpSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-3,
            threshold: None,
            background: None,
            hounsfield: false,
            cued: false,
        }
    }
}

impl FfpSettings {
    /// The preparation options these settings give.
    #[must_use]
    pub fn prepare_options(&self) -> PrepareOptions {
        PrepareOptions {
            accuracy: Accuracy::Tolerance(self.tolerance),
            preprocess: Preprocess {
                threshold: self.threshold,
                background: self.background,
                hounsfield: self.hounsfield,
            },
            depth_cue: self.cued,
            ..PrepareOptions::default()
        }
    }
}

/// What the spectrum preparation chose and skipped, for the status line.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectrumInfo {
    /// The settings it was prepared with.
    pub settings: FfpSettings,
    /// Its report.
    pub report: PrepareReport,
    /// The error the calibration predicts, if known.
    pub predicted_error: Option<f64>,
}

/// The projection view's geometry and interaction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewState {
    /// The view angles (the truth; the rotation follows from them, exactly as `--rot` does).
    pub angles: Angles,
    /// Display zoom (1: the image fits the pane).
    pub zoom: f64,
    /// Display pan, as fractions of the fitted image size.
    pub pan: [f64; 2],
    /// Whether the user is dragging (previews) or not (full quality).
    pub dragging: bool,
    /// The preview lattice's scale per axis, adapted to keep the frame time.
    pub preview_scale: f64,
}

impl Default for ViewState {
    fn default() -> Self {
        Self {
            angles: StandardView::Oblique.angles(),
            zoom: 1.0,
            pan: [0.0, 0.0],
            dragging: false,
            preview_scale: 0.5,
        }
    }
}

impl ViewState {
    /// The view rotation.
    #[must_use]
    pub fn rotation(&self) -> Rotation {
        Rotation::from_angles(self.angles)
    }
}

/// MPR browsing: the linked crosshair and the thick slab.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MprState {
    /// The crosshair point in absolute mm (the origin is the centre voxel).
    pub cursor_mm: [f64; 3],
    /// Slab thickness in mm (0: a plain slice).
    pub slab_mm: f64,
    /// How a thick slab is reduced.
    pub slab_mode: RayMethod,
}

impl Default for MprState {
    fn default() -> Self {
        Self {
            cursor_mm: [0.0; 3],
            slab_mm: 0.0,
            slab_mode: RayMethod::Mip,
        }
    }
}

/// The stereo pair: two views turned about the screen's vertical axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stereo {
    /// Whether the pair is shown.
    pub on: bool,
    /// Angle between the two eyes, degrees.
    pub separation_deg: f64,
}

impl Default for Stereo {
    fn default() -> Self {
        Self {
            on: false,
            separation_deg: 6.0,
        }
    }
}

/// The cine turntable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cine {
    /// Whether it is turning.
    pub playing: bool,
    /// The angle that turns: 1 (alpha), 2 (beta) or 3 (gamma), as `ffp cine --axis`.
    pub axis: u8,
    /// Degrees per frame.
    pub step_deg: f64,
    /// Frames per second.
    pub fps: f64,
    /// Time not yet turned into frames, seconds.
    pub pending_s: f64,
}

impl Default for Cine {
    fn default() -> Self {
        Self {
            playing: false,
            axis: 2,
            step_deg: 5.0,
            fps: 20.0,
            pending_s: 0.0,
        }
    }
}

/// The kinds of background job.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JobKind {
    /// Reading or generating a volume.
    Load,
    /// Preparing the spectrum.
    Prepare,
    /// Rendering the live projection (preview or full).
    Live,
    /// Ray-cast refinement of the current view.
    Refine,
    /// The MPR panes.
    Mpr,
    /// Writing a picture or a cine.
    Export,
}

impl JobKind {
    /// Every kind.
    pub const ALL: [Self; 6] = [
        Self::Load,
        Self::Prepare,
        Self::Live,
        Self::Refine,
        Self::Mpr,
        Self::Export,
    ];

    /// Its name on the screen.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Load => "loading",
            Self::Prepare => "preparing spectrum",
            Self::Live => "projection",
            Self::Refine => "ray casting",
            Self::Mpr => "MPR",
            Self::Export => "export",
        }
    }
}

/// The bookkeeping of one kind of job.
///
/// Generations only grow. A job's result is kept only if it is not stale: for exact kinds (load,
/// prepare, export) its generation must be the latest asked for; for progressive kinds (live,
/// refine, MPR), where a newer request supersedes an older one while dragging, it must be newer
/// than what is shown and not older than `floor` (raised when the inputs change, e.g. a new
/// volume or another refinement method).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JobStatus {
    /// The latest generation asked for (0: never).
    pub generation: u64,
    /// Progressive kinds: results older than this are stale.
    pub floor: u64,
    /// Progressive kinds: the generation on the screen.
    pub shown: u64,
    /// Whether the latest request is still running.
    pub running: bool,
    /// Progress of the running job in `[0, 1]`, when the job reports it.
    pub progress: Option<f32>,
    /// Time of the last result, ms.
    pub last_ms: Option<f64>,
    /// Results dropped as stale.
    pub dropped: u64,
}

/// All job bookkeeping, and the one generation counter that numbers every request.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jobs {
    /// The last generation handed out.
    pub counter: u64,
    /// Per kind, in [`JobKind::ALL`] order.
    pub status: [JobStatus; 6],
}

impl Jobs {
    /// The status of `kind`.
    #[must_use]
    pub fn get(&self, kind: JobKind) -> &JobStatus {
        &self.status[kind as usize]
    }

    /// The status of `kind`, mutable.
    pub fn get_mut(&mut self, kind: JobKind) -> &mut JobStatus {
        &mut self.status[kind as usize]
    }

    /// Starts a request of `kind`: a fresh generation, running.
    pub fn start(&mut self, kind: JobKind) -> u64 {
        self.counter += 1;
        let g = self.counter;
        let s = self.get_mut(kind);
        s.generation = g;
        s.running = true;
        s.progress = None;
        g
    }

    /// Makes every result of `kind` asked for so far stale; returns the generation that was running,
    /// if one was.
    pub fn invalidate(&mut self, kind: JobKind) -> Option<u64> {
        self.counter += 1;
        let g = self.counter;
        let s = self.get_mut(kind);
        let was = s.running.then_some(s.generation);
        s.generation = g;
        s.floor = g;
        s.running = false;
        s.progress = None;
        was
    }

    /// Whether any job is running.
    #[must_use]
    pub fn busy(&self) -> bool {
        self.status.iter().any(|s| s.running)
    }
}

/// How serious a message is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// A fact (export written, job cancelled).
    Info,
    /// Something failed; the window stays usable.
    Error,
}

/// A message shown in the window.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Message {
    /// How serious.
    pub level: Level,
    /// One line.
    pub text: String,
}

/// The images on the screen.
#[derive(Debug, Clone, Default)]
pub struct Images {
    /// The live projection: one frame, or the left and right eye of a stereo pair.
    pub live: Vec<Frame>,
    /// The ray-cast refinement of the current view (same rotation(s) and lattice as `live`).
    pub refined: Vec<Frame>,
    /// The MPR panes in [`MprPane::ALL`] order (empty until rendered).
    pub mpr: Vec<Frame>,
}

/// The whole workstation state.
#[derive(Debug, Clone)]
pub struct State {
    /// The volume on the screen.
    pub loaded: Option<Loaded>,
    /// The volume being loaded, if any.
    pub loading: Option<Source>,
    /// The prepared spectrum of the loaded volume, if ready.
    pub spectrum: Option<Arc<Spectrum>>,
    /// What the spectrum preparation did.
    pub spectrum_info: Option<SpectrumInfo>,
    /// The Fourier settings asked for (the spectrum may still be of older ones while re-preparing).
    pub ffp: FfpSettings,
    /// Projection geometry and interaction.
    pub view: ViewState,
    /// Which screen.
    pub mode: Mode,
    /// The live renderer of the projection pane.
    pub method: LiveMethod,
    /// The ray-cast method of refinement (MIP by default).
    pub refine_method: RayMethod,
    /// Live, refined, or both side by side.
    pub compare: Compare,
    /// Whether the latest refinement asked for is a drag's preview (half resolution).
    pub refine_preview: bool,
    /// The window of transparent projections.
    pub projection_window: WindowSetting,
    /// The window of values (MIP, MinIP, mean, MPR).
    pub value_window: WindowSetting,
    /// The look-up table.
    pub lut: LutKind,
    /// MPR browsing.
    pub mpr: MprState,
    /// The depth cue and light of the projection's views.
    pub cue: CueSettings,
    /// The stereo pair.
    pub stereo: Stereo,
    /// The cine turntable.
    pub cine: Cine,
    /// Job bookkeeping.
    pub jobs: Jobs,
    /// The images on the screen.
    pub images: Images,
    /// Messages for the user, oldest first (at most [`State::MAX_MESSAGES`]).
    pub messages: Vec<Message>,
    /// The loaded volume mapped from Hounsfield units to attenuation, for ray-cast `sum` and
    /// `mean` with the mapping on (made on first use, dropped at the next load).
    pub attenuation: Option<Arc<Volume<f32>>>,
    /// The zoom that fits the object in the view on open and on "reset zoom" ([`fit_zoom`]).
    pub fit_zoom: f64,
    /// The box of the voxels a transparent projection of the loaded volume sees ([`object_box`],
    /// found once at load).
    pub object_box: Option<([usize; 3], [usize; 3])>,
}

impl Default for State {
    fn default() -> Self {
        Self {
            loaded: None,
            loading: None,
            spectrum: None,
            spectrum_info: None,
            ffp: FfpSettings::default(),
            view: ViewState::default(),
            mode: Mode::Projection,
            method: LiveMethod::Ffp,
            refine_method: RayMethod::Mip,
            compare: Compare::Live,
            refine_preview: false,
            projection_window: WindowSetting::Auto,
            value_window: WindowSetting::Auto,
            lut: LutKind::Gray,
            mpr: MprState::default(),
            cue: CueSettings::default(),
            stereo: Stereo::default(),
            cine: Cine::default(),
            jobs: Jobs::default(),
            images: Images::default(),
            messages: Vec::new(),
            attenuation: None,
            fit_zoom: 1.0,
            object_box: None,
        }
    }
}

impl State {
    /// Messages kept.
    pub const MAX_MESSAGES: usize = 8;

    /// The zoom that fits the loaded object in the current view ([`fit_zoom`]).
    #[must_use]
    pub fn view_fit_zoom(&self) -> f64 {
        match (self.volume(), self.object_box) {
            (Some(v), Some(b)) => fit_zoom(v, b, &self.view.rotation()),
            _ => 1.0,
        }
    }

    /// How the loaded volume lies in the patient, if its file says (its affine; the window loads
    /// a patient scan in RAS+ order): the anatomical views and the panes' orientation letters.
    #[must_use]
    pub fn patient(&self) -> Option<PatientFrame> {
        let affine = self.loaded.as_ref()?.orientation?;
        PatientFrame::from_affine(&affine).ok()
    }

    /// The orientation letters at the edges of an image at `rotation`, for a patient scan.
    #[must_use]
    pub fn edge_letters(&self, rotation: &Rotation) -> Option<EdgeLetters> {
        self.patient().map(|p| p.edge_letters(rotation))
    }

    /// The rotation of an anatomical view, for a patient scan whose frame is right-handed (as
    /// every volume in RAS+ order is).
    #[must_use]
    pub fn anatomical_rotation(&self, view: AnatomicalView) -> Option<Rotation> {
        self.patient().and_then(|p| p.rotation(view).ok())
    }

    /// The volume, if loaded.
    #[must_use]
    pub fn volume(&self) -> Option<&Arc<Volume<f32>>> {
        self.loaded.as_ref().map(|l| &l.volume)
    }

    /// The volume ray method `m` reads: for `sum` and `mean` with "Hounsfield to attenuation"
    /// on, the loaded volume mapped ([`ffp_engine::ct::to_attenuation`], the map the Fourier
    /// projector applies, so the refined sum and the Fourier view project the same voxels;
    /// made once and kept), else the loaded volume. When the copy does not fit in memory the
    /// loaded volume is used, and the user is told.
    pub fn ray_volume(&mut self, m: RayMethod) -> Option<Arc<Volume<f32>>> {
        let volume = Arc::clone(self.volume()?);
        if !(self.ffp.hounsfield && matches!(m, RayMethod::Sum | RayMethod::Mean)) {
            return Some(volume);
        }
        if let Some(mapped) = &self.attenuation {
            return Some(Arc::clone(mapped));
        }
        match ffp_engine::ct::to_attenuation(Arc::clone(&volume), &ffp_core::Limits::system()) {
            Ok(mapped) => {
                self.attenuation = Some(Arc::clone(&mapped));
                Some(mapped)
            }
            Err(e) => {
                self.say(
                    Level::Error,
                    format!("the ray-cast {} keeps Hounsfield units: {e}", m.name()),
                );
                Some(volume)
            }
        }
    }

    /// The window setting of `target`.
    #[must_use]
    pub fn window(&self, target: WindowTarget) -> &WindowSetting {
        match target {
            WindowTarget::Projection => &self.projection_window,
            WindowTarget::Value => &self.value_window,
        }
    }

    /// The window setting of `target`, mutable.
    pub fn window_mut(&mut self, target: WindowTarget) -> &mut WindowSetting {
        match target {
            WindowTarget::Projection => &mut self.projection_window,
            WindowTarget::Value => &mut self.value_window,
        }
    }

    /// The rotations of the live view: one, or the two eyes of the stereo pair.
    #[must_use]
    pub fn view_rotations(&self) -> Vec<Rotation> {
        let r = self.view.rotation();
        if self.stereo.on {
            let h = 0.5 * self.stereo.separation_deg;
            vec![turned_about_vertical(&r, -h), turned_about_vertical(&r, h)]
        } else {
            vec![r]
        }
    }

    /// The lattice at zoom 1, the same at every angle: square, of the smallest voxel spacing, just
    /// covering the sphere around the volume box, so images keep their size while turning.
    #[must_use]
    pub fn base_lattice(&self) -> Option<ImageLattice> {
        self.volume().and_then(|v| base_lattice(v))
    }

    /// The full-quality lattice of the projection: the base lattice, finer when zoomed in (up to
    /// [`MAX_IMAGE_SIDE`] pixels a side), so that zooming shows detail, not blown-up pixels.
    #[must_use]
    pub fn full_lattice(&self) -> Option<ImageLattice> {
        let base = self.base_lattice()?;
        let side = base.size()[0].max(base.size()[1]) as f64;
        let factor = self.view.zoom.min(MAX_IMAGE_SIDE as f64 / side).max(1.0);
        if factor > 1.0 + 1e-9 {
            base.scaled(factor).ok()
        } else {
            Some(base)
        }
    }

    /// The preview lattice while dragging.
    #[must_use]
    pub fn preview_lattice(&self) -> Option<ImageLattice> {
        let full = self.full_lattice()?;
        if self.view.preview_scale >= 1.0 - 1e-9 {
            Some(full)
        } else {
            full.scaled(self.view.preview_scale).ok()
        }
    }

    /// The refined pane's lattice while dragging: the full lattice at [`REFINE_PREVIEW_SCALE`]
    /// (the full one itself where that is too small to scale).
    #[must_use]
    pub fn refine_preview_lattice(&self) -> Option<ImageLattice> {
        let full = self.full_lattice()?;
        Some(full.scaled(REFINE_PREVIEW_SCALE).unwrap_or(full))
    }

    /// One step of slice scrolling along `dir` (unit vector): the distance between the voxel planes
    /// it crosses, `1 / |(dir_a / d_a)|` (the spacing itself along an array axis).
    #[must_use]
    pub fn slice_step_mm(&self, dir: DVec3) -> f64 {
        self.volume().map_or(1.0, |v| {
            let d = v.spacing().mm();
            let k = DVec3::new(dir.x / d[0], dir.y / d[1], dir.z / d[2]).length();
            if k > 0.0 { 1.0 / k } else { d[0] }
        })
    }

    /// The crosshair point clamped to the box of voxel centres.
    #[must_use]
    pub fn clamp_to_volume(&self, p: [f64; 3]) -> [f64; 3] {
        match self.volume() {
            None => p,
            Some(v) => {
                let (lo, hi) = v.centre_box_mm();
                [0, 1, 2].map(|a| p[a].clamp(lo[a], hi[a]))
            }
        }
    }

    /// The depth cue and light asked for the views of the loaded volume (plain without one).
    #[must_use]
    pub fn view_cue(&self) -> Cue {
        self.volume().map_or_else(Cue::none, |v| self.cue.cue(v))
    }

    /// Whether the spectrum on hand was prepared for depth-cued views.
    #[must_use]
    pub fn spectrum_cued(&self) -> bool {
        self.spectrum.is_some() && self.spectrum_info.as_ref().is_some_and(|i| i.settings.cued)
    }

    /// Whether the spectrum on hand was prepared with the settings asked for.
    #[must_use]
    pub fn spectrum_current(&self) -> bool {
        self.spectrum.is_some()
            && self
                .spectrum_info
                .as_ref()
                .is_some_and(|i| i.settings == self.ffp)
    }

    /// What the side panel adds to the spectrum's settings: nothing when they are the ones asked
    /// for, " (re-preparing)" while a preparation of those runs, " (earlier settings)" after one
    /// was cancelled or failed.
    #[must_use]
    pub fn spectrum_freshness(&self) -> &'static str {
        if self.spectrum_current() {
            ""
        } else if self.jobs.get(JobKind::Prepare).running {
            " (re-preparing)"
        } else {
            " (earlier settings)"
        }
    }

    /// Adds a message, dropping the oldest beyond [`State::MAX_MESSAGES`].
    pub fn say(&mut self, level: Level, text: impl Into<String>) {
        self.messages.push(Message {
            level,
            text: text.into(),
        });
        let n = self.messages.len();
        if n > Self::MAX_MESSAGES {
            self.messages.drain(..n - Self::MAX_MESSAGES);
        }
    }
}

/// See [`State::base_lattice`].
#[must_use]
pub fn base_lattice(volume: &Volume<f32>) -> Option<ImageLattice> {
    let n = volume.dims().get();
    let r = support_radius(volume, [0; 3], [n[0] - 1, n[1] - 1, n[2] - 1]);
    let p = volume.spacing().min_mm();
    let m = covering_size(-r, r, p).ok()?;
    ImageLattice::new([m, m], [p, p]).ok()
}

/// The distance from the volume's centre to the farthest corner of the trilinear support of the
/// voxels `lo..=hi` (their centres widened by a voxel), mm: the radius of the sphere that holds
/// their projection at every angle.
fn support_radius(volume: &Volume<f32>, lo: [usize; 3], hi: [usize; 3]) -> f64 {
    let (a, b) = (volume.position_mm(lo), volume.position_mm(hi));
    let d = volume.spacing().mm();
    (0..3)
        .map(|k| {
            let e = (a[k] - d[k]).abs().max((b[k] + d[k]).abs());
            e * e
        })
        .sum::<f64>()
        .sqrt()
}

/// The voxels a transparent projection sees: the box of those nonzero after `pre` (a CT's air
/// and padding mapped to 0 are left out), as first and last index per axis.
#[must_use]
pub fn object_box(volume: &Volume<f32>, pre: &Preprocess) -> ([usize; 3], [usize; 3]) {
    let b = ffp_fourier::preprocess::support(volume, pre);
    (b.lo, [0, 1, 2].map(|k| b.lo[k] + b.size[k] - 1))
}

/// The zoom at which the object fills the pane in the view at `rotation`: the base lattice
/// covers the sphere around the volume box; this is that sphere's radius over the largest
/// distance from the image centre, along `u` or `v`, of the projected corners of `object` (its
/// voxels' trilinear support, widened by a voxel). Fitted to this view (the pane is filled, as
/// clinical viewers do), so turning an elongated object may take it past the edge; "reset zoom"
/// refits to the view then shown. At least 1 (never smaller than the box), at most 8.
#[must_use]
pub fn fit_zoom(
    volume: &Volume<f32>,
    object: ([usize; 3], [usize; 3]),
    rotation: &Rotation,
) -> f64 {
    let n = volume.dims().get();
    let whole = support_radius(volume, [0; 3], [n[0] - 1, n[1] - 1, n[2] - 1]);
    let (a, b) = (volume.position_mm(object.0), volume.position_mm(object.1));
    let d = volume.spacing().mm();
    let (lo, hi) = (
        [0, 1, 2].map(|k| a[k] - d[k]),
        [0, 1, 2].map(|k| b[k] + d[k]),
    );
    let half = (0..8)
        .map(|c: usize| {
            let corner =
                DVec3::from_array([0, 1, 2].map(|k| if c >> k & 1 == 0 { lo[k] } else { hi[k] }));
            let s = rotation.view_from_world(corner);
            s.x.abs().max(s.y.abs())
        })
        .fold(0.0, f64::max);
    if half > 0.0 && whole.is_finite() {
        (whole / half).clamp(1.0, 8.0)
    } else {
        1.0
    }
}

/// The next preview scale after a preview took `ms`: coarser when over the budget, finer when well
/// under it, within `[MIN_PREVIEW_SCALE, 1]`.
#[must_use]
pub fn adapt_preview_scale(scale: f64, ms: f64, budget_ms: f64) -> f64 {
    let next = if ms > budget_ms {
        // Cost goes with the pixel count, the square of the scale.
        scale * (budget_ms / ms).sqrt().max(0.5)
    } else if ms < 0.4 * budget_ms {
        scale * 1.25
    } else {
        scale
    };
    next.clamp(MIN_PREVIEW_SCALE, 1.0)
}
