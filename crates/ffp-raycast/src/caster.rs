//! The ray caster of one volume: preparation (value range, bricks) and rendering of views and slabs.

use ffp_core::{ImageLattice, Rotation, Volume, memory::try_alloc};
use rayon::prelude::*;

use crate::bricks::Bricks;
use crate::clip::Direction;
use crate::control::{RenderControl, RowCounter};
use crate::march::{
    Acc, Ctx, CubicNodes, Extent, MaxAcc, MeanAcc, MinAcc, NodeLattice, NodeSampler, SkipHint,
    SliceNodes, StepNodes, SumAcc, snap,
};
use crate::sampler::{TapRule, VolView};
use crate::{
    Interpolation, RayImage, RayMethod, RayOptions, RayStats, RaycastError, Result, Sampling,
    SamplingOptions, Skipping, SlabOptions,
};

/// The most samples one ray may take with [`Sampling::StepMm`] (a guard against steps so small that
/// a render would never end).
pub const MAX_SAMPLES_PER_RAY: f64 = 1e8;

/// A ray caster prepared for one volume: its value range (for the miss values) and its min/max
/// bricks, computed once so that views cost only their rays.
#[derive(Debug, Clone)]
pub struct RayCaster<'v> {
    volume: &'v Volume<f32>,
    min: f32,
    max: f32,
    bricks: Bricks,
}

impl<'v> RayCaster<'v> {
    /// Prepares `volume`: one pass for its value range, one for the bricks (about 1/170 of the
    /// volume's memory).
    ///
    /// # Errors
    /// [`RaycastError::Core`] if the bricks do not fit in memory.
    pub fn new(volume: &'v Volume<f32>) -> Result<Self> {
        let stats = volume.stats();
        let (min, max) = if stats.min <= stats.max {
            (stats.min, stats.max)
        } else {
            (0.0, 0.0)
        };
        Ok(Self {
            volume,
            min,
            max,
            bricks: Bricks::build(volume)?,
        })
    }

    /// The volume.
    #[must_use]
    pub fn volume(&self) -> &'v Volume<f32> {
        self.volume
    }

    /// The value of a ray that misses the volume (or whose every sample is missing): 0 for `sum` and
    /// `mean`, the volume's minimum for `mip`, its maximum for `minip` (0 for an all-NaN volume).
    #[must_use]
    pub fn miss_value(&self, method: RayMethod) -> f32 {
        match method {
            RayMethod::Sum | RayMethod::Mean => 0.0,
            RayMethod::Mip => self.min,
            RayMethod::Minip => self.max,
        }
    }

    /// Renders a whole-ray projection.
    ///
    /// # Errors
    /// [`RaycastError::BadStep`] or [`RaycastError::TooManySamples`] for a bad
    /// [`Sampling::StepMm`], [`RaycastError::Core`] if the image does not fit in memory.
    pub fn render(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        options: &RayOptions,
    ) -> Result<RayImage> {
        let mut data = try_alloc("ray-cast image", lattice.len(), 0.0f32)?;
        let stats = self.render_into(rotation, lattice, options, &mut data)?;
        Ok(RayImage {
            size: lattice.size(),
            data,
            stats,
        })
    }

    /// [`RayCaster::render`] into `out` (row-major, `M2` rows of `M1`).
    ///
    /// # Errors
    /// As [`RayCaster::render`], and [`RaycastError::OutputLength`] if `out` is not one value a pixel.
    pub fn render_into(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        options: &RayOptions,
        out: &mut [f32],
    ) -> Result<RayStats> {
        self.render_into_with(rotation, lattice, options, out, &RenderControl::none())
    }

    /// [`RayCaster::render_into`] with progress and cancel: `control.cancel` is read before each row
    /// and `control.progress` told the fraction of rows done after each. The image is the image of
    /// [`RayCaster::render_into`] bit for bit (the hooks touch no pixel).
    ///
    /// # Errors
    /// As [`RayCaster::render_into`], and [`RaycastError::Cancelled`] if the flag was set before the
    /// last row was done (`out` is then partly written).
    pub fn render_into_with(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        options: &RayOptions,
        out: &mut [f32],
        control: &RenderControl<'_>,
    ) -> Result<RayStats> {
        self.render_impl(
            rotation,
            lattice,
            options.method,
            Extent::Full,
            &options.sampling,
            out,
            control,
        )
    }

    /// Renders a thick slab: `slab.mode` over `tau` in `[depth - T/2, depth + T/2]` mm.
    ///
    /// # Errors
    /// [`RaycastError::BadSlab`], and as [`RayCaster::render`].
    pub fn render_slab(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        slab: &SlabOptions,
        sampling: &SamplingOptions,
    ) -> Result<RayImage> {
        let mut data = try_alloc("ray-cast image", lattice.len(), 0.0f32)?;
        let stats = self.render_slab_into(rotation, lattice, slab, sampling, &mut data)?;
        Ok(RayImage {
            size: lattice.size(),
            data,
            stats,
        })
    }

    /// [`RayCaster::render_slab`] into `out`.
    ///
    /// # Errors
    /// As [`RayCaster::render_slab`] and [`RayCaster::render_into`].
    pub fn render_slab_into(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        slab: &SlabOptions,
        sampling: &SamplingOptions,
        out: &mut [f32],
    ) -> Result<RayStats> {
        self.render_slab_into_with(
            rotation,
            lattice,
            slab,
            sampling,
            out,
            &RenderControl::none(),
        )
    }

    /// [`RayCaster::render_slab_into`] with progress and cancel, as [`RayCaster::render_into_with`].
    ///
    /// # Errors
    /// As [`RayCaster::render_slab_into`], and [`RaycastError::Cancelled`].
    pub fn render_slab_into_with(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        slab: &SlabOptions,
        sampling: &SamplingOptions,
        out: &mut [f32],
        control: &RenderControl<'_>,
    ) -> Result<RayStats> {
        let (thickness_mm, depth_mm) = (slab.thickness_mm, slab.depth_mm);
        if !(thickness_mm.is_finite() && thickness_mm >= 0.0 && depth_mm.is_finite()) {
            return Err(RaycastError::BadSlab {
                thickness_mm,
                depth_mm,
            });
        }
        let extent = Extent::Slab {
            lo: depth_mm - 0.5 * thickness_mm,
            hi: depth_mm + 0.5 * thickness_mm,
        };
        self.render_impl(rotation, lattice, slab.mode, extent, sampling, out, control)
    }

    #[allow(clippy::cast_precision_loss, clippy::too_many_arguments)]
    fn render_impl(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        method: RayMethod,
        extent: Extent,
        sampling: &SamplingOptions,
        out: &mut [f32],
        control: &RenderControl<'_>,
    ) -> Result<RayStats> {
        if out.len() != lattice.len() {
            return Err(RaycastError::OutputLength {
                want: lattice.len(),
                got: out.len(),
            });
        }
        let n = self.volume.dims().get();
        let d = self.volume.spacing().mm();
        let r = rotation.rows();
        let dir = [0, 1, 2].map(|a| r[2][a] / d[a]);
        let node_lattice = match sampling.sampling {
            Sampling::Slices => {
                let mut ax = 0;
                for a in 1..3 {
                    if dir[a].abs() > dir[ax].abs() {
                        ax = a;
                    }
                }
                NodeLattice::Slices {
                    axes: [ax, (ax + 1) % 3, (ax + 2) % 3],
                }
            }
            Sampling::StepMm(h) => {
                if !(h.is_finite() && h > 0.0) {
                    return Err(RaycastError::BadStep(h));
                }
                // The longest chord through the support box, over the step.
                let diag = (0..3)
                    .map(|a| ((n[a] + 3) as f64 * d[a]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let samples = diag / h;
                if samples > MAX_SAMPLES_PER_RAY {
                    return Err(RaycastError::TooManySamples {
                        step_mm: h,
                        samples,
                        limit: MAX_SAMPLES_PER_RAY,
                    });
                }
                NodeLattice::Step { h }
            }
        };
        let cubic = sampling.interpolation == Interpolation::Cubic;
        let reach = if cubic { 2.0 } else { 1.0 };
        let ctx = Ctx {
            vol: VolView::new(self.volume.data(), n),
            bricks: (sampling.skipping == Skipping::Bricks).then_some(&self.bricks),
            direction: Direction::new(dir),
            lattice: node_lattice,
            extent,
            miss: self.miss_value(method),
            centre_hi: n.map(|m| (m - 1) as f64),
            support: ([-reach; 3], n.map(|m| (m - 1) as f64 + reach)),
        };
        let c = self.volume.dims().centre();
        let geometry = RayGeometry {
            lattice: *lattice,
            rows: [r[0].to_array(), r[1].to_array()],
            centre: c.map(|x| x as f64),
            spacing: d,
        };
        let rule = if method == RayMethod::Sum {
            TapRule::ZeroPadded
        } else {
            TapRule::ClampedMissing
        };
        if control.cancelled() {
            return Err(RaycastError::Cancelled);
        }
        let stats = match (cubic, node_lattice) {
            (true, _) => dispatch(&ctx, &geometry, &CubicNodes { rule }, method, out, control),
            (false, NodeLattice::Slices { axes }) => {
                dispatch(&ctx, &geometry, &SliceNodes { axes }, method, out, control)
            }
            (false, NodeLattice::Step { .. }) => {
                dispatch(&ctx, &geometry, &StepNodes, method, out, control)
            }
        };
        // A row skipped for the flag leaves the image incomplete; a flag set after the last row
        // also counts, so the caller never has to guess which rows are stale.
        if control.cancelled() {
            return Err(RaycastError::Cancelled);
        }
        Ok(stats)
    }
}

/// Where the ray of pixel `(u, v)` starts: continuous index `c + (s1 r1 + s2 r2) / d`.
struct RayGeometry {
    lattice: ImageLattice,
    rows: [[f64; 3]; 2],
    centre: [f64; 3],
    spacing: [f64; 3],
}

impl RayGeometry {
    #[inline]
    fn ray(&self, u: usize, v: usize) -> [f64; 3] {
        let [s1, s2] = self.lattice.position_mm(u, v);
        [0, 1, 2].map(|a| {
            snap(self.centre[a] + (s1 * self.rows[0][a] + s2 * self.rows[1][a]) / self.spacing[a])
        })
    }
}

fn dispatch<S: NodeSampler>(
    ctx: &Ctx<'_>,
    geometry: &RayGeometry,
    s: &S,
    method: RayMethod,
    out: &mut [f32],
    control: &RenderControl<'_>,
) -> RayStats {
    match method {
        RayMethod::Sum => rows::<S, SumAcc>(ctx, geometry, s, out, control),
        RayMethod::Mip => rows::<S, MaxAcc>(ctx, geometry, s, out, control),
        RayMethod::Minip => rows::<S, MinAcc>(ctx, geometry, s, out, control),
        RayMethod::Mean => rows::<S, MeanAcc>(ctx, geometry, s, out, control),
    }
}

/// How many rays ahead a slab's chord ends are prefetched (2 to 16 measured alike).
const PREFETCH_RAYS: usize = 8;

/// Rows in parallel (rayon); each row's rays in order, so that neighbouring rays reuse the cache
/// lines their predecessor loaded. Each row first reads the cancel flag (one relaxed load per row
/// is nothing beside a row of rays) and reports itself done.
///
/// A slab's rays are short, and a third of their time went to the first read of each ray, the
/// trilinear lookup of its near chord end, waiting for memory; so the chord ends of the ray
/// [`PREFETCH_RAYS`] ahead are prefetched (20 mm slab MIP on 512^2 through 512^3, best of 15:
/// 31-34 -> 27-29 ms shepp-logan, 37-39 -> 32-34 ms vessels).
fn rows<S: NodeSampler, A: Acc>(
    ctx: &Ctx<'_>,
    geometry: &RayGeometry,
    s: &S,
    out: &mut [f32],
    control: &RenderControl<'_>,
) -> RayStats {
    let [m1, m2] = geometry.lattice.size();
    let counter = RowCounter::new(control, m2);
    out.par_chunks_mut(m1)
        .enumerate()
        .map(|(v, row)| {
            let mut st = RayStats::default();
            if control.cancelled() {
                return st;
            }
            let mut hint = SkipHint::default();
            for (u, px) in row.iter_mut().enumerate() {
                if let Extent::Slab { lo, hi } = ctx.extent
                    && u + PREFETCH_RAYS < m1
                {
                    let ahead = geometry.ray(u + PREFETCH_RAYS, v);
                    for t in [lo, hi] {
                        ctx.vol.prefetch_trilinear(ctx.point_at(ahead, t));
                    }
                }
                *px = ctx.cast::<S, A>(s, geometry.ray(u, v), &mut st, &mut hint);
            }
            counter.row_done();
            st
        })
        .reduce(RayStats::default, RayStats::merged)
}
