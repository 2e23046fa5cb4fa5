//! DICOM series from a folder, through dicom-rs (`dicom-object` to parse, `dicom-pixeldata` to
//! decode native, RLE, JPEG and deflated pixel data and apply the modality LUT, i.e.
//! `RescaleSlope`/`RescaleIntercept` to Hounsfield units).
//!
//! Slices are grouped by `SeriesInstanceUID`; the series asked for, else the one with most
//! slices, is opened and the others are listed in the notes. Slices are sorted by the projection
//! of `ImagePositionPatient` on the slice normal (the cross product of the two
//! `ImageOrientationPatient` directions), and the slice spacing comes from those positions, never
//! from `SliceThickness`. Gaps and uneven steps are reported in the notes; slices of different
//! sizes, orientations or pixel spacings, and two slices at one position, are errors.
//!
//! Damaged files are skipped with a note naming each, as files that are not DICOM are: a file
//! with the `DICM` magic whose header does not parse, and a slice whose pixel data do not decode
//! (the gap it leaves is then reported like any missing slice). The folder fails only when no
//! readable slice remains. A file declaring a value longer than the rest of the file is such a
//! damaged file, found before dicom-rs opens it (`dicom_check`): dicom-rs allocates each value by
//! its declared length before reading it.
//!
//! Axes: `i1` is the column (along a row, the first orientation vector), `i2` the row, `i3` the
//! slice, so `d1` is the second `PixelSpacing` value and `d2` the first.

use ffp_core::{Control, Limits};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dicom_dictionary_std::tags;
use dicom_object::{DefaultDicomObject, OpenFileOptions};
use dicom_pixeldata::PixelDecoder;

use crate::read::{
    LoadedVolume, affine_from, header_dims, header_spacing, make_volume, ras_from_lps,
};
use crate::sample::DataType;
use crate::{IoError, Result};

/// The most files a folder may hold before the reader refuses to scan it.
const MAX_FILES: usize = 100_000;
/// Steps differing from the median by more than this fraction are reported as uneven.
const UNEVEN_FRACTION: f64 = 0.01;

#[derive(Debug, Clone)]
struct SliceInfo {
    path: PathBuf,
    series: String,
    description: String,
    rows: u32,
    columns: u32,
    position: [f64; 3],
    orientation: Option<[f64; 6]>,
    pixel_spacing: Option<[f64; 2]>,
    bits: u16,
    signed: bool,
    frames: u32,
}

fn text(obj: &DefaultDicomObject, tag: dicom_object::Tag) -> Option<String> {
    let e = obj.element_opt(tag).ok().flatten()?;
    Some(e.to_str().ok()?.trim().trim_end_matches('\0').to_owned())
}

fn floats(obj: &DefaultDicomObject, tag: dicom_object::Tag) -> Option<Vec<f64>> {
    obj.element_opt(tag).ok().flatten()?.to_multi_float64().ok()
}

fn int(obj: &DefaultDicomObject, tag: dicom_object::Tag) -> Option<i64> {
    obj.element_opt(tag).ok().flatten()?.to_int::<i64>().ok()
}

/// True when the file starts with the DICOM preamble and `DICM` magic.
fn has_dicm_magic(path: &Path) -> bool {
    let mut head = [0u8; 132];
    std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
        .is_ok()
        && &head[128..] == b"DICM"
}

/// Reads the header of one file (up to the pixel data). Files without the DICOM magic, and
/// DICOM files that are not images (DICOMDIR, reports), give `Ok(None)`: folders hold them beside
/// the slices. A file with the magic that does not parse is an error: a series read skips it
/// with a note naming it (so a damaged slice never drops out silently), and opening that one
/// file fails.
fn slice_info(path: &Path) -> Result<Option<SliceInfo>> {
    let magic = has_dicm_magic(path);
    // Lengths first: dicom-rs allocates each value by its declared length before reading it.
    let opened = crate::dicom_check::check(path, Some(tags::PIXEL_DATA)).and_then(|()| {
        OpenFileOptions::new()
            .read_until(tags::PIXEL_DATA)
            .open_file(path)
            .map_err(|e| one_line(&e))
    });
    let obj = match opened {
        Ok(obj) => obj,
        Err(e) if magic => {
            return Err(IoError::bad_file(path, format!("corrupt DICOM file: {e}")));
        }
        Err(_) => return Ok(None),
    };
    Ok(image_info(path, &obj))
}

fn image_info(path: &Path, obj: &DefaultDicomObject) -> Option<SliceInfo> {
    let rows = u32::try_from(int(obj, tags::ROWS)?).ok()?;
    let columns = u32::try_from(int(obj, tags::COLUMNS)?).ok()?;
    let p = floats(obj, tags::IMAGE_POSITION_PATIENT).unwrap_or_default();
    let o = floats(obj, tags::IMAGE_ORIENTATION_PATIENT).unwrap_or_default();
    let s = floats(obj, tags::PIXEL_SPACING).unwrap_or_default();
    Some(SliceInfo {
        path: path.to_owned(),
        series: text(obj, tags::SERIES_INSTANCE_UID).unwrap_or_default(),
        description: text(obj, tags::SERIES_DESCRIPTION).unwrap_or_default(),
        rows,
        columns,
        position: if p.len() == 3 {
            [p[0], p[1], p[2]]
        } else {
            [f64::NAN; 3]
        },
        orientation: (o.len() == 6).then(|| [o[0], o[1], o[2], o[3], o[4], o[5]]),
        pixel_spacing: (s.len() == 2).then(|| [s[0], s[1]]),
        bits: u16::try_from(int(obj, tags::BITS_ALLOCATED).unwrap_or(16)).unwrap_or(16),
        signed: int(obj, tags::PIXEL_REPRESENTATION) == Some(1),
        frames: u32::try_from(int(obj, tags::NUMBER_OF_FRAMES).unwrap_or(1)).unwrap_or(1),
    })
}

fn list_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).map_err(|e| IoError::io(&d, "cannot list", e))?;
        for entry in entries.flatten() {
            let p = entry.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
            if out.len() > MAX_FILES {
                return Err(IoError::unsupported(
                    dir,
                    format!("more than {MAX_FILES} files under this folder; point at one series"),
                ));
            }
        }
    }
    out.sort();
    Ok(out)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Reads the DICOM series in `dir` (and its subfolders): `series` picks a `SeriesInstanceUID`,
/// otherwise the series with the most slices is opened.
///
/// # Errors
/// [`IoError::BadFile`] for a folder without DICOM images, an unknown series UID, or an
/// inconsistent series; [`IoError::Unsupported`] for colour or multi-frame images or pixel data
/// dicom-rs cannot decode; [`IoError::TooLarge`] before allocating.
pub fn read_dicom_series(
    dir: &Path,
    series: Option<&str>,
    limits: &Limits,
    control: &Control,
) -> Result<LoadedVolume> {
    let files = list_files(dir)?;
    let mut slices = Vec::new();
    // Files with the DICOM magic that do not parse: skipped with a note, like files that are not
    // DICOM images, so one damaged file does not cost the whole folder.
    let mut corrupt = Vec::new();
    for p in &files {
        match slice_info(p) {
            Ok(Some(s)) => slices.push(s),
            Ok(None) => {}
            Err(e) => corrupt.push(e),
        }
    }
    let skipped = files.len() - slices.len() - corrupt.len();
    if slices.is_empty() {
        let why = match corrupt.first() {
            Some(e) => format!(
                "; {} of them are corrupt DICOM files, the first {e}",
                corrupt.len()
            ),
            None => String::new(),
        };
        return Err(IoError::bad_file(
            dir,
            format!(
                "no readable DICOM images among the {} files of this folder{why}",
                files.len()
            ),
        ));
    }
    let mut by_series: BTreeMap<String, Vec<SliceInfo>> = BTreeMap::new();
    for s in slices {
        by_series.entry(s.series.clone()).or_default().push(s);
    }
    let mut notes = Vec::new();
    if skipped > 0 {
        notes.push(format!(
            "{skipped} files that are not DICOM images were skipped"
        ));
    }
    if !corrupt.is_empty() {
        notes.push(skipped_note("corrupt DICOM files", &corrupt));
    }
    let chosen = match series {
        Some(uid) => uid.to_owned(),
        None => by_series
            .iter()
            .max_by_key(|(_, v)| v.len())
            .map(|(k, _)| k.clone())
            .unwrap_or_default(),
    };
    if by_series.len() > 1 {
        let list: Vec<String> = by_series
            .iter()
            .map(|(uid, v)| format!("{uid} ({} slices, '{}')", v.len(), v[0].description))
            .collect();
        notes.push(format!(
            "{} series in the folder: {}; opened {chosen}",
            by_series.len(),
            list.join(", ")
        ));
    }
    let mut slices = by_series.remove(&chosen).ok_or_else(|| {
        IoError::bad_file(
            dir,
            format!(
                "no series {chosen} here; the folder has {}",
                by_series.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
        )
    })?;

    let first = slices[0].clone();
    for s in &slices {
        let name = s
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if (s.rows, s.columns) != (first.rows, first.columns) {
            return Err(IoError::bad_file(
                dir,
                format!(
                    "inconsistent series: {name} is {}x{} but others are {}x{}",
                    s.columns, s.rows, first.columns, first.rows
                ),
            ));
        }
        if differs(
            s.orientation.as_ref().map(|v| &v[..]),
            first.orientation.as_ref().map(|v| &v[..]),
        ) || differs(
            s.pixel_spacing.as_ref().map(|v| &v[..]),
            first.pixel_spacing.as_ref().map(|v| &v[..]),
        ) {
            return Err(IoError::bad_file(
                dir,
                format!("inconsistent series: {name} differs in orientation or pixel spacing"),
            ));
        }
        if s.frames != 1 {
            return Err(IoError::unsupported(
                dir,
                format!("multi-frame DICOM ({name} has {} frames)", s.frames),
            ));
        }
        if s.position.iter().any(|x| !x.is_finite()) && slices.len() > 1 {
            return Err(IoError::bad_file(
                dir,
                format!("{name} has no ImagePositionPatient"),
            ));
        }
    }
    let o = first.orientation.unwrap_or_else(|| {
        notes.push("no ImageOrientationPatient: assumed axial (1,0,0,0,1,0)".to_owned());
        [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    });
    let pixel_spacing = first.pixel_spacing.unwrap_or_else(|| {
        notes.push("no PixelSpacing: assumed 1 mm".to_owned());
        [1.0, 1.0]
    });
    let (row_dir, col_dir) = ([o[0], o[1], o[2]], [o[3], o[4], o[5]]);
    let normal = cross(row_dir, col_dir);
    slices.sort_by(|a, b| dot(a.position, normal).total_cmp(&dot(b.position, normal)));
    let depth: Vec<f64> = slices.iter().map(|s| dot(s.position, normal)).collect();
    if let Some(k) = depth.windows(2).position(|w| (w[1] - w[0]).abs() < 1e-6) {
        return Err(IoError::bad_file(
            dir,
            format!(
                "inconsistent series: two slices at position {:.3} mm along the normal",
                depth[k]
            ),
        ));
    }
    let dtype = match (first.bits, first.signed) {
        (8, false) => DataType::U8,
        (8, true) => DataType::I8,
        (16, false) => DataType::U16,
        (16, true) => DataType::I16,
        (32, false) => DataType::U32,
        (32, true) => DataType::I32,
        (b, _) => {
            return Err(IoError::unsupported(
                dir,
                format!("DICOM BitsAllocated {b}"),
            ));
        }
    };
    let (n1, n2) = (first.columns as usize, first.rows as usize);
    let count = header_dims(dir, [n1, n2, slices.len()])?.len();
    let mut data = limits
        .alloc("volume", count, 0.0_f32)
        .map_err(|e| IoError::from_core_in_file(dir, e))?;
    let per_slice = n1 * n2;
    control.report(0.0);
    // Slices whose pixel data fail are skipped with a note, as corrupt headers are; only when
    // none decodes is the series an error (then the first slice's: an unsupported transfer
    // syntax, say, fails them all).
    let mut failed = Vec::new();
    let mut good = Vec::with_capacity(slices.len());
    for (k, (s, out)) in slices
        .iter()
        .zip(data.chunks_exact_mut(per_slice))
        .enumerate()
    {
        match decode_slice(s, per_slice) {
            Ok(values) => {
                out.copy_from_slice(&values);
                good.push(true);
            }
            Err(e) => {
                failed.push(e);
                good.push(false);
            }
        }
        control.report((k + 1) as f32 / slices.len() as f32);
        if control.is_cancelled() {
            return Err(IoError::Cancelled {
                path: dir.to_owned(),
            });
        }
    }
    if !failed.is_empty() {
        if failed.len() == slices.len() {
            return Err(failed.swap_remove(0));
        }
        notes.push(skipped_note(
            "slices whose pixel data do not decode",
            &failed,
        ));
        // Close the ranks: the good slices' samples move down over the failed ones, in order.
        let mut kept = 0;
        for (k, &ok) in good.iter().enumerate() {
            if ok {
                data.copy_within(k * per_slice..(k + 1) * per_slice, kept * per_slice);
                kept += 1;
            }
        }
        data.truncate(kept * per_slice);
        let mut flags = good.iter();
        slices.retain(|_| flags.next().copied().unwrap_or(false));
    }

    let depth: Vec<f64> = slices.iter().map(|s| dot(s.position, normal)).collect();
    let steps: Vec<f64> = depth.windows(2).map(|w| w[1] - w[0]).collect();
    let step = if steps.is_empty() {
        notes.push("a single slice: slice spacing set to 1 mm".to_owned());
        1.0
    } else {
        let mut sorted = steps.clone();
        sorted.sort_by(f64::total_cmp);
        // The smallest step is the true spacing when slices are missing (gaps are multiples).
        let median = sorted[sorted.len() / 2];
        let base = sorted[0];
        let missing: usize = steps
            .iter()
            .map(|s| {
                let k = (s / base).round() as usize;
                k.saturating_sub(1)
            })
            .sum();
        if missing > 0 {
            notes.push(format!(
                "about {missing} slices missing: steps from {base:.3} to {:.3} mm; the volume uses {base:.3} mm, so parts beyond a gap are misplaced",
                sorted[sorted.len() - 1]
            ));
            base
        } else {
            if sorted[sorted.len() - 1] - sorted[0] > UNEVEN_FRACTION * median {
                notes.push(format!(
                    "uneven slice spacing: steps from {:.3} to {:.3} mm; using the median {median:.3} mm",
                    sorted[0],
                    sorted[sorted.len() - 1]
                ));
            }
            median
        }
    };
    let dims = header_dims(dir, [n1, n2, slices.len()])?;
    let spacing = header_spacing([pixel_spacing[1], pixel_spacing[0], step], &mut notes);
    let d = spacing.mm();
    let origin = if slices[0].position.iter().all(|x| x.is_finite()) {
        slices[0].position
    } else {
        [0.0; 3]
    };
    let m = affine_from(
        [
            row_dir.map(|x| x * d[0]),
            col_dir.map(|x| x * d[1]),
            normal.map(|x| x * d[2]),
        ],
        origin,
    );
    let volume = make_volume(dir, dims, spacing, data)?;
    Ok(LoadedVolume {
        volume,
        format: "DICOM",
        source_dtype: dtype,
        orientation: Some(ras_from_lps(m)),
        notes,
    })
}

/// One slice's pixel values after the modality LUT (HU for CT), `per_slice` of them.
fn decode_slice(s: &SliceInfo, per_slice: usize) -> Result<Vec<f32>> {
    crate::dicom_check::check(&s.path, None)
        .map_err(|e| IoError::bad_file(&s.path, format!("DICOM: {e}")))?;
    let obj = OpenFileOptions::new()
        .open_file(&s.path)
        .map_err(|e| IoError::bad_file(&s.path, format!("DICOM: {}", one_line(&e))))?;
    // dicom-pixeldata (0.10) maps 8- and 16-bit samples through a table of 2^BitsStored entries
    // and asserts 1 <= BitsStored <= 32 (a panic, found by the fuzzer); DICOM wants at most
    // BitsAllocated. Read as it reads them (`uint16`), so a damaged value never reaches it.
    let bits = |tag| {
        obj.element_opt(tag)
            .ok()
            .flatten()
            .and_then(|e| e.uint16().ok())
    };
    if let (Some(stored), Some(allocated)) = (bits(tags::BITS_STORED), bits(tags::BITS_ALLOCATED))
        && (stored == 0 || stored > allocated.min(32))
    {
        return Err(IoError::bad_file(
            &s.path,
            format!("DICOM BitsStored {stored} is not 1 to BitsAllocated ({allocated})"),
        ));
    }
    let decoded = obj.decode_pixel_data().map_err(|e| {
        IoError::unsupported(&s.path, format!("DICOM pixel data: {}", one_line(&e)))
    })?;
    if decoded.samples_per_pixel() != 1 {
        return Err(IoError::unsupported(&s.path, "colour DICOM images"));
    }
    let values: Vec<f32> = decoded
        .to_vec::<f32>()
        .map_err(|e| IoError::bad_file(&s.path, format!("DICOM pixel data: {}", one_line(&e))))?;
    if values.len() != per_slice {
        return Err(IoError::bad_file(
            &s.path,
            format!("{} pixels, the series needs {per_slice}", values.len()),
        ));
    }
    Ok(values)
}

/// The note for files skipped with errors: how many, and the first few errors (each names its
/// file), on one line.
fn skipped_note(what: &str, errors: &[IoError]) -> String {
    const SHOWN: usize = 3;
    let mut list: Vec<String> = errors.iter().take(SHOWN).map(ToString::to_string).collect();
    if errors.len() > SHOWN {
        list.push(format!("and {} more", errors.len() - SHOWN));
    }
    format!("{what} skipped ({}): {}", errors.len(), list.join("; "))
}

/// Reads the series that the DICOM file `path` belongs to, from the folder that holds it.
///
/// # Errors
/// [`IoError::BadFile`] when `path` is not a readable DICOM image; else as
/// [`read_dicom_series`].
pub fn read_dicom_file_series(
    path: &Path,
    limits: &Limits,
    control: &Control,
) -> Result<LoadedVolume> {
    let info = slice_info(path)?.ok_or_else(|| IoError::bad_file(path, "not a DICOM image"))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut loaded = read_dicom_series(dir, Some(&info.series), limits, control)?;
    loaded.notes.insert(
        0,
        format!(
            "opened the whole series {} from the folder of this file",
            info.series
        ),
    );
    Ok(loaded)
}

/// Whether two optional header vectors disagree (beyond the decimal-string rounding of DICOM).
fn differs(a: Option<&[f64]>, b: Option<&[f64]>) -> bool {
    match (a, b) {
        (None, None) => false,
        (Some(a), Some(b)) => {
            a.len() != b.len()
                || a.iter()
                    .zip(b)
                    .any(|(x, y)| (x - y).abs() > 1e-4 * (1.0 + y.abs()))
        }
        _ => true,
    }
}

/// dicom-rs errors can span lines (they chain causes); the crate's messages are one line.
fn one_line(e: &dyn std::fmt::Display) -> String {
    e.to_string()
        .lines()
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(": ")
}
