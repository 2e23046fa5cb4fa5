//! Compressed voxel data damaged in every way a byte can be: gzip (`.nii.gz`, NRRD `encoding:
//! gzip`) and zlib (MetaImage `CompressedData`) fixtures with a bit flipped at every position,
//! cut at every length, and with bytes appended. None may give a wrong picture: each damaged file
//! is refused, or (where the flip touches bits no decoder uses) reads as the original, bit for bit.
//!
//! Why "always refused" is sound here. A flip in the checksum or length fields always changes
//! them, so it is always caught. A flip inside deflate data either breaks the deflate stream
//! (caught by the decoder), or changes how many bytes come out (caught by the length: gzip's
//! ISIZE, and the exact size the header declares), or yields as many but different bytes, which
//! pass only if their CRC-32 (zlib: Adler-32) equals the original's: a collision of probability
//! about 2^-32 per mutant for CRC-32 (Adler-32 is weaker on short data, still far below 1e-4 for
//! the handful of mutants of this kind). Or it yields the very same bytes, and then the picture is
//! right: unused gzip header fields (MTIME, XFL, OS, FTEXT), padding bits after the final block, or
//! a match distance turned into another that copies the same bytes (a run of zeros). The test
//! tells that last case apart by inflating the mutant independently (flate2, checksums and all)
//! and requiring the very bytes of the original. The mutants are fixed, so a pass is a pass on
//! every run, not a lucky draw.

// Test helpers outside #[test] functions panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used)]

use std::io::Write;
use std::path::PathBuf;

use ffp_io::{IoError, LoadedVolume, ReadOptions, read_volume};

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/fixtures")
}

fn scratch() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ffp-io-compressed");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A fixture with compressed data: where the compressed bytes start, and how long the trailer
/// (CRC-32 and ISIZE, or Adler-32) at the end of the file is.
struct Case {
    file: &'static str,
    gzip: bool,
    start: usize,
    bytes: Vec<u8>,
    original: LoadedVolume,
}

fn case(file: &'static str) -> Case {
    let path = fixtures().join(file);
    let bytes = std::fs::read(&path).unwrap();
    let start = if file.ends_with(".nrrd") {
        bytes.windows(2).position(|w| w == b"\n\n").unwrap() + 2
    } else if file.ends_with(".mha") {
        let key = b"ElementDataFile = LOCAL\n";
        bytes.windows(key.len()).position(|w| w == key).unwrap() + key.len()
    } else {
        0
    };
    let original = read_volume(&path, &ReadOptions::default(), &ffp_core::Control::none()).unwrap();
    Case {
        file,
        gzip: !file.ends_with(".mha"),
        start,
        bytes,
        original,
    }
}

fn cases() -> Vec<Case> {
    [
        "nifti1_4d.nii.gz",
        "nifti1_i16_scaled_be.nii.gz",
        "nrrd_gzip_be_f32.nrrd",
        "meta_i16_compressed.mha",
    ]
    .into_iter()
    .map(case)
    .collect()
}

impl Case {
    fn trailer(&self) -> usize {
        if self.gzip { 8 } else { 4 }
    }

    /// Reads `bytes` written under this case's name with a prefix.
    fn read(&self, tag: &str, bytes: &[u8]) -> ffp_io::Result<LoadedVolume> {
        let path = scratch().join(format!("{tag}_{}", self.file));
        std::fs::write(&path, bytes).unwrap();
        let got = read_volume(&path, &ReadOptions::default(), &ffp_core::Control::none());
        std::fs::remove_file(&path).unwrap();
        got
    }

    fn same_as_original(&self, v: &LoadedVolume) -> bool {
        v.volume.dims() == self.original.volume.dims()
            && v.volume.spacing() == self.original.volume.spacing()
            && v.volume
                .data()
                .iter()
                .zip(self.original.volume.data())
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }

    /// Whether `mutant` inflates, independently of the readers and with every checksum checked,
    /// to exactly the bytes of the original: only then may a reader accept it.
    fn inflates_to_the_original(&self, mutant: &[u8]) -> bool {
        matches!(
            (inflate(self.gzip, &mutant[self.start..]), inflate(self.gzip, &self.bytes[self.start..])),
            (Some(a), Some(b)) if a == b
        )
    }
}

/// All the data of a gzip file (every member) or a zlib stream, or `None` where flate2 finds
/// them corrupt.
fn inflate(gzip: bool, compressed: &[u8]) -> Option<Vec<u8>> {
    let mut out = Vec::new();
    let read = if gzip {
        std::io::Read::read_to_end(&mut flate2::read::MultiGzDecoder::new(compressed), &mut out)
    } else {
        std::io::Read::read_to_end(&mut flate2::read::ZlibDecoder::new(compressed), &mut out)
    };
    read.ok().map(|_| out)
}

fn one_line_naming_the_file(e: &IoError) -> bool {
    let msg = e.to_string();
    !msg.contains('\n') && msg.contains("ffp-io-compressed")
}

#[test]
fn every_flipped_bit_is_refused_or_harmless() {
    for c in cases() {
        let (mut refused, mut harmless) = (0, 0);
        for k in c.start..c.bytes.len() {
            // Two flips per byte, different bits, so every bit position is met across the file.
            for bit in [1u8 << (k % 8), 1u8 << ((k + 3) % 8)] {
                let mut b = c.bytes.clone();
                b[k] ^= bit;
                match c.read("flip", &b) {
                    Err(e) => {
                        assert!(one_line_naming_the_file(&e), "{e}");
                        refused += 1;
                    }
                    Ok(v) => {
                        assert!(
                            c.same_as_original(&v),
                            "{}: bit {bit:#04x} of byte {k} flipped gave a different volume",
                            c.file
                        );
                        assert!(
                            c.inflates_to_the_original(&b),
                            "{}: bit {bit:#04x} of byte {k} flipped went unnoticed",
                            c.file
                        );
                        harmless += 1;
                    }
                }
            }
        }
        println!("{}: {refused} flips refused, {harmless} harmless", c.file);
        assert!(refused > 0);
    }
}

#[test]
fn the_checksum_alone_catches_a_flip_that_still_inflates() {
    // Flips in the checksum and length fields, and in the middle of the data: always refused as
    // the file's fault, never read.
    for c in cases() {
        let n = c.bytes.len();
        let middle = c.start + (n - c.trailer() - c.start) / 2;
        for k in (n - c.trailer()..n).chain([middle]) {
            let mut b = c.bytes.clone();
            b[k] ^= 0x01;
            let e = c.read("field", &b).unwrap_err();
            assert!(matches!(e, IoError::BadFile { .. }), "{}: {k}: {e}", c.file);
        }
    }
}

#[test]
fn every_truncation_is_refused() {
    for c in cases() {
        for cut in c.start..c.bytes.len() {
            match c.read("cut", &c.bytes[..cut]) {
                Err(e) => {
                    assert!(
                        matches!(e, IoError::BadFile { .. }),
                        "{} cut to {cut}: {e}",
                        c.file
                    );
                    assert!(one_line_naming_the_file(&e), "{e}");
                }
                Ok(_) => panic!("{} cut to {cut} bytes was read", c.file),
            }
        }
    }
}

fn gzip_member(data: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

fn zlib_stream(data: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

#[test]
fn bytes_after_the_compressed_data_are_refused() {
    for c in cases() {
        let mut tails: Vec<Vec<u8>> = vec![
            b"\0".to_vec(),
            b"\n".to_vec(),
            b"\x1f".to_vec(),
            b"\x1f\x8b".to_vec(),
            b"garbage".to_vec(),
            vec![0; 512],
        ];
        // More data than the header declares, in a valid stream after the first.
        tails.push(if c.gzip {
            gzip_member(&[0])
        } else {
            zlib_stream(&[0])
        });
        if !c.gzip {
            // zlib holds one stream: even an empty second one is garbage.
            tails.push(zlib_stream(&[]));
        }
        for tail in tails {
            let mut b = c.bytes.clone();
            b.extend_from_slice(&tail);
            let e = c.read("tail", &b).unwrap_err();
            assert!(
                matches!(e, IoError::BadFile { .. }),
                "{} + {tail:?}: {e}",
                c.file
            );
            assert!(one_line_naming_the_file(&e), "{e}");
        }
    }
}

#[test]
fn gzip_members_in_turn_are_one_stream() {
    // gzip files may be several members (`cat a.gz b.gz`, bgzip blocks, an empty end member):
    // their data join, each with its own CRC.
    for c in cases().into_iter().filter(|c| c.gzip) {
        let mut gz = flate2::read::MultiGzDecoder::new(&c.bytes[c.start..]);
        let mut data = Vec::new();
        std::io::Read::read_to_end(&mut gz, &mut data).unwrap();
        let third = data.len() / 3;
        let mut b = c.bytes[..c.start].to_vec();
        for part in [
            &data[..third],
            &data[third..2 * third],
            &data[2 * third..],
            &[],
        ] {
            b.extend(gzip_member(part));
        }
        let v = c.read("members", &b).unwrap();
        assert!(c.same_as_original(&v), "{}", c.file);

        // One corrupt member among good ones is still found.
        let mut bad = c.bytes[..c.start].to_vec();
        let mut second = gzip_member(&data[third..]);
        let crc_at = second.len() - 8;
        second[crc_at] ^= 0x80;
        bad.extend(gzip_member(&data[..third]));
        bad.extend(second);
        let e = c.read("members_bad", &bad).unwrap_err();
        assert!(e.to_string().contains("checksum"), "{}: {e}", c.file);
    }
}

#[test]
fn the_stream_must_hold_exactly_what_the_header_declares() {
    // Valid compression, every checksum right, but one byte more or less than the header says
    // (for NIfTI: the header, padding to vox_offset, and every volume).
    for c in cases() {
        let data: Vec<u8> = if c.gzip {
            let mut gz = flate2::read::MultiGzDecoder::new(&c.bytes[c.start..]);
            let mut d = Vec::new();
            std::io::Read::read_to_end(&mut gz, &mut d).unwrap();
            d
        } else {
            let mut z = flate2::read::ZlibDecoder::new(&c.bytes[c.start..]);
            let mut d = Vec::new();
            std::io::Read::read_to_end(&mut z, &mut d).unwrap();
            d
        };
        let pack = |d: &[u8]| {
            let mut b = c.bytes[..c.start].to_vec();
            b.extend(if c.gzip {
                gzip_member(d)
            } else {
                zlib_stream(d)
            });
            b
        };
        assert!(c.same_as_original(&c.read("exact", &pack(&data)).unwrap()));
        let mut longer = data.clone();
        longer.push(0);
        let e = c.read("longer", &pack(&longer)).unwrap_err();
        assert!(e.to_string().contains("hold more than"), "{}: {e}", c.file);
        let e = c
            .read("shorter", &pack(&data[..data.len() - 1]))
            .unwrap_err();
        assert!(e.to_string().contains("truncated"), "{}: {e}", c.file);
    }
}
