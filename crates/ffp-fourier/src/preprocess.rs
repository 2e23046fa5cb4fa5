//! Optional clean-up of the volume before its transform, and the support it leaves.
//!
//! By default the volume is projected as given (NaN, missing, counts as 0). The seed paper removed a
//! background level and thresholded to cure "milky" projections of MR angiograms; CT is best mapped
//! from Hounsfield units to attenuation so that air and the scanner's padding outside the
//! reconstruction circle (-2048, -3024) become 0 and the step at the volume's faces does not ring.

use rayon::prelude::*;

use ffp_core::Volume;

/// What to do to each voxel before the transform, in this order: NaN to 0; `threshold`; `background`;
/// `hounsfield`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Preprocess {
    /// Values below this (input units) become 0.
    pub threshold: Option<f32>,
    /// This level (input units) is subtracted and negative results become 0.
    pub background: Option<f32>,
    /// Map Hounsfield units to attenuation relative to water: `max(HU + 1000, 0) / 1000`, so air and
    /// anything below it (scanner padding) is 0 and water is 1.
    pub hounsfield: bool,
}

impl Preprocess {
    /// Whether anything is done besides NaN to 0.
    #[must_use]
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }

    /// Checks that the threshold and the background level are finite numbers (a NaN threshold
    /// would keep every voxel and a NaN background would zero them all, silently).
    ///
    /// # Errors
    /// [`ffp_core::CoreError::NotFinite`] naming the option.
    pub fn validate(&self) -> ffp_core::Result<()> {
        for (what, value) in [
            ("the threshold", self.threshold),
            ("the background level", self.background),
        ] {
            if let Some(v) = value
                && !v.is_finite()
            {
                return Err(ffp_core::CoreError::NotFinite {
                    what,
                    value: f64::from(v),
                });
            }
        }
        Ok(())
    }

    /// The value one voxel contributes to the transform.
    #[inline]
    #[must_use]
    pub fn apply(&self, v: f32) -> f32 {
        if v.is_nan() {
            return 0.0;
        }
        let mut x = v;
        if let Some(t) = self.threshold
            && x < t
        {
            x = 0.0;
        }
        if let Some(b) = self.background {
            x = (x - b).max(0.0);
        }
        if self.hounsfield {
            x = ((x + 1000.0) / 1000.0).max(0.0);
        }
        x
    }
}

/// An axis-aligned box of voxels: `lo` and `size` per axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CropBox {
    /// First voxel index per axis.
    pub lo: [usize; 3],
    /// Number of voxels per axis (at least 1).
    pub size: [usize; 3],
}

impl CropBox {
    /// The whole volume.
    #[must_use]
    pub fn whole(dims: [usize; 3]) -> Self {
        Self {
            lo: [0; 3],
            size: dims,
        }
    }

    /// Voxels in the box.
    #[must_use]
    pub fn len(&self) -> usize {
        self.size.iter().product()
    }

    /// Never empty.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The bounding box of the voxels that contribute (nonzero after `pre`); a single centre voxel when
/// none does, so that an all-zero volume still has a (zero) spectrum.
#[must_use]
pub fn support(volume: &Volume<f32>, pre: &Preprocess) -> CropBox {
    let n = volume.dims().get();
    let plane = n[0] * n[1];
    let found = volume
        .data()
        .par_chunks(plane)
        .enumerate()
        .filter_map(|(i2, slice)| {
            let mut lo = [usize::MAX; 2];
            let mut hi = [0usize; 2];
            for (k, &v) in slice.iter().enumerate() {
                if pre.apply(v) != 0.0 {
                    let (i0, i1) = (k % n[0], k / n[0]);
                    lo = [lo[0].min(i0), lo[1].min(i1)];
                    hi = [hi[0].max(i0), hi[1].max(i1)];
                }
            }
            (lo[0] != usize::MAX).then_some(([lo[0], lo[1], i2], [hi[0], hi[1], i2]))
        })
        .reduce_with(|a, b| {
            (
                [a.0[0].min(b.0[0]), a.0[1].min(b.0[1]), a.0[2].min(b.0[2])],
                [a.1[0].max(b.1[0]), a.1[1].max(b.1[1]), a.1[2].max(b.1[2])],
            )
        });
    match found {
        Some((lo, hi)) => CropBox {
            lo,
            size: [0, 1, 2].map(|a| hi[a] - lo[a] + 1),
        },
        None => CropBox {
            lo: volume.dims().centre(),
            size: [1; 3],
        },
    }
}

/// Edge of the bricks of [`support_shell`], in voxels: fine enough that the bricks around a round
/// object overshoot it by at most a few voxels, coarse enough that a view looks at a few thousand.
pub const SUPPORT_BRICK: usize = 4;

/// Bricks of [`SUPPORT_BRICK`] voxels (clipped to `crop`) whose union holds every contributing voxel
/// of `crop`, keeping only those that are the first or the last occupied brick along each of the
/// three axes through them. In any direction they reach exactly as far as all occupied bricks do:
/// of the farthest bricks, the one farthest along the axes the direction does not lean on either is
/// first or last on every axis, else a step along that axis would go farther (or as far and
/// farther along). Views use them to bound the
/// projected support much more tightly than the crop box's shadow, whose corners a round object
/// leaves empty.
#[must_use]
pub fn support_shell(volume: &Volume<f32>, pre: &Preprocess, crop: &CropBox) -> Vec<CropBox> {
    let n = volume.dims().get();
    let data = volume.data();
    let b = SUPPORT_BRICK;
    let nb = crop.size.map(|s| s.div_ceil(b));
    let span = |a: usize, k: usize| {
        let lo = crop.lo[a] + k * b;
        (lo, (lo + b).min(crop.lo[a] + crop.size[a]))
    };
    // Occupancy per brick, a layer of bricks (along axis 2) per task; a brick stops at its first
    // contributing voxel.
    let occupied: Vec<bool> = (0..nb[2])
        .into_par_iter()
        .flat_map_iter(|k2| {
            let (z0, z1) = span(2, k2);
            (0..nb[0] * nb[1]).map(move |k| {
                let ((x0, x1), (y0, y1)) = (span(0, k % nb[0]), span(1, k / nb[0]));
                (z0..z1).any(|z| {
                    (y0..y1).any(|y| {
                        let base = n[0] * (y + n[1] * z);
                        data[base + x0..base + x1]
                            .iter()
                            .any(|&v| pre.apply(v) != 0.0)
                    })
                })
            })
        })
        .collect();
    let at = |k: [usize; 3]| occupied[k[0] + nb[0] * (k[1] + nb[1] * k[2])];
    // The first and last occupied brick along each axis, per line of bricks.
    let ends = |axis: usize| -> Vec<(usize, usize)> {
        let (p, q) = ((axis + 1) % 3, (axis + 2) % 3);
        (0..nb[p] * nb[q])
            .map(|l| {
                let mut k = [0; 3];
                k[p] = l % nb[p];
                k[q] = l / nb[p];
                let mut found = (usize::MAX, 0);
                for i in 0..nb[axis] {
                    k[axis] = i;
                    if at(k) {
                        found = (found.0.min(i), i);
                    }
                }
                found
            })
            .collect()
    };
    let ends = [ends(0), ends(1), ends(2)];
    let mut shell = Vec::new();
    for k2 in 0..nb[2] {
        for k1 in 0..nb[1] {
            for k0 in 0..nb[0] {
                let k = [k0, k1, k2];
                if !at(k) {
                    continue;
                }
                let outermost = (0..3).all(|axis| {
                    let (p, q) = ((axis + 1) % 3, (axis + 2) % 3);
                    let (first, last) = ends[axis][k[p] + nb[p] * k[q]];
                    k[axis] == first || k[axis] == last
                });
                if outermost {
                    let s = [0, 1, 2].map(|a| span(a, k[a]));
                    shell.push(CropBox {
                        lo: s.map(|(lo, _)| lo),
                        size: s.map(|(lo, hi)| hi - lo),
                    });
                }
            }
        }
    }
    if shell.is_empty() {
        // Nothing contributes: the crop box (a single voxel) stands for the support.
        shell.push(*crop);
    }
    shell
}

#[cfg(test)]
mod tests {
    use super::*;
    use ffp_core::{Dims, Spacing};

    #[test]
    fn order_of_operations() {
        let p = Preprocess {
            threshold: Some(10.0),
            background: Some(4.0),
            hounsfield: false,
        };
        assert_eq!(p.apply(9.0), 0.0);
        assert_eq!(p.apply(12.0), 8.0);
        assert_eq!(p.apply(f32::NAN), 0.0);
        let hu = Preprocess {
            hounsfield: true,
            ..Preprocess::default()
        };
        assert_eq!(hu.apply(-1000.0), 0.0);
        assert_eq!(hu.apply(-3024.0), 0.0);
        assert_eq!(hu.apply(0.0), 1.0);
        assert_eq!(hu.apply(3000.0), 4.0);
    }

    #[test]
    fn support_box() {
        let dims = Dims::new([8, 7, 6]).unwrap();
        let v = Volume::from_fn(dims, Spacing::isotropic_mm(1.0), |i| {
            if i == [2, 3, 1] || i == [5, 4, 4] {
                1.0
            } else {
                0.0
            }
        })
        .unwrap();
        let b = support(&v, &Preprocess::default());
        assert_eq!(
            b,
            CropBox {
                lo: [2, 3, 1],
                size: [4, 2, 4]
            }
        );
        let zero = Volume::zeros(dims, Spacing::isotropic_mm(1.0)).unwrap();
        assert_eq!(support(&zero, &Preprocess::default()).size, [1, 1, 1]);
    }

    #[test]
    fn support_shell_holds_every_voxel_and_only_outer_bricks() {
        // A ball of radius 9 in 25^3 (and one stray voxel): every contributing voxel lies in a
        // brick of the shell or behind one along each axis, and the ball's deep interior is gone.
        let dims = Dims::new([25, 23, 26]).unwrap();
        let ball = |i: [usize; 3]| {
            let r2: f64 = [0, 1, 2]
                .iter()
                .map(|&a| (i[a] as f64 - 12.0).powi(2))
                .sum();
            r2 <= 81.0 || i == [1, 2, 24]
        };
        let v = Volume::from_fn(dims, Spacing::isotropic_mm(1.0), |i| {
            if ball(i) { 1.0 } else { 0.0 }
        })
        .unwrap();
        let pre = Preprocess::default();
        let crop = support(&v, &pre);
        let shell = support_shell(&v, &pre, &crop);
        let inside = |b: &CropBox, i: [usize; 3]| {
            (0..3).all(|a| (b.lo[a]..b.lo[a] + b.size[a]).contains(&i[a]))
        };
        // The stray voxel is alone in its brick, so the brick is in the shell.
        assert!(shell.iter().any(|b| inside(b, [1, 2, 24])));
        // The centre brick cannot be outermost.
        assert!(!shell.iter().any(|b| inside(b, [12, 12, 12])));
        // Bricks lie inside the crop box and have the brick size or less.
        for b in &shell {
            for a in 0..3 {
                assert!(b.lo[a] >= crop.lo[a] && b.lo[a] + b.size[a] <= crop.lo[a] + crop.size[a]);
                assert!((1..=SUPPORT_BRICK).contains(&b.size[a]));
            }
        }
        // In every direction the shell reaches exactly as far as all occupied bricks do: compare
        // with the extreme over every contributing voxel, which must not pass the shell's.
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..200 {
            let mut d = [0.0f64; 3];
            for x in &mut d {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                *x = (rng % 2001) as f64 / 1000.0 - 1.0;
            }
            let far = |lo: [usize; 3], hi: [usize; 3]| -> f64 {
                (0..3)
                    .map(|a| {
                        d[a] * if d[a] > 0.0 {
                            hi[a] as f64
                        } else {
                            lo[a] as f64
                        }
                    })
                    .sum()
            };
            let reach = shell
                .iter()
                .map(|b| far(b.lo, [0, 1, 2].map(|a| b.lo[a] + b.size[a] - 1)))
                .fold(f64::NEG_INFINITY, f64::max);
            let mut voxels = f64::NEG_INFINITY;
            for i2 in 0..26 {
                for i1 in 0..23 {
                    for i0 in 0..25 {
                        if ball([i0, i1, i2]) {
                            voxels = voxels.max(far([i0, i1, i2], [i0, i1, i2]));
                        }
                    }
                }
            }
            assert!(
                voxels <= reach + 1e-12,
                "direction {d:?}: {voxels} beyond {reach}"
            );
            // And no farther than a brick's span beyond the farthest voxel.
            let slack = (SUPPORT_BRICK - 1) as f64 * d.iter().map(|x| x.abs()).sum::<f64>();
            assert!(
                reach <= voxels + slack + 1e-12,
                "direction {d:?}: {reach} vs {voxels}"
            );
        }
        let all_bricks = crop
            .size
            .iter()
            .map(|s| s.div_ceil(SUPPORT_BRICK))
            .product::<usize>();
        assert!(
            shell.len() < all_bricks / 2,
            "{} of {all_bricks}",
            shell.len()
        );
        let zero = Volume::zeros(dims, Spacing::isotropic_mm(1.0)).unwrap();
        let c0 = support(&zero, &pre);
        assert_eq!(support_shell(&zero, &pre, &c0), vec![c0]);
    }
}
