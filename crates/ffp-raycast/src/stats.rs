//! What a render did: counts of rays and samples, for `--json` and for judging the skipping.

/// Counts of one render. `samples` are interpolant evaluations made; `samples_skipped` are nodes
/// that bricks proved unable to change their ray and that were therefore never evaluated.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct RayStats {
    /// Rays cast (one per pixel).
    pub rays: u64,
    /// Rays that missed the volume (or the slab) and cost nothing.
    pub rays_missed: u64,
    /// Samples evaluated.
    pub samples: u64,
    /// Samples skipped by bricks.
    pub samples_skipped: u64,
}

impl RayStats {
    /// `samples_skipped / (samples + samples_skipped)`, 0 when no sample was due.
    #[must_use]
    pub fn skipped_fraction(&self) -> f64 {
        let due = self.samples + self.samples_skipped;
        if due == 0 {
            0.0
        } else {
            self.samples_skipped as f64 / due as f64
        }
    }

    /// `rays_missed / rays`, 0 for no rays.
    #[must_use]
    pub fn missed_fraction(&self) -> f64 {
        if self.rays == 0 {
            0.0
        } else {
            self.rays_missed as f64 / self.rays as f64
        }
    }

    /// Samples that were due, evaluated or skipped: the work a renderer without skipping does.
    #[must_use]
    pub fn samples_due(&self) -> u64 {
        self.samples + self.samples_skipped
    }

    /// Adds the counts of another render (or row).
    #[must_use]
    pub fn merged(self, other: Self) -> Self {
        Self {
            rays: self.rays + other.rays,
            rays_missed: self.rays_missed + other.rays_missed,
            samples: self.samples + other.samples,
            samples_skipped: self.samples_skipped + other.samples_skipped,
        }
    }
}

/// A rendered image: `size[1]` rows of `size[0]` values (row `v`, column `u`), and its counts.
#[derive(Debug, Clone, PartialEq)]
pub struct RayImage {
    /// `[M1, M2]`.
    pub size: [usize; 2],
    /// Row-major pixels, `data[u + M1 v]`.
    pub data: Vec<f32>,
    /// What the render did.
    pub stats: RayStats,
}
