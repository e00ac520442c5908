//! The error of a scenario that failed to load: one line naming the file, the key, the value
//! and what is allowed.

use std::fmt;

use phcf_core::ParamError;
use toml::Value;

use crate::render::show;

/// What kind of rule a scenario broke.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The file could not be read.
    Read,
    /// The file is not UTF-8 text.
    NotUtf8,
    /// The file is not TOML.
    NotToml,
    /// A required table or key is missing.
    Missing,
    /// A key has a value of the wrong type.
    WrongType,
    /// A table or key that the format does not have.
    Unknown,
    /// A key that does not go with another key's value (e.g. `control.speed` in a closed loop).
    Conflict,
    /// A number that is NaN or infinite.
    NotFinite,
    /// A value outside its allowed range.
    OutOfRange,
    /// A time that is not a whole number of steps (or does not divide the horizon).
    NotWholeSteps,
    /// A malformed `--set table.key=value`.
    BadSet,
    /// A malformed `--unset table.key`, or one naming a key the file does not have.
    BadUnset,
}

/// A scenario that failed to load, naming the file, the key, the value and what is allowed.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError(Box<Detail>);

#[derive(Debug, Clone, PartialEq)]
struct Detail {
    origin: String,
    kind: ErrorKind,
    key: Option<String>,
    value: Option<String>,
    allowed: Option<String>,
    message: String,
}

impl ScenarioError {
    pub(crate) fn bare(kind: ErrorKind, message: impl Into<String>) -> Self {
        let message = message.into();
        ScenarioError(Box::new(Detail {
            origin: String::new(),
            kind,
            key: None,
            value: None,
            allowed: None,
            message,
        }))
    }

    pub(crate) fn keyed(
        kind: ErrorKind,
        key: &str,
        value: String,
        allowed: String,
        message: String,
    ) -> Self {
        ScenarioError(Box::new(Detail {
            origin: String::new(),
            kind,
            key: Some(key.to_string()),
            value: Some(value),
            allowed: Some(allowed),
            message,
        }))
    }

    /// `<param> = <value>: must be <allowed>`, `param` being the key and symbol as in the core.
    pub(crate) fn range(
        kind: ErrorKind,
        param: &str,
        value: impl fmt::Display,
        allowed: String,
    ) -> Self {
        let key = param.split(' ').next().unwrap_or(param);
        let value = value.to_string();
        let message = format!("{param} = {value}: must be {allowed}");
        Self::keyed(kind, key, value, allowed, message)
    }

    pub(crate) fn from_param(e: ParamError) -> Self {
        let kind = match e.kind() {
            phcf_core::ErrorKind::NotFinite => ErrorKind::NotFinite,
            phcf_core::ErrorKind::OutOfRange => ErrorKind::OutOfRange,
            phcf_core::ErrorKind::NotWholeSteps => ErrorKind::NotWholeSteps,
        };
        Self::range(kind, e.param(), e.value(), e.allowed().to_string())
    }

    pub(crate) fn wrong_type(key: &str, value: &Value, allowed: &str) -> Self {
        let shown = show(value);
        let message = format!("`{key}` = {shown}: must be {allowed}");
        Self::keyed(ErrorKind::WrongType, key, shown, allowed.to_string(), message)
    }

    /// The same error with `; add <fix>` at the end of its message (the `--set`s that make the
    /// scenario valid), if there is one.
    pub(crate) fn with_fix(mut self, fix: Option<String>) -> Self {
        if let Some(fix) = fix {
            self.0.message.push_str(&format!("; add {fix}"));
        }
        self
    }

    /// The same error with `note` at the end of its message.
    pub(crate) fn with_note(mut self, note: &str) -> Self {
        self.0.message.push_str(note);
        self
    }

    /// The same error about a key of the `[[fleet]]` class `class`: `control.<key>` and
    /// `model.sigma` named `fleet.<class>.<key>`.
    pub(crate) fn in_class(mut self, class: &str) -> Self {
        let rename = |s: &str| {
            s.replace("control.", &format!("fleet.{class}."))
                .replace("model.sigma", &format!("fleet.{class}.sigma"))
        };
        self.0.key = self.0.key.as_deref().map(rename);
        self.0.message = rename(&self.0.message);
        self
    }

    /// The same error, attributed to `origin` (the file name shown first in the message).
    pub fn in_file(mut self, origin: impl Into<String>) -> Self {
        self.0.origin = origin.into();
        self
    }
}

// The accessors are the error's public surface; the binary itself only prints the message.
impl ScenarioError {
    /// The file (or other origin) the error is in; empty if none was given.
    pub fn origin(&self) -> &str {
        &self.0.origin
    }
    /// The kind of rule broken.
    pub fn kind(&self) -> ErrorKind {
        self.0.kind
    }
    /// The scenario key, e.g. `control.time_gap`, when the error is about one value.
    pub fn key(&self) -> Option<&str> {
        self.0.key.as_deref()
    }
    /// The value given, as text, when the error is about one value.
    pub fn value(&self) -> Option<&str> {
        self.0.value.as_deref()
    }
    /// What is allowed, e.g. `> 0`, when the error is about one value.
    pub fn allowed(&self) -> Option<&str> {
        self.0.allowed.as_deref()
    }
    /// The message without the origin.
    pub fn message(&self) -> &str {
        &self.0.message
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let text = if self.0.origin.is_empty() {
            self.0.message.clone()
        } else {
            format!("{}: {}", self.0.origin, self.0.message)
        };
        // One line whatever the file name, key or value hold.
        for c in text.chars() {
            if c.is_control() {
                write!(f, "{}", c.escape_default())?;
            } else {
                write!(f, "{c}")?;
            }
        }
        Ok(())
    }
}

impl std::error::Error for ScenarioError {}
