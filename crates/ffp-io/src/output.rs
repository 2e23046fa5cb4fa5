//! Atomic output files: a file this crate writes is either complete or not there at all.
//!
//! [`OutputFile`] writes to a temporary file in the target's own folder, named
//! `.<name>.ffp-tmp-<pid>-<counter>` and created with `create_new` (it never clobbers anything),
//! through a 64 KiB buffer. [`OutputFile::commit`] flushes it, `fsync`s it, renames it over the
//! target (one atomic step on POSIX file systems) and, on Unix, `fsync`s the folder so that the
//! rename itself survives a crash. A failed write (disk full, a file-size limit, an encoder error)
//! or an `OutputFile` dropped before its commit (an early return, a panic) removes the temporary
//! and leaves a previous file at the target byte for byte as it was.
//!
//! What this means for the file that is replaced: the new file gets the permissions any new file
//! gets (`0666` less the umask), not the old file's mode, owner or hard links; a target that is a
//! symbolic link has the file it points to replaced, and the link is kept. A target that exists
//! but cannot be written (read-only) is refused, as it was when files were opened in place. A
//! target that exists and is not a regular file (a device such as `/dev/null`, a FIFO) is written
//! in place: there is no file to replace.
//!
//! A process killed outright (SIGKILL, a power cut) cannot remove its temporary. The writer holds
//! an exclusive lock on its temporary while it writes; the next write to the same target removes
//! temporaries of that target that are unlocked (their writer is gone) and untouched for
//! [`STALE_AFTER`], so a stale `.ffp-tmp-` file lasts until then at most.
//!
//! [`check_output`] refuses before any work what would fail at the end: an unknown extension, a
//! folder that does not exist or cannot be written, a target that is a folder, sizes the format
//! cannot hold, and (for `.npy`, TIFF and `.nii`, whose size is known in advance) more bytes than
//! the target's file system has free. It also says how much memory the writer needs besides the
//! caller's pixels ([`OutputPlan`]).

use std::ffi::{OsStr, OsString};
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, ErrorKind, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use crate::file::lower_name;
use crate::picture::{ImageWriteOptions, PngDepth};
use crate::window::{Lut, WindowChoice};
use crate::{IMAGE_EXTENSIONS, IoError, Result, STACK_EXTENSIONS, VOLUME_OUT_EXTENSIONS};

/// A temporary of a target that nobody has locked or written for this long is removed by the
/// next write to that target (the age covers the instant between creating a temporary and
/// locking it).
pub const STALE_AFTER: Duration = Duration::from_secs(60);

/// The marker between a temporary's target name and its `<pid>-<counter>`.
const TEMP_MARK: &str = ".ffp-tmp-";
/// Bytes of the target's name kept in a temporary's name, so that it stays within `NAME_MAX`.
const NAME_KEEP: usize = 96;
/// Symbolic links followed from the target before giving up (Linux's `MAXSYMLINKS`).
const MAX_LINKS: usize = 40;
/// Names tried before giving up when temporaries of the same name already exist.
const MAX_TRIES: u32 = 1000;
/// The write buffer.
const BUFFER_BYTES: usize = 1 << 16;

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A file being written atomically: see the [module docs](self). Write through [`Write`] (and
/// [`Seek`], which encoders such as TIFF's need), then [`commit`](Self::commit); dropping it
/// without a commit removes the temporary.
#[derive(Debug)]
pub struct OutputFile {
    /// The target as the caller named it, for errors.
    target: PathBuf,
    /// The file that will be replaced (the target with symbolic links followed).
    real: PathBuf,
    /// `None` once committed or abandoned.
    writer: Option<BufWriter<File>>,
    /// The temporary, while it is still to be renamed or removed; `None` when writing in place.
    temp: Option<PathBuf>,
}

impl OutputFile {
    /// Starts writing `target`: checks it (see [`check_output_path`] for what is refused) and
    /// creates its temporary.
    ///
    /// # Errors
    /// [`IoError::BadArgument`] for a target that is a folder or whose folder does not exist;
    /// [`IoError::Io`] (`cannot create`) when the folder or an existing target cannot be written.
    pub fn create(target: &Path) -> Result<Self> {
        let resolved = Resolved::new(target)?;
        if !resolved.replace {
            let file = OpenOptions::new()
                .write(true)
                .truncate(true)
                .open(&resolved.real)
                .map_err(|e| IoError::io(target, "cannot create", e))?;
            return Ok(Self {
                target: target.to_owned(),
                real: resolved.real,
                writer: Some(BufWriter::with_capacity(BUFFER_BYTES, file)),
                temp: None,
            });
        }
        remove_stale(resolved.folder(), &resolved.prefix);
        let (file, temp) = resolved.create_temp()?;
        // Tells later writers that this temporary is alive. Where the file system has no locks,
        // nobody can take one, so nobody removes the temporary either.
        let _ = file.try_lock();
        Ok(Self {
            target: target.to_owned(),
            real: resolved.real,
            writer: Some(BufWriter::with_capacity(BUFFER_BYTES, file)),
            temp: Some(temp),
        })
    }

    /// The target, as the caller named it.
    #[must_use]
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Where the bytes go until the commit: the temporary, or the target itself when it is
    /// written in place.
    #[must_use]
    pub fn temp_path(&self) -> &Path {
        self.temp.as_deref().unwrap_or(&self.real)
    }

    /// Finishes the file: flush, `fsync`, rename over the target, `fsync` of the folder.
    ///
    /// # Errors
    /// [`IoError::Io`] naming the target; the temporary is then removed and a previous file at
    /// the target is untouched (unless only the folder's `fsync` failed, after the rename).
    pub fn commit(mut self) -> Result<()> {
        let writer = self.writer.take().ok_or_else(|| {
            IoError::io(
                &self.target,
                "cannot write",
                io::Error::other("already finished"),
            )
        })?;
        let file = writer.into_inner().map_err(|e| {
            let (error, writer) = e.into_parts();
            // Closes the file without trying to write the rest of the buffer once more.
            let _ = writer.into_parts();
            IoError::io(&self.target, "cannot write", error)
        })?;
        let Some(temp) = self.temp.clone() else {
            return Ok(());
        };
        file.sync_all()
            .map_err(|e| IoError::io(&self.target, "cannot write", e))?;
        fs::rename(&temp, &self.real)
            .map_err(|e| IoError::io(&self.target, "cannot replace", e))?;
        self.temp = None;
        drop(file);
        sync_folder(folder_of(&self.real))
            .map_err(|e| IoError::io(&self.target, "written, but cannot sync its folder", e))
    }

    fn writer(&mut self) -> io::Result<&mut BufWriter<File>> {
        self.writer
            .as_mut()
            .ok_or_else(|| io::Error::other("the output file is already finished"))
    }
}

impl Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer()?.write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.writer()?.write_all(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.writer()?.flush()
    }
}

impl Seek for OutputFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.writer()?.seek(pos)
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        if let Some(writer) = self.writer.take() {
            // Closes without flushing: the bytes are going away.
            let _ = writer.into_parts();
        }
        if let Some(temp) = self.temp.take() {
            let _ = fs::remove_file(temp);
        }
    }
}

/// Writes `bytes` to `path` atomically (see [`OutputFile`]).
///
/// # Errors
/// As [`OutputFile::create`] and [`OutputFile::commit`].
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut out = OutputFile::create(path)?;
    out.write_all(bytes)
        .map_err(|e| IoError::io(path, "cannot write", e))?;
    out.commit()
}

/// A checked target: where it really is, and whether it is replaced through a temporary.
struct Resolved {
    target: PathBuf,
    real: PathBuf,
    /// The temporary's name up to its `<pid>-<counter>`.
    prefix: OsString,
    /// False for an existing target that is not a regular file (written in place).
    replace: bool,
}

impl Resolved {
    fn new(target: &Path) -> Result<Self> {
        let bad = |msg: String| IoError::bad_argument(target, msg);
        if target
            .as_os_str()
            .as_encoded_bytes()
            .last()
            .is_some_and(|&b| std::path::is_separator(char::from(b)))
        {
            return Err(bad("names a folder, not a file".to_owned()));
        }
        let real = follow_links(target)?;
        let name = real
            .file_name()
            .ok_or_else(|| bad("names no file".to_owned()))?;
        let prefix = temp_prefix(name);
        let folder = folder_of(&real);
        match fs::metadata(folder) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => return Err(bad(format!("{} is not a folder", folder.display()))),
            Err(e) if e.kind() == ErrorKind::NotFound => {
                return Err(bad(format!(
                    "the folder {} does not exist",
                    folder.display()
                )));
            }
            Err(e) => return Err(IoError::io(target, "cannot create", e)),
        }
        let replace = match fs::symlink_metadata(&real) {
            Ok(m) if m.is_dir() => return Err(bad("is a folder, not a file".to_owned())),
            Ok(m) if m.is_file() => {
                // Renaming needs only the folder's permission; an existing file that could not be
                // written in place (read-only, say) stays protected as it was.
                OpenOptions::new()
                    .write(true)
                    .open(&real)
                    .map_err(|e| IoError::io(target, "cannot create", e))?;
                true
            }
            Ok(_) => false,
            Err(e) if e.kind() == ErrorKind::NotFound => true,
            Err(e) => return Err(IoError::io(target, "cannot create", e)),
        };
        Ok(Self {
            target: target.to_owned(),
            real,
            prefix,
            replace,
        })
    }

    fn folder(&self) -> &Path {
        folder_of(&self.real)
    }

    /// Creates a temporary of a name no file has (`create_new`), trying the next counter while
    /// one exists.
    fn create_temp(&self) -> Result<(File, PathBuf)> {
        let pid = std::process::id();
        let mut last = None;
        for _ in 0..MAX_TRIES {
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let mut name = self.prefix.clone();
            name.push(format!("{pid}-{n}"));
            let temp = self.folder().join(name);
            match OpenOptions::new().write(true).create_new(true).open(&temp) {
                Ok(file) => return Ok((file, temp)),
                Err(e) if e.kind() == ErrorKind::AlreadyExists => last = Some(e),
                Err(e) => return Err(IoError::io(&self.target, "cannot create", e)),
            }
        }
        Err(IoError::io(
            &self.target,
            "cannot create",
            last.unwrap_or_else(|| io::Error::other("no free temporary name")),
        ))
    }
}

/// The folder holding `path` (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    }
}

/// `target` with symbolic links followed, even a dangling last one (writing creates its file,
/// as opening the link in place did).
fn follow_links(target: &Path) -> Result<PathBuf> {
    let mut path = target.to_owned();
    for _ in 0..MAX_LINKS {
        match fs::symlink_metadata(&path) {
            Ok(m) if m.file_type().is_symlink() => {
                let link =
                    fs::read_link(&path).map_err(|e| IoError::io(target, "cannot create", e))?;
                // An absolute link replaces the whole path when joined.
                path = folder_of(&path).join(link);
            }
            _ => return Ok(path),
        }
    }
    Err(IoError::io(
        target,
        "cannot create",
        io::Error::other("too many levels of symbolic links"),
    ))
}

/// `.<name>.ffp-tmp-`, the name cut to [`NAME_KEEP`] bytes.
fn temp_prefix(name: &OsStr) -> OsString {
    let mut prefix = OsString::from(".");
    if name.len() <= NAME_KEEP {
        prefix.push(name);
    } else {
        let lossy = name.to_string_lossy();
        let mut end = NAME_KEEP;
        while !lossy.is_char_boundary(end) {
            end -= 1;
        }
        prefix.push(&lossy[..end]);
    }
    prefix.push(TEMP_MARK);
    prefix
}

/// Removes the temporaries of a target in `folder` whose writer is gone: the name is
/// `<prefix><pid>-<counter>`, the file is older than [`STALE_AFTER`], and its lock is free. Best
/// effort: a temporary that cannot be examined is left alone.
fn remove_stale(folder: &Path, prefix: &OsStr) {
    let Ok(entries) = fs::read_dir(folder) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(rest) = name
            .as_encoded_bytes()
            .strip_prefix(prefix.as_encoded_bytes())
        else {
            continue;
        };
        let numbered = rest.split(|&b| b == b'-').collect::<Vec<_>>();
        if numbered.len() != 2
            || numbered
                .iter()
                .any(|n| n.is_empty() || !n.iter().all(u8::is_ascii_digit))
        {
            continue;
        }
        let Ok(meta) = entry.metadata() else {
            continue;
        };
        let old = meta
            .modified()
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age >= STALE_AFTER);
        if !meta.is_file() || !old {
            continue;
        }
        let path = entry.path();
        let Ok(file) = File::open(&path) else {
            continue;
        };
        if file.try_lock().is_ok() {
            drop(file);
            let _ = fs::remove_file(&path);
        }
    }
}

/// Makes a rename in `folder` durable. File systems that cannot sync a folder are let be.
fn sync_folder(folder: &Path) -> io::Result<()> {
    #[cfg(unix)]
    {
        match File::open(folder).and_then(|d| d.sync_all()) {
            Err(e) if matches!(e.kind(), ErrorKind::InvalidInput | ErrorKind::Unsupported) => {
                Ok(())
            }
            other => other,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = folder;
        Ok(())
    }
}

/// Bytes free for an unprivileged user on the file system holding `folder`, where known.
#[cfg(unix)]
#[allow(unsafe_code, clippy::useless_conversion)]
fn free_bytes(folder: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c_path = std::ffi::CString::new(folder.as_os_str().as_bytes()).ok()?;
    let mut stat = std::mem::MaybeUninit::<libc::statvfs>::uninit();
    // SAFETY: `c_path` is a NUL-terminated string alive for the call, and `stat` is writable
    // memory of the struct's size, which statvfs fills when it returns 0.
    let rc = unsafe { libc::statvfs(c_path.as_ptr(), stat.as_mut_ptr()) };
    if rc != 0 {
        return None;
    }
    // SAFETY: statvfs returned 0, so it initialized the whole struct.
    let stat = unsafe { stat.assume_init() };
    // The field types differ between platforms (u32 or u64).
    Some(u64::from(stat.f_bavail).saturating_mul(u64::from(stat.f_frsize)))
}

#[cfg(not(unix))]
fn free_bytes(_folder: &Path) -> Option<u64> {
    None
}

/// Which writer an output is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// [`write_image`](crate::write_image).
    Image,
    /// [`write_stack`](crate::write_stack).
    Stack,
    /// [`write_volume`](crate::write_volume).
    Volume,
}

/// What a writer will be given, known before the work.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputShape {
    /// One image of `[M1, M2]` pixels.
    Image([usize; 2]),
    /// `frames` images of `[M1, M2]` pixels.
    Stack {
        /// `[M1, M2]`.
        size: [usize; 2],
        /// `K`.
        frames: usize,
    },
    /// A volume of `[n1, n2, n3]` voxels.
    Volume([usize; 3]),
}

impl OutputShape {
    fn kind(self) -> OutputKind {
        match self {
            Self::Image(_) => OutputKind::Image,
            Self::Stack { .. } => OutputKind::Stack,
            Self::Volume(_) => OutputKind::Volume,
        }
    }
}

/// What writing an output will take, from [`check_output`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputPlan {
    /// The file's size in bytes where the format fixes it in advance (`.npy`, TIFF, `.nii`; for
    /// TIFF an upper bound, within 512 bytes and 8 bytes a row of each page), `None` for the
    /// compressed formats.
    pub file_bytes: Option<u64>,
    /// Memory the writer needs besides the caller's pixels, in bytes (an upper bound).
    pub writer_bytes: u64,
}

/// The formats, by the writer they go through.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Npy,
    Tiff,
    Png,
    Gif,
    Nifti,
    NiftiGz,
}

fn format_of(path: &Path, kind: OutputKind) -> Result<Format> {
    let name = lower_name(path);
    let ext = |e: &str| name.ends_with(e);
    let (format, supported) = match kind {
        OutputKind::Image => (
            if ext(".npy") {
                Some(Format::Npy)
            } else if ext(".tif") || ext(".tiff") {
                Some(Format::Tiff)
            } else if ext(".png") {
                Some(Format::Png)
            } else if ext(".gif") {
                Some(Format::Gif)
            } else {
                None
            },
            IMAGE_EXTENSIONS,
        ),
        OutputKind::Stack => (
            if ext(".npy") {
                Some(Format::Npy)
            } else if ext(".tif") || ext(".tiff") {
                Some(Format::Tiff)
            } else if ext(".gif") {
                Some(Format::Gif)
            } else {
                None
            },
            STACK_EXTENSIONS,
        ),
        OutputKind::Volume => (
            if ext(".nii") {
                Some(Format::Nifti)
            } else if ext(".nii.gz") {
                Some(Format::NiftiGz)
            } else if ext(".npy") {
                Some(Format::Npy)
            } else {
                None
            },
            VOLUME_OUT_EXTENSIONS,
        ),
    };
    format.ok_or_else(|| IoError::UnknownFormat {
        path: path.to_owned(),
        supported,
    })
}

/// Checks, before any work, that `path` can take an output of `kind`: its extension names a
/// format of that writer, its folder exists and takes new files (a temporary is created and
/// removed there), and it is not a folder or a file that cannot be written.
///
/// # Errors
/// [`IoError::UnknownFormat`], [`IoError::BadArgument`] or [`IoError::Io`], naming `path`.
pub fn check_output_path(path: &Path, kind: OutputKind) -> Result<()> {
    format_of(path, kind)?;
    let resolved = Resolved::new(path)?;
    if resolved.replace {
        let (file, temp) = resolved.create_temp()?;
        drop(file);
        let _ = fs::remove_file(temp);
    }
    Ok(())
}

/// [`check_output_path`], then what the format can hold (sizes, classic TIFF's 4 GiB, a 16-bit
/// PNG needs gray), then the file's size against the free space of its file system; returns the
/// file size and the writer's memory, for the caller's memory check.
///
/// # Errors
/// As [`check_output_path`]; [`IoError::Unsupported`] for sizes the format cannot hold,
/// [`IoError::BadArgument`] for options the writer would refuse, [`IoError::NoSpace`] with both
/// byte counts when the file would not fit.
pub fn check_output(
    path: &Path,
    shape: OutputShape,
    opts: &ImageWriteOptions,
) -> Result<OutputPlan> {
    check_output_path(path, shape.kind())?;
    let plan = plan(path, shape, opts)?;
    if let Some(needed) = plan.file_bytes
        && let Some(free) = free_bytes(folder_of(&follow_links(path)?))
        && needed > free
    {
        return Err(IoError::NoSpace {
            path: path.to_owned(),
            needed,
            free,
        });
    }
    Ok(plan)
}

/// Streaming writers (npy, NIfTI, TIFF) need their buffers only: 64 KiB of file buffer, 64 KiB
/// of conversion, gzip's few hundred KiB.
const STREAMING_BYTES: u64 = 1 << 20;

fn plan(path: &Path, shape: OutputShape, opts: &ImageWriteOptions) -> Result<OutputPlan> {
    let format = format_of(path, shape.kind())?;
    let (size, frames) = match shape {
        OutputShape::Image(size) => (size, 1),
        OutputShape::Stack { size, frames } => (size, frames),
        OutputShape::Volume([n1, n2, n3]) => ([n1, n2.saturating_mul(n3)], 1),
    };
    let pixels = u64::try_from(size[0].saturating_mul(size[1])).unwrap_or(u64::MAX);
    let frames_u64 = u64::try_from(frames).unwrap_or(u64::MAX);
    let all = pixels.saturating_mul(frames_u64);
    let too_big = |what: &str, limit: usize| {
        if size[0] > limit || size[1] > limit {
            Err(IoError::unsupported(
                path,
                format!(
                    "{what} images are at most {limit} pixels a side, this one is {}x{}",
                    size[0], size[1]
                ),
            ))
        } else {
            Ok(())
        }
    };
    Ok(match format {
        Format::Npy => {
            let shape: Vec<usize> = match shape {
                OutputShape::Image([m1, m2]) => vec![m2, m1],
                OutputShape::Stack {
                    size: [m1, m2],
                    frames,
                } => vec![frames, m2, m1],
                OutputShape::Volume([n1, n2, n3]) => vec![n3, n2, n1],
            };
            let header = crate::npy::npy_header_f32(&shape).len() as u64;
            OutputPlan {
                file_bytes: Some(header.saturating_add(all.saturating_mul(4))),
                writer_bytes: STREAMING_BYTES,
            }
        }
        Format::Tiff => {
            too_big("TIFF", u32::MAX as usize)?;
            let bytes = crate::tiff::file_bytes(size, frames);
            if bytes > u64::from(u32::MAX) {
                return Err(IoError::unsupported(
                    path,
                    format!(
                        "a TIFF file holds at most 4 GiB, these {frames} frames of {}x{} need {} \
                         (write .npy)",
                        size[0],
                        size[1],
                        ffp_core::memory::human_bytes(bytes)
                    ),
                ));
            }
            OutputPlan {
                file_bytes: Some(bytes),
                writer_bytes: STREAMING_BYTES,
            }
        }
        Format::Png => {
            too_big("PNG", u32::MAX as usize)?;
            let sample_bytes = match (&opts.lut, opts.png_depth) {
                (Lut::Gray, PngDepth::Eight) => 1,
                // The encoder swaps 16-bit samples to big endian in a copy.
                (Lut::Gray, PngDepth::Sixteen) => 4,
                (Lut::Rgb(_), PngDepth::Eight) => 3,
                (Lut::Rgb(_), PngDepth::Sixteen) => {
                    return Err(IoError::bad_argument(
                        path,
                        "16-bit PNG is gray only; use 8 bits with a colour LUT",
                    ));
                }
            };
            // The samples, and the compressed stream the encoder holds before writing it (at
            // most the samples and a filter byte a row, plus deflate's overhead).
            OutputPlan {
                file_bytes: None,
                writer_bytes: pixels
                    .saturating_mul(2 * sample_bytes)
                    .saturating_add(STREAMING_BYTES),
            }
        }
        Format::Gif => {
            too_big("GIF", usize::from(u16::MAX))?;
            // A frame of palette indices and its LZW codes (at most 12 bits an index); a
            // percentile window copies the finite values of all frames to select from.
            let percentiles = if matches!(opts.window, WindowChoice::Percentiles(..)) {
                all.saturating_mul(4)
            } else {
                0
            };
            OutputPlan {
                file_bytes: None,
                writer_bytes: pixels
                    .saturating_mul(3)
                    .saturating_add(percentiles)
                    .saturating_add(STREAMING_BYTES),
            }
        }
        Format::Nifti | Format::NiftiGz => {
            let OutputShape::Volume(dims) = shape else {
                return Err(IoError::bad_argument(path, "NIfTI holds volumes only"));
            };
            crate::nifti_write::check_dims(path, dims)?;
            OutputPlan {
                file_bytes: (format == Format::Nifti).then(|| {
                    (crate::nifti_write::VOX_OFFSET as u64).saturating_add(all.saturating_mul(4))
                }),
                writer_bytes: STREAMING_BYTES,
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ffp-io-output-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    /// The names in `d`, sorted.
    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn commit_replaces_the_target_and_leaves_no_temporary() {
        let d = dir("commit");
        let target = d.join("out.npy");
        fs::write(&target, b"old contents").unwrap();
        let mut out = OutputFile::create(&target).unwrap();
        let temp = out.temp_path().to_owned();
        assert_ne!(temp, target);
        assert_eq!(
            temp.parent(),
            target.parent(),
            "the temporary is in the target's folder"
        );
        assert!(
            temp.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(".out.npy.ffp-tmp-"),
            "{}",
            temp.display()
        );
        out.write_all(b"new").unwrap();
        // Nothing reaches the target before the commit.
        assert_eq!(fs::read(&target).unwrap(), b"old contents");
        out.commit().unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"new");
        assert_eq!(names(&d), ["out.npy"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn drop_without_commit_removes_the_temporary_and_keeps_the_old_file() {
        let d = dir("drop");
        let target = d.join("keep.tif");
        fs::write(&target, b"precious").unwrap();
        {
            let mut out = OutputFile::create(&target).unwrap();
            out.write_all(&[7; 200_000]).unwrap();
            assert!(out.temp_path().exists());
        }
        assert_eq!(fs::read(&target).unwrap(), b"precious");
        assert_eq!(names(&d), ["keep.tif"]);
        // A new target is not created at all by an abandoned write.
        drop(OutputFile::create(&d.join("never.npy")).unwrap());
        assert_eq!(names(&d), ["keep.tif"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_panic_while_writing_removes_the_temporary() {
        let d = dir("panic");
        let target = d.join("p.npy");
        fs::write(&target, b"before").unwrap();
        let t = target.clone();
        let caught = std::panic::catch_unwind(move || {
            let mut out = OutputFile::create(&t).unwrap();
            out.write_all(b"half").unwrap();
            panic!("encoder bug");
        });
        assert!(caught.is_err());
        assert_eq!(fs::read(&target).unwrap(), b"before");
        assert_eq!(names(&d), ["p.npy"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn create_new_never_clobbers_an_existing_temporary() {
        let d = dir("clobber");
        let target = d.join("x.npy");
        // Every name the next writes of this process could pick, already taken by someone.
        let pid = std::process::id();
        let next = COUNTER.load(Ordering::Relaxed);
        let taken: Vec<PathBuf> = (next..next + 50)
            .map(|n| d.join(format!(".x.npy.ffp-tmp-{pid}-{n}")))
            .collect();
        for t in &taken {
            fs::write(t, b"someone else's").unwrap();
        }
        let mut out = OutputFile::create(&target).unwrap();
        // Each counter below `next + 50` was either taken here or used by another test's
        // write meanwhile; so the temporary got a later one.
        let temp = out.temp_path().file_name().unwrap().to_string_lossy();
        let n: u64 = temp.rsplit('-').next().unwrap().parse().unwrap();
        assert!(n >= next + 50, "{temp} reuses a taken name");
        out.write_all(b"mine").unwrap();
        out.commit().unwrap();
        for t in &taken {
            assert_eq!(fs::read(t).unwrap(), b"someone else's", "{}", t.display());
        }
        assert_eq!(fs::read(&target).unwrap(), b"mine");
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn stale_temporaries_of_dead_writers_are_removed_live_ones_kept() {
        let d = dir("stale");
        let target = d.join("s.npy");
        let old = std::time::SystemTime::now() - STALE_AFTER - Duration::from_secs(5);
        let age = |p: &Path| {
            File::options()
                .write(true)
                .open(p)
                .unwrap()
                .set_modified(old)
                .unwrap();
        };
        // A dead writer's temporary: old and unlocked.
        let dead = d.join(".s.npy.ffp-tmp-4000000-3");
        fs::write(&dead, b"partial").unwrap();
        age(&dead);
        // A live writer's: old (slow writer) but locked.
        let live = d.join(".s.npy.ffp-tmp-4000001-0");
        fs::write(&live, b"writing").unwrap();
        age(&live);
        let lock = File::open(&live).unwrap();
        lock.try_lock().unwrap();
        // Young and unlocked: may be between its creation and its lock.
        let young = d.join(".s.npy.ffp-tmp-4000002-0");
        fs::write(&young, b"new").unwrap();
        // Another target's, and a user's file that only looks similar.
        let other = d.join(".t.npy.ffp-tmp-4000000-4");
        fs::write(&other, b"t").unwrap();
        age(&other);
        let user = d.join(".s.npy.ffp-tmp-notes");
        fs::write(&user, b"mine").unwrap();
        age(&user);
        let mut out = OutputFile::create(&target).unwrap();
        out.write_all(b"done").unwrap();
        out.commit().unwrap();
        assert!(!dead.exists());
        for kept in [&live, &young, &other, &user] {
            assert!(kept.exists(), "{} was removed", kept.display());
        }
        drop(lock);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn refuses_folders_and_missing_folders_before_writing() {
        let d = dir("refuse");
        let e = OutputFile::create(&d).unwrap_err();
        assert!(matches!(e, IoError::BadArgument { .. }), "{e}");
        assert!(e.to_string().contains("is a folder"), "{e}");
        let missing = d.join("no-such").join("x.npy");
        let e = OutputFile::create(&missing).unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        assert!(
            e.to_string().starts_with(&missing.display().to_string()),
            "{e}"
        );
        let slash = PathBuf::from(format!("{}/x.npy/", d.display()));
        let e = OutputFile::create(&slash).unwrap_err();
        assert!(e.to_string().contains("names a folder"), "{e}");
        assert!(names(&d).is_empty());
        fs::remove_dir_all(&d).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_link_keeps_pointing_at_the_replaced_file() {
        let d = dir("link");
        fs::create_dir(d.join("real")).unwrap();
        let file = d.join("real").join("f.npy");
        fs::write(&file, b"old").unwrap();
        let link = d.join("link.npy");
        std::os::unix::fs::symlink("real/f.npy", &link).unwrap();
        write_file(&link, b"new").unwrap();
        assert!(
            fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(fs::read(&file).unwrap(), b"new");
        assert_eq!(names(&d.join("real")), ["f.npy"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn new_files_get_the_permissions_of_any_new_file() {
        use std::os::unix::fs::PermissionsExt;
        let d = dir("mode");
        let plain = d.join("plain");
        File::create(&plain).unwrap();
        let ours = d.join("ours.npy");
        write_file(&ours, b"x").unwrap();
        let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&ours), mode(&plain));
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn check_output_refuses_what_would_fail_at_the_end() {
        let d = dir("check");
        let opts = ImageWriteOptions::default();
        let e = check_output(&d.join("a.xyz"), OutputShape::Image([4, 4]), &opts).unwrap_err();
        assert!(matches!(e, IoError::UnknownFormat { .. }), "{e}");
        // A picture format is no stack format.
        let e = check_output_path(&d.join("a.png"), OutputKind::Stack).unwrap_err();
        assert!(matches!(e, IoError::UnknownFormat { .. }), "{e}");
        let e = check_output(&d.join("a.gif"), OutputShape::Image([70_000, 2]), &opts).unwrap_err();
        assert!(matches!(e, IoError::Unsupported { .. }), "{e}");
        let big_tiff = OutputShape::Stack {
            size: [1024, 1024],
            frames: 1100,
        };
        let e = check_output(&d.join("a.tif"), big_tiff, &opts).unwrap_err();
        assert!(e.to_string().contains("at most 4 GiB"), "{e}");
        let e =
            check_output(&d.join("v.nii"), OutputShape::Volume([40_000, 2, 2]), &opts).unwrap_err();
        assert!(matches!(e, IoError::Unsupported { .. }), "{e}");
        let hot = ImageWriteOptions {
            lut: Lut::rgb(|t| [(255.0 * t) as u8; 3]),
            png_depth: PngDepth::Sixteen,
            ..ImageWriteOptions::default()
        };
        let e = check_output(&d.join("a.png"), OutputShape::Image([4, 4]), &hot).unwrap_err();
        assert!(matches!(e, IoError::BadArgument { .. }), "{e}");
        // Nothing was left behind by the checks.
        assert!(names(&d).is_empty(), "{:?}", names(&d));
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn planned_sizes_are_those_of_the_files_written() {
        let d = dir("sizes");
        let opts = ImageWriteOptions::default();
        for size in [[1, 1], [5, 3], [300, 7], [64, 700]] {
            for frames in [1, 3] {
                let images: Vec<crate::ImageF32> = (0..frames)
                    .map(|k| {
                        let n = size[0] * size[1];
                        crate::ImageF32::new(size, (0..n).map(|i| (i + k) as f32).collect())
                            .unwrap()
                    })
                    .collect();
                let shape = OutputShape::Stack { size, frames };
                for name in ["s.npy", "s.tif"] {
                    let path = d.join(name);
                    let plan = check_output(&path, shape, &opts).unwrap();
                    crate::write_stack(&path, &images, &opts).unwrap();
                    let real = fs::metadata(&path).unwrap().len();
                    let planned = plan.file_bytes.unwrap();
                    if name.ends_with(".npy") {
                        assert_eq!(planned, real, "{name} {size:?} x {frames}");
                    } else {
                        let slack = frames as u64 * (512 + 8 * size[1] as u64);
                        assert!(
                            planned >= real && planned <= real + slack,
                            "{name} {size:?} x {frames}: planned {planned}, written {real}"
                        );
                    }
                }
            }
        }
        let volume = ffp_core::Volume::from_fn(
            ffp_core::Dims::new([7, 5, 3]).unwrap(),
            ffp_core::Spacing::isotropic_mm(1.0),
            |i| i[0] as f32,
        )
        .unwrap();
        for name in ["v.nii", "v.npy"] {
            let path = d.join(name);
            let plan = check_output(&path, OutputShape::Volume([7, 5, 3]), &opts).unwrap();
            crate::write_volume(&path, &volume).unwrap();
            assert_eq!(
                plan.file_bytes,
                Some(fs::metadata(&path).unwrap().len()),
                "{name}"
            );
        }
        let plan = check_output(&d.join("v.nii.gz"), OutputShape::Volume([7, 5, 3]), &opts);
        assert_eq!(plan.unwrap().file_bytes, None);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn check_output_compares_the_size_with_the_free_space() {
        let d = dir("space");
        let opts = ImageWriteOptions::default();
        // 2^20 frames of 2^16 x 2^12 floats: 2^50 bytes, a PiB, more than any test machine has.
        let shape = OutputShape::Stack {
            size: [1 << 16, 1 << 12],
            frames: 1 << 20,
        };
        let header = crate::npy::npy_header_f32(&[1 << 20, 1 << 12, 1 << 16]).len() as u64;
        let want = header + (1u64 << 50);
        let free = free_bytes(&d);
        match (check_output(&d.join("c.npy"), shape, &opts), free) {
            (
                Err(
                    e @ IoError::NoSpace {
                        needed, free: f, ..
                    },
                ),
                Some(free),
            ) => {
                assert_eq!(needed, want);
                // Other processes write meanwhile.
                assert!(f.abs_diff(free) < 1 << 30, "{f} against {free}");
                let text = e.to_string();
                assert!(text.contains(&format!("needs {want} bytes")), "{text}");
                assert!(text.contains(&format!("the {f} bytes")), "{text}");
                assert_eq!(text.lines().count(), 1, "{text}");
            }
            (Ok(plan), None) => assert_eq!(plan.file_bytes, Some(want)),
            (other, free) => panic!("{other:?} with {free:?} bytes free"),
        }
        let plan = check_output(
            &d.join("c.npy"),
            OutputShape::Stack {
                size: [5, 3],
                frames: 2,
            },
            &opts,
        )
        .unwrap();
        assert_eq!(plan.file_bytes, Some(128 + 4 * 30));
        assert!(names(&d).is_empty());
        fs::remove_dir_all(&d).unwrap();
    }
}
