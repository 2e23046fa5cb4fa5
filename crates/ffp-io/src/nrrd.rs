//! NRRD reader: attached `.nrrd` and detached `.nhdr` headers, raw, gzip and text encodings,
//! either endianness, spacing from `space directions` or `spacings`.
//!
//! Written by hand: the header is a short list of `field: value` lines, and no NRRD crate was
//! found that streams large data with a memory check first.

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

/// The longest header line accepted; beyond it the file is taken as corrupt, not read into memory.
const MAX_LINE: usize = 1 << 16;
/// The most header lines accepted.
const MAX_LINES: usize = 4096;

fn nrrd_type(path: &Path, t: &str) -> Result<DataType> {
    let t = t.trim().to_ascii_lowercase();
    Ok(match t.as_str() {
        "signed char" | "int8" | "int8_t" => DataType::I8,
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => DataType::U8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => {
            DataType::I16
        }
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => DataType::U16,
        "int" | "signed int" | "int32" | "int32_t" => DataType::I32,
        "uint" | "unsigned int" | "uint32" | "uint32_t" => DataType::U32,
        "longlong"
        | "long long"
        | "long long int"
        | "signed long long"
        | "signed long long int"
        | "int64"
        | "int64_t" => DataType::I64,
        "ulonglong" | "unsigned long long" | "unsigned long long int" | "uint64" | "uint64_t" => {
            DataType::U64
        }
        "float" => DataType::F32,
        "double" => DataType::F64,
        other => return Err(IoError::unsupported(path, format!("NRRD type '{other}'"))),
    })
}

/// Reads one header line (without the newline), refusing absurdly long ones.
fn read_line<R: BufRead>(path: &Path, r: &mut R, line: &mut Vec<u8>) -> Result<usize> {
    line.clear();
    let n = r
        .by_ref()
        .take(MAX_LINE as u64)
        .read_until(b'\n', line)
        .map_err(|e| IoError::io(path, "cannot read", e))?;
    if n == MAX_LINE && line.last() != Some(&b'\n') {
        return Err(IoError::bad_file(
            path,
            "a header line is longer than 64 KiB; not a NRRD header?",
        ));
    }
    while matches!(line.last(), Some(b'\n' | b'\r')) {
        line.pop();
    }
    Ok(n)
}

fn parse_vector(s: &str) -> Option<[f64; 3]> {
    let inner = s.trim().strip_prefix('(')?.strip_suffix(')')?;
    let v: Vec<f64> = inner
        .split(',')
        .map(|x| x.trim().parse().ok())
        .collect::<Option<_>>()?;
    (v.len() == 3).then(|| [v[0], v[1], v[2]])
}

/// Splits `(a,b,c) (d,e,f) none` into its vectors (`None` for `none`).
fn parse_directions(s: &str) -> Option<Vec<Option<[f64; 3]>>> {
    let mut out = Vec::new();
    let mut rest = s.trim();
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("none") {
            out.push(None);
            rest = r.trim_start();
        } else {
            let end = rest.find(')')?;
            out.push(Some(parse_vector(&rest[..=end])?));
            rest = rest[end + 1..].trim_start();
        }
    }
    Some(out)
}

/// Reads a NRRD volume (`.nrrd` or `.nhdr` with its data file); a `data file` outside the
/// header's folder is refused unless `opts.allow_outside_data`.
///
/// # Errors
/// See [`crate::read_volume`].
pub(crate) fn read(path: &Path, opts: &ReadOptions, control: &Control) -> Result<LoadedVolume> {
    let bad = |m: String| IoError::bad_file(path, m);
    let mut r = open(path)?;
    let mut line = Vec::new();
    let mut header_bytes = read_line(path, &mut r, &mut line)? as u64;
    if !line.starts_with(b"NRRD000") {
        return Err(bad("not a NRRD file (no NRRD000X magic)".to_owned()));
    }
    let mut fields: Vec<(String, String)> = Vec::new();
    for _ in 0..MAX_LINES {
        let n = read_line(path, &mut r, &mut line)?;
        header_bytes += n as u64;
        if n == 0 || line.is_empty() {
            break;
        }
        let text = String::from_utf8_lossy(&line);
        if text.starts_with('#') || text.contains(":=") {
            continue;
        }
        let Some((k, v)) = text.split_once(": ") else {
            return Err(bad(format!("header line '{text}' is not 'field: value'")));
        };
        fields.push((k.trim().to_ascii_lowercase(), v.trim().to_owned()));
    }
    let get = |k: &str| fields.iter().find(|(f, _)| f == k).map(|(_, v)| v.as_str());
    let need = |k: &str| get(k).ok_or_else(|| bad(format!("the NRRD header has no '{k}' field")));

    let dtype = nrrd_type(path, need("type")?)?;
    let ndim: usize = need("dimension")?
        .parse()
        .map_err(|_| bad("'dimension' is not a number".to_owned()))?;
    if !(1..=4).contains(&ndim) {
        return Err(IoError::unsupported(
            path,
            format!("NRRD dimension {ndim} (only 1 to 4)"),
        ));
    }
    let sizes: Vec<usize> = need("sizes")?
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()
        .map_err(|_| bad("'sizes' are not whole numbers".to_owned()))?;
    if sizes.len() != ndim {
        return Err(bad(format!(
            "'sizes' has {} entries for dimension {ndim}",
            sizes.len()
        )));
    }
    let mut notes = Vec::new();
    // Which axes are spatial: `kinds`, or a `none` in `space directions`, marks the others.
    let kinds: Vec<String> = get("kinds")
        .map(|k| k.split_whitespace().map(str::to_ascii_lowercase).collect())
        .unwrap_or_default();
    let directions = match get("space directions") {
        Some(s) => Some(
            parse_directions(s)
                .ok_or_else(|| bad(format!("cannot parse 'space directions: {s}'")))?,
        ),
        None => None,
    };
    let non_spatial = |a: usize| {
        kinds
            .get(a)
            .is_some_and(|k| !matches!(k.as_str(), "domain" | "space" | "time" | "???" | "none"))
            || directions
                .as_ref()
                .is_some_and(|d| d.get(a).is_some_and(Option::is_none))
    };
    if sizes[0] > 1 && non_spatial(0) && ndim > 1 {
        return Err(IoError::unsupported(
            path,
            format!(
                "multi-component NRRD ({} values per voxel on the first axis)",
                sizes[0]
            ),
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

    let encoding = get("encoding").unwrap_or("raw").to_ascii_lowercase();
    let (compressed, text) = match encoding.as_str() {
        "raw" => (false, false),
        "gzip" | "gz" => (true, false),
        "text" | "txt" | "ascii" => (false, true),
        other => {
            return Err(IoError::unsupported(
                path,
                format!("NRRD encoding '{other}'"),
            ));
        }
    };
    let endian = match get("endian").map(str::to_ascii_lowercase).as_deref() {
        Some("big") => Endian::Big,
        Some("little") => Endian::Little,
        None if dtype.size() == 1 || text => Endian::Little,
        None => {
            return Err(bad(
                "the NRRD header has no 'endian' field for multi-byte samples".to_owned(),
            ));
        }
        Some(other) => return Err(bad(format!("unknown endian '{other}'"))),
    };
    precision_note(dtype, &mut notes);

    // Spacing and orientation: space directions win over spacings.
    let space = get("space").map(str::to_ascii_lowercase);
    let mut orientation = None;
    let spacing_mm = if let Some(dirs) = &directions {
        let spatial: Vec<[f64; 3]> = dirs.iter().flatten().copied().collect();
        let mut cols = [[0.0; 3]; 3];
        for (a, d) in spatial.iter().take(3).enumerate() {
            cols[a] = *d;
        }
        for (a, col) in cols.iter_mut().enumerate().skip(spatial.len()) {
            col[a] = 1.0;
        }
        let origin = match get("space origin") {
            Some(s) => {
                parse_vector(s).ok_or_else(|| bad(format!("cannot parse 'space origin: {s}'")))?
            }
            None => [0.0; 3],
        };
        let m = affine_from(cols, origin);
        orientation = Some(match space.as_deref() {
            Some("left-posterior-superior" | "lps") => ras_from_lps(m),
            Some("right-anterior-superior" | "ras") => m,
            Some("left-anterior-superior" | "las") => {
                let mut m = m;
                for v in &mut m[0] {
                    *v = -*v;
                }
                m
            }
            other => {
                notes.push(format!(
                    "space '{}' is not RAS, LAS or LPS; orientation kept as written",
                    other.unwrap_or("not given")
                ));
                m
            }
        });
        cols.map(|c| (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt())
    } else if let Some(s) = get("spacings") {
        let v: Vec<f64> = s
            .split_whitespace()
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        let mut d = [f64::NAN; 3];
        for (a, x) in v.iter().take(3).enumerate() {
            d[a] = *x;
        }
        for x in d.iter_mut().skip(ndim) {
            *x = 1.0;
        }
        d
    } else {
        notes.push("no spacing in the header; using 1 mm".to_owned());
        [1.0; 3]
    };
    let spacing = header_spacing(spacing_mm, &mut notes);
    if let Some(units) = get("space units")
        && units
            .split_whitespace()
            .any(|u| u.trim_matches('"') != "mm")
    {
        notes.push(format!("space units {units}: read as mm"));
    }

    let line_skip: u64 = get("line skip")
        .map_or(Ok(0), str::parse)
        .map_err(|_| bad("bad 'line skip'".to_owned()))?;
    let byte_skip: i64 = get("byte skip")
        .map_or(Ok(0), str::parse)
        .map_err(|_| bad("bad 'byte skip'".to_owned()))?;
    let count = dims.len();
    opts.limits
        .check("volume", ffp_core::memory::bytes_for::<f32>(count))
        .map_err(|e| IoError::from_core_in_file(path, e))?;
    let overflow = || bad("the header's sizes overflow the byte count".to_owned());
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

    let data_file = get("data file").or_else(|| get("datafile"));
    let (data_path, mut reader, start): (std::path::PathBuf, Box<dyn BufRead>, u64) =
        match data_file {
            None => (path.to_owned(), Box::new(r), header_bytes),
            // Not read, so no names to check: every form that lists or generates several files.
            Some(f)
                if f.starts_with("LIST") || f.contains('%') || f.split_whitespace().count() > 1 =>
            {
                return Err(IoError::unsupported(
                    path,
                    format!("NRRD data split over several files ('{f}')"),
                ));
            }
            Some(f) => {
                let (p, data) = open_data_file(path, f, opts.allow_outside_data)?;
                (p, Box::new(data), 0)
            }
        };
    for _ in 0..line_skip {
        let n = read_line(&data_path, &mut reader, &mut line)?;
        if n == 0 {
            return Err(IoError::bad_file(
                &data_path,
                "truncated: the file ends inside 'line skip'",
            ));
        }
    }
    let decode = Decode {
        dtype,
        endian,
        scale: None,
        compressed,
    };
    let len = file_len(&data_path)?;
    let samples = if text {
        read_text_samples(
            &data_path,
            reader,
            count,
            len.saturating_sub(start),
            control,
        )?
    } else if compressed {
        // 'byte skip' counts decompressed bytes here; -1 (data at the end) is for raw data only.
        let skip_bytes = u64::try_from(byte_skip).map_err(|_| {
            bad(format!(
                "'byte skip: {byte_skip}' with {encoding} encoding (-1 is for raw data only)"
            ))
        })?;
        let declared = skip_bytes.checked_add(all_bytes).ok_or_else(overflow)?;
        let detail = format!(" (byte skip {skip_bytes} + {all_bytes}{volumes_note})");
        // Before the samples are allocated: the compressed bytes must be able to hold the data.
        let fresh = || {
            let mut f = open(&data_path)?;
            skip(&data_path, &mut f, start, false)?;
            for _ in 0..line_skip {
                read_line(&data_path, &mut f, &mut Vec::new())?;
            }
            Ok(f)
        };
        let compressed_len = len.saturating_sub(start);
        check_before_inflating(
            &data_path,
            Format::Gzip,
            declared,
            &detail,
            compressed_len,
            fresh,
        )?;
        let mut gz = Inflate::new(Format::Gzip, reader);
        skip(&data_path, &mut gz, skip_bytes, true)?;
        let samples = read_samples(&data_path, &mut gz, decode, count, &opts.limits, control)?;
        inflate::finish(&data_path, &mut gz, declared, &detail)?;
        samples
    } else {
        let skip_bytes = if byte_skip == -1 {
            // "-1": the data are the last bytes of the file, whatever precedes them.
            len.checked_sub(all_bytes.saturating_add(start))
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
            u64::try_from(byte_skip).map_err(|_| bad(format!("bad 'byte skip: {byte_skip}'")))?
        };
        let declared = start.saturating_add(skip_bytes).saturating_add(all_bytes);
        if len < declared {
            return Err(IoError::bad_file(
                &data_path,
                format!(
                    "truncated: the file has {len} bytes, the header declares {declared} \
                     ({start} before the data + byte skip {skip_bytes} + {all_bytes}{volumes_note})"
                ),
            ));
        }
        skip(&data_path, &mut reader, skip_bytes, false)?;
        read_samples(&data_path, reader, decode, count, &opts.limits, control)?
    };
    let volume = make_volume(path, dims, spacing, samples)?;
    Ok(LoadedVolume {
        volume,
        format: "NRRD",
        source_dtype: dtype,
        orientation,
        modality: None,
        notes,
    })
}

/// Reads whitespace-separated numbers (NRRD `text` encoding), streaming: the text is never held
/// whole. `available` is the file's length from the data on; each value needs a character and a
/// separator (the last none), so a file too short for `count` values is refused before the
/// samples are allocated.
fn read_text_samples<R: BufRead>(
    path: &Path,
    mut r: R,
    count: usize,
    available: u64,
    control: &Control,
) -> Result<Vec<f32>> {
    let least = (count as u64).saturating_mul(2).saturating_sub(1);
    if available < least {
        return Err(IoError::bad_file(
            path,
            format!(
                "truncated: {available} bytes of text cannot hold the {count} values the header \
                 declares (at least {least} bytes)"
            ),
        ));
    }
    let mut out = Vec::new();
    out.try_reserve_exact(count).map_err(|_| {
        let needed = ffp_core::memory::bytes_for::<f32>(count);
        IoError::from_core_in_file(
            path,
            ffp_core::CoreError::TooMuchMemory {
                what: "volume".to_owned(),
                needed,
                needed_h: ffp_core::memory::human_bytes(needed),
                limit_h: "memory the allocator could give".to_owned(),
            },
        )
    })?;
    let mut token = Vec::new();
    let push = |token: &mut Vec<u8>, out: &mut Vec<f32>| -> Result<()> {
        if token.is_empty() || out.len() == count {
            token.clear();
            return Ok(());
        }
        let text = String::from_utf8_lossy(token);
        let v = text
            .parse::<f64>()
            .map_err(|_| IoError::bad_file(path, format!("text data: '{text}' is not a number")))?;
        out.push(v as f32);
        token.clear();
        Ok(())
    };
    while out.len() < count {
        let buf = r
            .fill_buf()
            .map_err(|e| IoError::bad_file(path, format!("text data unreadable: {e}")))?;
        if buf.is_empty() {
            break;
        }
        let n = buf.len();
        for &b in buf {
            if b.is_ascii_whitespace() || b == b',' {
                push(&mut token, &mut out)?;
            } else if token.len() < 64 {
                token.push(b);
            } else {
                return Err(IoError::bad_file(
                    path,
                    "text data: a value longer than 64 characters",
                ));
            }
        }
        r.consume(n);
    }
    push(&mut token, &mut out)?;
    if out.len() < count {
        return Err(IoError::bad_file(
            path,
            format!("truncated: {} of {count} text values", out.len()),
        ));
    }
    control.report(1.0);
    Ok(out)
}
