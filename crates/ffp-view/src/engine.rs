//! The engine: carries out [`Effect`]s off the UI thread and reports [`JobEvent`]s.
//!
//! Threads:
//! - three long-lived workers, for the live projection, the refinement and the MPR panes. Each has
//!   a one-slot mailbox where a new request replaces one not yet started ("latest wins"), so a fast
//!   drag never queues up stale work. A worker keeps what it built for the current volume or
//!   spectrum (the projector's FFT plans and buffers, the ray caster's bricks) until that changes.
//! - one short-lived thread per load, preparation and export.
//!
//! Every job carries its generation; the state decides what is stale (see [`crate::JobStatus`]).
//! Cancel sets the job's flag: preparation and cine export stop at their next check, a
//! refinement stops at its next row of rays (and reports real progress by rows); whatever still
//! finishes is dropped by generation.
//! Each event wakes the UI through the `wake` callback (egui's `request_repaint`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

use ffp_core::memory::try_alloc;
use ffp_core::mpr::{Mpr, MprOptions};
use ffp_core::{ImageLattice, KernelSpec, Rotation, Volume};
use ffp_fourier::{Projector, Spectrum, ViewReport};
use ffp_io::{ImageF32, WindowChoice};
use ffp_raycast::{
    RayCaster, RayMethod, RayOptions, RayStats, RaycastError, RenderControl, SamplingOptions,
    SlabOptions,
};

use crate::ViewError;
use crate::apply::{Effect, JobEvent, PaneRequest, Renderer};
use crate::display::{WindowTarget, export_options, finite_range};
use crate::source::{Source, load};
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
    fn progress(&self, kind: JobKind, generation: u64) -> impl Fn(f32) + Sync + use<> {
        let out = Mutex::new((self.clone(), -1i32));
        move |f: f32| {
            #[allow(clippy::cast_possible_truncation)]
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
}

struct LiveJob {
    generation: u64,
    renderer: Renderer,
    views: Vec<Rotation>,
    lattice: ImageLattice,
    preview: bool,
}

struct RefineJob {
    generation: u64,
    volume: Arc<Volume<f32>>,
    views: Vec<Rotation>,
    lattice: ImageLattice,
    method: RayMethod,
    cancel: Arc<AtomicBool>,
}

struct MprJob {
    generation: u64,
    volume: Arc<Volume<f32>>,
    panes: Vec<PaneRequest>,
    lattice: ImageLattice,
    slab: Option<(f64, RayMethod)>,
}

/// Runs effects in the background; see the module docs.
pub struct Engine {
    out: Outbox,
    rx: Receiver<JobEvent>,
    live: Arc<Mailbox<LiveJob>>,
    refine: Arc<Mailbox<RefineJob>>,
    mpr: Arc<Mailbox<MprJob>>,
    flags: Vec<(JobKind, u64, Arc<AtomicBool>)>,
}

impl Engine {
    /// Starts the workers. `wake` is called after every event.
    #[must_use]
    pub fn new(wake: Waker) -> Self {
        let (tx, rx) = channel();
        let out = Outbox { tx, wake };
        let live = Arc::new(Mailbox::new());
        let refine = Arc::new(Mailbox::new());
        let mpr = Arc::new(Mailbox::new());
        spawn("ffp-live", {
            let (mb, out) = (Arc::clone(&live), out.clone());
            move || live_worker(&mb, &out)
        });
        spawn("ffp-refine", {
            let (mb, out) = (Arc::clone(&refine), out.clone());
            move || refine_worker(&mb, &out)
        });
        spawn("ffp-mpr", {
            let (mb, out) = (Arc::clone(&mpr), out.clone());
            move || mpr_worker(&mb, &out)
        });
        Self {
            out,
            rx,
            live,
            refine,
            mpr,
            flags: Vec::new(),
        }
    }

    /// Carries out one effect (returns at once).
    pub fn run(&mut self, effect: Effect) {
        // Forget the flags of jobs that ended (their thread dropped its handle).
        self.flags.retain(|(_, _, f)| Arc::strong_count(f) > 1);
        match effect {
            Effect::Cancel { kind, generation } => {
                for (k, g, f) in &self.flags {
                    if *k == kind && *g <= generation {
                        f.store(true, Ordering::Relaxed);
                    }
                }
            }
            Effect::Load { generation, source } => {
                let cancel = self.flag(JobKind::Load, generation);
                let out = self.out.clone();
                spawn("ffp-load", move || {
                    load_job(generation, &source, &cancel, &out);
                });
            }
            Effect::Prepare {
                generation,
                volume,
                options,
                settings,
            } => {
                let cancel = self.flag(JobKind::Prepare, generation);
                let out = self.out.clone();
                spawn("ffp-prepare", move || {
                    let progress = out.progress(JobKind::Prepare, generation);
                    let result = Spectrum::prepare(&volume, &options, &progress, &cancel)
                        .map(Arc::new)
                        .map_err(|e| Arc::new(ViewError::from(e)));
                    drop(cancel);
                    send_prepared(&out, generation, settings, result);
                });
            }
            Effect::Project {
                generation,
                renderer,
                views,
                lattice,
                preview,
            } => {
                self.live.put(LiveJob {
                    generation,
                    renderer,
                    views,
                    lattice,
                    preview,
                });
            }
            Effect::Refine {
                generation,
                volume,
                views,
                lattice,
                method,
            } => {
                let cancel = self.flag(JobKind::Refine, generation);
                self.refine.put(RefineJob {
                    generation,
                    volume,
                    views,
                    lattice,
                    method,
                    cancel,
                });
            }
            Effect::Mpr {
                generation,
                volume,
                panes,
                lattice,
                slab,
            } => {
                self.mpr.put(MprJob {
                    generation,
                    volume,
                    panes,
                    lattice,
                    slab,
                });
            }
            Effect::ExportPicture {
                generation,
                path,
                frame,
                window,
                lut,
            } => {
                let out = self.out.clone();
                spawn("ffp-export", move || {
                    let result = ImageF32::new(frame.lattice.size(), frame.data.to_vec())
                        .ok_or_else(|| ViewError::Unavailable("internal: frame size".into()))
                        .and_then(|img| {
                            ffp_io::write_image(&path, &img, &export_options(window, lut, 100))
                                .map_err(ViewError::from)
                        })
                        .map(|_| path)
                        .map_err(Arc::new);
                    out.send(JobEvent::Exported { generation, result });
                });
            }
            Effect::ExportCine {
                generation,
                path,
                renderer,
                views,
                lattice,
                window,
                lut,
                frame_delay_ms,
            } => {
                let cancel = self.flag(JobKind::Export, generation);
                let out = self.out.clone();
                spawn("ffp-cine", move || {
                    let progress = out.progress(JobKind::Export, generation);
                    let mut opts = export_options(
                        window.unwrap_or(ffp_io::Window::from_range(0.0, 1.0)),
                        lut,
                        frame_delay_ms,
                    );
                    if window.is_none() {
                        opts.window = WindowChoice::Auto;
                    }
                    let result = check_cine_output(&path, &lattice, views.len(), &opts)
                        .and_then(|()| cine_job(&renderer, &views, &lattice, &progress, &cancel))
                        .and_then(|frames| {
                            ffp_io::write_stack(&path, &frames, &opts).map_err(ViewError::from)
                        })
                        .map(|_| path)
                        .map_err(Arc::new);
                    drop(cancel);
                    out.send(JobEvent::Exported { generation, result });
                });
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
        self.live.close();
        self.refine.close();
        self.mpr.close();
        for (_, _, f) in &self.flags {
            f.store(true, Ordering::Relaxed);
        }
    }
}

fn spawn(name: &str, f: impl FnOnce() + Send + 'static) {
    // If the system cannot start a thread the job never reports; the state shows it running and
    // the user can cancel it. There is nothing better to do without a thread.
    let _ = std::thread::Builder::new().name(name.to_owned()).spawn(f);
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

fn load_job(generation: u64, source: &Source, cancel: &AtomicBool, out: &Outbox) {
    let progress = out.progress(JobKind::Load, generation);
    let result = load(source, &progress);
    if cancel.load(Ordering::Relaxed) {
        return;
    }
    out.send(JobEvent::Loaded {
        generation,
        result: result.map_err(Arc::new),
    });
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Builds a frame from rendered pixels.
#[allow(clippy::too_many_arguments)]
fn frame(
    data: Vec<f32>,
    lattice: ImageLattice,
    rotation: Rotation,
    method: String,
    target: WindowTarget,
    ms: f64,
    preview: bool,
    skipped: String,
) -> Frame {
    Frame {
        range: finite_range(&data),
        data: data.into(),
        lattice,
        rotation,
        method,
        target,
        ms,
        preview,
        skipped,
    }
}

fn ffp_skipped(r: &ViewReport) -> String {
    let all = r.plane_samples + r.mirrored_samples;
    #[allow(clippy::cast_precision_loss)]
    let pct = if all > 0 {
        100.0 * r.mirrored_samples as f64 / all as f64
    } else {
        0.0
    };
    format!("{pct:.0}% of plane samples mirrored (Hermitian), not interpolated")
}

fn ray_skipped(s: &RayStats) -> String {
    format!(
        "{:.0}% of samples skipped (bricks), {:.0}% of rays missed",
        100.0 * s.skipped_fraction(),
        100.0 * s.missed_fraction()
    )
}

fn ray_frame(
    caster: &RayCaster<'_>,
    rotation: &Rotation,
    lattice: &ImageLattice,
    method: RayMethod,
    preview: bool,
    control: &RenderControl<'_>,
) -> Result<Frame, ViewError> {
    let t = Instant::now();
    let mut data = try_alloc("ray-cast image", lattice.len(), 0.0f32)?;
    let stats = caster
        .render_into_with(
            rotation,
            lattice,
            &RayOptions::new(method),
            &mut data,
            control,
        )
        .map_err(|e| match e {
            RaycastError::Cancelled => ViewError::Cancelled,
            e => ViewError::from(e),
        })?;
    Ok(frame(
        data,
        *lattice,
        *rotation,
        method.name().to_owned(),
        ray_target(method),
        ms_since(t),
        preview,
        ray_skipped(&stats),
    ))
}

fn ffp_frame(
    projector: &mut Projector<'_>,
    rotation: &Rotation,
    lattice: &ImageLattice,
    preview: bool,
) -> Result<Frame, ViewError> {
    let (image, r) = projector.render_image(rotation, lattice)?;
    Ok(frame(
        image,
        *lattice,
        *rotation,
        "ffp".to_owned(),
        WindowTarget::Projection,
        r.view_ms,
        preview,
        ffp_skipped(&r),
    ))
}

fn same_renderer(a: &Renderer, b: &Renderer) -> bool {
    match (a, b) {
        (Renderer::Ffp(x), Renderer::Ffp(y)) => Arc::ptr_eq(x, y),
        (Renderer::Ray(x, _), Renderer::Ray(y, _)) => Arc::ptr_eq(x, y),
        _ => false,
    }
}

fn live_worker(mb: &Mailbox<LiveJob>, out: &Outbox) {
    let Some(mut job) = mb.take() else { return };
    loop {
        let renderer = job.renderer.clone();
        match &renderer {
            Renderer::Ffp(spectrum) => {
                // One projector per quality: each keeps the plans and buffers of its image size.
                let mut full = Projector::new(spectrum);
                let mut preview = Projector::new(spectrum);
                loop {
                    let p = if job.preview { &mut preview } else { &mut full };
                    let frames = job
                        .views
                        .iter()
                        .map(|r| ffp_frame(p, r, &job.lattice, job.preview))
                        .collect::<Result<Vec<_>, _>>()
                        .map_err(Arc::new);
                    out.send(JobEvent::Projected {
                        generation: job.generation,
                        result: frames,
                    });
                    let Some(next) = mb.take() else { return };
                    job = next;
                    if !same_renderer(&job.renderer, &renderer) {
                        break;
                    }
                }
            }
            Renderer::Ray(volume, _) => {
                let caster = match RayCaster::new(volume) {
                    Ok(c) => Some(c),
                    Err(e) => {
                        out.send(JobEvent::Projected {
                            generation: job.generation,
                            result: Err(Arc::new(e.into())),
                        });
                        None
                    }
                };
                loop {
                    if let (Some(c), Renderer::Ray(_, method)) = (&caster, &job.renderer) {
                        let result = job
                            .views
                            .iter()
                            .map(|r| {
                                ray_frame(
                                    c,
                                    r,
                                    &job.lattice,
                                    *method,
                                    job.preview,
                                    &RenderControl::none(),
                                )
                            })
                            .collect::<Result<Vec<_>, _>>()
                            .map_err(Arc::new);
                        out.send(JobEvent::Projected {
                            generation: job.generation,
                            result,
                        });
                    }
                    let Some(next) = mb.take() else { return };
                    job = next;
                    if !same_renderer(&job.renderer, &renderer) {
                        break;
                    }
                }
            }
        }
    }
}

fn refine_worker(mb: &Mailbox<RefineJob>, out: &Outbox) {
    let Some(mut job) = mb.take() else { return };
    loop {
        let volume = Arc::clone(&job.volume);
        let caster = RayCaster::new(&volume).map_err(|e| Arc::new(ViewError::from(e)));
        loop {
            let mut frames = Vec::with_capacity(job.views.len());
            let mut result = Ok(());
            let report = out.progress(JobKind::Refine, job.generation);
            #[allow(clippy::cast_precision_loss)]
            let eyes = job.views.len().max(1) as f32;
            for (k, r) in job.views.iter().enumerate() {
                if job.cancel.load(Ordering::Relaxed) {
                    result = Err(Arc::new(ViewError::Cancelled));
                    break;
                }
                // Each eye is an equal share of the whole refinement (stereo has two).
                #[allow(clippy::cast_precision_loss)]
                let progress = |f: f32| report((k as f32 + f) / eyes);
                let control = RenderControl::new(&job.cancel, &progress);
                match &caster {
                    Ok(c) => match ray_frame(c, r, &job.lattice, job.method, false, &control) {
                        Ok(f) => frames.push(f),
                        Err(e) => {
                            result = Err(Arc::new(e));
                            break;
                        }
                    },
                    Err(e) => {
                        result = Err(Arc::clone(e));
                        break;
                    }
                }
            }
            let generation = job.generation;
            // Release the cancel handle before reporting, so the engine forgets finished jobs.
            drop(std::mem::replace(
                &mut job.cancel,
                Arc::new(AtomicBool::new(false)),
            ));
            out.send(JobEvent::Refined {
                generation,
                result: result.map(|()| frames),
            });
            let Some(next) = mb.take() else { return };
            job = next;
            if !Arc::ptr_eq(&job.volume, &volume) {
                break;
            }
        }
    }
}

fn mpr_worker(mb: &Mailbox<MprJob>, out: &Outbox) {
    let Some(mut job) = mb.take() else { return };
    loop {
        let volume = Arc::clone(&job.volume);
        let mpr = Mpr::new(&volume);
        let mut caster: Option<RayCaster<'_>> = None;
        loop {
            let result = mpr_panes(&job, &mpr, &mut caster, &volume).map_err(Arc::new);
            out.send(JobEvent::MprRendered {
                generation: job.generation,
                result,
            });
            let Some(next) = mb.take() else { return };
            job = next;
            if !Arc::ptr_eq(&job.volume, &volume) {
                break;
            }
        }
    }
}

fn mpr_panes<'v>(
    job: &MprJob,
    mpr: &Mpr<'v>,
    caster: &mut Option<RayCaster<'v>>,
    volume: &'v Volume<f32>,
) -> Result<Vec<Frame>, ViewError> {
    let mut frames = Vec::with_capacity(job.panes.len());
    for p in &job.panes {
        let t = Instant::now();
        let f = match job.slab {
            None => {
                let opts = MprOptions {
                    depth_mm: p.depth_mm,
                    kernel: KernelSpec::Linear,
                };
                let data = mpr.render(&p.rotation, &job.lattice, &opts)?;
                frame(
                    data,
                    job.lattice,
                    p.rotation,
                    "mpr".to_owned(),
                    WindowTarget::Value,
                    ms_since(t),
                    false,
                    String::new(),
                )
            }
            Some((thickness_mm, mode)) => {
                if caster.is_none() {
                    *caster = Some(RayCaster::new(volume)?);
                }
                let Some(c) = caster.as_ref() else {
                    unreachable!("caster was just built")
                };
                let slab = SlabOptions {
                    thickness_mm,
                    depth_mm: p.depth_mm,
                    mode,
                };
                let img = c.render_slab(
                    &p.rotation,
                    &job.lattice,
                    &slab,
                    &SamplingOptions::default(),
                )?;
                frame(
                    img.data,
                    job.lattice,
                    p.rotation,
                    format!("slab {} {thickness_mm:.1} mm", mode.name()),
                    ray_target(mode),
                    ms_since(t),
                    false,
                    ray_skipped(&img.stats),
                )
            }
        };
        frames.push(f);
    }
    Ok(frames)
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
    ffp_core::memory::check_memory("the cine frames and their writing", needed)?;
    Ok(())
}

fn cine_job(
    renderer: &Renderer,
    views: &[Rotation],
    lattice: &ImageLattice,
    progress: &dyn Fn(f32),
    cancel: &AtomicBool,
) -> Result<Vec<ImageF32>, ViewError> {
    let mut frames = Vec::with_capacity(views.len());
    #[allow(clippy::cast_precision_loss)]
    let n = views.len().max(1) as f32;
    let mut push = |data: Vec<f32>, k: usize| -> Result<(), ViewError> {
        let img = ImageF32::new(lattice.size(), data)
            .ok_or_else(|| ViewError::Unavailable("internal: frame size".into()))?;
        frames.push(img);
        #[allow(clippy::cast_precision_loss)]
        progress((k + 1) as f32 / n);
        Ok(())
    };
    match renderer {
        Renderer::Ffp(spectrum) => {
            let mut p = Projector::new(spectrum);
            for (k, r) in views.iter().enumerate() {
                if cancel.load(Ordering::Relaxed) {
                    return Err(ViewError::Cancelled);
                }
                push(p.render_image(r, lattice)?.0, k)?;
            }
        }
        Renderer::Ray(volume, method) => {
            let c = RayCaster::new(volume)?;
            for (k, r) in views.iter().enumerate() {
                if cancel.load(Ordering::Relaxed) {
                    return Err(ViewError::Cancelled);
                }
                push(c.render(r, lattice, &RayOptions::new(*method))?.data, k)?;
            }
        }
    }
    Ok(frames)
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
            cancel: Arc::clone(cancel),
        });
        let worker = std::thread::spawn({
            let mb = Arc::clone(&mb);
            move || refine_worker(&mb, &out)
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
