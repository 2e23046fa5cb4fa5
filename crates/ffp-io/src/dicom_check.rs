//! Declared lengths checked against the file before dicom-rs opens it.
//!
//! dicom-rs (0.10) allocates every value by the length its header declares, and zero-fills it,
//! before reading it (`dicom-parser`'s `StatefulDecoder::read_value_*`, the fragments of
//! encapsulated pixel data, `dicom-object`'s `FileMetaTable` for the meta group's UIDs): a header
//! of a dozen bytes declaring a value of 4 GiB has it allocate and touch 4 GiB, past
//! `FFP_MEMORY_LIMIT`, before the read fails at the end of the file. So a damaged 1 KiB file in a
//! folder cost a second and a gigabyte and a half (the `read_dicom` fuzz target ran 3 inputs a
//! second), and could exhaust the memory of a smaller machine.
//!
//! [`check`] reads the file first with the tokenizer dicom-rs opens it with (`DataSetReader`, on
//! the same transfer syntax and options; the meta group as `FileMetaTable` reads it) and refuses
//! it when a length declared for a value exceeds the bytes left after its header. A value that
//! passes is at most that long, so the check, and the open after it, allocate no more than the
//! file holds. A file the tokenizer cannot read is let through: dicom-rs then fails on it at the
//! same point with its own message.

use std::cell::Cell;
use std::fs::File;
use std::io::{self, BufReader, Read, Seek, SeekFrom};
use std::path::Path;
use std::rc::Rc;

use dicom_dictionary_std::tags;
use dicom_encoding::Codec;
use dicom_encoding::decode::Decode;
use dicom_encoding::transfer_syntax::{TransferSyntax, TransferSyntaxIndex};
use dicom_object::Tag;
use dicom_parser::dataset::read::DataSetReaderOptions;
use dicom_parser::dataset::{DataSetReader, DataToken};
use dicom_transfer_syntax_registry::TransferSyntaxRegistry;

/// A reader that counts the bytes read through it, in a counter shared with its owner.
struct Counted<R> {
    inner: R,
    count: Rc<Cell<u64>>,
}

impl<R: Read> Read for Counted<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.count.set(self.count.get() + n as u64);
        Ok(n)
    }
}

/// Checks the lengths the DICOM file at `path` declares, up to the first top-level element at or
/// after `until` (as `OpenFileOptions::read_until` stops) or to its end. `Err` says why the file
/// is refused: a value declared longer than the rest of the file (for a deflated data set, the
/// rest of its inflated stream).
pub(crate) fn check(path: &Path, until: Option<Tag>) -> Result<(), String> {
    let Ok(file) = File::open(path) else {
        return Ok(());
    };
    let Ok(size) = file.metadata().map(|m| m.len()) else {
        return Ok(());
    };
    let mut r = BufReader::new(file);
    // The preamble, as dicom-object detects it: `DICM` at 128, else at 0; else it is not DICOM.
    let mut head = [0u8; 132];
    let n = read_up_to(&mut r, &mut head);
    let start = if n >= 132 && &head[128..] == b"DICM" {
        132
    } else if n >= 4 && &head[..4] == b"DICM" {
        4
    } else {
        return Ok(());
    };
    if r.seek(SeekFrom::Start(start)).is_err() {
        return Ok(());
    }
    let Some((uid, at)) = meta_group(&mut r, start, size)? else {
        return Ok(());
    };
    let Some(ts) = TransferSyntaxRegistry.get(&uid) else {
        return Ok(());
    };
    match ts.codec() {
        Codec::Dataset(Some(adapter)) => {
            // Deflated: lengths count inflated bytes, so count those first (keeping nothing).
            // A stream that fails part way counts what inflated before the failure, which is
            // all dicom-rs reads of it.
            let inflated = Rc::new(Cell::new(0));
            let mut counted = Counted {
                inner: adapter.adapt_reader(Box::new(&mut r)),
                count: Rc::clone(&inflated),
            };
            let _ = io::copy(&mut counted, &mut io::sink());
            drop(counted);
            if r.seek(SeekFrom::Start(at)).is_err() {
                return Ok(());
            }
            data_set(adapter.adapt_reader(Box::new(r)), ts, inflated.get(), until)
        }
        Codec::Dataset(None) => Ok(()),
        _ => data_set(r, ts, size - at, until),
    }
}

/// Reads into `buf` until it is full or the file ends; the bytes read.
fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> usize {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) | Err(_) => break,
            Ok(k) => n += k,
        }
    }
    n
}

/// The file meta group from offset `at` (after the magic) of a file of `size` bytes, read as
/// `FileMetaTable::read_from` reads it: the transfer syntax UID (trimmed as dicom-object trims it)
/// and the offset of the data set, or `None` where dicom-rs would fail.
fn meta_group(r: &mut impl Read, mut at: u64, size: u64) -> Result<Option<(String, u64)>, String> {
    let decoder = dicom_encoding::decode::file_header_decoder();
    let Ok((header, bytes)) = decoder.decode_header(r) else {
        return Ok(None);
    };
    if header.tag != Tag(0x0002, 0x0000) || header.len.get() != Some(4) {
        return Ok(None);
    }
    let mut word = [0u8; 4];
    if r.read_exact(&mut word).is_err() {
        return Ok(None);
    }
    at += bytes as u64 + 4;
    let group_length = u32::from_le_bytes(word);
    let mut read = 0_u32;
    let mut uid = None;
    while read < group_length {
        let Ok((header, bytes)) = decoder.decode_header(r) else {
            return Ok(None);
        };
        at += bytes as u64;
        let Some(len) = header.len.get() else {
            return Ok(None);
        };
        overlong(header.tag, len, size - at)?;
        if header.tag == tags::TRANSFER_SYNTAX_UID {
            let mut value = vec![0; len as usize];
            if r.read_exact(&mut value).is_err() {
                return Ok(None);
            }
            let text = String::from_utf8_lossy(&value);
            uid = Some(
                text.trim_end_matches(|c: char| c.is_whitespace() || c == '\0')
                    .to_owned(),
            );
        } else if io::copy(&mut r.take(u64::from(len)), &mut io::sink()).ok() != Some(len.into()) {
            return Ok(None);
        }
        at += u64::from(len);
        read = read
            .saturating_add(u32::try_from(bytes).unwrap_or(u32::MAX))
            .saturating_add(len);
    }
    Ok(uid.map(|u| (u, at)))
}

/// The data set in `source` (`size` bytes long), token by token as dicom-object reads it.
fn data_set<R: Read>(
    source: R,
    ts: &TransferSyntax,
    size: u64,
    until: Option<Tag>,
) -> Result<(), String> {
    let count = Rc::new(Cell::new(0));
    let source = Counted {
        inner: source,
        count: Rc::clone(&count),
    };
    let Ok(mut tokens) =
        DataSetReader::new_with_ts_options(source, ts, DataSetReaderOptions::default())
    else {
        return Ok(());
    };
    let left = || size.saturating_sub(count.get());
    let stop = |depth: usize, tag: Tag| depth == 0 && until.is_some_and(|t| t <= tag);
    // Sequences open around the next token; whether it is the pixel data's fragment sequence.
    let mut depth = 0_usize;
    let mut pixel = false;
    // An error ends the check: dicom-rs fails there too, having read no further.
    while let Some(Ok(token)) = tokens.next() {
        match token {
            // The next token reads the value (or, in the pixel data, the fragment).
            DataToken::ElementHeader(h) => {
                if stop(depth, h.tag) {
                    return Ok(());
                }
                if let Some(len) = h.len.get() {
                    overlong(h.tag, len, left())?;
                }
            }
            DataToken::ItemStart { len } if pixel => {
                if let Some(len) = len.get() {
                    overlong(tags::PIXEL_DATA, len, left())?;
                }
            }
            DataToken::SequenceStart { tag, .. } => {
                if stop(depth, tag) {
                    return Ok(());
                }
                depth += 1;
            }
            DataToken::PixelSequenceStart => {
                if stop(depth, tags::PIXEL_DATA) {
                    return Ok(());
                }
                depth += 1;
                pixel = true;
            }
            DataToken::SequenceEnd => {
                depth = depth.saturating_sub(1);
                pixel = false;
            }
            _ => {}
        }
    }
    Ok(())
}

/// `Err` when a value of `len` bytes does not fit in the `left` bytes after its header.
fn overlong(tag: Tag, len: u32, left: u64) -> Result<(), String> {
    if u64::from(len) > left {
        Err(format!(
            "element {tag} declares a value of {len} bytes, but only {left} follow its header"
        ))
    } else {
        Ok(())
    }
}
