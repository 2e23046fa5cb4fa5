//! Compressed voxel data (gzip members, a zlib stream) read to their very end, so that the
//! checksums are verified and nothing is left over.
//!
//! flate2's decoders check the gzip CRC-32 and length (ISIZE), or zlib's Adler-32, only when the
//! stream is read to its end; a reader that stops after the bytes it needs takes a corrupt file
//! for a good one. So every compressed read here ends with [`finish`]: it reads what the header
//! declares beyond the samples (later volumes), then requires the compressed data to end exactly
//! there, at the end of the last gzip member or of the zlib stream, and the file to end with them.
//!
//! Before the samples are allocated, [`check_before_inflating`] compares what the header declares
//! with what the file could hold: deflate expands at most 1032:1, so a tiny file declaring
//! gigabytes is refused at once instead of after inflating gigabytes. A file that could hold its
//! data only at a ratio real volumes seldom reach (above 64:1) is first inflated once to its end
//! without keeping anything, so that one whose data end early or fail a checksum is refused
//! before gigabytes are allocated for it.

use std::io::{BufRead, ErrorKind, Read};
use std::path::Path;

use flate2::bufread::{GzDecoder, ZlibDecoder};

use crate::{IoError, Result};

/// Deflate's largest expansion: a 258-byte match coded in 2 bits (one each for the length and
/// the distance symbol) is 1032 bytes out per byte in; no deflate stream does better, so `n`
/// compressed bytes never hold more than `1032 n` (gzip and zlib add headers, which only lower it).
pub(crate) const DEFLATE_MAX_RATIO: u64 = 1032;

/// The compressed formats the readers meet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Format {
    /// RFC 1952: one or more members, each with a CRC-32 and the length mod 2^32.
    Gzip,
    /// RFC 1950: one stream with an Adler-32 (MetaImage `CompressedData`).
    Zlib,
}

impl Format {
    fn name(self) -> &'static str {
        match self {
            Self::Gzip => "gzip",
            Self::Zlib => "zlib",
        }
    }
}

/// Declared-to-compressed ratios above this are rare in real volumes (CT and MR compress about
/// 2-10:1, label maps and masks up to a few hundred): such a stream is verified before its samples
/// are allocated. Streams this compressible inflate fast, so the extra pass costs little.
pub(crate) const VERIFY_FIRST_RATIO: u64 = 64;

/// Checks, before the samples are allocated, that `compressed` bytes of deflate data can hold the
/// `declared` bytes the header describes (everything the decompressed stream must hold; `detail`
/// says how they add up). Where they could only at a ratio above [`VERIFY_FIRST_RATIO`], the
/// stream is inflated once to its end from `fresh()` (a new reader at the first compressed
/// byte), keeping nothing, and must hold exactly `declared` bytes with good checksums.
///
/// # Errors
/// [`IoError::BadFile`] naming both byte counts, or what [`finish`] finds wrong.
pub(crate) fn check_before_inflating<R: BufRead>(
    path: &Path,
    format: Format,
    declared: u64,
    detail: &str,
    compressed: u64,
    fresh: impl FnOnce() -> Result<R>,
) -> Result<()> {
    let most = compressed.saturating_mul(DEFLATE_MAX_RATIO);
    if declared > most {
        return Err(IoError::bad_file(
            path,
            format!(
                "the header declares {declared} bytes{detail}, but {compressed} compressed bytes \
                 can hold at most {most} (deflate expands at most {DEFLATE_MAX_RATIO}:1)"
            ),
        ));
    }
    if declared > compressed.saturating_mul(VERIFY_FIRST_RATIO) {
        finish(path, &mut Inflate::new(format, fresh()?), declared, detail)?;
    }
    Ok(())
}

enum State<R> {
    Gzip(GzDecoder<R>),
    Zlib(ZlibDecoder<R>),
    /// The compressed data ended where the file does.
    Done,
    /// An error was returned; reading on returns it again (a decoder is not resumable).
    Failed,
}

/// A decompressing reader that returns end-of-stream only at the end of the last gzip member (or
/// the zlib stream) when the file ends there too. Every member's checksum is checked as it ends
/// (by flate2); bytes after the compressed data are an [`ErrorKind::InvalidData`] error.
pub(crate) struct Inflate<R: BufRead> {
    format: Format,
    state: State<R>,
    /// Decompressed bytes returned so far.
    out: u64,
}

impl<R: BufRead> Inflate<R> {
    /// Starts decompressing `inner`, positioned at the first byte of the compressed data.
    pub(crate) fn new(format: Format, inner: R) -> Self {
        let state = match format {
            Format::Gzip => State::Gzip(GzDecoder::new(inner)),
            Format::Zlib => State::Zlib(ZlibDecoder::new(inner)),
        };
        Self {
            format,
            state,
            out: 0,
        }
    }

    /// Decompressed bytes returned so far.
    pub(crate) fn position(&self) -> u64 {
        self.out
    }

    fn trailing(&self, inner: &mut R) -> std::io::Error {
        let n = std::io::copy(inner, &mut std::io::sink()).unwrap_or(0);
        std::io::Error::new(
            ErrorKind::InvalidData,
            format!(
                "{n} bytes of garbage after the end of the {} data",
                self.format.name()
            ),
        )
    }

    /// One read; on any error but `Interrupted` the state is left `Failed`.
    fn read_inner(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        loop {
            match std::mem::replace(&mut self.state, State::Failed) {
                State::Gzip(mut d) => {
                    let n = match d.read(buf) {
                        Ok(n) => n,
                        Err(e) => {
                            if e.kind() == ErrorKind::Interrupted {
                                self.state = State::Gzip(d);
                            }
                            return Err(e);
                        }
                    };
                    if n > 0 || buf.is_empty() {
                        self.state = State::Gzip(d);
                        return Ok(n);
                    }
                    // A member ended with its CRC-32 and length checked: another member, the
                    // end of the file, or garbage follows.
                    let mut inner = d.into_inner();
                    let rest = inner.fill_buf()?;
                    if rest.is_empty() {
                        self.state = State::Done;
                    } else if rest.starts_with(&[0x1f, 0x8b]) {
                        self.state = State::Gzip(GzDecoder::new(inner));
                    } else {
                        return Err(self.trailing(&mut inner));
                    }
                }
                State::Zlib(mut d) => {
                    let n = match d.read(buf) {
                        Ok(n) => n,
                        Err(e) => {
                            if e.kind() == ErrorKind::Interrupted {
                                self.state = State::Zlib(d);
                            }
                            return Err(e);
                        }
                    };
                    if n > 0 || buf.is_empty() {
                        self.state = State::Zlib(d);
                        return Ok(n);
                    }
                    // The stream ended with its Adler-32 checked; the file must end too.
                    let mut inner = d.into_inner();
                    if !inner.fill_buf()?.is_empty() {
                        return Err(self.trailing(&mut inner));
                    }
                    self.state = State::Done;
                }
                State::Done => {
                    self.state = State::Done;
                    return Ok(0);
                }
                State::Failed => {
                    return Err(std::io::Error::new(
                        ErrorKind::InvalidData,
                        "the compressed data failed earlier",
                    ));
                }
            }
        }
    }
}

impl<R: BufRead> Read for Inflate<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.read_inner(buf)?;
        self.out += n as u64;
        Ok(n)
    }
}

/// The error for a failed read of compressed data: the stream ending early is truncation, bad
/// data or checksums are corruption (both the file's fault); anything else is the file system's.
pub(crate) fn read_error(path: &Path, e: std::io::Error) -> IoError {
    match e.kind() {
        ErrorKind::UnexpectedEof => IoError::bad_file(
            path,
            format!("truncated: the compressed data end early ({e})"),
        ),
        ErrorKind::InvalidData | ErrorKind::InvalidInput => {
            IoError::bad_file(path, format!("corrupt compressed data: {e}"))
        }
        _ => IoError::io(path, "cannot read", e),
    }
}

/// Reads the rest of a compressed stream whose first `stream.position()` bytes were used: the
/// bytes up to `declared` (all the header describes: later volumes of a 4D file too), which must
/// be there, and then the end, which must come right after them. Reading to the end is what makes
/// flate2 check the last checksum. `detail` (e.g. " (byte skip 0 + 480)") ends the messages.
///
/// # Errors
/// [`IoError::BadFile`] when the data end before `declared` bytes, hold more, fail a checksum or
/// are followed by garbage; [`IoError::Io`] when reading fails.
pub(crate) fn finish<R: BufRead>(
    path: &Path,
    stream: &mut Inflate<R>,
    declared: u64,
    detail: &str,
) -> Result<()> {
    let rest = declared.saturating_sub(stream.position());
    let got = std::io::copy(&mut stream.by_ref().take(rest), &mut std::io::sink())
        .map_err(|e| read_error(path, e))?;
    if got < rest {
        return Err(IoError::bad_file(
            path,
            format!(
                "truncated: the compressed data end after {} of the {declared} bytes the header \
                 declares{detail}",
                stream.position()
            ),
        ));
    }
    let mut one = [0u8; 1];
    let more = loop {
        match stream.read(&mut one) {
            Ok(n) => break n,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(read_error(path, e)),
        }
    };
    if more > 0 {
        return Err(IoError::bad_file(
            path,
            format!(
                "the compressed data hold more than the {declared} bytes the header \
                 declares{detail}"
            ),
        ));
    }
    Ok(())
}

/// Reads a compressed stream to its end, up to `limit` decompressed bytes in all, whatever it
/// holds (a NIfTI pair's `.hdr.gz`, whose extensions the reader does not parse), so that its
/// checksums are still checked. The limit bounds the work a small file can cause.
///
/// # Errors
/// As [`finish`], except that any length up to `limit` is accepted.
pub(crate) fn drain<R: BufRead>(path: &Path, stream: &mut Inflate<R>, limit: u64) -> Result<()> {
    let rest = limit.saturating_sub(stream.position()).saturating_add(1);
    std::io::copy(&mut stream.by_ref().take(rest), &mut std::io::sink())
        .map_err(|e| read_error(path, e))?;
    if stream.position() > limit {
        return Err(IoError::bad_file(
            path,
            format!("the compressed data hold more than {limit} bytes"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use super::*;

    fn gzip(data: &[u8]) -> Vec<u8> {
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        e.write_all(data).unwrap();
        e.finish().unwrap()
    }

    fn zlib(data: &[u8]) -> Vec<u8> {
        let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        e.write_all(data).unwrap();
        e.finish().unwrap()
    }

    fn read_all(format: Format, bytes: &[u8], declared: u64) -> Result<Vec<u8>> {
        let p = Path::new("t.gz");
        let mut s = Inflate::new(format, bytes);
        let mut head = vec![0u8; 10];
        s.read_exact(&mut head).map_err(|e| read_error(p, e))?;
        finish(p, &mut s, declared, "")?;
        Ok(head)
    }

    #[test]
    fn members_are_read_in_turn_and_must_end_with_the_file() {
        let data: Vec<u8> = (0..=255).collect();
        let mut two = gzip(&data[..100]);
        two.extend(gzip(&data[100..]));
        assert_eq!(read_all(Format::Gzip, &two, 256).unwrap(), &data[..10]);

        let mut garbage = gzip(&data);
        garbage.extend_from_slice(b"\0\0\0junk");
        let e = read_all(Format::Gzip, &garbage, 256).unwrap_err();
        assert!(e.to_string().contains("7 bytes of garbage"), "{e}");

        let mut z = zlib(&data);
        assert_eq!(read_all(Format::Zlib, &z, 256).unwrap(), &data[..10]);
        z.push(0);
        let e = read_all(Format::Zlib, &z, 256).unwrap_err();
        assert!(e.to_string().contains("1 bytes of garbage"), "{e}");
    }

    #[test]
    fn length_must_match_the_declared_bytes() {
        let data = vec![7u8; 300];
        let e = read_all(Format::Gzip, &gzip(&data), 301).unwrap_err();
        assert!(e.to_string().contains("after 300 of the 301 bytes"), "{e}");
        let e = read_all(Format::Zlib, &zlib(&data), 299).unwrap_err();
        assert!(e.to_string().contains("more than the 299 bytes"), "{e}");
    }

    fn check(declared: u64, compressed: &[u8]) -> Result<()> {
        let len = compressed.len() as u64;
        check_before_inflating(Path::new("t.gz"), Format::Gzip, declared, "", len, || {
            Ok(compressed)
        })
    }

    #[test]
    fn ratio_bound() {
        let p = Path::new("t.nii.gz");
        let never = || -> Result<&[u8]> { panic!("no verification below 64:1") };
        assert!(check_before_inflating(p, Format::Gzip, 64 * 20, "", 20, never).is_ok());
        let e = check_before_inflating(p, Format::Gzip, 1032 * 20 + 1, "", 20, never).unwrap_err();
        assert!(e.to_string().contains("at most 20640"), "{e}");
        // Real deflate stays below the bound even on the most compressible input, and such a
        // stream is verified whole first.
        let zeros = vec![0u8; 1 << 22];
        let z = gzip(&zeros);
        assert!(zeros.len() > 64 * z.len());
        check(zeros.len() as u64, &z).unwrap();
        let e = check(zeros.len() as u64 + 1, &z).unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
        let e = check(zeros.len() as u64 - 1, &z).unwrap_err();
        assert!(e.to_string().contains("hold more"), "{e}");
        let mut bad = z.clone();
        let crc_at = bad.len() - 8;
        bad[crc_at] ^= 1;
        let e = check(zeros.len() as u64, &bad).unwrap_err();
        assert!(e.to_string().contains("checksum"), "{e}");
    }
}
