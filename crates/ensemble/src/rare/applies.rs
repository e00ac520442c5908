//! Whether a rare-event problem applies to a model (`phcf rare`'s bad input): a scheme with
//! steps to watch, Gaussian increments, noise, one control and one σ; and whether an event can
//! happen from the initial state.

use super::event::{Event, Watch};
use crate::error::EnsembleError;
use phcf_core::{Fleet, Integrator, Model, Noise, Potential, State};

fn invalid(message: impl Into<String>) -> EnsembleError {
    EnsembleError::Invalid(message.into())
}

/// Whether the AMS of `phcf rare` applies to `model` under `integrator` and `noise` (and a
/// `fleet`): the message of the first rule broken.
///
/// # Errors
/// [`EnsembleError::Invalid`] naming the key.
pub fn applies(
    model: &Model,
    integrator: Integrator,
    noise: Noise,
    fleet: Option<&Fleet>,
) -> Result<(), EnsembleError> {
    if integrator == Integrator::Exact {
        return Err(invalid(
            "time.scheme = \"exact\": phcf rare watches the event at every step of a scheme, \
             and the exact sampler has none between record times; use --set \
             time.scheme=euler-maruyama or baoab",
        ));
    }
    if fleet.is_some_and(|f| !f.is_homogeneous()) {
        return Err(invalid(
            "fleet: phcf rare runs a homogeneous ring only (its paths and its theory assume one \
             control and one σ); a mixed [[fleet]] is not supported yet",
        ));
    }
    if !noise.is_gaussian() {
        return Err(invalid(format!(
            "time.noise = \"{}\": phcf rare needs \"gaussian\" (bounded discrete increments bias \
             first passages and tails, which the weak order does not cover)",
            noise.name()
        )));
    }
    if model.sigma() <= 0.0 {
        return Err(invalid(
            "model.sigma (σ) = 0: phcf rare needs noise (σ > 0); the path is deterministic",
        ));
    }
    Ok(())
}

impl Event {
    /// Whether the event can happen on `model` and has not happened at the `initial` state.
    ///
    /// # Errors
    /// [`EnsembleError::Invalid`] naming the event.
    pub fn applies(&self, model: &Model, initial: &State) -> Result<(), EnsembleError> {
        if let (Watch::MinGap, Potential::LogBarrier { contact, .. }) =
            (self.watch, model.potential())
            && self.x <= contact
        {
            return Err(invalid(format!(
                "--event {}: the log barrier keeps every gap > d = {contact} (model.contact); x \
                 must be > {contact}",
                self.name()
            )));
        }
        if let (Watch::SpeedVariance, true) = (self.watch, self.x <= 0.0) {
            return Err(invalid(format!(
                "--event {}: the speed variance is >= 0; x must be > 0",
                self.name()
            )));
        }

        let x0 = self.observable(initial);
        if self.coordinate(initial) > self.target() {
            return Err(invalid(format!(
                "--event {}: already reached at t = 0 ({} = {x0}); x must be {} {x0}",
                self.name(),
                self.name().split(['<', '>']).next().unwrap_or_default(),
                if self.below { "<=" } else { ">=" }
            )));
        }
        Ok(())
    }
}
