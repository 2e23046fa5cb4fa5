//! The ray caster of one volume: preparation (value range, bricks) and rendering of views and slabs.

use ffp_core::{Control, Held, ImageLattice, Limits, Rotation, Volume};
use rayon::prelude::*;

use crate::bricks::Bricks;
use crate::clip::Direction;
use crate::control::RowCounter;
#[cfg(target_arch = "x86_64")]
use crate::march::Extremum;
use crate::march::{
    Acc, Ctx, CubicNodes, Extent, LightNodes, MaxAcc, MeanAcc, MinAcc, NodeLattice, NodeSampler,
    SkipHint, SliceNodes, StepNodes, SumAcc, each3, snap,
};
use crate::sampler::{GradientKernel, TapRule, VolView};
#[cfg(target_arch = "x86_64")]
use crate::tile::{Engine, TILE, TileRays};
use crate::{
    Interpolation, RayImage, RayMethod, RayOptions, RayStats, RaycastError, Result, Sampling,
    SamplingOptions, Shading, Skipping, SlabOptions,
};
use ffp_core::kernel::{Cubic, Linear};

/// The most samples one ray may take with [`Sampling::StepMm`] (a guard against steps so small that
/// a render would never end).
pub const MAX_SAMPLES_PER_RAY: f64 = 1e8;

/// The most voxel reads (samples times their interpolation taps: 4 for Joseph's slices, 8 for a
/// trilinear step, 16 or 64 cubic) one image may take, some tens of seconds of this caster's work
/// on two cores: a guard against requests (a tiny step, pixels far finer than the voxels) whose
/// every ray is allowed but whose image would take hours. Estimated before any ray runs, from the
/// rays and the chords the volume box gives them (see [`RayCaster::estimated_samples`]); that
/// estimate is 3.4e10 for a 2048^3 volume at the default image.
pub const MAX_TAPS_PER_RENDER: f64 = 4e10;

/// A ray caster prepared for one volume: its value range (for the miss values) and its min/max
/// bricks, computed once so that views cost only their rays.
#[derive(Debug, Clone)]
pub struct RayCaster<'v> {
    volume: Held<'v, Volume<f32>>,
    min: f32,
    max: f32,
    bricks: Bricks,
    limits: Limits,
}

impl RayCaster<'static> {
    /// [`RayCaster::with_limits`] for a volume it shares, so the caster owns what it holds (a
    /// worker thread's, a Python object's).
    ///
    /// # Errors
    /// As [`RayCaster::with_limits`].
    pub fn shared(volume: std::sync::Arc<Volume<f32>>, limits: Limits) -> Result<Self> {
        Self::held(Held::Shared(volume), limits)
    }
}

impl<'v> RayCaster<'v> {
    /// Prepares `volume`: one pass for its value range, one for the bricks (about 1/170 of the
    /// volume's memory).
    ///
    /// # Errors
    /// [`RaycastError::Core`] if the bricks do not fit the memory the system has available.
    pub fn new(volume: &'v Volume<f32>) -> Result<Self> {
        Self::with_limits(volume, Limits::system())
    }

    /// [`RayCaster::new`] within the memory budget of `limits`, which also bounds the images
    /// [`RayCaster::render`] and [`RayCaster::render_slab`] allocate.
    ///
    /// # Errors
    /// [`RaycastError::Core`] if the bricks do not fit the budget.
    pub fn with_limits(volume: &'v Volume<f32>, limits: Limits) -> Result<Self> {
        Self::held(Held::Borrowed(volume), limits)
    }

    fn held(volume: Held<'v, Volume<f32>>, limits: Limits) -> Result<Self> {
        let bricks = Bricks::build(&volume, &limits)?;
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
            bricks,
            limits,
        })
    }

    /// The volume.
    #[must_use]
    pub fn volume(&self) -> &Volume<f32> {
        &self.volume
    }

    /// The limits its bricks and images are allocated within.
    #[must_use]
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The edges (mm) of a box around every point any ray reads: the array widened by the
    /// interpolants' reach (a voxel and a half on each side).
    fn box_mm(&self) -> [f64; 3] {
        let n = self.volume.dims().get();
        let d = self.volume.spacing().mm();
        [0, 1, 2].map(|a| (n[a] + 3) as f64 * d[a])
    }

    /// The diagonal of [`RayCaster::box_mm`]: no chord is longer.
    fn box_diagonal_mm(&self) -> f64 {
        self.box_mm().iter().map(|e| e * e).sum::<f64>().sqrt()
    }

    /// An estimate (within a small factor, never far below) of the samples an image of `lattice`
    /// takes at node spacing `dt_mm` along its rays: each ray's chord through the support box
    /// over `dt_mm`, plus its two ends. The rays' chords add up to the box's volume over the pixel
    /// area where the image covers the box's shadow, and to at most the rays times the box's
    /// diagonal where it does not.
    #[must_use]
    pub fn estimated_samples(&self, lattice: &ImageLattice, dt_mm: f64) -> f64 {
        let diagonal = self.box_diagonal_mm();
        let box_volume: f64 = self.box_mm().iter().product();
        let [p1, p2] = lattice.pixel_mm();
        let rays = lattice.len() as f64;
        let chords = (box_volume / (p1 * p2)).min(rays * diagonal);
        chords / dt_mm + 2.0 * rays
    }

    /// Refuses requests whose image would take more than [`MAX_TAPS_PER_RENDER`] voxel reads, and
    /// sums that float32 cannot hold: the largest voxel magnitude times the longest path a ray
    /// sums over (the support's diagonal, or a thinner slab) must stay below `f32::MAX`.
    fn check_request(
        &self,
        lattice: &ImageLattice,
        (dt_mm, taps): (f64, u32),
        method: RayMethod,
        extent: Extent,
    ) -> Result<()> {
        let samples = self.estimated_samples(lattice, dt_mm);
        let reads = samples * f64::from(taps);
        if reads.is_nan() || reads > MAX_TAPS_PER_RENDER {
            return Err(RaycastError::TooMuchWork {
                samples,
                taps,
                rays: lattice.len(),
                limit: MAX_TAPS_PER_RENDER,
            });
        }
        if method == RayMethod::Sum {
            let diagonal = self.box_diagonal_mm();
            let path = match extent {
                Extent::Full => diagonal,
                Extent::Slab { lo, hi } => (hi - lo).min(diagonal),
            };
            let max_abs = f64::from(self.min.abs().max(self.max.abs()));
            let bound = max_abs * path;
            if bound >= f64::from(f32::MAX) {
                return Err(RaycastError::Overflow { max_abs, bound });
            }
            // Sums whose largest possible value lies within 2^8 of float32's smallest normal
            // (spacings of 1e-40 mm) would come out in subnormals or as zeros.
            if max_abs > 0.0 && path > 0.0 && bound < f64::from(f32::MIN_POSITIVE) * 256.0 {
                return Err(RaycastError::Underflow { max_abs, bound });
            }
        }
        Ok(())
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
        let mut data = self.limits.alloc("ray-cast image", lattice.len(), 0.0f32)?;
        let stats = self.render_into(rotation, lattice, options, &mut data, &Control::none())?;
        Ok(RayImage {
            size: lattice.size(),
            data,
            stats,
        })
    }

    /// [`RayCaster::render`] into `out` (row-major, `M2` rows of `M1`), with progress and cancel:
    /// `control` is read before each row and told the fraction of rows done after each
    /// (`Control::none()` when nobody listens). The hooks touch no pixel.
    ///
    /// # Errors
    /// As [`RayCaster::render`], [`RaycastError::OutputLength`] if `out` is not one value a pixel,
    /// and [`RaycastError::Cancelled`] if `control` was cancelled before the last row was done
    /// (`out` is then partly written).
    pub fn render_into(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        options: &RayOptions,
        out: &mut [f32],
        control: &Control,
    ) -> Result<RayStats> {
        self.render_with(
            rotation,
            lattice,
            options.method,
            Extent::Full,
            &options.sampling,
            out,
            control,
            Order::Fastest,
            None,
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
        let mut data = self.limits.alloc("ray-cast image", lattice.len(), 0.0f32)?;
        let stats = self.render_slab_into(
            rotation,
            lattice,
            slab,
            sampling,
            &mut data,
            &Control::none(),
        )?;
        Ok(RayImage {
            size: lattice.size(),
            data,
            stats,
        })
    }

    /// [`RayCaster::render_slab`] into `out`, with progress and cancel as
    /// [`RayCaster::render_into`].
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
        control: &Control,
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
        self.render_with(
            rotation,
            lattice,
            slab.mode,
            extent,
            sampling,
            out,
            control,
            Order::Fastest,
            None,
        )
    }

    /// The light term of a shaded `sum` (CONVENTIONS.md, "Depth cue and shading") into `out`
    /// (row-major, `M2` rows of `M1`), with progress and cancel as [`RayCaster::render_into`]:
    /// per ray `S sum_k omega_k w(t_k) L . grad f~(x_k)`, on the nodes `x_k` and with the weights
    /// `omega_k` of the whole-ray `sum` of `sampling`, where `f~` is its zero-padded interpolant
    /// (trilinear or Keys' cubic) and `grad f~` the gradient in mm^-1, each component on a face of
    /// the cells where it jumps the mean of its two one-sided values. Joseph's lattice takes the
    /// voxel planes `-1` and `n` of the dominant axis too, where `f~` is 0 but its gradient is not.
    /// A shaded view is the `sum` of the same view (of the depth-weighted voxels with a depth cue)
    /// plus this image. Bricks of zeros are skipped with a halo of one brick (a derivative on a
    /// face reads the voxels on either side of it), so the image is the one without skipping, bit
    /// for bit. Slower than the sum: 12 voxel reads a node, in f64.
    ///
    /// # Errors
    /// [`RaycastError::BadShading`] for a light or depth weight that is not finite,
    /// [`RaycastError::Overflow`] where the term could exceed float32's range, and as
    /// [`RayCaster::render_into`].
    pub fn render_light_into(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        sampling: &SamplingOptions,
        shading: &Shading,
        out: &mut [f32],
        control: &Control,
    ) -> Result<RayStats> {
        let Shading {
            light_mm,
            depth_weight,
        } = *shading;
        if !(light_mm.iter().chain(&depth_weight).all(|x| x.is_finite())) {
            return Err(RaycastError::BadShading {
                light_mm,
                depth_weight,
            });
        }
        self.render_with(
            rotation,
            lattice,
            RayMethod::Sum,
            Extent::Full,
            sampling,
            out,
            control,
            Order::Fastest,
            Some(shading),
        )
    }

    /// Every render: of `method` over `extent`, or with `light` the light term of a whole-ray
    /// `sum` ([`RayCaster::render_light_into`]).
    #[allow(clippy::too_many_arguments)]
    fn render_with(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        method: RayMethod,
        extent: Extent,
        sampling: &SamplingOptions,
        out: &mut [f32],
        control: &Control,
        order: Order,
        light: Option<&Shading>,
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
                let samples = self.box_diagonal_mm() / h;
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
        // Voxel reads a sample: the light term's derivative on a node's plane reads the slices on
        // either side too (3 x 2 x 2 trilinear, 3 x 4 x 4 cubic), anywhere else up to 3 x 2 x 2 and
        // 4 x 4 x 4.
        let (dt_mm, taps) = match (node_lattice, light.is_some()) {
            (NodeLattice::Slices { axes }, lit) => (
                d[axes[0]] / r[2][axes[0]].abs(),
                match (cubic, lit) {
                    (false, false) => 4,
                    (true, false) => 16,
                    (false, true) => 12,
                    (true, true) => 48,
                },
            ),
            (NodeLattice::Step { h }, lit) => (
                h,
                if cubic {
                    64
                } else if lit {
                    12
                } else {
                    8
                },
            ),
        };
        self.check_request(lattice, (dt_mm, taps), method, extent)?;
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
            slice_reach: i64::from(light.is_some()),
        };
        let c = self.volume.dims().centre();
        let geometry = RayGeometry {
            lattice: *lattice,
            rows: [r[0].to_array(), r[1].to_array()],
            centre: c.map(|x| x as f64),
            spacing: d,
            faces: each3(|a| {
                // Rays along a face of the box of voxel centres: within the slack of it, they
                // run on it (see `RayGeometry::ray`).
                let parallel = r[2][a].abs() <= PARALLEL;
                let slack = ffp_core::mpr::DOMAIN_SLACK * n[a].max(2) as f64;
                (
                    parallel,
                    (n[a] - 1) as f64,
                    if parallel { slack } else { 0.0 },
                )
            }),
        };
        let rule = if method == RayMethod::Sum {
            TapRule::ZeroPadded
        } else {
            TapRule::ClampedMissing
        };
        if control.is_cancelled() {
            return Err(RaycastError::Cancelled);
        }
        if let Some(light) = light {
            let slices = match node_lattice {
                NodeLattice::Slices { axes } => Some(axes),
                NodeLattice::Step { .. } => None,
            };
            let stats = if cubic {
                self.light_rows(
                    Cubic, light, rotation, slices, &ctx, &geometry, out, control,
                )?
            } else {
                self.light_rows(
                    Linear, light, rotation, slices, &ctx, &geometry, out, control,
                )?
            };
            if control.is_cancelled() {
                return Err(RaycastError::Cancelled);
            }
            return Ok(stats);
        }
        let stats = match (cubic, node_lattice) {
            (true, _) => dispatch(&ctx, &geometry, &CubicNodes { rule }, method, out, control),
            (false, NodeLattice::Slices { axes }) => {
                let s = SliceNodes { axes };
                let tiled = match order {
                    #[cfg(target_arch = "x86_64")]
                    Order::Fastest => {
                        let simd = ffp_core::simd::Avx2::detect(&self.limits);
                        tiled(&ctx, &geometry, &s, method, out, control, simd)
                    }
                    // Without the vector engine (not x86-64) every view goes ray by ray.
                    _ => None,
                };
                tiled.unwrap_or_else(|| dispatch(&ctx, &geometry, &s, method, out, control))
            }
            (false, NodeLattice::Step { .. }) => {
                dispatch(&ctx, &geometry, &StepNodes, method, out, control)
            }
        };
        // A row skipped for the flag leaves the image incomplete; a flag set after the last row
        // also counts, so the caller never has to guess which rows are stale.
        if control.is_cancelled() {
            return Err(RaycastError::Cancelled);
        }
        Ok(stats)
    }

    /// The rays of the light term with `kernel`'s gradient, after refusing terms that float32
    /// cannot hold: at most the largest voxel magnitude times the light's index-unit length, the
    /// kernel's bounds on its weights, the largest depth weight in the support box and its
    /// diagonal.
    #[allow(clippy::too_many_arguments)]
    fn light_rows<K: GradientKernel>(
        &self,
        kernel: K,
        light: &Shading,
        rotation: &Rotation,
        slices: Option<[usize; 3]>,
        ctx: &Ctx<'_>,
        geometry: &RayGeometry,
        out: &mut [f32],
        control: &Control,
    ) -> Result<RayStats> {
        let r = rotation.rows();
        let d = geometry.spacing;
        let c = geometry.centre;
        let [w_centre, w_mm] = light.depth_weight;
        // L in the array's axes, then per index unit: d f / d x_a = (d f~ / d g_a) / d_a.
        let e = each3(|a| {
            (light.light_mm[0] * r[0][a]
                + light.light_mm[1] * r[1][a]
                + light.light_mm[2] * r[2][a])
                / d[a]
        });
        // t = r3 . x with x = (g - c) d, so w = w_centre + w_mm t is affine in g.
        let beta = each3(|a| w_mm * d[a] * r[2][a]);
        let w0 = w_centre - (beta[0] * c[0] + beta[1] * c[1] + beta[2] * c[2]);
        let diagonal = self.box_diagonal_mm();
        let max_abs = f64::from(self.min.abs().max(self.max.abs()));
        let bound = max_abs
            * e.iter().map(|x| x.abs()).sum::<f64>()
            * K::SLOPE_SUM
            * K::VALUE_SUM
            * K::VALUE_SUM
            * (w_centre.abs() + w_mm.abs() * 0.5 * diagonal)
            * diagonal;
        if bound.is_nan() || bound >= f64::from(f32::MAX) {
            return Err(RaycastError::Overflow { max_abs, bound });
        }
        let s = LightNodes {
            kernel,
            e,
            w0,
            beta,
            slices,
        };
        Ok(rows::<LightNodes<K>, SumAcc>(
            ctx, geometry, &s, out, control,
        ))
    }
}

/// Which loop order a render may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Order {
    /// The fastest for the view: for MIP and MinIP on slices, tiles of rays a slice at a
    /// time where the vector engine serves (`tiled`), else ray by ray.
    Fastest,
    /// Ray by ray ([`Ctx::cast`]) always: the twin the tiles are tested against.
    #[cfg_attr(not(test), allow(dead_code))]
    RayMajor,
}

/// Where the ray of pixel `(u, v)` starts: continuous index `c + (s1 r1 + s2 r2) / d`.
struct RayGeometry {
    lattice: ImageLattice,
    rows: [[f64; 3]; 2],
    centre: [f64; 3],
    spacing: [f64; 3],
    /// Per array axis: whether the rays run parallel to its faces, the last voxel centre's index,
    /// and how far outside the box of centres (in voxels) a parallel ray still belongs to it.
    faces: [(bool, f64, f64); 3],
}

/// A viewing direction component at most this large (of a unit vector) counts as parallel to
/// the array axis's faces: `cos 90deg` is `6e-17` in floating point, and over the longest chord
/// of any volume that moves a ray by less than a millionth of a voxel.
const PARALLEL: f64 = 1e-12;

impl RayGeometry {
    /// The rays of the tile of pixels from `(u0, v0)` on along `along` (those in the image; the
    /// columns past them hold rays beyond its edge, which the tile ignores): [`RayGeometry::ray`]
    /// lane by lane by the same operations, written without branches on lanes and compiled for
    /// AVX2 (`engine`), so that four lanes take one instruction (one by one, the eight rays
    /// cost a 20 mm slab view 3% of its instructions).
    #[cfg(target_arch = "x86_64")]
    #[inline]
    fn tile(&self, u0: usize, v0: usize, along: Along, engine: Engine) -> TileRays {
        engine.run(|| self.tile_lanes(u0, v0, along))
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    // Lanes indexed by `j` across rows, as the setups are written (`array::from_fn` here cost a
    // slab view 1% more instructions).
    #[allow(clippy::needless_range_loop)]
    fn tile_lanes(&self, u0: usize, v0: usize, along: Along) -> TileRays {
        let [m1, m2] = self.lattice.size();
        let (step, lanes) = match along {
            Along::U => ([1, 0], m1 - u0),
            Along::V => ([0, 1], m2 - v0),
        };
        // `ImageLattice::position_mm` of each lane's pixel.
        let c = self.lattice.centre();
        let p = self.lattice.pixel_mm();
        let mut s = [[0.0; TILE]; 2];
        for j in 0..TILE {
            s[0][j] = ((u0 + j * step[0]) as f64 - c[0] as f64) * p[0];
            s[1][j] = ((v0 + j * step[1]) as f64 - c[1] as f64) * p[1];
        }
        let mut x = [[0.0; TILE]; 3];
        for (a, row) in x.iter_mut().enumerate() {
            let (parallel, hi, slack) = self.faces[a];
            for j in 0..TILE {
                let g = snap(
                    self.centre[a]
                        + (s[0][j] * self.rows[0][a] + s[1][j] * self.rows[1][a]) / self.spacing[a],
                );
                let below = parallel & (g < 0.0) & (g >= -slack);
                let beyond = parallel & (g > hi) & (g <= hi + slack);
                row[j] = if below {
                    0.0
                } else if beyond {
                    hi
                } else {
                    g
                };
            }
        }
        TileRays {
            x,
            lanes: TILE.min(lanes),
        }
    }

    /// The image axis along which a tile's neighbouring rays read the nearest voxels, so that
    /// its eight lanes share cache lines and pages: the one whose pixel step, projected along
    /// the rays onto a slice of `axes[0]`, moves the fewest elements in the array
    /// (`index_stride`). A step along the array's third axis is a whole slice of it away (1 MiB
    /// at 512^3).
    fn tile_axis(&self, ctx: &Ctx<'_>, [ax, b, c]: [usize; 3]) -> Along {
        let [p1, p2] = self.lattice.pixel_mm();
        let dir = ctx.direction.dir;
        let elements = |row: [f64; 3], p: f64| {
            let d = each3(|a| row[a] * p / self.spacing[a]);
            [b, c]
                .iter()
                .map(|&i| {
                    let stride = ctx.vol.index_stride[i] as f64;
                    (d[i] - d[ax] * dir[i] / dir[ax]).abs() * stride
                })
                .sum::<f64>()
        };
        if elements(self.rows[1], p2) < elements(self.rows[0], p1) {
            Along::V
        } else {
            Along::U
        }
    }

    #[inline]
    ///
    /// A ray parallel to a face of the box of voxel centres and within
    /// [`ffp_core::mpr::DOMAIN_SLACK`] of the box's extent outside it runs on the face: spacings
    /// read from files are float32 (0.7 mm is stored as 0.69999999), and with pixels of exactly
    /// 0.7 mm the edge column's rays would otherwise pass 3e-7 voxel outside and miss the volume.
    fn ray(&self, u: usize, v: usize) -> [f64; 3] {
        let [s1, s2] = self.lattice.position_mm(u, v);
        each3(|a| {
            let g = snap(
                self.centre[a] + (s1 * self.rows[0][a] + s2 * self.rows[1][a]) / self.spacing[a],
            );
            let (parallel, hi, slack) = self.faces[a];
            if !parallel {
                g
            } else if g < 0.0 && g >= -slack {
                0.0
            } else if g > hi && g <= hi + slack {
                hi
            } else {
                g
            }
        })
    }
}

fn dispatch<S: NodeSampler>(
    ctx: &Ctx<'_>,
    geometry: &RayGeometry,
    s: &S,
    method: RayMethod,
    out: &mut [f32],
    control: &Control,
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

/// Rows in parallel ([`each_band`]); each row's rays in order, so that neighbouring rays reuse
/// the cache lines their predecessor loaded. Where a step along u moves the rays farther in the
/// array than a step along v ([`RayGeometry::tile_axis`]), bands of [`BAND`] rows are taken
/// column by column instead (`sum` through 512^3 at 0,70,90: rays a slice of the array apart
/// made the view three times slower than at 30,20,10).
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
    control: &Control,
) -> RayStats {
    let m1 = geometry.lattice.size()[0];
    let along = match ctx.lattice {
        NodeLattice::Slices { axes } => geometry.tile_axis(ctx, axes),
        NodeLattice::Step { .. } => Along::U,
    };
    each_band(
        geometry,
        out,
        control,
        along.rows(BAND),
        |v0, pixels, st, hint| {
            let rows = pixels.len() / m1;
            // Ray `i` of the band in order, as (u, row within the band).
            let place = |i: usize| match along {
                Along::U => (i, 0),
                Along::V => (i / rows, i % rows),
            };
            for i in 0..pixels.len() {
                let (u, r) = place(i);
                if let Extent::Slab { lo, hi } = ctx.extent
                    && i + PREFETCH_RAYS < pixels.len()
                {
                    let (ua, ra) = place(i + PREFETCH_RAYS);
                    let ahead = geometry.ray(ua, v0 + ra);
                    for t in [lo, hi] {
                        ctx.vol.prefetch_trilinear(ctx.point_at(ahead, t));
                    }
                }
                pixels[r * m1 + u] = ctx.cast::<S, A>(s, geometry.ray(u, v0 + r), st, hint);
            }
        },
    )
}

/// Rows a band of [`rows`] along v holds.
const BAND: usize = 8;

/// Bands of `rows` rows of the image in parallel (rayon), each given its first row's index, its
/// pixels, counts and a fresh skip hint: each band first reads the cancel flag (one relaxed load
/// per band is nothing beside its rays) and reports its rows done.
fn each_band(
    geometry: &RayGeometry,
    out: &mut [f32],
    control: &Control,
    rows: usize,
    band: impl Fn(usize, &mut [f32], &mut RayStats, &mut SkipHint) + Sync,
) -> RayStats {
    let [m1, m2] = geometry.lattice.size();
    let counter = RowCounter::new(control, m2);
    out.par_chunks_mut(m1 * rows)
        .enumerate()
        .map(|(i, pixels)| {
            let mut st = RayStats::default();
            if !control.is_cancelled() {
                band(i * rows, pixels, &mut st, &mut SkipHint::default());
                for _ in 0..pixels.len() / m1 {
                    counter.row_done();
                }
            }
            st
        })
        .reduce(RayStats::default, RayStats::merged)
}

/// MIP and MinIP on slices, of slabs and of whole rays, by [`tile_rows`] where this CPU has the
/// vector engine ([`Engine::vector`]); `None` (nothing rendered) otherwise, for the ray-by-ray
/// loop.
#[cfg(target_arch = "x86_64")]
fn tiled(
    ctx: &Ctx<'_>,
    geometry: &RayGeometry,
    s: &SliceNodes,
    method: RayMethod,
    out: &mut [f32],
    control: &Control,
    simd: Option<ffp_core::simd::Avx2>,
) -> Option<RayStats> {
    let engine = Engine::vector(ctx.vol.data.len(), simd)?;
    match method {
        RayMethod::Mip => Some(tile_rows::<MaxAcc>(engine, ctx, geometry, s, out, control)),
        RayMethod::Minip => Some(tile_rows::<MinAcc>(engine, ctx, geometry, s, out, control)),
        RayMethod::Sum if ctx.extent == Extent::Full => {
            Some(sum_tile_rows(engine, ctx, geometry, s, out, control))
        }
        RayMethod::Sum | RayMethod::Mean => None,
    }
}

/// Which image axis a tile's rays, or the successive rays of [`rows`], lie along
/// ([`RayGeometry::tile_axis`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Along {
    /// A row's neighbours: rows one by one.
    U,
    /// A column's neighbours: bands of rows, column by column.
    V,
}

impl Along {
    /// The rows of one band ([`each_band`]) when a band along v has `band` rows.
    fn rows(self, band: usize) -> usize {
        match self {
            Along::U => 1,
            Along::V => band,
        }
    }

    /// The tiles of a band of rows `m1` pixels wide: how many, and the step from one tile's
    /// first pixel to the next (along u a row's tiles of [`TILE`], along v one per column).
    #[cfg(target_arch = "x86_64")]
    fn tiles(self, m1: usize) -> (usize, usize) {
        match self {
            Along::U => (m1.div_ceil(TILE), TILE),
            Along::V => (m1, 1),
        }
    }

    /// Runs `cast` on the `lanes` pixels of the tile that starts at pixel `i` of a band `m1`
    /// pixels wide: lane `j` is pixel `i + j` along u (the band's own pixels) and `i + j m1`
    /// along v (through a tile's worth of values, then spread down the column).
    #[cfg(target_arch = "x86_64")]
    fn place(
        self,
        pixels: &mut [f32],
        m1: usize,
        i: usize,
        lanes: usize,
        cast: impl FnOnce(&mut [f32]),
    ) {
        match self {
            Along::U => cast(&mut pixels[i..i + lanes]),
            Along::V => {
                let mut values = [0.0f32; TILE];
                cast(&mut values[..lanes]);
                for (j, &v) in values[..lanes].iter().enumerate() {
                    pixels[i + j * m1] = v;
                }
            }
        }
    }
}

/// [`rows`] for MIP and MinIP on slices, [`TILE`] rays at a time ([`Ctx::cast_tile`]), the
/// tiles along the image axis whose neighbours read the nearest voxels (0,70,90 at 512^3: lanes a
/// row apart read voxels a slice of the array apart). The next tile is set up while this one runs
/// and its chord ends prefetched, as [`rows`] does for single rays: all eight rays' ends, since in
/// views whose taps do not pair up neighbouring rays read different cache lines.
#[cfg(target_arch = "x86_64")]
fn tile_rows<A: Extremum>(
    engine: Engine,
    ctx: &Ctx<'_>,
    geometry: &RayGeometry,
    s: &SliceNodes,
    out: &mut [f32],
    control: &Control,
) -> RayStats {
    let m1 = geometry.lattice.size()[0];
    let along = geometry.tile_axis(ctx, s.axes);
    // The tiles of a row (along u) or of a band of rows (along v), in order, each with its
    // pixels' places in `pixels`: lane `j` of the tile at `i` is pixel `i + j * lane_stride`.
    let run = |v0: usize, pixels: &mut [f32], st: &mut RayStats, hint: &mut SkipHint| {
        let (count, tile_step) = along.tiles(m1);
        let setup =
            |t: usize| ctx.setup_tile(s, &geometry.tile(t * tile_step, v0, along, engine), engine);
        // Tile `t`'s setup in slot `t % 2`, so that the next one is written beside it rather
        // than moved in (a setup is 660 bytes, and its moves cost a 20 mm slab view 3% of its
        // instructions).
        let mut sets = [setup(0), setup(count.min(2) - 1)];
        for t in 0..count {
            if t + 1 < count {
                if t > 0 {
                    sets[(t + 1) % 2] = setup(t + 1);
                }
                ctx.prefetch_tile(&sets[(t + 1) % 2], engine);
            }
            let set = &sets[t % 2];
            along.place(pixels, m1, t * tile_step, set.lanes(), |lanes| {
                ctx.cast_tile::<A>(s, set, lanes, st, hint, engine);
            });
        }
    };
    each_band(geometry, out, control, along.rows(TILE), run)
}

/// [`rows`] for the whole-ray `sum` on slices, [`TILE`] rays at a time ([`Ctx::cast_sum_tile`]),
/// the tiles along the image axis whose neighbours read the nearest voxels, as [`tile_rows`].
#[cfg(target_arch = "x86_64")]
fn sum_tile_rows(
    engine: Engine,
    ctx: &Ctx<'_>,
    geometry: &RayGeometry,
    s: &SliceNodes,
    out: &mut [f32],
    control: &Control,
) -> RayStats {
    let m1 = geometry.lattice.size()[0];
    let along = geometry.tile_axis(ctx, s.axes);
    let run = |v0: usize, pixels: &mut [f32], st: &mut RayStats, hint: &mut SkipHint| {
        let (count, tile_step) = along.tiles(m1);
        for t in 0..count {
            let rays = geometry.tile(t * tile_step, v0, along, engine);
            along.place(pixels, m1, t * tile_step, rays.lanes, |lanes| {
                ctx.cast_sum_tile(s, &rays, lanes, st, hint, engine);
            });
        }
    };
    each_band(geometry, out, control, along.rows(TILE), run)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ffp_core::{Angles, Dims, Spacing};
    use rand::{Rng, SeedableRng, rngs::StdRng};

    /// Bright boxes on an empty background, one noisy box, and NaN voxels scattered in, so that
    /// tiles meet every case: misses, empty node ranges, NaN fallbacks, bricks that skip and bricks
    /// that do not.
    fn volume(dims: [usize; 3], d: [f64; 3], rng: &mut StdRng) -> Volume<f32> {
        let n = dims.iter().product();
        let mut data = vec![0.0f32; n];
        for b in 0..5 {
            let lo = dims.map(|m| rng.random_range(0..m));
            let len = dims.map(|m| rng.random_range(1..=m.div_ceil(2)));
            let value = rng.random_range(-3.0f32..9.0);
            for i2 in lo[2]..(lo[2] + len[2]).min(dims[2]) {
                for i1 in lo[1]..(lo[1] + len[1]).min(dims[1]) {
                    for i0 in lo[0]..(lo[0] + len[0]).min(dims[0]) {
                        let noise = if b == 0 {
                            rng.random_range(-4.0..4.0)
                        } else {
                            0.0
                        };
                        data[i0 + dims[0] * (i1 + dims[1] * i2)] = value + noise;
                    }
                }
            }
        }
        for _ in 0..n / 200 {
            data[rng.random_range(0..n)] = f32::NAN;
        }
        Volume::from_vec(Dims::new(dims).unwrap(), Spacing::new(d).unwrap(), data).unwrap()
    }

    /// Tiles of rays a slice at a time give the ray-by-ray image bit for bit, and the same counts
    /// of rays and of samples due, for MIP and MinIP of slabs and whole rays and for whole-ray
    /// sums, with and without skipping: on thin, odd, anisotropic volumes, axis-aligned and oblique views, rows not a
    /// multiple of the tile.
    #[test]
    fn tiles_are_ray_by_ray_bit_for_bit() {
        // Without the vector engine `Order::Fastest` is the ray-by-ray loop itself, and this
        // test would compare that loop with itself.
        if ffp_core::simd::Avx2::detect(&Limits::system()).is_none() {
            eprintln!("SKIPPED: no AVX2 on this CPU, so there are no tiles to compare");
            return;
        }
        let mut rng = StdRng::seed_from_u64(41);
        let dims = [
            [17, 12, 9],
            [1, 20, 13],
            [24, 1, 24],
            [9, 30, 2],
            [33, 33, 33],
        ];
        for case in 0..60 {
            let n = dims[case % dims.len()];
            let d = [0, 1, 2].map(|_| rng.random_range(0.5..2.0));
            let vol = volume(n, d, &mut rng);
            let caster = RayCaster::new(&vol).unwrap();
            let angles = if case % 4 == 0 {
                Angles::new(90.0 * f64::from(rng.random_range(0..4)), 0.0, 0.0)
            } else if case % 10 == 3 {
                // Direction components that are subnormal (so 0 for the clip) or tiny.
                Angles::new(1e-310, rng.random_range(-1e-12..1e-12), 0.0)
            } else {
                Angles::new(
                    rng.random_range(-180.0..180.0),
                    rng.random_range(-90.0..90.0),
                    rng.random_range(-180.0..180.0),
                )
            };
            let rotation = Rotation::from_angles(angles.unwrap());
            // The default lattice, at pixel sizes that make rows of every length mod TILE.
            let pixel = [rng.random_range(0.4..1.5), rng.random_range(0.4..1.5)];
            let lattice = ImageLattice::covering(&vol, &rotation, Some(pixel)).unwrap();
            let lo = rng.random_range(-12.0..6.0);
            // Whole rays two cases in five, slabs otherwise.
            let extent = if case % 5 == 1 || case % 5 == 2 {
                Extent::Full
            } else {
                Extent::Slab {
                    lo,
                    hi: lo + rng.random_range(0.0..20.0),
                }
            };
            // Whole-ray sums go by tiles too (slab sums ray by ray, in both orders).
            let methods: &[RayMethod] = if extent == Extent::Full {
                &[RayMethod::Mip, RayMethod::Minip, RayMethod::Sum]
            } else {
                &[RayMethod::Mip, RayMethod::Minip]
            };
            for &method in methods {
                for skipping in [Skipping::Bricks, Skipping::Off] {
                    let sampling = SamplingOptions {
                        skipping,
                        ..Default::default()
                    };
                    let render = |order| {
                        let mut out = vec![0.0f32; lattice.len()];
                        let st = caster
                            .render_with(
                                &rotation,
                                &lattice,
                                method,
                                extent,
                                &sampling,
                                &mut out,
                                &Control::none(),
                                order,
                                None,
                            )
                            .unwrap();
                        (out, st)
                    };
                    let (rays, rs) = render(Order::RayMajor);
                    let (tiles, ts) = render(Order::Fastest);
                    for (i, (a, b)) in tiles.iter().zip(&rays).enumerate() {
                        assert_eq!(
                            a.to_bits(),
                            b.to_bits(),
                            "case {case} {method:?} {skipping:?} pixel {i}: {a} vs {b}"
                        );
                    }
                    assert_eq!((ts.rays, ts.rays_missed), (rs.rays, rs.rays_missed));
                    assert_eq!(ts.samples_due(), rs.samples_due(), "case {case}");
                    if skipping == Skipping::Off {
                        assert_eq!(ts, rs);
                    }
                }
            }
        }
    }
}
