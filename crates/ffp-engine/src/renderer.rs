//! [`Renderer`]: prepare once per volume and method, then render any [`View`] into an [`Image`].

use std::sync::Arc;
use std::time::Instant;

use ffp_core::mpr::{Mpr, MprOptions};
use ffp_core::{Control, ImageLattice, Limits, Rotation, Volume};
use ffp_fourier::bandlimit::BandLimitReport;
use ffp_fourier::{Cue, Projector, Spectrum};
use ffp_raycast::{RayCaster, RayStats, SlabOptions};
use rayon::prelude::*;

use crate::{EngineError, Method, Result};

/// One view: the rotation of CONVENTIONS.md, the image lattice, and the depth of the slice plane
/// along the viewing direction (mm; MPR and slabs only, 0 for projections).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// `R`: the volume seen from this direction.
    pub rotation: Rotation,
    /// The image's pixels: `M1 x M2` of `p1 x p2` mm, centred on the volume's centre.
    pub lattice: ImageLattice,
    /// Depth `t` of the slice plane, mm.
    pub depth_mm: f64,
    /// Depth cue and light (ffp and `sum`): [`Cue::none`] for the plain projection.
    pub cue: Cue,
}

impl View {
    /// A view at depth 0.
    #[must_use]
    pub fn new(rotation: Rotation, lattice: ImageLattice) -> Self {
        Self {
            rotation,
            lattice,
            depth_mm: 0.0,
            cue: Cue::none(),
        }
    }

    /// This view with depth cue and light `cue`.
    #[must_use]
    pub fn with_cue(self, cue: Cue) -> Self {
        Self { cue, ..self }
    }

    /// The view with `rotation` whose lattice covers the volume's projected box (pixels of
    /// `pixel_mm`, default the smallest voxel spacing), so nothing wraps or is cut.
    ///
    /// # Errors
    /// [`EngineError::Core`] for a bad pixel size or an image with too many pixels.
    pub fn covering(
        volume: &Volume<f32>,
        rotation: Rotation,
        pixel_mm: Option<[f64; 2]>,
    ) -> Result<Self> {
        Ok(Self::new(
            rotation,
            ImageLattice::covering(volume, &rotation, pixel_mm)?,
        ))
    }

    /// A turntable of `frames` views turning the second angle (beta) through a full circle from
    /// (0, 0, 0), on one lattice that covers the volume at every angle (pixels of the smallest
    /// voxel spacing).
    ///
    /// # Errors
    /// [`EngineError::Core`] for an image with too many pixels.
    pub fn turntable(volume: &Volume<f32>, frames: usize) -> Result<Vec<Self>> {
        let step = 360.0 / frames.max(1) as f64;
        let rotations = turntable(ffp_core::Angles::default(), 2, step, frames)?;
        let lattice = covering_all(volume, &rotations, None)?;
        Ok(rotations
            .into_iter()
            .map(|r| Self::new(r, lattice))
            .collect())
    }

    /// This view with the slice plane at `depth_mm`.
    #[must_use]
    pub fn at_depth(self, depth_mm: f64) -> Self {
        Self { depth_mm, ..self }
    }
}

/// A rendered view: `M2` rows of `M1` float pixels on its lattice, and what the view computed
/// and skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// The pixels' lattice (size and pixel spacing).
    pub lattice: ImageLattice,
    /// Row-major pixels, `M1` per row, `M2` rows (CONVENTIONS.md's order).
    pub data: Vec<f32>,
    /// What this view did.
    pub report: ViewReport,
}

impl Image {
    /// `[M1, M2]`.
    #[must_use]
    pub fn size(&self) -> [usize; 2] {
        self.lattice.size()
    }

    /// The image for the writers of `ffp_io` (moves the pixels).
    #[must_use]
    #[allow(clippy::expect_used)]
    pub fn into_io(self) -> ffp_io::ImageF32 {
        // Every Image is made by a renderer with one value a pixel of its lattice, and its
        // fields are changed together or not at all: a mismatch is a bug in this crate.
        ffp_io::ImageF32::new(self.lattice.size(), self.data)
            .expect("an Image holds one value a pixel of its lattice")
    }
}

/// What one view computed and skipped, and its time.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewReport {
    /// The method's name ([`Method::name`]).
    pub method: String,
    /// Wall time of the view, ms.
    pub view_ms: f64,
    /// The method's own account.
    pub details: ViewDetails,
    /// The depth cue and light the view was rendered with (the light normalized).
    pub cue: Cue,
}

/// The method-specific part of a [`ViewReport`].
#[derive(Debug, Clone, PartialEq)]
pub enum ViewDetails {
    /// Fourier projection: the computed size, plane samples interpolated and mirrored, timings.
    Ffp(ffp_fourier::ViewReport),
    /// Ray casting: rays, samples taken and skipped; and for a band-limited sum, the finer lattice.
    Rays {
        /// Rays and samples.
        stats: RayStats,
        /// The band limit's lattices ([`Method::SumBandLimited`] only).
        band_limit: Option<BandLimitReport>,
    },
    /// MPR: every pixel is one interpolated sample; nothing is skipped.
    Mpr,
}

impl ViewReport {
    /// One line saying what was left out, for the window's status and logs.
    #[must_use]
    pub fn skipped(&self) -> String {
        match &self.details {
            ViewDetails::Ffp(r) => {
                let all = r.plane_samples + r.mirrored_samples;
                let pct = if all > 0 {
                    100.0 * r.mirrored_samples as f64 / all as f64
                } else {
                    0.0
                };
                format!("{pct:.0}% of plane samples mirrored (Hermitian), not interpolated")
            }
            ViewDetails::Rays { stats, .. } => format!(
                "{:.0}% of samples skipped (bricks), {:.0}% of rays missed",
                100.0 * stats.skipped_fraction(),
                100.0 * stats.missed_fraction()
            ),
            ViewDetails::Mpr => String::new(),
        }
    }
}

/// What preparation did, once per volume and method.
#[derive(Debug, Clone, PartialEq)]
pub struct PrepareReport {
    /// The method's name.
    pub method: String,
    /// Wall time, ms (0 for a renderer that shares another's preparation).
    pub prepare_ms: f64,
    /// The method's own account.
    pub details: PrepareDetails,
}

/// The method-specific part of a [`PrepareReport`].
#[derive(Debug, Clone, PartialEq)]
// One per renderer: its size costs nothing.
#[allow(clippy::large_enum_variant)]
pub enum PrepareDetails {
    /// The spectrum: kernel, crop, padding, bytes stored and saved, transforms run and skipped.
    Ffp {
        /// The spectrum's report.
        report: ffp_fourier::PrepareReport,
        /// The accuracy rule's predicted relative L2 error (`None` for a setting given by hand).
        predicted_error: Option<f64>,
    },
    /// The ray caster's value range and min/max bricks.
    Rays,
    /// The slicer's fill value (the volume's minimum).
    Mpr {
        /// Value of pixels outside the volume.
        fill: f32,
    },
}

/// What a renderer holds for its views, with the method's parameters, so that a core cannot be
/// paired with another method. One per renderer, so the variants' sizes cost nothing.
#[allow(clippy::large_enum_variant)]
enum Core {
    Ffp {
        spectrum: Arc<Spectrum>,
        projector: Box<Projector<'static>>,
    },
    Mpr {
        mpr: Mpr<'static>,
        kernel: ffp_core::KernelSpec,
    },
    Ray {
        caster: Arc<RayCaster<'static>>,
        options: ffp_raycast::RayOptions,
    },
    SumBandLimited {
        caster: Arc<RayCaster<'static>>,
        sampling: ffp_raycast::SamplingOptions,
    },
    Slab {
        caster: Arc<RayCaster<'static>>,
        thickness_mm: f64,
        mode: ffp_raycast::RayMethod,
        sampling: ffp_raycast::SamplingOptions,
    },
}

impl Core {
    /// The core of a ray-casting `method` over `caster`; `None` for the others.
    fn rays(method: &Method, caster: &Arc<RayCaster<'static>>) -> Option<Self> {
        let caster = Arc::clone(caster);
        Some(match *method {
            Method::Ray(options) => Self::Ray { caster, options },
            Method::SumBandLimited(sampling) => Self::SumBandLimited { caster, sampling },
            Method::Slab {
                thickness_mm,
                mode,
                sampling,
            } => Self::Slab {
                caster,
                thickness_mm,
                mode,
                sampling,
            },
            Method::Ffp(_) | Method::Mpr(_) => return None,
        })
    }

    fn caster(&self) -> Option<&Arc<RayCaster<'static>>> {
        match self {
            Self::Ray { caster, .. }
            | Self::SumBandLimited { caster, .. }
            | Self::Slab { caster, .. } => Some(caster),
            Self::Ffp { .. } | Self::Mpr { .. } => None,
        }
    }
}

/// A renderer for one volume and one [`Method`]: [`Renderer::prepare`] does the once-per-volume
/// work (the spectrum, the bricks), [`Renderer::render`] any number of views, each on any
/// lattice. It keeps per-size buffers and FFT plans between views, so keep one for a turntable.
///
/// Every allocation is checked against the [`Limits`] it was given, and with
/// [`Limits::threads`] set it renders on a pool of that many threads.
pub struct Renderer {
    volume: Arc<Volume<f32>>,
    method: Method,
    limits: Limits,
    pool: Option<Arc<rayon::ThreadPool>>,
    core: Core,
    prepared: PrepareReport,
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("method", &self.method)
            .field("dims", &self.volume.dims())
            .field("limits", &self.limits)
            .finish_non_exhaustive()
    }
}

fn pool_for(limits: &Limits) -> Result<Option<Arc<rayon::ThreadPool>>> {
    let Some(n) = limits.threads else {
        return Ok(None);
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(n.get())
        .thread_name(|k| format!("ffp-render-{k}"))
        .build()
        .map(|p| Some(Arc::new(p)))
        .map_err(|e| EngineError::Threads {
            threads: n.get(),
            reason: e.to_string(),
        })
}

fn install<R: Send>(pool: Option<&rayon::ThreadPool>, f: impl FnOnce() -> R + Send) -> R {
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}

impl Renderer {
    /// Prepares `method` for `volume` within `limits`, reporting progress to `control` and
    /// stopping when it is cancelled (the spectrum's 3D FFT checks between planes).
    ///
    /// # Errors
    /// [`EngineError::Fourier`] for a bad accuracy request or a volume whose projections float32
    /// cannot hold, [`EngineError::Core`]/[`EngineError::Fourier`]/[`EngineError::Raycast`] with
    /// the bytes when memory does not suffice, [`EngineError::Threads`],
    /// [`EngineError::Cancelled`].
    pub fn prepare(
        volume: impl Into<Arc<Volume<f32>>>,
        method: Method,
        limits: &Limits,
        control: &Control,
    ) -> Result<Self> {
        let volume = volume.into();
        let start = Instant::now();
        let pool = pool_for(limits)?;
        let (core, details) = install(pool.as_deref(), || -> Result<_> {
            Ok(match &method {
                Method::Ffp(options) => {
                    let options = ffp_fourier::PrepareOptions {
                        limits: *limits,
                        ..*options
                    };
                    let spectrum = Arc::new(
                        Spectrum::prepare(&volume, &options, control).map_err(cancel_fourier)?,
                    );
                    let details = PrepareDetails::Ffp {
                        report: spectrum.report().clone(),
                        predicted_error: spectrum.setting().predicted_error,
                    };
                    let projector = Box::new(Projector::shared(Arc::clone(&spectrum)));
                    (
                        Core::Ffp {
                            spectrum,
                            projector,
                        },
                        details,
                    )
                }
                Method::Mpr(kernel) => {
                    let mpr = Mpr::shared(Arc::clone(&volume)).with_limits(*limits);
                    let fill = mpr.fill();
                    let kernel = *kernel;
                    (Core::Mpr { mpr, kernel }, PrepareDetails::Mpr { fill })
                }
                Method::Ray(_) | Method::SumBandLimited(_) | Method::Slab { .. } => {
                    let caster = Arc::new(RayCaster::shared(Arc::clone(&volume), *limits)?);
                    let core = Core::rays(&method, &caster).ok_or_else(|| {
                        EngineError::Request(format!("{} casts no rays", method.name()))
                    })?;
                    (core, PrepareDetails::Rays)
                }
            })
        })?;
        let prepare_ms = match &details {
            PrepareDetails::Ffp { report, .. } => report.prepare_ms,
            _ => start.elapsed().as_secs_f64() * 1e3,
        };
        Ok(Self {
            prepared: PrepareReport {
                method: method.name(),
                prepare_ms,
                details,
            },
            volume,
            method,
            limits: *limits,
            pool,
            core,
        })
    }

    /// A Fourier renderer over a spectrum prepared before (by [`Renderer::spectrum`] of another
    /// renderer, or `ffp_fourier::Spectrum::prepare`) from `volume`: no work is repeated.
    ///
    /// # Errors
    /// [`EngineError::Request`] if the spectrum is not of a volume of `volume`'s dimensions and
    /// spacing, [`EngineError::Threads`].
    pub fn with_spectrum(
        volume: Arc<Volume<f32>>,
        spectrum: Arc<Spectrum>,
        limits: &Limits,
    ) -> Result<Self> {
        if spectrum.dims() != volume.dims() || spectrum.spacing() != volume.spacing() {
            return Err(EngineError::Request(
                "the spectrum was prepared from another volume".to_owned(),
            ));
        }
        let details = PrepareDetails::Ffp {
            report: spectrum.report().clone(),
            predicted_error: spectrum.setting().predicted_error,
        };
        let options = ffp_fourier::PrepareOptions {
            limits: *limits,
            ..ffp_fourier::PrepareOptions::default()
        };
        Ok(Self {
            prepared: PrepareReport {
                method: "ffp".to_owned(),
                prepare_ms: 0.0,
                details,
            },
            pool: pool_for(limits)?,
            volume,
            method: Method::Ffp(options),
            limits: *limits,
            core: Core::Ffp {
                projector: Box::new(Projector::shared(Arc::clone(&spectrum))),
                spectrum,
            },
        })
    }

    /// A renderer of `method` for the same volume that shares the ray caster's bricks where both
    /// cast rays (`sum`, `mip`, slabs); otherwise it prepares as [`Renderer::prepare`] does. A
    /// spectrum is not shared: one from [`Renderer::with_spectrum`] does not record the request
    /// it was prepared for, and sharing it would give another accuracy than the one asked for.
    ///
    /// # Errors
    /// As [`Renderer::prepare`].
    pub fn with_method(&self, method: Method, control: &Control) -> Result<Self> {
        let core = match (&self.core, &method) {
            (c, m) if c.caster().is_some() => c.caster().and_then(|caster| Core::rays(m, caster)),
            _ => None,
        };
        let Some(core) = core else {
            return Self::prepare(Arc::clone(&self.volume), method, &self.limits, control);
        };
        Ok(Self {
            prepared: PrepareReport {
                method: method.name(),
                prepare_ms: 0.0,
                details: self.prepared.details.clone(),
            },
            volume: Arc::clone(&self.volume),
            method,
            limits: self.limits,
            pool: self.pool.clone(),
            core,
        })
    }

    /// Prepares the method of `request` for views at `depth_mm` (the command line's and
    /// Python's way in): [`crate::MethodRequest::method`], then [`Renderer::prepare`] on the
    /// volume, or for a ray-cast `sum` or `mean` with the Hounsfield mapping
    /// ([`crate::MethodRequest::maps_volume`]) on [`crate::ct::to_attenuation`] of it.
    ///
    /// # Errors
    /// [`EngineError::Request`] for options that do not apply; those of [`Renderer::prepare`].
    pub fn prepare_request(
        volume: Arc<Volume<f32>>,
        request: &crate::MethodRequest,
        depth_mm: f64,
        spelling: crate::Spelling,
        limits: &Limits,
        control: &Control,
    ) -> Result<Self> {
        let method = request.method(depth_mm, spelling)?;
        let volume = if request.maps_volume() {
            crate::ct::to_attenuation(volume, limits)?
        } else {
            volume
        };
        Self::prepare(volume, method, limits, control)
    }

    /// The volume.
    #[must_use]
    pub fn volume(&self) -> &Arc<Volume<f32>> {
        &self.volume
    }

    /// The method.
    #[must_use]
    pub fn method(&self) -> &Method {
        &self.method
    }

    /// The limits every allocation is checked against.
    #[must_use]
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// What preparation did.
    #[must_use]
    pub fn prepare_report(&self) -> &PrepareReport {
        &self.prepared
    }

    /// The spectrum, for a Fourier renderer.
    #[must_use]
    pub fn spectrum(&self) -> Option<&Arc<Spectrum>> {
        match &self.core {
            Core::Ffp { spectrum, .. } => Some(spectrum),
            _ => None,
        }
    }

    /// Renders `view` into a new image.
    ///
    /// # Errors
    /// As [`Renderer::render_into`], and the bytes of the image if it does not fit.
    pub fn render(&mut self, view: &View) -> Result<Image> {
        self.render_with(view, &Control::none())
    }

    /// [`Renderer::render`] with progress and cancel (rays report by rows and stop at the next
    /// row; a Fourier view or a slice is one step).
    ///
    /// # Errors
    /// As [`Renderer::render_into`].
    pub fn render_with(&mut self, view: &View, control: &Control) -> Result<Image> {
        self.check_view(view)?;
        let mut data = self.limits.alloc("the image", view.lattice.len(), 0.0f32)?;
        let report = self.render_into(view, &mut data, control)?;
        Ok(Image {
            lattice: view.lattice,
            data,
            report,
        })
    }

    /// Renders `view` into `out` (row-major, `M2` rows of `M1`: one value a pixel), the caller's
    /// buffer, as RustFFT's `process_with_scratch` does: a loop over views allocates nothing
    /// but what a new image size needs.
    ///
    /// # Errors
    /// [`EngineError::Request`] for a depth given to a whole-ray method; [`EngineError::Core`]
    /// for a wrong `out` length or a depth that is not finite; the renderers' errors (too much
    /// work, not enough memory); [`EngineError::Cancelled`].
    pub fn render_into(
        &mut self,
        view: &View,
        out: &mut [f32],
        control: &Control,
    ) -> Result<ViewReport> {
        let cue = self.check_view(view)?;
        if out.len() != view.lattice.len() {
            let [m1, m2] = view.lattice.size();
            return Err(ffp_core::CoreError::OutputLength {
                m1,
                m2,
                got: out.len(),
            }
            .into());
        }
        if control.is_cancelled() {
            return Err(EngineError::Cancelled);
        }
        let start = Instant::now();
        let pool = self.pool.clone();
        let (core, volume, limits) = (&mut self.core, &self.volume, &self.limits);
        let details = install(pool.as_deref(), || {
            render_core(core, volume, limits, view, &cue, out, control)
        })?;
        let view_ms = match &details {
            ViewDetails::Ffp(r) => r.view_ms,
            _ => start.elapsed().as_secs_f64() * 1e3,
        };
        control.report(1.0);
        Ok(ViewReport {
            method: self.method.name(),
            view_ms,
            details,
            cue,
        })
    }

    /// Refuses what `view` asks of this method that has no meaning; its cue, validated.
    fn check_view(&self, view: &View) -> Result<Cue> {
        if view.depth_mm != 0.0 && !self.method.has_depth() {
            return Err(EngineError::Request(format!(
                "a depth has no meaning for a whole-ray projection ({}); use MPR or a slab",
                self.method.name()
            )));
        }
        let cue = view.cue.validate()?;
        let ray_sum = matches!(
            self.method,
            Method::Ray(o) if o.method == ffp_raycast::RayMethod::Sum
        );
        if !(matches!(self.method, Method::Ffp(_)) || ray_sum || cue.is_plain()) {
            return Err(EngineError::Request(format!(
                "a depth cue and shading apply to the transparent projections ffp and sum; not \
                 to {}",
                self.method.name()
            )));
        }
        Ok(cue)
    }

    /// Renders every view in turn (a cine), each on its own lattice, reporting the fraction of
    /// views done and stopping between views when `control` is cancelled. The memory of all the
    /// frames is checked against the limits before the first is rendered.
    ///
    /// # Errors
    /// [`EngineError::Core`] naming the bytes of the frames when they do not fit, and as
    /// [`Renderer::render_into`].
    pub fn render_all(&mut self, views: &[View], control: &Control) -> Result<Vec<Image>> {
        let bytes = views.iter().fold(0u64, |b, v| {
            b.saturating_add(ffp_core::memory::bytes_for::<f32>(v.lattice.len()))
        });
        self.limits.check("the frames", bytes)?;
        let mut frames = Vec::with_capacity(views.len());
        for (k, view) in views.iter().enumerate() {
            if control.is_cancelled() {
                return Err(EngineError::Cancelled);
            }
            frames.push(self.render_with(view, &control.part(k, views.len()))?);
        }
        Ok(frames)
    }
}

fn cancel_fourier(e: ffp_fourier::FourierError) -> EngineError {
    match e {
        ffp_fourier::FourierError::Cancelled => EngineError::Cancelled,
        e => e.into(),
    }
}

fn cancel_ray(e: ffp_raycast::RaycastError) -> EngineError {
    match e {
        ffp_raycast::RaycastError::Cancelled => EngineError::Cancelled,
        e => e.into(),
    }
}

/// `volume` with each voxel `A[i]` multiplied by the depth cue's `w(r3 . x_i)`, within `limits`.
fn depth_weighted(
    volume: &Volume<f32>,
    rotation: &Rotation,
    cue: &Cue,
    limits: &Limits,
) -> Result<Volume<f32>> {
    let dims = volume.dims();
    let n = dims.get();
    let d = volume.spacing().mm();
    let c = dims.centre();
    let r = ffp_fourier::cue::half_diagonal_mm(n, d);
    let r3 = rotation.view_dir();
    let mut data = limits.alloc("the depth-weighted volume", dims.len(), 0.0f32)?;
    let step = [0, 1, 2].map(|a| r3[a] * d[a]);
    data.par_chunks_mut(n[0])
        .zip(volume.data().par_chunks(n[0]))
        .enumerate()
        .for_each(|(row, (out, src))| {
            let (i1, i2) = (row % n[1], row / n[1]);
            let t12 = step[1] * (i1 as f64 - c[1] as f64) + step[2] * (i2 as f64 - c[2] as f64);
            for (i0, (o, &v)) in out.iter_mut().zip(src).enumerate() {
                let t = t12 + step[0] * (i0 as f64 - c[0] as f64);
                *o = (f64::from(v) * cue.weight(t, r)) as f32;
            }
        });
    Ok(Volume::from_vec(dims, volume.spacing(), data)?)
}

/// The light of a shaded `sum` of `volume` at `rotation` for the ray caster: `S (l1, l2, l3)` and
/// the depth cue's weight `w(t) = 1 - C (t + R) / (2 R)` as `w(0) + w'(0) t`.
fn ray_shading(
    volume: &Volume<f32>,
    cue: &Cue,
    light: &ffp_fourier::Light,
) -> ffp_raycast::Shading {
    let r = ffp_fourier::cue::half_diagonal_mm(volume.dims().get(), volume.spacing().mm());
    ffp_raycast::Shading {
        light_mm: light.direction.map(|l| l * light.strength),
        depth_weight: [cue.weight(0.0, r), -cue.depth_cue / (2.0 * r)],
    }
}

fn render_core(
    core: &mut Core,
    volume: &Volume<f32>,
    limits: &Limits,
    view: &View,
    cue: &Cue,
    out: &mut [f32],
    control: &Control,
) -> Result<ViewDetails> {
    let (rotation, lattice) = (&view.rotation, &view.lattice);
    Ok(match core {
        Core::Ffp { projector, .. } => {
            ViewDetails::Ffp(projector.render_cued(rotation, lattice, &view.cue, out)?)
        }
        Core::Mpr { mpr, kernel } => {
            let options = MprOptions {
                depth_mm: view.depth_mm,
                kernel: *kernel,
            };
            mpr.render_into(rotation, lattice, &options, out)?;
            ViewDetails::Mpr
        }
        Core::Ray { caster, options } => {
            // A light of strength 0 is none: the unshaded sum, bit for bit.
            let light = cue.light.filter(|l| l.strength > 0.0);
            let parts = if light.is_some() { 2 } else { 1 };
            // The depth-cued sum casts rays through the voxels weighted by w(r3 . x_i), the
            // volume whose exact transparent projection defines the depth-cued view, so that the
            // two compare as plain `sum` and `ffp` do (the weight is positive at every voxel
            // centre: the farthest corner of the box, where a full cue reaches 0, is none).
            let weighted = (cue.depth_cue > 0.0)
                .then(|| depth_weighted(volume, rotation, cue, limits))
                .transpose()?;
            let own = weighted
                .as_ref()
                .map(|w| RayCaster::with_limits(w, *limits))
                .transpose()?;
            let mut stats = own
                .as_ref()
                .unwrap_or(caster)
                .render_into(rotation, lattice, options, out, &control.part(0, parts))
                .map_err(cancel_ray)?;
            if let Some(light) = light {
                // Shading adds the light along the gradient of the unweighted voxels'
                // interpolant, weighed by the depth cue, on the same nodes (CONVENTIONS.md).
                drop(own);
                drop(weighted);
                let mut term = limits.alloc("the shading term", lattice.len(), 0.0f32)?;
                let lit = caster
                    .render_light_into(
                        rotation,
                        lattice,
                        &options.sampling,
                        &ray_shading(volume, cue, &light),
                        &mut term,
                        &control.part(1, parts),
                    )
                    .map_err(cancel_ray)?;
                for (o, t) in out.iter_mut().zip(&term) {
                    *o += *t;
                }
                stats = RayStats {
                    samples: stats.samples + lit.samples,
                    samples_skipped: stats.samples_skipped + lit.samples_skipped,
                    ..stats
                };
            }
            ViewDetails::Rays {
                stats,
                band_limit: None,
            }
        }
        Core::SumBandLimited { caster, sampling } => {
            let options = ffp_raycast::RayOptions {
                method: ffp_raycast::RayMethod::Sum,
                sampling: *sampling,
            };
            let mut stats = RayStats::default();
            let (image, report) = ffp_fourier::bandlimit::band_limited(
                volume,
                rotation,
                lattice,
                limits,
                |fine: &ImageLattice| -> Result<Vec<f32>> {
                    let mut data =
                        limits.alloc("the band limit's fine image", fine.len(), 0.0f32)?;
                    stats = caster
                        .render_into(rotation, fine, &options, &mut data, control)
                        .map_err(cancel_ray)?;
                    Ok(data)
                },
            )?;
            out.copy_from_slice(&image);
            ViewDetails::Rays {
                stats,
                band_limit: Some(report),
            }
        }
        Core::Slab {
            caster,
            thickness_mm,
            mode,
            sampling,
        } => {
            let slab = SlabOptions {
                thickness_mm: *thickness_mm,
                depth_mm: view.depth_mm,
                mode: *mode,
            };
            let stats = caster
                .render_slab_into(rotation, lattice, &slab, sampling, out, control)
                .map_err(cancel_ray)?;
            ViewDetails::Rays {
                stats,
                band_limit: None,
            }
        }
    })
}

/// The rotations of a turntable: `frames` views from `start`, turning the angle about image axis
/// `axis` (1, 2 or 3, CONVENTIONS.md's angle order) by `step_deg` a frame.
///
/// # Errors
/// [`EngineError::Request`] for an axis other than 1..=3, [`EngineError::Core`] for angles that
/// are not finite.
pub fn turntable(
    start: ffp_core::Angles,
    axis: usize,
    step_deg: f64,
    frames: usize,
) -> Result<Vec<Rotation>> {
    if !(1..=3).contains(&axis) {
        return Err(EngineError::Request(format!(
            "axis {axis} must be 1, 2 or 3"
        )));
    }
    (0..frames)
        .map(|k| {
            let mut a = start.to_array();
            let turn = step_deg * k as f64;
            a[axis - 1] += turn;
            Ok(Rotation::from_angles(ffp_core::Angles::new(
                a[0], a[1], a[2],
            )?))
        })
        .collect()
}

/// The rotations of a turntable about the image's vertical (v) axis: `frames` views from
/// `start`, the object turning by `step_deg` a frame so that from an anatomical view the patient
/// spins about the head-foot axis (from `anterior`, +90 degrees is the view from the patient's
/// left). Exact at multiples of 90 degrees, as [`Rotation::from_angles`] is.
#[must_use]
pub fn turntable_about_vertical(start: &Rotation, step_deg: f64, frames: usize) -> Vec<Rotation> {
    (0..frames)
        .map(|k| start.turned_about_v(step_deg * k as f64))
        .collect()
}

/// One lattice for every rotation: pixels of `pixel_mm` (default the smallest voxel spacing),
/// as many as the widest of their covering lattices needs, so a cine's frames share a size and
/// none is cut.
///
/// # Errors
/// [`EngineError::Core`] for a bad pixel size or an image with too many pixels.
pub fn covering_all(
    volume: &Volume<f32>,
    rotations: &[Rotation],
    pixel_mm: Option<[f64; 2]>,
) -> Result<ImageLattice> {
    let pixel = pixel_mm.unwrap_or([volume.spacing().min_mm(); 2]);
    let mut size = [1, 1];
    for r in rotations {
        let l = ImageLattice::covering(volume, r, Some(pixel))?;
        size = [size[0].max(l.size()[0]), size[1].max(l.size()[1])];
    }
    Ok(ImageLattice::new(size, pixel)?)
}

/// The lattice of views at `rotations`, as the command line picks it: `size` pixels of
/// `pixel_mm` (default the smallest voxel spacing) when a size is given, otherwise one lattice
/// that covers the volume's box at every rotation ([`covering_all`]).
///
/// # Errors
/// [`EngineError::Core`] for a bad size or pixel spacing or an image with too many pixels.
pub fn lattice_for(
    volume: &Volume<f32>,
    rotations: &[Rotation],
    size: Option<[usize; 2]>,
    pixel_mm: Option<[f64; 2]>,
) -> Result<ImageLattice> {
    match size {
        Some(size) => Ok(ImageLattice::new(
            size,
            pixel_mm.unwrap_or([volume.spacing().min_mm(); 2]),
        )?),
        None => covering_all(volume, rotations, pixel_mm),
    }
}
