//! Multiplanar reformatting: an oblique slice at any angle and depth, through the shared resampler.
//!
//! Pixel `(u, v)` of the slice is the volume's interpolant at `x = s1 r1 + s2 r2 + depth r3`.
//! Only points inside the box spanned by the voxel centres count; the rest take the volume's minimum,
//! as CONVENTIONS.md fixes. NaN (missing) voxels that a point's nonzero taps touch make a NaN pixel:
//! missing stays visibly missing.

use crate::geometry::snap;
use crate::resample::{Edge, Grid3, PlaneSampling, resample_plane};
use crate::{
    CoreError, Held, ImageLattice, KernelSpec, Limits, Result, Rotation, ViewTransform, Volume,
};

/// Points this far outside the box of voxel centres, relative to its extent in voxels, still belong
/// to it (and take the edge voxel's value). Spacings read from files are float32 (NIfTI's `pixdim`):
/// 0.7 mm is stored as 0.69999999, so a pixel of 0.7 mm puts the edge voxel's centre 1.7e-8 of its
/// index outside the box, and without this slack the first column would take the fill value.
/// `2^-20` is 16 times float32's rounding of a spacing; the interpolant moves by at most that
/// fraction of a voxel step there.
pub const DOMAIN_SLACK: f64 = 1.0 / 1_048_576.0;

/// Options of an MPR slice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MprOptions {
    /// Depth `t` of the slice plane along the viewing direction, mm (default 0: through the origin).
    pub depth_mm: f64,
    /// The interpolation kernel (default trilinear).
    pub kernel: KernelSpec,
}

impl Default for MprOptions {
    fn default() -> Self {
        Self {
            depth_mm: 0.0,
            kernel: KernelSpec::Linear,
        }
    }
}

/// An MPR renderer for one volume (keeps the fill value, so repeated slices do no pass over the data).
#[derive(Debug, Clone)]
pub struct Mpr<'v> {
    volume: Held<'v, Volume<f32>>,
    fill: f32,
    limits: Limits,
}

impl Mpr<'static> {
    /// [`Mpr::new`] for a volume it shares, so the slicer owns what it holds (a worker thread's,
    /// a Python object's).
    #[must_use]
    pub fn shared(volume: std::sync::Arc<Volume<f32>>) -> Self {
        Self::held(Held::Shared(volume))
    }
}

impl<'v> Mpr<'v> {
    /// Prepares slicing of `volume`; [`Mpr::render`] allocates within [`Limits::system`].
    #[must_use]
    pub fn new(volume: &'v Volume<f32>) -> Self {
        Self::held(Held::Borrowed(volume))
    }

    fn held(volume: Held<'v, Volume<f32>>) -> Self {
        let min = volume.stats().min;
        Self {
            volume,
            fill: if min.is_finite() { min } else { 0.0 },
            limits: Limits::system(),
        }
    }

    /// This slicer with the memory budget of `limits` for the images [`Mpr::render`] allocates.
    #[must_use]
    pub fn with_limits(self, limits: Limits) -> Self {
        Self { limits, ..self }
    }

    /// The volume being sliced.
    #[must_use]
    pub fn volume(&self) -> &Volume<f32> {
        &self.volume
    }

    /// The value of pixels whose point lies outside the volume: the volume's minimum.
    #[must_use]
    pub fn fill(&self) -> f32 {
        self.fill
    }

    /// The sampling plane of a slice, in voxel index coordinates.
    #[must_use]
    pub fn plane(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        options: &MprOptions,
    ) -> PlaneSampling<f32> {
        let n = self.volume.dims().get();
        let view = ViewTransform::new(*rotation, self.volume.spacing(), lattice.pixel_mm());
        let s0 = lattice.position_mm(0, 0);
        let origin = view.voxel_from_view(s0, options.depth_mm, self.volume.dims().centre());
        let [step_u, step_v] = view.voxel_steps();
        PlaneSampling {
            origin: origin.map(snap),
            step_u: step_u.map(snap),
            step_v: step_v.map(snap),
            size: lattice.size(),
            edges: [Edge::Clamp; 3],
            domain: [0, 1, 2].map(|a| {
                let slack = DOMAIN_SLACK * n[a].max(2) as f64;
                [-slack, (n[a] - 1) as f64 + slack]
            }),
            fill: self.fill,
            hermitian_centre: None,
        }
    }

    /// Renders a slice into `out` (row-major, `M2` rows of `M1`).
    ///
    /// # Errors
    /// [`CoreError::NotFinite`] for a depth that is not finite, [`CoreError::OutputLength`] if
    /// `out` is not one value a pixel.
    pub fn render_into(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        options: &MprOptions,
        out: &mut [f32],
    ) -> Result<()> {
        if !options.depth_mm.is_finite() {
            return Err(CoreError::NotFinite {
                what: "the slice depth (mm)",
                value: options.depth_mm,
            });
        }
        if out.len() != lattice.len() {
            let [m1, m2] = lattice.size();
            return Err(CoreError::OutputLength {
                m1,
                m2,
                got: out.len(),
            });
        }
        let grid = Grid3::new(self.volume.data(), self.volume.dims().get());
        resample_plane(
            &grid,
            &options.kernel,
            &self.plane(rotation, lattice, options),
            out,
            crate::simd::Avx2::detect(&self.limits),
        );
        Ok(())
    }

    /// Renders a slice.
    ///
    /// # Errors
    /// As [`Mpr::render_into`], and [`CoreError::TooMuchMemory`] if the image does not fit.
    pub fn render(
        &self,
        rotation: &Rotation,
        lattice: &ImageLattice,
        options: &MprOptions,
    ) -> Result<Vec<f32>> {
        let mut out = self.limits.alloc("the MPR image", lattice.len(), 0.0)?;
        self.render_into(rotation, lattice, options, &mut out)?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Angles, Dims, Spacing};

    fn ramp(dims: [usize; 3], d: [f64; 3]) -> Volume<f32> {
        Volume::from_fn(Dims::new(dims).unwrap(), Spacing::new(d).unwrap(), |i| {
            (i[0] * 7 + i[1] * 131 + i[2] * 1009) as f32 % 97.0 - 20.0
        })
        .unwrap()
    }

    #[test]
    fn zero_angles_reproduce_array_slices() {
        for (dims, d) in [
            ([16, 12, 9], [1.0, 1.0, 1.0]),
            ([7, 5, 6], [0.7, 0.7, 1.4]),
            ([5, 8, 1], [1.0, 1.0, 3.0]),
        ] {
            let v = ramp(dims, d);
            let lattice = ImageLattice::new([dims[0], dims[1]], [d[0], d[1]]).unwrap();
            let mpr = Mpr::new(&v);
            let c = v.dims().centre();
            for k in 0..dims[2] {
                let depth_mm = (k as f64 - c[2] as f64) * d[2];
                for kernel in [KernelSpec::Nearest, KernelSpec::Linear, KernelSpec::Cubic] {
                    let img = mpr
                        .render(
                            &Rotation::identity(),
                            &lattice,
                            &MprOptions { depth_mm, kernel },
                        )
                        .unwrap();
                    for i1 in 0..dims[1] {
                        for i0 in 0..dims[0] {
                            assert_eq!(
                                img[i0 + dims[0] * i1],
                                v.at([i0, i1, k]),
                                "{dims:?} k={k} {}",
                                kernel.name()
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn ninety_degree_turn_reads_another_axis() {
        // alpha = 90: r2 = (0, 0, 1), r3 = (0, -1, 0): the v axis runs along the third array axis.
        let v = ramp([8, 8, 8], [1.0; 3]);
        let r = Rotation::from_angles(Angles::new(90.0, 0.0, 0.0).unwrap());
        let lattice = ImageLattice::new([8, 8], [1.0, 1.0]).unwrap();
        let img = Mpr::new(&v)
            .render(
                &r,
                &lattice,
                &MprOptions {
                    depth_mm: -2.0,
                    ..MprOptions::default()
                },
            )
            .unwrap();
        // depth -2 along r3 = (0,-1,0) is x2 = +2 -> i2 = 6.
        for i3 in 0..8 {
            for i1 in 0..8 {
                assert_eq!(img[i1 + 8 * i3], v.at([i1, 6, i3]));
            }
        }
    }

    #[test]
    fn outside_points_take_the_minimum() {
        let v = ramp([6, 6, 6], [1.0; 3]);
        let lattice = ImageLattice::new([20, 20], [1.0, 1.0]).unwrap();
        let mpr = Mpr::new(&v);
        let img = mpr
            .render(&Rotation::identity(), &lattice, &MprOptions::default())
            .unwrap();
        assert_eq!(img[0], v.stats().min);
        let far = mpr
            .render(
                &Rotation::identity(),
                &lattice,
                &MprOptions {
                    depth_mm: 100.0,
                    ..MprOptions::default()
                },
            )
            .unwrap();
        assert!(far.iter().all(|&x| x == mpr.fill()));
    }

    #[test]
    fn non_finite_depths_and_wrong_buffers_are_errors() {
        let v = ramp([6, 6, 6], [1.0; 3]);
        let lattice = ImageLattice::new([6, 6], [1.0, 1.0]).unwrap();
        let mpr = Mpr::new(&v);
        for depth_mm in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let opts = MprOptions {
                depth_mm,
                ..MprOptions::default()
            };
            let err = mpr
                .render(&Rotation::identity(), &lattice, &opts)
                .unwrap_err();
            assert!(matches!(err, CoreError::NotFinite { .. }), "{err}");
        }
        let mut short = vec![0.0; 35];
        let err = mpr
            .render_into(
                &Rotation::identity(),
                &lattice,
                &MprOptions::default(),
                &mut short,
            )
            .unwrap_err();
        assert!(
            matches!(err, CoreError::OutputLength { got: 35, .. }),
            "{err}"
        );
    }

    /// A volume whose spacing came from a float32 header field (0.7 mm stored as 0.69999999),
    /// sliced at the native size with pixels of exactly 0.7 mm: the edge voxels' centres land a
    /// hair (1.7e-8 of their index) outside the box of centres, and must still be read, not
    /// filled. Every edge column and row, at every kernel, with the decimal spacing on either side.
    #[test]
    fn points_within_rounding_of_the_box_belong_to_it() {
        let d32 = f64::from(0.7f32);
        for (d, p) in [(d32, 0.7), (0.7, d32), (f64::from(0.3f32), 0.3)] {
            for n in [7, 8, 255, 256] {
                let v = ramp([n, n, 3], [d, d, d]);
                let lattice = ImageLattice::new([n, n], [p, p]).unwrap();
                let mpr = Mpr::new(&v);
                for kernel in [KernelSpec::Nearest, KernelSpec::Linear, KernelSpec::Cubic] {
                    let opts = MprOptions {
                        depth_mm: 0.0,
                        kernel,
                    };
                    let img = mpr.render(&Rotation::identity(), &lattice, &opts).unwrap();
                    for k in [0, n - 1] {
                        for j in 0..n {
                            // Column k and row k against the voxels; the ramp has no flat edges.
                            for (idx, voxel) in [(k + n * j, [k, j, 1]), (j + n * k, [j, k, 1])] {
                                let want = v.at(voxel);
                                assert!(
                                    // Interior points sit up to 2e-6 voxel off their voxels
                                    // (the two spacings differ by 1.7e-8 relative), where the
                                    // ramp's steps of up to 97 move them by 2e-4; the fill
                                    // value (the minimum, -20) is far from every voxel here.
                                    (img[idx] - want).abs() <= 1e-3 * want.abs().max(1.0),
                                    "d {d} p {p} n {n} {} pixel {idx}: {} want {want}",
                                    kernel.name(),
                                    img[idx]
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}
