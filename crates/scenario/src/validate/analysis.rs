//! `[analysis]`: the window of the limit estimates, the collision gap and how the theory
//! computes the scheme's transient moments (`analysis.transient`). The rules between
//! keys: 0 ≤ `analysis.stationary_from` < `time.horizon` (with the fix when an override moved
//! the horizon), and the collision gap's default from the model.

use std::collections::BTreeSet;

use phcf_core::{Model, TimeGrid, TransientMethod};
use toml::Value;

use crate::error::{ErrorKind, ScenarioError};
use crate::fixes;
use crate::keys;
use crate::read::Doc;
use crate::render::{fmt_float, fmt_time, show};

/// The default of `analysis.stationary_from`, as a fraction of the horizon (0.4).
pub const STATIONARY_FRACTION: f64 = 0.4;

/// The window's start as the scenario gives it.
pub(super) fn given_window(doc: &Doc) -> Result<Option<f64>, ScenarioError> {
    doc.real("analysis", "stationary_from")
}

/// The window's start: as given, or [`STATIONARY_FRACTION`] × horizon; 0 ≤ it < horizon.
pub(super) fn window(
    given: Option<f64>,
    grid: &TimeGrid,
    typed: &BTreeSet<String>,
) -> Result<f64, ScenarioError> {
    let end = grid.horizon();
    let from = given.unwrap_or(STATIONARY_FRACTION * end);
    if from.is_finite() && from >= 0.0 && from < end {
        return Ok(from);
    }
    let key = keys::the("analysis", "stationary_from");
    let (kind, finite, fix) = if from.is_finite() {
        (ErrorKind::OutOfRange, "", fixes::window(typed, end))
    } else {
        (ErrorKind::NotFinite, "finite, ", None)
    };
    let allowed = format!("{finite}{} = {}", key.range(), fmt_time(end));
    Err(ScenarioError::range(kind, &key.param(), fmt_float(from), allowed).with_fix(fix))
}

/// The collision gap: as given (≥ 0), or [`Model::default_collision_gap`].
pub(super) fn collision_gap(doc: &Doc, model: &Model) -> Result<f64, ScenarioError> {
    match doc.real("analysis", "collision_gap")? {
        None => Ok(model.default_collision_gap()),
        Some(g) => super::real_in_range("analysis", "collision_gap", g),
    }
}

/// How the theory computes the scheme's transient moments (`analysis.transient`, default
/// `stepwise`).
pub(super) fn transient(doc: &Doc) -> Result<TransientMethod, ScenarioError> {
    match doc.string("analysis", "transient")? {
        None => Ok(TransientMethod::default()),
        Some(name) => {
            TransientMethod::ALL.into_iter().find(|m| m.name() == name).ok_or_else(|| {
                let shown = show(&Value::String(name.to_string()));
                let key = keys::the("analysis", "transient");
                ScenarioError::range(ErrorKind::OutOfRange, &key.param(), shown, key.range())
            })
        }
    }
}
