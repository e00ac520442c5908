//! `[time]`: the grid (δt, the horizon and the record interval, checked by [`TimeGrid::new`],
//! with the fix an error suggests when an override moved a key of the file) and the
//! integrator. The rules between keys: at most [`MAX_RECORD_ROWS`] rows of record times ×
//! observables, `"exact"` only for a linear model ([`Integrator::check`]) and only with the
//! Gaussian noise ([`Noise::check`]).

use std::collections::BTreeSet;

use phcf_core::{Integrator, Model, Noise, OBSERVABLES, TimeGrid};
use toml::Value;

use crate::error::{ErrorKind, ScenarioError};
use crate::fixes;
use crate::keys;
use crate::read::Doc;
use crate::render::{fmt_time, show};

/// The most rows of record times × observables a run may produce (10^7).
pub const MAX_RECORD_ROWS: usize = 10_000_000;

/// δt, the horizon and the record interval as given.
pub(super) fn times(doc: &Doc) -> Result<(f64, f64, f64), ScenarioError> {
    let dt = doc.req_real("time", "dt")?;
    let horizon = doc.req_real("time", "horizon")?;
    let record_every = doc.req_real("time", "record_every")?;
    Ok((dt, horizon, record_every))
}

/// The time grid; `file_window` is the file's `analysis.stationary_from`, for the fix.
pub(super) fn grid(
    (dt, horizon, record_every): (f64, f64, f64),
    typed: &BTreeSet<String>,
    file_window: Option<f64>,
) -> Result<TimeGrid, ScenarioError> {
    let grid = TimeGrid::new(dt, horizon, record_every).map_err(|e| {
        let fix = fixes::grid(e.key(), typed, (dt, horizon, record_every), file_window);
        fixes::attach(ScenarioError::from_param(e), fix)
    })?;
    record_rows(&grid, record_every)?;
    Ok(grid)
}

/// At most [`MAX_RECORD_ROWS`] rows of record times × observables; else the smallest record
/// interval that fits.
fn record_rows(grid: &TimeGrid, record_every: f64) -> Result<(), ScenarioError> {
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
    let param = keys::the("time", "record_every").param();
    Err(ScenarioError::range(ErrorKind::OutOfRange, &param, fmt_time(record_every), allowed))
}

/// The integrator of `time.scheme` (default the paper's Euler–Maruyama scheme), if it fits the
/// model.
pub(super) fn integrator(doc: &Doc, model: &Model) -> Result<Integrator, ScenarioError> {
    let scheme = match doc.string("time", "scheme")? {
        None => Integrator::default(),
        Some(name) => Integrator::ALL.into_iter().find(|i| i.name() == name).ok_or_else(|| {
            let shown = show(&Value::String(name.to_string()));
            let names: Vec<String> =
                Integrator::ALL.iter().map(|i| format!("{:?}", i.name())).collect();
            let param = keys::the("time", "scheme").param();
            ScenarioError::range(
                ErrorKind::OutOfRange,
                &param,
                shown,
                format!("one of {}", names.join(", ")),
            )
        })?,
    };
    scheme.check(model).map_err(ScenarioError::from_param)?;
    Ok(scheme)
}

/// The law of the increments of `time.noise` (default Gaussian), if it fits the integrator.
pub(super) fn noise(doc: &Doc, scheme: Integrator) -> Result<Noise, ScenarioError> {
    let noise = match doc.string("time", "noise")? {
        None => Noise::default(),
        Some(name) => Noise::ALL.into_iter().find(|n| n.name() == name).ok_or_else(|| {
            let shown = show(&Value::String(name.to_string()));
            let key = keys::the("time", "noise");
            ScenarioError::range(ErrorKind::OutOfRange, &key.param(), shown, key.range())
        })?,
    };
    noise.check(scheme).map_err(ScenarioError::from_param)?;
    Ok(noise)
}
