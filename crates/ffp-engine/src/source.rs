//! Where a volume comes from, and loading it: a built-in phantom or a file (or DICOM folder).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use ffp_core::{Control, Volume};
use ffp_io::ReadOptions;
use ffp_phantom::PhantomSpec;

use crate::Result;

/// The input a user names: `phantom:NAME[:SIZE[:SPACING]]` or a path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// `phantom:NAME[:SIZE[:SPACING]]`.
    Phantom(String),
    /// A volume file or a DICOM folder.
    File(PathBuf),
}

impl Source {
    /// The workstation's default input.
    pub const DEFAULT: &'static str = "phantom:shepp-logan:128";

    /// Reads what the user typed: a phantom specification or a path.
    #[must_use]
    pub fn parse(text: &str) -> Self {
        let t = text.trim();
        if PhantomSpec::is_spec(t) {
            Self::Phantom(t.to_owned())
        } else {
            Self::File(PathBuf::from(t))
        }
    }

    /// How the source is shown.
    #[must_use]
    pub fn label(&self) -> String {
        match self {
            Self::Phantom(s) => s.clone(),
            Self::File(p) => p.display().to_string(),
        }
    }

    /// Loads the volume: generates the phantom or reads the file with `options` (raw layout,
    /// DICOM series, data-file rule, and the memory budget, which a phantom obeys too), reporting
    /// the fraction read to `control` and stopping when it is cancelled.
    ///
    /// # Errors
    /// [`crate::EngineError::Phantom`] for a bad phantom name or size, [`crate::EngineError::Io`]
    /// for files that cannot be read (naming the file), [`crate::EngineError::Cancelled`].
    pub fn load(&self, options: &ReadOptions, control: &Control) -> Result<Loaded> {
        let start = Instant::now();
        let (volume, format, dtype, orientation, notes, modality) = match self {
            Self::Phantom(spec) => {
                let spec = PhantomSpec::parse(spec)?;
                let volume = spec.generate_within(&options.limits)?;
                control.report(1.0);
                (
                    volume,
                    "phantom".to_owned(),
                    "f32".to_owned(),
                    None,
                    Vec::new(),
                    None,
                )
            }
            Self::File(path) => {
                let loaded = ffp_io::read_volume(Path::new(path), options, control)?;
                (
                    loaded.volume,
                    loaded.format.to_owned(),
                    loaded.source_dtype.name().to_owned(),
                    loaded.orientation,
                    loaded.notes,
                    loaded.modality,
                )
            }
        };
        if control.is_cancelled() {
            return Err(crate::EngineError::Cancelled);
        }
        let stats = volume.stats();
        let ct = match self {
            Self::Phantom(_) => crate::ct::CtGuess {
                is_ct: false,
                why: "a built-in phantom: its values are taken as they are".to_owned(),
            },
            Self::File(_) => crate::ct::detect(&volume, modality.as_deref()),
        };
        Ok(Loaded {
            ct,
            range: (stats.min <= stats.max).then_some((stats.min, stats.max)),
            nan_count: stats.nan_count as u64,
            volume: Arc::new(volume),
            source: self.clone(),
            format,
            dtype,
            orientation,
            notes,
            load_ms: start.elapsed().as_secs_f64() * 1e3,
        })
    }
}

/// A loaded volume and what is known about where it came from.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The samples, shared with the renderers.
    pub volume: Arc<Volume<f32>>,
    /// Where they came from.
    pub source: Source,
    /// The format (`phantom`, `NIfTI-1`, ...).
    pub format: String,
    /// The stored sample type (`f32`, `i16`, ...).
    pub dtype: String,
    /// The file's world-from-voxel affine in mm, if it has one (a label: views use array axes).
    pub orientation: Option<[[f64; 4]; 4]>,
    /// Notes from the reader (skipped volumes, assumed units, ...).
    pub notes: Vec<String>,
    /// Whether the volume is a CT in Hounsfield units, and why ([`crate::ct::detect`]; never for
    /// a phantom).
    pub ct: crate::ct::CtGuess,
    /// Min and max of the finite voxels (`None` when every voxel is NaN).
    pub range: Option<(f32, f32)>,
    /// NaN (missing) voxels.
    pub nan_count: u64,
    /// Time to read or generate, ms.
    pub load_ms: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dicom_series_is_judged_by_its_modality() {
        let dir = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/data/fixtures/dicom_ct"
        );
        let l = Source::parse(dir)
            .load(&ReadOptions::default(), &Control::none())
            .expect("dicom_ct");
        assert_eq!(
            l.ct,
            crate::ct::CtGuess {
                is_ct: true,
                why: "DICOM Modality CT".to_owned()
            }
        );
        let p = Source::parse("phantom:ct-head:16")
            .load(&ReadOptions::default(), &Control::none())
            .expect("phantom");
        assert!(!p.ct.is_ct, "phantoms are never guessed at");
    }

    #[test]
    fn parses_phantoms_and_paths() {
        assert_eq!(
            Source::parse(" phantom:blobs:32 "),
            Source::Phantom("phantom:blobs:32".into())
        );
        assert_eq!(
            Source::parse("/data/head.nii.gz"),
            Source::File("/data/head.nii.gz".into())
        );
    }

    #[test]
    fn loads_a_phantom_within_the_budget_and_names_bad_inputs() {
        let opts = ReadOptions::default();
        let l = Source::parse("phantom:shepp-logan:16")
            .load(&opts, &Control::none())
            .expect("phantom");
        assert_eq!(l.volume.dims().get(), [16, 16, 16]);
        assert!(l.range.is_some());
        assert!(
            Source::parse("phantom:nonsense:16")
                .load(&opts, &Control::none())
                .is_err()
        );
        let small = ReadOptions {
            limits: ffp_core::Limits::system().with_memory(1000),
            ..ReadOptions::default()
        };
        let e = Source::parse("phantom:blobs:16")
            .load(&small, &Control::none())
            .expect_err("16^3 f32 is 16 KiB");
        assert!(e.to_string().contains("16384"), "{e}");
        let e = Source::parse("/nonexistent/volume.nii")
            .load(&opts, &Control::none())
            .expect_err("no file");
        assert!(e.to_string().contains("volume.nii"), "{e}");
    }
}
