//! The `ct-head` phantom: a high-dynamic-range CT-like head in Hounsfield units (this crate's own
//! design), made only of ellipsoids so that its projections have closed forms.
//!
//! Orientation follows the DICOM patient frame read as array axes: `+x1` is the patient's left, `+x2`
//! posterior, `+x3` superior. The axial projection (all angles zero, row 0 at the top) is then seen the
//! radiological way: anterior up, the patient's left on the right of the picture.
//!
//! Regions (values in HU), each nested inside the one named after "in" and apart from its siblings,
//! so that every point takes exactly one of these values:
//!
//! | region | HU | in |
//! |---|---|---|
//! | air (everything outside) | -1000 | |
//! | scalp and soft tissue | 40 | air |
//! | skull (an ellipsoidal shell: the difference of two ellipsoids) | 1200 | soft tissue |
//! | brain, grey matter | 38 | skull |
//! | white matter | 28 | brain |
//! | lateral ventricles (2) and third ventricle, CSF | 8 | white matter |
//! | acute haemorrhage | 65 | brain |
//! | petrous bones (2) | 1500 | brain |
//! | sinus, air | -1000 | brain |
//! | metal insert (an electrode tip) | 3000 | white matter |
//!
//! As an additive ellipsoid set each region adds `HU - HU(parent)`, so the transparent projection of
//! `f - (-1000)` (air maps to zero, as Fourier projection needs) is exact. The variant
//! `ct-head-padded` sets every point outside the scanner's reconstruction cylinder (in each axial slice
//! `x1^2 + x2^2 > R^2` with `R = min(n1 d1, n2 d2) / 2`, the circle inscribed in the slice) to the
//! padding value -3024 HU that scanners store there; the head lies inside the cylinder.

use glam::DVec3;

use crate::ellipsoid::{Ellipsoid, EllipsoidSet, orientation_zxz_deg};
use crate::frame::Frame;

/// Air, in Hounsfield units.
pub const HU_AIR: f64 = -1000.0;
/// The value scanners store outside the reconstruction circle.
pub const HU_PADDING: f64 = -3024.0;
/// The metal insert.
pub const HU_METAL: f64 = 3000.0;

/// One region: centre, semi-axes, yaw about `x3` (degrees), value (HU), parent region.
struct Region {
    centre: [f64; 3],
    semi: [f64; 3],
    yaw_deg: f64,
    hu: f64,
    parent: Option<usize>,
}

const fn region(
    centre: [f64; 3],
    semi: [f64; 3],
    yaw_deg: f64,
    hu: f64,
    parent: Option<usize>,
) -> Region {
    Region {
        centre,
        semi,
        yaw_deg,
        hu,
        parent,
    }
}

const SCALP: usize = 0;
const SKULL: usize = 1;
const BRAIN: usize = 2;
const WHITE: usize = 3;

/// The regions in normalized coordinates; parents come before their children.
const REGIONS: [Region; 12] = [
    region([0.0, 0.0, 0.0], [0.72, 0.88, 0.84], 0.0, 40.0, None),
    region(
        [0.0, 0.0, 0.02],
        [0.68, 0.84, 0.79],
        0.0,
        1200.0,
        Some(SCALP),
    ),
    region([0.0, 0.0, 0.02], [0.63, 0.79, 0.74], 0.0, 38.0, Some(SKULL)),
    region(
        [0.0, 0.03, 0.12],
        [0.45, 0.58, 0.42],
        0.0,
        28.0,
        Some(BRAIN),
    ),
    // Lateral ventricles: closer together in front (anterior is -x2).
    region(
        [0.10, 0.0, 0.15],
        [0.05, 0.24, 0.09],
        -8.0,
        8.0,
        Some(WHITE),
    ),
    region(
        [-0.10, 0.0, 0.15],
        [0.05, 0.24, 0.09],
        8.0,
        8.0,
        Some(WHITE),
    ),
    region([0.0, 0.05, 0.0], [0.02, 0.08, 0.05], 0.0, 8.0, Some(WHITE)),
    region(
        [-0.48, -0.20, 0.25],
        [0.06, 0.05, 0.05],
        0.0,
        65.0,
        Some(BRAIN),
    ),
    // Petrous ridges, running from lateral-posterior to medial-anterior.
    region(
        [0.33, 0.12, -0.40],
        [0.16, 0.045, 0.045],
        40.0,
        1500.0,
        Some(BRAIN),
    ),
    region(
        [-0.33, 0.12, -0.40],
        [0.16, 0.045, 0.045],
        -40.0,
        1500.0,
        Some(BRAIN),
    ),
    region(
        [0.0, -0.50, -0.35],
        [0.10, 0.06, 0.06],
        0.0,
        HU_AIR,
        Some(BRAIN),
    ),
    region(
        [0.24, 0.32, 0.32],
        [0.03, 0.03, 0.05],
        0.0,
        HU_METAL,
        Some(WHITE),
    ),
];

/// The phantom placed in `frame`, as additive ellipsoids on an air background.
#[must_use]
pub fn ct_head(frame: &Frame) -> EllipsoidSet {
    let ellipsoids = REGIONS
        .iter()
        .map(|r| {
            let outer = r.parent.map_or(HU_AIR, |p| REGIONS[p].hu);
            Ellipsoid::new(
                frame.mm_from_normalized(DVec3::from_array(r.centre)),
                DVec3::from_array(r.semi) * frame.scale_mm(),
                orientation_zxz_deg(r.yaw_deg, 0.0, 0.0),
                r.hu - outer,
            )
        })
        .collect();
    EllipsoidSet::new(ellipsoids, HU_AIR)
}

/// The radius (mm) of the reconstruction cylinder of `ct-head-padded`: the circle inscribed in an
/// axial slice, `min(n1 d1, n2 d2) / 2`.
#[must_use]
pub fn reconstruction_radius_mm(frame: &Frame) -> f64 {
    let n = frame.dims().get();
    let d = frame.spacing().mm();
    (n[0] as f64 * d[0]).min(n[1] as f64 * d[1]) / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::AnalyticProjection;
    use ffp_core::{Dims, Spacing};

    /// Points on the surface of `e`, one along each of `n` directions spread over the sphere: since
    /// `level(c + l d) = l^2 level(c + d)`, the surface point along `d` is `c + d / sqrt(level(c + d))`.
    fn surface(e: &Ellipsoid, n: u32) -> impl Iterator<Item = DVec3> + '_ {
        (0..n).map(move |k| {
            let z = -1.0 + 2.0 * (f64::from(k) + 0.5) / f64::from(n);
            let phi = f64::from(k) * 2.399_963_229_728_653;
            let s = (1.0 - z * z).sqrt();
            let d = DVec3::new(s * phi.cos(), s * phi.sin(), z);
            e.centre_mm() + d / e.level(e.centre_mm() + d).sqrt()
        })
    }

    #[test]
    fn regions_nest_and_stay_apart() {
        let frame = Frame::new(Dims::new([128; 3]).unwrap(), Spacing::isotropic_mm(1.0));
        let set = ct_head(&frame);
        let e = set.ellipsoids();
        for (k, r) in REGIONS.iter().enumerate() {
            for x in surface(&e[k], 4000) {
                // Inside the parent with a margin (level < 0.97 is ~1.5% of a semi-axis inside) ...
                if let Some(p) = r.parent {
                    assert!(e[p].level(x) < 0.97, "region {k} leaves its parent {p}");
                }
                // ... and outside every sibling.
                for (j, s) in REGIONS.iter().enumerate() {
                    if j != k && s.parent == r.parent {
                        assert!(e[j].level(x) > 1.03, "region {k} touches its sibling {j}");
                    }
                }
            }
        }
        // The nesting gives each region exactly its value at its own centre.
        for (k, r) in REGIONS.iter().enumerate() {
            let inner_child = REGIONS
                .iter()
                .enumerate()
                .any(|(j, c)| c.parent == Some(k) && e[j].contains(e[k].centre_mm()));
            if !inner_child {
                assert_eq!(set.value_mm(e[k].centre_mm()), r.hu, "region {k}");
            }
        }
        assert!(e[0].semi_axes_mm().max_element() < reconstruction_radius_mm(&frame));
    }
}
