//! Is a volume a CT in Hounsfield units? The answer decides the first picture: a transparent
//! projection of raw HU is a milky cube (air is -1000, not 0), so for a CT the
//! Hounsfield-to-attenuation mapping `max(HU + 1000, 0) / 1000` is on by default for `ffp`, `sum`
//! and `mean`.
//!
//! The evidence, in this order:
//! 1. the file's modality (DICOM `Modality`): `CT` is a CT, anything else is not;
//! 2. otherwise the values: a CT holds air at about -1000 HU, the padding scanners store outside
//!    the reconstruction circle (-1024, -2000, -2048, -3000, -3024), and nothing below -3100. The
//!    volume is taken as HU when no finite value lies below -3100, at least
//!    [`MIN_AIR_FRACTION`] of the voxels lie in the air band -1100..-900 or at a padding value,
//!    and at least [`MIN_TISSUE_FRACTION`] lie at or above -200 HU (there is a body).
//!
//! An MR, a PET, a microscopy stack or a CT already in attenuation holds no such negative values
//! and is left as it is; the phantoms are known objects, their values their definition, and are
//! never guessed at.

use std::sync::Arc;

use ffp_core::{Limits, Volume};
use rayon::prelude::*;

/// The least fraction of voxels in the air band or at a padding value for the values to look
/// like HU (a head CT is mostly air around the head; a tightly cropped body CT still has lungs,
/// bowel gas or the air beside the skin).
pub const MIN_AIR_FRACTION: f64 = 0.01;
/// The least fraction of voxels at or above -200 HU (soft tissue, bone): there is an object.
pub const MIN_TISSUE_FRACTION: f64 = 0.01;
/// The values scanners store outside the field of view.
pub const PADDING_HU: [f32; 5] = [-1024.0, -2000.0, -2048.0, -3000.0, -3024.0];
/// Below this no CT value lies (the lowest padding is -3024).
pub const LOWEST_HU: f32 = -3100.0;

/// The verdict and the evidence, in words for `ffp info`, `--json` and the status line.
#[derive(Debug, Clone, PartialEq)]
pub struct CtGuess {
    /// Whether the volume is taken as a CT in Hounsfield units.
    pub is_ct: bool,
    /// Why, e.g. "DICOM Modality CT" or "values look like Hounsfield units: 41.2 % of voxels in
    /// the air band -1100..-900 or at padding (-3024), 30.5 % at or above -200".
    pub why: String,
}

/// Decides from the file's modality, else from the values (see the module doc).
#[must_use]
pub fn detect(volume: &Volume<f32>, modality: Option<&str>) -> CtGuess {
    if let Some(m) = modality.map(str::trim).filter(|m| !m.is_empty()) {
        return CtGuess {
            is_ct: m.eq_ignore_ascii_case("CT"),
            why: format!("DICOM Modality {m}"),
        };
    }
    let (mut finite, mut air, mut tissue, mut below) = (0u64, 0u64, 0u64, 0u64);
    let mut padding = [0u64; PADDING_HU.len()];
    for &v in volume.data() {
        if !v.is_finite() {
            continue;
        }
        finite += 1;
        if v < LOWEST_HU {
            below += 1;
        } else if (-1100.0..=-900.0).contains(&v) {
            air += 1;
        } else if v >= -200.0 {
            tissue += 1;
        } else if let Some(k) = PADDING_HU.iter().position(|&p| p == v) {
            padding[k] += 1;
        }
    }
    let no = |why: String| CtGuess { is_ct: false, why };
    if finite == 0 {
        return no("no finite values".to_owned());
    }
    if below > 0 {
        return no(format!(
            "values unlike Hounsfield units: {below} values below {LOWEST_HU}"
        ));
    }
    let percent = |n: u64| 100.0 * n as f64 / finite as f64;
    let pad: u64 = padding.iter().sum();
    let air_part = air + pad;
    if (air_part as f64) < MIN_AIR_FRACTION * finite as f64 {
        return no(format!(
            "values unlike Hounsfield units: {:.1} % of voxels near -1000 (air) or at a padding value",
            percent(air_part)
        ));
    }
    if (tissue as f64) < MIN_TISSUE_FRACTION * finite as f64 {
        return no(format!(
            "values unlike Hounsfield units: {:.1} % of voxels at or above -200",
            percent(tissue)
        ));
    }
    let pads: Vec<String> = PADDING_HU
        .iter()
        .zip(padding)
        .filter(|(_, n)| *n > 0)
        .map(|(p, n)| format!("{:.1} % at padding {p}", percent(n)))
        .collect();
    let pads = if pads.is_empty() {
        String::new()
    } else {
        format!(", {}", pads.join(", "))
    };
    CtGuess {
        is_ct: true,
        why: format!(
            "values look like Hounsfield units: {:.1} % of voxels in the air band -1100..-900{pads}, \
             {:.1} % at or above -200",
            percent(air),
            percent(tissue)
        ),
    }
}

/// The volume with every voxel mapped from Hounsfield units to attenuation,
/// `max(HU + 1000, 0) / 1000` (NaN to 0): [`ffp_fourier::Preprocess::apply`] with `hounsfield`,
/// the very map the Fourier projector applies as it transforms, so that a ray-cast `sum` of the
/// result and `ffp --hu` project the same voxels. In place when no one else holds `volume`,
/// else a copy checked against `limits`.
///
/// # Errors
/// [`crate::EngineError::Core`] when the copy does not fit `limits` (naming the bytes).
pub fn to_attenuation(
    volume: Arc<Volume<f32>>,
    limits: &Limits,
) -> crate::Result<Arc<Volume<f32>>> {
    let pre = ffp_fourier::Preprocess {
        hounsfield: true,
        ..ffp_fourier::Preprocess::default()
    };
    let (dims, spacing) = (volume.dims(), volume.spacing());
    let copy = |data: &[f32]| -> crate::Result<Vec<f32>> {
        let mut out = limits.alloc("volume mapped to attenuation", data.len(), 0.0f32)?;
        out.copy_from_slice(data);
        Ok(out)
    };
    let mut data = match Arc::try_unwrap(volume) {
        // No one else holds it: its own samples are mapped in place.
        Ok(own) if !own.is_shared() => own.into_data(),
        Ok(other) => copy(other.data())?,
        Err(shared) => copy(shared.data())?,
    };
    data.par_iter_mut().for_each(|v| *v = pre.apply(*v));
    Ok(Arc::new(Volume::from_vec(dims, spacing, data)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ffp_core::{Dims, Spacing};

    fn volume(values: Vec<f32>) -> Volume<f32> {
        let n = values.len();
        Volume::from_vec(
            Dims::new([n, 1, 1]).unwrap(),
            Spacing::isotropic_mm(1.0),
            values,
        )
        .unwrap()
    }

    #[test]
    fn a_head_ct_with_padding_is_ct_and_says_why() {
        // 30 % air, 10 % padding, 60 % tissue and bone.
        let mut v = vec![-1000.0; 30];
        v.extend([-3024.0; 10]);
        v.extend((0..60).map(|k| 20.0 * k as f32));
        let g = detect(&volume(v), None);
        assert!(g.is_ct, "{}", g.why);
        assert!(
            g.why.contains("30.0 % of voxels in the air band")
                && g.why.contains("10.0 % at padding -3024"),
            "{}",
            g.why
        );
    }

    #[test]
    fn attenuation_maps_air_padding_and_water_and_copies_a_shared_volume() {
        let v = Arc::new(volume(vec![-3024.0, -1000.0, 0.0, 1000.0, f32::NAN]));
        let held = Arc::clone(&v);
        let mu = to_attenuation(v, &Limits::system()).unwrap();
        assert_eq!(mu.data(), &[0.0, 0.0, 1.0, 2.0, 0.0]);
        assert_eq!(held.data()[0], -3024.0, "the shared volume is untouched");
        // A copy must fit the budget; the volume held alone is mapped in place, without one.
        let again = Arc::clone(&held);
        let e = to_attenuation(again, &Limits::system().with_memory(8)).unwrap_err();
        assert!(e.to_string().contains("20"), "{e}");
        let own = to_attenuation(held, &Limits::system().with_memory(8)).unwrap();
        assert_eq!(own.data()[1], 0.0);
    }

    #[test]
    fn modality_decides_when_the_file_has_one() {
        let ct_like = volume(vec![-1000.0, 40.0]);
        assert!(!detect(&ct_like, Some("MR")).is_ct);
        let g = detect(&volume(vec![0.0, 1.0]), Some("CT"));
        assert!(g.is_ct && g.why == "DICOM Modality CT");
    }

    #[test]
    fn mr_attenuation_and_odd_negatives_are_not_ct() {
        // An MR: non-negative.
        let mr = volume((0..100).map(|k| k as f32).collect());
        assert!(!detect(&mr, None).is_ct);
        // A CT already in attenuation (mm^-1): 0 to 0.05.
        let mu = volume((0..100).map(|k| k as f32 * 5e-4).collect());
        assert!(!detect(&mu, None).is_ct);
        // Air-like values but far below any CT padding.
        let mut v = vec![-1000.0; 50];
        v.extend([40.0; 49]);
        v.push(-5000.0);
        let g = detect(&volume(v), None);
        assert!(!g.is_ct && g.why.contains("below -3100"), "{}", g.why);
        // All air, no body.
        let g = detect(&volume(vec![-1000.0; 100]), None);
        assert!(!g.is_ct && g.why.contains("at or above -200"), "{}", g.why);
        let g = detect(&volume(vec![f32::NAN; 4]), None);
        assert!(!g.is_ct);
    }
}
