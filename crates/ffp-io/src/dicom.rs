//! DICOM series from a folder, through dicom-rs (`dicom-object` to parse, `dicom-pixeldata` to
//! decode the pixel data and apply the modality LUT, i.e. `RescaleSlope`/`RescaleIntercept` to
//! Hounsfield units): native and deflated transfer syntaxes, RLE, JPEG baseline, extended and
//! lossless (`jpeg-decoder`), JPEG-LS lossless and near-lossless (CharLS), JPEG 2000 lossless
//! and lossy (`openjp2`). The notes name the transfer syntaxes read.
//!
//! Slices are grouped by `SeriesInstanceUID`; the series asked for, else the one with most
//! slices, is opened and the others are listed in the notes. A multi-frame file (enhanced CT and
//! MR) gives one slice per frame, placed by its own `ImagePositionPatient` from the
//! `PerFrameFunctionalGroupsSequence` (`PlanePositionSequence`), with the orientation and pixel
//! spacing of its per-frame or shared functional groups (`PlaneOrientationSequence`,
//! `PixelMeasuresSequence`) and its own rescale (`PixelValueTransformationSequence`). Slices are
//! sorted by the projection of `ImagePositionPatient` on the slice normal (the cross product of
//! the two `ImageOrientationPatient` directions), and the slice spacing comes from those
//! positions, never from `SliceThickness`. Uneven steps and gaps are resampled onto an even grid
//! by linear interpolation along the normal, and a gap too wide for that is an error
//! (`dicom_spacing`); slices of different sizes, orientations or pixel spacings, and two slices
//! at one position, are errors.
//!
//! Damaged files are skipped with a note naming each, as files that are not DICOM are: a file
//! with the `DICM` magic whose header does not parse, and a slice whose pixel data do not decode
//! (the gap it leaves is then reported like any missing slice). The folder fails only when no
//! readable slice remains. A file declaring a value longer than the rest of the file is such a
//! damaged file, found before dicom-rs opens it (`dicom_check`): dicom-rs allocates each value by
//! its declared length before reading it. Before a frame is decoded, its compressed stream's own
//! header must declare the image the DICOM header does (`dicom_frames`), and native pixel data
//! must hold every declared frame.
//!
//! Axes: `i1` is the column (along a row, the first orientation vector), `i2` the row, `i3` the
//! slice, so `d1` is the second `PixelSpacing` value and `d2` the first.

use ffp_core::{Control, Limits};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dicom_dictionary_std::tags;
use dicom_encoding::transfer_syntax::TransferSyntaxIndex;
use dicom_object::{DefaultDicomObject, InMemDicomObject, OpenFileOptions};
use dicom_pixeldata::PixelDecoder;
use dicom_transfer_syntax_registry::TransferSyntaxRegistry;

use crate::dicom_frames::{FrameError, FrameShape, check_frame};
use crate::dicom_spacing;

use crate::read::{
    LoadedVolume, affine_from, header_dims, header_spacing, make_volume, ras_from_lps,
};
use crate::sample::DataType;
use crate::{IoError, Result};

/// The most files a folder may hold before the reader refuses to scan it.
const MAX_FILES: usize = 100_000;

#[derive(Debug, Clone)]
struct SliceInfo {
    path: PathBuf,
    series: String,
    description: String,
    /// `Modality` (CT, MR, PT, ...), empty when absent.
    modality: String,
    rows: u32,
    columns: u32,
    position: [f64; 3],
    orientation: Option<[f64; 6]>,
    pixel_spacing: Option<[f64; 2]>,
    bits: u16,
    signed: bool,
    samples: u16,
    /// The frame of its file this slice is (0 for single-frame files).
    frame: u32,
    /// The frames its file holds.
    frames: u32,
    /// The file's transfer syntax UID.
    transfer_syntax: String,
    /// What the user should know about the file (on its first slice only).
    note: Option<String>,
}

fn text(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<String> {
    let e = obj.element_opt(tag).ok().flatten()?;
    Some(e.to_str().ok()?.trim().trim_end_matches('\0').to_owned())
}

fn floats(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<Vec<f64>> {
    obj.element_opt(tag).ok().flatten()?.to_multi_float64().ok()
}

fn int(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<i64> {
    obj.element_opt(tag).ok().flatten()?.to_int::<i64>().ok()
}

/// An attribute of a functional group macro: `tag` inside the first item of the sequence `seq`
/// of the frame's own functional groups, else of the shared ones.
fn group_floats(
    groups: [Option<&InMemDicomObject>; 2],
    seq: dicom_object::Tag,
    tag: dicom_object::Tag,
) -> Option<Vec<f64>> {
    groups
        .into_iter()
        .flatten()
        .find_map(|g| floats(g.get(seq)?.items()?.first()?, tag))
}

fn first_item(obj: &InMemDicomObject, seq: dicom_object::Tag) -> Option<&InMemDicomObject> {
    obj.get(seq)?.items()?.first()
}

fn vec3(v: &[f64]) -> Option<[f64; 3]> {
    (v.len() == 3).then(|| [v[0], v[1], v[2]])
}

/// True when the file starts with the DICOM preamble and `DICM` magic.
fn has_dicm_magic(path: &Path) -> bool {
    let mut head = [0u8; 132];
    std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
        .is_ok()
        && &head[128..] == b"DICM"
}

/// Reads the header of one file (up to the pixel data): its slices, one per frame. Files without
/// the DICOM magic, and DICOM files that are not images (DICOMDIR, reports), give no slices:
/// folders hold them beside the slices. A file with the magic that does not parse, or whose
/// frames cannot be placed, is an error: a series read skips it with a note naming it (so a
/// damaged slice never drops out silently), and opening that one file fails.
fn slice_info(path: &Path) -> Result<Vec<SliceInfo>> {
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
        Err(_) => return Ok(Vec::new()),
    };
    image_info(path, &obj)
}

/// The slices of an image file, one per frame: a multi-frame file's frames each at the position
/// of its per-frame functional groups.
fn image_info(path: &Path, obj: &DefaultDicomObject) -> Result<Vec<SliceInfo>> {
    let (Some(rows), Some(columns)) = (
        int(obj, tags::ROWS).and_then(|v| u32::try_from(v).ok()),
        int(obj, tags::COLUMNS).and_then(|v| u32::try_from(v).ok()),
    ) else {
        return Ok(Vec::new());
    };
    let frames = match int(obj, tags::NUMBER_OF_FRAMES).unwrap_or(1) {
        n @ 1..=0xFFFF_FFFF => n as u32,
        n => {
            return Err(IoError::bad_file(
                path,
                format!("corrupt DICOM file: NumberOfFrames {n}"),
            ));
        }
    };
    let uid = obj.meta().transfer_syntax();
    let base = SliceInfo {
        path: path.to_owned(),
        series: text(obj, tags::SERIES_INSTANCE_UID).unwrap_or_default(),
        description: text(obj, tags::SERIES_DESCRIPTION).unwrap_or_default(),
        modality: text(obj, tags::MODALITY).unwrap_or_default(),
        rows,
        columns,
        position: floats(obj, tags::IMAGE_POSITION_PATIENT)
            .as_deref()
            .and_then(vec3)
            .unwrap_or([f64::NAN; 3]),
        orientation: floats(obj, tags::IMAGE_ORIENTATION_PATIENT)
            .filter(|o| o.len() == 6)
            .map(|o| [o[0], o[1], o[2], o[3], o[4], o[5]]),
        pixel_spacing: floats(obj, tags::PIXEL_SPACING)
            .filter(|s| s.len() == 2)
            .map(|s| [s[0], s[1]]),
        bits: u16::try_from(int(obj, tags::BITS_ALLOCATED).unwrap_or(16)).unwrap_or(16),
        signed: int(obj, tags::PIXEL_REPRESENTATION) == Some(1),
        samples: u16::try_from(int(obj, tags::SAMPLES_PER_PIXEL).unwrap_or(1)).unwrap_or(0),
        frame: 0,
        frames,
        transfer_syntax: uid
            .trim_end_matches(|c: char| c == '\0' || c.is_whitespace())
            .to_owned(),
        note: None,
    };
    let per_frame = obj
        .get(tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE)
        .and_then(|e| e.items());
    let Some(per_frame) = per_frame else {
        if frames == 1 {
            return Ok(vec![base]);
        }
        return Err(IoError::unsupported(
            path,
            format!(
                "multi-frame DICOM with {frames} frames but no per-frame positions \
                 (PerFrameFunctionalGroupsSequence)"
            ),
        ));
    };
    // Checked before one slice per frame is made: a header may declare 2^32 - 1 frames. More
    // groups than frames happen in files cut down from larger ones (pydicom's `liver_1frame`
    // keeps the 3 groups of its 3 frames): the first ones describe the frames kept.
    if per_frame.len() < frames as usize {
        return Err(IoError::bad_file(
            path,
            format!(
                "corrupt DICOM file: NumberOfFrames {frames}, but {} per-frame functional groups",
                per_frame.len()
            ),
        ));
    }
    let note = (per_frame.len() > frames as usize).then(|| {
        format!(
            "{}: {} per-frame functional groups for {frames} frames; the first {frames} used",
            file_name(path),
            per_frame.len()
        )
    });
    let shared = first_item(obj, tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE);
    let mut out = Vec::with_capacity(frames as usize);
    for (k, group) in per_frame.iter().take(frames as usize).enumerate() {
        let groups = [Some(group), shared];
        let position = group_floats(
            groups,
            tags::PLANE_POSITION_SEQUENCE,
            tags::IMAGE_POSITION_PATIENT,
        )
        .as_deref()
        .and_then(vec3)
        .ok_or_else(|| {
            IoError::bad_file(
                path,
                format!(
                    "corrupt DICOM file: frame {} has no ImagePositionPatient",
                    k + 1
                ),
            )
        })?;
        let orientation = group_floats(
            groups,
            tags::PLANE_ORIENTATION_SEQUENCE,
            tags::IMAGE_ORIENTATION_PATIENT,
        )
        .filter(|o| o.len() == 6)
        .map(|o| [o[0], o[1], o[2], o[3], o[4], o[5]])
        .or(base.orientation);
        let pixel_spacing =
            group_floats(groups, tags::PIXEL_MEASURES_SEQUENCE, tags::PIXEL_SPACING)
                .filter(|s| s.len() == 2)
                .map(|s| [s[0], s[1]])
                .or(base.pixel_spacing);
        out.push(SliceInfo {
            position,
            orientation,
            pixel_spacing,
            frame: k as u32,
            note: if k == 0 { note.clone() } else { None },
            ..base.clone()
        });
    }
    Ok(out)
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
/// [`IoError::BadFile`] for a folder without DICOM images, an unknown series UID, an
/// inconsistent series, or a gap between slices too wide to interpolate across;
/// [`IoError::Unsupported`] for colour images or pixel data dicom-rs cannot decode;
/// [`IoError::TooLarge`] before allocating.
pub fn read_dicom_series(
    dir: &Path,
    series: Option<&str>,
    limits: &Limits,
    control: &Control,
) -> Result<LoadedVolume> {
    let files = list_files(dir)?;
    let mut slices = Vec::new();
    // Files with the DICOM magic that do not parse, or whose frames cannot be placed: skipped
    // with a note, like files that are not DICOM images, so one damaged file does not cost the
    // whole folder.
    let mut corrupt = Vec::new();
    let mut images = 0;
    for p in &files {
        match slice_info(p) {
            Ok(s) if s.is_empty() => {}
            Ok(s) => {
                images += 1;
                slices.extend(s);
            }
            Err(e) => corrupt.push(e),
        }
    }
    let skipped = files.len() - images - corrupt.len();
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
        let name = file_name(&s.path);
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
        if (s.bits, s.signed, s.samples) != (first.bits, first.signed, first.samples) {
            return Err(IoError::bad_file(
                dir,
                format!("inconsistent series: {name} differs in its sample type"),
            ));
        }
        if s.position.iter().any(|x| !x.is_finite()) && slices.len() > 1 {
            return Err(IoError::bad_file(
                dir,
                format!("{name} has no ImagePositionPatient"),
            ));
        }
    }
    if first.samples != 1 {
        return Err(IoError::unsupported(
            dir,
            format!("colour DICOM images ({} samples per pixel)", first.samples),
        ));
    }
    notes.extend(slices.iter().filter_map(|s| s.note.clone()));
    notes.extend(multi_frame_note(&slices));
    notes.push(transfer_syntax_note(&slices));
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
    let mut open = None;
    for (k, (s, out)) in slices
        .iter()
        .zip(data.chunks_exact_mut(per_slice))
        .enumerate()
    {
        match decode_slice(s, per_slice, &mut open) {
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
    drop(open);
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
    let grid = dicom_spacing::plan(&depth).map_err(|e| IoError::bad_file(dir, e))?;
    notes.extend(grid.note);
    let n3 = grid.resample.unwrap_or(slices.len());
    let dims = header_dims(dir, [n1, n2, n3])?;
    if grid.resample.is_some() {
        let mut even = limits
            .alloc("resampled volume", dims.len(), 0.0_f32)
            .map_err(|e| IoError::from_core_in_file(dir, e))?;
        let interpolated =
            dicom_spacing::resample(&data, &depth, per_slice, grid.step_mm, &mut even);
        notes.push(format!(
            "{interpolated} of the {n3} slices are interpolated, {} are slices of the file",
            n3 - interpolated
        ));
        data = even;
    }
    let spacing = header_spacing(
        [pixel_spacing[1], pixel_spacing[0], grid.step_mm],
        &mut notes,
    );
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
        modality: Some(slices[0].modality.clone()).filter(|m| !m.is_empty()),
        notes,
    })
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The note for the multi-frame files of a series, if any: which, and how many frames each.
fn multi_frame_note(slices: &[SliceInfo]) -> Option<String> {
    let mut files: Vec<(&Path, u32)> = slices
        .iter()
        .filter(|s| s.frames > 1)
        .map(|s| (s.path.as_path(), s.frames))
        .collect();
    files.dedup();
    if files.is_empty() {
        return None;
    }
    let list: Vec<String> = files
        .iter()
        .take(3)
        .map(|(p, n)| format!("{} ({n} frames)", file_name(p)))
        .collect();
    let more = if files.len() > 3 {
        format!(" and {} more", files.len() - 3)
    } else {
        String::new()
    };
    Some(format!(
        "multi-frame: {}{more}, each frame placed by its own position \
         (PerFrameFunctionalGroupsSequence)",
        list.join(", ")
    ))
}

/// The note naming the transfer syntaxes (so the codecs) of a series' slices.
fn transfer_syntax_note(slices: &[SliceInfo]) -> String {
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for s in slices {
        *counts.entry(s.transfer_syntax.as_str()).or_default() += 1;
    }
    let name = ts_name;
    if counts.len() == 1 {
        let uid = counts.keys().next().copied().unwrap_or_default();
        return format!("transfer syntax {}", name(uid));
    }
    let list: Vec<String> = counts
        .iter()
        .map(|(uid, n)| format!("{} for {n} slices", name(uid)))
        .collect();
    format!("transfer syntaxes {}", list.join(", "))
}

/// A transfer syntax's name and UID, e.g. `JPEG-LS Lossless Image Compression
/// (1.2.840.10008.1.2.4.80)`.
fn ts_name(uid: &str) -> String {
    match TransferSyntaxRegistry.get(uid) {
        Some(ts) => format!("{} ({uid})", ts.name()),
        None => format!("an unknown transfer syntax ({uid})"),
    }
}

/// One slice's pixel values after the modality LUT (HU for CT), `per_slice` of them. `open`
/// keeps the last file opened, so the frames of a multi-frame file are read from one parse.
fn decode_slice(
    s: &SliceInfo,
    per_slice: usize,
    open: &mut Option<(PathBuf, DefaultDicomObject)>,
) -> Result<Vec<f32>> {
    if open.as_ref().is_none_or(|(p, _)| p != &s.path) {
        *open = None;
        crate::dicom_check::check(&s.path, None)
            .map_err(|e| IoError::bad_file(&s.path, format!("DICOM: {e}")))?;
        let obj = OpenFileOptions::new()
            .open_file(&s.path)
            .map_err(|e| IoError::bad_file(&s.path, format!("DICOM: {}", one_line(&e))))?;
        *open = Some((s.path.clone(), obj));
    }
    let Some((_, obj)) = open.as_ref() else {
        return Err(IoError::bad_file(&s.path, "DICOM: not opened"));
    };
    let frame = if s.frames > 1 {
        format!(" of frame {}", s.frame + 1)
    } else {
        String::new()
    };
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
    let shape = FrameShape {
        rows: s.rows,
        columns: s.columns,
        samples: s.samples,
        bits_allocated: s.bits,
        frames: s.frames,
    };
    let ts = ts_name(&s.transfer_syntax);
    // Unknown transfer syntaxes, and those this build has no decoder for, before any decoding:
    // a decoder's failure is then the file's fault.
    if TransferSyntaxRegistry
        .get(&s.transfer_syntax)
        .is_none_or(|t| !t.can_decode_all())
    {
        let jpeg_ls = matches!(
            s.transfer_syntax.as_str(),
            "1.2.840.10008.1.2.4.80" | "1.2.840.10008.1.2.4.81"
        );
        let hint = if jpeg_ls {
            " (JPEG-LS is the opt-in feature dicom-jpegls: build ffp with --features \
             dicom-jpegls, which needs cmake and g++ for CharLS)"
        } else {
            ""
        };
        return Err(IoError::unsupported(
            &s.path,
            format!("DICOM pixel data in {ts}: no decoder for it in this build{hint}"),
        ));
    }
    check_frame(obj, s.frame, &shape).map_err(|e| match e {
        FrameError::Bad(e) => IoError::bad_file(&s.path, format!("DICOM pixel data{frame}: {e}")),
        FrameError::Unsupported(e) => {
            IoError::unsupported(&s.path, format!("DICOM pixel data{frame}: {e}"))
        }
    })?;
    let decoded = obj.decode_pixel_data_frame(s.frame).map_err(|e| {
        IoError::bad_file(
            &s.path,
            format!("DICOM pixel data{frame} in {ts}: {}", one_line(&e)),
        )
    })?;
    if decoded.samples_per_pixel() != 1 {
        return Err(IoError::unsupported(&s.path, "colour DICOM images"));
    }
    let values: Vec<f32> = decoded.to_vec::<f32>().map_err(|e| {
        IoError::bad_file(
            &s.path,
            format!("DICOM pixel data{frame}: {}", one_line(&e)),
        )
    })?;
    if values.len() != per_slice {
        return Err(IoError::bad_file(
            &s.path,
            format!(
                "{} pixels{frame}, the series needs {per_slice}",
                values.len()
            ),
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
    let info = slice_info(path)?
        .into_iter()
        .next()
        .ok_or_else(|| IoError::bad_file(path, "not a DICOM image"))?;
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

/// dicom-rs errors can span lines and keep their causes in `source()`; the crate's messages are
/// one line with every cause.
fn one_line(e: &dyn std::error::Error) -> String {
    let mut parts = vec![e.to_string()];
    let mut cause = e.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !parts.iter().any(|p| p.contains(&text)) {
            parts.push(text);
        }
        cause = c.source();
    }
    parts
        .join(": ")
        .lines()
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(": ")
}
