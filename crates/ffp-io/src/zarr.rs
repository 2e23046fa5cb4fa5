//! OME-Zarr (OME-NGFF 0.4 on Zarr v2, 0.5 on Zarr v3, and older 0.1 to 0.3), through the
//! `zarrs` crate for the arrays; the NGFF metadata is read here.
//!
//! A store is a folder: a name ending in `.zarr`, or holding `.zgroup`/`.zattrs`/`.zarray`
//! (Zarr v2) or `zarr.json` (Zarr v3). Its group attributes hold `multiscales` (0.4: at the top;
//! 0.5: under `ome`); a plain Zarr array (no OME metadata) is read too, its last three axes
//! taken as `z, y, x` and its spacing as 1 mm, with a note.
//!
//! Axes: NGFF arrays are C order, the last axis fastest. The space axis named `x` is `i1`, `y`
//! is `i2`, `z` is `i3` (space axes with other names: the last is `i1`, and so on), so an array
//! of shape `(z, y, x)` is already in ffp's order. A 2D image `(y, x)` is one slice. The channel
//! axis (type `channel`) and the time axis (type `time`) give one index each,
//! [`ReadOptions::channel`] and [`ReadOptions::time`] (default 0; the notes say how many).
//! Several multiscales images in one group: [`ReadOptions::series`] picks one by index or name.
//!
//! Voxel size: the `scale` transformations of the level's dataset times those of the whole
//! multiscales (NGFF 0.4 allows one), in each space axis's `unit` (UDUNITS-2 names such as
//! `micrometer`, converted to mm); a space axis without a unit is taken as micrometres, with a
//! note. Translations place the level, they do not change its spacing; OME-Zarr says nothing of
//! patient orientation, so there is none.
//!
//! Level ([`ReadOptions::level`]): the datasets are ordered finest first; by default the finest
//! whose `f32` volume and two decoded chunks (the chunk and the part taken from it) fit the
//! memory budget, with a note saying which level of how many and why.
//!
//! Reading is chunk by chunk: for each chunk that holds voxels of the selected channel and time
//! point, that part is decoded (missing chunks are the array's fill value), converted to `f32`
//! and placed; no copy of the whole array is made. Before `zarrs` sees a level, its metadata is
//! checked here: shapes that agree with the axes, non-zero chunk sizes, element counts that fit,
//! a data type ffp reads (integers of 8 to 64 bits, float16/32/64), dataset paths inside the store;
//! each chunk file must be no larger than its chunk could need.

use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

use ffp_core::{Control, Limits};
use serde_json::Value;
use zarrs::array::{Array, ArrayCreateError, ArrayError, ArraySubset};
use zarrs::filesystem::FilesystemStore;

use crate::read::{LoadedVolume, ReadOptions, header_dims, make_volume, precision_note};
use crate::sample::DataType;
use crate::{IoError, Result};

/// The longest metadata document read (`.zattrs`, `.zarray`, `zarr.json`).
const MAX_JSON_BYTES: u64 = 16 << 20;
/// The most dimensions an NGFF image has (t, c, z, y, x).
const MAX_DIMS: usize = 5;
/// The most levels of a multiscales image, and images of a group.
const MAX_LEVELS: usize = 64;

/// Whether `dir` is a Zarr store: a folder named `*.zarr`, or one holding Zarr metadata.
#[must_use]
pub fn is_store(dir: &Path) -> bool {
    if !dir.is_dir() {
        return false;
    }
    let named = dir
        .file_name()
        .is_some_and(|n| n.to_string_lossy().to_ascii_lowercase().ends_with(".zarr"));
    named
        || [".zgroup", ".zattrs", ".zarray", "zarr.json"]
            .iter()
            .any(|f| dir.join(f).is_file())
}

/// One axis of the image, as the metadata names it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Axis {
    /// `x`, `y`, `z`, `c`, `t`, ...
    pub name: String,
    /// `space`, `channel`, `time`, or what the file says (empty when it says nothing).
    pub kind: String,
    /// The unit, if given.
    pub unit: Option<String>,
}

/// What an axis is to the reader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    /// Space axis of the volume: 0 is `i1` (x), 1 `i2` (y), 2 `i3` (z).
    Space(usize),
    Channel,
    Time,
    /// Another axis: index 0 is read.
    Other,
}

/// One resolution level.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// The dataset's path inside the store.
    pub path: String,
    /// The array's shape, in the file's axis order.
    pub shape: Vec<u64>,
    /// The chunk shape (for a sharded array, the shard's).
    pub chunks: Vec<u64>,
    /// The volume's `(n1, n2, n3)`.
    pub dims: [usize; 3],
    /// The voxel size `(d1, d2, d3)` in mm (before zero or non-finite ones are made 1 mm).
    pub spacing_mm: [f64; 3],
}

impl Level {
    /// Bytes of the `f32` volume of this level.
    #[must_use]
    pub fn volume_bytes(&self) -> u64 {
        self.dims
            .iter()
            .fold(4u64, |b, &n| b.saturating_mul(n as u64))
    }
}

/// The metadata of a store: every level, the one [`read_volume`](crate::read_volume) would read
/// with the same options, and the selections. Reading it touches no chunk.
#[derive(Debug, Clone, PartialEq)]
pub struct StoreInfo {
    /// `"OME-Zarr 0.4"`, `"OME-Zarr 0.5"`, ... or `"Zarr array"` for a plain array.
    pub format: &'static str,
    /// The Zarr format, 2 or 3.
    pub zarr_format: u8,
    /// The multiscales image's name, if it has one.
    pub name: Option<String>,
    /// The axes, in the file's order.
    pub axes: Vec<Axis>,
    /// The levels, finest first.
    pub levels: Vec<Level>,
    /// The level read.
    pub level: usize,
    /// The stored sample type (of the level read).
    pub dtype: DataType,
    /// Channels and time points the image has (1 without such an axis).
    pub channels: usize,
    /// Time points.
    pub times: usize,
    /// The channel and time point read.
    pub channel: usize,
    /// The time point read.
    pub time: usize,
    /// What the user should know (the level chosen and why, assumed units, selections).
    pub notes: Vec<String>,
}

/// A level's array metadata as read from its `.zarray` or `zarr.json`, checked.
#[derive(Debug, Clone)]
struct ArrayMeta {
    shape: Vec<u64>,
    chunks: Vec<u64>,
    dtype: DataType,
}

/// The parsed store, with the paths needed to read it.
struct Store {
    root: PathBuf,
    info: StoreInfo,
    roles: Vec<Role>,
}

fn bad(path: &Path, msg: impl Into<String>) -> IoError {
    IoError::bad_file(path, msg)
}

/// Reads and parses a JSON document of the store, `None` if it does not exist.
fn read_json(path: &Path) -> Result<Option<Value>> {
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(IoError::io(path, "cannot open", e)),
    };
    if !meta.is_file() {
        return Err(bad(path, "is not a file"));
    }
    if meta.len() > MAX_JSON_BYTES {
        return Err(bad(
            path,
            format!(
                "a metadata document of {} bytes (more than {MAX_JSON_BYTES} is not metadata)",
                meta.len()
            ),
        ));
    }
    let text = std::fs::read(path).map_err(|e| IoError::io(path, "cannot read", e))?;
    serde_json::from_slice(&text)
        .map(Some)
        .map_err(|e| bad(path, format!("not valid JSON: {e}")))
}

/// A count from the metadata as `usize`, at most `max`.
fn count_of(v: u64, max: u64) -> Option<usize> {
    (v <= max).then(|| usize::try_from(v).ok()).flatten()
}

fn u64_list(file: &Path, v: Option<&Value>, what: &str) -> Result<Vec<u64>> {
    let list = v
        .and_then(Value::as_array)
        .ok_or_else(|| bad(file, format!("no {what} list")))?;
    list.iter()
        .map(|x| {
            x.as_u64()
                .ok_or_else(|| bad(file, format!("{what} {x} is not a whole number")))
        })
        .collect()
}

/// The sample type of a Zarr v2 `dtype` (NumPy's `<u2`, `|u1`, `>f8`, ...).
fn dtype_v2(file: &Path, v: &Value) -> Result<DataType> {
    let Some(s) = v.as_str() else {
        return Err(IoError::unsupported(
            file,
            format!("structured data type {v}"),
        ));
    };
    let code = s.trim_start_matches(['<', '>', '|', '=']);
    Ok(match code {
        "u1" => DataType::U8,
        "i1" => DataType::I8,
        "u2" => DataType::U16,
        "i2" => DataType::I16,
        "u4" => DataType::U32,
        "i4" => DataType::I32,
        "u8" => DataType::U64,
        "i8" => DataType::I64,
        "f2" => DataType::F16,
        "f4" => DataType::F32,
        "f8" => DataType::F64,
        other => {
            return Err(IoError::unsupported(
                file,
                format!(
                    "data type {other} ({}); ffp reads integers and floats",
                    dtype_kind(other)
                ),
            ));
        }
    })
}

/// What a refused data type is, for the message.
fn dtype_kind(code: &str) -> &'static str {
    match code.chars().next() {
        Some('b') => "boolean",
        Some('c') => "complex",
        Some('U' | 'S') => "text",
        _ => "not a number type",
    }
}

/// The sample type of a Zarr v3 `data_type`.
fn dtype_v3(file: &Path, v: &Value) -> Result<DataType> {
    let name = v
        .as_str()
        .or_else(|| v.get("name").and_then(Value::as_str))
        .unwrap_or("");
    Ok(match name {
        "uint8" => DataType::U8,
        "int8" => DataType::I8,
        "uint16" => DataType::U16,
        "int16" => DataType::I16,
        "uint32" => DataType::U32,
        "int32" => DataType::I32,
        "uint64" => DataType::U64,
        "int64" => DataType::I64,
        "float16" => DataType::F16,
        "float32" => DataType::F32,
        "float64" => DataType::F64,
        _ => {
            return Err(IoError::unsupported(
                file,
                format!("data type {v}; ffp reads integers of 8 to 64 bits and float16/32/64"),
            ));
        }
    })
}

/// Reads and checks a level's array metadata (`zarr_format` 2: `.zarray`; 3: `zarr.json`).
fn array_meta(dir: &Path, zarr_format: u8) -> Result<ArrayMeta> {
    let (file, want) = if zarr_format == 3 {
        (dir.join("zarr.json"), "zarr.json")
    } else {
        (dir.join(".zarray"), ".zarray")
    };
    let Some(v) = read_json(&file)? else {
        return Err(bad(
            dir,
            format!(
                "the level's array is missing (no {want} in {})",
                dir.display()
            ),
        ));
    };
    let shape = u64_list(&file, v.get("shape"), "shape")?;
    let (chunks, dtype) = if zarr_format == 3 {
        if v.get("node_type").and_then(Value::as_str) != Some("array") {
            return Err(bad(&file, "is not an array's metadata (node_type)"));
        }
        let grid = v.get("chunk_grid");
        let name = grid.and_then(|g| g.get("name")).and_then(Value::as_str);
        if name != Some("regular") {
            return Err(IoError::unsupported(
                &file,
                format!(
                    "chunk grid {}",
                    grid.map_or("none".to_owned(), Value::to_string)
                ),
            ));
        }
        let chunks = u64_list(
            &file,
            grid.and_then(|g| g.get("configuration"))
                .and_then(|c| c.get("chunk_shape")),
            "chunk_shape",
        )?;
        let dtype = dtype_v3(&file, v.get("data_type").unwrap_or(&Value::Null))?;
        (chunks, dtype)
    } else {
        let chunks = u64_list(&file, v.get("chunks"), "chunks")?;
        let dtype = dtype_v2(&file, v.get("dtype").unwrap_or(&Value::Null))?;
        (chunks, dtype)
    };
    if shape.is_empty() || shape.len() > MAX_DIMS {
        return Err(bad(
            &file,
            format!(
                "a {}-dimensional array (NGFF images have 2 to 5)",
                shape.len()
            ),
        ));
    }
    if chunks.len() != shape.len() {
        return Err(bad(
            &file,
            format!("chunks {chunks:?} do not match the shape {shape:?}"),
        ));
    }
    if let Some(k) = chunks.iter().position(|&c| c == 0) {
        return Err(bad(&file, format!("chunk size 0 along axis {k}")));
    }
    // Element counts that fit in u64 (zarrs multiplies them), and at least one element.
    for (what, dims) in [("shape", &shape), ("chunks", &chunks)] {
        if dims
            .iter()
            .try_fold(1u64, |p, &n| p.checked_mul(n))
            .is_none()
        {
            return Err(bad(
                &file,
                format!("{what} {dims:?}: too many elements to count"),
            ));
        }
    }
    if shape.contains(&0) {
        return Err(bad(&file, format!("an empty array (shape {shape:?})")));
    }
    Ok(ArrayMeta {
        shape,
        chunks,
        dtype,
    })
}

/// A dataset path from the metadata, refused unless it names a folder inside the store.
fn dataset_dir(root: &Path, path: &str) -> Result<PathBuf> {
    let p = Path::new(path);
    let plain = !path.is_empty()
        && !path.contains('\\')
        && p.components().all(|c| matches!(c, Component::Normal(_)));
    if !plain {
        return Err(bad(
            root,
            format!("dataset path '{path}' does not name a folder inside the store"),
        ));
    }
    let dir = root.join(p);
    // A symbolic link inside the store may still point out of it.
    if let (Ok(r), Ok(d)) = (std::fs::canonicalize(root), std::fs::canonicalize(&dir))
        && !d.starts_with(&r)
    {
        return Err(bad(
            root,
            format!(
                "dataset path '{path}' leads outside the store, to {}",
                d.display()
            ),
        ));
    }
    Ok(dir)
}

/// The group's attributes and Zarr format, or the root array's metadata format.
enum Root {
    Group { zarr_format: u8, attrs: Value },
    Array { zarr_format: u8 },
}

fn root_of(root: &Path) -> Result<Root> {
    if let Some(v) = read_json(&root.join("zarr.json"))? {
        let file = root.join("zarr.json");
        if v.get("zarr_format").and_then(Value::as_u64) != Some(3) {
            return Err(bad(&file, "zarr_format is not 3"));
        }
        return match v.get("node_type").and_then(Value::as_str) {
            Some("group") => Ok(Root::Group {
                zarr_format: 3,
                attrs: v.get("attributes").cloned().unwrap_or(Value::Null),
            }),
            Some("array") => Ok(Root::Array { zarr_format: 3 }),
            other => Err(bad(
                &file,
                format!("node_type {other:?} is neither group nor array"),
            )),
        };
    }
    if root.join(".zarray").is_file() {
        return Ok(Root::Array { zarr_format: 2 });
    }
    let attrs = read_json(&root.join(".zattrs"))?;
    let group = read_json(&root.join(".zgroup"))?;
    if attrs.is_none() && group.is_none() {
        return Err(bad(
            root,
            "not a Zarr store: no zarr.json, .zgroup, .zattrs or .zarray",
        ));
    }
    Ok(Root::Group {
        zarr_format: 2,
        attrs: attrs.unwrap_or(Value::Null),
    })
}

/// The multiscales list of a group's attributes and the NGFF version, if any.
fn multiscales(attrs: &Value) -> Option<(&Vec<Value>, Option<String>)> {
    let ome = attrs.get("ome");
    let list = ome
        .and_then(|o| o.get("multiscales"))
        .or_else(|| attrs.get("multiscales"))?
        .as_array()?;
    let version = ome
        .and_then(|o| o.get("version"))
        .or_else(|| list.first().and_then(|m| m.get("version")))
        .and_then(Value::as_str)
        .map(str::to_owned);
    Some((list, version))
}

fn format_name(version: Option<&str>, zarr_format: u8) -> &'static str {
    match version {
        Some("0.1") => "OME-Zarr 0.1",
        Some("0.2") => "OME-Zarr 0.2",
        Some("0.3") => "OME-Zarr 0.3",
        Some("0.4") => "OME-Zarr 0.4",
        Some("0.5") => "OME-Zarr 0.5",
        _ if zarr_format == 3 => "OME-Zarr (Zarr v3)",
        _ => "OME-Zarr (Zarr v2)",
    }
}

/// The axes of a multiscales entry (0.4+: objects; 0.3: names; 0.1/0.2: none, meaning tczyx).
fn axes_of(file: &Path, ms: &Value, ndim: usize) -> Result<Vec<Axis>> {
    let Some(list) = ms.get("axes") else {
        if ndim != 5 {
            return Err(bad(
                file,
                format!("no axes, and a {ndim}-dimensional array (NGFF 0.1 and 0.2 are 5D tczyx)"),
            ));
        }
        return Ok("tczyx"
            .chars()
            .map(|c| Axis {
                name: c.to_string(),
                kind: String::new(),
                unit: None,
            })
            .collect());
    };
    let list = list
        .as_array()
        .ok_or_else(|| bad(file, "axes is not a list"))?;
    list.iter()
        .map(|a| {
            if let Some(name) = a.as_str() {
                return Ok(Axis {
                    name: name.to_owned(),
                    kind: String::new(),
                    unit: None,
                });
            }
            let name = a
                .get("name")
                .and_then(Value::as_str)
                .ok_or_else(|| bad(file, format!("axis {a} has no name")))?;
            let text = |k: &str| a.get(k).and_then(Value::as_str).map(str::to_owned);
            Ok(Axis {
                name: name.to_owned(),
                kind: text("type").unwrap_or_default(),
                unit: text("unit"),
            })
        })
        .collect()
}

/// What each axis is: x, y, z (by name, else the last space axes), channel, time, other.
fn roles_of(file: &Path, axes: &[Axis]) -> Result<Vec<Role>> {
    let lower = |s: &str| s.to_ascii_lowercase();
    let mut roles: Vec<Role> = axes
        .iter()
        .map(
            |a| match (lower(&a.kind).as_str(), lower(&a.name).as_str()) {
                ("channel", _) | ("", "c") => Role::Channel,
                ("time", _) | ("", "t") => Role::Time,
                ("space", _) | ("", "x" | "y" | "z") => Role::Space(usize::MAX),
                _ => Role::Other,
            },
        )
        .collect();
    let space: Vec<usize> = (0..axes.len())
        .filter(|&k| roles[k] == Role::Space(usize::MAX))
        .collect();
    if !(2..=3).contains(&space.len()) {
        return Err(bad(
            file,
            format!("{} space axes (an image has 2 or 3)", space.len()),
        ));
    }
    let named: Vec<Option<usize>> = space
        .iter()
        .map(|&k| match lower(&axes[k].name).as_str() {
            "x" => Some(0),
            "y" => Some(1),
            "z" => Some(2),
            _ => None,
        })
        .collect();
    let by_name =
        named.iter().all(Option::is_some) && (space.len() == 3 || !named.contains(&Some(2)));
    for (j, &k) in space.iter().enumerate() {
        roles[k] = Role::Space(if by_name {
            named[j].unwrap_or(0)
        } else {
            space.len() - 1 - j
        });
    }
    for what in [Role::Channel, Role::Time] {
        if roles.iter().filter(|r| **r == what).count() > 1 {
            return Err(bad(file, format!("two {what:?} axes").to_lowercase()));
        }
    }
    for a in 0..space.len() {
        if roles.iter().filter(|r| **r == Role::Space(a)).count() != 1 {
            return Err(bad(file, "two space axes of the same name"));
        }
    }
    Ok(roles)
}

/// The product of the `scale` transformations of a list, of length `ndim` (1 where none).
fn scales(file: &Path, list: Option<&Value>, ndim: usize, scale: &mut [f64]) -> Result<()> {
    let Some(list) = list else {
        return Ok(());
    };
    let list = list
        .as_array()
        .ok_or_else(|| bad(file, "coordinateTransformations is not a list"))?;
    for t in list {
        let kind = t.get("type").and_then(Value::as_str).unwrap_or("");
        match kind {
            "scale" | "translation" => {
                let Some(values) = t.get(kind).and_then(Value::as_array) else {
                    if t.get("path").is_some() {
                        return Err(IoError::unsupported(
                            file,
                            format!("a {kind} given by a path ({t})"),
                        ));
                    }
                    return Err(bad(file, format!("a {kind} without values: {t}")));
                };
                if values.len() != ndim {
                    return Err(bad(
                        file,
                        format!("a {kind} of {} values for {ndim} axes", values.len()),
                    ));
                }
                let values: Vec<f64> = values
                    .iter()
                    .map(|x| {
                        x.as_f64()
                            .filter(|v| v.is_finite())
                            .ok_or_else(|| bad(file, format!("{kind} value {x} is not a number")))
                    })
                    .collect::<Result<_>>()?;
                if kind == "scale" {
                    for (s, v) in scale.iter_mut().zip(values) {
                        *s *= v;
                    }
                }
            }
            "identity" => {}
            other => {
                return Err(IoError::unsupported(
                    file,
                    format!("coordinate transformation '{other}'"),
                ));
            }
        }
    }
    Ok(())
}

/// Reads a store's metadata: every level, the level chosen, the selections (no chunk is read).
///
/// # Errors
/// [`IoError::BadFile`] for malformed or inconsistent metadata, [`IoError::Unsupported`] for
/// data types and layouts ffp does not read, [`IoError::BadArgument`] for a level, channel, time
/// point or image the store does not have, [`IoError::TooLarge`] when no level (or the level
/// asked for) fits the memory budget.
pub fn describe(path: &Path, opts: &ReadOptions) -> Result<StoreInfo> {
    parse(path, opts).map(|s| s.info)
}

fn parse(root: &Path, opts: &ReadOptions) -> Result<Store> {
    let (zarr_format, attrs) = match root_of(root)? {
        Root::Array { zarr_format } => return plain_array(root, zarr_format, opts),
        Root::Group { zarr_format, attrs } => (zarr_format, attrs),
    };
    let meta_file = root.join(if zarr_format == 3 {
        "zarr.json"
    } else {
        ".zattrs"
    });
    let Some((list, version)) = multiscales(&attrs) else {
        let hint = if attrs.get("bioformats2raw.layout").is_some()
            || attrs
                .get("ome")
                .and_then(|o| o.get("bioformats2raw.layout"))
                .is_some()
        {
            ": a bioformats2raw container; open one of its images (the folder 0 inside)"
        } else if attrs.get("plate").is_some()
            || attrs.get("ome").and_then(|o| o.get("plate")).is_some()
        {
            ": an HCS plate; open one of its fields (row/column/field folders)"
        } else {
            ""
        };
        return Err(bad(
            &meta_file,
            format!("no OME-Zarr multiscales metadata{hint}"),
        ));
    };
    let mut notes = Vec::new();
    if list.is_empty() || list.len() > MAX_LEVELS {
        return Err(bad(
            &meta_file,
            format!("{} multiscales images", list.len()),
        ));
    }
    let pick = match opts.series.as_deref() {
        None => 0,
        Some(s) => s
            .parse::<usize>()
            .ok()
            .filter(|&k| k < list.len())
            .or_else(|| {
                list.iter()
                    .position(|m| m.get("name").and_then(Value::as_str) == Some(s))
            })
            .ok_or_else(|| {
                IoError::bad_argument(
                    root,
                    format!(
                        "no multiscales image '{s}': the store has {} (by index from 0, or name)",
                        list.len()
                    ),
                )
            })?,
    };
    if list.len() > 1 {
        notes.push(format!(
            "{} multiscales images: read image {pick} (choose with --series, index or name)",
            list.len()
        ));
    }
    let ms = &list[pick];
    let name = ms.get("name").and_then(Value::as_str).map(str::to_owned);
    let datasets = ms
        .get("datasets")
        .and_then(Value::as_array)
        .filter(|d| !d.is_empty() && d.len() <= MAX_LEVELS)
        .ok_or_else(|| bad(&meta_file, "multiscales without datasets (1 to 64 levels)"))?;
    // The axes count is known from the first level's array.
    let mut axes: Option<Vec<Axis>> = None;
    let mut roles = Vec::new();
    let mut levels = Vec::new();
    let mut dtype = None;
    for (k, d) in datasets.iter().enumerate() {
        let path = d
            .get("path")
            .and_then(Value::as_str)
            .ok_or_else(|| bad(&meta_file, format!("dataset {k} has no path")))?;
        let dir = dataset_dir(root, path)?;
        let a = array_meta(&dir, zarr_format)?;
        let ndim = a.shape.len();
        if axes.is_none() {
            let ax = axes_of(&meta_file, ms, ndim)?;
            roles = roles_of(&meta_file, &ax)?;
            axes = Some(ax);
        }
        let ax = axes.as_deref().unwrap_or_default();
        if ax.len() != ndim {
            return Err(bad(
                &meta_file,
                format!(
                    "{} axes, but level {k} ('{path}') has {ndim} dimensions {:?}",
                    ax.len(),
                    a.shape
                ),
            ));
        }
        let mut scale = vec![1.0; ndim];
        scales(
            &meta_file,
            d.get("coordinateTransformations"),
            ndim,
            &mut scale,
        )?;
        scales(
            &meta_file,
            ms.get("coordinateTransformations"),
            ndim,
            &mut scale,
        )?;
        let level = level_of(root, path, &a, &roles, ax, &scale, k == 0, &mut notes)?;
        if k == 0 {
            dtype = Some(a.dtype);
        } else if levels.first().is_some_and(|l0: &Level| {
            (0..ndim).any(|j| !matches!(roles[j], Role::Space(_)) && l0.shape[j] != a.shape[j])
        }) {
            return Err(bad(
                &meta_file,
                format!(
                    "level {k} ('{path}') has shape {:?}: its channels or time points differ \
                     from level 0's",
                    a.shape
                ),
            ));
        }
        levels.push(level);
    }
    let axes = axes.unwrap_or_default();
    let l0 = &levels[0];
    let (channels, times) = channel_time_counts(&l0.shape, &roles);
    let fmt = format_name(version.as_deref(), zarr_format);
    let mut info = StoreInfo {
        format: fmt,
        zarr_format,
        name,
        axes,
        levels,
        level: 0,
        dtype: dtype.unwrap_or(DataType::F32),
        channels,
        times,
        channel: 0,
        time: 0,
        notes,
    };
    finish_info(root, &mut info, &roles, opts)?;
    // The level's own data type (levels normally share one).
    let lv = &info.levels[info.level];
    info.dtype = array_meta(&root.join(&lv.path), zarr_format)?.dtype;
    Ok(Store {
        root: root.to_owned(),
        info,
        roles,
    })
}

/// Channels and time points of a shape.
fn channel_time_counts(shape: &[u64], roles: &[Role]) -> (usize, usize) {
    let of = |want: Role| {
        roles
            .iter()
            .position(|r| *r == want)
            .map_or(1, |k| usize::try_from(shape[k]).unwrap_or(usize::MAX))
    };
    (of(Role::Channel), of(Role::Time))
}

/// A level's dimensions and spacing from its shape, axes and scale.
#[allow(clippy::too_many_arguments)]
fn level_of(
    root: &Path,
    path: &str,
    a: &ArrayMeta,
    roles: &[Role],
    axes: &[Axis],
    scale: &[f64],
    first: bool,
    notes: &mut Vec<String>,
) -> Result<Level> {
    let mut dims = [1usize; 3];
    let mut spacing = [f64::NAN; 3];
    for (j, role) in roles.iter().enumerate() {
        let Role::Space(s) = *role else { continue };
        dims[s] = count_of(a.shape[j], 1 << 40).ok_or_else(|| {
            bad(
                root,
                format!(
                    "level '{path}': {} voxels along {}",
                    a.shape[j], axes[j].name
                ),
            )
        })?;
        let mm = match axes[j].unit.as_deref() {
            Some(u) => crate::tiff_read::mm_per_unit(u).unwrap_or_else(|| {
                if first {
                    notes.push(format!(
                        "axis {}: unit '{u}' is not a length ffp knows; its scale taken as mm",
                        axes[j].name
                    ));
                }
                1.0
            }),
            None => {
                if first {
                    notes.push(format!(
                        "axis {} has no unit: its scale taken as micrometres",
                        axes[j].name
                    ));
                }
                1e-3
            }
        };
        spacing[s] = scale[j] * mm;
    }
    let two_d = !roles.contains(&Role::Space(2));
    if two_d {
        // One slice; its thickness the finer in-plane spacing.
        spacing[2] = spacing[0].abs().min(spacing[1].abs());
        if first {
            notes.push("a 2D image (y, x): read as one slice".to_owned());
        }
    }
    Ok(Level {
        path: path.to_owned(),
        shape: a.shape.clone(),
        chunks: a.chunks.clone(),
        dims,
        spacing_mm: spacing,
    })
}

/// A plain Zarr array at the store's root: axes right-aligned to (t, c, z, y, x), spacing 1 mm.
fn plain_array(root: &Path, zarr_format: u8, opts: &ReadOptions) -> Result<Store> {
    let a = array_meta(root, zarr_format)?;
    let names = &"tczyx"[MAX_DIMS - a.shape.len()..];
    let axes: Vec<Axis> = names
        .chars()
        .map(|c| Axis {
            name: c.to_string(),
            kind: match c {
                't' => "time",
                'c' => "channel",
                _ => "space",
            }
            .to_owned(),
            unit: Some("millimeter".to_owned()),
        })
        .collect();
    let roles = roles_of(root, &axes)?;
    let mut notes = vec![format!(
        "a plain Zarr array, no OME-Zarr metadata: axes taken as ({}), spacing 1 mm",
        names
            .chars()
            .map(String::from)
            .collect::<Vec<_>>()
            .join(", ")
    )];
    let level = level_of(
        root,
        "",
        &a,
        &roles,
        &axes,
        &vec![1.0; a.shape.len()],
        true,
        &mut notes,
    )?;
    let (channels, times) = channel_time_counts(&a.shape, &roles);
    let mut info = StoreInfo {
        format: "Zarr array",
        zarr_format,
        name: None,
        axes,
        levels: vec![level],
        level: 0,
        dtype: a.dtype,
        channels,
        times,
        channel: 0,
        time: 0,
        notes,
    };
    finish_info(root, &mut info, &roles, opts)?;
    Ok(Store {
        root: root.to_owned(),
        info,
        roles,
    })
}

/// Bytes one decoded chunk of a level takes (all its axes, the whole chunk shape).
fn chunk_bytes(level: &Level, dtype: DataType) -> u64 {
    level
        .chunks
        .iter()
        .fold(dtype.size() as u64, |b, &n| b.saturating_mul(n))
}

/// Bytes reading a level needs: its `f32` volume, a decoded chunk and the part taken from it.
fn level_bytes(level: &Level, dtype: DataType) -> u64 {
    level
        .volume_bytes()
        .saturating_add(chunk_bytes(level, dtype).saturating_mul(2))
}

/// Chooses the level and checks the channel and time point.
fn finish_info(
    root: &Path,
    info: &mut StoreInfo,
    roles: &[Role],
    opts: &ReadOptions,
) -> Result<()> {
    let n = info.levels.len();
    let limits: &Limits = &opts.limits;
    let h = ffp_core::memory::human_bytes;
    let what = |k: usize| {
        let l = &info.levels[k];
        format!(
            "level {k} of {n} ({}x{}x{} as f32, and two decoded chunks)",
            l.dims[0], l.dims[1], l.dims[2]
        )
    };
    let level = match opts.level {
        Some(k) if k >= n => {
            let have = if n == 1 {
                "one level (0)".to_owned()
            } else {
                format!("{n} levels (0 to {})", n - 1)
            };
            return Err(IoError::bad_argument(
                root,
                format!("level {k} does not exist: the store has {have}"),
            ));
        }
        Some(k) => {
            limits
                .check(&what(k), level_bytes(&info.levels[k], info.dtype))
                .map_err(|e| IoError::from_core_in_file(root, e))?;
            if n > 1 {
                info.notes.push(format!("level {k} of {n} (asked for)"));
            }
            k
        }
        None => {
            let fits =
                (0..n).find(|&k| level_bytes(&info.levels[k], info.dtype) <= limits.memory_bytes);
            let Some(k) = fits else {
                // Every level is over the budget: the coarsest's check says by how much.
                let k = n - 1;
                return Err(
                    match limits.check(&what(k), level_bytes(&info.levels[k], info.dtype)) {
                        Err(e) => IoError::from_core_in_file(root, e),
                        Ok(()) => bad(root, "no level fits the memory budget"),
                    },
                );
            };
            if n > 1 {
                let l = &info.levels[k];
                let dims = format!("{}x{}x{}", l.dims[0], l.dims[1], l.dims[2]);
                info.notes.push(if k == 0 {
                    format!("level 0 of {n} ({dims}, the finest; --level picks another)")
                } else {
                    format!(
                        "level {k} of {n} ({dims}): the finest that fits the memory budget of {} \
                         (level {} needs {}); --level picks another",
                        h(limits.memory_bytes),
                        k - 1,
                        h(level_bytes(&info.levels[k - 1], info.dtype))
                    )
                });
            }
            k
        }
    };
    info.level = level;
    let select =
        |what: &str, option: &str, asked: Option<usize>, count: usize, notes: &mut Vec<String>| {
            let k = asked.unwrap_or(0);
            if k >= count {
                let have = match count {
                    1 => format!("one {what}"),
                    c => format!("{c} {what}s (0 to {})", c - 1),
                };
                return Err(IoError::bad_argument(
                    root,
                    format!("{what} {k} does not exist: the store has {have}"),
                ));
            }
            if count > 1 {
                notes.push(format!(
                    "{count} {what}s: read {what} {k} (choose with {option})"
                ));
            }
            Ok(k)
        };
    info.channel = select(
        "channel",
        "--channel",
        opts.channel,
        info.channels,
        &mut info.notes,
    )?;
    info.time = select(
        "time point",
        "--time",
        opts.time,
        info.times,
        &mut info.notes,
    )?;
    let l = &info.levels[level];
    for (j, r) in roles.iter().enumerate() {
        if *r == Role::Other && l.shape[j] > 1 {
            info.notes.push(format!(
                "axis {} has {} entries: read the first",
                info.axes[j].name, l.shape[j]
            ));
        }
    }
    Ok(())
}

/// Reads an OME-Zarr store (or a plain Zarr array) as a volume: the level, channel and time
/// point of [`describe`], chunk by chunk.
pub(crate) fn read(path: &Path, opts: &ReadOptions, control: &Control) -> Result<LoadedVolume> {
    let store = parse(path, opts)?;
    let Store { root, info, roles } = store;
    let level = &info.levels[info.level];
    let mut notes = info.notes.clone();
    let dims = header_dims(path, level.dims)?;
    let spacing = crate::read::header_spacing(level.spacing_mm, &mut notes);
    let mut data = opts
        .limits
        .alloc_zeroed_f32("volume", dims.len())
        .map_err(|e| IoError::from_core_in_file(path, e))?;
    let fs = FilesystemStore::new(&root)
        .map_err(|e| bad(path, format!("cannot open the store: {e}")))?;
    let node = if level.path.is_empty() {
        "/".to_owned()
    } else {
        format!("/{}", level.path)
    };
    let level_dir = root.join(&level.path);
    let array = guard(path, || Array::open(Arc::new(fs), &node))?
        .map_err(|e| create_error(&level_dir, &e))?;
    if array.shape() != level.shape.as_slice() {
        return Err(bad(
            &level_dir,
            format!("shape {:?} disagrees with the metadata read", array.shape()),
        ));
    }
    // The selection: the full range of the space axes, one index of the others.
    let sel: Vec<(u64, u64)> = roles
        .iter()
        .zip(&level.shape)
        .map(|(r, &n)| match r {
            Role::Space(_) => (0, n),
            Role::Channel => (info.channel as u64, info.channel as u64 + 1),
            Role::Time => (info.time as u64, info.time as u64 + 1),
            Role::Other => (0, 1),
        })
        .collect();
    let stride: Vec<usize> = roles
        .iter()
        .map(|r| match r {
            Role::Space(0) => 1,
            Role::Space(1) => level.dims[0],
            Role::Space(_) => level.dims[0] * level.dims[1],
            _ => 0,
        })
        .collect();
    // The chunks the selection touches, per axis.
    let chunk_ranges: Vec<(u64, u64)> = sel
        .iter()
        .zip(&level.chunks)
        .map(|(&(a, b), &c)| (a / c, (b - 1) / c + 1))
        .collect();
    let total: u64 = chunk_ranges.iter().map(|(a, b)| b - a).product();
    let max_file = chunk_bytes(level, info.dtype)
        .saturating_mul(2)
        .saturating_add(1 << 16);
    let plan = Plan {
        path,
        root: &root,
        level_dir: &level_dir,
        sel: &sel,
        chunks: &level.chunks,
        stride: &stride,
        max_file,
    };
    let mut index: Vec<u64> = chunk_ranges.iter().map(|r| r.0).collect();
    control.report(0.0);
    let mut done = 0u64;
    loop {
        read_chunk(&array, &plan, &index, info.dtype, &mut data)?;
        done += 1;
        control.report(done as f32 / total as f32);
        if control.is_cancelled() {
            return Err(IoError::Cancelled {
                path: path.to_owned(),
            });
        }
        // Next chunk index, last axis fastest.
        let mut axis = index.len();
        loop {
            if axis == 0 {
                return finish(path, (dims, spacing, data), &info, notes);
            }
            axis -= 1;
            index[axis] += 1;
            if index[axis] < chunk_ranges[axis].1 {
                break;
            }
            index[axis] = chunk_ranges[axis].0;
        }
    }
}

fn finish(
    path: &Path,
    (dims, spacing, data): (ffp_core::Dims, ffp_core::Spacing, Vec<f32>),
    info: &StoreInfo,
    mut notes: Vec<String>,
) -> Result<LoadedVolume> {
    precision_note(info.dtype, &mut notes);
    let volume = make_volume(path, dims, spacing, data)?;
    Ok(LoadedVolume {
        volume,
        format: info.format,
        source_dtype: info.dtype,
        orientation: None,
        modality: None,
        notes,
    })
}

/// What reading one chunk needs to know.
struct Plan<'a> {
    path: &'a Path,
    root: &'a Path,
    level_dir: &'a Path,
    sel: &'a [(u64, u64)],
    chunks: &'a [u64],
    /// The volume stride of each axis (0 for the selected channel, time and other axes).
    stride: &'a [usize],
    /// The largest chunk file accepted.
    max_file: u64,
}

/// Runs a `zarrs` call, turning a panic (a bug there, on metadata this reader did not foresee)
/// into an error naming the store rather than a crash.
fn guard<T>(path: &Path, f: impl FnOnce() -> T) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|_| {
        bad(
            path,
            "the Zarr library failed on this store (its metadata or chunks are malformed)",
        )
    })
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn create_error(dir: &Path, e: &ArrayCreateError) -> IoError {
    let msg = one_line(&e.to_string());
    match e {
        ArrayCreateError::DataTypeCreateError(_)
        | ArrayCreateError::CodecsCreateError(_)
        | ArrayCreateError::ChunkGridCreateError(_)
        | ArrayCreateError::ChunkKeyEncodingCreateError(_)
        | ArrayCreateError::StorageTransformersCreateError(_)
        | ArrayCreateError::UnsupportedZarrV2Array(_) => IoError::unsupported(dir, msg),
        _ => bad(dir, format!("invalid Zarr array: {msg}")),
    }
}

fn chunk_error(dir: &Path, index: &[u64], e: &ArrayError) -> IoError {
    bad(
        dir,
        format!("chunk {index:?}: {}", one_line(&e.to_string())),
    )
}

/// A sample type ffp reads, converted to `f32`.
trait Sample: zarrs::array::ElementOwned + Copy {
    fn to_f32(self) -> f32;
}

macro_rules! sample {
    ($t:ty, $f:expr) => {
        impl Sample for $t {
            fn to_f32(self) -> f32 {
                $f(self)
            }
        }
    };
}
sample!(u8, f32::from);
sample!(i8, f32::from);
sample!(u16, f32::from);
sample!(i16, f32::from);
sample!(u32, |x| x as f32);
sample!(i32, |x| x as f32);
sample!(u64, |x| x as f32);
sample!(i64, |x| x as f32);
sample!(half::f16, half::f16::to_f32);
sample!(f32, |x| x);
sample!(f64, |x| x as f32);

fn read_chunk<S: ?Sized + zarrs::storage::ReadableStorageTraits + 'static>(
    array: &Array<S>,
    plan: &Plan<'_>,
    index: &[u64],
    dtype: DataType,
    data: &mut [f32],
) -> Result<()> {
    match dtype {
        DataType::U8 => place::<u8, S>(array, plan, index, data),
        DataType::I8 => place::<i8, S>(array, plan, index, data),
        DataType::U16 => place::<u16, S>(array, plan, index, data),
        DataType::I16 => place::<i16, S>(array, plan, index, data),
        DataType::U32 => place::<u32, S>(array, plan, index, data),
        DataType::I32 => place::<i32, S>(array, plan, index, data),
        DataType::U64 => place::<u64, S>(array, plan, index, data),
        DataType::I64 => place::<i64, S>(array, plan, index, data),
        DataType::F16 => place::<half::f16, S>(array, plan, index, data),
        DataType::F32 => place::<f32, S>(array, plan, index, data),
        DataType::F64 => place::<f64, S>(array, plan, index, data),
    }
}

/// Decodes the part of chunk `index` inside the selection and writes it into the volume.
fn place<T: Sample, S: ?Sized + zarrs::storage::ReadableStorageTraits + 'static>(
    array: &Array<S>,
    plan: &Plan<'_>,
    index: &[u64],
    data: &mut [f32],
) -> Result<()> {
    // The chunk's file must not be larger than a chunk could need (a hostile store could put a
    // huge file there, which would be read whole).
    let file = plan.root.join(array.chunk_key(index).as_str());
    if let Ok(m) = std::fs::metadata(&file)
        && m.len() > plan.max_file
    {
        return Err(bad(
            &file,
            format!(
                "a chunk file of {} bytes, more than its chunk could need ({} bytes)",
                m.len(),
                plan.max_file
            ),
        ));
    }
    let ranges: Vec<std::ops::Range<u64>> = index
        .iter()
        .zip(plan.chunks)
        .zip(plan.sel)
        .map(|((&i, &c), &(a, b))| (i * c).max(a)..((i + 1).saturating_mul(c)).min(b))
        .collect();
    let subset = ArraySubset::new_with_ranges(&ranges);
    let values: Vec<T> = guard(plan.path, || array.retrieve_array_subset::<Vec<T>>(&subset))?
        .map_err(|e| chunk_error(plan.level_dir, index, &e))?;
    let lens: Vec<usize> = ranges.iter().map(|r| (r.end - r.start) as usize).collect();
    let count: usize = lens.iter().product();
    if values.len() != count {
        return Err(bad(
            plan.level_dir,
            format!(
                "chunk {index:?}: {} values decoded, {count} expected",
                values.len()
            ),
        ));
    }
    // The volume offset of the subset's first voxel, then row by row (the last axis a run).
    let start: usize = ranges
        .iter()
        .zip(plan.stride)
        .map(|(r, &s)| (r.start as usize).saturating_mul(s))
        .sum();
    let last = lens.len() - 1;
    let run = lens[last];
    let step = plan.stride[last];
    let mut pos = vec![0usize; last];
    for row in values.chunks_exact(run.max(1)) {
        let base = start
            + pos
                .iter()
                .zip(plan.stride)
                .map(|(&p, &s)| p * s)
                .sum::<usize>();
        for (j, v) in row.iter().enumerate() {
            data[base + j * step] = v.to_f32();
        }
        for axis in (0..last).rev() {
            pos[axis] += 1;
            if pos[axis] < lens[axis] {
                break;
            }
            pos[axis] = 0;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axes(spec: &[(&str, &str)]) -> Vec<Axis> {
        spec.iter()
            .map(|(name, kind)| Axis {
                name: (*name).to_owned(),
                kind: (*kind).to_owned(),
                unit: None,
            })
            .collect()
    }

    #[test]
    fn space_axes_map_by_name_else_by_position() {
        let f = Path::new("s.zarr");
        let tczyx = axes(&[
            ("t", "time"),
            ("c", "channel"),
            ("z", "space"),
            ("y", "space"),
            ("x", "space"),
        ]);
        assert_eq!(
            roles_of(f, &tczyx).unwrap(),
            [
                Role::Time,
                Role::Channel,
                Role::Space(2),
                Role::Space(1),
                Role::Space(0)
            ]
        );
        // x first in the array: still i1, though it is then the slowest axis in the file.
        let xyz = axes(&[("x", "space"), ("y", "space"), ("z", "space")]);
        assert_eq!(
            roles_of(f, &xyz).unwrap(),
            [Role::Space(0), Role::Space(1), Role::Space(2)]
        );
        // Other names: the last space axis is i1. NGFF 0.3 names without types.
        let other = axes(&[("depth", "space"), ("row", "space"), ("col", "space")]);
        assert_eq!(
            roles_of(f, &other).unwrap(),
            [Role::Space(2), Role::Space(1), Role::Space(0)]
        );
        let v03 = axes(&[("c", ""), ("y", ""), ("x", "")]);
        assert_eq!(
            roles_of(f, &v03).unwrap(),
            [Role::Channel, Role::Space(1), Role::Space(0)]
        );
        // Refused: one space axis, four, two named x, two channel axes.
        for bad in [
            axes(&[("c", "channel"), ("x", "space")]),
            axes(&[
                ("w", "space"),
                ("z", "space"),
                ("y", "space"),
                ("x", "space"),
            ]),
            axes(&[("x", "space"), ("x", "space")]),
            axes(&[
                ("c", "channel"),
                ("d", "channel"),
                ("y", "space"),
                ("x", "space"),
            ]),
        ] {
            assert!(roles_of(f, &bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn scales_multiply_and_must_fit_the_axes() {
        let f = Path::new("s.zarr");
        let mut s = vec![1.0; 3];
        let level: Value = serde_json::json!([
            {"type": "scale", "scale": [2.0, 0.5, 0.25]},
            {"type": "translation", "translation": [0.0, 1.0, 2.0]}
        ]);
        let global: Value = serde_json::json!([{"type": "scale", "scale": [1.0, 1.0, 4.0]}]);
        scales(f, Some(&level), 3, &mut s).unwrap();
        scales(f, Some(&global), 3, &mut s).unwrap();
        assert_eq!(s, [2.0, 0.5, 1.0]);
        let short: Value = serde_json::json!([{"type": "scale", "scale": [1.0, 1.0]}]);
        assert!(scales(f, Some(&short), 3, &mut s).is_err());
        let by_path: Value = serde_json::json!([{"type": "scale", "path": "s.bin"}]);
        let e = scales(f, Some(&by_path), 3, &mut s).unwrap_err();
        assert!(matches!(e, IoError::Unsupported { .. }), "{e}");
    }

    #[test]
    fn data_types_of_both_zarr_formats() {
        let f = Path::new("s.zarr");
        for (code, want) in [
            ("<u2", DataType::U16),
            (">f8", DataType::F64),
            ("|i1", DataType::I8),
        ] {
            assert_eq!(dtype_v2(f, &Value::from(code)).unwrap(), want);
        }
        for code in ["|b1", "<c8", "<U4"] {
            let e = dtype_v2(f, &Value::from(code)).unwrap_err();
            assert!(matches!(e, IoError::Unsupported { .. }), "{e}");
        }
        assert_eq!(dtype_v3(f, &Value::from("float16")).unwrap(), DataType::F16);
        for name in ["bool", "complex64", "int", "float"] {
            assert!(dtype_v3(f, &Value::from(name)).is_err(), "{name}");
        }
    }
}
