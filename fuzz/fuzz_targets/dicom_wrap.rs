//! Wraps fuzzer bytes into a well-formed DICOM file, so that mutations reach the pixel data
//! decoders and the multi-frame code instead of dying in the header. Shared by the
//! `read_dicom_codecs` target and the corpus replay test of ffp-io (`tests/fuzz_corpus.rs`).
//!
//! Input layout: byte 0 picks the transfer syntax ([`SYNTAXES`]); byte 1 holds flags (bit 0:
//! 16-bit samples, else 8; bit 1: signed; bits 2-3: frames - 1; bit 4: a basic offset table;
//! bit 5: shuffled per-frame positions); bytes 2 and 3 are columns - 1 and rows - 1 (modulo 64);
//! the rest are the frames' streams separated by [`SEPARATOR`] (for the native syntax, the pixel
//! data). Files with more than one frame are enhanced CT: one per-frame functional group per
//! frame with its position, shared orientation and pixel measures.

/// The transfer syntaxes byte 0 picks from (modulo their count).
pub const SYNTAXES: [&str; 11] = [
    "1.2.840.10008.1.2.4.50",
    "1.2.840.10008.1.2.4.51",
    "1.2.840.10008.1.2.4.57",
    "1.2.840.10008.1.2.4.70",
    "1.2.840.10008.1.2.4.80",
    "1.2.840.10008.1.2.4.81",
    "1.2.840.10008.1.2.4.90",
    "1.2.840.10008.1.2.4.91",
    "1.2.840.10008.1.2.5",
    "1.2.840.10008.1.2.1.98",
    "1.2.840.10008.1.2.1",
];

/// Separates the frames' streams in the input.
pub const SEPARATOR: &[u8] = b"FRAME|";

const ENHANCED_CT: &str = "1.2.840.10008.5.1.4.1.1.2.1";
const CT: &str = "1.2.840.10008.5.1.4.1.1.2";

fn element(out: &mut Vec<u8>, group: u16, elem: u16, vr: &[u8; 2], value: &[u8]) {
    let mut value = value.to_vec();
    if value.len() % 2 == 1 {
        value.push(if vr == b"UI" || vr == b"OB" { 0 } else { b' ' });
    }
    out.extend_from_slice(&group.to_le_bytes());
    out.extend_from_slice(&elem.to_le_bytes());
    out.extend_from_slice(vr);
    if matches!(vr, b"OB" | b"OW" | b"SQ" | b"UN" | b"UT") {
        out.extend_from_slice(&[0, 0]);
        out.extend_from_slice(&(value.len() as u32).to_le_bytes());
    } else {
        out.extend_from_slice(&(value.len() as u16).to_le_bytes());
    }
    out.extend_from_slice(&value);
}

fn us(out: &mut Vec<u8>, group: u16, elem: u16, v: u16) {
    element(out, group, elem, b"US", &v.to_le_bytes());
}

/// A sequence of undefined length holding `items` (each already encoded), items of undefined
/// length too.
fn sequence(out: &mut Vec<u8>, group: u16, elem: u16, items: &[Vec<u8>]) {
    out.extend_from_slice(&group.to_le_bytes());
    out.extend_from_slice(&elem.to_le_bytes());
    out.extend_from_slice(b"SQ\0\0");
    out.extend_from_slice(&u32::MAX.to_le_bytes());
    for item in items {
        out.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0]);
        out.extend_from_slice(&u32::MAX.to_le_bytes());
        out.extend_from_slice(item);
        out.extend_from_slice(&[0xFE, 0xFF, 0x0D, 0xE0, 0, 0, 0, 0]);
    }
    out.extend_from_slice(&[0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]);
}

fn item_with(f: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let mut v = Vec::new();
    f(&mut v);
    v
}

fn split<'a>(mut data: &'a [u8], sep: &[u8]) -> Vec<&'a [u8]> {
    let mut out = Vec::new();
    while let Some(p) = data.windows(sep.len()).position(|w| w == sep) {
        out.push(&data[..p]);
        data = &data[p + sep.len()..];
    }
    out.push(data);
    out
}

/// The DICOM file for fuzzer input `data` (see the module docs).
pub fn wrap(data: &[u8]) -> Vec<u8> {
    let get = |k: usize| data.get(k).copied().unwrap_or(0);
    let ts = SYNTAXES[usize::from(get(0)) % SYNTAXES.len()];
    let flags = get(1);
    let bits: u16 = if flags & 1 == 1 { 16 } else { 8 };
    let signed = u16::from(flags & 2 == 2);
    let frames = usize::from((flags >> 2) & 3) + 1;
    let offset_table = flags & 16 == 16;
    let shuffled = flags & 32 == 32;
    let columns = u16::from(get(2) % 64) + 1;
    let rows = u16::from(get(3) % 64) + 1;
    let body = data.get(4..).unwrap_or(&[]);
    let sop = if frames > 1 { ENHANCED_CT } else { CT };

    let mut meta = Vec::new();
    element(&mut meta, 0x0002, 0x0001, b"OB", &[0, 1]);
    element(&mut meta, 0x0002, 0x0002, b"UI", sop.as_bytes());
    element(&mut meta, 0x0002, 0x0003, b"UI", b"1.2.3.4.5");
    element(&mut meta, 0x0002, 0x0010, b"UI", ts.as_bytes());
    element(&mut meta, 0x0002, 0x0012, b"UI", b"1.2.3.4");
    let mut out = vec![0u8; 128];
    out.extend_from_slice(b"DICM");
    element(
        &mut out,
        0x0002,
        0x0000,
        b"UL",
        &(meta.len() as u32).to_le_bytes(),
    );
    out.extend_from_slice(&meta);

    element(&mut out, 0x0008, 0x0016, b"UI", sop.as_bytes());
    element(&mut out, 0x0008, 0x0018, b"UI", b"1.2.3.4.5");
    element(&mut out, 0x0008, 0x0060, b"CS", b"CT");
    element(&mut out, 0x0020, 0x000E, b"UI", b"1.2.3.4.6");
    if frames == 1 {
        element(&mut out, 0x0020, 0x0032, b"DS", b"0\\0\\0");
        element(&mut out, 0x0020, 0x0037, b"DS", b"1\\0\\0\\0\\1\\0");
    }
    us(&mut out, 0x0028, 0x0002, 1);
    element(&mut out, 0x0028, 0x0004, b"CS", b"MONOCHROME2");
    if frames > 1 {
        element(
            &mut out,
            0x0028,
            0x0008,
            b"IS",
            frames.to_string().as_bytes(),
        );
    }
    us(&mut out, 0x0028, 0x0010, rows);
    us(&mut out, 0x0028, 0x0011, columns);
    if frames == 1 {
        element(&mut out, 0x0028, 0x0030, b"DS", b"0.5\\0.5");
    }
    us(&mut out, 0x0028, 0x0100, bits);
    us(&mut out, 0x0028, 0x0101, if bits == 16 { 12 } else { 8 });
    us(&mut out, 0x0028, 0x0102, if bits == 16 { 11 } else { 7 });
    us(&mut out, 0x0028, 0x0103, signed);
    element(&mut out, 0x0028, 0x1052, b"DS", b"-1024");
    element(&mut out, 0x0028, 0x1053, b"DS", b"1");
    if frames > 1 {
        let shared = item_with(|v| {
            sequence(
                v,
                0x0020,
                0x9116,
                &[item_with(|w| {
                    element(w, 0x0020, 0x0037, b"DS", b"1\\0\\0\\0\\1\\0");
                })],
            );
            sequence(
                v,
                0x0028,
                0x9110,
                &[item_with(|w| {
                    element(w, 0x0028, 0x0030, b"DS", b"0.5\\0.5");
                })],
            );
        });
        sequence(&mut out, 0x5200, 0x9229, &[shared]);
        let per_frame: Vec<Vec<u8>> = (0..frames)
            .map(|k| {
                let z = if shuffled { (k * 7) % frames } else { k } as f64 * 2.0;
                item_with(|v| {
                    sequence(
                        v,
                        0x0020,
                        0x9113,
                        &[item_with(|w| {
                            element(w, 0x0020, 0x0032, b"DS", format!("0\\0\\{z}").as_bytes());
                        })],
                    );
                })
            })
            .collect();
        sequence(&mut out, 0x5200, 0x9230, &per_frame);
    }
    if ts == "1.2.840.10008.1.2.1" {
        element(&mut out, 0x7FE0, 0x0010, b"OB", body);
        return out;
    }
    let fragments = split(body, SEPARATOR);
    out.extend_from_slice(&[0xE0, 0x7F, 0x10, 0x00]);
    out.extend_from_slice(b"OB\0\0");
    out.extend_from_slice(&u32::MAX.to_le_bytes());
    let mut table = Vec::new();
    if offset_table {
        let mut at = 0_u32;
        for f in &fragments {
            table.extend_from_slice(&at.to_le_bytes());
            at = at.wrapping_add(((f.len() + 1) & !1) as u32 + 8);
        }
    }
    for f in std::iter::once(&table[..]).chain(fragments.iter().copied()) {
        let mut f = f.to_vec();
        if f.len() % 2 == 1 {
            f.push(0);
        }
        out.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0]);
        out.extend_from_slice(&(f.len() as u32).to_le_bytes());
        out.extend_from_slice(&f);
    }
    out.extend_from_slice(&[0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]);
    out
}
