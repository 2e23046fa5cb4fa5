//! NIfTI-1 and NIfTI-2 reader: `.nii`, `.nii.gz`, and `.hdr` + `.img` pairs.
//!
//! Written by hand from `nifti1.h` / `nifti2.h` (the `nifti` crate reads NIfTI-1 only and loads all
//! data before any memory check). The header is parsed and checked first; the memory for the
//! samples is checked before it is allocated, and the samples are streamed through the one decoder
//! in `sample.rs` with progress.

use ffp_core::Control;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use crate::file::lower_name;
use crate::inflate::{self, Format, Inflate, check_before_inflating};
use crate::read::{
    LoadedVolume, file_len, header_dims, header_spacing, make_volume, open, precision_note,
    read_up_to,
};
use crate::sample::{DataType, Decode, Endian, read_samples, skip};
use crate::{IoError, Result};

/// The fields of a NIfTI-1 or -2 header that the reader uses, widened to 64 bits.
#[derive(Debug, Clone, PartialEq)]
pub struct NiftiHeader {
    /// 1 or 2.
    pub version: u8,
    /// Byte order of the file.
    pub endian: Endian,
    /// `dim[0..8]`.
    pub dim: [i64; 8],
    /// `datatype` code.
    pub datatype: i16,
    /// `bitpix`.
    pub bitpix: i16,
    /// `pixdim[0..8]` (`pixdim[0]` is qfac).
    pub pixdim: [f64; 8],
    /// Byte offset of the data in the data file.
    pub vox_offset: f64,
    /// `scl_slope`.
    pub scl_slope: f64,
    /// `scl_inter`.
    pub scl_inter: f64,
    /// `xyzt_units`.
    pub xyzt_units: i32,
    /// `qform_code`.
    pub qform_code: i32,
    /// `sform_code`.
    pub sform_code: i32,
    /// `quatern_b, c, d`.
    pub quatern: [f64; 3],
    /// `qoffset_x, y, z`.
    pub qoffset: [f64; 3],
    /// `srow_x, srow_y, srow_z`.
    pub srow: [[f64; 4]; 3],
    /// True for a `.hdr`/`.img` pair (magic `ni1` / `ni2`), false for single-file.
    pub pair: bool,
}

struct Fields<'a> {
    b: &'a [u8],
    endian: Endian,
}

impl Fields<'_> {
    fn arr<const N: usize>(&self, at: usize) -> [u8; N] {
        let mut a = [0u8; N];
        a.copy_from_slice(&self.b[at..at + N]);
        if self.endian == Endian::Big {
            a.reverse();
        }
        a
    }
    fn i16(&self, at: usize) -> i16 {
        i16::from_le_bytes(self.arr(at))
    }
    fn i32(&self, at: usize) -> i32 {
        i32::from_le_bytes(self.arr(at))
    }
    fn i64(&self, at: usize) -> i64 {
        i64::from_le_bytes(self.arr(at))
    }
    fn f32(&self, at: usize) -> f64 {
        f64::from(f32::from_le_bytes(self.arr(at)))
    }
    fn f64(&self, at: usize) -> f64 {
        f64::from_le_bytes(self.arr(at))
    }
}

/// Parses a NIfTI-1 (348 bytes) or NIfTI-2 (540 bytes) header from the start of `b`.
///
/// # Errors
/// [`IoError::BadFile`] for a wrong size field or magic, or a header cut short;
/// [`IoError::Unsupported`] for Analyze 7.5 headers (no NIfTI magic).
pub fn parse_header(path: &Path, b: &[u8]) -> Result<NiftiHeader> {
    let bad = |m: &str| IoError::bad_file(path, m.to_owned());
    let first = b
        .get(..4)
        .ok_or_else(|| bad("too short for a NIfTI header"))?;
    let first = [first[0], first[1], first[2], first[3]];
    let (version, endian) = match (i32::from_le_bytes(first), i32::from_be_bytes(first)) {
        (348, _) => (1, Endian::Little),
        (_, 348) => (1, Endian::Big),
        (540, _) => (2, Endian::Little),
        (_, 540) => (2, Endian::Big),
        _ => return Err(bad("not a NIfTI file (wrong header size field)")),
    };
    let len = if version == 1 { 348 } else { 540 };
    if b.len() < len {
        return Err(bad(&format!(
            "truncated: the NIfTI-{version} header needs {len} bytes, the file has {}",
            b.len()
        )));
    }
    let f = Fields { b, endian };
    if version == 1 {
        let magic = &b[344..348];
        let pair = match magic {
            b"n+1\0" => false,
            b"ni1\0" => true,
            b"\0\0\0\0" => {
                return Err(IoError::unsupported(
                    path,
                    "Analyze 7.5 header without NIfTI magic (convert it to NIfTI)",
                ));
            }
            _ => return Err(bad("not a NIfTI-1 file (wrong magic)")),
        };
        Ok(NiftiHeader {
            version,
            endian,
            dim: std::array::from_fn(|k| i64::from(f.i16(40 + 2 * k))),
            datatype: f.i16(70),
            bitpix: f.i16(72),
            pixdim: std::array::from_fn(|k| f.f32(76 + 4 * k)),
            vox_offset: f.f32(108),
            scl_slope: f.f32(112),
            scl_inter: f.f32(116),
            xyzt_units: i32::from(b[123]),
            qform_code: i32::from(f.i16(252)),
            sform_code: i32::from(f.i16(254)),
            quatern: [f.f32(256), f.f32(260), f.f32(264)],
            qoffset: [f.f32(268), f.f32(272), f.f32(276)],
            srow: std::array::from_fn(|r| std::array::from_fn(|c| f.f32(280 + 16 * r + 4 * c))),
            pair,
        })
    } else {
        let pair = match &b[4..12] {
            b"n+2\0\r\n\x1a\n" => false,
            b"ni2\0\r\n\x1a\n" => true,
            _ => return Err(bad("not a NIfTI-2 file (wrong magic)")),
        };
        Ok(NiftiHeader {
            version,
            endian,
            dim: std::array::from_fn(|k| f.i64(16 + 8 * k)),
            datatype: f.i16(12),
            bitpix: f.i16(14),
            pixdim: std::array::from_fn(|k| f.f64(104 + 8 * k)),
            vox_offset: f.i64(168) as f64,
            scl_slope: f.f64(176),
            scl_inter: f.f64(184),
            xyzt_units: f.i32(500),
            qform_code: f.i32(344),
            sform_code: f.i32(348),
            quatern: [f.f64(352), f.f64(360), f.f64(368)],
            qoffset: [f.f64(376), f.f64(384), f.f64(392)],
            srow: std::array::from_fn(|r| std::array::from_fn(|c| f.f64(400 + 32 * r + 8 * c))),
            pair,
        })
    }
}

/// The sample type of a NIfTI `datatype` code.
fn dtype_of(path: &Path, code: i16) -> Result<DataType> {
    Ok(match code {
        2 => DataType::U8,
        4 => DataType::I16,
        8 => DataType::I32,
        16 => DataType::F32,
        64 => DataType::F64,
        256 => DataType::I8,
        512 => DataType::U16,
        768 => DataType::U32,
        1024 => DataType::I64,
        1280 => DataType::U64,
        32 | 1792 | 2048 => {
            return Err(IoError::unsupported(
                path,
                format!("complex NIfTI data (datatype {code})"),
            ));
        }
        128 | 2304 => {
            return Err(IoError::unsupported(
                path,
                format!("RGB NIfTI data (datatype {code})"),
            ));
        }
        1536 => {
            return Err(IoError::unsupported(
                path,
                "128-bit float NIfTI data (datatype 1536)",
            ));
        }
        other => {
            return Err(IoError::bad_file(
                path,
                format!("unknown NIfTI datatype {other}"),
            ));
        }
    })
}

/// The quaternion form's `world_from_voxel` (nifti1.h, method 2), in the file's units.
fn qform_affine(h: &NiftiHeader) -> [[f64; 4]; 4] {
    let [b, c, d] = h.quatern;
    let a = (1.0 - (b * b + c * c + d * d)).max(0.0).sqrt();
    let r = [
        [
            a * a + b * b - c * c - d * d,
            2.0 * (b * c - a * d),
            2.0 * (b * d + a * c),
        ],
        [
            2.0 * (b * c + a * d),
            a * a + c * c - b * b - d * d,
            2.0 * (c * d - a * b),
        ],
        [
            2.0 * (b * d - a * c),
            2.0 * (c * d + a * b),
            a * a + d * d - c * c - b * b,
        ],
    ];
    let qfac = if h.pixdim[0] < 0.0 { -1.0 } else { 1.0 };
    let scale = [h.pixdim[1], h.pixdim[2], h.pixdim[3] * qfac];
    let mut m = [[0.0; 4]; 4];
    for row in 0..3 {
        for col in 0..3 {
            m[row][col] = r[row][col] * scale[col];
        }
        m[row][3] = h.qoffset[row];
    }
    m[3][3] = 1.0;
    m
}

fn xform_name(code: i32) -> &'static str {
    match code {
        1 => "scanner",
        2 => "aligned",
        3 => "Talairach",
        4 => "MNI-152",
        5 => "template",
        _ => "unknown",
    }
}

/// The data file of a `.hdr`/`.img` pair: the `.img` (or `.img.gz`) beside the header.
fn pair_data_file(path: &Path) -> Result<PathBuf> {
    let name = lower_name(path);
    let stem_len = if name.ends_with(".hdr.gz") {
        name.len() - 7
    } else if name.ends_with(".hdr") {
        name.len() - 4
    } else {
        return Err(IoError::bad_argument(
            path,
            "a NIfTI pair is opened by its .hdr file",
        ));
    };
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = &file_name[..stem_len];
    for ext in [".img", ".img.gz", ".IMG"] {
        let candidate = path.with_file_name(format!("{stem}{ext}"));
        if candidate.exists() {
            return Ok(candidate);
        }
    }
    Err(IoError::bad_file(
        path,
        format!("NIfTI pair: the data file {stem}.img is missing"),
    ))
}

fn is_gzip(path: &Path) -> Result<bool> {
    let mut magic = [0u8; 2];
    let n = read_up_to(path, &mut open(path)?, &mut magic)?;
    Ok(n == 2 && magic == [0x1f, 0x8b])
}

/// A NIfTI file's bytes: as stored, or inflated from gzip (detected by its magic, whatever the
/// name says).
enum Stream {
    Plain(BufReader<File>),
    Gzip(Inflate<BufReader<File>>),
}

impl Stream {
    fn open(path: &Path) -> Result<Self> {
        let f = open(path)?;
        Ok(if is_gzip(path)? {
            Self::Gzip(Inflate::new(Format::Gzip, f))
        } else {
            Self::Plain(f)
        })
    }

    fn compressed(&self) -> bool {
        matches!(self, Self::Gzip(_))
    }
}

impl Read for Stream {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        match self {
            Self::Plain(r) => r.read(buf),
            Self::Gzip(r) => r.read(buf),
        }
    }
}

/// Checks, before the samples are allocated, that the data file `data_path` can hold the
/// `declared` bytes its header describes (`detail` says how they add up): a plain file must be
/// that long, a gzip one must pass [`inflate::check_before_inflating`].
fn check_data_size(data_path: &Path, stream: &Stream, declared: u64, detail: &str) -> Result<()> {
    let len = file_len(data_path)?;
    if stream.compressed() {
        check_before_inflating(data_path, Format::Gzip, declared, detail, len, || {
            open(data_path)
        })
    } else if len < declared {
        Err(IoError::bad_file(
            data_path,
            format!("truncated: the file has {len} bytes, the header declares {declared}{detail}"),
        ))
    } else {
        Ok(())
    }
}

/// Reads a NIfTI-1 or NIfTI-2 volume. 4D (and higher) files open their first volume and say so in
/// the notes; `scl_slope`/`scl_inter` are applied; the orientation is the sform when its code is
/// set, else the qform, in mm.
pub(crate) fn read(
    path: &Path,
    opts: &crate::ReadOptions,
    control: &Control,
) -> Result<LoadedVolume> {
    let mut r = Stream::open(path)?;
    let mut head = vec![0u8; 540];
    let got = read_up_to(path, &mut r, &mut head[..348])?;
    let mut header_len = got;
    let size_field = [head[0], head[1], head[2], head[3]];
    if got == 348
        && (i32::from_le_bytes(size_field) == 540 || i32::from_be_bytes(size_field) == 540)
    {
        header_len += read_up_to(path, &mut r, &mut head[348..540])?;
    }
    let h = parse_header(path, &head[..header_len])?;
    let hdr_bytes = if h.version == 1 { 348u64 } else { 540 };
    let mut notes = Vec::new();
    let bad = |m: String| IoError::bad_file(path, m);

    let ndim = h.dim[0];
    if !(1..=7).contains(&ndim) {
        return Err(bad(format!("dim[0] = {ndim} must be 1 to 7")));
    }
    let used = usize::try_from(ndim).unwrap_or(0);
    let mut n = [1usize; 3];
    let mut extra_volumes: u64 = 1;
    for k in 1..=used {
        let v = h.dim[k];
        if v < 1 {
            return Err(bad(format!("dim[{k}] = {v} must be at least 1")));
        }
        let v = u64::try_from(v).unwrap_or(u64::MAX);
        if k <= 3 {
            n[k - 1] =
                usize::try_from(v).map_err(|_| bad(format!("dim[{k}] = {v} is too large")))?;
        } else {
            extra_volumes = extra_volumes
                .checked_mul(v)
                .ok_or_else(|| bad("the header's dimensions overflow the byte count".to_owned()))?;
        }
    }
    if extra_volumes > 1 {
        notes.push(format!(
            "{ndim}D file with {extra_volumes} volumes: opened the first"
        ));
    }
    let dims = header_dims(path, n)?;
    let dtype = dtype_of(path, h.datatype)?;
    if usize::try_from(h.bitpix).ok() != Some(8 * dtype.size()) {
        notes.push(format!(
            "bitpix {} disagrees with datatype {dtype}; used the datatype",
            h.bitpix
        ));
    }
    precision_note(dtype, &mut notes);

    let unit_mm = match h.xyzt_units & 7 {
        1 => 1000.0,
        2 => 1.0,
        3 => 0.001,
        _ => {
            notes.push("spatial units not given; assumed mm".to_owned());
            1.0
        }
    };
    let spacing = header_spacing([1, 2, 3].map(|k| h.pixdim[k] * unit_mm), &mut notes);

    let scale = (h.scl_slope.is_finite() && h.scl_slope != 0.0).then(|| {
        let inter = if h.scl_inter.is_finite() {
            h.scl_inter
        } else {
            0.0
        };
        (h.scl_slope, inter)
    });
    let scale = scale.filter(|&(s, i)| (s, i) != (1.0, 0.0));
    if let Some((s, i)) = scale {
        notes.push(format!("values scaled by scl_slope {s} and scl_inter {i}"));
    }

    let orientation = if h.sform_code > 0 {
        notes.push(format!(
            "orientation from the sform ({})",
            xform_name(h.sform_code)
        ));
        let mut m = [[0.0; 4]; 4];
        m[..3].copy_from_slice(&h.srow);
        m[3][3] = 1.0;
        Some(m)
    } else if h.qform_code > 0 {
        notes.push(format!(
            "orientation from the qform ({})",
            xform_name(h.qform_code)
        ));
        Some(qform_affine(&h))
    } else {
        None
    }
    .map(|mut m| {
        for row in m.iter_mut().take(3) {
            for v in row.iter_mut() {
                *v *= unit_mm;
            }
        }
        m
    });

    let count = dims.len();
    let overflow = || bad("the header's dimensions overflow the byte count".to_owned());
    let volume_bytes = u64::try_from(count)
        .ok()
        .and_then(|c| c.checked_mul(dtype.size() as u64))
        .ok_or_else(overflow)?;
    // The file holds every volume, though only the first is read: a plain file must be long
    // enough for all, and a compressed one is inflated to its end to check its CRC.
    let all_bytes = volume_bytes
        .checked_mul(extra_volumes)
        .ok_or_else(overflow)?;
    let volumes = if extra_volumes > 1 {
        format!(" = {extra_volumes} volumes of {volume_bytes}")
    } else {
        String::new()
    };
    // Memory first: a header asking for more than fits is refused before anything else is read.
    opts.limits
        .check("volume", ffp_core::memory::bytes_for::<f32>(count))
        .map_err(|e| IoError::from_core_in_file(path, e))?;

    // `offset`: where the data start in the data stream, which is the `.img` of a pair, else
    // this file after its header (already read).
    let (data_path, mut data, offset) = if h.pair {
        // A pair's header may be gzipped, with extensions after it: read it to its end so its
        // CRC is checked too (extensions are small; 64 MiB bounds the work).
        if let Stream::Gzip(z) = &mut r {
            inflate::drain(path, z, 64 << 20)?;
        }
        let img = pair_data_file(path)?;
        let data = Stream::open(&img)?;
        let offset = h.vox_offset.max(0.0) as u64;
        (img, data, offset)
    } else {
        if !h.vox_offset.is_finite() || h.vox_offset < hdr_bytes as f64 {
            return Err(bad(format!(
                "vox_offset {} lies inside the {hdr_bytes}-byte header",
                h.vox_offset
            )));
        }
        let offset = h.vox_offset as u64;
        (path.to_owned(), r, offset)
    };
    let declared = offset.checked_add(all_bytes).ok_or_else(overflow)?;
    let detail = format!(" (vox_offset {offset} + {all_bytes}{volumes})");
    check_data_size(&data_path, &data, declared, &detail)?;
    let data_compressed = data.compressed();
    // Extensions and padding up to vox_offset are skipped (a pair's `.img` starts at byte 0).
    let at = if h.pair { 0 } else { hdr_bytes };
    skip(&data_path, &mut data, offset - at, data_compressed)?;
    let decode = Decode {
        dtype,
        endian: h.endian,
        scale,
        compressed: data_compressed,
    };
    let samples = read_samples(&data_path, &mut data, decode, count, &opts.limits, control)?;
    // Nothing may follow the last volume in a compressed stream: more data than the header
    // declares means the header is wrong (a plain file's extra bytes are left unread).
    if let Stream::Gzip(z) = &mut data {
        inflate::finish(&data_path, z, declared, &detail)?;
    }
    let volume = make_volume(path, dims, spacing, samples)?;
    Ok(LoadedVolume {
        volume,
        format: if h.version == 1 { "NIfTI-1" } else { "NIfTI-2" },
        source_dtype: dtype,
        orientation,
        modality: None,
        notes,
    })
}
