//! Where a volume comes from, and loading it (run on a background thread by the engine).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use ffp_core::Volume;
use ffp_io::ReadOptions;
use ffp_phantom::PhantomSpec;

use crate::ViewError;

/// The input the user named: a built-in phantom or a file or DICOM folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// `phantom:NAME[:SIZE[:SPACING]]`.
    Phantom(String),
    /// A volume file or a DICOM folder.
    File(PathBuf),
}

impl Source {
    /// The default input of the workstation.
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
}

/// A volume ready to view, with what is known about where it came from.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The samples, shared with the render jobs.
    pub volume: Arc<Volume<f32>>,
    /// Where they came from.
    pub source: Source,
    /// The format (`phantom`, `NIfTI-1`, ...).
    pub format: String,
    /// The stored sample type.
    pub dtype: String,
    /// Notes from the reader (skipped volumes, assumed units, ...).
    pub notes: Vec<String>,
    /// Min and max of the finite voxels.
    pub range: Option<(f32, f32)>,
    /// NaN (missing) voxels.
    pub nan_count: u64,
    /// Time to read or generate, ms.
    pub load_ms: f64,
}

/// Loads `source`, reporting the fraction read in `[0, 1]`.
///
/// # Errors
/// [`ViewError::Phantom`] for a bad phantom name or size, [`ViewError::Io`] for unreadable files.
pub fn load(source: &Source, progress: &dyn Fn(f32)) -> Result<Loaded, ViewError> {
    let start = Instant::now();
    let (volume, format, dtype, notes) = match source {
        Source::Phantom(spec) => {
            let spec = PhantomSpec::parse(spec)?;
            (
                spec.generate()?,
                "phantom".to_owned(),
                "f32".to_owned(),
                Vec::new(),
            )
        }
        Source::File(path) => {
            let loaded = ffp_io::read_volume(Path::new(path), &ReadOptions::default(), progress)?;
            (
                loaded.volume,
                loaded.format.to_owned(),
                loaded.source_dtype.name().to_owned(),
                loaded.notes,
            )
        }
    };
    let stats = volume.stats();
    Ok(Loaded {
        range: (stats.min <= stats.max).then_some((stats.min, stats.max)),
        nan_count: stats.nan_count as u64,
        volume: Arc::new(volume),
        source: source.clone(),
        format,
        dtype,
        notes,
        load_ms: start.elapsed().as_secs_f64() * 1e3,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn loads_a_phantom_and_reports_bad_inputs() {
        let l = load(&Source::parse("phantom:shepp-logan:16"), &|_| {}).unwrap();
        assert_eq!(l.volume.dims().get(), [16, 16, 16]);
        assert!(l.range.is_some());
        assert!(load(&Source::parse("phantom:nonsense:16"), &|_| {}).is_err());
        let e = load(&Source::parse("/nonexistent/volume.nii"), &|_| {}).unwrap_err();
        assert!(e.to_string().contains("volume.nii"), "{e}");
    }
}
