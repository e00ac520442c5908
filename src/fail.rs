//! The binary's failures and their exit codes.

use std::fmt;

/// Why a command failed: bad input (exit 2, nothing written) or a failure while running
/// (exit 1).
#[derive(Debug)]
pub enum Fail {
    /// A malformed scenario or command line, or an unusable output folder.
    BadInput(String),
    /// An I/O failure while writing results.
    Io(String),
    /// A failure of the run itself.
    Run(String),
    /// Stopped by SIGINT or SIGTERM after writing a checkpoint.
    Interrupted(String),
}

/// A bad-input failure.
pub fn bad_input(msg: impl Into<String>) -> Fail {
    Fail::BadInput(msg.into())
}

impl Fail {
    /// The process exit code.
    pub fn code(&self) -> i32 {
        match self {
            Fail::BadInput(_) => 2,
            Fail::Io(_) | Fail::Run(_) => 1,
            Fail::Interrupted(_) => 130,
        }
    }
}

impl fmt::Display for Fail {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fail::BadInput(m) => write!(f, "{m}"),
            Fail::Io(m) => write!(f, "cannot write the results: {m}"),
            Fail::Run(m) | Fail::Interrupted(m) => write!(f, "{m}"),
        }
    }
}

/// A refusal of phcf-output is bad input (exit 2); any other of its failures is an I/O failure
/// while writing the results (exit 1), with its message unchanged.
impl From<phcf_output::OutputError> for Fail {
    fn from(e: phcf_output::OutputError) -> Self {
        match e {
            phcf_output::OutputError::Refused(m) => Fail::BadInput(m),
            e => Fail::Io(e.to_string()),
        }
    }
}
