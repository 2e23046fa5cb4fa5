//! Reading volumes: the loaded result, the options, and dispatch by extension or magic bytes.

use ffp_core::{Control, Limits};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Component, Path, PathBuf};

use ffp_core::{Dims, Spacing, Volume};

use crate::file::lower_name;
use crate::sample::{DataType, Endian};
use crate::{IoError, Result, metaimage, nifti, nrrd, raw};

/// A volume read from a file, with what the file said about it.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedVolume {
    /// The samples as `f32` (after any slope/intercept), spacing in mm.
    pub volume: Volume<f32>,
    /// The file's format, e.g. `"NIfTI-1"`, `"NRRD"`, `"MetaImage"`, `"raw"`.
    pub format: &'static str,
    /// The sample type stored in the file.
    pub source_dtype: DataType,
    /// The file's `world_from_voxel` affine (row-major 4x4, mm, 0-based voxel indices), in
    /// NIfTI's RAS+ world (NRRD and MetaImage LPS frames are converted), if the file has one. It
    /// labels anatomy; it does not move the view frame (CONVENTIONS.md, Volume).
    pub orientation: Option<[[f64; 4]; 4]>,
    /// The modality the file names (DICOM `Modality`: `CT`, `MR`, `PT`, ...), if it names one.
    pub modality: Option<String>,
    /// Things the user should know: extra volumes skipped, assumed units, precision lost, ...
    pub notes: Vec<String>,
}

/// How to read a raw file (all fields are needed: a raw file has no header).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawOptions {
    /// `(n1, n2, n3)`, first fastest.
    pub dims: [usize; 3],
    /// Sample type.
    pub dtype: DataType,
    /// Voxel spacing in mm.
    pub spacing_mm: [f64; 3],
    /// Byte order.
    pub endian: Endian,
    /// Bytes to skip at the start of the file (a header this crate does not parse).
    pub header_bytes: u64,
}

/// Options of [`read_volume`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReadOptions {
    /// Read the file as raw samples with this layout (required for `.raw`, overrides detection).
    pub raw: Option<RawOptions>,
    /// For a DICOM folder: the `SeriesInstanceUID` to open (default: the series with most
    /// slices). For an OME-TIFF describing several images: the image, by index, `ID` or `Name`
    /// (default: the first). For an OME-Zarr group of several multiscales images: the image, by
    /// index or name (default: the first).
    pub series: Option<String>,
    /// The channel of a multi-channel file (TIFF samples per pixel, hyperstack channels, an
    /// OME-Zarr `channel` axis), 0-based; default 0. Asking for one the file does not have is an error.
    pub channel: Option<usize>,
    /// The time point of a hyperstack (ImageJ frames, OME `SizeT`, an OME-Zarr `time` axis),
    /// 0-based; default 0.
    pub time: Option<usize>,
    /// The resolution level of a multiscale image (OME-Zarr), 0 the finest; default: the finest
    /// whose volume fits [`ReadOptions::limits`]. One the file does not have, or over the budget,
    /// is an error.
    pub level: Option<usize>,
    /// Let a header's data file (NRRD `data file`, MetaImage `ElementDataFile`) lie outside the
    /// header's folder. Off by default: a header from elsewhere could otherwise name
    /// `/etc/shadow` or `../../private.raw` and show that file's bytes as an image.
    pub allow_outside_data: bool,
    /// The memory budget: a header asking for more is refused before anything large is read
    /// (default: [`Limits::system`]).
    pub limits: Limits,
}

/// Extensions and inputs [`read_volume`] accepts.
pub const VOLUME_IN_EXTENSIONS: &str = ".nii, .nii.gz, .hdr/.img, .nrrd, .nhdr, .mha, .mhd, \
     .tif/.tiff (stacks, BigTIFF, ImageJ, OME-TIFF), .raw (with raw options), a DICOM folder, \
     a folder of TIFF slices, an OME-Zarr store (.zarr folder, NGFF 0.4/Zarr v2 or 0.5/Zarr v3)";

/// Reads a volume, choosing the reader by extension, then by the file's first bytes.
/// `progress` is called with the fraction of the voxel data read so far (0 to 1).
///
/// # Errors
/// One-line [`IoError`]s naming the file: [`IoError::UnknownFormat`], [`IoError::BadFile`] for
/// malformed, truncated or corrupt files, [`IoError::Unsupported`] for valid but unsupported
/// content, [`IoError::TooLarge`] (checked from the header, before allocating), [`IoError::Io`].
pub fn read_volume(path: &Path, opts: &ReadOptions, control: &Control) -> Result<LoadedVolume> {
    if let Some(raw_opts) = &opts.raw {
        return raw::read_raw(path, raw_opts, &opts.limits, control);
    }
    if path.is_dir() {
        if crate::zarr::is_store(path) {
            return crate::zarr::read(path, opts, control);
        }
        if crate::tiff_read::is_stack_folder(path) {
            return crate::tiff_read::read_folder(path, opts, control);
        }
        #[cfg(feature = "dicom")]
        return crate::dicom::read_dicom_series(
            path,
            opts.series.as_deref(),
            &opts.limits,
            control,
        );
        #[cfg(not(feature = "dicom"))]
        return Err(IoError::unsupported(
            path,
            "DICOM folders: this build has no `dicom` feature",
        ));
    }
    let name = lower_name(path);
    let by_ext = [
        (".nii", Kind::Nifti),
        (".nii.gz", Kind::Nifti),
        (".hdr", Kind::Nifti),
        (".img", Kind::Nifti),
        (".img.gz", Kind::Nifti),
        (".nrrd", Kind::Nrrd),
        (".nhdr", Kind::Nrrd),
        (".mha", Kind::Meta),
        (".mhd", Kind::Meta),
        (".dcm", Kind::DicomFile),
    ];
    if crate::tiff_read::is_tiff_name(&name) {
        return crate::tiff_read::read(path, opts, control);
    }
    let kind = match by_ext.iter().find(|(e, _)| name.ends_with(e)) {
        Some((_, k)) => *k,
        None if name.ends_with(".raw") => {
            return Err(IoError::bad_argument(
                path,
                "a .raw file has no header: give its dimensions, type, spacing and byte order",
            ));
        }
        None => sniff(path)?,
    };
    match kind {
        Kind::Nifti => nifti::read(path, opts, control),
        Kind::Nrrd => nrrd::read(path, opts, control),
        Kind::Meta => metaimage::read(path, opts, control),
        Kind::Tiff => crate::tiff_read::read(path, opts, control),
        #[cfg(feature = "dicom")]
        Kind::DicomFile => crate::dicom::read_dicom_file_series(path, &opts.limits, control),
        #[cfg(not(feature = "dicom"))]
        Kind::DicomFile => Err(IoError::unsupported(
            path,
            "DICOM files: this build has no `dicom` feature",
        )),
    }
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    DicomFile,
    Nifti,
    Nrrd,
    Meta,
    Tiff,
}

fn sniff(path: &Path) -> Result<Kind> {
    let mut head = [0u8; 132];
    let mut f = open(path)?;
    let n = read_up_to(path, &mut f, &mut head)?;
    let head = &head[..n];
    let le = head
        .get(..4)
        .map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    let be = head
        .get(..4)
        .map(|b| i32::from_be_bytes([b[0], b[1], b[2], b[3]]));
    if head.starts_with(b"NRRD") {
        Ok(Kind::Nrrd)
    } else if head.starts_with(&[0x1f, 0x8b])
        || [le, be].iter().any(|v| matches!(v, Some(348 | 540)))
    {
        Ok(Kind::Nifti)
    } else if head.starts_with(b"ObjectType") || head.starts_with(b"NDims") {
        Ok(Kind::Meta)
    } else if [b"II*\0", b"MM\0*", b"II+\0", b"MM\0+"]
        .iter()
        .any(|m| head.starts_with(*m))
    {
        Ok(Kind::Tiff)
    } else if head.get(128..132) == Some(b"DICM") {
        Ok(Kind::DicomFile)
    } else {
        Err(IoError::UnknownFormat {
            path: path.to_owned(),
            supported: VOLUME_IN_EXTENSIONS,
        })
    }
}

/// Opens a file for buffered reading.
pub(crate) fn open(path: &Path) -> Result<BufReader<File>> {
    File::open(path)
        .map(|f| BufReader::with_capacity(1 << 16, f))
        .map_err(|e| IoError::io(path, "cannot open", e))
}

/// The error for a data file that the header `header` names but that does not exist: the file
/// set is incomplete, the header's fault, so the error names both.
fn missing_data_file(header: &Path, data: &Path) -> IoError {
    IoError::bad_file(
        header,
        format!("its data file {} is missing", data.display()),
    )
}

/// Resolves the data file `name` that the header `header` names (NRRD `data file`, MetaImage
/// `ElementDataFile`) against the header's folder, and opens it.
///
/// Unless `allow_outside` is set, the file must lie inside that folder: `name` may not be
/// absolute or climb out with `..`, and after resolving symbolic links (`canonicalize`) the file
/// must still be under the folder's own resolved path. A header is data, often from elsewhere;
/// without this rule it could name `/etc/shadow` and have its bytes shown as an image.
///
/// # Errors
/// [`IoError::BadFile`] naming the header when the file is outside the folder (saying which path
/// was refused and how to allow it) or missing; [`IoError::Io`] when it cannot be opened.
pub(crate) fn open_data_file(
    header: &Path,
    name: &str,
    allow_outside: bool,
) -> Result<(PathBuf, BufReader<File>)> {
    let folder = match header.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let joined = folder.join(name);
    let refuse = |shown: &Path| {
        IoError::bad_file(
            header,
            format!(
                "refused to read its data file {}: it lies outside the header's folder {} \
                 (allow it with --allow-outside-data)",
                shown.display(),
                folder.display()
            ),
        )
    };
    let path = if allow_outside {
        joined
    } else {
        // Lexically first, so a path outside is refused without even looking at it.
        if climbs_out(Path::new(name)) {
            return Err(refuse(&joined));
        }
        let root =
            std::fs::canonicalize(folder).map_err(|e| IoError::io(folder, "cannot open", e))?;
        let real = std::fs::canonicalize(&joined).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                missing_data_file(header, &joined)
            } else {
                IoError::io(&joined, "cannot open", e)
            }
        })?;
        // A symbolic link inside the folder may still point out of it.
        if !real.starts_with(&root) {
            return Err(refuse(&real));
        }
        real
    };
    if path.is_dir() {
        return Err(IoError::bad_file(
            header,
            format!("its data file {} is a folder", path.display()),
        ));
    }
    let f = File::open(&path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            missing_data_file(header, &path)
        } else {
            IoError::io(&path, "cannot open", e)
        }
    })?;
    Ok((path, BufReader::with_capacity(1 << 16, f)))
}

/// Whether a relative path names something outside the folder it is relative to: absolute, or
/// more `..` than names before them at some point.
fn climbs_out(name: &Path) -> bool {
    let mut depth = 0usize;
    for c in name.components() {
        match c {
            Component::Prefix(_) | Component::RootDir => return true,
            Component::CurDir => {}
            Component::ParentDir => match depth.checked_sub(1) {
                Some(d) => depth = d,
                None => return true,
            },
            Component::Normal(_) => depth += 1,
        }
    }
    false
}

/// The length of a file in bytes.
pub(crate) fn file_len(path: &Path) -> Result<u64> {
    std::fs::metadata(path)
        .map(|m| m.len())
        .map_err(|e| IoError::io(path, "cannot open", e))
}

/// Reads as many bytes as fit in `buf` or the stream holds.
pub(crate) fn read_up_to<R: Read>(path: &Path, r: &mut R, buf: &mut [u8]) -> Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match r.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            // Corrupt or truncated compressed data are the file's fault, the rest the disk's.
            Err(e) => return Err(crate::inflate::read_error(path, e)),
        }
    }
    Ok(filled)
}

/// Validated dimensions from a header, the file's fault when wrong.
pub(crate) fn header_dims(path: &Path, n: [usize; 3]) -> Result<Dims> {
    Dims::new(n).map_err(|e| IoError::from_core_in_file(path, e))
}

/// Spacing from a header: each component made positive; zero or non-finite ones become 1 mm with
/// a note, so a volume still opens but the user is told.
pub(crate) fn header_spacing(d: [f64; 3], notes: &mut Vec<String>) -> Spacing {
    let mut out = [1.0; 3];
    for a in 0..3 {
        let v = d[a].abs();
        if v.is_finite() && v > 0.0 {
            out[a] = v;
        } else {
            notes.push(format!("spacing of axis {} is {}; using 1 mm", a + 1, d[a]));
        }
    }
    // Every component is positive and finite by construction.
    Spacing::new(out).unwrap_or(Spacing::isotropic_mm(1.0))
}

/// Wraps decoded samples as a volume; infinite values are the file's fault.
pub(crate) fn make_volume(
    path: &Path,
    dims: Dims,
    spacing: Spacing,
    data: Vec<f32>,
) -> Result<Volume<f32>> {
    Volume::from_vec(dims, spacing, data).map_err(|e| IoError::from_core_in_file(path, e))
}

/// The note for types whose values `f32` may round.
pub(crate) fn precision_note(dtype: DataType, notes: &mut Vec<String>) {
    if dtype.may_round_in_f32() {
        notes.push(format!(
            "{dtype} samples are held as f32 (24-bit mantissa); integers above 16777216 may round"
        ));
    }
}

/// Converts an affine in LPS+ (DICOM, ITK, most NRRD) to RAS+ (NIfTI) by negating x and y.
pub(crate) fn ras_from_lps(mut m: [[f64; 4]; 4]) -> [[f64; 4]; 4] {
    for row in m.iter_mut().take(2) {
        for v in row.iter_mut() {
            *v = -*v;
        }
    }
    m
}

/// The affine with columns `directions` (each the step of one voxel along an axis, mm) and
/// translation `origin`, re-based so that it maps 0-based voxel indices.
pub(crate) fn affine_from(directions: [[f64; 3]; 3], origin: [f64; 3]) -> [[f64; 4]; 4] {
    let mut m = [[0.0; 4]; 4];
    for (row, r) in m.iter_mut().take(3).enumerate() {
        for (col, dir) in directions.iter().enumerate() {
            r[col] = dir[row];
        }
        r[3] = origin[row];
    }
    m[3][3] = 1.0;
    m
}
