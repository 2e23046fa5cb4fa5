//! Per view: the k-space plane through the shared resampler, then a 2D inverse FFT.

use std::sync::Arc;
use std::time::Instant;

use num_complex::Complex;
use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner};
use rustfft::{Fft, FftPlanner};

use ffp_core::lattice::covering_size;
use ffp_core::resample::{
    Edge, Footprint, Grid3, PlaneSampling, plane_footprint, resample_plane, resample_plane_jet,
};
use ffp_core::{Held, Limits};
use ffp_core::{ImageLattice, Rotation, ViewTransform};

use crate::Result;
use crate::cue::Cue;
use crate::fft3::C32;
use crate::spectrum::Spectrum;

/// Relative slack of the Nyquist-box test (see `render_full`).
const NYQUIST_SLACK: f64 = 1e-12;

/// What one view did and skipped.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ViewReport {
    /// `[M1, M2]` of the image computed (larger than asked when a zoomed image would wrap).
    pub computed_size: [usize; 2],
    /// Plane samples interpolated (the Hermitian half, `M1 (M2/2 + 1)`).
    pub plane_samples: u64,
    /// Plane samples not interpolated because they are the conjugates of computed ones.
    pub mirrored_samples: u64,
    /// Kernel taps per plane sample.
    pub taps_per_sample: u64,
    /// Time of the plane extraction, ms.
    pub extract_ms: f64,
    /// Time of the phase ramps and the two inverse FFT passes (along `a`, then, after a transpose,
    /// complex-to-real along `b`), ms.
    pub fft_ms: f64,
    /// Time of the last transpose into image rows, with the scale and an even `M1`'s Nyquist
    /// column, ms.
    pub reorder_ms: f64,
    /// Whole view, ms.
    pub view_ms: f64,
}

/// Buffers and plans for one image size, reused across views (no allocation in steady state).
struct Workspace {
    size: [usize; 2],
    ifft: Arc<dyn Fft<f32>>,
    c2r: Arc<dyn ComplexToReal<f32>>,
    half: Vec<C32>,
    trans: Vec<C32>,
    real: Vec<f32>,
    chunk_scratch: Vec<Vec<C32>>,
    col_phase: Vec<C32>,
    row_phase: Vec<C32>,
    full: Vec<f32>,
    /// The unpaired Nyquist column `a = -M1/2` of an even `M1`, all `M2` rows, and its transform.
    nyquist_fft: Arc<dyn Fft<f32>>,
    nyquist: Vec<C32>,
    nyquist_scratch: Vec<C32>,
    nyquist_real: Vec<f32>,
}

/// The FFT planners of a projector: they keep every plan they made, so a size seen before costs
/// nothing to plan again.
struct Planners {
    complex: FftPlanner<f32>,
    real: RealFftPlanner<f32>,
}

/// Workspaces kept per projector: the computed size follows the projected support, so a turntable
/// or a drag cycles through a few sizes, and each keeps its buffers instead of reallocating.
const WORKSPACES: usize = 8;

impl Workspace {
    /// The bytes of the buffers of one image size (the FFT plans are small beside them).
    fn bytes(size: [usize; 2], scratch_len: usize, widened: bool) -> u64 {
        let [m1, m2] = size.map(|m| m as u64);
        let m2h = m2 / 2 + 1;
        let c = std::mem::size_of::<C32>() as u64;
        let chunks = rayon::current_num_threads().max(1) as u64;
        let complex = 2 * m1 * m2h + chunks * scratch_len as u64 + m1 + m2h + 2 * m2;
        let real = m1 * m2 + m2 + if widened { m1 * m2 } else { 0 };
        complex
            .saturating_mul(c)
            .saturating_add(real.saturating_mul(4))
    }

    fn new(
        size: [usize; 2],
        planners: &mut Planners,
        widened: bool,
        limits: &Limits,
    ) -> Result<Self> {
        let [m1, m2] = size;
        let m2h = m2 / 2 + 1;
        // Every size reaching here is a validated lattice's (at most 2^28 pixels), so no product
        // below overflows; the memory check comes before the plans, whose twiddles are O(M).
        let before_plans = Self::bytes(size, 0, widened);
        limits.check("the Fourier view buffers", before_plans)?;
        let ifft = planners.complex.plan_fft_inverse(m1);
        let c2r = planners.real.plan_fft_inverse(m2);
        let nyquist_fft = planners.complex.plan_fft_inverse(m2);
        let chunks = rayon::current_num_threads().max(1);
        let scratch_len = ifft.get_inplace_scratch_len().max(c2r.get_scratch_len());
        limits.check(
            "the Fourier view buffers",
            Self::bytes(size, scratch_len, widened),
        )?;
        let what = "the Fourier view buffers";
        let zero = C32::default();
        Ok(Self {
            size,
            half: limits.alloc(what, m1 * m2h, zero)?,
            trans: limits.alloc(what, m1 * m2h, zero)?,
            real: limits.alloc(what, m1 * m2, 0.0)?,
            chunk_scratch: (0..chunks)
                .map(|_| limits.alloc(what, scratch_len, zero))
                .collect::<ffp_core::Result<_>>()?,
            col_phase: limits.alloc(what, m1, zero)?,
            row_phase: limits.alloc(what, m2h, zero)?,
            full: Vec::new(),
            nyquist: limits.alloc(what, m2, zero)?,
            nyquist_scratch: limits.alloc(what, nyquist_fft.get_inplace_scratch_len(), zero)?,
            nyquist_real: limits.alloc(what, m2, 0.0)?,
            nyquist_fft,
            ifft,
            c2r,
        })
    }
}

/// Renders views of one prepared spectrum. Holds its FFT plans and the buffers of the last few
/// computed sizes, so keep one for a sequence of views.
pub struct Projector<'s> {
    spectrum: Held<'s, Spectrum>,
    planners: Planners,
    /// Most recently used first, at most [`WORKSPACES`].
    workspaces: Vec<Workspace>,
}

impl Projector<'static> {
    /// [`Projector::new`] over a spectrum it shares, so the projector owns what it holds (a
    /// worker thread's, a Python object's).
    #[must_use]
    pub fn shared(spectrum: std::sync::Arc<Spectrum>) -> Self {
        Self::held(Held::Shared(spectrum))
    }
}

impl<'s> Projector<'s> {
    /// A projector over `spectrum`.
    #[must_use]
    pub fn new(spectrum: &'s Spectrum) -> Self {
        Self::held(Held::Borrowed(spectrum))
    }

    fn held(spectrum: Held<'s, Spectrum>) -> Self {
        Self {
            spectrum,
            planners: Planners {
                complex: FftPlanner::new(),
                real: RealFftPlanner::new(),
            },
            workspaces: Vec::new(),
        }
    }

    /// The image size computed for a requested lattice: the request, widened where it does not cover
    /// the projected support (a zoomed view would otherwise wrap the rest of the object back in).
    /// The projected support is the shadow of the support's outer bricks, each widened by a voxel,
    /// not of its bounding box, whose corners a round object leaves empty (a ball's box casts a
    /// shadow up to 1.7 times as wide as the ball's).
    ///
    /// # Errors
    /// [`ffp_core::CoreError::ImageTooLarge`] if the widened image would have more than
    /// [`ffp_core::lattice::MAX_IMAGE_PIXELS`] pixels (pixels far finer than the voxels).
    pub fn computed_size(&self, rotation: &Rotation, lattice: &ImageLattice) -> Result<[usize; 2]> {
        let s = &*self.spectrum;
        let req = lattice.size();
        let pixel = lattice.pixel_mm();
        let axes = [rotation.u_axis(), rotation.v_axis()];
        let mut size = req;
        for (axis, m) in size.iter_mut().enumerate() {
            let r = axes[axis];
            let (lo, hi) =
                s.shell
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (c, h)| {
                        let mid = r[0] * c[0] + r[1] * c[1] + r[2] * c[2];
                        let half = r[0].abs() * h[0] + r[1].abs() * h[1] + r[2].abs() * h[2];
                        (lo.min(mid - half), hi.max(mid + half))
                    });
            *m = (*m).max(covering_size(lo, hi, pixel[axis])?);
        }
        // Validates the product against the pixel limit.
        ImageLattice::new(size, pixel)?;
        Ok(size)
    }

    /// Renders the transparent projection of `rotation` on `lattice` into `out` (row-major, `M2`
    /// rows of `M1`, value x mm).
    ///
    /// # Errors
    /// [`ffp_core::CoreError::OutputLength`] if `out.len() != lattice.len()`,
    /// [`ffp_core::CoreError::ImageTooLarge`] (see [`Projector::computed_size`]) and
    /// [`ffp_core::CoreError::TooMuchMemory`] if the view's buffers do not fit.
    pub fn render(
        &mut self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        out: &mut [f32],
    ) -> Result<ViewReport> {
        self.render_cued(rotation, lattice, &Cue::none(), out)
    }

    /// [`Projector::render`] with a depth cue and shading (see [`crate::cue`]): the plane is read
    /// once with the derivative along the viewing direction from the same kernel taps, and the
    /// light is a factor on its samples. A plain `cue` renders by the plain path, bit for bit.
    ///
    /// # Errors
    /// As [`Projector::render`], and [`crate::FourierError::BadCue`] for a cue that has no meaning,
    /// or that the spectrum's kernel cannot differentiate (the nearest-neighbour box).
    pub fn render_cued(
        &mut self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        cue: &Cue,
        out: &mut [f32],
    ) -> Result<ViewReport> {
        let cue = cue.validate()?;
        if cue.needs_derivative() && self.spectrum.setting.kernel.width() < 2 {
            return Err(crate::FourierError::BadCue(format!(
                "a depth cue needs a differentiable k-space kernel, not {}",
                self.spectrum.setting.kernel.name()
            )));
        }
        if out.len() != lattice.len() {
            let [m1, m2] = lattice.size();
            return Err(ffp_core::CoreError::OutputLength {
                m1,
                m2,
                got: out.len(),
            }
            .into());
        }
        let start = Instant::now();
        let size = self.computed_size(rotation, lattice)?;
        let widened = size != lattice.size();
        match self.workspaces.iter().position(|w| w.size == size) {
            Some(i) => self.workspaces[..=i].rotate_right(1),
            None => {
                self.workspaces.truncate(WORKSPACES - 1);
                let ws = Workspace::new(size, &mut self.planners, widened, &self.spectrum.limits)?;
                self.workspaces.insert(0, ws);
            }
        }
        let spectrum = &*self.spectrum;
        let ws = &mut self.workspaces[0];
        let computed = ImageLattice::new(size, lattice.pixel_mm())?;
        let mut report = if widened {
            let mut full = std::mem::take(&mut ws.full);
            if full.len() != computed.len() {
                full = spectrum
                    .limits
                    .alloc("the Fourier view buffers", computed.len(), 0.0)?;
            }
            let r = render_full(spectrum, rotation, &computed, &cue, ws, &mut full);
            let [m1, m2] = lattice.size();
            let off = [size[0] / 2 - m1 / 2, size[1] / 2 - m2 / 2];
            out.par_chunks_mut(m1).enumerate().for_each(|(v, row)| {
                let src = (v + off[1]) * size[0] + off[0];
                row.copy_from_slice(&full[src..src + m1]);
            });
            ws.full = full;
            r
        } else {
            render_full(spectrum, rotation, &computed, &cue, ws, out)
        };
        report.view_ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(report)
    }

    /// What the view of `rotation` on `lattice` reads of the spectrum ([`Footprint`]): its plane
    /// and an even `M1`'s Nyquist column, on the image size [`Projector::render`] computes. The
    /// column's lines are counted apart from the plane's, so shared ones count twice (a column of
    /// `M2` points beside a plane of `M1 M2 / 2`).
    ///
    /// # Errors
    /// As [`Projector::computed_size`].
    pub fn footprint(&self, rotation: &Rotation, lattice: &ImageLattice) -> Result<Footprint> {
        let s = &*self.spectrum;
        let computed =
            ImageLattice::new(self.computed_size(rotation, lattice)?, lattice.pixel_mm())?;
        let (plane, column) = view_planes(s, rotation, &computed);
        let grid = Grid3::new(&s.half.data, s.half.stored);
        let f = plane_footprint(&grid, &s.setting.kernel, &plane);
        Ok(column.map_or(f, |c| f.plus(plane_footprint(&grid, &s.setting.kernel, &c))))
    }

    /// Renders into a new image.
    ///
    /// # Errors
    /// As [`Projector::render`].
    pub fn render_image(
        &mut self,
        rotation: &Rotation,
        lattice: &ImageLattice,
    ) -> Result<(Vec<f32>, ViewReport)> {
        self.render_image_cued(rotation, lattice, &Cue::none())
    }

    /// [`Projector::render_cued`] into a new image.
    ///
    /// # Errors
    /// As [`Projector::render_cued`].
    pub fn render_image_cued(
        &mut self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        cue: &Cue,
    ) -> Result<(Vec<f32>, ViewReport)> {
        // A view that cannot be computed fails before the image is allocated (the check is a
        // pass over the support's few outer bricks).
        self.computed_size(rotation, lattice)?;
        let mut out =
            self.spectrum
                .limits
                .alloc("the Fourier projection image", lattice.len(), 0.0)?;
        let r = self.render_cued(rotation, lattice, cue, &mut out)?;
        Ok((out, r))
    }
}

/// The per-sample combination of a cued view's plane (see [`crate::cue`]): in the frame of the
/// transformed box, `h = A v + B i d` (the depth-weighted spectrum from the value `v` and the
/// derivative `d` along the grid direction of `r3`), then the light's
/// `h (1 + i 2 pi S (l1 q1 + l2 q2)) + E v`.
#[derive(Clone, Copy)]
struct CueFactors {
    a: f32,
    b: f32,
    /// `2 pi S l1 / (M1 p1)` and `2 pi S l2 / (M2 p2)`: the light's factor per plane index.
    ka: f32,
    kb: f32,
    e: f32,
    lit: bool,
}

impl CueFactors {
    fn new(s: &Spectrum, rotation: &Rotation, lattice: &ImageLattice, cue: &Cue) -> Self {
        let r3 = rotation.view_dir();
        let r = s.half_diagonal_mm;
        let c = cue.depth_cue;
        let shift = r3[0] * s.centre_mm[0] + r3[1] * s.centre_mm[1] + r3[2] * s.centre_mm[2];
        let slope = c / (2.0 * r);
        let [m1, m2] = lattice.size();
        let [p1, p2] = lattice.pixel_mm();
        let tau = 2.0 * std::f64::consts::PI;
        let (ka, kb, e, lit) = match cue.light {
            Some(l) if l.strength > 0.0 => (
                tau * l.strength * l.direction[0] / (m1 as f64 * p1),
                tau * l.strength * l.direction[1] / (m2 as f64 * p2),
                l.strength * l.direction[2] * slope,
                true,
            ),
            _ => (0.0, 0.0, 0.0, false),
        };
        Self {
            a: (1.0 - 0.5 * c - slope * shift) as f32,
            b: (-slope / tau) as f32,
            ka: ka as f32,
            kb: kb as f32,
            e: e as f32,
            lit,
        }
    }

    /// The combined sample at signed plane indices `(qa, qb)`.
    #[inline(always)]
    fn apply(&self, qa: f32, qb: f32, v: C32, d: C32) -> C32 {
        let h = v * self.a + C32::new(-d.im, d.re) * self.b;
        if self.lit {
            let f = self.ka * qa + self.kb * qb;
            h + C32::new(-h.im, h.re) * f + v * self.e
        } else {
            h
        }
    }

    /// The exact zero frequency (prescaled) of a cued view.
    fn dc(&self, s: &Spectrum, rotation: &Rotation, cue: &Cue) -> f32 {
        let r3 = rotation.view_dir();
        let m = s.moment_mm;
        let tm = r3[0] * m[0] + r3[1] * m[1] + r3[2] * m[2];
        let slope = cue.depth_cue / (2.0 * s.half_diagonal_mm);
        let weighted = (1.0 - 0.5 * cue.depth_cue) * s.sum - slope * tm;
        ((weighted + f64::from(self.e) * s.sum) * s.prescale) as f32
    }
}

/// The plane of a view in the spectrum's stored grid coordinates: the Hermitian half of
/// `M1 (M2/2 + 1)` points, and for an even `M1` the column `a = -M1/2` (all `M2` rows), which has
/// no partner among the half's points.
fn view_planes(
    s: &Spectrum,
    rotation: &Rotation,
    lattice: &ImageLattice,
) -> (PlaneSampling<C32>, Option<PlaneSampling<C32>>) {
    let [m1, m2] = lattice.size();
    let m2h = m2 / 2 + 1;
    let [f1, f2] = lattice.centre();
    let l = s.half.padded;
    let h = s.half.margin as f64;
    // Plane point (a, b) in stored grid coordinates: kappa = (a/(M1 p1) r1 + b/(M2 p2) r2) o d o L,
    // shifted by the h mirrored planes on the first axis: nu T^-T scaled by the padded size.
    let view = ViewTransform::new(*rotation, s.spacing, lattice.pixel_mm());
    let [du, dv] = view.kspace_steps([m1, m2], l);
    let a0 = -(f1 as f64);
    let plane = PlaneSampling {
        origin: [a0 * du[0] + h, a0 * du[1], a0 * du[2]],
        step_u: du,
        step_v: dv,
        size: [m1, m2h],
        edges: [Edge::Clamp, Edge::Wrap, Edge::Wrap],
        // The Nyquist box, inclusive, widened by 1e-12 relative (as the direct-DFT reference is) so
        // that plane points exactly on its faces are not dropped for the last bit of their
        // coordinate (-10 * 24/20 is -12.000000000000002).
        domain: [
            [
                h - NYQUIST_SLACK * l[0] as f64,
                h + l[0] as f64 / 2.0 * (1.0 + NYQUIST_SLACK),
            ],
            [
                -(l[1] as f64) / 2.0 * (1.0 + NYQUIST_SLACK),
                l[1] as f64 / 2.0 * (1.0 + NYQUIST_SLACK),
            ],
            [
                -(l[2] as f64) / 2.0 * (1.0 + NYQUIST_SLACK),
                l[2] as f64 / 2.0 * (1.0 + NYQUIST_SLACK),
            ],
        ],
        fill: C32::default(),
        hermitian_centre: Some([h, 0.0, 0.0]),
    };
    let column = (m1 % 2 == 0).then(|| PlaneSampling {
        origin: [0, 1, 2].map(|k| plane.origin[k] - f2 as f64 * dv[k]),
        size: [1, m2],
        ..plane
    });
    (plane, column)
}

fn render_full(
    s: &Spectrum,
    rotation: &Rotation,
    lattice: &ImageLattice,
    cue: &Cue,
    ws: &mut Workspace,
    out: &mut [f32],
) -> ViewReport {
    let t0 = Instant::now();
    let [m1, m2] = lattice.size();
    let m2h = m2 / 2 + 1;
    let [p1, p2] = lattice.pixel_mm();
    let [f1, f2] = lattice.centre();
    let l = s.half.padded;
    let (r1, r2) = (rotation.u_axis(), rotation.v_axis());

    let (plane, column) = view_planes(s, rotation, lattice);
    let grid = Grid3::new(&s.half.data, s.half.stored);
    let simd = ffp_core::simd::Avx2::detect(&s.limits);
    let cued = (!cue.is_plain()).then(|| CueFactors::new(s, rotation, lattice, cue));
    // The derivative along r3 in grid coordinates: kappa_a = k_a d_a L_a.
    let r3 = rotation.view_dir();
    let dir = [0, 1, 2].map(|a| r3[a] * s.spacing.mm()[a] * l[a] as f64);
    match cued {
        None => resample_plane(&grid, &s.setting.kernel, &plane, &mut ws.half, simd),
        Some(cf) => {
            let finish =
                |a: usize, b: usize, v: C32, d: C32| cf.apply(a as f32 - f1 as f32, b as f32, v, d);
            resample_plane_jet(
                &grid,
                &s.setting.kernel,
                &plane,
                dir,
                &finish,
                &mut ws.half,
                simd,
            );
        }
    }
    // The zero frequency is the mass of the transformed box, known exactly: use it, so that every
    // view conserves mass to float precision whatever the tolerance (a cued view's: the weighted
    // mass, from the volume's first moments).
    ws.half[f1] = C32::new(
        cued.map_or_else(|| s.dc(), |cf| cf.dc(s, rotation, cue)),
        0.0,
    );
    let even_m1 = column.is_some();
    if let Some(column) = &column {
        // For an even M1 the column a = -M1/2 has no partner +M1/2 among the plane points, so the
        // half plane cannot stand for it by conjugate symmetry. It is taken out of the half plane and
        // added on its own below: all M2 of its samples, inverse transformed along b, real part, as
        // CONVENTIONS.md's exact answer takes it.
        for row in ws.half.chunks_mut(m1) {
            row[0] = C32::default();
        }
        match cued {
            None => resample_plane(&grid, &s.setting.kernel, column, &mut ws.nyquist, simd),
            Some(cf) => {
                let qa = -((m1 / 2) as f32);
                let finish =
                    |_: usize, j: usize, v: C32, d: C32| cf.apply(qa, j as f32 - f2 as f32, v, d);
                resample_plane_jet(
                    &grid,
                    &s.setting.kernel,
                    column,
                    dir,
                    &finish,
                    &mut ws.nyquist,
                    simd,
                );
            }
        }
    }
    let t1 = Instant::now();

    // The shift of the transformed box's centre is a phase ramp, separable in a and b; the
    // normalization d1 d2 d3 / (M1 p1 M2 p2) of CONVENTIONS.md's inverse DFT rides on the row factor.
    // So does the conventions' pixel order: pixel (u, v) is FFT index (u - f1, v - f2), and that
    // circular shift of the output is the ramp exp(-2 pi i (a f1 / M1 + b f2 / M2)) on the input,
    // which leaves the transforms' output in pixel order (a transpose away from the image).
    let c = s.centre_mm;
    let alpha = (r1[0] * c[0] + r1[1] * c[1] + r1[2] * c[2]) / (m1 as f64 * p1);
    let beta = (r2[0] * c[0] + r2[1] * c[1] + r2[2] * c[2]) / (m2 as f64 * p2);
    let (shift_a, shift_b) = (f1 as f64 / m1 as f64, f2 as f64 / m2 as f64);
    // The normalization is split into a power of two, applied in f64 at the very end together
    // with the spectrum's prescale, and a factor in [1, 2) that rides on the phase ramp. For
    // spacings of 1e24 mm the normalization alone is ~1e21, and on top of the prescaled spectrum
    // (~2^60) it overflowed float32 inside the FFT. Scaling by a power of two commutes with every
    // rounding in between, so for ordinary spacings the image is the same bit for bit.
    let scale_full = s.spacing.voxel_volume_mm3() / (m1 as f64 * p1 * m2 as f64 * p2);
    let scale_exp = scale_full.log2().floor().clamp(-1000.0, 1000.0) as i32;
    let scale = scale_full / 2f64.powi(scale_exp);
    let tau = -2.0 * std::f64::consts::PI;
    for (i, ph) in ws.col_phase.iter_mut().enumerate() {
        let z = Complex::from_polar(1.0, tau * (i as f64 - f1 as f64) * (alpha + shift_a));
        *ph = Complex::new(z.re as f32, z.im as f32);
    }
    for (b, ph) in ws.row_phase.iter_mut().enumerate() {
        let z = Complex::from_polar(scale, tau * b as f64 * (beta + shift_b));
        *ph = Complex::new(z.re as f32, z.im as f32);
    }

    if even_m1 {
        // The column's own phase, without the pixel shift of `col_phase`: its image is added below
        // with the pixel-order sign (-1)^(u - f1) directly.
        let ph_a = {
            let z = Complex::from_polar(1.0, tau * -(f1 as f64) * alpha);
            Complex::new(z.re as f32, z.im as f32)
        };
        for (j, x) in ws.nyquist.iter_mut().enumerate() {
            let z = Complex::from_polar(scale, tau * (j as f64 - f2 as f64) * beta);
            *x *= ph_a * C32::new(z.re as f32, z.im as f32);
        }
        ws.nyquist.rotate_left(f2);
        ws.nyquist_fft
            .process_with_scratch(&mut ws.nyquist, &mut ws.nyquist_scratch);
        for (v, y) in ws.nyquist_real.iter_mut().enumerate() {
            *y = ws.nyquist[(v + m2 - f2) % m2].re;
        }
    }

    // Inverse FFT along a for each b (rows of `half`), after moving a = 0 to index 0.
    let chunks = ws.chunk_scratch.len();
    let rows_per_chunk = m2h.div_ceil(chunks);
    let (ifft, col_phase, row_phase) = (&ws.ifft, &ws.col_phase, &ws.row_phase);
    ws.half
        .par_chunks_mut(rows_per_chunk * m1)
        .zip(ws.chunk_scratch.par_iter_mut())
        .enumerate()
        .for_each(|(ci, (rows, scratch))| {
            for (rb, row) in rows.chunks_mut(m1).enumerate() {
                let ph_b = row_phase[ci * rows_per_chunk + rb];
                for (x, ph_a) in row.iter_mut().zip(col_phase) {
                    *x *= ph_a * ph_b;
                }
                row.rotate_left(f1);
            }
            ifft.process_with_scratch(rows, &mut scratch[..ifft.get_inplace_scratch_len()]);
        });

    // Transpose to rows of constant a, then complex-to-real along b, in one parallel pass (each
    // pass wakes the pool: a few tens of microseconds of a view of about two milliseconds).
    let half = &ws.half;
    let rows_per_chunk = m1.div_ceil(chunks);
    let c2r = &ws.c2r;
    ws.trans
        .par_chunks_mut(rows_per_chunk * m2h)
        .zip(ws.real.par_chunks_mut(rows_per_chunk * m2))
        .zip(ws.chunk_scratch.par_iter_mut())
        .enumerate()
        .for_each(|(ci, ((tin, rout), scratch))| {
            for (ra, (tr, rr)) in tin.chunks_mut(m2h).zip(rout.chunks_mut(m2)).enumerate() {
                let a = ci * rows_per_chunk + ra;
                for (b, x) in tr.iter_mut().enumerate() {
                    *x = half[b * m1 + a];
                }
                // The DC and (even M2) Nyquist entries of a real signal's half spectrum are real;
                // what imaginary part they have comes from the unpaired Nyquist row of an even M1,
                // and dropping it is taking the real part of the full inverse, as the exact answer
                // does.
                tr[0].im = 0.0;
                if m2 % 2 == 0 {
                    tr[m2h - 1].im = 0.0;
                }
                // Lengths match the plan and the DC/Nyquist entries are real, so realfft cannot fail.
                let _ = c2r.process_with_scratch(tr, rr, &mut scratch[..c2r.get_scratch_len()]);
            }
        });

    let t2 = Instant::now();

    // Transpose to rows of constant v: the phase ramps above already put pixel (u, v) at (u, v).
    let (real, nyquist) = (&ws.real, &ws.nyquist_real);
    // A power of two (both factors are), applied in f64: exact wherever the pixel is a normal
    // float32, which the preparation's range checks make sure of.
    let unscale = 2f64.powi(scale_exp) / s.prescale;
    let apply = |x: f32| (f64::from(x) * unscale) as f32;
    out.par_chunks_mut(m1).enumerate().for_each(|(v, row)| {
        for (x, column) in row.iter_mut().zip(real.chunks_exact(m2)) {
            *x = apply(column[v]);
        }
        if even_m1 {
            // exp(2 pi i (-M1/2) (u - f1) / M1) = (-1)^(u - f1), and f1 = M1/2.
            let y = apply(nyquist[v]);
            for (u, x) in row.iter_mut().enumerate() {
                *x += if (u + f1) % 2 == 0 { y } else { -y };
            }
        }
    });
    let t3 = Instant::now();
    let w = s.setting.kernel.width() as u64;
    ViewReport {
        computed_size: [m1, m2],
        plane_samples: (m1 * m2h) as u64,
        mirrored_samples: (m1 * (m2 - m2h)) as u64,
        taps_per_sample: w * w * w,
        extract_ms: (t1 - t0).as_secs_f64() * 1e3,
        fft_ms: (t2 - t1).as_secs_f64() * 1e3,
        reorder_ms: (t3 - t2).as_secs_f64() * 1e3,
        view_ms: 0.0,
    }
}
