//! The one error type of `phcf-ensemble`.

use std::fmt;

/// What went wrong in a run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EnsembleError {
    /// The thread pool could not be built.
    ThreadPool(String),
    /// The receiver of a block's rows failed (e.g. a file could not be written).
    Sink(String),
    /// The run is not valid for the ensemble (e.g. more than 2³² replicas).
    Invalid(String),
}

/// The kind of an [`EnsembleError`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// See [`EnsembleError::ThreadPool`].
    ThreadPool,
    /// See [`EnsembleError::Sink`].
    Sink,
    /// See [`EnsembleError::Invalid`].
    Invalid,
}

impl EnsembleError {
    /// The kind of error.
    pub fn kind(&self) -> ErrorKind {
        match self {
            EnsembleError::ThreadPool(_) => ErrorKind::ThreadPool,
            EnsembleError::Sink(_) => ErrorKind::Sink,
            EnsembleError::Invalid(_) => ErrorKind::Invalid,
        }
    }
}

impl fmt::Display for EnsembleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EnsembleError::ThreadPool(e) => write!(f, "cannot start the thread pool: {e}"),
            EnsembleError::Sink(e) => write!(f, "cannot write the rows of a block: {e}"),
            EnsembleError::Invalid(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for EnsembleError {}
