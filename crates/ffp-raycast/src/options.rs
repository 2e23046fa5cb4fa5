//! What to render and how finely: methods, sampling, interpolation, skipping and thick slabs.

use std::fmt;
use std::str::FromStr;

/// What a ray computes (CONVENTIONS.md, "What each method computes").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RayMethod {
    /// The line integral `int f dt` (value x mm) of the zero-padded interpolant; 0 where a ray misses.
    #[default]
    Sum,
    /// The maximum of `f` over the ray's points inside the voxel-centre box; the volume's minimum
    /// where a ray misses.
    Mip,
    /// The minimum of `f` over the ray's points inside the voxel-centre box; the volume's maximum
    /// where a ray misses.
    Minip,
    /// The integral over the ray's chord inside the voxel-centre box divided by the chord's length; 0
    /// where a ray misses.
    Mean,
}

impl RayMethod {
    /// Every method, in CLI order.
    pub const ALL: [Self; 4] = [Self::Sum, Self::Mip, Self::Minip, Self::Mean];

    /// The CLI name: `sum`, `mip`, `minip`, `mean`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Sum => "sum",
            Self::Mip => "mip",
            Self::Minip => "minip",
            Self::Mean => "mean",
        }
    }
}

impl fmt::Display for RayMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The caller's argument: a method name that is none of `sum`, `mip`, `minip`, `mean`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown ray method {0:?} (expected sum, mip, minip or mean)")]
pub struct UnknownMethod(pub String);

impl FromStr for RayMethod {
    type Err = UnknownMethod;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| UnknownMethod(s.to_owned()))
    }
}

/// Where along a ray the interpolant is sampled.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Sampling {
    /// Joseph style (the default): one sample where the ray crosses each voxel plane of its dominant
    /// axis (the array axis `a` with the largest `|r3_a| / d_a`). On such a plane the trilinear
    /// interpolant is exactly the bilinear interpolant of that slice, so each sample costs 4 taps. For
    /// `sum` every sample weighs `d_a / |r3_a|` mm, the distance between successive crossings.
    #[default]
    Slices,
    /// Uniform steps of this many millimetres at depths `t = j * step` (trilinear: 8 taps a sample).
    StepMm(f64),
}

/// The continuous volume behind the samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// Trilinear interpolation (the conventions' continuous volume).
    #[default]
    Trilinear,
    /// Keys' cubic convolution, `a = -1/2` (ffp-core's `Cubic` kernel), 64 taps a sample. Taps
    /// beyond the array read 0 for `sum` (so its support reaches two voxels beyond the centre box)
    /// and the nearest edge voxel for the other methods (as MPR does). Never skips bricks: the cubic
    /// kernel overshoots, so a brick's range does not bound its samples.
    Cubic,
}

/// Whether to skip work that cannot change the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Skipping {
    /// Skip 8^3-cell bricks whose value range cannot change the ray (the default): MIP skips bricks
    /// whose maximum cannot raise the ray's current value, MinIP likewise with the minimum, `sum`
    /// skips bricks that hold only zeros (or NaN). The image is bit-for-bit the one without skipping.
    #[default]
    Bricks,
    /// Evaluate every sample (for timing the skipping and for testing it).
    Off,
}

/// How finely and with what kernel rays are sampled.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SamplingOptions {
    /// Where samples lie along the ray.
    pub sampling: Sampling,
    /// The interpolation kernel.
    pub interpolation: Interpolation,
    /// Empty-space and value-range skipping.
    pub skipping: Skipping,
}

/// A whole-ray projection: the method and its sampling.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RayOptions {
    /// What each ray computes.
    pub method: RayMethod,
    /// How it samples.
    pub sampling: SamplingOptions,
}

impl RayOptions {
    /// Options for `method` with default sampling.
    #[must_use]
    pub fn new(method: RayMethod) -> Self {
        Self {
            method,
            sampling: SamplingOptions::default(),
        }
    }
}

/// The light of a shaded `sum` (CONVENTIONS.md, "Depth cue and shading"), for
/// [`crate::RayCaster::render_light_into`]: the term `S sum_k omega_k w(t_k) L . grad f~(x_k)` that
/// shading adds to a (depth-cued) `sum`, on the sum's own nodes `x_k` and weights `omega_k`, with
/// `f~` the zero-padded interpolant of the voxels and `grad f~` its gradient in mm^-1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shading {
    /// `S (l1, l2, l3)`, mm: the direction the light travels in view coordinates (along `r1`,
    /// `r2`, `r3`; `l3 > 0` is light from the viewer's side), of length the strength `S`.
    pub light_mm: [f64; 3],
    /// The depth weight `w(t) = depth_weight[0] + depth_weight[1] t` at depth `t` mm along the
    /// ray (`t = r3 . x`, `x` from the volume's centre voxel): `[1, 0]` without a depth cue,
    /// `[1 - C / 2, -C / (2 R)]` for the depth cue `C`.
    pub depth_weight: [f64; 2],
}

impl Shading {
    /// The light `light_mm` without a depth cue.
    #[must_use]
    pub fn new(light_mm: [f64; 3]) -> Self {
        Self {
            light_mm,
            depth_weight: [1.0, 0.0],
        }
    }
}

/// A thick slab: the points `x = s1 r1 + s2 r2 + tau r3` with `tau` in
/// `[depth_mm - thickness_mm / 2, depth_mm + thickness_mm / 2]` (what 3D Slicer and VTK call a thick
/// slab), reduced by `mode`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlabOptions {
    /// Thickness `T` of the slab in mm (0 gives the MPR slice itself for mip, minip and mean).
    pub thickness_mm: f64,
    /// Depth `t` of the slab's centre plane along the viewing direction, mm.
    pub depth_mm: f64,
    /// How the slab is reduced: sum (value x mm), MIP, MinIP or mean.
    pub mode: RayMethod,
}

impl Default for SlabOptions {
    fn default() -> Self {
        Self {
            thickness_mm: 10.0,
            depth_mm: 0.0,
            mode: RayMethod::Mip,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_names_round_trip() {
        for m in RayMethod::ALL {
            assert_eq!(m.name().parse::<RayMethod>().unwrap(), m);
        }
        assert_eq!("MIP".parse::<RayMethod>().unwrap(), RayMethod::Mip);
        assert!("ffp".parse::<RayMethod>().is_err());
    }
}
