//! Resolving `INPUT`: a built-in phantom or a volume file, with progress for large files.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};

use ffp_core::{Control, Limits};
use ffp_engine::{Loaded, Source};
use ffp_io::{DataType, Endian, RawOptions, ReadOptions};
use ffp_phantom::PhantomError;

use crate::cli::InputArgs;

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

/// The limits of this run: the memory the system has available, or `FFP_MEMORY_LIMIT` (bytes, or
/// with a K/M/G/T suffix) where it is set; `FFP_NO_AVX2` (set to anything) keeps every AVX2 path
/// off (the images are the same bits, only slower). The library never reads the environment;
/// this is the command line's mapping onto [`Limits`].
///
/// # Errors
/// When `FFP_MEMORY_LIMIT` is set but is not a byte count.
pub fn limits() -> Result<Limits> {
    let limits = Limits {
        avx2: std::env::var_os("FFP_NO_AVX2").is_none(),
        ..Limits::system()
    };
    match std::env::var("FFP_MEMORY_LIMIT") {
        Ok(text) => match ffp_core::memory::parse_bytes(&text) {
            Some(bytes) => Ok(limits.with_memory(bytes)),
            None => bail!("FFP_MEMORY_LIMIT '{text}' is not a byte count (such as 512M or 4G)"),
        },
        Err(_) => Ok(limits),
    }
}

/// Loads the input named on the command line (through the library's [`Source::load`], as the
/// window does), with a progress bar for files.
pub fn load(args: &InputArgs) -> Result<Loaded> {
    let source = Source::parse(&args.input);
    let opts = read_options(args)?;
    if let Source::Phantom(_) = source {
        return source
            .load(&opts, &Control::none())
            .with_context(|| format!("cannot generate {}", args.input));
    }
    let bar = progress_bar("reading");
    let control = Control::with_progress({
        let bar = bar.clone();
        move |f| bar.set_position((f * 1000.0) as u64)
    });
    let loaded = source.load(&opts, &control);
    bar.finish_and_clear();
    Ok(loaded?)
}

/// The reader's options from the command line (raw layout, selections, the memory budget).
pub fn read_options(args: &InputArgs) -> Result<ReadOptions> {
    Ok(ReadOptions {
        raw: raw_options(args)?,
        series: args.series.clone(),
        channel: args.channel,
        time: args.time,
        level: args.level,
        allow_outside_data: args.allow_outside_data,
        limits: limits()?,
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
            channel: None,
            time: None,
            level: None,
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
    fn channel_and_time_reach_the_reader() {
        // tifffile's hyperstack: value = ramp + 1000 channel + 2000 time point.
        let file = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tests/data/fixtures/tiff_imagej_hyperstack.tif"
        );
        let mut a = args(file);
        assert_eq!(load(&a).unwrap().volume.at([0, 0, 0]), 0.0);
        a.channel = Some(1);
        a.time = Some(1);
        assert_eq!(load(&a).unwrap().volume.at([1, 2, 1]), 3121.0);
        a.channel = Some(2);
        let msg = message(&a);
        assert!(
            msg.contains("channel 2 does not exist: the file has 2 channels (0 to 1)"),
            "{msg}"
        );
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
