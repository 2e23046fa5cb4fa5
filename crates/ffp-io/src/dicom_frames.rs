//! A frame's pixel data checked against the DICOM header before a decoder sees it.
//!
//! dicom-rs's codec adapters (0.10) trust the compressed stream's own header: the JPEG and
//! JPEG 2000 adapters copy the decoded image into a buffer of `Rows x Columns`, so a stream
//! whose image is larger panics (a slice index out of range) and one whose image is smaller
//! leaves the rest of the frame zero, silently; and every decoder allocates what its stream
//! declares (up to 65535 x 65535 samples for JPEG and JPEG-LS, 2^32 x 2^32 for JPEG 2000) before
//! decoding. [`check_frame`] therefore finds the frame's bytes as the adapters do and reads the
//! header of its stream (JPEG's and JPEG-LS's start-of-frame segment, JPEG 2000's SIZ segment,
//! the RLE header) and refuses a frame whose size, component count or sample precision differ
//! from `Rows`, `Columns`, `SamplesPerPixel` and `BitsAllocated`. A frame that passes decodes
//! into exactly the buffer the header declares, which the reader checked against its memory
//! budget. Native (uncompressed) pixel data must hold every frame the header declares.

use dicom_dictionary_std::tags;
use dicom_object::DefaultDicomObject;

/// What a frame must be, from the DICOM header.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FrameShape {
    pub rows: u32,
    pub columns: u32,
    pub samples: u16,
    pub bits_allocated: u16,
    pub frames: u32,
}

/// The kind of stream a transfer syntax holds in its fragments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stream {
    Jpeg,
    JpegLs,
    Jpeg2000,
    Rle,
    /// Encapsulated uncompressed: the fragment is the samples.
    Raw,
    /// A transfer syntax not checked here (dicom-rs refuses it or has no decoder for it).
    Other,
}

fn stream(ts: &str) -> Stream {
    match ts {
        "1.2.840.10008.1.2.4.50"
        | "1.2.840.10008.1.2.4.51"
        | "1.2.840.10008.1.2.4.57"
        | "1.2.840.10008.1.2.4.70" => Stream::Jpeg,
        "1.2.840.10008.1.2.4.80" | "1.2.840.10008.1.2.4.81" => Stream::JpegLs,
        "1.2.840.10008.1.2.4.90"
        | "1.2.840.10008.1.2.4.91"
        | "1.2.840.10008.1.2.4.201"
        | "1.2.840.10008.1.2.4.202"
        | "1.2.840.10008.1.2.4.203" => Stream::Jpeg2000,
        "1.2.840.10008.1.2.5" => Stream::Rle,
        "1.2.840.10008.1.2.1.98" => Stream::Raw,
        _ => Stream::Other,
    }
}

/// Why a frame is refused, in one line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum FrameError {
    /// The frame contradicts the header or is damaged: the file's fault.
    Bad(String),
    /// A valid frame no decoder here reads (12-bit DCT JPEG).
    Unsupported(String),
}

impl From<String> for FrameError {
    fn from(s: String) -> Self {
        FrameError::Bad(s)
    }
}

/// Checks frame `frame` of `obj` against `shape`.
pub(crate) fn check_frame(
    obj: &DefaultDicomObject,
    frame: u32,
    shape: &FrameShape,
) -> Result<(), FrameError> {
    let Some(pixel) = obj.get(tags::PIXEL_DATA) else {
        return Err(FrameError::Bad("no pixel data".to_owned()));
    };
    let bytes_per_sample = usize::from(shape.bits_allocated.div_ceil(8));
    let frame_bytes = shape.rows as usize
        * shape.columns as usize
        * usize::from(shape.samples)
        * bytes_per_sample;
    let value = pixel.value();
    if let Some(p) = value.primitive() {
        let have = p.calculate_byte_len() as u64;
        let need = frame_bytes as u64 * u64::from(shape.frames);
        if have < need {
            return Err(FrameError::Bad(format!(
                "the pixel data hold {have} bytes, but {} frames of {} x {} samples of {} \
                 bytes need {need}",
                shape.frames, shape.columns, shape.rows, bytes_per_sample
            )));
        }
        return Ok(());
    }
    let (Some(fragments), Some(offsets)) = (value.fragments(), value.offset_table()) else {
        return Err(FrameError::Bad(
            "the pixel data element is a sequence".to_owned(),
        ));
    };
    let ts = obj.meta().transfer_syntax();
    let ts = ts.trim_end_matches(|c: char| c == '\0' || c.is_whitespace());
    let kind = stream(ts);
    // RLE holds each frame in exactly one fragment (PS3.5 G.5), and dicom-rs decodes fragment
    // `frame` alone whatever the offset table says.
    if kind == Stream::Rle && fragments.len() != shape.frames as usize {
        return Err(FrameError::Bad(format!(
            "RLE pixel data in {} fragments for {} frames (one per frame)",
            fragments.len(),
            shape.frames
        )));
    }
    let data = frame_data(fragments, offsets, frame, shape.frames)?;
    match kind {
        Stream::Jpeg => {
            let sof = jpeg(&data, shape, false)?;
            // jpeg-decoder (0.3) decodes DCT-based frames of 8-bit samples only.
            if sof.dct && sof.precision != 8 {
                return Err(FrameError::Unsupported(format!(
                    "{}-bit DCT JPEG (process 4, 1.2.840.10008.1.2.4.51): the JPEG decoder reads \
                     8-bit DCT and lossless JPEG only",
                    sof.precision
                )));
            }
            Ok(())
        }
        Stream::JpegLs => {
            jpeg(&data, shape, true)?;
            // CharLS (2.4) takes about ten seconds to refuse a 16 x 12 stream cut short without
            // a marker after it (it decodes on past the end of the buffer); with one it fails at
            // once. A JPEG-LS stream ends with EOI, before the fragment's even-length padding.
            let end = data.iter().rposition(|&b| b != 0).map_or(0, |p| p + 1);
            if !data[..end].ends_with(&[0xFF, 0xD9]) {
                return Err(FrameError::Bad(
                    "the JPEG-LS stream does not end with EOI (FFD9): it is cut short".to_owned(),
                ));
            }
            Ok(())
        }
        Stream::Jpeg2000 => jpeg2000(&data, shape).map_err(FrameError::Bad),
        Stream::Rle => rle(&data, shape).map_err(FrameError::Bad),
        Stream::Raw if data.len() < frame_bytes => Err(FrameError::Bad(format!(
            "frame {frame} has {} bytes, a frame of {} x {} needs {frame_bytes}",
            data.len(),
            shape.columns,
            shape.rows
        ))),
        Stream::Raw | Stream::Other => Ok(()),
    }
}

/// The bytes of frame `frame` of `frames`, as dicom-rs's adapters find them: one fragment per
/// frame when there are as many fragments as frames (or one fragment and one frame), else the
/// fragments from the frame's entry in the basic offset table (offsets count each fragment's
/// 8-byte item header) to the next frame's.
fn frame_data(
    fragments: &[Vec<u8>],
    offsets: &[u32],
    frame: u32,
    frames: u32,
) -> Result<Vec<u8>, String> {
    let k = frame as usize;
    if fragments.is_empty() {
        return Err("the pixel data have no fragments".to_owned());
    }
    if fragments.len() == frames as usize || (frames == 1 && fragments.len() == 1) {
        return Ok(fragments[k].clone());
    }
    if frames == 1 {
        return Ok(fragments.concat());
    }
    if offsets.len() < frames as usize {
        return Err(format!(
            "{frames} frames but {} fragments and {} offset table entries",
            fragments.len(),
            offsets.len()
        ));
    }
    let (start, end) = (
        u64::from(offsets[k]),
        offsets.get(k + 1).map_or(u64::MAX, |&o| u64::from(o)),
    );
    let mut at = 0_u64;
    let mut out = Vec::new();
    for f in fragments {
        if at >= start && at < end {
            out.extend_from_slice(f);
        }
        at += f.len() as u64 + 8;
    }
    if out.is_empty() {
        return Err(format!(
            "frame {frame}: its offset {start} points at no fragment"
        ));
    }
    Ok(out)
}

fn be16(b: &[u8], at: usize) -> Option<usize> {
    Some(usize::from(u16::from_be_bytes([
        *b.get(at)?,
        *b.get(at + 1)?,
    ])))
}

fn be32(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from(u32::from_be_bytes([
        *b.get(at)?,
        *b.get(at + 1)?,
        *b.get(at + 2)?,
        *b.get(at + 3)?,
    ])))
}

/// A JPEG start of frame: whether its process is DCT-based (not lossless), and its precision.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct StartOfFrame {
    dct: bool,
    precision: u16,
}

/// JPEG (ISO 10918) or JPEG-LS (ISO 14495): SOI, then segments up to the start of frame, whose
/// precision, lines, samples per line and component count must match the header.
fn jpeg(b: &[u8], shape: &FrameShape, ls: bool) -> Result<StartOfFrame, String> {
    let what = if ls { "JPEG-LS" } else { "JPEG" };
    if b.get(..2) != Some(&[0xFF, 0xD8]) {
        return Err(format!("the {what} stream does not start with SOI (FFD8)"));
    }
    let mut at = 2;
    loop {
        // Fill bytes (FF) may precede a marker.
        while b.get(at) == Some(&0xFF) && b.get(at + 1) == Some(&0xFF) {
            at += 1;
        }
        let (Some(&0xFF), Some(&marker)) = (b.get(at), b.get(at + 1)) else {
            return Err(format!(
                "the {what} stream ends or breaks at byte {at} before its start of frame"
            ));
        };
        let sof = if ls {
            marker == 0xF7
        } else {
            matches!(marker, 0xC0..=0xCF) && !matches!(marker, 0xC4 | 0xC8 | 0xCC)
        };
        if sof {
            let (Some(precision), Some(lines), Some(width), Some(&components)) = (
                b.get(at + 4),
                be16(b, at + 5),
                be16(b, at + 7),
                b.get(at + 9),
            ) else {
                return Err(format!("the {what} start of frame is cut short"));
            };
            image(
                what,
                width as u64,
                lines as u64,
                u16::from(components),
                u16::from(*precision),
                shape,
            )?;
            // SOF3, 7, 11 and 15 are the lossless processes.
            return Ok(StartOfFrame {
                dct: !ls && !matches!(marker, 0xC3 | 0xC7 | 0xCB | 0xCF),
                precision: u16::from(*precision),
            });
        }
        if marker == 0xD9 || marker == 0xDA {
            return Err(format!("the {what} stream has no start of frame"));
        }
        let Some(len) = be16(b, at + 2) else {
            return Err(format!("the {what} stream is cut inside a segment header"));
        };
        if len < 2 {
            return Err(format!("the {what} segment at byte {at} has length {len}"));
        }
        at += 2 + len;
    }
}

/// JPEG 2000 (ISO 15444-1): the codestream (bare, or inside a JP2 file's `jp2c` box) starts with
/// SOC and SIZ, whose image size (less its offsets), components, their precision and
/// subsampling must match the header; at most 65535 tiles (the codestream's own limit).
fn jpeg2000(b: &[u8], shape: &FrameShape) -> Result<(), String> {
    const SOC_SIZ: [u8; 4] = [0xFF, 0x4F, 0xFF, 0x51];
    let start = if b.starts_with(&SOC_SIZ) {
        0
    } else if b.get(4..8) == Some(b"jP  ") {
        match b
            .windows(8)
            .position(|w| &w[..4] == b"jp2c" && w[4..] == SOC_SIZ)
        {
            Some(p) => p + 4,
            None => return Err("the JP2 file holds no codestream".to_owned()),
        }
    } else {
        return Err("the JPEG 2000 stream does not start with SOC and SIZ (FF4F FF51)".to_owned());
    };
    let s = &b[start + 4..];
    let field = |at| be32(s, at).ok_or_else(|| "the JPEG 2000 SIZ segment is cut short".to_owned());
    let (x, y, x0, y0) = (field(4)?, field(8)?, field(12)?, field(16)?);
    let (tx, ty, tx0, ty0) = (field(20)?, field(24)?, field(28)?, field(32)?);
    let components = be16(s, 36).ok_or("the JPEG 2000 SIZ segment is cut short")?;
    if x <= x0 || y <= y0 || tx == 0 || ty == 0 || tx0 > x0 || ty0 > y0 {
        return Err(format!(
            "the JPEG 2000 SIZ segment declares an empty image or bad tiles ({x} x {y} from \
             {x0}, {y0}; tiles {tx} x {ty} from {tx0}, {ty0})"
        ));
    }
    let mut precision = 0;
    for c in 0..components.min(usize::from(u16::MAX)) {
        let at = 38 + 3 * c;
        let (Some(&ssiz), Some(&dx), Some(&dy)) = (s.get(at), s.get(at + 1), s.get(at + 2)) else {
            return Err("the JPEG 2000 SIZ segment is cut short".to_owned());
        };
        if dx != 1 || dy != 1 {
            return Err(format!(
                "JPEG 2000 component {c} is subsampled ({dx} x {dy}); DICOM wants none"
            ));
        }
        precision = precision.max(u16::from(ssiz & 0x7F) + 1);
    }
    image(
        "JPEG 2000",
        x - x0,
        y - y0,
        u16::try_from(components).unwrap_or(u16::MAX),
        precision,
        shape,
    )?;
    // Sizes are below 2^32 each, so the product cannot overflow when saturating.
    let tiles = (x - tx0)
        .div_ceil(tx)
        .saturating_mul((y - ty0).div_ceil(ty));
    if tiles > 65535 {
        return Err(format!(
            "the JPEG 2000 codestream declares {tiles} tiles (at most 65535)"
        ));
    }
    Ok(())
}

/// The image a stream declares against the header's.
fn image(
    what: &str,
    width: u64,
    height: u64,
    components: u16,
    precision: u16,
    shape: &FrameShape,
) -> Result<(), String> {
    if (width, height) != (u64::from(shape.columns), u64::from(shape.rows)) {
        return Err(format!(
            "the {what} stream holds a {width} x {height} image, the header says {} x {}",
            shape.columns, shape.rows
        ));
    }
    if components != shape.samples {
        return Err(format!(
            "the {what} stream has {components} components, the header says {} samples per pixel",
            shape.samples
        ));
    }
    if precision == 0 || precision > shape.bits_allocated {
        return Err(format!(
            "the {what} stream has {precision}-bit samples, the header allocates {} bits",
            shape.bits_allocated
        ));
    }
    // The JPEG and JPEG-LS decoders give one byte a sample up to 8 bits and two above, which
    // dicom-rs copies as they come into samples of BitsAllocated: 8-bit samples under a 16-bit
    // header would fill half the frame with byte pairs, silently.
    if what != "JPEG 2000" && (precision > 8) != (shape.bits_allocated > 8) {
        return Err(format!(
            "the {what} stream has {precision}-bit samples, which its decoder gives as {} a \
             sample, but the header allocates {} bits",
            if precision > 8 {
                "two bytes"
            } else {
                "one byte"
            },
            shape.bits_allocated
        ));
    }
    Ok(())
}

/// RLE Lossless (DICOM PS3.5 G): a 64-byte header of 16 little-endian words, the number of
/// segments (one per byte of a sample per sample) and their offsets, increasing, inside the
/// fragment.
fn rle(b: &[u8], shape: &FrameShape) -> Result<(), String> {
    let word = |k: usize| -> Option<u32> {
        Some(u32::from_le_bytes(
            b.get(4 * k..4 * k + 4)?.try_into().ok()?,
        ))
    };
    let Some(segments) = word(0) else {
        return Err(format!(
            "the RLE frame has {} bytes, less than its header",
            b.len()
        ));
    };
    let want = u32::from(shape.samples) * u32::from(shape.bits_allocated.div_ceil(8));
    if segments != want {
        return Err(format!(
            "the RLE frame has {segments} segments, the header needs {want}"
        ));
    }
    let mut starts = Vec::with_capacity(segments as usize + 1);
    let mut last = 63;
    for k in 1..=segments as usize {
        let offset = word(k).unwrap_or(0);
        if offset <= last || offset as usize >= b.len() {
            return Err(format!(
                "RLE segment {k} starts at byte {offset} of a {}-byte frame",
                b.len()
            ));
        }
        starts.push(offset as usize);
        last = offset;
    }
    starts.push(b.len());
    // dicom-rs (0.10) indexes each decoded segment up to Rows x Columns without checking its
    // length (a panic, found by the read_dicom_codecs fuzz target), so each must decode to that.
    let need = shape.rows as usize * shape.columns as usize;
    for (k, w) in starts.windows(2).enumerate() {
        let got = packbits_len(&b[w[0]..w[1]]);
        if got < need {
            return Err(format!(
                "RLE segment {} decodes to {got} bytes, a {} x {} frame needs {need}",
                k + 1,
                shape.columns,
                shape.rows
            ));
        }
    }
    Ok(())
}

/// The bytes the PackBits segment `segment` decodes to, as dicom-rs's reader decodes it (a
/// literal run cut short gives the bytes present; a repeat run without its byte, none).
fn packbits_len(segment: &[u8]) -> usize {
    let (mut at, mut out) = (0, 0_usize);
    while let Some(&h) = segment.get(at) {
        let h = h as i8;
        at += 1;
        if h >= 0 {
            let n = (h as usize + 1).min(segment.len() - at);
            out += n;
            at += n;
        } else if h != -128 {
            if at >= segment.len() {
                break;
            }
            out += (1 - isize::from(h)) as usize;
            at += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHAPE: FrameShape = FrameShape {
        rows: 12,
        columns: 16,
        samples: 1,
        bits_allocated: 16,
        frames: 1,
    };

    /// SOI, an APP0 segment, then a start of frame of `marker` for `width x lines`.
    fn jpeg_head(marker: u8, precision: u8, lines: u16, width: u16) -> Vec<u8> {
        let mut b = vec![
            0xFF, 0xD8, 0xFF, 0xE0, 0, 4, 1, 2, 0xFF, marker, 0, 11, precision,
        ];
        b.extend_from_slice(&lines.to_be_bytes());
        b.extend_from_slice(&width.to_be_bytes());
        b.extend_from_slice(&[1, 1, 0x11, 0]);
        b
    }

    #[test]
    fn jpeg_start_of_frame_is_checked() {
        let lossless = StartOfFrame {
            dct: false,
            precision: 16,
        };
        assert_eq!(
            jpeg(&jpeg_head(0xC3, 16, 12, 16), &SHAPE, false),
            Ok(lossless)
        );
        let extended = jpeg(&jpeg_head(0xC1, 12, 12, 16), &SHAPE, false).unwrap();
        assert!(extended.dct && extended.precision == 12);
        assert!(jpeg(&jpeg_head(0xF7, 12, 12, 16), &SHAPE, true).is_ok());
        let e = jpeg(&jpeg_head(0xC0, 8, 600, 800), &SHAPE, false).unwrap_err();
        assert!(e.contains("800 x 600") && e.contains("16 x 12"), "{e}");
        let e = jpeg(&jpeg_head(0xC3, 17, 12, 16), &SHAPE, false).unwrap_err();
        assert!(e.contains("17-bit"), "{e}");
        let e = jpeg(&jpeg_head(0xC3, 8, 12, 16), &SHAPE, false).unwrap_err();
        assert!(e.contains("one byte a sample"), "{e}");
        // A JPEG-LS stream looks for SOF55 only; a DHT (C4) is no start of frame.
        assert!(jpeg(&jpeg_head(0xC4, 8, 12, 16), &SHAPE, false).is_err());
        assert!(jpeg(&jpeg_head(0xC3, 16, 12, 16), &SHAPE, true).is_err());
        let cut = jpeg_head(0xC3, 16, 12, 16);
        for n in 0..cut.len() - 4 {
            assert!(jpeg(&cut[..n], &SHAPE, false).is_err(), "cut at {n}");
        }
    }

    fn siz(x: u32, y: u32, tile: u32, ssiz: u8) -> Vec<u8> {
        let mut b = vec![0xFF, 0x4F, 0xFF, 0x51, 0, 41, 0, 0];
        for v in [x, y, 0, 0, tile, tile, 0, 0] {
            b.extend_from_slice(&v.to_be_bytes());
        }
        b.extend_from_slice(&[0, 1, ssiz, 1, 1]);
        b
    }

    #[test]
    fn jpeg2000_siz_is_checked() {
        assert_eq!(jpeg2000(&siz(16, 12, 16, 0x8B), &SHAPE), Ok(()));
        let e = jpeg2000(&siz(1 << 30, 12, 1 << 30, 15), &SHAPE).unwrap_err();
        assert!(e.contains("1073741824 x 12"), "{e}");
        // 1 x 1 tiles: 192 of them are legal, 2^24 are not.
        assert_eq!(jpeg2000(&siz(16, 12, 1, 15), &SHAPE), Ok(()));
        let big = FrameShape {
            rows: 4096,
            columns: 4096,
            ..SHAPE
        };
        let e = jpeg2000(&siz(4096, 4096, 1, 15), &big).unwrap_err();
        assert!(e.contains("16777216 tiles"), "{e}");
        assert!(jpeg2000(&siz(16, 12, 16, 0x8F), &SHAPE).is_ok());
        assert!(jpeg2000(&siz(16, 12, 16, 0x10), &SHAPE).is_err());
        let full = siz(16, 12, 16, 15);
        for n in 0..full.len() {
            assert!(jpeg2000(&full[..n], &SHAPE).is_err(), "cut at {n}");
        }
    }

    #[test]
    fn packbits_lengths_are_counted_as_decoded() {
        // Literal of 3, repeat of 5, no-op, literal of 2 cut to 1.
        assert_eq!(packbits_len(&[2, 1, 2, 3, 0xFC, 9, 0x80, 1, 7]), 9);
        assert_eq!(packbits_len(&[0xFC]), 0);
        assert_eq!(packbits_len(&[]), 0);
    }

    #[test]
    fn rle_header_is_checked() {
        // Two segments (16-bit samples), each a repeat run of 128 then one of 64: 192 bytes, a
        // 16 x 12 frame's.
        let mut b = vec![0u8; 72];
        b[0] = 2;
        b[4] = 64;
        b[8] = 68;
        b[64..72].copy_from_slice(&[0x81, 7, 0xC1, 7, 0x81, 7, 0xC1, 7]);
        assert_eq!(rle(&b, &SHAPE), Ok(()));
        // A segment that decodes short.
        let mut short = b.clone();
        short[66] = 0xC2;
        assert!(
            rle(&short, &SHAPE)
                .unwrap_err()
                .contains("decodes to 191 bytes")
        );
        b[8] = 200;
        assert!(rle(&b, &SHAPE).is_err());
        b[0] = 1;
        assert!(rle(&b, &SHAPE).unwrap_err().contains("needs 2"));
        assert!(rle(&b[..3], &SHAPE).is_err());
    }

    #[test]
    fn frames_are_found_as_the_adapters_find_them() {
        let f = vec![vec![1u8; 4], vec![2; 6], vec![3; 2]];
        // One fragment per frame.
        assert_eq!(frame_data(&f, &[], 1, 3).unwrap(), vec![2; 6]);
        // One frame in several fragments.
        assert_eq!(frame_data(&f, &[], 0, 1).unwrap().len(), 12);
        // Two frames by the offset table: [0, 4 + 8) and [12 + 6 + 8, ...).
        let two = frame_data(&f, &[0, 26], 1, 2).unwrap();
        assert_eq!(two, vec![3; 2]);
        assert_eq!(frame_data(&f, &[0, 26], 0, 2).unwrap().len(), 10);
        assert!(frame_data(&f, &[0], 1, 2).is_err());
        assert!(frame_data(&f, &[0, 9999], 1, 2).is_err());
        assert!(frame_data(&[], &[], 0, 1).is_err());
    }
}
