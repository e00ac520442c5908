//! `[initial]`: the kind (only "uniform"), the speed and the perturbed start. The rules between
//! keys: `initial.mode` and `initial.amplitude` both or neither, j ≤ N − 1, and under a log
//! barrier every initial gap above the contact distance d.

use phcf_core::{Model, Potential, State};
use toml::Value;

use crate::error::{ErrorKind, ScenarioError};
use crate::keys;
use crate::read::Doc;
use crate::render::{fmt_float, fmt_time, show};

/// The Fourier mode j and amplitude a of a perturbed start.
type Perturbation = (usize, f64);

/// The initial speed (`None`: the uniform-flow speed) and the perturbation, if any.
pub(super) fn initial(
    doc: &Doc,
    model: &Model,
) -> Result<(Option<f64>, Option<Perturbation>), ScenarioError> {
    let kind = doc.string("initial", "kind")?.unwrap_or("uniform");
    if kind != "uniform" {
        let shown = show(&Value::String(kind.to_string()));
        let key = keys::the("initial", "kind");
        let allowed = format!("{} (the only initial condition)", key.values());
        return Err(ScenarioError::range(ErrorKind::OutOfRange, &key.param(), shown, allowed));
    }
    let speed = match doc.real("initial", "speed")? {
        Some(s) => Some(super::real_in_range("initial", "speed", s)?),
        None => None,
    };
    let perturbation = perturbation(doc, model, speed)?;
    Ok((speed, perturbation))
}

/// The perturbed start of `initial.mode` and `initial.amplitude` (both or neither), checked by
/// [`State::perturbed`].
fn perturbation(
    doc: &Doc,
    model: &Model,
    speed: Option<f64>,
) -> Result<Option<Perturbation>, ScenarioError> {
    let mode = doc.int("initial", "mode")?;
    let amplitude = doc.real("initial", "amplitude")?;
    let (mode, amplitude) = match (mode, amplitude) {
        (None, None) => return Ok(None),
        (Some(_), None) => return Err(doc.missing("initial", "amplitude")),
        (None, Some(_)) => return Err(doc.missing("initial", "mode")),
        (Some(j), Some(a)) => (j, a),
    };
    let last = model.vehicles() as i64 - 1;
    let j = super::int_in_range("initial", "mode", mode, Some(last))? as usize;
    let state = State::perturbed(model, speed, j, amplitude).map_err(ScenarioError::from_param)?;
    gaps_above_contact(model, &state, amplitude)?;
    Ok(Some((j, amplitude)))
}

/// Under a log barrier every initial gap must exceed the contact distance d.
fn gaps_above_contact(model: &Model, state: &State, amplitude: f64) -> Result<(), ScenarioError> {
    let Potential::LogBarrier { contact, .. } = model.potential() else { return Ok(()) };
    let smallest = state.gaps().iter().copied().fold(f64::INFINITY, f64::min);
    if smallest > contact {
        return Ok(());
    }
    let allowed = format!(
        "small enough that every initial gap is > {} = {} (the smallest is {})",
        keys::the("model", "contact").param(),
        fmt_time(contact),
        fmt_time(smallest)
    );
    let param = keys::the("initial", "amplitude").param();
    Err(ScenarioError::range(ErrorKind::OutOfRange, &param, fmt_float(amplitude), allowed))
}
