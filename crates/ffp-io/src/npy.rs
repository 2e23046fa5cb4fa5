//! NumPy `.npy` files: float32 little-endian, C order.
//!
//! The NPY v1.0 header is written by hand rather than with a crate: it is one fixed magic, a
//! version, a length and a Python dict literal, a dozen lines here, while the NPY crates pull in a
//! Python-literal parser and big-integer support for the general case we do not need. The reader
//! accepts what NumPy writes for `float32`/`float64` (versions 1.0 to 3.0, either byte order, C
//! order) and refuses the rest with a clear message.

use ffp_core::Limits;
use std::path::Path;

use crate::file::{write_all, write_f32_le};
use crate::output::OutputFile;
use crate::{IoError, Result};

const MAGIC: &[u8; 6] = b"\x93NUMPY";

/// The NPY v1.0 header for a little-endian float32 C-order array of `shape`, padded with spaces
/// and a newline so that the data starts at a multiple of 64 bytes, as NumPy does.
#[must_use]
pub fn npy_header_f32(shape: &[usize]) -> Vec<u8> {
    let dims = match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {dims}, }}");
    // 6 magic + 2 version + 2 length + dict + '\n' must be a multiple of 64.
    let unpadded = MAGIC.len() + 4 + dict.len() + 1;
    dict.extend(std::iter::repeat_n(
        ' ',
        unpadded.next_multiple_of(64) - unpadded,
    ));
    dict.push('\n');
    let mut out = Vec::with_capacity(10 + dict.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    // The dict is a few dozen bytes for any realistic rank, far below u16::MAX.
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// Writes `data` as a float32 `.npy` array of `shape` (C order: the last index varies fastest),
/// atomically (see [`OutputFile`]).
///
/// # Errors
/// [`IoError::BadArgument`] if `data.len()` is not the product of `shape`; [`IoError::Io`] if the
/// file cannot be written.
pub fn write_npy_f32(path: &Path, shape: &[usize], data: &[f32]) -> Result<()> {
    write_npy_f32_parts(path, shape, &[data])
}

/// Writes the concatenation of `parts` as one float32 `.npy` array of `shape`, streaming each
/// part to the file in turn: a stack of frames needs no second copy of itself in memory.
///
/// # Errors
/// [`IoError::BadArgument`] if the parts' total length is not the product of `shape`;
/// [`IoError::Io`] if the file cannot be written.
pub fn write_npy_f32_parts(path: &Path, shape: &[usize], parts: &[&[f32]]) -> Result<()> {
    let n = shape
        .iter()
        .try_fold(1usize, |a, &b| a.checked_mul(b))
        .unwrap_or(usize::MAX);
    let given = parts
        .iter()
        .try_fold(0usize, |a, p| a.checked_add(p.len()))
        .unwrap_or(usize::MAX);
    if n != given {
        return Err(IoError::bad_argument(
            path,
            format!("shape {shape:?} needs {n} values but {given} were given"),
        ));
    }
    let mut w = OutputFile::create(path)?;
    write_all(path, &mut w, &npy_header_f32(shape))?;
    for part in parts {
        write_f32_le(path, &mut w, part)?;
    }
    w.commit()
}

/// A `.npy` array read back as `f32`.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// The shape, slowest index first (NumPy's order).
    pub shape: Vec<usize>,
    /// The values in C order.
    pub data: Vec<f32>,
}

/// Reads a `.npy` file of `float32` or `float64` (either byte order, C order) as `f32`.
///
/// # Errors
/// [`IoError::BadFile`] for a wrong magic, malformed header or truncated data,
/// [`IoError::Unsupported`] for other dtypes or Fortran order, [`IoError::TooLarge`] when the
/// array does not fit in memory.
pub fn read_npy_f32(path: &Path, limits: &Limits) -> Result<NpyArray> {
    let bytes = std::fs::read(path).map_err(|e| IoError::io(path, "cannot read", e))?;
    let bad = |m: &str| IoError::bad_file(path, m.to_owned());
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err(bad("not a .npy file (wrong magic)"));
    }
    let (len, start) = match bytes[6] {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(IoError::unsupported(path, format!("NPY version {v}"))),
    };
    let header = bytes
        .get(start..start + len)
        .ok_or_else(|| bad("file ends inside the .npy header"))?;
    let header = std::str::from_utf8(header).map_err(|_| bad("the .npy header is not text"))?;
    let field = |key: &str| -> Option<&str> {
        let at = header.find(&format!("'{key}'"))?;
        let rest = header[at + key.len() + 2..].trim_start();
        Some(rest.strip_prefix(':')?.trim_start())
    };
    let descr = field("descr")
        .and_then(|r| r.strip_prefix('\''))
        .and_then(|r| r.split('\'').next())
        .ok_or_else(|| bad("the .npy header has no 'descr'"))?;
    if field("fortran_order").is_some_and(|r| r.starts_with("True")) {
        return Err(IoError::unsupported(path, "Fortran-order .npy arrays"));
    }
    let shape_text = field("shape")
        .and_then(|r| r.strip_prefix('('))
        .and_then(|r| r.split(')').next())
        .ok_or_else(|| bad("the .npy header has no 'shape'"))?;
    let shape = shape_text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(str::parse::<usize>)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|_| bad("the .npy shape is not a tuple of sizes"))?;
    let count = shape
        .iter()
        .try_fold(1usize, |a, &b| a.checked_mul(b))
        .ok_or_else(|| bad("the .npy shape overflows"))?;
    let (size, little) = match descr {
        "<f4" => (4, true),
        ">f4" => (4, false),
        "<f8" => (8, true),
        ">f8" => (8, false),
        other => {
            return Err(IoError::unsupported(
                path,
                format!(".npy dtype '{other}' (only float32 and float64)"),
            ));
        }
    };
    let body = &bytes[start + len..];
    let want = count
        .checked_mul(size)
        .ok_or_else(|| bad("the .npy shape overflows"))?;
    if body.len() < want {
        return Err(bad(&format!(
            "truncated: {} bytes of data, the shape needs {want}",
            body.len()
        )));
    }
    let mut data = limits
        .alloc("npy array", count, 0.0_f32)
        .map_err(|e| IoError::from_core_in_file(path, e))?;
    for (out, c) in data.iter_mut().zip(body[..want].chunks_exact(size)) {
        let v = match (size, little) {
            (4, true) => f32::from_le_bytes([c[0], c[1], c[2], c[3]]),
            (4, false) => f32::from_be_bytes([c[0], c[1], c[2], c[3]]),
            (_, true) => {
                f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]) as f32
            }
            (_, false) => {
                f64::from_be_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]) as f32
            }
        };
        *out = v;
    }
    Ok(NpyArray { shape, data })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_literal() {
        let h = npy_header_f32(&[3, 5]);
        assert_eq!(h.len() % 64, 0);
        assert_eq!(&h[..8], b"\x93NUMPY\x01\x00");
        let len = usize::from(u16::from_le_bytes([h[8], h[9]]));
        assert_eq!(len + 10, h.len());
        let text = std::str::from_utf8(&h[10..]).unwrap();
        assert!(text.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (3, 5), }"));
        assert!(text.ends_with(" \n"));
        let one = npy_header_f32(&[7]);
        assert!(
            std::str::from_utf8(&one[10..])
                .unwrap_or("")
                .contains("'shape': (7,)")
        );
    }
}
