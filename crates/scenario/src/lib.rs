//! phcf-scenario: the scenario format of phcf (TOML files and `--set` overrides), loaded into
//! the validated model, time grid and options of a run, with one-line errors.
//!
//! ```
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/closed-loop.toml")).unwrap();
//! let s = phcf_scenario::parse(&text, "closed-loop.toml", &["time.horizon=10".into(), "analysis.stationary_from=4".into()])?;
//! assert_eq!(s.model.vehicles(), 20);
//! assert_eq!(s.grid.horizon(), 10.0);
//! # Ok::<(), phcf_scenario::ScenarioError>(())
//! ```
//!
//!
//! A scenario has exactly these tables and keys (DESIGN.md, "Scenario files"):
//!
//! ```toml
//! name = "closed-loop"       # the output folder runs/<name>: 1 to 255 of A-Z a-z 0-9 . _ -
//! [road]     vehicles = 20, length = 141.0                   # N ≥ 2 (integer), L > 0
//! [model]    alpha = 0.5, beta = 1.0, sigma = 1.0            # α, β, σ ≥ 0
//!            potential = "quadratic"                         # U = (αx)²/2, the default
//!            # "log-barrier": U = (αx)²/2 − κ ln(x − d), with barrier (κ > 0), contact (0 ≤ d < L/N)
//! [control]  kind = "closed-loop"                            # "none" | "open-loop" | "closed-loop"
//!            function = "linear"                             # closed-loop only, the default:
//!            gamma = 1.0, time_gap = 1.0, vehicle_length = 5.0   # V = (h − ℓ)/T: γ > 0, T > 0, ℓ ≥ 0
//!            # "bando": max_speed (v_max > 0), critical_gap (h_c), width (w > 0, default 1)
//!            # "saturated": time_gap, vehicle_length, max_speed (v_max > 0)
//!            # open-loop: gamma (γ > 0) and speed (x); none: gamma absent or 0
//! [initial]  kind = "uniform", speed = 2.05                  # optional table; speed optional
//!            mode = 1, amplitude = 0.5                       # optional, both or neither: 1 ≤ j ≤ N − 1
//! [time]     dt = 0.001, horizon = 250.0, record_every = 0.1 # whole numbers of steps
//!            scheme = "euler-maruyama"                       # the paper's, the default
//! [ensemble] replicas = 1000, seed = 1                       # replicas ≥ 1, 0 ≤ seed < 2^63
//! [analysis] stationary_from = 100.0                         # optional, 0 ≤ x < horizon
//!            collision_gap = 5.0                             # optional, ≥ 0
//! ```
//!
//! Rules beyond the ranges of the core constructors ([`Model::new`], [`Control::open_loop`],
//! [`Control::closed_loop`], [`TimeGrid::new`]), whose messages are kept:
//! - a real accepts a TOML integer or float (`length = 141`); an integer key accepts only
//!   TOML integers; every number must be finite (TOML allows `inf` and `nan`);
//! - the keys of `[model]`, `[control]` and `[time]` depend on their kinds (`model.potential`;
//!   `control.kind`, then `control.function` under the closed loop; `time.scheme`): a key that
//!   does not belong to the chosen kind is an error naming the selector that excludes it, the
//!   keys the kind takes (the closest of them when one is close, e.g. `control.speed` →
//!   `control.max_speed`) and the kinds the key is for — not silently ignored;
//! - `initial.mode` j and `initial.amplitude` a perturb the gaps of the uniform start in one
//!   Fourier mode ([`State::perturbed`]: 1 ≤ j ≤ N − 1, a finite); under a log barrier every
//!   initial gap must also exceed the contact distance d;
//! - `analysis.collision_gap` defaults to [`Model::default_collision_gap`] (ℓ for the linear
//!   and saturated closed loop, d for the log barrier, 0 otherwise);
//! - `ensemble.seed` is a TOML integer, so it is limited to 0 ..= 2^63 − 1 (TOML integers are
//!   signed 64-bit), although the engine takes any `u64`;
//! - at most [`MAX_RECORD_ROWS`] = 10^7 rows of record times × observables;
//! - `analysis.stationary_from` defaults to [`STATIONARY_FRACTION`] × horizon = 0.4 × horizon;
//! - `[initial]` may be omitted (kind `uniform`; speeds at the uniform-flow speed).
//!
//! The [`Scenario::resolved`] TOML is the table after the overrides, with the defaults of
//! `initial.kind` and `analysis.stationary_from` written in, so that it reproduces the run even
//! if a default changes. The defaults of the keys of the general model class
//! (`model.potential`, `control.function`, `control.width`, `time.scheme`,
//! `analysis.collision_gap`) are written in only when the model is not the paper's, i.e. when
//! [`Model::is_linear`] is false (a log barrier or a nonlinear function): the paper's model
//! keeps, byte for byte, the resolved TOML it had before these keys existed, which users
//! compare (`phcf.scenario`). A key that the file or a `--set` gives is always kept.
//!
//! The command line's overrides ([`Overrides`], [`load_with`]): `--unset table.key` removes a
//! key of the file, `--set table.key=value` sets one, and a change of kind drops the file's
//! keys that only the old kind takes with one warning line ([`Loaded::warnings`]); [`load`]
//! and [`parse`] apply the same rules to their `--set`s and discard the warnings.
//!
//! Every error is one line: `<file>: <key> = <value>: must be <allowed>`, or
//! `<file>: <what is wrong>` (missing, unknown or misplaced keys, syntax, encoding).

#![deny(missing_docs)]

use std::collections::BTreeSet;
use std::fmt;
use std::path::Path;

use phcf_core::{
    Control, Integrator, Model, OBSERVABLES, ParamError, Potential, SpeedFunction, State, TimeGrid,
};

mod fixes;
mod kinds;
mod numeric_key;
mod overrides;

pub use numeric_key::is_numeric_key;
pub use overrides::{Loaded, Overrides, load_with, parse_with};
use toml::{Table, Value};

/// The most rows of record times × observables a run may produce (10^7).
pub const MAX_RECORD_ROWS: usize = 10_000_000;

/// The default of `analysis.stationary_from`, as a fraction of the horizon (0.4).
pub const STATIONARY_FRACTION: f64 = 0.4;

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The name, also the output folder `runs/<name>` (characters A-Z a-z 0-9 . _ -).
    pub name: String,
    /// The model: N, L, α, β, σ and the control.
    pub model: Model,
    /// The time grid: δt, the horizon and the record interval.
    pub grid: TimeGrid,
    /// The initial speed of every vehicle; `None` for the uniform-flow speed.
    pub initial_speed: Option<f64>,
    /// The number of replicas (≥ 1).
    pub replicas: u64,
    /// The seed of the counter-based streams (0 ..= 2^63 − 1 from a file).
    pub seed: u64,
    /// The start of the window for limit estimates: 0 ≤ stationary_from < horizon.
    pub stationary_from: f64,
    /// The integrator (`time.scheme`, default the paper's Euler–Maruyama scheme).
    pub scheme: Integrator,
    /// The gap below which two vehicles have collided (`analysis.collision_gap`; default
    /// [`Model::default_collision_gap`]).
    pub collision_gap: f64,
    /// The Fourier mode j and amplitude a of a perturbed start (`initial.mode`,
    /// `initial.amplitude`; [`phcf_core::State::perturbed`]), or `None` for the uniform start.
    pub perturbation: Option<(usize, f64)>,
    /// The resolved TOML after overrides and defaults: a complete, re-loadable scenario.
    pub resolved: String,
}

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
    fn bare(kind: ErrorKind, message: impl Into<String>) -> Self {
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

    fn keyed(kind: ErrorKind, key: &str, value: String, allowed: String, message: String) -> Self {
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
    fn range(kind: ErrorKind, param: &str, value: impl fmt::Display, allowed: String) -> Self {
        let key = param.split(' ').next().unwrap_or(param);
        let value = value.to_string();
        let message = format!("{param} = {value}: must be {allowed}");
        Self::keyed(kind, key, value, allowed, message)
    }

    fn from_param(e: ParamError) -> Self {
        let kind = match e.kind() {
            phcf_core::ErrorKind::NotFinite => ErrorKind::NotFinite,
            phcf_core::ErrorKind::OutOfRange => ErrorKind::OutOfRange,
            phcf_core::ErrorKind::NotWholeSteps => ErrorKind::NotWholeSteps,
        };
        Self::range(kind, e.param(), e.value(), e.allowed().to_string())
    }

    fn wrong_type(key: &str, value: &Value, allowed: &str) -> Self {
        let shown = show(value);
        let message = format!("`{key}` = {shown}: must be {allowed}");
        Self::keyed(ErrorKind::WrongType, key, shown, allowed.to_string(), message)
    }

    /// The same error with `; add <fix>` at the end of its message (the `--set`s that make the
    /// scenario valid), if there is one.
    fn with_fix(mut self, fix: Option<String>) -> Self {
        if let Some(fix) = fix {
            self.0.message.push_str(&format!("; add {fix}"));
        }
        self
    }

    /// The same error, attributed to `origin` (the file name shown first in the message).
    pub fn in_file(mut self, origin: impl Into<String>) -> Self {
        self.0.origin = origin.into();
        self
    }
}

// The accessors are the error's public surface; the binary itself only prints the message.
#[allow(dead_code)]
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

/// Reads the scenario file at `path`, applies the `--set table.key=value` overrides in order and
/// validates it: [`load_with`] with only `--set`s, without its warnings.
pub fn load(path: &Path, sets: &[String]) -> Result<Scenario, ScenarioError> {
    load_with(path, &Overrides::sets(sets)).map(|l| l.scenario)
}

/// The bytes of a file as UTF-8 text (a leading byte-order mark is skipped later).
fn utf8<'b>(bytes: &'b [u8], origin: &str) -> Result<&'b str, ScenarioError> {
    std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        ScenarioError::bare(ErrorKind::NotUtf8, format!("not UTF-8 text (invalid byte at {at})"))
            .in_file(origin)
    })
}

/// [`parse`] from raw bytes: the bytes must be UTF-8 (a leading byte-order mark is skipped).
#[cfg(test)]
fn parse_bytes(bytes: &[u8], origin: &str, sets: &[String]) -> Result<Scenario, ScenarioError> {
    parse(utf8(bytes, origin)?, origin, sets)
}

/// Parses a scenario from `text`, applies the `--set` overrides in order and validates it;
/// `origin` names the file in messages: [`parse_with`] with only `--set`s, without its
/// warnings.
pub fn parse(text: &str, origin: &str, sets: &[String]) -> Result<Scenario, ScenarioError> {
    parse_with(text, origin, &Overrides::sets(sets)).map(|l| l.scenario)
}

/// Validates a scenario table (after any overrides); `origin` names the file in messages.
pub fn from_table(mut table: Table, origin: &str) -> Result<Scenario, ScenarioError> {
    validate(&mut table, &BTreeSet::new()).map_err(|e| e.in_file(origin))
}

/// Applies one `--set table.key=value` (or `--set name=value`) to a scenario table.
///
/// The value is read as a TOML value (`0.7`, `"open-loop"`, `true`), and if that fails as a bare
/// string (`open-loop`); for the string keys (`name`, `control.kind`, `initial.kind`) the text is
/// always taken as the string when it is not a quoted TOML string. The key must be a key of the
/// format; its value is checked with the whole scenario.
pub fn apply_override(table: &mut Table, set: &str) -> Result<(), ScenarioError> {
    apply_set(table, set).map(|_| ())
}

/// [`apply_override`], returning the key set (`table.key` or `name`).
fn apply_set(table: &mut Table, set: &str) -> Result<String, ScenarioError> {
    let bad = |why: String| ScenarioError::bare(ErrorKind::BadSet, format!("--set `{set}`: {why}"));
    const FORM: &str = "expected --set table.key=value (or name=value)";
    let (path, text) = set.split_once('=').ok_or_else(|| bad(format!("no `=`; {FORM}")))?;
    let (path, text) = (path.trim(), text.trim());
    if path.is_empty() {
        return Err(bad(format!("the key is empty; {FORM}")));
    }
    if text.is_empty() {
        return Err(bad(format!("the value is empty; {FORM}")));
    }
    let spec = match path.split_once('.') {
        None if path == "name" => &SPECS[0],
        None => {
            let hint =
                suggest(None, path).map_or(String::new(), |s| format!(", did you mean {s}?"));
            return Err(bad(format!("`{path}` is not a table.key{hint}; {FORM}")));
        }
        Some((t, k)) if t.is_empty() || k.is_empty() => {
            return Err(bad(format!("empty table or key; {FORM}")));
        }
        Some((t, k)) => match spec(t, k) {
            Some(s) => s,
            None => return Err(bad(unknown_key_message(t, k))),
        },
    };
    let value = match text.parse::<Value>() {
        Ok(Value::String(s)) => Value::String(s),
        Ok(_) | Err(_) if spec.ty == Ty::Str => Value::String(text.to_string()),
        Ok(v) => v,
        Err(_) => Value::String(text.to_string()),
    };
    if spec.table.is_empty() {
        table.insert(spec.key.to_string(), value);
    } else {
        let entry =
            table.entry(spec.table.to_string()).or_insert_with(|| Value::Table(Table::new()));
        let Value::Table(inner) = entry else {
            let t = spec.table;
            return Err(bad(format!("`{t}` in the scenario is not a table [{t}]")));
        };
        inner.insert(spec.key.to_string(), value);
    }
    Ok(full(spec.table, spec.key))
}

// ---------------------------------------------------------------------------------------------
// The format.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ty {
    Real,
    Int,
    Str,
}

/// One key of the format: its table (empty for the top level), name, type and what is allowed.
struct Spec {
    table: &'static str,
    key: &'static str,
    ty: Ty,
    what: &'static str,
}

const fn key(table: &'static str, key: &'static str, ty: Ty, what: &'static str) -> Spec {
    Spec { table, key, ty, what }
}

const NAME_RULE: &str = "a string of 1 to 255 characters A-Z a-z 0-9 . _ - (not starting with .)";

const SPECS: [Spec; 30] = [
    key("", "name", Ty::Str, NAME_RULE),
    key("road", "vehicles", Ty::Int, "an integer >= 2"),
    key("road", "length", Ty::Real, "a number > 0"),
    key("model", "alpha", Ty::Real, "a number >= 0"),
    key("model", "beta", Ty::Real, "a number >= 0"),
    key("model", "sigma", Ty::Real, "a number >= 0"),
    key("model", "potential", Ty::Str, r#""quadratic" (the default) or "log-barrier""#),
    key("model", "barrier", Ty::Real, "a number > 0, log-barrier only"),
    key("model", "contact", Ty::Real, "a number >= 0 and < L/N, log-barrier only"),
    key("control", "kind", Ty::Str, r#""none", "open-loop" or "closed-loop""#),
    key(
        "control",
        "function",
        Ty::Str,
        r#""linear" (the default), "bando" or "saturated", closed-loop only"#,
    ),
    key("control", "gamma", Ty::Real, "a number > 0; absent or 0 for kind \"none\""),
    key("control", "time_gap", Ty::Real, "a number > 0, closed-loop linear or saturated only"),
    key(
        "control",
        "vehicle_length",
        Ty::Real,
        "a number >= 0, closed-loop linear or saturated only",
    ),
    key("control", "max_speed", Ty::Real, "a number > 0, closed-loop bando or saturated only"),
    key("control", "critical_gap", Ty::Real, "a finite number, closed-loop bando only"),
    key("control", "width", Ty::Real, "a number > 0 (default 1), closed-loop bando only"),
    key("control", "speed", Ty::Real, "a finite number, open-loop only"),
    key("initial", "kind", Ty::Str, r#""uniform""#),
    key("initial", "speed", Ty::Real, "a finite number, optional"),
    key("initial", "mode", Ty::Int, "an integer from 1 to N - 1, with initial.amplitude"),
    key("initial", "amplitude", Ty::Real, "a finite number, with initial.mode"),
    key("time", "dt", Ty::Real, "a number > 0"),
    key("time", "horizon", Ty::Real, "a number >= time.dt, a whole number of steps"),
    key("time", "record_every", Ty::Real, "a whole number of steps dividing time.horizon"),
    key(
        "time",
        "scheme",
        Ty::Str,
        r#""euler-maruyama" (the paper's scheme, the default), "exact" or "baoab""#,
    ),
    key("ensemble", "replicas", Ty::Int, "an integer >= 1"),
    key("ensemble", "seed", Ty::Int, "an integer from 0 to 2^63 - 1"),
    key("analysis", "stationary_from", Ty::Real, "a number >= 0 and < time.horizon, optional"),
    key("analysis", "collision_gap", Ty::Real, "a number >= 0, optional"),
];

/// The tables, in the order of the format, and whether each is required.
const TABLES: [(&str, bool); 7] = [
    ("road", true),
    ("model", true),
    ("control", true),
    ("initial", false),
    ("time", true),
    ("ensemble", true),
    ("analysis", false),
];

fn spec(table: &str, key: &str) -> Option<&'static Spec> {
    SPECS.iter().find(|s| s.table == table && s.key == key)
}

/// What is allowed for a key, e.g. `a number > 0`.
fn what(table: &str, key: &str) -> &'static str {
    spec(table, key).map_or("a valid value", |s| s.what)
}

fn keys_of(table: &str) -> String {
    let keys: Vec<_> = SPECS.iter().filter(|s| s.table == table).map(|s| s.key).collect();
    keys.join(", ")
}

fn full(table: &str, key: &str) -> String {
    if table.is_empty() { key.to_string() } else { format!("{table}.{key}") }
}

/// The optimal-string-alignment distance (Levenshtein with adjacent transpositions).
fn distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let w = b.len() + 1;
    let mut d = vec![0usize; (a.len() + 1) * w];
    for (i, row) in d.chunks_mut(w).enumerate() {
        row[0] = i;
    }
    for (j, x) in d.iter_mut().take(w).enumerate() {
        *x = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[(i - 1) * w + j] + 1).min(d[i * w + j - 1] + 1);
            v = v.min(d[(i - 1) * w + j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[(i - 2) * w + j - 2] + 1);
            }
            d[i * w + j] = v;
        }
    }
    d[a.len() * w + b.len()]
}

/// The closest valid key (or table) to `leaf` in `table` (`None`: the top level), shown as
/// `` `model.alpha` `` or `[road]`, if it is close enough to be a typo.
fn suggest(table: Option<&str>, leaf: &str) -> Option<String> {
    if leaf.chars().count() > 64 {
        return None;
    }
    let here = table.unwrap_or("");
    let mut best: Option<(usize, String)> = None;
    let mut consider = |score: usize, shown: String| {
        if best.as_ref().is_none_or(|(s, _)| score < *s) {
            best = Some((score, shown));
        }
    };
    for s in &SPECS {
        let moved = usize::from(s.table != here);
        consider(distance(leaf, s.key) + moved, format!("`{}`", full(s.table, s.key)));
    }
    if table.is_none() {
        for (t, _) in TABLES {
            consider(distance(leaf, t), format!("[{t}]"));
        }
    }
    let limit = 1 + leaf.chars().count() / 3;
    best.filter(|(score, _)| *score <= limit).map(|(_, shown)| shown)
}

fn unknown_key_message(table: &str, key: &str) -> String {
    let name = shorten(&full(table, key));
    match suggest(Some(table), key) {
        Some(s) => format!("unknown key `{name}` (did you mean {s}?)"),
        None if TABLES.iter().any(|(t, _)| *t == table) => {
            format!("unknown key `{name}` ([{table}] takes {})", keys_of(table))
        }
        None => format!("unknown key `{name}`"),
    }
}

/// Shortens a key or value shown in a message to at most 60 characters.
fn shorten(s: &str) -> String {
    if s.chars().count() <= 60 {
        s.to_string()
    } else {
        let head: String = s.chars().take(57).collect();
        format!("{head}...")
    }
}

/// A value as TOML-like text on one line, shortened.
fn show(v: &Value) -> String {
    fn render(v: &Value, out: &mut String) {
        if out.len() > 80 {
            return;
        }
        match v {
            Value::String(s) => out.push_str(&format!("{s:?}")),
            Value::Integer(i) => out.push_str(&i.to_string()),
            Value::Float(x) => out.push_str(&fmt_float(*x)),
            Value::Boolean(b) => out.push_str(&b.to_string()),
            Value::Datetime(d) => out.push_str(&d.to_string()),
            Value::Array(items) => {
                out.push('[');
                for (i, item) in items.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    render(item, out);
                }
                out.push(']');
            }
            Value::Table(t) => {
                out.push('{');
                for (i, (k, item)) in t.iter().enumerate() {
                    out.push_str(if i > 0 { ", " } else { " " });
                    out.push_str(&format!("{k} = "));
                    render(item, out);
                }
                out.push_str(" }");
            }
        }
    }
    let mut out = String::new();
    render(v, &mut out);
    shorten(&out)
}

/// A float as TOML writes it: `141.0`, `0.001`, `inf`, `nan`.
fn fmt_float(x: f64) -> String {
    if x.is_nan() { "nan".to_string() } else { format!("{x:?}") }
}

/// A time for a message, without the noise of k·δt in binary (12 significant decimals).
fn fmt_time(x: f64) -> String {
    let s = format!("{x:.12}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "0" || s == "-0" { format!("{x}") } else { s.to_string() }
}

fn not_toml(text: &str, e: &toml::de::Error) -> ScenarioError {
    let what = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
    let at = e.span().map(|span| {
        let start = span.start.min(text.len());
        let before = text.get(..start).unwrap_or(text);
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        format!("line {line}, column {column}: ")
    });
    let at = at.unwrap_or_default();
    ScenarioError::bare(ErrorKind::NotToml, format!("not a TOML file: {at}{what}"))
}

// ---------------------------------------------------------------------------------------------
// Validation.

/// Every top-level key is `name` or a table of the format, and every key in a table is a key of
/// that table.
fn check_structure(root: &Table) -> Result<(), ScenarioError> {
    for (name, value) in root {
        if name == "name" {
            continue;
        }
        if !TABLES.iter().any(|(t, _)| t == name) {
            let shown = shorten(name);
            let message = match (value, suggest(None, name)) {
                (Value::Table(_), Some(s)) => {
                    format!("unknown table [{shown}] (did you mean {s}?)")
                }
                (_, Some(s)) => format!("unknown key `{shown}` (did you mean {s}?)"),
                (Value::Table(_), None) => {
                    let tables: Vec<_> = TABLES.iter().map(|(t, _)| *t).collect();
                    format!("unknown table [{shown}] (the tables are {})", tables.join(", "))
                }
                (_, None) => format!("unknown key `{shown}` (top-level keys: name and the tables)"),
            };
            return Err(ScenarioError::bare(ErrorKind::Unknown, message));
        }
        let Value::Table(table) = value else {
            let allowed = format!("a table [{name}] of {}", keys_of(name));
            return Err(ScenarioError::wrong_type(name, value, &allowed));
        };
        for key in table.keys() {
            if spec(name, key).is_none() {
                return Err(ScenarioError::bare(
                    ErrorKind::Unknown,
                    unknown_key_message(name, key),
                ));
            }
        }
    }
    Ok(())
}

/// Typed access to a structurally checked scenario table.
struct Doc<'a> {
    root: &'a Table,
}

impl<'a> Doc<'a> {
    fn get(&self, table: &str, key: &str) -> Option<&'a Value> {
        if table.is_empty() {
            return self.root.get(key);
        }
        self.root.get(table)?.as_table()?.get(key)
    }

    fn missing(&self, table: &str, key: &str) -> ScenarioError {
        let what = what(table, key);
        let message = if !table.is_empty() && self.root.get(table).is_none() {
            format!("missing table [{table}] (with {})", keys_of(table))
        } else {
            format!("missing key `{}` ({what})", full(table, key))
        };
        ScenarioError::bare(ErrorKind::Missing, message)
    }

    fn require<T>(&self, table: &str, key: &str, v: Option<T>) -> Result<T, ScenarioError> {
        v.ok_or_else(|| self.missing(table, key))
    }

    fn real(&self, table: &str, key: &str) -> Result<Option<f64>, ScenarioError> {
        match self.get(table, key) {
            None => Ok(None),
            Some(Value::Float(x)) => Ok(Some(*x)),
            Some(Value::Integer(i)) => Ok(Some(*i as f64)),
            Some(v) => Err(ScenarioError::wrong_type(&full(table, key), v, what(table, key))),
        }
    }

    fn int(&self, table: &str, key: &str) -> Result<Option<i64>, ScenarioError> {
        match self.get(table, key) {
            None => Ok(None),
            Some(Value::Integer(i)) => Ok(Some(*i)),
            Some(v) => Err(ScenarioError::wrong_type(&full(table, key), v, what(table, key))),
        }
    }

    fn string(&self, table: &str, key: &str) -> Result<Option<&'a str>, ScenarioError> {
        match self.get(table, key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s)),
            Some(v) => Err(ScenarioError::wrong_type(&full(table, key), v, what(table, key))),
        }
    }

    fn req_real(&self, table: &str, key: &str) -> Result<f64, ScenarioError> {
        self.require(table, key, self.real(table, key)?)
    }
}

/// Validates a table; `typed` holds the keys given on the command line (for the fixes that
/// an error suggests).
fn validate(root: &mut Table, typed: &BTreeSet<String>) -> Result<Scenario, ScenarioError> {
    check_structure(root)?;
    let mut variants = Vec::new();
    for t in kinds::KIND_TABLES {
        variants.extend(kinds::check_kind(root, t)?);
    }
    let doc = Doc { root };

    let name = doc.require("", "name", doc.string("", "name")?)?;
    let name_ok = (1..=255).contains(&name.len())
        && !name.starts_with('.')
        && name.bytes().all(|b| b.is_ascii_alphanumeric() || b"._-".contains(&b));
    if !name_ok {
        let shown = show(&Value::String(name.to_string()));
        return Err(ScenarioError::range(ErrorKind::OutOfRange, "name", shown, NAME_RULE.into()));
    }
    let name = name.to_string();

    let vehicles = doc.require("road", "vehicles", doc.int("road", "vehicles")?)?;
    let length = doc.req_real("road", "length")?;
    let alpha = doc.req_real("model", "alpha")?;
    let beta = doc.req_real("model", "beta")?;
    let sigma = doc.req_real("model", "sigma")?;
    let control = control(&doc)?;
    let vehicles = usize::try_from(vehicles).map_err(|_| {
        ScenarioError::range(
            ErrorKind::OutOfRange,
            "road.vehicles (N)",
            vehicles,
            "an integer >= 2".into(),
        )
    })?;
    let model = Model::new(vehicles, length, alpha, beta, sigma, control)
        .map_err(ScenarioError::from_param)?
        .with_potential(potential(&doc)?)
        .map_err(ScenarioError::from_param)?;

    let kind = doc.string("initial", "kind")?.unwrap_or("uniform");
    if kind != "uniform" {
        let shown = show(&Value::String(kind.to_string()));
        let allowed = r#""uniform" (the only initial condition)"#.to_string();
        return Err(ScenarioError::range(ErrorKind::OutOfRange, "initial.kind", shown, allowed));
    }
    let initial_speed = doc.real("initial", "speed")?;
    if let Some(s) = initial_speed.filter(|s| !s.is_finite()) {
        let allowed = "a finite number".to_string();
        return Err(ScenarioError::range(
            ErrorKind::NotFinite,
            "initial.speed",
            fmt_float(s),
            allowed,
        ));
    }
    let perturbation = perturbation(&doc, &model, initial_speed)?;

    let dt = doc.req_real("time", "dt")?;
    let horizon = doc.req_real("time", "horizon")?;
    let record_every = doc.req_real("time", "record_every")?;
    // A window given by the file (the fixes suggest a new one if an override moves the horizon).
    let given = doc.real("analysis", "stationary_from")?;
    let file_window = given.filter(|_| !typed.contains("analysis.stationary_from"));
    let grid = TimeGrid::new(dt, horizon, record_every).map_err(|e| {
        let fix = fixes::grid(e.key(), typed, (dt, horizon, record_every), file_window);
        ScenarioError::from_param(e).with_fix(fix)
    })?;
    check_record_rows(&grid, record_every)?;
    let scheme = match doc.string("time", "scheme")? {
        None => Integrator::default(),
        Some(name) => Integrator::ALL.into_iter().find(|i| i.name() == name).ok_or_else(|| {
            let shown = show(&Value::String(name.to_string()));
            let names: Vec<String> =
                Integrator::ALL.iter().map(|i| format!("{:?}", i.name())).collect();
            ScenarioError::range(
                ErrorKind::OutOfRange,
                "time.scheme",
                shown,
                format!("one of {}", names.join(", ")),
            )
        })?,
    };
    scheme.check(&model).map_err(ScenarioError::from_param)?;

    let replicas = doc.require("ensemble", "replicas", doc.int("ensemble", "replicas")?)?;
    let replicas = u64::try_from(replicas).ok().filter(|&r| r >= 1).ok_or_else(|| {
        let allowed = "an integer >= 1".to_string();
        ScenarioError::range(ErrorKind::OutOfRange, "ensemble.replicas", replicas, allowed)
    })?;
    let seed = doc.require("ensemble", "seed", doc.int("ensemble", "seed")?)?;
    let seed = u64::try_from(seed).map_err(|_| {
        let allowed = "an integer from 0 to 2^63 - 1".to_string();
        ScenarioError::range(ErrorKind::OutOfRange, "ensemble.seed", seed, allowed)
    })?;

    let end = grid.horizon();
    let stationary_from = given.unwrap_or(STATIONARY_FRACTION * end);
    if !(stationary_from.is_finite() && stationary_from >= 0.0 && stationary_from < end) {
        let kind =
            if stationary_from.is_finite() { ErrorKind::OutOfRange } else { ErrorKind::NotFinite };
        let finite = if stationary_from.is_finite() { "" } else { "finite, " };
        let allowed = format!("{finite}>= 0 and < time.horizon = {}", fmt_time(end));
        let param = "analysis.stationary_from";
        let fix = if stationary_from.is_finite() { fixes::window(typed, end) } else { None };
        return Err(
            ScenarioError::range(kind, param, fmt_float(stationary_from), allowed).with_fix(fix)
        );
    }

    let collision_gap = match doc.real("analysis", "collision_gap")? {
        None => model.default_collision_gap(),
        Some(g) if g.is_finite() && g >= 0.0 => g,
        Some(g) => {
            let (kind, allowed) = if g.is_finite() {
                (ErrorKind::OutOfRange, ">= 0")
            } else {
                (ErrorKind::NotFinite, "finite and >= 0")
            };
            let param = "analysis.collision_gap";
            return Err(ScenarioError::range(kind, param, fmt_float(g), allowed.into()));
        }
    };

    // Write the defaults in, so that the resolved scenario does not depend on them.
    if let Some(t) = sub(root, "initial") {
        t.entry("kind").or_insert_with(|| Value::String("uniform".into()));
    }
    if let Some(t) = sub(root, "analysis") {
        t.entry("stationary_from").or_insert(Value::Float(stationary_from));
    }
    // The defaults of the general model class only outside the paper's model, whose resolved
    // scenario stays as it was before they existed (users compare `phcf.scenario`).
    if !model.is_linear() {
        for v in &variants {
            let Some(t) = sub(root, v.table) else { continue };
            for (key, value) in v.when {
                t.entry(*key).or_insert_with(|| Value::String(value.to_string()));
            }
        }
        if let (Some(t), Control::Feedback { function: SpeedFunction::Bando { width, .. }, .. }) =
            (sub(root, "control"), model.control())
        {
            t.entry("width").or_insert(Value::Float(width));
        }
        if let Some(t) = sub(root, "analysis") {
            t.entry("collision_gap").or_insert(Value::Float(collision_gap));
        }
    }
    let resolved = toml::to_string(root).map_err(|e| {
        ScenarioError::bare(ErrorKind::NotToml, format!("cannot write the resolved scenario: {e}"))
    })?;

    Ok(Scenario {
        name,
        model,
        grid,
        initial_speed,
        replicas,
        seed,
        stationary_from,
        scheme,
        collision_gap,
        perturbation,
        resolved,
    })
}

/// The table `name` of `root`, created if absent (`None` if `name` holds a non-table).
fn sub<'t>(root: &'t mut Table, name: &str) -> Option<&'t mut Table> {
    root.entry(name.to_string()).or_insert_with(|| Value::Table(Table::new())).as_table_mut()
}

/// The potential of `[model]` (the kind's keys are checked by [`kinds::check_kind`]).
fn potential(doc: &Doc) -> Result<Potential, ScenarioError> {
    match doc.string("model", "potential")?.unwrap_or("quadratic") {
        "log-barrier" => {
            let barrier = doc.req_real("model", "barrier")?;
            let contact = doc.req_real("model", "contact")?;
            Potential::log_barrier(barrier, contact).map_err(ScenarioError::from_param)
        }
        _ => Ok(Potential::Quadratic),
    }
}

/// The control of `[control]`: the kind (and the closed loop's function) decide which keys are
/// required; [`kinds::check_kind`] has refused the keys of other kinds.
fn control(doc: &Doc) -> Result<Control, ScenarioError> {
    let kind = doc.require("control", "kind", doc.string("control", "kind")?)?;
    let gamma = doc.real("control", "gamma")?;
    // γ = 0 with a control is the uncontrolled model under another name: say so.
    let hint = |e: ParamError| {
        let mut err = ScenarioError::from_param(e);
        if gamma == Some(0.0) {
            err.0.message.push_str(r#" (γ = 0 is control.kind = "none")"#);
        }
        err
    };
    let req = |key: &str| doc.req_real("control", key);
    match kind {
        "open-loop" => {
            let g = doc.require("control", "gamma", gamma)?;
            Control::open_loop(g, req("speed")?).map_err(hint)
        }
        "closed-loop" => {
            let g = doc.require("control", "gamma", gamma)?;
            let function = match doc.string("control", "function")?.unwrap_or("linear") {
                "bando" => {
                    let width = doc.real("control", "width")?.unwrap_or(1.0);
                    SpeedFunction::bando(req("max_speed")?, req("critical_gap")?, width)
                }
                "saturated" => SpeedFunction::saturated(
                    req("time_gap")?,
                    req("vehicle_length")?,
                    req("max_speed")?,
                ),
                _ => {
                    let (t, l) = (req("time_gap")?, req("vehicle_length")?);
                    return Control::closed_loop(g, t, l).map_err(hint);
                }
            };
            Control::feedback(g, function.map_err(ScenarioError::from_param)?).map_err(hint)
        }
        // "none" (check_kind has refused any other name).
        _ => match gamma {
            None | Some(0.0) => Ok(Control::None),
            Some(g) => {
                let (err_kind, why) = if g.is_finite() && g > 0.0 {
                    (
                        ErrorKind::Conflict,
                        r#"; γ > 0 needs a control kind, "open-loop" or "closed-loop""#,
                    )
                } else if g.is_finite() {
                    (ErrorKind::OutOfRange, "")
                } else {
                    (ErrorKind::NotFinite, "")
                };
                let allowed = format!(r#"absent or 0 for control.kind = "none"{why}"#);
                Err(ScenarioError::range(err_kind, "control.gamma (γ)", fmt_float(g), allowed))
            }
        },
    }
}

/// The perturbed start of `initial.mode` and `initial.amplitude` (both or neither), checked by
/// [`State::perturbed`]; under a log barrier every initial gap must exceed the contact d.
fn perturbation(
    doc: &Doc,
    model: &Model,
    speed: Option<f64>,
) -> Result<Option<(usize, f64)>, ScenarioError> {
    let mode = doc.int("initial", "mode")?;
    let amplitude = doc.real("initial", "amplitude")?;
    let (mode, amplitude) = match (mode, amplitude) {
        (None, None) => return Ok(None),
        (Some(_), None) => return Err(doc.missing("initial", "amplitude")),
        (None, Some(_)) => return Err(doc.missing("initial", "mode")),
        (Some(j), Some(a)) => (j, a),
    };
    let n = model.vehicles();
    let j = usize::try_from(mode).map_err(|_| {
        let allowed = format!("an integer from 1 to N - 1 = {}", n - 1);
        ScenarioError::range(ErrorKind::OutOfRange, "initial.mode (j)", mode, allowed)
    })?;
    let state = State::perturbed(model, speed, j, amplitude).map_err(ScenarioError::from_param)?;
    if let Potential::LogBarrier { contact, .. } = model.potential() {
        let smallest = state.gaps().iter().copied().fold(f64::INFINITY, f64::min);
        if smallest <= contact {
            let allowed = format!(
                "small enough that every initial gap is > model.contact (d) = {} (the smallest \
                 is {})",
                fmt_time(contact),
                fmt_time(smallest)
            );
            let param = "initial.amplitude (a)";
            return Err(ScenarioError::range(
                ErrorKind::OutOfRange,
                param,
                fmt_float(amplitude),
                allowed,
            ));
        }
    }
    Ok(Some((j, amplitude)))
}

/// At most [`MAX_RECORD_ROWS`] rows of record times × observables; else the smallest record
/// interval that fits.
fn check_record_rows(grid: &TimeGrid, record_every: f64) -> Result<(), ScenarioError> {
    let per_record = OBSERVABLES.len();
    let rows = grid.records().saturating_mul(per_record);
    if rows <= MAX_RECORD_ROWS {
        return Ok(());
    }
    // records = steps / r + 1, so steps / r ≤ max_intervals, r a divisor of steps.
    let steps = grid.steps();
    let max_intervals = (MAX_RECORD_ROWS / per_record - 1) as u64;
    let intervals =
        (1..=max_intervals.min(steps)).rev().find(|&k| steps.is_multiple_of(k)).unwrap_or(1);
    let r = steps / intervals;
    let allowed = format!(
        "an interval giving at most 10^7 rows ({} record times × {per_record} observables \
         = {rows}); the smallest that fits is {} ({r} steps of time.dt)",
        grid.records(),
        fmt_time(r as f64 * grid.dt()),
    );
    Err(ScenarioError::range(
        ErrorKind::OutOfRange,
        "time.record_every",
        fmt_time(record_every),
        allowed,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const CLOSED: &str = include_str!("../../../scenarios/closed-loop.toml");
    const OPEN: &str = include_str!("../../../scenarios/open-loop.toml");
    const NONE: &str = include_str!("../../../scenarios/uncontrolled.toml");

    fn strings(s: &[&str]) -> Vec<String> {
        s.iter().map(|s| s.to_string()).collect()
    }

    fn ok(text: &str, sets: &[&str]) -> Scenario {
        parse(text, "t.toml", &strings(sets)).unwrap_or_else(|e| panic!("{e}"))
    }

    /// The error of a bad scenario, checked to be one line naming the file.
    fn fails(text: &str, sets: &[&str]) -> (ScenarioError, String) {
        let e = parse(text, "t.toml", &strings(sets)).expect_err("must be rejected");
        let m = e.to_string();
        assert!(m.starts_with("t.toml: "), "{m}");
        assert!(!m.contains('\n') && !m.contains('\r'), "{m}");
        (e, m)
    }

    /// The message of `text` with `sets` applied, checked to contain each of `parts`.
    fn says(text: &str, sets: &[&str], kind: ErrorKind, parts: &[&str]) -> String {
        let (e, m) = fails(text, sets);
        assert_eq!(e.kind(), kind, "{m}");
        for p in parts {
            assert!(m.contains(p), "{m:?} lacks {p:?}");
        }
        m
    }

    fn edit(text: &str, f: impl FnOnce(&mut Table)) -> String {
        let mut t: Table = text.parse().unwrap();
        f(&mut t);
        toml::to_string(&t).unwrap()
    }

    fn without(text: &str, table: &str, key: &str) -> String {
        edit(text, |t| {
            if key.is_empty() {
                t.remove(table);
            } else {
                t[table].as_table_mut().unwrap().remove(key);
            }
        })
    }

    fn shipped(file: &str) -> Scenario {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios").join(file);
        load(&path, &[]).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn the_shipped_scenarios_are_the_papers_figures() {
        let grid = TimeGrid::new(0.001, 250.0, 0.1).unwrap();
        let cases = [
            ("uncontrolled.toml", 1.0, Control::None),
            ("open-loop.toml", 0.5, Control::open_loop(0.1, 2.05).unwrap()),
            ("closed-loop.toml", 0.5, Control::closed_loop(1.0, 1.0, 5.0).unwrap()),
        ];
        for (file, alpha, control) in cases {
            let s = shipped(file);
            assert_eq!(s.model, Model::new(20, 141.0, alpha, 1.0, 1.0, control).unwrap());
            assert_eq!(s.grid, grid);
            assert_eq!(
                (s.grid.steps(), s.grid.record_every(), s.grid.records()),
                (250_000, 100, 2501)
            );
            assert_eq!((s.replicas, s.seed, s.stationary_from), (1000, 1, 100.0));
            assert_eq!(s.initial_speed, None);
            assert_eq!(format!("{}.toml", s.name), file);
        }
        assert!((shipped("closed-loop.toml").model.uniform_speed() - 2.05).abs() < 1e-12);
    }

    #[test]
    fn the_shipped_scenarios_of_the_general_model_class() {
        let grid = TimeGrid::new(0.001, 250.0, 0.1).unwrap();
        let bando = SpeedFunction::bando(2.0, 7.05, 1.0).unwrap();
        let s = shipped("bando.toml");
        let control = Control::feedback(1.0, bando).unwrap();
        assert_eq!(s.model, Model::new(20, 141.0, 0.0, 0.0, 0.1, control).unwrap());
        assert_eq!((s.grid, s.replicas, s.seed, s.stationary_from), (grid, 1000, 1, 100.0));
        assert_eq!((s.collision_gap, s.perturbation, s.name.as_str()), (0.0, None, "bando"));
        // Bando's criterion, as the file's comments say: unstable iff γ < V'(h*)(1 + cos 2π/N).
        let slope = bando.derivative(s.model.mean_gap()).unwrap();
        let critical = slope * (1.0 + (std::f64::consts::TAU / 20.0).cos());
        assert!((slope - 1.0).abs() < 1e-12 && (critical - 1.951_056_516).abs() < 1e-9);
        assert!(s.model.gamma() < critical, "the uniform flow is linearly unstable");

        let s = shipped("log-barrier.toml");
        let control = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
        let barrier = Potential::log_barrier(0.5, 5.0).unwrap();
        let model = Model::new(20, 141.0, 0.5, 1.0, 1.0, control).unwrap();
        assert_eq!(s.model, model.with_potential(barrier).unwrap());
        assert_eq!((s.grid, s.replicas, s.seed, s.stationary_from), (grid, 1000, 1, 100.0));
        assert_eq!((s.collision_gap, s.name.as_str()), (5.0, "log-barrier"), "d = ℓ");
        // The comments' linearised stiffness U''(h*) = α² + κ/(h* − d)² and effective α.
        let u2 = s.model.potential().second_derivative(0.25, 7.05);
        assert!((u2 - 0.368_976_8).abs() < 1e-7 && (u2.sqrt() - 0.607_434_605).abs() < 1e-9);
        // Both reload from their resolved TOML.
        for file in ["bando.toml", "log-barrier.toml"] {
            let s = shipped(file);
            assert_eq!(parse(&s.resolved, "resolved", &[]).unwrap(), s);
        }
    }

    #[test]
    fn missing_table() {
        let m = says(&without(CLOSED, "road", ""), &[], ErrorKind::Missing, &[]);
        assert_eq!(m, "t.toml: missing table [road] (with vehicles, length)");
        says(
            &without(CLOSED, "ensemble", ""),
            &[],
            ErrorKind::Missing,
            &["[ensemble]", "replicas"],
        );
        // The optional tables have defaults.
        let s = ok(&without(&without(CLOSED, "analysis", ""), "initial", ""), &[]);
        assert_eq!(s.stationary_from, 0.4 * 250.0);
        assert!(s.resolved.contains("stationary_from = 100.0"), "{}", s.resolved);
        assert!(s.resolved.contains("kind = \"uniform\""), "{}", s.resolved);
    }

    #[test]
    fn missing_key() {
        let m = says(&without(CLOSED, "road", "length"), &[], ErrorKind::Missing, &[]);
        assert_eq!(m, "t.toml: missing key `road.length` (a number > 0)");
        let text = without(CLOSED, "control", "time_gap");
        says(&text, &[], ErrorKind::Missing, &["`control.time_gap`", "> 0"]);
        says(&without(OPEN, "control", "speed"), &[], ErrorKind::Missing, &["`control.speed`"]);
        says(&without(CLOSED, "name", ""), &[], ErrorKind::Missing, &["`name`", "A-Z"]);
        says(&without(CLOSED, "control", "kind"), &[], ErrorKind::Missing, &["`control.kind`"]);
    }

    #[test]
    fn wrong_type() {
        let m = says(CLOSED, &["road.vehicles=\"twenty\""], ErrorKind::WrongType, &[]);
        assert_eq!(m, "t.toml: `road.vehicles` = \"twenty\": must be an integer >= 2");
        says(CLOSED, &["road.vehicles=20.5"], ErrorKind::WrongType, &["= 20.5", ">= 2"]);
        says(CLOSED, &["road.length=long"], ErrorKind::WrongType, &["`road.length`", "> 0"]);
        says(CLOSED, &["ensemble.seed=1.0"], ErrorKind::WrongType, &["`ensemble.seed` = 1.0"]);
        let text = CLOSED.replace("name = \"closed-loop\"", "name = [1, 2]");
        says(&text, &[], ErrorKind::WrongType, &["`name` = [1, 2]", "a string"]);
        let text = edit(CLOSED, |t| {
            t.insert("road".into(), Value::Integer(5));
        });
        says(&text, &[], ErrorKind::WrongType, &["`road` = 5", "a table [road]"]);
        // A real accepts a TOML integer.
        assert_eq!(ok(CLOSED, &["road.length=141"]).model.length(), 141.0);
    }

    #[test]
    fn unknown_key_suggests_the_closest() {
        let text = CLOSED.replace("alpha = 0.5", "alpah = 0.5");
        let m = says(&text, &[], ErrorKind::Unknown, &[]);
        assert_eq!(m, "t.toml: unknown key `model.alpah` (did you mean `model.alpha`?)");
        let text = CLOSED.replace("vehicles = 20", "vehicles = 20\ngamma = 1.0");
        says(&text, &[], ErrorKind::Unknown, &["`road.gamma`", "did you mean `control.gamma`?"]);
        let text = CLOSED.replace("beta = 1.0", "beta = 1.0\nviscosity = 2.0");
        let m = says(&text, &[], ErrorKind::Unknown, &[]);
        assert_eq!(
            m,
            "t.toml: unknown key `model.viscosity` ([model] takes alpha, beta, sigma, potential, \
             barrier, contact)"
        );
        let text = CLOSED.replace("name =", "nmae =");
        says(&text, &[], ErrorKind::Unknown, &["`nmae`", "did you mean `name`?"]);
    }

    #[test]
    fn unknown_table() {
        let text = CLOSED.replace("[road]", "[roads]");
        let m = says(&text, &[], ErrorKind::Unknown, &[]);
        assert_eq!(m, "t.toml: unknown table [roads] (did you mean [road]?)");
        let text = format!("{CLOSED}\n[plot]\nwidth = 3\n");
        says(&text, &[], ErrorKind::Unknown, &["[plot]", "the tables are road, model"]);
        let text = format!("{CLOSED}\n[model.extra]\nx = 3\n");
        says(&text, &[], ErrorKind::Unknown, &["`model.extra`"]);
    }

    #[test]
    fn fewer_than_two_vehicles() {
        let m = says(CLOSED, &["road.vehicles=1"], ErrorKind::OutOfRange, &[]);
        assert_eq!(m, "t.toml: road.vehicles (N) = 1: must be an integer >= 2");
        says(CLOSED, &["road.vehicles=-3"], ErrorKind::OutOfRange, &["(N) = -3", ">= 2"]);
        assert_eq!(ok(CLOSED, &["road.vehicles=2"]).model.vehicles(), 2);
    }

    #[test]
    fn non_positive_length() {
        let m = says(CLOSED, &["road.length=0"], ErrorKind::OutOfRange, &[]);
        assert_eq!(m, "t.toml: road.length (L) = 0: must be > 0");
        says(CLOSED, &["road.length=-1.5"], ErrorKind::OutOfRange, &["road.length (L) = -1.5"]);
    }

    #[test]
    fn non_finite_numbers() {
        let m = says(CLOSED, &["road.length=inf"], ErrorKind::NotFinite, &[]);
        assert_eq!(m, "t.toml: road.length (L) = inf: must be finite and > 0");
        let cases = [
            ("model.alpha=nan", "model.alpha"),
            ("model.sigma=-inf", "model.sigma"),
            ("control.gamma=nan", "control.gamma"),
            ("control.time_gap=inf", "control.time_gap"),
            ("time.dt=inf", "time.dt"),
            ("time.horizon=nan", "time.horizon"),
            ("initial.speed=nan", "initial.speed"),
            ("analysis.stationary_from=inf", "analysis.stationary_from"),
        ];
        for (set, key) in cases {
            let (e, m) = fails(CLOSED, &[set]);
            assert_eq!((e.kind(), e.key()), (ErrorKind::NotFinite, Some(key)), "{m}");
            assert!(m.contains("finite"), "{m}");
        }
        says(OPEN, &["control.speed=inf"], ErrorKind::NotFinite, &["control.speed (x) = inf"]);
        says(NONE, &["control.gamma=inf"], ErrorKind::NotFinite, &["control.gamma (γ) = inf"]);
        says(CLOSED, &["road.vehicles=inf"], ErrorKind::WrongType, &["`road.vehicles` = inf"]);
    }

    #[test]
    fn negative_alpha_beta_sigma_gamma() {
        for (set, param) in [
            ("model.alpha=-0.5", "model.alpha (α) = -0.5: must be >= 0"),
            ("model.beta=-1", "model.beta (β) = -1: must be >= 0"),
            ("model.sigma=-1", "model.sigma (σ) = -1: must be >= 0"),
            ("control.gamma=-1", "control.gamma (γ) = -1: must be > 0 for closed-loop control"),
        ] {
            assert_eq!(
                says(CLOSED, &[set], ErrorKind::OutOfRange, &[]),
                format!("t.toml: {param}")
            );
        }
        says(OPEN, &["control.gamma=-0.1"], ErrorKind::OutOfRange, &["(γ) = -0.1", "> 0"]);
        says(NONE, &["control.gamma=-1"], ErrorKind::OutOfRange, &["(γ) = -1", "absent or 0"]);
        assert_eq!(
            ok(CLOSED, &["model.alpha=0", "model.beta=0", "model.sigma=0"]).model.sigma(),
            0.0
        );
    }

    #[test]
    fn zero_gamma_with_a_control() {
        let m = says(CLOSED, &["control.gamma=0"], ErrorKind::OutOfRange, &[]);
        assert_eq!(
            m,
            "t.toml: control.gamma (γ) = 0: must be > 0 for closed-loop control \
             (γ = 0 is control.kind = \"none\")"
        );
        says(OPEN, &["control.gamma=0.0"], ErrorKind::OutOfRange, &["(γ) = 0", "open-loop"]);
        // And the converse: γ > 0 needs a control kind.
        let m = says(NONE, &["control.gamma=0.5"], ErrorKind::Conflict, &[]);
        assert!(m.contains("control.gamma (γ) = 0.5: must be absent or 0"), "{m}");
        assert!(m.contains("γ > 0 needs a control kind"), "{m}");
        assert_eq!(ok(NONE, &["control.gamma=0"]).model.control(), Control::None);
    }

    #[test]
    fn keys_that_do_not_belong_to_the_control_kind() {
        let m = says(CLOSED, &["control.speed=2.05"], ErrorKind::Conflict, &[]);
        assert_eq!(
            m,
            "t.toml: control.speed = 2.05: must be absent for control.kind = \"closed-loop\" \
             (it takes gamma, time_gap and vehicle_length; speed is for \"open-loop\")"
        );
        says(
            OPEN,
            &["control.time_gap=1"],
            ErrorKind::Conflict,
            &["control.time_gap", "open-loop"],
        );
        says(NONE, &["control.vehicle_length=5"], ErrorKind::Conflict, &["control.vehicle_length"]);
    }

    const BARRIER: [&str; 3] =
        ["model.potential=log-barrier", "model.barrier=2", "model.contact=1"];
    const BANDO: [&str; 5] = [
        "control.function=bando",
        "control.max_speed=2",
        "control.critical_gap=7",
        "--unset control.time_gap",
        "--unset control.vehicle_length",
    ];

    /// `CLOSED` with its linear function replaced by `sets` (the `--unset`s of `BANDO` done on
    /// the text).
    fn closed_with(sets: &[&'static str]) -> (String, Vec<&'static str>) {
        let mut text = CLOSED.to_string();
        let mut keep = Vec::new();
        for s in sets {
            match s.strip_prefix("--unset control.") {
                Some(k) => text = without(&text, "control", k),
                None => keep.push(*s),
            }
        }
        (text, keep)
    }

    #[test]
    fn the_log_barrier_potential() {
        let s = ok(CLOSED, &BARRIER);
        assert_eq!(s.model.potential(), Potential::LogBarrier { barrier: 2.0, contact: 1.0 });
        assert_eq!(s.collision_gap, 1.0, "the default collision gap of the barrier is d");
        assert_eq!(
            ok(CLOSED, &["model.potential=quadratic"]).model.potential(),
            Potential::Quadratic
        );
        let m = says(CLOSED, &BARRIER[..2], ErrorKind::Missing, &[]);
        assert_eq!(
            m,
            "t.toml: missing key `model.contact` (a number >= 0 and < L/N, log-barrier only)"
        );
        let cases = [
            ("model.barrier=0", "model.barrier (κ) = 0: must be > 0"),
            ("model.barrier=-1", "model.barrier (κ) = -1: must be > 0"),
            ("model.contact=-0.5", "model.contact (d) = -0.5: must be >= 0 and < L/N"),
            ("model.contact=7.05", "model.contact (d) = 7.05: must be >= 0 and < L/N = 7.05"),
        ];
        for (set, want) in cases {
            let m = says(
                CLOSED,
                &[BARRIER[0], BARRIER[1], BARRIER[2], set],
                ErrorKind::OutOfRange,
                &[],
            );
            assert!(m.starts_with(&format!("t.toml: {want}")), "{m}");
        }
        says(
            CLOSED,
            &[BARRIER[0], BARRIER[1], "model.contact=nan"],
            ErrorKind::NotFinite,
            &["model.contact (d)"],
        );
        let m = says(CLOSED, &["model.barrier=2"], ErrorKind::Conflict, &[]);
        assert_eq!(
            m,
            "t.toml: model.barrier = 2: must be absent for model.potential = \"quadratic\" \
             (it takes no key of its own; barrier is for \"log-barrier\")"
        );
        let m = says(CLOSED, &["model.potential=log_barrier"], ErrorKind::OutOfRange, &[]);
        assert_eq!(
            m,
            "t.toml: model.potential = \"log_barrier\": must be one of \"quadratic\", \
             \"log-barrier\" (did you mean \"log-barrier\"?)"
        );
        says(CLOSED, &["model.potential=2"], ErrorKind::OutOfRange, &["model.potential = \"2\""]);
        let text = CLOSED.replace("sigma = 1.0", "sigma = 1.0\npotential = 2");
        says(&text, &[], ErrorKind::WrongType, &["`model.potential` = 2"]);
    }

    #[test]
    fn the_bando_and_saturated_functions() {
        let (text, sets) = closed_with(&BANDO);
        let s = ok(&text, &sets);
        let bando = SpeedFunction::bando(2.0, 7.0, 1.0).unwrap();
        assert_eq!(s.model.control(), Control::feedback(1.0, bando).unwrap(), "w defaults to 1");
        assert_eq!(s.collision_gap, 0.0);
        let s = ok(&text, &[&sets[..], &["control.width=0.5"]].concat());
        assert_eq!(s.model.control().function_name(), Some("bando"));
        for (set, want) in [
            ("control.width=0", "control.width (w) = 0: must be > 0"),
            ("control.max_speed=0", "control.max_speed (v_max) = 0: must be > 0"),
            (
                "control.gamma=0",
                "control.gamma (γ) = 0: must be > 0 for closed-loop control (γ = 0 is",
            ),
        ] {
            let m = says(&text, &[&sets[..], &[set]].concat(), ErrorKind::OutOfRange, &[]);
            assert!(m.starts_with(&format!("t.toml: {want}")), "{m}");
        }
        says(
            &text,
            &[&sets[..], &["control.critical_gap=inf"]].concat(),
            ErrorKind::NotFinite,
            &["control.critical_gap (h_c)"],
        );
        let m =
            says(&without(&text, "control", "critical_gap"), &sets[..2], ErrorKind::Missing, &[]);
        assert_eq!(
            m,
            "t.toml: missing key `control.critical_gap` (a finite number, closed-loop bando only)"
        );
        // The keys of the linear function are not Bando's (in the file; a `--set` of the
        // function would drop them, `crate::overrides`).
        let bando_file = CLOSED.replace(
            "kind = \"closed-loop\"",
            "kind = \"closed-loop\"\nfunction = \"bando\"\nmax_speed = 2\ncritical_gap = 7",
        );
        let m = says(&bando_file, &[], ErrorKind::Conflict, &[]);
        assert_eq!(
            m,
            "t.toml: control.time_gap = 1.0: must be absent for control.function = \"bando\" \
             (it takes gamma, max_speed, critical_gap and width; time_gap is for \"linear\" or \
             \"saturated\")"
        );
        // Bando's keys are not the open loop's, nor is the function.
        says(
            OPEN,
            &["control.function=bando"],
            ErrorKind::Conflict,
            &[
                "control.function = \"bando\": must be absent for control.kind = \"open-loop\"",
                "function is for \"closed-loop\"",
            ],
        );
        let m = says(OPEN, &["control.max_speed=3"], ErrorKind::Conflict, &[]);
        assert!(m.ends_with("(it takes gamma and speed; did you mean `control.speed`?)"), "{m}");
        says(
            NONE,
            &["control.width=1"],
            ErrorKind::Conflict,
            &["(it takes no other key, or gamma = 0; width is for \"closed-loop\")"],
        );
        says(
            CLOSED,
            &["control.function=band"],
            ErrorKind::OutOfRange,
            &["one of \"linear\", \"bando\", \"saturated\" (did you mean \"bando\"?)"],
        );
        // Saturated: the linear keys and v_max.
        let s = ok(CLOSED, &["control.function=saturated", "control.max_speed=3"]);
        let saturated = SpeedFunction::saturated(1.0, 5.0, 3.0).unwrap();
        assert_eq!(s.model.control(), Control::feedback(1.0, saturated).unwrap());
        assert_eq!(s.collision_gap, 5.0, "the default collision gap of the saturated V is ℓ");
        says(CLOSED, &["control.function=saturated"], ErrorKind::Missing, &["`control.max_speed`"]);
        says(
            CLOSED,
            &["control.function=saturated", "control.max_speed=3", "control.width=1"],
            ErrorKind::Conflict,
            &["control.width", "control.function = \"saturated\""],
        );
        // The linear function by name is the paper's closed loop.
        assert_eq!(ok(CLOSED, &["control.function=linear"]).model, ok(CLOSED, &[]).model);
    }

    #[test]
    fn the_perturbed_start() {
        let s = ok(CLOSED, &["initial.mode=1", "initial.amplitude=0.5"]);
        assert_eq!(s.perturbation, Some((1, 0.5)));
        assert_eq!(ok(CLOSED, &[]).perturbation, None);
        let m = says(CLOSED, &["initial.mode=1"], ErrorKind::Missing, &[]);
        assert_eq!(
            m,
            "t.toml: missing key `initial.amplitude` (a finite number, with initial.mode)"
        );
        says(CLOSED, &["initial.amplitude=1"], ErrorKind::Missing, &["`initial.mode`"]);
        for j in ["0", "20", "-1"] {
            let m = says(
                CLOSED,
                &[&format!("initial.mode={j}"), "initial.amplitude=1"],
                ErrorKind::OutOfRange,
                &[],
            );
            assert_eq!(
                m,
                format!("t.toml: initial.mode (j) = {j}: must be an integer from 1 to N - 1 = 19")
            );
        }
        assert_eq!(
            ok(CLOSED, &["initial.mode=19", "initial.amplitude=-2"]).perturbation,
            Some((19, -2.0))
        );
        says(
            CLOSED,
            &["initial.mode=1", "initial.amplitude=nan"],
            ErrorKind::NotFinite,
            &["initial.amplitude (a) = NaN"],
        );
        says(
            CLOSED,
            &["initial.mode=1.5", "initial.amplitude=1"],
            ErrorKind::WrongType,
            &["`initial.mode` = 1.5"],
        );
        // Under a log barrier every initial gap must exceed d: 7.05 − a > d = 5 for mode 1.
        let sets = ["model.potential=log-barrier", "model.barrier=1", "model.contact=5"];
        ok(CLOSED, &[&sets[..], &["initial.mode=1", "initial.amplitude=2"]].concat());
        let m = says(
            CLOSED,
            &[&sets[..], &["initial.mode=1", "initial.amplitude=2.05"]].concat(),
            ErrorKind::OutOfRange,
            &[],
        );
        assert_eq!(
            m,
            "t.toml: initial.amplitude (a) = 2.05: must be small enough that every initial gap \
             is > model.contact (d) = 5 (the smallest is 5)"
        );
    }

    #[test]
    fn the_collision_gap() {
        assert_eq!(ok(CLOSED, &[]).collision_gap, 5.0, "ℓ");
        assert_eq!(ok(OPEN, &[]).collision_gap, 0.0);
        assert_eq!(ok(NONE, &[]).collision_gap, 0.0);
        assert_eq!(ok(OPEN, &["analysis.collision_gap=1.5"]).collision_gap, 1.5);
        assert_eq!(
            ok(&without(CLOSED, "analysis", ""), &["analysis.collision_gap=0"]).collision_gap,
            0.0
        );
        let m = says(CLOSED, &["analysis.collision_gap=-1"], ErrorKind::OutOfRange, &[]);
        assert_eq!(m, "t.toml: analysis.collision_gap = -1.0: must be >= 0");
        says(CLOSED, &["analysis.collision_gap=inf"], ErrorKind::NotFinite, &["finite and >= 0"]);
    }

    #[test]
    fn the_papers_resolved_scenarios_are_unchanged() {
        // Today's rule for the paper's model: the table after the overrides with only the
        // defaults of initial.kind and analysis.stationary_from written in.
        for (text, sets) in [
            (CLOSED, &[][..]),
            (OPEN, &["initial.speed=1"][..]),
            (NONE, &[][..]),
            (
                &without(&without(CLOSED, "analysis", ""), "initial", "kind")[..],
                &["time.horizon=10"][..],
            ),
            (CLOSED, &["initial.mode=2", "initial.amplitude=0.1"][..]),
        ] {
            let mut table: Table = text.parse().unwrap();
            for set in sets {
                apply_override(&mut table, set).unwrap();
            }
            let s = ok(text, sets);
            sub(&mut table, "initial").unwrap().entry("kind").or_insert("uniform".into());
            let from = Value::Float(s.stationary_from);
            sub(&mut table, "analysis").unwrap().entry("stationary_from").or_insert(from);
            assert_eq!(s.resolved, toml::to_string(&table).unwrap());
        }
        for file in [CLOSED, OPEN, NONE] {
            let s = ok(file, &[]);
            for new in ["potential", "function", "collision_gap", "scheme", "width"] {
                assert!(!s.resolved.contains(new), "{new} in {}", s.resolved);
            }
        }
    }

    #[test]
    fn the_general_models_resolved_scenarios_hold_their_defaults() {
        let (text, sets) = closed_with(&BANDO);
        let s = ok(&text, &sets);
        for line in [
            "potential = \"quadratic\"",
            "function = \"bando\"",
            "width = 1.0",
            "collision_gap = 0.0",
            "scheme = \"euler-maruyama\"",
        ] {
            assert!(s.resolved.contains(line), "{line} not in {}", s.resolved);
        }
        let s = ok(CLOSED, &BARRIER);
        assert!(
            s.resolved.contains("collision_gap = 1.0")
                && s.resolved.contains("function = \"linear\"")
        );
        assert!(!s.resolved.contains("width"));
    }

    #[test]
    fn non_positive_time_gap_and_negative_vehicle_length() {
        let m = says(CLOSED, &["control.time_gap=0"], ErrorKind::OutOfRange, &[]);
        assert_eq!(m, "t.toml: control.time_gap (T) = 0: must be > 0");
        says(CLOSED, &["control.time_gap=-1"], ErrorKind::OutOfRange, &["(T) = -1"]);
        let m = says(CLOSED, &["control.vehicle_length=-0.1"], ErrorKind::OutOfRange, &[]);
        assert_eq!(m, "t.toml: control.vehicle_length (ℓ) = -0.1: must be >= 0");
        assert!(ok(CLOSED, &["control.vehicle_length=0"]).model.uniform_speed() > 7.0);
    }

    #[test]
    fn non_positive_time_step() {
        let m = says(CLOSED, &["time.dt=0"], ErrorKind::OutOfRange, &[]);
        assert_eq!(m, "t.toml: time.dt (δt) = 0: must be > 0");
        says(CLOSED, &["time.dt=-0.001"], ErrorKind::OutOfRange, &["time.dt (δt) = -0.001"]);
    }

    #[test]
    fn horizon_shorter_than_a_step_or_not_whole_steps() {
        let m = says(CLOSED, &["time.horizon=0.0005"], ErrorKind::OutOfRange, &[]);
        assert_eq!(m, "t.toml: time.horizon = 0.0005: must be >= time.dt");
        let sets = ["time.horizon=1.0005", "time.record_every=0.001"];
        says(CLOSED, &sets, ErrorKind::NotWholeSteps, &["time.horizon = 1.0005", "whole number"]);
    }

    #[test]
    fn record_interval_not_a_whole_number_of_steps() {
        let m = says(CLOSED, &["time.record_every=0.0015"], ErrorKind::NotWholeSteps, &[]);
        assert_eq!(
            m,
            "t.toml: time.record_every = 0.0015: must be a whole number of steps of time.dt = 0.001"
        );
        says(CLOSED, &["time.record_every=0.3"], ErrorKind::NotWholeSteps, &["divisor"]);
        says(CLOSED, &["time.record_every=0.0001"], ErrorKind::OutOfRange, &[">= time.dt"]);
    }

    #[test]
    fn more_than_ten_million_record_rows() {
        let sets = ["time.horizon=2000", "time.record_every=0.001"];
        let m = says(CLOSED, &sets, ErrorKind::OutOfRange, &[]);
        assert_eq!(
            m,
            "t.toml: time.record_every = 0.001: must be an interval giving at most 10^7 rows \
             (2000001 record times × 6 observables = 12000006); the smallest that fits is 0.002 \
             (2 steps of time.dt)"
        );
        // The suggested interval does fit, and 10^7 rows exactly would be allowed.
        ok(CLOSED, &["time.horizon=2000", "time.record_every=0.002"]);
        let s = ok(CLOSED, &["time.horizon=1666.665", "time.record_every=0.001"]);
        assert_eq!(s.grid.records() * 6, 9_999_996);
    }

    #[test]
    fn zero_replicas_and_negative_seed() {
        let m = says(CLOSED, &["ensemble.replicas=0"], ErrorKind::OutOfRange, &[]);
        assert_eq!(m, "t.toml: ensemble.replicas = 0: must be an integer >= 1");
        says(CLOSED, &["ensemble.replicas=-2"], ErrorKind::OutOfRange, &["= -2"]);
        let m = says(CLOSED, &["ensemble.seed=-1"], ErrorKind::OutOfRange, &[]);
        assert_eq!(m, "t.toml: ensemble.seed = -1: must be an integer from 0 to 2^63 - 1");
        let s = ok(CLOSED, &["ensemble.seed=9223372036854775807", "ensemble.replicas=1"]);
        assert_eq!((s.seed, s.replicas), (i64::MAX as u64, 1));
    }

    #[test]
    fn unknown_control_kind() {
        let m = says(CLOSED, &["control.kind=pid"], ErrorKind::OutOfRange, &[]);
        assert_eq!(
            m,
            "t.toml: control.kind = \"pid\": must be one of \"none\", \"open-loop\", \"closed-loop\""
        );
        says(
            CLOSED,
            &["control.kind=closed_loop"],
            ErrorKind::OutOfRange,
            &["(did you mean \"closed-loop\"?)"],
        );
        says(CLOSED, &["control.kind=7"], ErrorKind::OutOfRange, &["control.kind = \"7\""]);
        let text = CLOSED.replace("kind = \"closed-loop\"", "kind = 7");
        says(&text, &[], ErrorKind::WrongType, &["`control.kind` = 7"]);
    }

    #[test]
    fn bad_name_initial_kind_and_stationary_window() {
        for name in ["", "../etc", "a b", ".hidden", "ü"] {
            let text = CLOSED.replace("name = \"closed-loop\"", &format!("name = {name:?}"));
            says(&text, &[], ErrorKind::OutOfRange, &["name = ", "A-Z a-z 0-9 . _ -"]);
        }
        assert_eq!(ok(CLOSED, &["name=run_2.v-1"]).name, "run_2.v-1");
        says(
            CLOSED,
            &["initial.kind=random"],
            ErrorKind::OutOfRange,
            &["initial.kind = \"random\"", "\"uniform\""],
        );
        let m = says(CLOSED, &["analysis.stationary_from=250"], ErrorKind::OutOfRange, &[]);
        assert_eq!(
            m,
            "t.toml: analysis.stationary_from = 250.0: must be >= 0 and < time.horizon = 250"
        );
        says(CLOSED, &["analysis.stationary_from=-1"], ErrorKind::OutOfRange, &["-1"]);
        assert_eq!(ok(CLOSED, &["analysis.stationary_from=0"]).stationary_from, 0.0);
        assert_eq!(ok(CLOSED, &["initial.speed=-3"]).initial_speed, Some(-3.0));
    }

    /// The `--set`s that end an error message (`; add --set a=1 --set b=2`).
    fn the_fix(m: &str) -> Vec<String> {
        let (_, fix) = m.rsplit_once("; add ").unwrap_or_else(|| panic!("no fix in {m}"));
        fix.split("--set ").map(str::trim).filter(|s| !s.is_empty()).map(String::from).collect()
    }

    #[test]
    fn an_override_that_invalidates_a_key_of_the_file_says_the_fix() {
        let cases: [(&[&str], &str); 5] = [
            (
                &["time.horizon=5"],
                "t.toml: analysis.stationary_from = 100.0: must be >= 0 and < time.horizon = 5; \
                 add --set analysis.stationary_from=2",
            ),
            (
                &["time.horizon=0.05"],
                "t.toml: time.record_every = 0.1: must be a divisor of time.horizon = 0.05 (in \
                 steps of 0.001); add --set time.record_every=0.05 --set \
                 analysis.stationary_from=0.02",
            ),
            (
                &["time.horizon=0.15"],
                "t.toml: time.record_every = 0.1: must be a divisor of time.horizon = 0.15 (in \
                 steps of 0.001); add --set time.record_every=0.075 --set \
                 analysis.stationary_from=0.06",
            ),
            (
                &["time.dt=0.2"],
                "t.toml: time.record_every = 0.1: must be >= time.dt; add --set \
                 time.record_every=0.2",
            ),
            (
                &["time.dt=0.003"],
                "t.toml: time.horizon = 250: must be a whole number (1 to 2^32 - 1) of steps of \
                 time.dt = 0.003; add --set time.horizon=249.999 --set time.record_every=0.003",
            ),
        ];
        for (sets, want) in cases {
            let m = fails(CLOSED, sets).1;
            assert_eq!(m, want);
            // The fix is exact: with it the scenario loads.
            let mut fixed: Vec<String> = strings(sets);
            fixed.extend(the_fix(&m));
            parse(CLOSED, "t.toml", &fixed).unwrap_or_else(|e| panic!("{sets:?} + fix: {e}"));
        }
        // The defaults' window moves with the horizon; no error, no fix.
        let s = ok(&without(CLOSED, "analysis", ""), &["time.horizon=5"]);
        assert_eq!(s.stationary_from, 2.0);
        // A typed value that is wrong gets no fix (the range says it all), nor does a file that
        // is wrong by itself.
        for sets in [
            &["time.horizon=5", "analysis.stationary_from=5"][..],
            &["time.record_every=0.3"][..],
            &["time.horizon=1.0005"][..],
        ] {
            assert!(!fails(CLOSED, sets).1.contains("; add"), "{sets:?}");
        }
        let text = CLOSED.replace("stationary_from = 100.0", "stationary_from = 300.0");
        assert!(!fails(&text, &[]).1.contains("; add"));
    }

    #[test]
    fn malformed_set() {
        let cases = [
            ("model.alpha", "no `=`"),
            ("alpha=1", "`alpha` is not a table.key, did you mean `model.alpha`?"),
            ("=1", "the key is empty"),
            ("model.=1", "empty table or key"),
            (".alpha=1", "empty table or key"),
            ("model.alpha=", "the value is empty"),
            ("model.alpah=1", "unknown key `model.alpah` (did you mean `model.alpha`?)"),
            ("road.vehicles.x=1", "unknown key `road.vehicles.x`"),
            ("plot.width=1", "unknown key `plot.width`"),
        ];
        for (set, why) in cases {
            let (e, m) = fails(CLOSED, &[set]);
            assert_eq!(e.kind(), ErrorKind::BadSet, "{m}");
            assert!(m.starts_with(&format!("t.toml: --set `{set}`: ")), "{m}");
            assert!(m.contains(why), "{m:?} lacks {why:?}");
        }
        let text = edit(CLOSED, |t| {
            t.insert("model".into(), Value::Integer(1));
        });
        says(
            &text,
            &["model.alpha=1"],
            ErrorKind::BadSet,
            &["`model` in the scenario is not a table"],
        );
    }

    #[test]
    fn not_utf8() {
        let e = parse_bytes(b"name = \"caf\xe9\"\n", "t.toml", &[]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::NotUtf8);
        assert_eq!(e.to_string(), "t.toml: not UTF-8 text (invalid byte at 11)");
        let dir = std::env::temp_dir().join(format!("phcf-scenario-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("latin1.toml");
        std::fs::write(&path, b"\xff\xfe").unwrap();
        let m = load(&path, &[]).unwrap_err().to_string();
        assert_eq!(m, format!("{}: not UTF-8 text (invalid byte at 0)", path.display()));
        let e = load(&dir.join("absent.toml"), &[]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Read);
        assert!(e.to_string().contains("absent.toml: cannot read the file: "), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
        // A byte-order mark is not an error.
        ok(&format!("\u{feff}{CLOSED}"), &[]);
    }

    #[test]
    fn not_toml() {
        let m = says("name = \"x\"\n[road\nvehicles = 3", &[], ErrorKind::NotToml, &[]);
        assert!(m.starts_with("t.toml: not a TOML file: line 2, column "), "{m}");
        says("{\"name\": 1}", &[], ErrorKind::NotToml, &["not a TOML file: line 1"]);
        says("a = 1\na = 2\n", &[], ErrorKind::NotToml, &["line 2", "duplicate"]);
        let deep = format!("a = {}", "[".repeat(100_000));
        says(&deep, &[], ErrorKind::NotToml, &["not a TOML file"]);
    }

    #[test]
    fn messages_stay_on_one_line() {
        let text = CLOSED.replace("[road]", "[road]\n\"bad\\nkey\" = 1");
        let m = says(&text, &[], ErrorKind::Unknown, &["bad\\nkey"]);
        assert!(!m.contains('\n'));
        let e = parse(CLOSED, "dir\nname.toml", &strings(&["name=\"a\\nb\""])).unwrap_err();
        assert_eq!(
            e.to_string(),
            "dir\\nname.toml: name = \"a\\nb\": must be a string of 1 to 255 characters A-Z a-z 0-9 . _ - (not starting with .)"
        );
    }

    #[test]
    fn overrides_apply_in_order() {
        let s = ok(CLOSED, &["model.alpha=0.7", "ensemble.replicas=5", "model.alpha=0.9"]);
        assert_eq!((s.model.alpha(), s.replicas), (0.9, 5));
        let sets = ["control.kind=open-loop", "control.gamma=0.1", "control.speed=2.05"];
        let s = ok(NONE, &sets);
        assert_eq!(s.model.control(), Control::open_loop(0.1, 2.05).unwrap());
        assert_eq!(
            ok(NONE, &["control.kind=\"open-loop\"", "control.gamma=1", "control.speed=1"])
                .model
                .gamma(),
            1.0
        );
        assert_eq!(ok(CLOSED, &["name=2024"]).name, "2024");
        assert_eq!(ok(CLOSED, &[" name = foo "]).name, "foo");
        // An override may add a table the file lacks.
        let s = ok(&without(CLOSED, "analysis", ""), &["analysis.stationary_from=20"]);
        assert_eq!(s.stationary_from, 20.0);
        // The CLI's path: overrides on a table, then validation.
        let mut table: Table = CLOSED.parse().unwrap();
        apply_override(&mut table, "ensemble.replicas=3").unwrap();
        apply_override(&mut table, "ensemble.seed=9").unwrap();
        let s = from_table(table, "t.toml").unwrap();
        assert_eq!((s.replicas, s.seed), (3, 9));
        let e = apply_override(&mut Table::new(), "x").unwrap_err();
        assert_eq!(
            e.to_string(),
            "--set `x`: no `=`; expected --set table.key=value (or name=value)"
        );
        assert_eq!(e.in_file("f.toml").to_string().split(": ").next(), Some("f.toml"));
    }

    #[test]
    fn the_resolved_scenario_reloads_to_the_same_scenario() {
        let variants = [
            ok(CLOSED, &[]),
            ok(OPEN, &["initial.speed=1.5", "model.alpha=0.25"]),
            ok(NONE, &["time.horizon=500", "ensemble.seed=7"]),
            ok(&without(CLOSED, "analysis", ""), &["road.length=141", "time.horizon=0.3"]),
            ok(CLOSED, &BARRIER),
            ok(
                CLOSED,
                &[
                    "control.function=saturated",
                    "control.max_speed=3",
                    "initial.mode=3",
                    "initial.amplitude=0.2",
                ],
            ),
            ok(&closed_with(&BANDO).0, &closed_with(&BANDO).1),
            ok(OPEN, &["analysis.collision_gap=2"]),
        ];
        for s in variants {
            let again = parse(&s.resolved, "resolved", &[]).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(again, s);
        }
        let s = ok(NONE, &["time.horizon=500"]);
        assert_eq!(s.stationary_from, 100.0, "an explicit stationary_from is kept");
    }

    // Property tests: the loader never panics, every rejection is an error value on one line,
    // and every accepted scenario is consistent and reloads from its resolved TOML.

    fn key_name() -> impl Strategy<Value = String> {
        let known: Vec<String> = SPECS
            .iter()
            .map(|s| s.key.to_string())
            .chain(TABLES.iter().map(|(t, _)| t.to_string()))
            .collect();
        prop_oneof![4 => prop::sample::select(known), 1 => "[a-z_.]{0,8}", 1 => any::<String>()]
    }

    fn scalar() -> impl Strategy<Value = Value> {
        let floats = vec![
            0.0,
            -0.0,
            0.001,
            0.1,
            0.3,
            1.0,
            2.05,
            141.0,
            250.0,
            1e300,
            -1e-300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let words = vec![
            "none",
            "open-loop",
            "closed-loop",
            "uniform",
            "x",
            "",
            "quadratic",
            "log-barrier",
            "linear",
            "bando",
            "saturated",
            "euler-maruyama",
        ];
        prop_oneof![
            any::<i64>().prop_map(Value::Integer),
            (-3i64..30).prop_map(Value::Integer),
            any::<f64>().prop_map(Value::Float),
            prop::sample::select(floats).prop_map(Value::Float),
            any::<bool>().prop_map(Value::Boolean),
            prop::sample::select(words).prop_map(|s| Value::String(s.to_string())),
            any::<String>().prop_map(Value::String),
        ]
    }

    fn value() -> impl Strategy<Value = Value> {
        scalar().prop_recursive(3, 24, 4, |inner| {
            prop_oneof![
                prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
                prop::collection::btree_map(key_name(), inner, 0..4)
                    .prop_map(|m| Value::Table(m.into_iter().collect())),
            ]
        })
    }

    /// Checks the outcome of one parse: an error on one line, or a consistent scenario.
    fn check(outcome: Result<Scenario, ScenarioError>) -> Result<(), TestCaseError> {
        match outcome {
            Err(e) => {
                let m = e.to_string();
                prop_assert!(!m.contains('\n') && !m.contains('\r'), "{}", m);
            }
            Ok(s) => {
                prop_assert!(s.replicas >= 1);
                prop_assert!(s.stationary_from >= 0.0 && s.stationary_from < s.grid.horizon());
                prop_assert!(s.grid.records() * OBSERVABLES.len() <= MAX_RECORD_ROWS);
                let again = parse(&s.resolved, "resolved", &[]);
                prop_assert_eq!(again.as_ref().ok(), Some(&s), "{:?}", again);
            }
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        #[test]
        fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
            check(parse_bytes(&bytes, "fuzz", &[]))?;
        }

        #[test]
        fn damaged_files_never_panic(at in 0usize..2000, junk in any::<String>(), cut in any::<bool>()) {
            let mut text = CLOSED.to_string();
            let at = (0..=at.min(text.len())).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
            if cut { text.truncate(at) } else { text.insert_str(at, &junk) }
            check(parse(&text, "fuzz", &[]))?;
        }

        #[test]
        fn arbitrary_documents_never_panic(doc in prop::collection::btree_map(key_name(), value(), 0..8)) {
            let table: Table = doc.into_iter().collect();
            if let Ok(text) = toml::to_string(&table) {
                check(parse(&text, "fuzz", &[]))?;
            }
            check(from_table(table, "fuzz"))?;
        }

        #[test]
        fn mutated_scenarios_never_panic(
            base in prop::sample::select(vec![CLOSED, OPEN, NONE]),
            edits in prop::collection::vec(
                (prop::sample::select(vec!["", "road", "model", "control", "initial", "time",
                    "ensemble", "analysis"]), key_name(), prop::option::of(value())),
                1..5,
            ),
        ) {
            let mut table: Table = base.parse().unwrap();
            for (t, k, v) in edits {
                let target = if t.is_empty() { Some(&mut table) } else {
                    table.get_mut(t).and_then(Value::as_table_mut)
                };
                if let Some(target) = target {
                    match v {
                        Some(v) => { target.insert(k, v); }
                        None => { target.remove(&k); }
                    }
                }
            }
            if let Ok(text) = toml::to_string(&table) {
                check(parse(&text, "fuzz", &[]))?;
            }
        }

        #[test]
        fn arbitrary_sets_never_panic(
            sets in prop::collection::vec(prop_oneof![
                any::<String>(),
                "(name|[a-z]{1,8}\\.[a-z_]{1,14})=[ -~]{0,12}",
                (prop::sample::select(SPECS.iter().map(|s| full(s.table, s.key)).collect::<Vec<_>>()),
                    scalar()).prop_map(|(k, v)| format!("{k}={}", show(&v))),
            ], 0..5),
        ) {
            check(parse(CLOSED, "fuzz", &sets))?;
        }
    }
}
