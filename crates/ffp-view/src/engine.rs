//! The engine: carries out [`Effect`]s off the UI thread and reports [`JobEvent`]s.
//!
//! Threads:
//! - three long-lived workers, for the live projection, the refinement and the MPR panes. Each has
//!   a one-slot mailbox where a new request replaces one not yet started ("latest wins"), so a fast
//!   drag never queues up stale work. A worker keeps the library renderer
//!   ([`ffp_engine::Renderer`]) it built for the current volume or spectrum (the projector's FFT
//!   plans and buffers, the ray caster's bricks) until that changes.
//! - one short-lived thread per load, preparation and export.
//!
//! Loading, preparing, rendering and the cine go through the library surface (`ffp-engine`), the
//! very code the command line runs; this module only schedules it.
//!
//! Every job carries its generation; the state decides what is stale (see [`crate::JobStatus`]).
//! Cancel sets the job's flag: loading, preparation and cine export stop at their next check, a
//! refinement stops at its next row of rays (and reports real progress by rows); whatever still
//! finishes is dropped by generation. A job whose thread cannot be started ends at once with an
//! error saying so.
//! Each event wakes the UI through the `wake` callback (egui's `request_repaint`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::Duration;

use ffp_core::{Control, ImageLattice, KernelSpec, Limits, Rotation, Volume};
use ffp_engine::{Image, Method, Renderer as Engine3, View};
use ffp_fourier::{Cue, Spectrum};
use ffp_io::{ReadOptions, WindowChoice};
use ffp_raycast::{RayMethod, SamplingOptions};

use crate::ViewError;
use crate::apply::{Effect, JobEvent, PaneRequest, Renderer};
use crate::display::finite_range;
use crate::display::{WindowTarget, export_options};
use crate::source::{Loaded, Source};
use crate::state::{FfpSettings, Frame, JobKind, ray_target};

/// Wakes the UI when a job reports.
pub type Waker = Arc<dyn Fn() + Send + Sync>;

/// A one-slot mailbox: `put` replaces what has not been taken.
struct Mailbox<T> {
    slot: Mutex<(Option<T>, bool)>,
    ready: Condvar,
}

impl<T> Mailbox<T> {
    fn new() -> Self {
        Self {
            slot: Mutex::new((None, false)),
            ready: Condvar::new(),
        }
    }

    /// Puts `t`, returning the request it replaced.
    fn put(&self, t: T) -> Option<T> {
        let mut g = self.slot.lock().unwrap_or_else(PoisonError::into_inner);
        let old = g.0.replace(t);
        self.ready.notify_one();
        old
    }

    /// Waits for a request; `None` once closed.
    fn take(&self) -> Option<T> {
        let mut g = self.slot.lock().unwrap_or_else(PoisonError::into_inner);
        loop {
            if g.1 {
                return None;
            }
            if let Some(t) = g.0.take() {
                return Some(t);
            }
            g = self.ready.wait(g).unwrap_or_else(PoisonError::into_inner);
        }
    }

    fn close(&self) {
        let mut g = self.slot.lock().unwrap_or_else(PoisonError::into_inner);
        g.1 = true;
        g.0 = None;
        self.ready.notify_all();
    }
}

/// Sends events and wakes the UI.
#[derive(Clone)]
struct Outbox {
    tx: Sender<JobEvent>,
    wake: Waker,
}

impl Outbox {
    fn send(&self, e: JobEvent) {
        // The receiver is gone only when the engine is dropped: nobody is left to tell.
        let _ = self.tx.send(e);
        (self.wake)();
    }

    /// A progress callback that reports each whole percent once.
    fn progress(&self, kind: JobKind, generation: u64) -> impl Fn(f32) + Send + Sync + use<> {
        let out = Mutex::new((self.clone(), -1i32));
        move |f: f32| {
            let pct = (f.clamp(0.0, 1.0) * 100.0) as i32;
            let mut g = out.lock().unwrap_or_else(PoisonError::into_inner);
            if pct > g.1 {
                g.1 = pct;
                g.0.send(JobEvent::Progress {
                    kind,
                    generation,
                    fraction: f,
                });
            }
        }
    }

    /// The library's [`Control`] of a job: its progress events and its cancel flag.
    fn control(&self, kind: JobKind, generation: u64, cancel: Arc<AtomicBool>) -> Control {
        Control::with_progress(self.progress(kind, generation)).with_cancel_flag(cancel)
    }
}

struct LiveJob {
    generation: u64,
    renderer: Renderer,
    views: Vec<Rotation>,
    lattice: ImageLattice,
    preview: bool,
    cue: Cue,
}

struct RefineJob {
    generation: u64,
    volume: Arc<Volume<f32>>,
    views: Vec<Rotation>,
    lattice: ImageLattice,
    method: RayMethod,
    cue: Cue,
    preview: bool,
    cancel: Arc<AtomicBool>,
}

struct MprJob {
    generation: u64,
    volume: Arc<Volume<f32>>,
    panes: Vec<PaneRequest>,
    lattice: ImageLattice,
    slab: Option<(f64, RayMethod)>,
}

/// A long-lived worker: its mailbox, or why its thread could not be started.
struct Worker<T> {
    mailbox: Arc<Mailbox<T>>,
    failed: Option<String>,
}

impl<T: Send + 'static> Worker<T> {
    fn start(
        name: &str,
        out: &Outbox,
        limits: Limits,
        work: fn(&Mailbox<T>, &Outbox, &Limits),
    ) -> Self {
        let mailbox = Arc::new(Mailbox::new());
        let failed = spawn(name, {
            let (mb, out) = (Arc::clone(&mailbox), out.clone());
            move || work(&mb, &out, &limits)
        })
        .err();
        Self { mailbox, failed }
    }

    /// Hands `job` to the worker, or, if it has no thread, the error to report instead.
    fn put(&self, job: T) -> Result<(), Arc<ViewError>> {
        match &self.failed {
            Some(why) => Err(Arc::new(ViewError::Unavailable(why.clone()))),
            None => {
                self.mailbox.put(job);
                Ok(())
            }
        }
    }
}

/// Runs effects in the background; see the module docs.
pub struct Engine {
    out: Outbox,
    rx: Receiver<JobEvent>,
    limits: Limits,
    live: Worker<LiveJob>,
    refine: Worker<RefineJob>,
    mpr: Worker<MprJob>,
    flags: Vec<(JobKind, u64, Arc<AtomicBool>)>,
}

impl Engine {
    /// Starts the workers, within the memory the system has available. `wake` is called after
    /// every event.
    #[must_use]
    pub fn new(wake: Waker) -> Self {
        Self::with_limits(wake, Limits::system())
    }

    /// Starts the workers; every load, preparation and view is checked against `limits`.
    #[must_use]
    pub fn with_limits(wake: Waker, limits: Limits) -> Self {
        let (tx, rx) = channel();
        let out = Outbox { tx, wake };
        Self {
            live: Worker::start("ffp-live", &out, limits, live_worker),
            refine: Worker::start("ffp-refine", &out, limits, refine_worker),
            mpr: Worker::start("ffp-mpr", &out, limits, mpr_worker),
            out,
            rx,
            limits,
            flags: Vec::new(),
        }
    }

    /// Carries out one effect (returns at once).
    pub fn run(&mut self, effect: Effect) {
        // Forget the flags of jobs that ended (their thread dropped its handle).
        self.flags.retain(|(_, _, f)| Arc::strong_count(f) > 1);
        let limits = self.limits;
        match effect {
            Effect::Cancel { kind, generation } => {
                for (k, g, f) in &self.flags {
                    if *k == kind && *g <= generation {
                        f.store(true, Ordering::Relaxed);
                    }
                }
            }
            Effect::Load { generation, source } => {
                let flag = self.flag(JobKind::Load, generation);
                let control = self.out.control(JobKind::Load, generation, flag);
                let out = self.out.clone();
                let started = spawn("ffp-load", move || {
                    load_job(generation, &source, &control, &limits, &out);
                });
                if let Err(why) = started {
                    self.out.send(JobEvent::Loaded {
                        generation,
                        result: Err(Arc::new(ViewError::Unavailable(why))),
                    });
                }
            }
            Effect::Prepare {
                generation,
                volume,
                options,
                settings,
            } => {
                let flag = self.flag(JobKind::Prepare, generation);
                let control = self.out.control(JobKind::Prepare, generation, flag);
                let out = self.out.clone();
                let started = spawn("ffp-prepare", move || {
                    let result = Engine3::prepare(volume, Method::Ffp(options), &limits, &control)
                        .map_err(ViewError::from)
                        .and_then(|r| {
                            r.spectrum().cloned().ok_or_else(|| {
                                ViewError::Unavailable("internal: no spectrum".into())
                            })
                        })
                        .map_err(Arc::new);
                    drop(control);
                    send_prepared(&out, generation, settings, result);
                });
                if let Err(why) = started {
                    let result = Err(Arc::new(ViewError::Unavailable(why)));
                    send_prepared(&self.out, generation, settings, result);
                }
            }
            Effect::Project {
                generation,
                renderer,
                views,
                lattice,
                preview,
                cue,
            } => {
                let job = LiveJob {
                    generation,
                    renderer,
                    views,
                    lattice,
                    preview,
                    cue,
                };
                if let Err(result) = self.live.put(job) {
                    self.out.send(JobEvent::Projected {
                        generation,
                        result: Err(result),
                    });
                }
            }
            Effect::Refine {
                generation,
                volume,
                views,
                lattice,
                method,
                cue,
                preview,
            } => {
                let cancel = self.flag(JobKind::Refine, generation);
                let job = RefineJob {
                    generation,
                    volume,
                    views,
                    lattice,
                    method,
                    cue,
                    preview,
                    cancel,
                };
                if let Err(result) = self.refine.put(job) {
                    self.out.send(JobEvent::Refined {
                        generation,
                        result: Err(result),
                    });
                }
            }
            Effect::Mpr {
                generation,
                volume,
                panes,
                lattice,
                slab,
            } => {
                let job = MprJob {
                    generation,
                    volume,
                    panes,
                    lattice,
                    slab,
                };
                if let Err(result) = self.mpr.put(job) {
                    self.out.send(JobEvent::MprRendered {
                        generation,
                        result: Err(result),
                    });
                }
            }
            Effect::ExportPicture {
                generation,
                path,
                frame,
                window,
                lut,
            } => {
                let out = self.out.clone();
                let started = spawn("ffp-export", move || {
                    let result = ffp_io::ImageF32::new(frame.lattice.size(), frame.data.to_vec())
                        .ok_or_else(|| ViewError::Unavailable("internal: frame size".into()))
                        .and_then(|img| {
                            let mut opts = export_options(window, lut, 100);
                            opts.limits = limits;
                            ffp_io::write_image(&path, &img, &opts).map_err(ViewError::from)
                        })
                        .map(|_| path)
                        .map_err(Arc::new);
                    out.send(JobEvent::Exported { generation, result });
                });
                if let Err(why) = started {
                    self.out.send(JobEvent::Exported {
                        generation,
                        result: Err(Arc::new(ViewError::Unavailable(why))),
                    });
                }
            }
            Effect::ExportCine {
                generation,
                path,
                renderer,
                views,
                lattice,
                cue,
                window,
                lut,
                frame_delay_ms,
            } => {
                let flag = self.flag(JobKind::Export, generation);
                let control = self.out.control(JobKind::Export, generation, flag);
                let out = self.out.clone();
                let started = spawn("ffp-cine", move || {
                    let mut opts = export_options(
                        window.unwrap_or(ffp_io::Window::from_range(0.0, 1.0)),
                        lut,
                        frame_delay_ms,
                    );
                    opts.limits = limits;
                    if window.is_none() {
                        opts.window = WindowChoice::Auto;
                    }
                    let result = check_cine_output(&path, &lattice, views.len(), &opts)
                        .and_then(|()| {
                            cine_job(&renderer, &views, &lattice, &cue, &limits, &control)
                        })
                        .and_then(|frames| {
                            ffp_io::write_stack(&path, &frames, &opts).map_err(ViewError::from)
                        })
                        .map(|_| path)
                        .map_err(Arc::new);
                    drop(control);
                    out.send(JobEvent::Exported { generation, result });
                });
                if let Err(why) = started {
                    self.out.send(JobEvent::Exported {
                        generation,
                        result: Err(Arc::new(ViewError::Unavailable(why))),
                    });
                }
            }
        }
    }

    /// The next event, if one is waiting.
    #[must_use]
    pub fn try_recv(&self) -> Option<JobEvent> {
        self.rx.try_recv().ok()
    }

    /// The next event, waiting at most `timeout`.
    #[must_use]
    pub fn recv_timeout(&self, timeout: Duration) -> Option<JobEvent> {
        self.rx.recv_timeout(timeout).ok()
    }

    /// Whether the job `(kind, generation)` was told to stop (false once it has ended).
    #[must_use]
    pub fn is_cancelled(&self, kind: JobKind, generation: u64) -> bool {
        self.flags
            .iter()
            .any(|(k, g, f)| *k == kind && *g == generation && f.load(Ordering::Relaxed))
    }

    fn flag(&mut self, kind: JobKind, generation: u64) -> Arc<AtomicBool> {
        let f = Arc::new(AtomicBool::new(false));
        self.flags.push((kind, generation, Arc::clone(&f)));
        f
    }
}

impl Drop for Engine {
    fn drop(&mut self) {
        self.live.mailbox.close();
        self.refine.mailbox.close();
        self.mpr.mailbox.close();
        for (_, _, f) in &self.flags {
            f.store(true, Ordering::Relaxed);
        }
    }
}

/// Starts a named thread, or says why the system would not.
fn spawn(name: &str, f: impl FnOnce() + Send + 'static) -> Result<(), String> {
    std::thread::Builder::new()
        .name(name.to_owned())
        .spawn(f)
        .map(drop)
        .map_err(|e| format!("cannot start the {name} thread: {e}"))
}

fn send_prepared(
    out: &Outbox,
    generation: u64,
    settings: FfpSettings,
    result: Result<Arc<Spectrum>, Arc<ViewError>>,
) {
    out.send(JobEvent::Prepared {
        generation,
        settings,
        result,
    });
}

/// Loads `source` as the window shows it: a patient scan in its closest RAS+ order, so that every
/// anatomical view is a rotation and its panes read as clinical viewers show them. If the
/// reordered copy does not fit, the volume stays as stored, without orientation (views in array
/// axes), and a note says why.
pub(crate) fn load_for_window(
    source: &Source,
    options: &ReadOptions,
    control: &Control,
    limits: &Limits,
) -> Result<Loaded, ffp_engine::EngineError> {
    let mut loaded = source.load(options, control)?;
    if loaded.orientation.is_some()
        && let Err(e) = loaded.to_ras(limits)
    {
        loaded.notes.push(format!("kept in stored order ({e})"));
        loaded.orientation = None;
    }
    Ok(loaded)
}

fn load_job(generation: u64, source: &Source, control: &Control, limits: &Limits, out: &Outbox) {
    let options = ReadOptions {
        limits: *limits,
        ..ReadOptions::default()
    };
    let result = load_for_window(source, &options, control, limits);
    if control.is_cancelled() {
        return;
    }
    out.send(JobEvent::Loaded {
        generation,
        result: result.map(Box::new).map_err(|e| Arc::new(e.into())),
    });
}

/// A frame from a rendered image.
fn frame(image: Image, rotation: Rotation, target: WindowTarget, preview: bool) -> Frame {
    Frame {
        range: finite_range(&image.data),
        skipped: image.report.skipped(),
        cue: image.report.cue,
        method: image.report.method,
        ms: image.report.view_ms,
        data: image.data.into(),
        lattice: image.lattice,
        rotation,
        target,
        preview,
    }
}

/// The window each method's frames use.
fn target_of(method: &Method) -> WindowTarget {
    match method {
        Method::Ffp(_) => WindowTarget::Projection,
        Method::Ray(o) => ray_target(o.method),
        Method::SumBandLimited(_) => WindowTarget::Projection,
        Method::Slab { mode, .. } => ray_target(*mode),
        Method::Mpr(_) => WindowTarget::Value,
    }
}

/// Renders `rotations` on `lattice` with `cue` by `renderer`, one frame each.
fn frames(
    renderer: &mut Engine3,
    rotations: &[Rotation],
    lattice: &ImageLattice,
    cue: &Cue,
    preview: bool,
    control: &Control,
) -> Result<Vec<Frame>, ViewError> {
    let target = target_of(renderer.method());
    rotations
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let view = View::new(*r, *lattice).with_cue(*cue);
            let image = renderer.render_with(&view, &control.part(k, rotations.len()))?;
            Ok(frame(image, *r, target, preview))
        })
        .collect()
}

/// The method of a live or cine request (a Fourier request's options are its spectrum's).
fn method_of(r: &Renderer) -> Method {
    match r {
        Renderer::Ffp(..) => Method::Ffp(ffp_fourier::PrepareOptions::default()),
        Renderer::Ray(_, m) => Method::ray(*m),
    }
}

/// A library renderer for `request`: over its spectrum, or a ray caster of its volume (sharing
/// the bricks of `reuse` when that casts rays through the same volume).
fn engine_renderer(
    request: &Renderer,
    reuse: Option<&Engine3>,
    limits: &Limits,
) -> Result<Engine3, ViewError> {
    Ok(match request {
        Renderer::Ffp(volume, spectrum) => {
            Engine3::with_spectrum(Arc::clone(volume), Arc::clone(spectrum), limits)?
        }
        Renderer::Ray(volume, m) => match reuse {
            Some(r) if Arc::ptr_eq(r.volume(), volume) => {
                r.with_method(Method::ray(*m), &Control::none())?
            }
            _ => Engine3::prepare(
                Arc::clone(volume),
                Method::ray(*m),
                limits,
                &Control::none(),
            )?,
        },
    })
}

fn same_source(a: &Renderer, b: &Renderer) -> bool {
    match (a, b) {
        (Renderer::Ffp(_, x), Renderer::Ffp(_, y)) => Arc::ptr_eq(x, y),
        (Renderer::Ray(x, _), Renderer::Ray(y, _)) => Arc::ptr_eq(x, y),
        _ => false,
    }
}

fn live_worker(mb: &Mailbox<LiveJob>, out: &Outbox, limits: &Limits) {
    // One renderer per quality for Fourier projection: each keeps the plans and buffers of its
    // image size. Ray casting has no per-size state; both share the caster.
    let mut current: Option<(Renderer, Engine3, Engine3)> = None;
    while let Some(job) = mb.take() {
        let fresh = match current.take() {
            Some((key, full, preview)) if same_source(&key, &job.renderer) => {
                if matches!(job.renderer, Renderer::Ffp(..))
                    || method_of(&job.renderer) == *full.method()
                {
                    Ok((full, preview))
                } else {
                    engine_renderer(&job.renderer, Some(&full), limits)
                        .and_then(|f| Ok((engine_renderer(&job.renderer, Some(&f), limits)?, f)))
                        .map(|(p, f)| (f, p))
                }
            }
            _ => engine_renderer(&job.renderer, None, limits).and_then(|f| {
                let p = engine_renderer(&job.renderer, Some(&f), limits)?;
                Ok((f, p))
            }),
        };
        let result = fresh.and_then(|(mut full, mut preview)| {
            let r = if job.preview { &mut preview } else { &mut full };
            let result = frames(
                r,
                &job.views,
                &job.lattice,
                &job.cue,
                job.preview,
                &Control::none(),
            );
            current = Some((job.renderer.clone(), full, preview));
            result
        });
        out.send(JobEvent::Projected {
            generation: job.generation,
            result: result.map_err(Arc::new),
        });
    }
}

fn refine_worker(mb: &Mailbox<RefineJob>, out: &Outbox, limits: &Limits) {
    let mut current: Option<Engine3> = None;
    while let Some(mut job) = mb.take() {
        let request = Renderer::Ray(Arc::clone(&job.volume), job.method);
        let result = engine_renderer(&request, current.as_ref(), limits).and_then(|mut r| {
            // Each eye is an equal share of the whole refinement (stereo has two).
            let control = out.control(JobKind::Refine, job.generation, Arc::clone(&job.cancel));
            let result = frames(
                &mut r,
                &job.views,
                &job.lattice,
                &job.cue,
                job.preview,
                &control,
            );
            current = Some(r);
            result
        });
        // Release the cancel handle before reporting, so the engine forgets finished jobs.
        drop(std::mem::replace(
            &mut job.cancel,
            Arc::new(AtomicBool::new(false)),
        ));
        out.send(JobEvent::Refined {
            generation: job.generation,
            result: result.map_err(Arc::new),
        });
    }
}

fn mpr_worker(mb: &Mailbox<MprJob>, out: &Outbox, limits: &Limits) {
    // The slicer and the slab caster of the current volume.
    let mut slicer: Option<Engine3> = None;
    let mut slabs: Option<Engine3> = None;
    while let Some(job) = mb.take() {
        let result = mpr_panes(&job, &mut slicer, &mut slabs, limits).map_err(Arc::new);
        out.send(JobEvent::MprRendered {
            generation: job.generation,
            result,
        });
    }
}

/// The renderer of `method` for `volume`: `cached` when it is that, else one sharing what
/// `cached` prepared for the same volume, else a new one.
fn cached_renderer<'c>(
    cached: &'c mut Option<Engine3>,
    volume: &Arc<Volume<f32>>,
    method: Method,
    limits: &Limits,
) -> Result<&'c mut Engine3, ViewError> {
    let renderer = match cached.take() {
        Some(r) if Arc::ptr_eq(r.volume(), volume) && *r.method() == method => r,
        Some(r) if Arc::ptr_eq(r.volume(), volume) => r.with_method(method, &Control::none())?,
        _ => Engine3::prepare(Arc::clone(volume), method, limits, &Control::none())?,
    };
    Ok(cached.insert(renderer))
}

fn mpr_panes(
    job: &MprJob,
    slicer: &mut Option<Engine3>,
    slabs: &mut Option<Engine3>,
    limits: &Limits,
) -> Result<Vec<Frame>, ViewError> {
    let renderer = match job.slab {
        None => cached_renderer(slicer, &job.volume, Method::Mpr(KernelSpec::Linear), limits)?,
        Some((thickness_mm, mode)) => {
            let method = Method::Slab {
                thickness_mm,
                mode,
                sampling: SamplingOptions::default(),
            };
            cached_renderer(slabs, &job.volume, method, limits)?
        }
    };
    let target = target_of(renderer.method());
    job.panes
        .iter()
        .map(|p| {
            let view = View::new(p.rotation, job.lattice).at_depth(p.depth_mm);
            let image = renderer.render(&view)?;
            Ok(frame(image, p.rotation, target, false))
        })
        .collect()
}

/// Refuses before the rendering a cine that could not be written: the output (folder, format,
/// free space) and the memory of its frames with the writer's own.
fn check_cine_output(
    path: &std::path::Path,
    lattice: &ImageLattice,
    frames: usize,
    opts: &ffp_io::ImageWriteOptions,
) -> Result<(), ViewError> {
    let size = lattice.size();
    let plan = ffp_io::check_output(path, ffp_io::OutputShape::Stack { size, frames }, opts)?;
    let pixels = ffp_core::memory::bytes_for::<f32>(size[0].saturating_mul(size[1]));
    let needed = pixels
        .saturating_mul(frames as u64)
        .saturating_add(plan.writer_bytes);
    opts.limits
        .check("the cine frames and their writing", needed)?;
    Ok(())
}

fn cine_job(
    renderer: &Renderer,
    rotations: &[Rotation],
    lattice: &ImageLattice,
    cue: &Cue,
    limits: &Limits,
    control: &Control,
) -> Result<Vec<ffp_io::ImageF32>, ViewError> {
    let mut r = engine_renderer(renderer, None, limits)?;
    let views: Vec<View> = rotations
        .iter()
        .map(|&q| View::new(q, *lattice).with_cue(*cue))
        .collect();
    Ok(r.render_all(&views, control)?
        .into_iter()
        .map(Image::into_io)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mailbox_keeps_only_the_latest_request() {
        let mb = Mailbox::new();
        assert_eq!(mb.put(1), None);
        assert_eq!(mb.put(2), Some(1));
        assert_eq!(mb.put(3), Some(2));
        assert_eq!(mb.take(), Some(3));
        mb.close();
        assert_eq!(mb.take(), None);
    }

    /// Runs one refinement of a small blob through `refine_worker`; `wake` sees every event sent.
    fn refine_once(
        cancel: &Arc<AtomicBool>,
        wake: Waker,
    ) -> (Vec<f32>, Result<Vec<Frame>, Arc<ViewError>>) {
        use ffp_core::{Angles, Dims, Spacing};
        let dims = Dims::new([24, 20, 16]).unwrap();
        let volume = Volume::from_fn(dims, Spacing::isotropic_mm(1.0), |i| {
            let r2: f64 = i.iter().map(|&x| (x as f64 - 10.0).powi(2)).sum();
            (-r2 / 20.0).exp() as f32
        })
        .unwrap();
        let rotation = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
        let lattice = ImageLattice::covering(&volume, &rotation, None).unwrap();
        let (tx, rx) = channel();
        let out = Outbox { tx, wake };
        let mb = Arc::new(Mailbox::new());
        mb.put(RefineJob {
            generation: 3,
            volume: Arc::new(volume),
            views: vec![rotation, rotation],
            lattice,
            method: RayMethod::Sum,
            cue: Cue::none(),
            preview: false,
            cancel: Arc::clone(cancel),
        });
        let worker = std::thread::spawn({
            let mb = Arc::clone(&mb);
            move || refine_worker(&mb, &out, &Limits::system())
        });
        let mut progress = Vec::new();
        loop {
            match rx.recv().unwrap() {
                JobEvent::Progress {
                    kind: JobKind::Refine,
                    generation: 3,
                    fraction,
                } => progress.push(fraction),
                JobEvent::Refined {
                    generation: 3,
                    result,
                } => {
                    mb.close();
                    worker.join().unwrap();
                    return (progress, result);
                }
                other => panic!("unexpected {other:?}"),
            }
        }
    }

    #[test]
    fn refine_reports_progress_by_rows_over_both_eyes() {
        let (progress, result) = refine_once(&Arc::new(AtomicBool::new(false)), Arc::new(|| {}));
        assert_eq!(result.unwrap().len(), 2);
        // Percent steps from rows: the first eye ends at one half, the second at one.
        assert!(progress.len() > 10, "{progress:?}");
        assert!(progress.windows(2).all(|w| w[0] < w[1]), "{progress:?}");
        assert!(progress.iter().any(|&f| (f - 0.5).abs() < 1e-6));
        assert_eq!(progress.last().copied(), Some(1.0));
    }

    #[test]
    fn refine_stops_inside_a_running_render() {
        let cancel = Arc::new(AtomicBool::new(false));
        // The first event (the first row's progress) raises the flag, as Esc mid-render would; the
        // render must stop at its next row, long before the first eye is done.
        let wake: Waker = Arc::new({
            let cancel = Arc::clone(&cancel);
            move || cancel.store(true, Ordering::Relaxed)
        });
        let (progress, result) = refine_once(&cancel, wake);
        assert!(result.unwrap_err().is_cancel());
        assert!(progress.iter().all(|&f| f < 0.5), "{progress:?}");
    }

    #[test]
    fn progress_reports_each_percent_once() {
        let (tx, rx) = channel();
        let out = Outbox {
            tx,
            wake: Arc::new(|| {}),
        };
        let p = out.progress(JobKind::Prepare, 7);
        for f in [0.0, 0.001, 0.004, 0.5, 0.5, 0.501, 1.0] {
            p(f);
        }
        let got: Vec<f32> = rx
            .try_iter()
            .map(|e| match e {
                JobEvent::Progress {
                    fraction,
                    generation: 7,
                    kind: JobKind::Prepare,
                } => fraction,
                other => panic!("unexpected {other:?}"),
            })
            .collect();
        assert_eq!(got, [0.0, 0.5, 1.0]);
    }
}
