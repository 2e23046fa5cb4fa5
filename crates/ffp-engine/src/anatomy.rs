//! Anatomical views of a loaded volume (`--view anterior`, the window's first view of a patient
//! scan): the volume put in its closest RAS+ order once, then each view a proper rotation in
//! that order (see [`ffp_core::anatomy`] for why a rotation alone cannot do it).

use std::sync::Arc;

use serde_json::{Value, json};

use ffp_core::anatomy::{AnatomicalView, EdgeLetters, PatientFrame, Reorder};
use ffp_core::{Limits, Rotation};

use crate::{Loaded, Result};

/// How a loaded volume lies in the patient, after [`Loaded::to_ras`].
#[derive(Debug, Clone, PartialEq)]
pub struct Anatomy {
    /// The patient directions of the volume's array axes as it is now (RAS, or near it for an
    /// oblique scan).
    pub frame: PatientFrame,
    /// The storage code of the file (`LPS`, `LAS`, `PIR`, ...; `RAS` when assumed).
    pub stored: String,
    /// What was done to the array to bring it to RAS+ order.
    pub reorder: Reorder,
    /// The source has no orientation (a phantom, a TIFF stack, a raw file, an array): its array
    /// axes are taken as the patient's RAS+ axes, as CONVENTIONS.md's views use them.
    pub assumed: bool,
}

impl Anatomy {
    /// The rotation of an anatomical view of the volume (in its array frame, now RAS+ order).
    ///
    /// # Errors
    /// [`crate::EngineError::Core`] for a frame no rotation shows (an affine oblique by about 45
    /// degrees about two axes).
    pub fn rotation(&self, view: AnatomicalView) -> Result<Rotation> {
        Ok(self.frame.rotation(view)?)
    }

    /// The orientation letters at the edges of a view at `rotation` (empty when the frame is
    /// assumed: array axes name no anatomy).
    #[must_use]
    pub fn letters(&self, rotation: &Rotation) -> Option<EdgeLetters> {
        (!self.assumed).then(|| self.frame.edge_letters(rotation))
    }

    /// The `--json` account of an anatomical view.
    #[must_use]
    pub fn json(&self, view: AnatomicalView, rotation: &Rotation) -> Value {
        let letters = self
            .letters(rotation)
            .map(|l| json!({"left": l.left, "right": l.right, "top": l.top, "bottom": l.bottom}));
        json!({
            "name": view.name(),
            "frame": if self.assumed { "assumed: the array axes taken as RAS+ (no orientation)" } else { "the file's affine" },
            "stored": self.stored,
            "reordered": self.reorder.describe(),
            "rows_array": rotation.rows().map(|r| r.to_array()),
            "letters": letters,
        })
    }
}

impl Loaded {
    /// The patient frame of the volume as stored: its affine's, or the array axes taken as RAS+
    /// when it has none (`assumed`).
    ///
    /// # Errors
    /// [`crate::EngineError::Core`] for an affine that names no frame (not finite, degenerate).
    pub fn patient_frame(&self) -> Result<(PatientFrame, bool)> {
        Ok(match &self.orientation {
            Some(a) => (PatientFrame::from_affine(a)?, false),
            None => (PatientFrame::identity(), true),
        })
    }

    /// Puts the volume in its closest RAS+ order (axes reversed or exchanged, no resampling: in
    /// place when only reversed, a copy within `limits` when exchanged), updates its affine to
    /// match, and notes what was done. The same anatomy stored as RAS, LPS or LAS becomes the
    /// same array, so its anatomical views are the same images bit for bit.
    ///
    /// # Errors
    /// [`crate::EngineError::Core`] for a bad affine or a copy that does not fit in `limits`.
    pub fn to_ras(&mut self, limits: &Limits) -> Result<Anatomy> {
        let (frame, assumed) = self.patient_frame()?;
        let stored = frame.code();
        let reorder = frame.to_ras();
        if !reorder.is_identity() {
            let old_dims = self.volume.dims().get();
            let volume = Arc::unwrap_or_clone(std::mem::replace(
                &mut self.volume,
                Arc::new(placeholder()?),
            ));
            self.volume = Arc::new(reorder.apply(volume, limits)?);
            self.orientation = self.orientation.map(|a| reorder.affine(&a, old_dims));
            self.notes.push(format!(
                "stored {stored}: shown in RAS+ order ({})",
                reorder.describe()
            ));
        }
        Ok(Anatomy {
            frame: frame.reordered(&reorder),
            stored,
            reorder,
            assumed,
        })
    }
}

/// A one-voxel volume held while the real one is reordered.
fn placeholder() -> Result<ffp_core::Volume<f32>> {
    Ok(ffp_core::Volume::from_vec(
        ffp_core::Dims::new([1, 1, 1])?,
        ffp_core::Spacing::isotropic_mm(1.0),
        vec![0.0],
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Source;
    use ffp_core::Control;

    fn loaded_with(affine: Option<[[f64; 4]; 4]>) -> Loaded {
        let mut l = Source::parse("phantom:blobs:8x6x4")
            .load(&Default::default(), &Control::none())
            .expect("phantom");
        l.orientation = affine;
        l
    }

    #[test]
    fn a_phantom_is_taken_as_ras_and_names_no_anatomy() {
        let mut l = loaded_with(None);
        let before = l.volume.clone();
        let a = l.to_ras(&Limits::system()).unwrap();
        assert!(a.assumed);
        assert_eq!(a.stored, "RAS");
        assert!(Arc::ptr_eq(&before, &l.volume), "nothing to reorder");
        let r = a.rotation(AnatomicalView::Anterior).unwrap();
        assert!(a.letters(&r).is_none());
        assert!(l.notes.is_empty());
    }

    #[test]
    fn lps_storage_is_reversed_and_noted() {
        let lps = [
            [-1.0, 0.0, 0.0, 5.0],
            [0.0, -1.0, 0.0, 6.0],
            [0.0, 0.0, 2.0, -7.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let mut l = loaded_with(Some(lps));
        let v = l.volume.clone();
        let a = l.to_ras(&Limits::system()).unwrap();
        assert_eq!(a.stored, "LPS");
        assert!(!a.assumed);
        assert_eq!(l.volume.at([0, 0, 0]), v.at([7, 5, 0]));
        assert_eq!(l.volume.at([7, 5, 3]), v.at([0, 0, 3]));
        let o = l.orientation.unwrap();
        assert_eq!([o[0][0], o[1][1], o[2][2]], [1.0, 1.0, 2.0]);
        assert_eq!([o[0][3], o[1][3]], [-2.0, 1.0]);
        assert!(l.notes[0].contains("stored LPS"), "{:?}", l.notes);
        let r = a.rotation(AnatomicalView::Anterior).unwrap();
        let letters = a.letters(&r).unwrap();
        assert_eq!((letters.left.as_str(), letters.bottom.as_str()), ("R", "I"));
        // Reordering again finds nothing to do.
        let again = l.to_ras(&Limits::system()).unwrap();
        assert!(again.reorder.is_identity());
    }
}
