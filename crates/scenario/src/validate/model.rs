//! `[model]`: α, β, σ and the potential, assembled with `[road]` and `[control]` into the model.
//! The rule between keys: the log barrier's contact distance d < L/N (checked by
//! [`Model::with_potential`], which names L/N's value).

use phcf_core::{Model, Potential};

use super::{control, road};
use crate::error::ScenarioError;
use crate::read::Doc;

/// The model: N and L, α, β and σ, the control, then the potential.
pub(super) fn model(doc: &Doc) -> Result<Model, ScenarioError> {
    let (vehicles, length) = road::road(doc)?;
    let alpha = doc.req_real("model", "alpha")?;
    let beta = doc.req_real("model", "beta")?;
    let sigma = doc.req_real("model", "sigma")?;
    let control = control::control(doc)?;
    let vehicles = road::vehicles(vehicles)?;
    Model::new(vehicles, length, alpha, beta, sigma, control)
        .map_err(ScenarioError::from_param)?
        .with_potential(potential(doc)?)
        .map_err(ScenarioError::from_param)
}

/// The potential of `[model]` (the kind's keys are checked by [`crate::kinds::check_kind`]).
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
