//! The one error type of `phcf-core`: a parameter outside its domain.

use std::fmt;

/// What kind of rule a parameter broke.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The value is NaN or infinite.
    NotFinite,
    /// The value is finite but outside the allowed range.
    OutOfRange,
    /// The value is not a whole number of time steps.
    NotWholeSteps,
}

/// A parameter that failed validation: names the parameter (by its scenario key and symbol),
/// the value given and the allowed range.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    kind: ErrorKind,
    param: &'static str,
    value: String,
    allowed: String,
}

impl ParamError {
    pub(crate) fn new(
        kind: ErrorKind,
        param: &'static str,
        value: impl fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        ParamError { kind, param, value: value.to_string(), allowed: allowed.into() }
    }

    /// The kind of rule broken.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The parameter, as its scenario key followed by its symbol, e.g. `control.time_gap (T)`.
    pub fn param(&self) -> &'static str {
        self.param
    }

    /// The scenario key alone, e.g. `control.time_gap`.
    pub fn key(&self) -> &'static str {
        self.param.split(' ').next().unwrap_or(self.param)
    }

    /// The value that was given, as text.
    pub fn value(&self) -> &str {
        &self.value
    }

    /// The allowed range, as text, e.g. `> 0`.
    pub fn allowed(&self) -> &str {
        &self.allowed
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: must be {}", self.param, self.value, self.allowed)
    }
}

impl std::error::Error for ParamError {}

/// Checks `x` is finite and satisfies `ok`, else an error naming `param` and `allowed`.
pub(crate) fn check(
    param: &'static str,
    x: f64,
    allowed: &str,
    ok: impl FnOnce(f64) -> bool,
) -> Result<f64, ParamError> {
    if !x.is_finite() {
        return Err(ParamError::new(
            ErrorKind::NotFinite,
            param,
            x,
            format!("finite and {allowed}"),
        ));
    }
    if !ok(x) {
        return Err(ParamError::new(ErrorKind::OutOfRange, param, x, allowed));
    }
    Ok(x)
}
