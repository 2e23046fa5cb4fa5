//! Resolving `INPUT`: a built-in phantom or a volume file, with progress for large files.

use std::path::Path;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};

use ffp_core::Volume;
use ffp_io::{DataType, Endian, RawOptions, ReadOptions};
use ffp_phantom::PhantomSpec;

use crate::cli::InputArgs;

/// A volume ready to render, with what is known about where it came from.
pub struct Input {
    /// The samples.
    pub volume: Volume<f32>,
    /// The format (`phantom`, `NIfTI-1`, ...).
    pub format: String,
    /// The stored sample type.
    pub dtype: String,
    /// The file's world-from-voxel affine, if any (labels only).
    pub orientation: Option<[[f64; 4]; 4]>,
    /// Notes for the user (extra volumes skipped, precision, ...).
    pub notes: Vec<String>,
}

/// A progress bar on standard error (hidden when that is not a terminal).
pub fn progress_bar(what: &str) -> ProgressBar {
    let bar = ProgressBar::new(1000);
    if let Ok(style) = ProgressStyle::with_template("{msg:>12} [{bar:40}] {percent:>3}% {elapsed}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_owned());
    bar
}

/// Loads the input named on the command line.
pub fn load(args: &InputArgs) -> Result<Input> {
    if PhantomSpec::is_spec(&args.input) {
        let spec = PhantomSpec::parse(&args.input)?;
        let volume = spec
            .generate()
            .with_context(|| format!("cannot generate {}", args.input))?;
        return Ok(Input {
            volume,
            format: "phantom".into(),
            dtype: "f32".into(),
            orientation: None,
            notes: Vec::new(),
        });
    }
    let path = Path::new(&args.input);
    let raw = raw_options(args)?;
    let opts = ReadOptions {
        raw,
        series: args.series.clone(),
        allow_outside_data: args.allow_outside_data,
    };
    let bar = progress_bar("reading");
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let loaded = ffp_io::read_volume(path, &opts, &|f| {
        bar.set_position((f.clamp(0.0, 1.0) * 1000.0) as u64);
    });
    bar.finish_and_clear();
    let loaded = loaded?;
    Ok(Input {
        volume: loaded.volume,
        format: loaded.format.to_owned(),
        dtype: loaded.source_dtype.name().to_owned(),
        orientation: loaded.orientation,
        notes: loaded.notes,
    })
}

fn raw_options(args: &InputArgs) -> Result<Option<RawOptions>> {
    let Some(dims_text) = &args.raw_dims else {
        if args.raw_type.is_some() || args.raw_spacing.is_some() || args.raw_endian.is_some() {
            bail!("--raw-type, --raw-spacing and --raw-endian need --raw-dims");
        }
        return Ok(None);
    };
    let dims = ffp_phantom::spec::parse_size(dims_text)?.get();
    let Some(type_text) = &args.raw_type else {
        bail!("--raw-dims needs --raw-type (u8, i8, u16, i16, u32, i32, f32, f64)")
    };
    let dtype = DataType::parse(type_text).with_context(|| {
        format!("unknown --raw-type '{type_text}' (u8, i8, u16, i16, u32, i32, f32, f64)")
    })?;
    let spacing_mm = match &args.raw_spacing {
        Some(t) => ffp_phantom::spec::parse_spacing(t)?.mm(),
        None => [1.0; 3],
    };
    let endian = match args.raw_endian.as_deref() {
        None | Some("little" | "le") => Endian::Little,
        Some("big" | "be") => Endian::Big,
        Some(other) => bail!("--raw-endian '{other}' must be little or big"),
    };
    Ok(Some(RawOptions {
        dims,
        dtype,
        spacing_mm,
        endian,
        header_bytes: 0,
    }))
}
