//! Sample types and byte orders of volume files, and the one streaming decoder that turns their
//! bytes into `f32` (with optional linear scaling) while reporting progress.

use ffp_core::{Control, Limits};
use std::io::{ErrorKind, Read};
use std::path::Path;

use crate::{IoError, Result};

/// The element type of a volume file's samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum DataType {
    /// Unsigned 8-bit.
    U8,
    /// Signed 8-bit.
    I8,
    /// Unsigned 16-bit.
    U16,
    /// Signed 16-bit.
    I16,
    /// Unsigned 32-bit.
    U32,
    /// Signed 32-bit.
    I32,
    /// Unsigned 64-bit.
    U64,
    /// Signed 64-bit.
    I64,
    /// IEEE 16-bit float (half; TIFF's `SampleFormat` 3 with 16 bits).
    F16,
    /// IEEE 32-bit float.
    F32,
    /// IEEE 64-bit float.
    F64,
}

impl DataType {
    /// Bytes per sample.
    #[must_use]
    pub fn size(self) -> usize {
        match self {
            Self::U8 | Self::I8 => 1,
            Self::U16 | Self::I16 | Self::F16 => 2,
            Self::U32 | Self::I32 | Self::F32 => 4,
            Self::U64 | Self::I64 | Self::F64 => 8,
        }
    }

    /// The short name (`u8`, `i16`, `f32`, ...), as `ffp info` prints it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::U8 => "u8",
            Self::I8 => "i8",
            Self::U16 => "u16",
            Self::I16 => "i16",
            Self::U32 => "u32",
            Self::I32 => "i32",
            Self::U64 => "u64",
            Self::I64 => "i64",
            Self::F16 => "f16",
            Self::F32 => "f32",
            Self::F64 => "f64",
        }
    }

    /// Parses a short name or a NumPy-style name: `u8`/`uint8`, `i16`/`int16`, `f32`/`float32`/
    /// `float`, `f64`/`float64`/`double`, ...
    #[must_use]
    pub fn parse(name: &str) -> Option<Self> {
        Some(match name.trim().to_ascii_lowercase().as_str() {
            "u8" | "uint8" | "uchar" => Self::U8,
            "i8" | "int8" | "char" => Self::I8,
            "u16" | "uint16" | "ushort" => Self::U16,
            "i16" | "int16" | "short" => Self::I16,
            "u32" | "uint32" | "uint" => Self::U32,
            "i32" | "int32" | "int" => Self::I32,
            "u64" | "uint64" => Self::U64,
            "i64" | "int64" => Self::I64,
            "f16" | "float16" | "half" => Self::F16,
            "f32" | "float32" | "float" => Self::F32,
            "f64" | "float64" | "double" => Self::F64,
            _ => return None,
        })
    }

    /// True when converting to `f32` can round some values of this type (32- and 64-bit
    /// integers, doubles).
    #[must_use]
    pub fn may_round_in_f32(self) -> bool {
        matches!(
            self,
            Self::U32 | Self::I32 | Self::U64 | Self::I64 | Self::F64
        )
    }
}

impl std::fmt::Display for DataType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Byte order of multi-byte samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Endian {
    /// Least significant byte first (x86, ARM; most files).
    #[default]
    Little,
    /// Most significant byte first.
    Big,
}

/// How raw sample bytes become values: `value = stored * slope + inter`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Decode {
    pub dtype: DataType,
    pub endian: Endian,
    /// `(slope, inter)`, or `None` for no scaling.
    pub scale: Option<(f64, f64)>,
    /// Whether the stream is decompressed (errors then mean corrupt data, not a failing disk).
    pub compressed: bool,
}

#[inline]
fn bytes<const N: usize>(c: &[u8], endian: Endian) -> [u8; N] {
    let mut b = [0u8; N];
    b.copy_from_slice(&c[..N]);
    if endian == Endian::Big {
        b.reverse();
    }
    b
}

/// Converts one sample (little-endian after the swap in `bytes`) to f64.
#[inline]
fn value(c: &[u8], dtype: DataType, endian: Endian) -> f64 {
    match dtype {
        DataType::U8 => f64::from(c[0]),
        DataType::I8 => f64::from(c[0].cast_signed()),
        DataType::U16 => f64::from(u16::from_le_bytes(bytes(c, endian))),
        DataType::I16 => f64::from(i16::from_le_bytes(bytes(c, endian))),
        DataType::U32 => f64::from(u32::from_le_bytes(bytes(c, endian))),
        DataType::I32 => f64::from(i32::from_le_bytes(bytes(c, endian))),
        DataType::U64 => u64::from_le_bytes(bytes(c, endian)) as f64,
        DataType::I64 => i64::from_le_bytes(bytes(c, endian)) as f64,
        DataType::F16 => f64::from(half::f16::from_le_bytes(bytes(c, endian))),
        DataType::F32 => f64::from(f32::from_le_bytes(bytes(c, endian))),
        DataType::F64 => f64::from_le_bytes(bytes(c, endian)),
    }
}

/// Reads `count` samples from `reader` into a new `f32` vector, after checking the memory it
/// needs, calling `progress` with the fraction done.
///
/// # Errors
/// [`IoError::TooLarge`] before allocating; [`IoError::BadFile`] when the data end early or the
/// compressed stream is corrupt; [`IoError::Io`] when reading fails.
pub(crate) fn read_samples<R: Read>(
    path: &Path,
    mut reader: R,
    decode: Decode,
    count: usize,
    limits: &Limits,
    control: &Control,
) -> Result<Vec<f32>> {
    let size = decode.dtype.size();
    let total_bytes = count.checked_mul(size).ok_or_else(|| {
        IoError::bad_file(path, "the header's dimensions overflow the byte count")
    })?;
    let needed = ffp_core::memory::bytes_for::<f32>(count);
    limits
        .check("volume", needed)
        .map_err(|e| IoError::from_core_in_file(path, e))?;
    let refused = || {
        IoError::from_core_in_file(
            path,
            ffp_core::CoreError::TooMuchMemory {
                what: "volume".to_owned(),
                needed,
                needed_h: ffp_core::memory::human_bytes(needed),
                limit_h: "memory the allocator could give".to_owned(),
            },
        )
    };
    let mut out: Vec<f32> = Vec::new();
    // A plain file was checked to hold all the samples, so reserve once. A compressed stream may
    // end early (a tiny corrupt file can claim gigabytes), so grow with the data instead.
    if !decode.compressed {
        out.try_reserve_exact(count).map_err(|_| refused())?;
    }
    // Whole samples per chunk, about 1 MiB, so progress moves and the buffer stays small.
    let chunk_samples = (1 << 20) / size;
    let mut buf = vec![0u8; chunk_samples * size];
    control.report(0.0);
    while out.len() < count {
        let n = chunk_samples.min(count - out.len());
        if out.capacity() < out.len() + n {
            let target = (2 * out.capacity()).clamp(out.len() + n, count);
            out.try_reserve_exact(target - out.len())
                .map_err(|_| refused())?;
        }
        let want = n * size;
        let filled = read_full(&mut reader, &mut buf[..want]).map_err(|e| {
            if decode.compressed {
                crate::inflate::read_error(path, e)
            } else {
                IoError::io(path, "cannot read", e)
            }
        })?;
        if filled < want {
            return Err(IoError::bad_file(
                path,
                format!(
                    "truncated: the voxel data end after {} of {total_bytes} bytes",
                    out.len() * size + filled
                ),
            ));
        }
        let samples = buf[..want].chunks_exact(size);
        match (decode.dtype, decode.scale) {
            (DataType::F32, None) => {
                out.extend(samples.map(|c| f32::from_le_bytes(bytes(c, decode.endian))));
            }
            (dtype, None) => out.extend(samples.map(|c| value(c, dtype, decode.endian) as f32)),
            (dtype, Some((slope, inter))) => {
                out.extend(
                    samples.map(|c| (value(c, dtype, decode.endian) * slope + inter) as f32),
                );
            }
        }
        control.report(out.len() as f32 / count.max(1) as f32);
        if control.is_cancelled() {
            return Err(IoError::Cancelled {
                path: path.to_owned(),
            });
        }
    }
    if count == 0 {
        control.report(1.0);
    }
    Ok(out)
}

/// Fills `buf` as far as the stream goes; returns how many bytes were read.
fn read_full<R: Read>(reader: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match reader.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

/// Skips `n` bytes of a stream, failing as truncated when it ends first.
pub(crate) fn skip<R: Read>(path: &Path, reader: &mut R, n: u64, compressed: bool) -> Result<()> {
    let skipped = std::io::copy(&mut reader.take(n), &mut std::io::sink()).map_err(|e| {
        if compressed {
            crate::inflate::read_error(path, e)
        } else {
            IoError::io(path, "cannot read", e)
        }
    })?;
    if skipped < n {
        return Err(IoError::bad_file(
            path,
            format!("truncated: the file ends {skipped} bytes into a {n}-byte gap before the data"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_every_type_and_order() {
        let p = Path::new("t");
        let cases: [(DataType, Endian, Vec<u8>, f32); 8] = [
            (DataType::U8, Endian::Little, vec![200], 200.0),
            (DataType::I8, Endian::Little, vec![0xff], -1.0),
            (DataType::U16, Endian::Big, vec![0x01, 0x02], 258.0),
            (DataType::I16, Endian::Little, vec![0xfe, 0xff], -2.0),
            (
                DataType::I32,
                Endian::Big,
                vec![0xff, 0xff, 0xff, 0xfd],
                -3.0,
            ),
            (
                DataType::F32,
                Endian::Big,
                1.5f32.to_be_bytes().to_vec(),
                1.5,
            ),
            (
                DataType::F64,
                Endian::Little,
                (-0.25f64).to_le_bytes().to_vec(),
                -0.25,
            ),
            (
                DataType::U64,
                Endian::Little,
                7u64.to_le_bytes().to_vec(),
                7.0,
            ),
        ];
        for (dtype, endian, b, want) in cases {
            let d = Decode {
                dtype,
                endian,
                scale: None,
                compressed: false,
            };
            let v = read_samples(
                p,
                b.as_slice(),
                d,
                1,
                &Limits::system(),
                &ffp_core::Control::none(),
            )
            .unwrap();
            assert_eq!(v, [want], "{dtype:?}");
        }
        let d = Decode {
            dtype: DataType::I16,
            endian: Endian::Little,
            scale: Some((2.0, -1024.0)),
            compressed: false,
        };
        let v = read_samples(
            p,
            [10u8, 0, 0, 0].as_slice(),
            d,
            2,
            &Limits::system(),
            &Control::none(),
        )
        .unwrap();
        assert_eq!(v, [-1004.0, -1024.0]);
    }

    #[test]
    fn truncated_data_is_the_files_fault() {
        let d = Decode {
            dtype: DataType::U16,
            endian: Endian::Little,
            scale: None,
            compressed: false,
        };
        let err = read_samples(
            Path::new("f.raw"),
            [1u8, 2, 3].as_slice(),
            d,
            2,
            &Limits::system(),
            &Control::none(),
        )
        .unwrap_err();
        assert!(matches!(err, IoError::BadFile { .. }), "{err}");
        assert!(err.to_string().contains("after 3 of 4 bytes"), "{err}");
    }

    #[test]
    fn half_floats_decode_in_both_byte_orders() {
        // 1.0 = 0x3c00, -2.0 = 0xc000, 65504 (the largest half) = 0x7bff, 2^-24 (the smallest
        // subnormal) = 0x0001: exact in f32.
        let want = [1.0f32, -2.0, 65504.0, 2f32.powi(-24)];
        let le = [0x00u8, 0x3c, 0x00, 0xc0, 0xff, 0x7b, 0x01, 0x00];
        let be = [0x3cu8, 0x00, 0xc0, 0x00, 0x7b, 0xff, 0x00, 0x01];
        for (bytes, endian) in [(le, Endian::Little), (be, Endian::Big)] {
            let d = Decode {
                dtype: DataType::F16,
                endian,
                scale: None,
                compressed: false,
            };
            let got = read_samples(
                Path::new("f.raw"),
                bytes.as_slice(),
                d,
                4,
                &Limits::system(),
                &Control::none(),
            )
            .unwrap();
            assert_eq!(got, want, "{endian:?}");
        }
    }

    #[test]
    fn names_round_trip() {
        for t in [
            DataType::U8,
            DataType::I16,
            DataType::F16,
            DataType::F64,
            DataType::U64,
        ] {
            assert_eq!(DataType::parse(t.name()), Some(t));
        }
        assert_eq!(DataType::parse("float32"), Some(DataType::F32));
        assert_eq!(DataType::parse("complex"), None);
    }
}
