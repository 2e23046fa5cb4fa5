//! The `vessels` phantom: an MR-angiography-like scene (this crate's own design). A branching tree of
//! bright tubes on a dim static-tissue background, with Rician noise like a magnitude MR image.
//!
//! - Tree: one trunk enters from below (`-x3`) and bifurcates recursively. Each branch is a chain of
//!   straight, slightly tapered tube segments with a gentle random walk in direction; at each
//!   bifurcation the flow splits at random, the child radii follow Murray's law (`r^3 = r1^3 + r2^3`) and
//!   the branching angles Murray's optimum (`cos theta1 = (r^4 + r1^4 - r2^4) / (2 r^2 r1^2)`), in a
//!   random plane. Branches are steered back when they approach the edge of the ball of radius 0.82
//!   (normalized), and growth stops below a radius of 0.0035 or after nine generations. All randomness
//!   comes from a fixed SplitMix64 seed, so the tree is the same everywhere.
//! - Tube profile: `(1 - (d / r)^2)^2` inside radius `r` (a smooth, roughly parabolic flow profile), the
//!   brightest of overlapping tubes winning, so junctions are not doubly bright. Larger vessels are
//!   brighter (faster inflow): brightness 0.8 to 1.
//! - Background: 0.10 inside an ellipsoidal head with a smooth edge and a 15% left-right coil
//!   sensitivity gradient, 0.02 outside.
//! - Noise: the voxel value is the magnitude `|s + sigma (n1 + i n2)|` with `sigma = 0.02` and `n1, n2`
//!   approximately standard normal (see [`crate::splitmix::normal_from`]), drawn from a counter-based
//!   generator at the voxel's linear index. The noise is white and belongs to the voxel lattice, as in
//!   a real acquisition, so it differs between sizes; it does not depend on the thread count.
//!
//! Speed: tubes are binned into a coarse grid of cells (each cell lists the tubes that can reach it),
//! so a voxel looks at a handful of tubes, not thousands. The grid has a fixed number of cells
//! whatever the volume size, so it costs a fixed, small amount of memory (well under 10 MB).

use glam::DVec3;

use crate::frame::{Frame, VoxelRow};
use crate::splitmix::{self, SplitMix64};

const TREE_SEED: u64 = 0x0FF9_7E55_E150_0001;
const NOISE_SEED: u64 = 0x0FF9_0015_E000_0002;
/// Standard deviation of each of the two noise channels.
pub const NOISE_SIGMA: f64 = 0.02;
/// Static tissue inside the head.
pub const TISSUE: f64 = 0.10;
/// Outside the head.
pub const OUTSIDE: f64 = 0.02;
/// The head's semi-axes (normalized).
const HEAD: [f64; 3] = [0.86, 0.94, 0.92];
/// Width of the head's smooth edge, in units of the normalized ellipsoidal radius.
const HEAD_EDGE: f64 = 0.05;
/// Branches stay inside this ball (normalized).
const BALL: f64 = 0.82;
const ROOT_RADIUS: f64 = 0.026;
const MIN_RADIUS: f64 = 0.0035;
const MAX_GENERATION: u32 = 9;
const SEGMENTS_PER_BRANCH: u32 = 4;
/// Cells per axis of the binning grid over the normalized cube.
const GRID: usize = 48;

/// One tapered tube segment (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tube {
    start: DVec3,
    axis: DVec3,
    inv_len2: f64,
    r0: f64,
    dr: f64,
    brightness: f64,
}

impl Tube {
    fn new(start: DVec3, end: DVec3, r0: f64, r1: f64, brightness: f64) -> Self {
        let axis = end - start;
        Self {
            start,
            axis,
            inv_len2: 1.0 / axis.length_squared(),
            r0,
            dr: r1 - r0,
            brightness,
        }
    }

    fn max_radius(&self) -> f64 {
        self.r0.max(self.r0 + self.dr)
    }

    /// Corners of the axis-aligned box outside which the tube is zero.
    fn bounds(&self) -> (DVec3, DVec3) {
        let end = self.start + self.axis;
        let reach = self.max_radius();
        (self.start.min(end) - reach, self.start.max(end) + reach)
    }

    /// Distance from `x` to the segment.
    fn distance(&self, x: DVec3) -> f64 {
        let h = ((x - self.start).dot(self.axis) * self.inv_len2).clamp(0.0, 1.0);
        (x - self.start - h * self.axis).length()
    }

    /// `brightness (1 - (d/r)^2)^2` inside the tube, 0 outside; `r` interpolated at the nearest axis
    /// point.
    #[inline]
    fn value(&self, x: DVec3) -> f64 {
        let w = x - self.start;
        let h = (w.dot(self.axis) * self.inv_len2).clamp(0.0, 1.0);
        let d2 = (w - h * self.axis).length_squared();
        let r = self.r0 + h * self.dr;
        let q2 = d2 / (r * r);
        if q2 >= 1.0 {
            0.0
        } else {
            let s = 1.0 - q2;
            self.brightness * s * s
        }
    }
}

/// The tree placed in a volume, with its binning grid.
#[derive(Debug, Clone, PartialEq)]
pub struct VesselTree {
    tubes: Vec<Tube>,
    /// Tube indices per cell, cell `c` owning `cell_tubes[cell_start[c]..cell_start[c + 1]]`.
    cell_start: Vec<u32>,
    cell_tubes: Vec<u32>,
    grid_lo_mm: f64,
    cell_mm: f64,
    inv_head_semi_mm: DVec3,
    scale_mm: f64,
}

impl VesselTree {
    /// Grows the tree and bins it for `frame`.
    #[must_use]
    pub fn new(frame: &Frame) -> Self {
        let s = frame.scale_mm();
        let mut rng = SplitMix64::new(TREE_SEED);
        let mut tubes = Vec::new();
        grow(
            &mut rng,
            &mut tubes,
            Branch {
                start: DVec3::new(0.0, 0.08, -0.86),
                dir: DVec3::new(0.0, -0.15, 1.0).normalize_or(DVec3::Z),
                radius: ROOT_RADIUS,
                length: 0.36,
                generation: 0,
            },
        );
        let tubes: Vec<Tube> = tubes
            .into_iter()
            .map(|t| Tube {
                start: t.start * s,
                axis: t.axis * s,
                inv_len2: t.inv_len2 / (s * s),
                r0: t.r0 * s,
                dr: t.dr * s,
                brightness: t.brightness,
            })
            .collect();
        let cell_mm = 2.0 * s / GRID as f64;
        let grid_lo_mm = -s;
        let (cell_start, cell_tubes) = bin(&tubes, grid_lo_mm, cell_mm);
        Self {
            tubes,
            cell_start,
            cell_tubes,
            grid_lo_mm,
            cell_mm,
            inv_head_semi_mm: (DVec3::from_array(HEAD) * s).recip(),
            scale_mm: s,
        }
    }

    /// Number of tube segments.
    #[must_use]
    pub fn tube_count(&self) -> usize {
        self.tubes.len()
    }

    /// The brightest tube profile at `x_mm` (0 away from vessels, up to 1 on a large vessel's axis).
    #[must_use]
    #[inline]
    pub fn vessel_mm(&self, x_mm: DVec3) -> f64 {
        let Some(cell) = self.cell_of(x_mm) else {
            return 0.0;
        };
        let range = self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize;
        self.cell_tubes[range]
            .iter()
            .map(|&k| self.tubes[k as usize].value(x_mm))
            .fold(0.0, f64::max)
    }

    /// The same without the grid, looking at every tube: the slow twin of [`Self::vessel_mm`].
    #[cfg(test)]
    fn vessel_mm_brute_force(&self, x_mm: DVec3) -> f64 {
        self.tubes.iter().map(|t| t.value(x_mm)).fold(0.0, f64::max)
    }

    /// The static background at `x_mm`.
    #[must_use]
    #[inline]
    pub fn background_mm(&self, x_mm: DVec3) -> f64 {
        let rho = (x_mm * self.inv_head_semi_mm).length();
        let t = ((1.0 + HEAD_EDGE / 2.0 - rho) / HEAD_EDGE).clamp(0.0, 1.0);
        let edge = t * t * (3.0 - 2.0 * t);
        let coil = 1.0 + 0.15 * (x_mm.x / self.scale_mm);
        OUTSIDE + (TISSUE - OUTSIDE) * edge * coil
    }

    /// The noiseless signal at `x_mm`: background and vessels.
    #[must_use]
    #[inline]
    pub fn signal_mm(&self, x_mm: DVec3) -> f64 {
        let v = self.vessel_mm(x_mm);
        let b = self.background_mm(x_mm);
        b + (1.0 - b) * v
    }

    /// The noisy magnitude value of the voxel at `x_mm` whose linear index is `voxel_index`.
    #[must_use]
    #[inline]
    pub fn voxel_value(&self, x_mm: DVec3, voxel_index: u64) -> f64 {
        with_noise(self.signal_mm(x_mm), voxel_index)
    }

    /// Writes the noisy voxel values of `row` to `out`, equal to [`Self::voxel_value`] at each voxel.
    /// The row gathers the tubes listed in the grid cells it crosses (every tube that is nonzero
    /// somewhere on it) and evaluates each only over the voxels inside its bounding box; `vessel` is
    /// scratch space.
    pub(crate) fn fill_row(&self, row: &VoxelRow<'_>, vessel: &mut Vec<f64>, out: &mut [f32]) {
        let n = row.xs.len();
        vessel.clear();
        vessel.resize(n, 0.0);
        let mut candidates: Vec<u32> = Vec::new();
        if let (Some(j), Some(k)) = (self.cell_index(row.y), self.cell_index(row.z)) {
            for i in 0..GRID {
                let cell = i + GRID * (j + GRID * k);
                let range = self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize;
                candidates.extend_from_slice(&self.cell_tubes[range]);
            }
        }
        candidates.sort_unstable();
        candidates.dedup();
        for &t in &candidates {
            let tube = &self.tubes[t as usize];
            let (lo, hi) = tube.bounds();
            if row.y < lo.y || row.y > hi.y || row.z < lo.z || row.z > hi.z {
                continue;
            }
            for i in row.index_range(lo.x, hi.x) {
                vessel[i] = vessel[i].max(tube.value(row.at(i)));
            }
        }
        for (i, (out, &v)) in out.iter_mut().zip(vessel.iter()).enumerate() {
            let b = self.background_mm(row.at(i));
            {
                *out = with_noise(b + (1.0 - b) * v, row.first_index + i as u64) as f32;
            }
        }
    }

    /// The grid cell index along one axis of coordinate `x_mm`, if inside the grid.
    #[inline]
    fn cell_index(&self, x_mm: f64) -> Option<usize> {
        let rel = (x_mm - self.grid_lo_mm) / self.cell_mm;
        (rel >= 0.0 && rel < GRID as f64).then_some(rel as usize)
    }

    #[inline]
    fn cell_of(&self, x_mm: DVec3) -> Option<usize> {
        let i = self.cell_index(x_mm.x)?;
        let j = self.cell_index(x_mm.y)?;
        let k = self.cell_index(x_mm.z)?;
        Some(i + GRID * (j + GRID * k))
    }
}

/// The magnitude `|s + sigma (n1 + i n2)|` with the voxel's own two normal numbers.
#[inline]
fn with_noise(signal: f64, voxel_index: u64) -> f64 {
    let re =
        signal + NOISE_SIGMA * splitmix::normal_from(splitmix::at(NOISE_SEED, 2 * voxel_index));
    let im = NOISE_SIGMA * splitmix::normal_from(splitmix::at(NOISE_SEED, 2 * voxel_index + 1));
    (re * re + im * im).sqrt()
}

/// A branch still to grow (normalized units).
#[derive(Debug, Clone, Copy)]
struct Branch {
    start: DVec3,
    dir: DVec3,
    radius: f64,
    length: f64,
    generation: u32,
}

/// A random unit vector (uniform on the sphere).
fn unit_vector(rng: &mut SplitMix64) -> DVec3 {
    let z = rng.range(-1.0, 1.0);
    let phi = rng.range(0.0, std::f64::consts::TAU);
    let s = (1.0 - z * z).sqrt();
    DVec3::new(s * phi.cos(), s * phi.sin(), z)
}

/// Grows `branch` and its descendants depth first, appending tubes in normalized units.
fn grow(rng: &mut SplitMix64, tubes: &mut Vec<Tube>, branch: Branch) {
    let brightness = 0.8 + 0.2 * (branch.radius / ROOT_RADIUS);
    let step = branch.length / f64::from(SEGMENTS_PER_BRANCH);
    let (mut p, mut dir, mut r) = (branch.start, branch.dir, branch.radius);
    for _ in 0..SEGMENTS_PER_BRANCH {
        dir = (dir + 0.18 * unit_vector(rng)).normalize_or(dir);
        let ahead = p + step * dir;
        if ahead.length() > BALL {
            // Turn back towards the centre rather than leave the head.
            dir = (dir - 1.2 * ahead.normalize_or_zero()).normalize_or(-dir);
        }
        let q = p + step * dir;
        let r_next = r * 0.985;
        tubes.push(Tube::new(p, q, r, r_next, brightness));
        (p, r) = (q, r_next);
    }
    if branch.generation >= MAX_GENERATION || r < MIN_RADIUS {
        return;
    }
    // Flow split, Murray's law for the radii and Murray's optimal angles.
    let f = rng.range(0.3, 0.7);
    let (r1, r2) = (r * f.cbrt(), r * (1.0 - f).cbrt());
    let angle = |a: f64, b: f64| {
        ((r.powi(4) + a.powi(4) - b.powi(4)) / (2.0 * r * r * a * a))
            .clamp(-1.0, 1.0)
            .acos()
    };
    let (theta1, theta2) = (angle(r1, r2), angle(r2, r1));
    let (b1, b2) = dir.any_orthonormal_pair();
    let phi = rng.range(0.0, std::f64::consts::TAU);
    let m = phi.cos() * b1 + phi.sin() * b2;
    for (radius, direction) in [
        (r1, theta1.cos() * dir + theta1.sin() * m),
        (r2, theta2.cos() * dir - theta2.sin() * m),
    ] {
        let length = (11.0 * radius * rng.range(0.8, 1.2)).max(0.04);
        grow(
            rng,
            tubes,
            Branch {
                start: p,
                dir: direction,
                radius,
                length,
                generation: branch.generation + 1,
            },
        );
    }
}

/// Bins tubes into the grid: a tube is listed in every cell whose centre lies within its radius plus
/// the cell's half-diagonal of its axis, so no cell misses a tube that reaches into it.
fn bin(tubes: &[Tube], lo_mm: f64, cell_mm: f64) -> (Vec<u32>, Vec<u32>) {
    let cells = GRID * GRID * GRID;
    let half_diagonal = cell_mm * 3f64.sqrt() / 2.0;
    let index_range = |lo: f64, hi: f64| {
        let a = ((lo - lo_mm) / cell_mm).floor().max(0.0) as usize;
        let b = (((hi - lo_mm) / cell_mm).floor().max(0.0) as usize).min(GRID - 1);
        a..=b
    };
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    for (k, t) in tubes.iter().enumerate() {
        let reach = t.max_radius();
        let (lo, hi) = t.bounds();
        for z in index_range(lo.z, hi.z) {
            for y in index_range(lo.y, hi.y) {
                for x in index_range(lo.x, hi.x) {
                    let centre = DVec3::new(x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5)
                        * cell_mm
                        + lo_mm;
                    // A hair of slack, so that rounding in the cell of a point never drops a
                    // tube that reaches it.
                    if t.distance(centre) <= (reach + half_diagonal) * (1.0 + 1e-9) {
                        pairs.push(((x + GRID * (y + GRID * z)) as u32, k as u32));
                    }
                }
            }
        }
    }
    // Counting sort by cell keeps each cell's tubes in tree order.
    let mut cell_start = vec![0u32; cells + 1];
    for &(c, _) in &pairs {
        cell_start[c as usize + 1] += 1;
    }
    for c in 0..cells {
        cell_start[c + 1] += cell_start[c];
    }
    let mut fill = cell_start.clone();
    let mut cell_tubes = vec![0u32; pairs.len()];
    for &(c, k) in &pairs {
        cell_tubes[fill[c as usize] as usize] = k;
        fill[c as usize] += 1;
    }
    (cell_start, cell_tubes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ffp_core::{Dims, Spacing};

    fn tree() -> VesselTree {
        VesselTree::new(&Frame::new(
            Dims::new([128; 3]).unwrap(),
            Spacing::isotropic_mm(1.0),
        ))
    }

    #[test]
    fn grid_lookup_equals_brute_force() {
        let t = tree();
        assert!(t.tube_count() > 300, "{} tubes", t.tube_count());
        // Points near every tube (where misses would matter) and spread through the volume.
        let mut rng = SplitMix64::new(5);
        let mut checked_inside = 0;
        for tube in t.tubes.iter().step_by(3) {
            for _ in 0..4 {
                let x = tube.start
                    + rng.uniform() * tube.axis
                    + unit_vector(&mut rng) * rng.range(0.0, 1.2) * tube.max_radius();
                let (fast, slow) = (t.vessel_mm(x), t.vessel_mm_brute_force(x));
                assert_eq!(fast, slow, "at {x}");
                checked_inside += usize::from(slow > 0.0);
            }
        }
        for _ in 0..20_000 {
            let x = DVec3::new(
                rng.range(-64.0, 64.0),
                rng.range(-64.0, 64.0),
                rng.range(-64.0, 64.0),
            );
            assert_eq!(t.vessel_mm(x), t.vessel_mm_brute_force(x), "at {x}");
        }
        assert!(checked_inside > 500, "{checked_inside}");
    }

    #[test]
    fn tree_stays_in_the_head() {
        let t = tree();
        let s = 64.0;
        for tube in &t.tubes {
            for x in [tube.start, tube.start + tube.axis] {
                // Steering keeps axis points within the ball of 0.82 up to one step past it.
                assert!(x.length() / s < 0.9, "{x}");
            }
            assert!(tube.max_radius() / s <= ROOT_RADIUS + 1e-12);
            assert!(tube.r0 > 0.0 && tube.r0 + tube.dr > 0.0);
        }
    }

    #[test]
    fn background_levels() {
        let t = tree();
        assert!((t.background_mm(DVec3::ZERO) - TISSUE).abs() < 1e-12);
        assert!((t.background_mm(DVec3::new(0.0, 0.0, 63.0)) - OUTSIDE).abs() < 1e-12);
        // The root's axis is bright.
        let root = t.tubes[0];
        let on_axis = root.start + 0.5 * root.axis;
        assert!(t.signal_mm(on_axis) > 0.95, "{}", t.signal_mm(on_axis));
    }
}
