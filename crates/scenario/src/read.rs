//! Reading: a scenario file's bytes to a TOML table, the `--set`s applied to it, and typed
//! access to its keys for validation.

use std::collections::BTreeSet;
use std::path::Path;

use toml::{Table, Value};

use crate::error::{ErrorKind, ScenarioError};
use crate::keys::{full, keys_of, what};
use crate::overrides::{self, Loaded, Overrides};
use crate::validate::{Scenario, validate};

/// Reads the scenario file at `path`, applies the `--set table.key=value` overrides in order and
/// validates it: [`load_with`] with only `--set`s, without its warnings.
pub fn load(path: &Path, sets: &[String]) -> Result<Scenario, ScenarioError> {
    load_with(path, &Overrides::sets(sets)).map(|l| l.scenario)
}

/// The bytes of a file as UTF-8 text (a leading byte-order mark is skipped later).
pub(crate) fn utf8<'b>(bytes: &'b [u8], origin: &str) -> Result<&'b str, ScenarioError> {
    std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        ScenarioError::bare(ErrorKind::NotUtf8, format!("not UTF-8 text (invalid byte at {at})"))
            .in_file(origin)
    })
}

/// [`parse`] from raw bytes: the bytes must be UTF-8 (a leading byte-order mark is skipped).
#[cfg(test)]
pub(crate) fn parse_bytes(
    bytes: &[u8],
    origin: &str,
    sets: &[String],
) -> Result<Scenario, ScenarioError> {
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

/// Reads the scenario file at `path`, applies the overrides and validates it.
pub fn load_with(path: &Path, overrides: &Overrides) -> Result<Loaded, ScenarioError> {
    let origin = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| {
        ScenarioError::bare(ErrorKind::Read, format!("cannot read the file: {e}")).in_file(&origin)
    })?;
    let text = utf8(&bytes, &origin)?;
    parse_with(text, &origin, overrides)
}

/// Parses a scenario from `text`, applies the overrides and validates it; `origin` names the
/// file in messages and warnings.
///
/// ```
/// use phcf_scenario::{Overrides, parse_with};
/// let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/closed-loop.toml")).unwrap();
/// let sets = vec!["control.kind=open-loop".to_string(), "control.speed=2.05".to_string()];
/// let loaded = parse_with(&text, "closed-loop.toml", &Overrides { sets, unsets: vec![] })?;
/// assert_eq!(loaded.scenario.model.control().kind(), "open-loop");
/// assert_eq!(
///     loaded.warnings,
///     ["closed-loop.toml: dropped the file's control.time_gap and control.vehicle_length, \
///       which control.kind = \"open-loop\" does not take (was \"closed-loop\")"]
/// );
/// assert!(!loaded.scenario.resolved.contains("time_gap"));
/// # Ok::<(), phcf_scenario::ScenarioError>(())
/// ```
pub fn parse_with(
    text: &str,
    origin: &str,
    overrides: &Overrides,
) -> Result<Loaded, ScenarioError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut table = text.parse::<Table>().map_err(|e| not_toml(text, &e).in_file(origin))?;
    let (typed, warning) =
        overrides::apply(&mut table, overrides).map_err(|e| e.in_file(origin))?;
    let warnings = warning.map(|w| format!("{origin}: {w}")).into_iter().collect();
    let scenario = validate(&mut table, &typed).map_err(|e| e.in_file(origin))?;
    Ok(Loaded { scenario, warnings })
}

/// A TOML syntax error as one line: where and what.
pub(crate) fn not_toml(text: &str, e: &toml::de::Error) -> ScenarioError {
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

/// Typed access to a structurally checked scenario table.
pub(crate) struct Doc<'a> {
    pub(crate) root: &'a Table,
}

impl<'a> Doc<'a> {
    pub(crate) fn get(&self, table: &str, key: &str) -> Option<&'a Value> {
        if table.is_empty() {
            return self.root.get(key);
        }
        self.root.get(table)?.as_table()?.get(key)
    }

    pub(crate) fn missing(&self, table: &str, key: &str) -> ScenarioError {
        let what = what(table, key);
        let message = if !table.is_empty() && self.root.get(table).is_none() {
            format!("missing table [{table}] (with {})", keys_of(table))
        } else {
            format!("missing key `{}` ({what})", full(table, key))
        };
        ScenarioError::bare(ErrorKind::Missing, message)
    }

    pub(crate) fn require<T>(
        &self,
        table: &str,
        key: &str,
        v: Option<T>,
    ) -> Result<T, ScenarioError> {
        v.ok_or_else(|| self.missing(table, key))
    }

    pub(crate) fn real(&self, table: &str, key: &str) -> Result<Option<f64>, ScenarioError> {
        match self.get(table, key) {
            None => Ok(None),
            Some(Value::Float(x)) => Ok(Some(*x)),
            Some(Value::Integer(i)) => Ok(Some(*i as f64)),
            Some(v) => Err(ScenarioError::wrong_type(&full(table, key), v, &what(table, key))),
        }
    }

    pub(crate) fn int(&self, table: &str, key: &str) -> Result<Option<i64>, ScenarioError> {
        match self.get(table, key) {
            None => Ok(None),
            Some(Value::Integer(i)) => Ok(Some(*i)),
            Some(v) => Err(ScenarioError::wrong_type(&full(table, key), v, &what(table, key))),
        }
    }

    pub(crate) fn string(&self, table: &str, key: &str) -> Result<Option<&'a str>, ScenarioError> {
        match self.get(table, key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s)),
            Some(v) => Err(ScenarioError::wrong_type(&full(table, key), v, &what(table, key))),
        }
    }

    pub(crate) fn req_real(&self, table: &str, key: &str) -> Result<f64, ScenarioError> {
        self.require(table, key, self.real(table, key)?)
    }
}
