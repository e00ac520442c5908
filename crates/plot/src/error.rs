//! The one error type of phcf-plot.

use std::fmt;

/// What kind of failure a [`PlotError`] is.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum ErrorKind {
    /// The folder cannot give the figure asked for: not a run or sweep folder, a file or
    /// column missing, a replica or quantity it does not hold, an output folder that cannot
    /// be created. Nothing is written.
    BadInput,
    /// A figure failed to render (plotters or the PNG encoder).
    Render,
    /// A figure's file could not be written.
    Write,
    /// The embedded font does not load.
    Font,
}

/// Why a figure was not drawn: its [`ErrorKind`] and a one-line message.
///
/// The messages of [`ErrorKind::BadInput`] name the `phcf` flags concerned (`--replica`,
/// `--quantity`, `--out`, or the `phcf run` flag that writes a missing file), as `phcf plot`
/// prints them.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct PlotError {
    kind: ErrorKind,
    message: String,
}

impl PlotError {
    /// The kind of failure.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The message, without its kind.
    pub fn message(&self) -> &str {
        &self.message
    }

    pub(crate) fn new(kind: ErrorKind, message: impl Into<String>) -> PlotError {
        PlotError { kind, message: message.into() }
    }
}

/// A [`ErrorKind::BadInput`] error.
pub(crate) fn bad_input(message: impl Into<String>) -> PlotError {
    PlotError::new(ErrorKind::BadInput, message)
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for PlotError {}
