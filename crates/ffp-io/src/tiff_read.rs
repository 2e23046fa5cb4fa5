//! TIFF stacks, through the `tiff` crate: multi-page TIFF and BigTIFF, ImageJ hyperstacks,
//! OME-TIFF, and folders of numbered single-page TIFFs.
//!
//! Axes: `i1` is the column, `i2` the row (row 0 the image's top, as TIFF viewers show it), `i3`
//! the page (z-slice). A page of several samples per pixel (RGB, or planar multi-sample) and a
//! hyperstack's channel planes give one channel, [`ReadOptions::channel`] (default 0); a
//! hyperstack's time points give one, [`ReadOptions::time`] (default 0). The notes say how many
//! there are and which was read.
//!
//! Voxel size, in this order:
//! - OME-TIFF: `PhysicalSizeX/Y/Z` of the OME-XML `Pixels`, in their units (default µm, the
//!   schema's), converted to mm. Planes are found through the `TiffData` elements (IFD, FirstZ/C/T,
//!   PlaneCount) or, without them, in `DimensionOrder` from the first directory.
//! - ImageJ: the pixel size from `XResolution`/`YResolution` (pixels per unit), the slice
//!   spacing from the description's `spacing=`, the unit from its `unit=`; ImageJ's own defaults
//!   (1 unit) where absent. A stack ImageJ wrote beyond 4 GB (one directory, the other images
//!   contiguous after it) is read from the description's `images=`.
//! - otherwise the resolution tags when `ResolutionUnit` is inch or centimetre (inch when the tag
//!   is absent, as the TIFF standard says), the unknown slice spacing taken equal to the smaller
//!   pixel side; without any, 1 mm, with a note.
//!
//! Pages flagged as reduced-resolution copies or masks (`NewSubfileType` bits 0 and 2) are left
//! out of plain and ImageJ stacks, with a note; OME-TIFF pyramids live in SubIFDs, not read.
//!
//! Checks before anything large is allocated: every page of the stack has the size, sample type
//! and sample count of the first; the volume and one decoded page fit the memory budget; the
//! hyperstack's declared sizes agree with the pages. The decoder's own limits are set from the
//! file's length, so a tag declaring more bytes than the file holds fails without allocating them.

use ffp_core::{Control, Limits};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use ::tiff::TiffError;
use ::tiff::decoder::{Decoder, DecodingResult, Limits as TiffLimits, ifd::Value};
use ::tiff::tags::Tag;

use crate::read::{LoadedVolume, ReadOptions, file_len, header_dims, make_volume, precision_note};
use crate::sample::{DataType, Decode, Endian, read_samples};
use crate::{IoError, Result};

/// The most pages (directories) a file, or files a folder, may hold.
const MAX_PAGES: usize = 1 << 20;
/// The longest tag value (a description, an offset table) the decoder may read, at most the file.
const MAX_TAG_BYTES: u64 = 256 << 20;

type Tiff = Decoder<BufReader<File>>;

/// Whether a file name has a TIFF extension (`.tif`, `.tiff`, `.btf`, `.tf8`, `.ome.tif`, ...).
#[must_use]
pub fn is_tiff_name(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    [".tif", ".tiff", ".btf", ".tf8", ".tf2"]
        .iter()
        .any(|e| lower.ends_with(e))
}

/// How many entries of a folder [`is_stack_folder`] looks at (a stack can hold thousands of
/// slices; the first few hundred tell).
const STACK_PROBE: usize = 256;

/// Whether a folder is a TIFF stack: among its first few hundred entries, the visible files are
/// mostly TIFFs (more than half, so a DICOM series with a stray thumbnail stays DICOM, and a
/// stack with a text file of notes beside it is a stack). An unreadable folder is not one.
#[must_use]
pub fn is_stack_folder(dir: &Path) -> bool {
    let Ok(it) = std::fs::read_dir(dir) else {
        return false;
    };
    let (mut tiffs, mut files) = (0usize, 0usize);
    for e in it.flatten().take(STACK_PROBE) {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') || !e.file_type().is_ok_and(|t| t.is_file()) {
            continue;
        }
        files += 1;
        tiffs += usize::from(is_tiff_name(&name));
    }
    tiffs > 0 && 2 * tiffs > files
}

/// The TIFF files of a folder in natural order (`img_2` before `img_10`), hidden files left out.
///
/// # Errors
/// [`IoError::Io`] when the folder cannot be read, [`IoError::BadFile`] when it holds no TIFF or
/// more than the reader takes.
pub fn stack_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let it = std::fs::read_dir(dir).map_err(|e| IoError::io(dir, "cannot open", e))?;
    let mut files = Vec::new();
    for e in it {
        let e = e.map_err(|e| IoError::io(dir, "cannot read", e))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') || !is_tiff_name(&name) {
            continue;
        }
        if files.len() == MAX_PAGES {
            return Err(IoError::bad_file(
                dir,
                format!("more than {MAX_PAGES} TIFF files in the folder"),
            ));
        }
        files.push((natural_key(&name), e.path()));
    }
    if files.is_empty() {
        return Err(IoError::bad_file(dir, "no TIFF files in the folder"));
    }
    files.sort();
    Ok(files.into_iter().map(|(_, p)| p).collect())
}

/// A part of a file name for natural sorting: runs of digits compare by value.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
enum Part {
    /// A number: its digit count without leading zeros, then the digits (so by value).
    Number(usize, String),
    /// Anything else, without regard to case.
    Text(String),
}

fn natural_key(name: &str) -> Vec<Part> {
    let mut parts = Vec::new();
    let mut rest = name;
    while let Some(c) = rest.chars().next() {
        let digit = c.is_ascii_digit();
        let end = rest
            .find(|ch: char| ch.is_ascii_digit() != digit)
            .unwrap_or(rest.len());
        let (run, tail) = rest.split_at(end);
        parts.push(if digit {
            let v = run.trim_start_matches('0');
            Part::Number(v.len(), v.to_owned())
        } else {
            Part::Text(run.to_lowercase())
        });
        rest = tail;
    }
    parts
}

/// How a page stores its pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layout {
    width: usize,
    height: usize,
    /// Samples per pixel.
    samples: usize,
    /// The samples as separate planes (`PlanarConfiguration` 2) rather than interleaved.
    planar: bool,
    dtype: DataType,
}

impl Layout {
    fn pixels(&self) -> usize {
        self.width * self.height
    }

    /// Bytes of one decoded page, all samples.
    fn page_bytes(&self) -> u64 {
        (self.pixels() as u64)
            .saturating_mul(self.samples as u64)
            .saturating_mul(self.dtype.size() as u64)
    }

    fn describe(&self) -> String {
        let samples = if self.samples > 1 {
            format!(", {} samples per pixel", self.samples)
        } else {
            String::new()
        };
        format!("{}x{} {}{samples}", self.width, self.height, self.dtype)
    }
}

fn tiff_error(path: &Path, e: TiffError) -> IoError {
    match e {
        TiffError::IoError(io)
            if matches!(
                io.kind(),
                std::io::ErrorKind::UnexpectedEof | std::io::ErrorKind::InvalidData
            ) =>
        {
            if io.kind() == std::io::ErrorKind::UnexpectedEof {
                IoError::bad_file(
                    path,
                    "truncated: the file ends inside a TIFF directory or the pixel data",
                )
            } else {
                IoError::bad_file(path, format!("corrupt TIFF pixel data: {io}"))
            }
        }
        TiffError::IoError(io) => IoError::io(path, "cannot read", io),
        TiffError::UnsupportedError(u) => IoError::unsupported(path, format!("TIFF {u}")),
        TiffError::LimitsExceeded => {
            IoError::bad_file(path, "a TIFF tag declares more bytes than the file holds")
        }
        other => IoError::bad_file(path, format!("not a valid TIFF: {other}")),
    }
}

/// Opens a TIFF with decoder limits from the file's length (no tag value is longer than the file).
fn open(path: &Path) -> Result<(Tiff, u64)> {
    let len = file_len(path)?;
    let f = File::open(path).map_err(|e| IoError::io(path, "cannot open", e))?;
    let d = Decoder::new(BufReader::with_capacity(1 << 16, f))
        .map_err(|e| tiff_error(path, e))?
        .with_limits(page_limits(len, 0));
    Ok((d, len))
}

/// The decoder's limits for pages of `page_bytes` (0 while only the directories are read),
/// after the budget has been checked: no tag value longer than the file (at most
/// [`MAX_TAG_BYTES`]), no buffer larger than that or one page.
fn page_limits(len: u64, page_bytes: u64) -> TiffLimits {
    let mut limits = TiffLimits::default();
    let tag_bytes = usize::try_from(len.min(MAX_TAG_BYTES)).unwrap_or(usize::MAX);
    let page = usize::try_from(page_bytes).unwrap_or(usize::MAX);
    limits.ifd_value_size = tag_bytes.max(1 << 16);
    limits.decoding_buffer_size = page.max(tag_bytes).max(1 << 16);
    limits.intermediate_buffer_size = page.max(tag_bytes).max(1 << 16);
    limits
}

fn tag_u64(path: &Path, d: &mut Tiff, tag: Tag) -> Result<Option<u64>> {
    d.find_tag_unsigned::<u64>(tag)
        .map_err(|e| tiff_error(path, e))
}

fn tag_u16s(path: &Path, d: &mut Tiff, tag: Tag) -> Result<Option<Vec<u16>>> {
    d.find_tag_unsigned_vec::<u16>(tag)
        .map_err(|e| tiff_error(path, e))
}

/// The current page's layout, or why it cannot be read.
fn layout(path: &Path, d: &mut Tiff, page: usize) -> Result<Layout> {
    let (w, h) = d.dimensions().map_err(|e| tiff_error(path, e))?;
    let samples = tag_u64(path, d, Tag::SamplesPerPixel)?.unwrap_or(1);
    let bits = tag_u16s(path, d, Tag::BitsPerSample)?.unwrap_or_else(|| vec![1]);
    let formats = tag_u16s(path, d, Tag::SampleFormat)?.unwrap_or_else(|| vec![1]);
    let planar = tag_u64(path, d, Tag::PlanarConfiguration)?.unwrap_or(1) == 2;
    let bad = |msg: String| IoError::bad_file(path, format!("page {page}: {msg}"));
    if w == 0 || h == 0 {
        return Err(bad(format!("an empty page ({w}x{h})")));
    }
    if samples == 0 || samples > 64 {
        return Err(bad(format!("{samples} samples per pixel")));
    }
    let (b, f) = (bits[0], formats[0]);
    if bits.iter().any(|&x| x != b) || formats.iter().any(|&x| x != f) {
        return Err(IoError::unsupported(
            path,
            format!("page {page}: samples of different types (bits {bits:?}, formats {formats:?})"),
        ));
    }
    let dtype = match (f, b) {
        (1 | 4, 8) => DataType::U8,
        (1 | 4, 16) => DataType::U16,
        (1 | 4, 32) => DataType::U32,
        (1 | 4, 64) => DataType::U64,
        (2, 8) => DataType::I8,
        (2, 16) => DataType::I16,
        (2, 32) => DataType::I32,
        (2, 64) => DataType::I64,
        (3, 16) => DataType::F16,
        (3, 32) => DataType::F32,
        (3, 64) => DataType::F64,
        (5 | 6, _) => {
            return Err(IoError::unsupported(
                path,
                format!("page {page}: complex samples"),
            ));
        }
        _ => {
            return Err(IoError::unsupported(
                path,
                format!("page {page}: {b}-bit samples of SampleFormat {f}"),
            ));
        }
    };
    Ok(Layout {
        width: w as usize,
        height: h as usize,
        samples: samples as usize,
        planar: planar && samples > 1,
        dtype,
    })
}

/// What the first page's description says about the stack.
#[derive(Debug, Clone, PartialEq)]
enum Meta {
    Plain,
    ImageJ(ImageJ),
    Ome(Ome),
}

/// The keys of an ImageJ description that place its images.
#[derive(Debug, Clone, PartialEq)]
struct ImageJ {
    images: usize,
    channels: usize,
    slices: usize,
    frames: usize,
    spacing: Option<f64>,
    unit: Option<String>,
}

fn parse_imagej(path: &Path, text: &str) -> Result<ImageJ> {
    let mut ij = ImageJ {
        images: 1,
        channels: 1,
        slices: 1,
        frames: 1,
        spacing: None,
        unit: None,
    };
    let mut images = None;
    for line in text.lines() {
        let Some((key, value)) = line.split_once('=') else {
            continue;
        };
        let value = value.trim();
        let count = |v: &str| {
            v.parse::<usize>()
                .ok()
                .filter(|n| (1..=MAX_PAGES).contains(n))
                .ok_or_else(|| {
                    IoError::bad_file(path, format!("ImageJ description: bad {key}={v}"))
                })
        };
        match key.trim() {
            "images" => images = Some(count(value)?),
            "channels" => ij.channels = count(value)?,
            "slices" => ij.slices = count(value)?,
            "frames" => ij.frames = count(value)?,
            "spacing" => ij.spacing = value.parse::<f64>().ok().filter(|s| *s > 0.0),
            "unit" => ij.unit = Some(value.to_owned()),
            _ => {}
        }
    }
    let planes = ij
        .channels
        .checked_mul(ij.slices)
        .and_then(|n| n.checked_mul(ij.frames))
        .filter(|n| *n <= MAX_PAGES)
        .ok_or_else(|| IoError::bad_file(path, "ImageJ description: too many images"))?;
    ij.images = images.unwrap_or(planes);
    if ij.images != planes {
        // ImageJ writes images = channels x slices x frames; a plain stack may give only images.
        if ij.channels == 1 && ij.slices == 1 && ij.frames == 1 {
            ij.slices = ij.images;
        } else {
            return Err(IoError::bad_file(
                path,
                format!(
                    "ImageJ description: images={} but channels x slices x frames = {} x {} x {}",
                    ij.images, ij.channels, ij.slices, ij.frames
                ),
            ));
        }
    }
    Ok(ij)
}

/// Millimetres per unit of length, for the unit names of OME-XML and ImageJ (symbols) and of
/// OME-NGFF's `axes` (UDUNITS-2 names, which the OME-Zarr reader shares).
pub(crate) fn mm_per_unit(unit: &str) -> Option<f64> {
    Some(match unit.trim() {
        "km" | "kilometer" => 1e6,
        "hectometer" => 1e5,
        "m" | "meter" | "metre" => 1e3,
        "dm" | "decimeter" => 1e2,
        "cm" | "centimeter" | "centimetre" => 10.0,
        "mm" | "millimeter" | "millimetre" => 1.0,
        "µm" | "μm" | "um" | "micron" | "microns" | "micrometer" | "micrometre" | "\\u00B5m"
        | "\\u00b5m" => 1e-3,
        "nm" | "nanometer" | "nanometre" => 1e-6,
        "Å" | "angstrom" => 1e-7,
        "pm" | "picometer" => 1e-9,
        "femtometer" => 1e-12,
        "in" | "inch" => 25.4,
        "ft" | "foot" => 304.8,
        "yard" => 914.4,
        _ => return None,
    })
}

/// The OME-XML `Pixels` of the image read, and where its planes are.
#[derive(Debug, Clone, PartialEq)]
struct Ome {
    /// `SizeX, SizeY, SizeZ, SizeC, SizeT`.
    size: [usize; 5],
    /// The order of Z, C, T after XY, as in `DimensionOrder` ("ZCT", "CZT", ...).
    order: [u8; 3],
    /// Voxel size in mm, where given.
    physical: [Option<f64>; 3],
    /// The directory of each plane, by its index in `DimensionOrder`.
    ifds: Vec<Option<usize>>,
    /// The image's label and how many images the file describes.
    label: String,
    /// The image's index among the file's `images`.
    index: usize,
    images: usize,
    /// Directories in the file.
    directories: usize,
    notes: Vec<String>,
}

impl Ome {
    /// The plane index of `(z, c, t)` in `DimensionOrder`.
    fn plane(&self, z: usize, c: usize, t: usize) -> usize {
        let [_, _, sz, sc, st] = self.size;
        let mut index = 0;
        let mut stride = 1;
        for dim in self.order {
            let (i, n) = match dim {
                b'Z' => (z, sz),
                b'C' => (c, sc),
                _ => (t, st),
            };
            index += i * stride;
            stride *= n;
        }
        index
    }

    /// `(z, c, t)` of a plane index.
    fn coords(&self, mut index: usize) -> [usize; 3] {
        let [_, _, sz, sc, st] = self.size;
        let mut out = [0; 3];
        for dim in self.order {
            let (slot, n) = match dim {
                b'Z' => (0, sz),
                b'C' => (1, sc),
                _ => (2, st),
            };
            out[slot] = index % n;
            index /= n;
        }
        out
    }
}

fn parse_ome(path: &Path, xml: &str, image: Option<&str>, ifd_count: usize) -> Result<Ome> {
    let bad = |msg: String| IoError::bad_file(path, format!("OME-XML: {msg}"));
    let doc = roxmltree::Document::parse(xml).map_err(|e| bad(format!("does not parse: {e}")))?;
    let images: Vec<roxmltree::Node> = doc
        .descendants()
        .filter(|n| n.is_element() && n.tag_name().name() == "Image")
        .collect();
    if images.is_empty() {
        return Err(bad("no Image element".to_owned()));
    }
    let chosen = match image {
        None => 0,
        Some(want) => images
            .iter()
            .position(|n| n.attribute("ID") == Some(want) || n.attribute("Name") == Some(want))
            .or_else(|| want.parse::<usize>().ok().filter(|i| *i < images.len()))
            .ok_or_else(|| {
                IoError::bad_argument(
                    path,
                    format!(
                        "no image '{want}' among the file's {} (give an index 0 to {}, an ID or a Name)",
                        images.len(),
                        images.len() - 1
                    ),
                )
            })?,
    };
    let node = images[chosen];
    let label = node
        .attribute("Name")
        .or_else(|| node.attribute("ID"))
        .unwrap_or("")
        .to_owned();
    let pixels = node
        .children()
        .find(|n| n.tag_name().name() == "Pixels")
        .ok_or_else(|| bad(format!("image '{label}' has no Pixels element")))?;
    let attr = |name: &str| pixels.attribute(name);
    let mut size = [0usize; 5];
    for (slot, name) in ["SizeX", "SizeY", "SizeZ", "SizeC", "SizeT"]
        .iter()
        .enumerate()
    {
        let v = attr(name).ok_or_else(|| bad(format!("Pixels has no {name}")))?;
        size[slot] = v
            .trim()
            .parse::<usize>()
            .ok()
            .filter(|n| (1..=MAX_PAGES).contains(n))
            .ok_or_else(|| bad(format!("{name}=\"{v}\"")))?;
    }
    let order_text = attr("DimensionOrder").unwrap_or("XYZCT");
    let order: [u8; 3] = match order_text.as_bytes() {
        [b'X', b'Y', a, b, c]
            if {
                let mut s = [*a, *b, *c];
                s.sort_unstable();
                s == *b"CTZ"
            } =>
        {
            [*a, *b, *c]
        }
        _ => return Err(bad(format!("DimensionOrder=\"{order_text}\""))),
    };
    let planes = size[2]
        .checked_mul(size[3])
        .and_then(|n| n.checked_mul(size[4]))
        .filter(|n| *n <= MAX_PAGES)
        .ok_or_else(|| bad("SizeZ x SizeC x SizeT too large".to_owned()))?;
    let mut notes = Vec::new();
    let mut physical = [None; 3];
    for (a, axis) in ["X", "Y", "Z"].iter().enumerate() {
        let Some(v) = attr(&format!("PhysicalSize{axis}")) else {
            continue;
        };
        let value = v
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && *x > 0.0)
            .ok_or_else(|| bad(format!("PhysicalSize{axis}=\"{v}\"")))?;
        let unit = attr(&format!("PhysicalSize{axis}Unit")).unwrap_or("µm");
        match mm_per_unit(unit) {
            Some(f) => physical[a] = Some(value * f),
            None => notes.push(format!(
                "PhysicalSize{axis}Unit \"{unit}\" is not a length unit ffp knows: size ignored"
            )),
        }
    }
    if pixels.children().any(|n| n.tag_name().name() == "BinData") {
        return Err(IoError::unsupported(
            path,
            "OME-XML with the pixels inside the XML (BinData)",
        ));
    }
    let mut ome = Ome {
        size,
        order,
        physical,
        ifds: vec![None; planes],
        label,
        index: chosen,
        images: images.len(),
        directories: ifd_count,
        notes,
    };
    let this_file = path.file_name().map(|n| n.to_string_lossy().into_owned());
    let tiff_data: Vec<roxmltree::Node> = pixels
        .children()
        .filter(|n| n.tag_name().name() == "TiffData")
        .collect();
    if tiff_data.is_empty() {
        // No TiffData: the planes are the directories in DimensionOrder.
        for (k, slot) in ome.ifds.iter_mut().enumerate() {
            *slot = Some(k);
        }
    }
    let single = tiff_data.len() == 1;
    for td in &tiff_data {
        if let Some(uuid) = td.children().find(|n| n.tag_name().name() == "UUID") {
            let other = uuid.attribute("FileName");
            if other.is_some() && other.map(str::to_owned) != this_file {
                return Err(IoError::unsupported(
                    path,
                    format!(
                        "multi-file OME-TIFF (planes in {}): open a dataset stored in one file",
                        other.unwrap_or("")
                    ),
                ));
            }
        }
        let num = |name: &str, default: usize| -> Result<usize> {
            match td.attribute(name) {
                None => Ok(default),
                Some(v) => v
                    .trim()
                    .parse::<usize>()
                    .map_err(|_| bad(format!("TiffData {name}=\"{v}\""))),
            }
        };
        let ifd = num("IFD", 0)?;
        let first = [num("FirstZ", 0)?, num("FirstC", 0)?, num("FirstT", 0)?];
        if first[0] >= size[2] || first[1] >= size[3] || first[2] >= size[4] {
            return Err(bad(format!(
                "TiffData starts at Z {} C {} T {}, outside the sizes",
                first[0], first[1], first[2]
            )));
        }
        // The schema's defaults: all directories for a lone TiffData without IFD, else one.
        let default_count = if single && td.attribute("IFD").is_none() {
            planes
        } else {
            1
        };
        let count = num("PlaneCount", default_count)?;
        let start = ome.plane(first[0], first[1], first[2]);
        for k in 0..count {
            let Some(slot) = ome.ifds.get_mut(start + k) else {
                return Err(bad(format!(
                    "TiffData of {count} planes from plane {start} runs past the {planes} planes"
                )));
            };
            *slot = Some(ifd + k);
        }
    }
    if let Some(&last) = ome.ifds.iter().flatten().max()
        && last >= ifd_count
    {
        return Err(bad(format!(
            "the planes need directory {last}, the file has {ifd_count} \
             (SizeZ {} x SizeC {} x SizeT {})",
            size[2], size[3], size[4]
        )));
    }
    Ok(ome)
}

/// The first page's description, if any.
fn description(path: &Path, d: &mut Tiff) -> Result<Option<String>> {
    match d.find_tag(Tag::ImageDescription) {
        Ok(Some(Value::Ascii(s))) => Ok(Some(s)),
        Ok(_) => Ok(None),
        // A description that is not UTF-8 places nothing; the pixels are still readable.
        Err(TiffError::FormatError(_)) => Ok(None),
        Err(e) => Err(tiff_error(path, e)),
    }
}

fn rational(d: &mut Tiff, tag: Tag) -> Option<f64> {
    match d.find_tag(tag).ok().flatten()? {
        Value::Rational(n, q) if n > 0 && q > 0 => Some(f64::from(n) / f64::from(q)),
        Value::Float(v) if v > 0.0 => Some(f64::from(v)),
        Value::Double(v) if v > 0.0 => Some(v),
        Value::List(v) => v.into_iter().next().and_then(|x| match x {
            Value::Rational(n, q) if n > 0 && q > 0 => Some(f64::from(n) / f64::from(q)),
            _ => None,
        }),
        _ => None,
    }
}

/// Pixel size `(x, y)` in units from the resolution tags (pixels per unit), and the unit tag.
fn resolution(d: &mut Tiff) -> (Option<[f64; 2]>, u16) {
    let unit = d
        .find_tag_unsigned::<u16>(Tag::ResolutionUnit)
        .ok()
        .flatten()
        .unwrap_or(2);
    let x = rational(d, Tag::XResolution);
    let y = rational(d, Tag::YResolution).or(x);
    (x.zip(y).map(|(x, y)| [1.0 / x, 1.0 / y]), unit)
}

/// Where a stack's pages are: how the selected channel and time point map to pages.
struct Plan {
    /// Slices (n3).
    slices: usize,
    /// Page index (in the file's directory chain, or the contiguous images) of each slice.
    pages: Vec<usize>,
    /// The sample of a page to take.
    sample: usize,
    spacing: [f64; 3],
    format: &'static str,
    notes: Vec<String>,
    /// ImageJ's beyond-4-GB layout: images contiguous after the first page's strips.
    contiguous: bool,
}

/// Checks a selection against the sizes and says in a note what was read from how many.
fn select(
    path: &Path,
    what: &str,
    option: &str,
    asked: Option<usize>,
    count: usize,
    notes: &mut Vec<String>,
) -> Result<usize> {
    let k = asked.unwrap_or(0);
    if k >= count {
        let have = match count {
            1 => format!("one {what}"),
            n => format!("{n} {what}s (0 to {})", n - 1),
        };
        return Err(IoError::bad_argument(
            path,
            format!("{what} {k} does not exist: the file has {have}"),
        ));
    }
    if count > 1 {
        notes.push(format!(
            "{count} {what}s: read {what} {k} (choose with {option})"
        ));
    }
    Ok(k)
}

/// Reads a multi-page TIFF (or BigTIFF, ImageJ, OME-TIFF) as a volume.
pub(crate) fn read(path: &Path, opts: &ReadOptions, control: &Control) -> Result<LoadedVolume> {
    let (mut d, len) = open(path)?;
    let first = layout(path, &mut d, 0)?;
    let desc = description(path, &mut d)?;
    let (xy, res_unit) = resolution(&mut d);
    let compression = tag_u64(path, &mut d, Tag::Compression)?.unwrap_or(1);
    let strips = d
        .find_tag_unsigned_vec::<u64>(Tag::StripOffsets)
        .ok()
        .flatten();
    let strip_bytes = d
        .find_tag_unsigned_vec::<u64>(Tag::StripByteCounts)
        .ok()
        .flatten();
    let endian = match d.byte_order() {
        ::tiff::tags::ByteOrder::LittleEndian => Endian::Little,
        ::tiff::tags::ByteOrder::BigEndian => Endian::Big,
    };
    let bigtiff = is_bigtiff(path)?;

    // Every directory: its layout, and whether it is a full-resolution page of the stack.
    let mut main = vec![0usize];
    let mut skipped = 0usize;
    let mut ifds = 1usize;
    while d.more_images() {
        if ifds == MAX_PAGES {
            return Err(IoError::bad_file(
                path,
                format!("more than {MAX_PAGES} pages"),
            ));
        }
        d.next_image().map_err(|e| tiff_error(path, e))?;
        let kind = tag_u64(path, &mut d, Tag::NewSubfileType)?.unwrap_or(0);
        if kind & 0b101 != 0 {
            skipped += 1;
        } else {
            let l = layout(path, &mut d, ifds)?;
            if l != first {
                return Err(IoError::bad_file(
                    path,
                    format!(
                        "page {ifds} is {}, page 0 is {}: a stack's pages must agree",
                        l.describe(),
                        first.describe()
                    ),
                ));
            }
            main.push(ifds);
        }
        ifds += 1;
        if control.is_cancelled() {
            return Err(IoError::Cancelled {
                path: path.to_owned(),
            });
        }
    }

    let meta = meta_of(path, desc.as_deref(), opts.series.as_deref(), ifds)?;
    let mut notes = Vec::new();
    if skipped > 0 && !matches!(meta, Meta::Ome(_)) {
        notes.push(format!(
            "{skipped} reduced-resolution or mask pages left out"
        ));
    }
    let kind = if bigtiff { "BigTIFF" } else { "TIFF" };
    let plan = match meta {
        Meta::Plain => {
            let sample = select(
                path,
                "channel",
                "--channel",
                opts.channel,
                first.samples,
                &mut notes,
            )?;
            select(path, "time point", "--time", opts.time, 1, &mut notes)?;
            let spacing = plain_spacing(xy, res_unit, &mut notes);
            Plan {
                slices: main.len(),
                pages: main.clone(),
                sample,
                spacing,
                format: kind,
                notes,
                contiguous: false,
            }
        }
        Meta::ImageJ(ij) => imagej_plan(
            path,
            &ij,
            &first,
            &main,
            opts,
            xy,
            notes,
            (compression, &strips, &strip_bytes, len),
        )?,
        Meta::Ome(ome) => ome_plan(path, &ome, &first, opts, notes)?,
    };
    read_pages(path, d, len, first, plan, (endian, strips), opts, control)
}

fn is_bigtiff(path: &Path) -> Result<bool> {
    let mut head = [0u8; 4];
    let mut f = File::open(path).map_err(|e| IoError::io(path, "cannot open", e))?;
    f.read_exact(&mut head)
        .map_err(|e| IoError::io(path, "cannot read", e))?;
    Ok(matches!(head, [b'I', b'I', 43, 0] | [b'M', b'M', 0, 43]))
}

/// What a first page's description says: OME-XML, an ImageJ description, or nothing that
/// places the pages. `series` picks an OME image; `ifds` is the file's directory count.
fn meta_of(path: &Path, desc: Option<&str>, series: Option<&str>, ifds: usize) -> Result<Meta> {
    Ok(match desc {
        Some(t) if t.trim_start().starts_with("<?xml") || t.contains("<OME") => {
            Meta::Ome(parse_ome(path, t, series, ifds)?)
        }
        Some(t) if t.starts_with("ImageJ=") => Meta::ImageJ(parse_imagej(path, t)?),
        _ => Meta::Plain,
    })
}

/// Spacing of an ImageJ stack: the pixel size `xy` from the resolution tags (in ImageJ's unit),
/// the slice from `spacing=`, ImageJ's default 1 unit where absent.
fn imagej_spacing(ij: &ImageJ, xy: Option<[f64; 2]>, notes: &mut Vec<String>) -> [f64; 3] {
    let unit = ij.unit.as_deref().unwrap_or("pixel");
    let mm = mm_per_unit(unit).unwrap_or_else(|| {
        notes.push(format!(
            "ImageJ unit \"{unit}\" is not a length: sizes taken as mm"
        ));
        1.0
    });
    let [x, y] = xy.unwrap_or([1.0, 1.0]);
    [x * mm, y * mm, ij.spacing.unwrap_or(1.0) * mm]
}

/// Spacing of an OME image of `slices` planes: `PhysicalSizeX/Y/Z` in mm, a missing side taken
/// from the other, a missing slice spacing equal to the smaller pixel side, with notes.
fn ome_spacing(ome: &Ome, slices: usize, notes: &mut Vec<String>) -> [f64; 3] {
    let [px, py, pz] = ome.physical;
    let (x, y) = match (px, py) {
        (Some(x), Some(y)) => (x, y),
        (Some(x), None) | (None, Some(x)) => (x, x),
        (None, None) => {
            notes.push("no PhysicalSizeX/Y in the OME-XML: 1 mm assumed".to_owned());
            (1.0, 1.0)
        }
    };
    let z = pz.unwrap_or_else(|| {
        if slices > 1 {
            notes.push(format!(
                "no PhysicalSizeZ in the OME-XML: slice spacing taken as {:.6} mm",
                x.min(y)
            ));
        }
        x.min(y)
    });
    [x, y, z]
}

/// Spacing of a TIFF without ImageJ or OME metadata: from the resolution tags in inch or cm.
fn plain_spacing(xy: Option<[f64; 2]>, unit: u16, notes: &mut Vec<String>) -> [f64; 3] {
    let per_unit = match unit {
        2 => Some(25.4),
        3 => Some(10.0),
        _ => None,
    };
    match xy.zip(per_unit) {
        Some(([x, y], mm)) => {
            let (x, y) = (x * mm, y * mm);
            let z = x.min(y);
            notes.push(format!(
                "pixel size {x:.6} x {y:.6} mm from the TIFF resolution tags; slice spacing \
                 unknown: taken as {z:.6} mm"
            ));
            [x, y, z]
        }
        None => {
            notes.push("no voxel size in the file: 1 mm assumed".to_owned());
            [1.0; 3]
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn imagej_plan(
    path: &Path,
    ij: &ImageJ,
    first: &Layout,
    main: &[usize],
    opts: &ReadOptions,
    xy: Option<[f64; 2]>,
    mut notes: Vec<String>,
    (compression, strips, strip_bytes, len): (u64, &Option<Vec<u64>>, &Option<Vec<u64>>, u64),
) -> Result<Plan> {
    let contiguous = main.len() == 1 && ij.images > 1;
    if !contiguous && main.len() != ij.images {
        return Err(IoError::bad_file(
            path,
            format!(
                "the ImageJ description declares {} images, the file holds {} pages",
                ij.images,
                main.len()
            ),
        ));
    }
    if contiguous {
        // ImageJ's layout beyond 4 GB: uncompressed images one after the other from the first
        // page's strips, which must be contiguous and the file long enough.
        let (Some(offsets), Some(counts)) = (strips, strip_bytes) else {
            return Err(IoError::bad_file(
                path,
                "ImageJ stack without strip offsets",
            ));
        };
        if compression != 1 || first.samples != 1 {
            return Err(IoError::unsupported(
                path,
                "an ImageJ stack in one directory that is compressed or has several samples",
            ));
        }
        let joined = offsets
            .windows(2)
            .zip(counts.iter())
            .all(|(w, c)| w[0].checked_add(*c) == Some(w[1]));
        let need = offsets
            .first()
            .copied()
            .unwrap_or(0)
            .saturating_add(first.page_bytes().saturating_mul(ij.images as u64));
        if !joined || counts.iter().sum::<u64>() != first.page_bytes() {
            return Err(IoError::unsupported(
                path,
                "an ImageJ stack in one directory whose strips are not contiguous",
            ));
        }
        if need > len {
            return Err(IoError::bad_file(
                path,
                format!(
                    "truncated: the ImageJ description declares {} contiguous images ({need} \
                     bytes), the file has {len}",
                    ij.images
                ),
            ));
        }
        notes.push(format!(
            "ImageJ stack of {} images in one directory, read contiguous",
            ij.images
        ));
    }
    let (c_planes, samples) = (ij.channels, first.samples);
    if c_planes > 1 && samples > 1 {
        return Err(IoError::unsupported(
            path,
            "an ImageJ hyperstack of multi-sample (RGB) channels",
        ));
    }
    let channel = select(
        path,
        "channel",
        "--channel",
        opts.channel,
        c_planes * samples,
        &mut notes,
    )?;
    let time = select(
        path,
        "time point",
        "--time",
        opts.time,
        ij.frames,
        &mut notes,
    )?;
    let (plane_c, sample) = (channel / samples, channel % samples);
    // ImageJ's order: channel fastest, then slice, then frame.
    let pages = (0..ij.slices)
        .map(|z| {
            let k = plane_c + ij.channels * (z + ij.slices * time);
            if contiguous { k } else { main[k] }
        })
        .collect();
    let spacing = imagej_spacing(ij, xy, &mut notes);
    Ok(Plan {
        slices: ij.slices,
        pages,
        sample,
        spacing,
        format: "ImageJ TIFF",
        notes,
        contiguous,
    })
}

fn ome_plan(
    path: &Path,
    ome: &Ome,
    first: &Layout,
    opts: &ReadOptions,
    mut notes: Vec<String>,
) -> Result<Plan> {
    let [sx, sy, sz, sc, st] = ome.size;
    if [sx, sy] != [first.width, first.height] {
        return Err(IoError::bad_file(
            path,
            format!(
                "OME-XML: SizeX x SizeY = {sx} x {sy}, the pages are {} x {}",
                first.width, first.height
            ),
        ));
    }
    let samples = first.samples;
    if sc % samples != 0 {
        return Err(IoError::bad_file(
            path,
            format!("OME-XML: SizeC {sc} is not a multiple of the {samples} samples per pixel"),
        ));
    }
    notes.push(format!(
        "OME-TIFF: image '{}' ({} of {}), DimensionOrder XY{}",
        ome.label,
        ome.index + 1,
        ome.images,
        String::from_utf8_lossy(&ome.order)
    ));
    if ome.images > 1 {
        notes.push(format!(
            "the file describes {} images: choose one with --series (index, ID or Name)",
            ome.images
        ));
    }
    notes.extend(ome.notes.iter().cloned());
    let channel = select(path, "channel", "--channel", opts.channel, sc, &mut notes)?;
    let time = select(path, "time point", "--time", opts.time, st, &mut notes)?;
    let (plane_c, sample) = (channel / samples, channel % samples);
    let mut pages = Vec::with_capacity(sz);
    for z in 0..sz {
        let k = ome.plane(z, plane_c, time);
        let ifd = ome.ifds.get(k).copied().flatten().ok_or_else(|| {
            let [cz, cc, ct] = ome.coords(k);
            IoError::bad_file(
                path,
                format!(
                    "OME-XML: no TiffData places plane Z {cz} C {cc} T {ct} (SizeZ {sz} x SizeC \
                     {sc} x SizeT {st} planes, {} directories in the file)",
                    ome.directories
                ),
            )
        })?;
        pages.push(ifd);
    }
    let spacing = ome_spacing(ome, sz, &mut notes);
    Ok(Plan {
        slices: sz,
        pages,
        sample,
        spacing,
        format: "OME-TIFF",
        notes,
        contiguous: false,
    })
}

/// Copies sample `sample` of a decoded page into `out` (one value per pixel).
fn take_sample(result: &DecodingResult, layout: &Layout, sample: usize, out: &mut [f32]) -> bool {
    let n = layout.pixels();
    let s = layout.samples;
    macro_rules! take {
        ($v:expr, $f:expr) => {{
            let v = $v;
            if v.len() < n * s {
                return false;
            }
            if layout.planar {
                for (o, x) in out.iter_mut().zip(&v[sample * n..(sample + 1) * n]) {
                    *o = $f(*x);
                }
            } else {
                for (o, x) in out.iter_mut().zip(v.iter().skip(sample).step_by(s)) {
                    *o = $f(*x);
                }
            }
            true
        }};
    }
    match result {
        DecodingResult::U8(v) => take!(v, f32::from),
        DecodingResult::I8(v) => take!(v, f32::from),
        DecodingResult::U16(v) => take!(v, f32::from),
        DecodingResult::I16(v) => take!(v, f32::from),
        DecodingResult::U32(v) => take!(v, |x: u32| x as f32),
        DecodingResult::I32(v) => take!(v, |x: i32| x as f32),
        DecodingResult::U64(v) => take!(v, |x: u64| x as f32),
        DecodingResult::I64(v) => take!(v, |x: i64| x as f32),
        DecodingResult::F16(v) => take!(v, half::f16::to_f32),
        DecodingResult::F32(v) => take!(v, |x: f32| x),
        DecodingResult::F64(v) => take!(v, |x: f64| x as f32),
    }
}

/// Checks the memory, then reads the planned pages into a volume.
#[allow(clippy::too_many_arguments)]
fn read_pages(
    path: &Path,
    d: Tiff,
    len: u64,
    layout: Layout,
    plan: Plan,
    (endian, strips): (Endian, Option<Vec<u64>>),
    opts: &ReadOptions,
    control: &Control,
) -> Result<LoadedVolume> {
    let Plan {
        slices,
        pages,
        sample,
        spacing,
        format,
        mut notes,
        contiguous,
    } = plan;
    let dims = header_dims(path, [layout.width, layout.height, slices])?;
    let spacing = crate::read::header_spacing(spacing, &mut notes);
    let mut data = alloc_volume(path, &opts.limits, dims.len(), layout.page_bytes())?;
    let n = layout.pixels();
    if contiguous {
        let base = strips.and_then(|s| s.first().copied()).unwrap_or(0);
        let mut f = File::open(path).map_err(|e| IoError::io(path, "cannot open", e))?;
        let decode = Decode {
            dtype: layout.dtype,
            endian,
            scale: None,
            compressed: false,
        };
        for (z, &k) in pages.iter().enumerate() {
            let at = base.saturating_add(layout.page_bytes().saturating_mul(k as u64));
            f.seek(SeekFrom::Start(at))
                .map_err(|e| IoError::io(path, "cannot read", e))?;
            let part = control.part(z, slices);
            let plane = read_samples(
                path,
                BufReader::new((&mut f).take(layout.page_bytes())),
                decode,
                n,
                &opts.limits,
                &part,
            )?;
            data[z * n..(z + 1) * n].copy_from_slice(&plane);
        }
    } else {
        let mut d = d.with_limits(page_limits(len, layout.page_bytes()));
        let mut buf = DecodingResult::U8(Vec::new());
        control.report(0.0);
        for (z, &page) in pages.iter().enumerate() {
            d.seek_to_image(page).map_err(|e| tiff_error(path, e))?;
            d.read_image_to_buffer(&mut buf)
                .map_err(|e| tiff_error(path, e))?;
            if !take_sample(&buf, &layout, sample, &mut data[z * n..(z + 1) * n]) {
                return Err(IoError::bad_file(
                    path,
                    format!("page {page}: fewer samples decoded than its size declares"),
                ));
            }
            step(path, control, z + 1, slices)?;
        }
    }
    finish(path, (dims, spacing, data), layout.dtype, format, notes)
}

/// Reports `done` of `total` slices read, and stops when cancelled.
fn step(path: &Path, control: &Control, done: usize, total: usize) -> Result<()> {
    control.report(done as f32 / total as f32);
    if control.is_cancelled() {
        return Err(IoError::Cancelled {
            path: path.to_owned(),
        });
    }
    Ok(())
}

/// The loaded volume of a stack's samples (TIFFs carry no orientation and no modality).
fn finish(
    path: &Path,
    (dims, spacing, data): (ffp_core::Dims, ffp_core::Spacing, Vec<f32>),
    dtype: DataType,
    format: &'static str,
    mut notes: Vec<String>,
) -> Result<LoadedVolume> {
    precision_note(dtype, &mut notes);
    let volume = make_volume(path, dims, spacing, data)?;
    Ok(LoadedVolume {
        volume,
        format,
        source_dtype: dtype,
        orientation: None,
        modality: None,
        notes,
    })
}

/// The volume's samples, after checking that they and one decoded page fit the budget.
fn alloc_volume(path: &Path, limits: &Limits, count: usize, page_bytes: u64) -> Result<Vec<f32>> {
    let volume = ffp_core::memory::bytes_for::<f32>(count);
    limits
        .check(
            "volume and one decoded TIFF page",
            volume.saturating_add(page_bytes),
        )
        .map_err(|e| IoError::from_core_in_file(path, e))?;
    limits
        .alloc_zeroed_f32("volume", count)
        .map_err(|e| IoError::from_core_in_file(path, e))
}

/// Reads a folder of single-page TIFFs (in natural order of their names) as the slices of a
/// volume. The first file's metadata (ImageJ, OME-XML, resolution tags) gives the voxel size.
pub(crate) fn read_folder(
    dir: &Path,
    opts: &ReadOptions,
    control: &Control,
) -> Result<LoadedVolume> {
    let files = stack_files(dir)?;
    let (mut d, _) = open(&files[0])?;
    let first = layout(&files[0], &mut d, 0)?;
    let desc = description(&files[0], &mut d)?;
    let (xy, unit) = resolution(&mut d);
    let mut notes = vec![format!(
        "{} files, {} to {}",
        files.len(),
        name_of(&files[0]),
        name_of(&files[files.len() - 1])
    )];
    let spacing = match meta_of(&files[0], desc.as_deref(), None, 1)? {
        Meta::ImageJ(ij) => imagej_spacing(&ij, xy, &mut notes),
        Meta::Ome(ome) => ome_spacing(&ome, files.len(), &mut notes),
        Meta::Plain => plain_spacing(xy, unit, &mut notes),
    };
    let sample = select(
        dir,
        "channel",
        "--channel",
        opts.channel,
        first.samples,
        &mut notes,
    )?;
    select(dir, "time point", "--time", opts.time, 1, &mut notes)?;
    let dims = header_dims(dir, [first.width, first.height, files.len()])?;
    let spacing = crate::read::header_spacing(spacing, &mut notes);
    let mut data = alloc_volume(dir, &opts.limits, dims.len(), first.page_bytes())?;
    let n = first.pixels();
    let mut buf = DecodingResult::U8(Vec::new());
    control.report(0.0);
    for (z, file) in files.iter().enumerate() {
        let (d, len) = open(file)?;
        let mut d = d.with_limits(page_limits(len, first.page_bytes()));
        let l = layout(file, &mut d, 0)?;
        if l != first {
            return Err(IoError::bad_file(
                file,
                format!(
                    "is {}, {} is {}: a stack's files must agree",
                    l.describe(),
                    name_of(&files[0]),
                    first.describe()
                ),
            ));
        }
        if d.more_images() {
            return Err(IoError::unsupported(
                file,
                "a folder stack takes single-page TIFFs; this one has several pages (open it alone)",
            ));
        }
        d.read_image_to_buffer(&mut buf)
            .map_err(|e| tiff_error(file, e))?;
        if !take_sample(&buf, &first, sample, &mut data[z * n..(z + 1) * n]) {
            return Err(IoError::bad_file(
                file,
                "fewer samples decoded than its size declares",
            ));
        }
        step(dir, control, z + 1, files.len())?;
    }
    finish(
        dir,
        (dims, spacing, data),
        first.dtype,
        "TIFF folder",
        notes,
    )
}

fn name_of(p: &Path) -> String {
    p.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_order_sorts_numbers_by_value() {
        let mut names = vec![
            "img_10.tif",
            "img_2.tif",
            "IMG_1.tif",
            "img_02b.tif",
            "a.tif",
        ];
        names.sort_by_key(|n| natural_key(n));
        assert_eq!(
            names,
            [
                "a.tif",
                "IMG_1.tif",
                "img_2.tif",
                "img_02b.tif",
                "img_10.tif"
            ]
        );
    }

    #[test]
    fn units_convert_to_millimetres() {
        assert_eq!(mm_per_unit("µm"), Some(1e-3));
        assert_eq!(mm_per_unit("μm"), Some(1e-3)); // Greek mu, not the micro sign
        assert_eq!(mm_per_unit("\\u00B5m"), Some(1e-3)); // as ImageJ escapes it
        assert_eq!(mm_per_unit("nm"), Some(1e-6));
        assert_eq!(mm_per_unit("inch"), Some(25.4));
        assert_eq!(mm_per_unit("pixel"), None);
    }

    #[test]
    fn ome_plane_order_follows_dimension_order() {
        let xml = |order: &str| {
            format!(
                r#"<OME><Image ID="Image:0"><Pixels DimensionOrder="{order}" SizeX="2" SizeY="2" SizeZ="3" SizeC="2" SizeT="4"/></Image></OME>"#
            )
        };
        let p = Path::new("x.ome.tif");
        let ome = parse_ome(p, &xml("XYZCT"), None, 24).unwrap();
        assert_eq!(ome.plane(2, 1, 3), 2 + 3 * (1 + 2 * 3));
        let ome = parse_ome(p, &xml("XYCTZ"), None, 24).unwrap();
        assert_eq!(ome.plane(2, 1, 3), 1 + 2 * (3 + 4 * 2));
        for k in 0..24 {
            let [z, c, t] = ome.coords(k);
            assert_eq!(ome.plane(z, c, t), k);
        }
        // Too few directories for the planes.
        let err = parse_ome(p, &xml("XYZCT"), None, 23).unwrap_err();
        assert!(err.to_string().contains("directory 23"), "{err}");
    }

    #[test]
    fn ome_tiff_data_places_planes_by_first_and_count() {
        let p = Path::new("x.ome.tif");
        let xml = r#"<OME><Image ID="Image:0"><Pixels DimensionOrder="XYZCT" SizeX="2" SizeY="2" SizeZ="2" SizeC="2" SizeT="1">
            <TiffData IFD="3" FirstC="1" PlaneCount="2"/>
            <TiffData IFD="0" FirstZ="1"/>
            <TiffData IFD="1"/>
            </Pixels></Image></OME>"#;
        let ome = parse_ome(p, xml, None, 5).unwrap();
        // Planes in XYZCT: (z0 c0), (z1 c0), (z0 c1), (z1 c1).
        assert_eq!(ome.ifds, vec![Some(1), Some(0), Some(3), Some(4)]);
        // With 4 directories, directory 4 does not exist.
        let err = parse_ome(p, xml, None, 4).unwrap_err();
        assert!(err.to_string().contains("directory 4"), "{err}");
        // A second Image chosen by its ID, by index, and one that is not there.
        let two = xml.replace("</Image></OME>", "</Image><Image ID=\"Image:1\" Name=\"b\"><Pixels DimensionOrder=\"XYZCT\" SizeX=\"2\" SizeY=\"2\" SizeZ=\"1\" SizeC=\"1\" SizeT=\"1\"/></Image></OME>");
        for pick in ["Image:1", "b", "1"] {
            let ome = parse_ome(p, &two, Some(pick), 5).unwrap();
            assert_eq!((ome.size[2], ome.index, ome.images), (1, 1, 2), "{pick}");
        }
        assert!(parse_ome(p, &two, Some("2"), 5).is_err());
    }

    #[test]
    fn imagej_description_checks_its_counts() {
        let p = Path::new("x.tif");
        let ij = parse_imagej(
            p,
            "ImageJ=1.54f\nimages=12\nchannels=2\nslices=3\nframes=2\nunit=micron\nspacing=0.5\n",
        )
        .unwrap();
        assert_eq!((ij.channels, ij.slices, ij.frames), (2, 3, 2));
        assert_eq!(ij.spacing, Some(0.5));
        assert_eq!(ij.unit.as_deref(), Some("micron"));
        // A plain stack may give images alone.
        let ij = parse_imagej(p, "ImageJ=1.54f\nimages=7\n").unwrap();
        assert_eq!(ij.slices, 7);
        let err = parse_imagej(p, "ImageJ=1.54f\nimages=5\nchannels=2\nslices=3\n").unwrap_err();
        assert!(err.to_string().contains("images=5"), "{err}");
        assert!(parse_imagej(p, "ImageJ=\nslices=0\n").is_err());
    }
}
