//! MetaImage reader (ITK's format): `.mha` with the data attached, `.mhd` with a separate data
//! file, `ElementSpacing`, byte order, zlib-compressed data.
//!
//! Written by hand: the header is `Key = Value` lines ending at `ElementDataFile`.

use ffp_core::Control;
use std::io::{BufRead, Read};
use std::path::Path;

use crate::inflate::{self, Format, Inflate, check_before_inflating};
use crate::read::{
    LoadedVolume, ReadOptions, affine_from, file_len, header_dims, header_spacing, make_volume,
    open, open_data_file, precision_note, ras_from_lps,
};
use crate::sample::{DataType, Decode, Endian, read_samples, skip};
use crate::{IoError, Result};

const MAX_LINE: u64 = 1 << 16;
const MAX_LINES: usize = 1024;

fn met_type(path: &Path, t: &str) -> Result<DataType> {
    Ok(match t.trim().to_ascii_uppercase().as_str() {
        "MET_UCHAR" => DataType::U8,
        "MET_CHAR" => DataType::I8,
        "MET_USHORT" => DataType::U16,
        "MET_SHORT" => DataType::I16,
        // MetaIO's LONG and ULONG are 4 bytes (MET_ValueTypeSize); LONG_LONG is 8.
        "MET_UINT" | "MET_ULONG" => DataType::U32,
        "MET_INT" | "MET_LONG" => DataType::I32,
        "MET_ULONG_LONG" => DataType::U64,
        "MET_LONG_LONG" => DataType::I64,
        "MET_FLOAT" => DataType::F32,
        "MET_DOUBLE" => DataType::F64,
        other => {
            return Err(IoError::unsupported(
                path,
                format!("MetaImage ElementType {other}"),
            ));
        }
    })
}

fn numbers(path: &Path, key: &str, v: &str) -> Result<Vec<f64>> {
    v.split_whitespace()
        .map(str::parse::<f64>)
        .collect::<Result<_, _>>()
        .map_err(|_| IoError::bad_file(path, format!("{key} = '{v}' is not a list of numbers")))
}

fn boolean(v: &str) -> bool {
    matches!(v.trim().to_ascii_lowercase().as_str(), "true" | "1" | "yes")
}

/// Reads a MetaImage volume; an `ElementDataFile` outside the header's folder is refused unless
/// `opts.allow_outside_data`.
///
/// # Errors
/// See [`crate::read_volume`].
pub(crate) fn read(path: &Path, opts: &ReadOptions, control: &Control) -> Result<LoadedVolume> {
    let bad = |m: String| IoError::bad_file(path, m);
    let mut r = open(path)?;
    let mut fields: Vec<(String, String)> = Vec::new();
    let mut header_bytes = 0u64;
    let mut line = Vec::new();
    let mut ended = false;
    for _ in 0..MAX_LINES {
        line.clear();
        let n = r
            .by_ref()
            .take(MAX_LINE)
            .read_until(b'\n', &mut line)
            .map_err(|e| IoError::io(path, "cannot read", e))?;
        if n == 0 {
            break;
        }
        if n as u64 == MAX_LINE && line.last() != Some(&b'\n') {
            return Err(bad(
                "a header line is longer than 64 KiB; not a MetaImage header?".to_owned(),
            ));
        }
        header_bytes += n as u64;
        let text = String::from_utf8_lossy(&line);
        let text = text.trim();
        if text.is_empty() {
            continue;
        }
        let Some((k, v)) = text.split_once('=') else {
            return Err(bad(format!("header line '{text}' is not 'Key = Value'")));
        };
        let key = k.trim().to_ascii_lowercase();
        let last = key == "elementdatafile";
        fields.push((key, v.trim().to_owned()));
        if last {
            ended = true;
            break;
        }
    }
    if fields.is_empty() || !(fields[0].0 == "objecttype" || fields[0].0 == "ndims") {
        return Err(bad(
            "not a MetaImage file (no ObjectType or NDims first)".to_owned()
        ));
    }
    if !ended {
        return Err(bad(
            "the MetaImage header has no ElementDataFile line".to_owned()
        ));
    }
    let get = |k: &str| fields.iter().find(|(f, _)| f == k).map(|(_, v)| v.as_str());
    let need = |k: &str, name: &str| {
        get(k).ok_or_else(|| bad(format!("the MetaImage header has no {name}")))
    };
    if let Some(t) = get("objecttype")
        && !t.eq_ignore_ascii_case("image")
    {
        return Err(IoError::unsupported(
            path,
            format!("MetaImage ObjectType {t}"),
        ));
    }
    let ndim: usize = need("ndims", "NDims")?
        .parse()
        .map_err(|_| bad("NDims is not a number".to_owned()))?;
    if !(1..=4).contains(&ndim) {
        return Err(IoError::unsupported(
            path,
            format!("MetaImage NDims {ndim} (only 1 to 4)"),
        ));
    }
    let sizes: Vec<usize> = need("dimsize", "DimSize")?
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()
        .map_err(|_| bad("DimSize is not a list of whole numbers".to_owned()))?;
    if sizes.len() != ndim {
        return Err(bad(format!(
            "DimSize has {} entries for NDims {ndim}",
            sizes.len()
        )));
    }
    let mut notes = Vec::new();
    let channels: usize = get("elementnumberofchannels")
        .map_or(Ok(1), str::parse)
        .map_err(|_| bad("bad ElementNumberOfChannels".to_owned()))?;
    if channels != 1 {
        return Err(IoError::unsupported(
            path,
            format!("MetaImage with {channels} channels per voxel"),
        ));
    }
    let mut n = [1usize; 3];
    n[..ndim.min(3)].copy_from_slice(&sizes[..ndim.min(3)]);
    if ndim == 4 && sizes[3] > 1 {
        notes.push(format!(
            "4D file with {} volumes: opened the first",
            sizes[3]
        ));
    }
    let dims = header_dims(path, n)?;
    let dtype = met_type(path, need("elementtype", "ElementType")?)?;
    precision_note(dtype, &mut notes);
    let msb = get("binarydatabyteordermsb")
        .or_else(|| get("byteordermsb"))
        .is_some_and(boolean);
    let endian = if msb { Endian::Big } else { Endian::Little };
    let compressed = get("compresseddata").is_some_and(boolean);

    let spacing_v = match get("elementspacing").or_else(|| get("elementsize")) {
        Some(v) => numbers(path, "ElementSpacing", v)?,
        None => {
            notes.push("no ElementSpacing in the header; using 1 mm".to_owned());
            vec![1.0; ndim]
        }
    };
    let mut d = [1.0; 3];
    for (a, x) in spacing_v.iter().take(ndim.min(3)).enumerate() {
        d[a] = *x;
    }
    let spacing = header_spacing(d, &mut notes);

    // ITK writes TransformMatrix as the direction of axis 0, then of axis 1, ... (each a column of
    // the direction matrix), in its LPS world.
    let matrix = get("transformmatrix")
        .or_else(|| get("rotation"))
        .or_else(|| get("orientation"));
    let origin = get("offset")
        .or_else(|| get("position"))
        .or_else(|| get("origin"));
    let orientation = if matrix.is_some() || origin.is_some() {
        let mut cols = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        if let Some(m) = matrix {
            let v = numbers(path, "TransformMatrix", m)?;
            if v.len() == ndim * ndim && ndim >= 2 {
                for a in 0..ndim.min(3) {
                    for b in 0..ndim.min(3) {
                        cols[a][b] = v[a * ndim + b];
                    }
                }
            } else {
                return Err(bad(format!(
                    "TransformMatrix has {} numbers for NDims {ndim}",
                    v.len()
                )));
            }
        }
        for (a, col) in cols.iter_mut().enumerate() {
            for x in col.iter_mut() {
                *x *= spacing.mm()[a];
            }
        }
        let mut o = [0.0; 3];
        if let Some(s) = origin {
            for (a, x) in numbers(path, "Offset", s)?.iter().take(3).enumerate() {
                o[a] = *x;
            }
        }
        Some(ras_from_lps(affine_from(cols, o)))
    } else {
        None
    };

    let count = dims.len();
    opts.limits
        .check("volume", ffp_core::memory::bytes_for::<f32>(count))
        .map_err(|e| IoError::from_core_in_file(path, e))?;
    let overflow = || bad("DimSize overflows the byte count".to_owned());
    let volume_bytes = (count as u64)
        .checked_mul(dtype.size() as u64)
        .ok_or_else(overflow)?;
    // A 4D file holds every volume, one after the other, though only the first is read.
    let volumes = if ndim == 4 { sizes[3] as u64 } else { 1 };
    let all_bytes = volume_bytes.checked_mul(volumes).ok_or_else(overflow)?;
    let volumes_note = if volumes > 1 {
        format!(" = {volumes} volumes of {volume_bytes}")
    } else {
        String::new()
    };
    let data_file = need("elementdatafile", "ElementDataFile")?;
    let header_size: i64 = get("headersize")
        .map_or(Ok(0), str::parse)
        .map_err(|_| bad("bad HeaderSize".to_owned()))?;
    let (data_path, mut reader, start): (std::path::PathBuf, Box<dyn BufRead>, u64) =
        if data_file.eq_ignore_ascii_case("local") {
            (path.to_owned(), Box::new(r), header_bytes)
        } else if data_file.to_ascii_uppercase().starts_with("LIST") || data_file.contains('%') {
            // Not read, so no names to check: the forms that list or generate several files.
            return Err(IoError::unsupported(
                path,
                format!("MetaImage data split over several files ('{data_file}')"),
            ));
        } else {
            let (p, data) = open_data_file(path, data_file, opts.allow_outside_data)?;
            (p, Box::new(data), 0)
        };
    let len = file_len(&data_path)?;
    let decode = Decode {
        dtype,
        endian,
        scale: None,
        compressed,
    };
    let samples = if compressed {
        // HeaderSize counts decompressed bytes here, as the reader always did; -1 is for raw
        // data only.
        let skip_bytes = u64::try_from(header_size).map_err(|_| {
            bad(format!(
                "HeaderSize {header_size} with CompressedData (-1 is for raw data only)"
            ))
        })?;
        let declared = skip_bytes.checked_add(all_bytes).ok_or_else(overflow)?;
        let detail = format!(" (HeaderSize {skip_bytes} + {all_bytes}{volumes_note})");
        // Before the samples are allocated: the compressed bytes must be able to hold the data.
        let fresh = || {
            let mut f = open(&data_path)?;
            skip(&data_path, &mut f, start, false)?;
            Ok(f)
        };
        let compressed_len = len.saturating_sub(start);
        check_before_inflating(
            &data_path,
            Format::Zlib,
            declared,
            &detail,
            compressed_len,
            fresh,
        )?;
        let mut z = Inflate::new(Format::Zlib, reader);
        skip(&data_path, &mut z, skip_bytes, true)?;
        let samples = read_samples(&data_path, &mut z, decode, count, &opts.limits, control)?;
        inflate::finish(&data_path, &mut z, declared, &detail)?;
        samples
    } else {
        let skip_bytes = if header_size == -1 {
            // -1: the data are the last bytes of the file, whatever precedes them.
            len.checked_sub(start.saturating_add(all_bytes))
                .ok_or_else(|| {
                    IoError::bad_file(
                        &data_path,
                        format!(
                            "truncated: the file has {len} bytes, the header declares \
                             {all_bytes}{volumes_note} after {start}"
                        ),
                    )
                })?
        } else {
            u64::try_from(header_size).map_err(|_| bad(format!("bad HeaderSize {header_size}")))?
        };
        let declared = start.saturating_add(skip_bytes).saturating_add(all_bytes);
        if len < declared {
            return Err(IoError::bad_file(
                &data_path,
                format!(
                    "truncated: the file has {len} bytes, the header declares {declared} \
                     ({start} before the data + HeaderSize {skip_bytes} + {all_bytes}{volumes_note})"
                ),
            ));
        }
        skip(&data_path, &mut reader, skip_bytes, false)?;
        read_samples(&data_path, reader, decode, count, &opts.limits, control)?
    };
    let volume = make_volume(path, dims, spacing, samples)?;
    Ok(LoadedVolume {
        volume,
        format: "MetaImage",
        source_dtype: dtype,
        orientation,
        modality: None,
        notes,
    })
}
