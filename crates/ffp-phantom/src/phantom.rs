//! The catalogue of built-in phantoms, and a phantom placed in a volume ([`Scene`]).

use ffp_core::Limits;
use ffp_core::{Dims, Spacing, Volume};
use glam::DVec3;
use rayon::prelude::*;

use crate::analytic::AnalyticProjection;
use crate::ct_head::{self, HU_PADDING};
use crate::ellipsoid::EllipsoidSet;
use crate::frame::{Frame, VoxelRow};
use crate::gaussian::BlobSet;
use crate::vessels::VesselTree;
use crate::{PhantomError, blobs, shepp_logan};

/// A built-in phantom.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Phantom {
    /// The 3D Shepp-Logan head ([`crate::shepp_logan`]).
    SheppLogan,
    /// Eight anisotropic Gaussian blobs ([`crate::blobs`]).
    Blobs,
    /// An MR-angiography-like vessel tree ([`crate::vessels`]).
    Vessels,
    /// A CT head in Hounsfield units ([`crate::ct_head`]).
    CtHead,
    /// The CT head with the scanner's padding value outside the reconstruction circle.
    CtHeadPadded,
}

impl Phantom {
    /// Every built-in phantom, in the order help texts list them.
    pub const ALL: [Self; 5] = [
        Self::SheppLogan,
        Self::Blobs,
        Self::Vessels,
        Self::CtHead,
        Self::CtHeadPadded,
    ];

    /// The name used in `phantom:NAME` specifications.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::SheppLogan => "shepp-logan",
            Self::Blobs => "blobs",
            Self::Vessels => "vessels",
            Self::CtHead => "ct-head",
            Self::CtHeadPadded => "ct-head-padded",
        }
    }

    /// A one-line description, for `--help` and menus.
    #[must_use]
    pub fn description(self) -> &'static str {
        match self {
            Self::SheppLogan => {
                "3D Shepp-Logan head (Kak & Slaney ellipsoids, Yu-Ye-Wang contrast); exact sum and MIP"
            }
            Self::Blobs => {
                "8 rotated anisotropic Gaussian blobs, nearly band-limited; exact sum and MIP"
            }
            Self::Vessels => {
                "MR angiography: branching bright vessel tree on dim tissue with Rician noise"
            }
            Self::CtHead => {
                "CT head in HU: air -1000, skull 1200, brain, ventricles, sinus, metal 3000; exact sum and MIP"
            }
            Self::CtHeadPadded => {
                "ct-head with the scanner padding value -3024 HU outside the reconstruction circle"
            }
        }
    }

    /// The phantom called `name` (ASCII case is ignored).
    ///
    /// # Errors
    /// [`PhantomError::UnknownName`], listing the known names.
    pub fn from_name(name: &str) -> Result<Self, PhantomError> {
        Self::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(name))
            .ok_or_else(|| PhantomError::UnknownName {
                name: name.to_owned(),
                known: Self::ALL.map(Self::name).join(", "),
            })
    }

    /// One line per phantom, `  name  description`, names padded to a column.
    #[must_use]
    pub fn help_list() -> String {
        let width = Self::ALL.iter().map(|p| p.name().len()).max().unwrap_or(0);
        Self::ALL
            .iter()
            .map(|p| format!("  {:width$}  {}\n", p.name(), p.description()))
            .collect()
    }

    /// Whether [`Scene::analytic`] has closed-form projections for this phantom.
    #[must_use]
    pub fn has_analytic_projection(self) -> bool {
        matches!(self, Self::SheppLogan | Self::Blobs | Self::CtHead)
    }

    /// The phantom placed in a volume of `dims` voxels of `spacing` (see [`Frame`] for the scale).
    /// Cheap: nothing of the volume's size is allocated.
    #[must_use]
    pub fn scene(self, dims: Dims, spacing: Spacing) -> Scene {
        let frame = Frame::new(dims, spacing);
        let content = match self {
            Self::SheppLogan => Content::Ellipsoids(shepp_logan::shepp_logan(&frame)),
            Self::Blobs => Content::Blobs(blobs::blobs(&frame)),
            Self::Vessels => Content::Vessels(VesselTree::new(&frame)),
            Self::CtHead => Content::Ellipsoids(ct_head::ct_head(&frame)),
            Self::CtHeadPadded => Content::PaddedHead {
                head: ct_head::ct_head(&frame),
                radius_mm: ct_head::reconstruction_radius_mm(&frame),
            },
        };
        Scene {
            phantom: self,
            frame,
            content,
        }
    }

    /// Generates the phantom as a volume of `dims` voxels of `spacing`: the phantom function sampled
    /// at the voxel centres (point sampling, no partial-volume averaging), in parallel.
    ///
    /// # Errors
    /// [`PhantomError::Core`] with [`ffp_core::CoreError::TooMuchMemory`] before anything is
    /// allocated if the volume does not fit the memory the system has available.
    pub fn generate(self, dims: Dims, spacing: Spacing) -> Result<Volume<f32>, PhantomError> {
        self.generate_within(dims, spacing, &Limits::system())
    }

    /// [`Phantom::generate`] within the memory budget of `limits`.
    ///
    /// # Errors
    /// As [`Phantom::generate`].
    pub fn generate_within(
        self,
        dims: Dims,
        spacing: Spacing,
        limits: &Limits,
    ) -> Result<Volume<f32>, PhantomError> {
        // Refuse before building anything, so a huge request fails at once.
        limits.check("phantom volume", dims.bytes_for::<f32>())?;
        self.scene(dims, spacing).generate_within(limits)
    }
}

impl std::fmt::Display for Phantom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Phantom {
    type Err = PhantomError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s)
    }
}

/// What a scene is made of.
#[derive(Debug, Clone, PartialEq)]
enum Content {
    Ellipsoids(EllipsoidSet),
    Blobs(BlobSet),
    Vessels(VesselTree),
    PaddedHead { head: EllipsoidSet, radius_mm: f64 },
}

/// A phantom placed in one volume's physical frame: a function of absolute position (mm), its
/// generated samples, and its exact projections where they exist.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    phantom: Phantom,
    frame: Frame,
    content: Content,
}

impl Scene {
    /// Which phantom this is.
    #[must_use]
    pub fn phantom(&self) -> Phantom {
        self.phantom
    }

    /// The volume grid and scale.
    #[must_use]
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// The phantom function at an absolute position (mm). For `vessels` this is the noiseless signal;
    /// the generated volume adds noise per voxel.
    #[must_use]
    pub fn value_mm(&self, x_mm: DVec3) -> f64 {
        match &self.content {
            Content::Ellipsoids(set) => set.value_mm(x_mm),
            Content::Blobs(set) => set.value_mm(x_mm),
            Content::Vessels(tree) => tree.signal_mm(x_mm),
            Content::PaddedHead { head, radius_mm } => {
                if x_mm.x * x_mm.x + x_mm.y * x_mm.y > radius_mm * radius_mm {
                    HU_PADDING
                } else {
                    head.value_mm(x_mm)
                }
            }
        }
    }

    /// The value of voxel `i` computed on its own, by point evaluation: [`Self::value_mm`] at the
    /// voxel centre, plus for `vessels` the voxel's noise. The slow twin of [`Self::generate`].
    #[must_use]
    pub fn voxel_value(&self, i: [usize; 3]) -> f64 {
        let x = self.frame.voxel_position_mm(i);
        match &self.content {
            Content::Vessels(tree) => tree.voxel_value(x, self.frame.dims().index(i) as u64),
            _ => self.value_mm(x),
        }
    }

    /// The closed-form projections, for `shepp-logan`, `blobs` and `ct-head`. `None` for `vessels`
    /// (noise has no closed form) and `ct-head-padded` (the padding is not an object; map it to air
    /// and compare against `ct-head`).
    #[must_use]
    pub fn analytic(&self) -> Option<&dyn AnalyticProjection> {
        match &self.content {
            Content::Ellipsoids(set) => Some(set),
            Content::Blobs(set) => Some(set),
            Content::Vessels(_) | Content::PaddedHead { .. } => None,
        }
    }

    /// The volume: the phantom function at every voxel centre (for `vessels` with noise added),
    /// row by row in parallel. Each voxel equals [`Self::value_mm`] at its centre, bit for bit for
    /// the ellipsoid phantoms and to about 1e-12 relative for `blobs` (computed by a recurrence
    /// along rows); the result does not depend on the number of threads.
    ///
    /// # Errors
    /// [`PhantomError::Core`] with [`ffp_core::CoreError::TooMuchMemory`] before allocating if the
    /// volume does not fit.
    pub fn generate(&self) -> Result<Volume<f32>, PhantomError> {
        self.generate_within(&Limits::system())
    }

    /// [`Scene::generate`] within the memory budget of `limits`.
    ///
    /// # Errors
    /// As [`Scene::generate`].
    pub fn generate_within(&self, limits: &Limits) -> Result<Volume<f32>, PhantomError> {
        let frame = self.frame;
        let dims = frame.dims();
        let [n1, n2, _] = dims.get();
        let xs: Vec<f64> = (0..n1)
            .map(|i| frame.voxel_position_mm([i, 0, 0]).x)
            .collect();
        let mut data = limits.alloc("phantom volume", dims.len(), 0.0_f32)?;
        data.par_chunks_mut(n1)
            .enumerate()
            .for_each_init(Vec::new, |scratch, (r, out)| {
                let p = frame.voxel_position_mm([0, r % n2, r / n2]);
                let row = VoxelRow {
                    xs: &xs,
                    y: p.y,
                    z: p.z,
                    first_index: (r * n1) as u64,
                };
                self.fill_row(&row, scratch, out);
            });
        Ok(Volume::from_vec(dims, frame.spacing(), data)?)
    }

    /// Writes one row of voxels; `acc` is per-thread scratch.
    fn fill_row(&self, row: &VoxelRow<'_>, acc: &mut Vec<f64>, out: &mut [f32]) {
        let reset = |acc: &mut Vec<f64>| {
            acc.clear();
            acc.resize(out.len(), 0.0);
        };
        match &self.content {
            Content::Ellipsoids(set) => {
                reset(acc);
                set.add_row(row, acc);
                let bg = set.background();
                for (o, a) in out.iter_mut().zip(acc.iter()) {
                    *o = (bg + a) as f32;
                }
            }
            Content::Blobs(set) => {
                reset(acc);
                set.add_row(row, acc);
                for (o, a) in out.iter_mut().zip(acc.iter()) {
                    *o = *a as f32;
                }
            }
            Content::Vessels(tree) => tree.fill_row(row, acc, out),
            Content::PaddedHead { head, radius_mm } => {
                reset(acc);
                head.add_row(row, acc);
                let bg = head.background();
                for (i, (o, a)) in out.iter_mut().zip(acc.iter()).enumerate() {
                    let x = row.at(i);
                    *o = if x.x * x.x + x.y * x.y > radius_mm * radius_mm {
                        HU_PADDING as f32
                    } else {
                        (bg + a) as f32
                    };
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for p in Phantom::ALL {
            assert_eq!(Phantom::from_name(p.name()), Ok(p));
            assert_eq!(p.to_string().parse::<Phantom>(), Ok(p));
            assert!(!p.description().is_empty());
        }
        assert_eq!(Phantom::from_name("Shepp-Logan"), Ok(Phantom::SheppLogan));
    }

    #[test]
    fn unknown_name_lists_known_ones() {
        let err = Phantom::from_name("shep-logan").unwrap_err();
        let text = err.to_string();
        for p in Phantom::ALL {
            assert!(text.contains(p.name()), "{text}");
        }
        assert!(text.contains("shep-logan"));
    }

    #[test]
    fn help_lists_every_phantom_once() {
        let help = Phantom::help_list();
        assert_eq!(help.lines().count(), Phantom::ALL.len());
        for p in Phantom::ALL {
            assert!(help.contains(p.description()));
        }
    }

    #[test]
    fn analytic_availability_matches_flag() {
        let dims = Dims::new([16; 3]).unwrap();
        for p in Phantom::ALL {
            let scene = p.scene(dims, Spacing::isotropic_mm(1.0));
            assert_eq!(
                scene.analytic().is_some(),
                p.has_analytic_projection(),
                "{p}"
            );
            assert_eq!(scene.phantom(), p);
        }
    }
}
