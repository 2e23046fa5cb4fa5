//! Resolving `INPUT`: a built-in phantom or a volume file, with progress for large files.

use std::path::Path;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};

use ffp_core::Volume;
use ffp_io::{DataType, Endian, RawOptions, ReadOptions};
use ffp_phantom::{PhantomError, PhantomSpec};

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
    // The phantom size syntax, N1xN2xN3 or N, with errors that name the option.
    let dims = match ffp_phantom::spec::parse_size(dims_text) {
        Ok(d) => d.get(),
        Err(PhantomError::BadSize { text, reason }) => {
            bail!("--raw-dims '{text}': {reason} (expected N1xN2xN3 or N, positive whole numbers)")
        }
        Err(e) => return Err(e).context("--raw-dims"),
    };
    let Some(type_text) = &args.raw_type else {
        bail!("--raw-dims needs --raw-type (u8, i8, u16, i16, u32, i32, f32, f64)")
    };
    let dtype = DataType::parse(type_text).with_context(|| {
        format!("unknown --raw-type '{type_text}' (u8, i8, u16, i16, u32, i32, f32, f64)")
    })?;
    let spacing_mm = match &args.raw_spacing {
        Some(t) => ffp_phantom::spec::parse_spacing(t)
            .context("--raw-spacing")?
            .mm(),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn args(input: &str) -> InputArgs {
        InputArgs {
            input: input.to_owned(),
            raw_dims: None,
            raw_type: None,
            raw_spacing: None,
            raw_endian: None,
            series: None,
            allow_outside_data: false,
        }
    }

    /// What `main` prints after "ffp: error: ".
    fn message(a: &InputArgs) -> String {
        match load(a) {
            Ok(_) => panic!("{} loaded", a.input),
            Err(e) => format!("{e:#}"),
        }
    }

    #[test]
    fn a_missing_file_names_its_cause_once() {
        let msg = message(&args("/nonexistent/ffp-app/x.nii"));
        assert_eq!(msg.matches("os error 2").count(), 1, "{msg}");
        assert!(msg.contains("/nonexistent/ffp-app/x.nii"), "{msg}");
    }

    #[test]
    fn raw_option_errors_name_the_option() {
        for (dims, reason) in [("5x0x3", "a size of 0"), ("5xax3", "'a'"), ("1x2", "")] {
            let mut a = args("/nonexistent/x.raw");
            a.raw_dims = Some(dims.to_owned());
            a.raw_type = Some("u8".to_owned());
            let msg = message(&a);
            assert!(msg.starts_with(&format!("--raw-dims '{dims}'")), "{msg}");
            assert!(msg.contains(reason) && !msg.contains("phantom"), "{msg}");
        }
        let mut a = args("/nonexistent/x.raw");
        a.raw_dims = Some("4".to_owned());
        a.raw_type = Some("u8".to_owned());
        a.raw_spacing = Some("0".to_owned());
        let msg = message(&a);
        assert!(msg.starts_with("--raw-spacing: "), "{msg}");
    }

    #[test]
    fn allow_outside_data_reaches_the_reader() {
        let dir = std::env::temp_dir().join(format!("ffp-app-outside-{}", std::process::id()));
        let headers = dir.join("headers");
        std::fs::create_dir_all(&headers).unwrap();
        std::fs::write(dir.join("outside.raw"), [1u8, 2, 3, 4, 5, 6, 7, 8]).unwrap();
        let mhd = headers.join("v.mhd");
        std::fs::write(
            &mhd,
            "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n\
             ElementDataFile = ../outside.raw\n",
        )
        .unwrap();
        let mut a = args(&mhd.to_string_lossy());
        let msg = message(&a);
        assert!(
            msg.contains("refused") && msg.contains("--allow-outside-data"),
            "{msg}"
        );
        a.allow_outside_data = true;
        let input = load(&a).unwrap();
        assert_eq!(input.volume.at([1, 1, 1]), 8.0);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
