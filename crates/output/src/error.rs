//! The one error type of `phcf-output`, with the file it concerns as context.

use std::fmt;
use std::io;
use std::path::PathBuf;

use arrow_schema::ArrowError;
use parquet::errors::ParquetError;

/// What went wrong, coarsely, whatever file it happened to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The file system refused: missing directory, permission, disk full, …
    Io,
    /// The Parquet or Arrow library failed to encode or decode the file.
    Format,
    /// A table does not fit its schema: ragged columns, wrong names or types, or a column type
    /// this crate does not read.
    Schema,
    /// A key-value metadata entry is missing or does not parse.
    Metadata,
    /// A request refused before any work ([`OutputError::Refused`]): the command line's bad
    /// input.
    Refused,
}

/// An error of reading or writing an output file.
///
/// Errors that concern a file are wrapped in [`OutputError::WithPath`], whose display names the
/// path; [`OutputError::kind`] looks through the wrapping.
#[derive(Debug)]
#[non_exhaustive]
pub enum OutputError {
    /// An I/O error.
    Io(io::Error),
    /// An error of the Parquet library.
    Parquet(ParquetError),
    /// An error of the Arrow library.
    Arrow(ArrowError),
    /// A column's length differs from the first column's.
    LengthMismatch {
        /// The column whose length is off.
        column: String,
        /// The first column's length.
        expected: usize,
        /// This column's length.
        found: usize,
    },
    /// A table's columns do not match the expected schema.
    SchemaMismatch {
        /// What differs, e.g. ``column 2: expected `count: u64`, found `count: f64` ``.
        detail: String,
    },
    /// A column in a file has an Arrow type (or nulls) that no [`Column`](crate::Column)
    /// variant holds.
    UnsupportedColumn {
        /// The column's name.
        column: String,
        /// The Arrow type found, and why it is refused.
        detail: String,
    },
    /// A required metadata key is absent.
    MissingKey {
        /// The key, e.g. `phcf.seed`.
        key: String,
    },
    /// A metadata value does not parse.
    BadValue {
        /// The key, e.g. `phcf.seed`.
        key: String,
        /// The value found.
        value: String,
        /// Why it was refused.
        reason: String,
    },
    /// A request refused before any work, in the command line's words: an output folder that
    /// holds a result and no `--force`, a file where a folder should be, a resume state that is
    /// missing, damaged or of another run.
    Refused(String),
    /// A failure at `path` of a work folder's life cycle, shown as `path: detail` (the
    /// detail is the underlying error's text, with no `I/O error:` prefix).
    At {
        /// The file or folder concerned.
        path: PathBuf,
        /// The underlying error's text.
        detail: String,
    },
    /// A failure of a work folder's life cycle described in the command line's words (shown as
    /// is).
    Failed(String),
    /// An error concerning the file at `path`.
    WithPath {
        /// The file read or written (the target, not its temporary file).
        path: PathBuf,
        /// The underlying error.
        source: Box<OutputError>,
    },
}

impl OutputError {
    /// The kind of failure, looking through any [`OutputError::WithPath`] wrapping.
    pub fn kind(&self) -> ErrorKind {
        match self {
            OutputError::Io(_) | OutputError::Arrow(ArrowError::IoError(..)) => ErrorKind::Io,
            OutputError::Parquet(ParquetError::External(e)) if e.is::<io::Error>() => ErrorKind::Io,
            OutputError::Parquet(_) | OutputError::Arrow(_) => ErrorKind::Format,
            OutputError::LengthMismatch { .. }
            | OutputError::SchemaMismatch { .. }
            | OutputError::UnsupportedColumn { .. } => ErrorKind::Schema,
            OutputError::MissingKey { .. } | OutputError::BadValue { .. } => ErrorKind::Metadata,
            OutputError::WithPath { source, .. } => source.kind(),
            OutputError::Refused(_) => ErrorKind::Refused,
            OutputError::At { .. } | OutputError::Failed(_) => ErrorKind::Io,
        }
    }

    /// The path this error concerns, if it carries one.
    pub fn path(&self) -> Option<&std::path::Path> {
        match self {
            OutputError::WithPath { path, .. } | OutputError::At { path, .. } => Some(path),
            _ => None,
        }
    }

    /// Wraps `self` with the path it concerns.
    pub(crate) fn at(self, path: impl Into<PathBuf>) -> OutputError {
        OutputError::WithPath { path: path.into(), source: Box::new(self) }
    }

    /// The failure `e` at `path`, shown as `path: e`.
    pub(crate) fn at_path(path: &std::path::Path, e: impl fmt::Display) -> OutputError {
        OutputError::At { path: path.to_path_buf(), detail: e.to_string() }
    }

    /// A refusal with this message.
    pub(crate) fn refused(msg: impl Into<String>) -> OutputError {
        OutputError::Refused(msg.into())
    }
}

impl fmt::Display for OutputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OutputError::Io(e) => write!(f, "I/O error: {e}"),
            OutputError::Parquet(e) => write!(f, "{e}"),
            OutputError::Arrow(e) => write!(f, "Arrow error: {e}"),
            OutputError::LengthMismatch { column, expected, found } => {
                write!(f, "column `{column}` has {found} rows but the first column has {expected}")
            }
            OutputError::SchemaMismatch { detail } => write!(f, "schema mismatch: {detail}"),
            OutputError::UnsupportedColumn { column, detail } => {
                write!(f, "column `{column}`: {detail}")
            }
            OutputError::MissingKey { key } => write!(f, "metadata key `{key}` is missing"),
            OutputError::BadValue { key, value, reason } => {
                write!(f, "metadata key `{key}` = {value:?}: {reason}")
            }
            OutputError::WithPath { path, source } => write!(f, "{}: {source}", path.display()),
            OutputError::Refused(m) | OutputError::Failed(m) => write!(f, "{m}"),
            OutputError::At { path, detail } => write!(f, "{}: {detail}", path.display()),
        }
    }
}

impl std::error::Error for OutputError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            OutputError::Io(e) => Some(e),
            OutputError::Parquet(e) => Some(e),
            OutputError::Arrow(e) => Some(e),
            OutputError::WithPath { source, .. } => Some(source.as_ref()),
            _ => None,
        }
    }
}

impl From<io::Error> for OutputError {
    fn from(e: io::Error) -> Self {
        OutputError::Io(e)
    }
}

impl From<ParquetError> for OutputError {
    fn from(e: ParquetError) -> Self {
        OutputError::Parquet(e)
    }
}

impl From<ArrowError> for OutputError {
    fn from(e: ArrowError) -> Self {
        OutputError::Arrow(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_path_names_the_path_and_keeps_the_kind() {
        let e = OutputError::MissingKey { key: "phcf.seed".into() }.at("/out/summary.parquet");
        assert_eq!(e.kind(), ErrorKind::Metadata);
        assert_eq!(e.path(), Some(std::path::Path::new("/out/summary.parquet")));
        assert_eq!(e.to_string(), "/out/summary.parquet: metadata key `phcf.seed` is missing");
        assert!(std::error::Error::source(&e).is_some());
    }
}
