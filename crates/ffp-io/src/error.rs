//! The error type of the I/O crate: one line per failure, always naming the file.

use std::path::{Path, PathBuf};

use ffp_core::CoreError;
use thiserror::Error;

/// Everything that can go wrong reading a volume or writing an image. Each variant says whose fault
/// it is, and every message is one line that starts with the file's name.
///
/// A message is complete on its own: it already prints the operating system's or the core crate's
/// error it wraps, so [`std::error::Error::source`] is `None` for every variant. (Returning the
/// cause as well made reports that walk the chain, like `anyhow`'s `{:#}`, print it twice:
/// "x.nii: cannot open: No such file or directory (os error 2): No such file or directory (os
/// error 2)".) The wrapped error itself stays available in the variant's `error` field.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum IoError {
    /// The file system: the file could not be opened, read, created or written.
    #[error("{}: {action}: {error}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done ("cannot open", "cannot write", ...).
        action: &'static str,
        /// The operating system's error (printed in the message, not returned as the source).
        error: std::io::Error,
    },
    /// The input file: it is malformed (wrong magic, truncated, inconsistent header, corrupt
    /// compressed data, infinite values).
    #[error("{}: {msg}", .path.display())]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        msg: String,
    },
    /// An unsupported feature: the file is valid but uses a data type, encoding or layout this crate
    /// does not read or write.
    #[error("{}: unsupported: {msg}", .path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What is not supported.
        msg: String,
    },
    /// The caller's argument: an option that cannot be honoured (bad window, mismatched frame sizes,
    /// data length that disagrees with the size, ...).
    #[error("{}: {msg}", .path.display())]
    BadArgument {
        /// The file being written or read.
        path: PathBuf,
        /// What is wrong with the argument.
        msg: String,
    },
    /// The caller's argument: the file name's extension names no format this crate knows.
    #[error("{}: unknown file type (supported: {supported})", .path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// The extensions that would have worked, comma separated.
        supported: &'static str,
    },
    /// A resource limit: the data does not fit in the memory allowed (the message gives the bytes).
    #[error("{}: {error}", .path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The core crate's memory error, with the bytes needed and the limit (printed in the
        /// message, not returned as the source).
        error: CoreError,
    },
    /// A resource limit: the output would need more bytes than its file system has free.
    #[error(
        "{}: the file needs {needed} bytes ({}), more than the {free} bytes ({}) free on its file system",
        .path.display(),
        ffp_core::memory::human_bytes(*.needed),
        ffp_core::memory::human_bytes(*.free)
    )]
    NoSpace {
        /// The file to be written.
        path: PathBuf,
        /// Bytes the file needs.
        needed: u64,
        /// Bytes free for this user on the target's file system.
        free: u64,
    },
    /// The caller's [`ffp_core::Control`] was cancelled while the data were read.
    #[error("{}: cancelled", .path.display())]
    Cancelled {
        /// The file being read.
        path: PathBuf,
    },
}

impl IoError {
    /// The file the error is about.
    #[must_use]
    pub fn path(&self) -> &Path {
        match self {
            Self::Io { path, .. }
            | Self::BadFile { path, .. }
            | Self::Unsupported { path, .. }
            | Self::BadArgument { path, .. }
            | Self::UnknownFormat { path, .. }
            | Self::TooLarge { path, .. }
            | Self::NoSpace { path, .. }
            | Self::Cancelled { path } => path,
        }
    }

    pub(crate) fn io(path: &Path, action: &'static str, error: std::io::Error) -> Self {
        Self::Io {
            path: path.to_owned(),
            action,
            error,
        }
    }

    pub(crate) fn bad_file(path: &Path, msg: impl Into<String>) -> Self {
        Self::BadFile {
            path: path.to_owned(),
            msg: msg.into(),
        }
    }

    pub(crate) fn unsupported(path: &Path, msg: impl Into<String>) -> Self {
        Self::Unsupported {
            path: path.to_owned(),
            msg: msg.into(),
        }
    }

    pub(crate) fn bad_argument(path: &Path, msg: impl Into<String>) -> Self {
        Self::BadArgument {
            path: path.to_owned(),
            msg: msg.into(),
        }
    }

    /// A core error met while building a volume from a file's contents: a memory refusal is a
    /// limit, anything else (zero or overflowing dimensions, infinite values) is the file's fault.
    pub(crate) fn from_core_in_file(path: &Path, e: CoreError) -> Self {
        match e {
            CoreError::TooMuchMemory { .. } => Self::TooLarge {
                path: path.to_owned(),
                error: e,
            },
            other => Self::bad_file(path, other.to_string()),
        }
    }

    /// A core error met while writing the caller's data.
    pub(crate) fn from_core_in_write(path: &Path, e: CoreError) -> Self {
        match e {
            CoreError::TooMuchMemory { .. } => Self::TooLarge {
                path: path.to_owned(),
                error: e,
            },
            other => Self::bad_argument(path, other.to_string()),
        }
    }
}

/// Result alias for the I/O crate.
pub type Result<T, E = IoError> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    /// What `anyhow`'s `{:#}` prints: the message, then each source's, joined by ": ".
    fn chain(e: &dyn std::error::Error) -> String {
        let mut text = e.to_string();
        let mut cause = e.source();
        while let Some(c) = cause {
            text.push_str(": ");
            text.push_str(&c.to_string());
            cause = c.source();
        }
        text
    }

    #[test]
    fn each_cause_is_printed_once() {
        let missing = std::fs::File::open("/nonexistent/ffp-io/x.nii").unwrap_err();
        let e = IoError::io(Path::new("x.nii"), "cannot open", missing);
        let text = chain(&e);
        assert_eq!(text.matches("os error 2").count(), 1, "{text}");
        assert!(text.starts_with("x.nii: cannot open: "), "{text}");

        let refused = ffp_core::Limits::system()
            .check("volume", u64::MAX)
            .unwrap_err();
        let e = IoError::from_core_in_file(Path::new("big.nii"), refused);
        assert!(matches!(e, IoError::TooLarge { .. }), "{e}");
        let text = chain(&e);
        assert_eq!(text.matches("volume needs").count(), 1, "{text}");
    }
}
