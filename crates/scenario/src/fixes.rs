//! The exact fix that an error suggests when a `--set` makes a key of the *file* invalid:
//! `--set time.horizon=5` on a file with `stationary_from = 100` (the window), or a new
//! `time.dt` or `time.horizon` that the file's `time.record_every` (or `time.horizon`) no longer
//! fits. The error line ends with `; add --set key=value …`, values that make the scenario
//! valid; the file's values are never changed behind the user's back.

use std::collections::BTreeSet;

use phcf_core::TimeGrid;

use crate::STATIONARY_FRACTION;
use crate::error::ScenarioError;
use crate::render::{fmt_float, fmt_time};

/// A fix that would raise a key of the file by more than this factor is absurd (a horizon of
/// 10³⁰⁰ after `--set time.dt=1e300`): the error names the typed key that is out of range
/// instead.
const ABSURD: f64 = 1e3;

/// What a grid error ends with: the `--set`s that make the scenario valid, or, when those would
/// be absurd, the typed keys that are out of range for the file.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum GridFix {
    /// `; add --set …`.
    Add(String),
    /// `; the typed … is out of range …`.
    OutOfRange(String),
}

/// `e` with the end that `fix` gives it.
pub(crate) fn attach(e: ScenarioError, fix: Option<GridFix>) -> ScenarioError {
    match fix {
        Some(GridFix::Add(sets)) => e.with_fix(Some(sets)),
        Some(GridFix::OutOfRange(note)) => e.with_note(&note),
        None => e,
    }
}

/// The keys of the time grid.
const GRID: [&str; 3] = ["time.dt", "time.horizon", "time.record_every"];

/// Whether a key is typed on the command line.
fn typed_any(typed: &BTreeSet<String>, keys: &[&str]) -> bool {
    keys.iter().any(|k| typed.contains(*k))
}

/// `--set a=x --set b=y`.
fn sets(fixes: &[(&str, String)]) -> Option<String> {
    let parts: Vec<String> = fixes.iter().map(|(k, v)| format!("--set {k}={v}")).collect();
    (!parts.is_empty()).then(|| parts.join(" "))
}

/// The largest divisor of `n` that is at most `limit` (≥ 1).
fn largest_divisor_up_to(n: u64, limit: u64) -> u64 {
    let mut best = 1;
    let mut d = 1;
    while d * d <= n {
        if n.is_multiple_of(d) {
            for k in [d, n / d] {
                if k <= limit && k > best {
                    best = k;
                }
            }
        }
        d += 1;
    }
    best
}

/// A time as the user would type it, read back as the loader will read it.
fn typed_time(x: f64) -> Option<(f64, String)> {
    let text = fmt_time(x);
    text.parse().ok().map(|v| (v, text))
}

/// The fix for a time grid that failed on the key `failed`: when the failing key comes from the
/// file and another grid key was typed, the file's horizon rounded to whole steps of δt, the
/// largest record interval up to the file's that divides it, and the window if it no longer
/// fits (`window`: the file's `analysis.stationary_from`, when the file gives it). When that
/// fix would raise a key of the file more than [`ABSURD`]-fold, the typed grid keys are named
/// as out of range for the file's instead.
pub(crate) fn grid(
    failed: &str,
    typed: &BTreeSet<String>,
    (dt, horizon, record): (f64, f64, f64),
    window: Option<f64>,
) -> Option<GridFix> {
    let fix = grid_sets(failed, typed, (dt, horizon, record), window)?;
    let file = [("time.horizon", horizon), ("time.record_every", record)];
    let absurd = fix.iter().any(|(k, v)| {
        let was = file.iter().find(|(key, _)| key == k).map(|&(_, w)| w);
        was.is_some_and(|w| v.parse::<f64>().map_or(true, |v| v > ABSURD * w))
    });
    if !absurd {
        return sets(&fix).map(GridFix::Add);
    }
    let values = [("time.dt", dt), ("time.horizon", horizon), ("time.record_every", record)];
    let (mine, theirs): (Vec<_>, Vec<_>) = values.iter().partition(|(k, _)| typed.contains(*k));
    let list = |v: &[&(&str, f64)]| {
        let shown: Vec<String> =
            v.iter().map(|(k, x)| format!("{k} = {}", fmt_float(*x))).collect();
        shown.join(", ")
    };
    Some(GridFix::OutOfRange(format!(
        "; the typed {} is out of range for the file's {} (a fix of the file's keys would \
         raise them more than {ABSURD}-fold)",
        list(&mine),
        list(&theirs)
    )))
}

/// The `(key, value)` pairs of the fix of [`grid`], before the absurdity check.
fn grid_sets(
    failed: &str,
    typed: &BTreeSet<String>,
    (dt, horizon, record): (f64, f64, f64),
    window: Option<f64>,
) -> Option<Vec<(&'static str, String)>> {
    if typed.contains(failed) || failed == "time.dt" || !typed_any(typed, &GRID) {
        return None;
    }
    let mut fixes = Vec::new();
    let mut h = horizon;
    if !typed.contains("time.horizon") && TimeGrid::new(dt, horizon, dt).is_err() {
        let (v, text) = typed_time((horizon / dt).round().max(1.0) * dt)?;
        h = v;
        fixes.push(("time.horizon", text));
    }
    let steps = TimeGrid::new(dt, h, dt).ok()?.steps();
    let mut r = record;
    if !typed.contains("time.record_every") && TimeGrid::new(dt, h, record).is_err() {
        let target = (record / dt).round().clamp(1.0, steps as f64) as u64;
        let (v, text) = typed_time(largest_divisor_up_to(steps, target) as f64 * dt)?;
        r = v;
        fixes.push(("time.record_every", text));
    }
    let end = TimeGrid::new(dt, h, r).ok()?.horizon();
    if !typed.contains("analysis.stationary_from") && window.is_some_and(|w| w >= end) {
        fixes.push(("analysis.stationary_from", fmt_time(STATIONARY_FRACTION * end)));
    }
    Some(fixes)
}

/// The fix for the file's window `analysis.stationary_from` outside the horizon `end` that a
/// typed grid key made: the default window, 0.4 × horizon.
pub(crate) fn window(typed: &BTreeSet<String>, end: f64) -> Option<String> {
    if typed.contains("analysis.stationary_from") || !typed_any(typed, &GRID) {
        return None;
    }
    sets(&[("analysis.stationary_from", fmt_time(STATIONARY_FRACTION * end))])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn largest_divisors() {
        assert_eq!(largest_divisor_up_to(50, 100), 50);
        assert_eq!(largest_divisor_up_to(5000, 100), 100);
        assert_eq!(largest_divisor_up_to(5000, 99), 50);
        assert_eq!(largest_divisor_up_to(83333, 33), 1);
        assert_eq!(largest_divisor_up_to(1, 1), 1);
    }

    fn typed(keys: &[&str]) -> BTreeSet<String> {
        keys.iter().map(|k| k.to_string()).collect()
    }

    #[test]
    fn an_absurd_fix_names_the_typed_key_instead() {
        // --set time.dt=1e300 on the file's horizon 250 and record interval 0.1.
        let fix = grid("time.horizon", &typed(&["time.dt"]), (1e300, 250.0, 0.1), Some(100.0));
        assert_eq!(
            fix,
            Some(GridFix::OutOfRange(
                "; the typed time.dt = 1e300 is out of range for the file's time.horizon = \
                 250.0, time.record_every = 0.1 (a fix of the file's keys would raise them more \
                 than 1000-fold)"
                    .to_string()
            ))
        );
        // An ordinary δt still gets its exact fix.
        let fix = grid("time.horizon", &typed(&["time.dt"]), (0.003, 250.0, 0.1), None);
        assert!(matches!(fix, Some(GridFix::Add(ref s)) if s.starts_with("--set time.horizon=")));
    }
}
