//! Whether a rare-event problem applies to a model (`phcf rare`'s bad input): a scheme with
//! steps to watch, Gaussian increments, noise, one control and one σ; whether an event can
//! happen from the initial state; and the counts n, k, R and the steps K that make a problem.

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

/// n, the AMS replicas of a run when `--replicas` is not given.
pub const DEFAULT_REPLICAS: u64 = 100;

/// Whether n = `replicas`, k = `kill` and R = `runs` make a problem: 2 ≤ n < 2³², 1 ≤ k < n
/// and R ≥ 2 (for the standard error); n as a `u32`.
///
/// # Errors
/// [`EnsembleError::Invalid`] naming the flag.
pub fn counts(replicas: u64, kill: u32, runs: u32) -> Result<u32, EnsembleError> {
    let n = replicas;
    if !(2..=u64::from(u32::MAX)).contains(&n) {
        return Err(invalid(format!("--replicas {n}: n must be from 2 to 2^32 - 1")));
    }
    if kill < 1 || u64::from(kill) >= n {
        return Err(invalid(format!("--kill {kill}: k must be >= 1 and < n = --replicas {n}")));
    }
    if runs < 2 {
        return Err(invalid(format!("--runs {runs}: must be >= 2 (for the SE)")));
    }
    Ok(n as u32)
}

/// K = T/δt, the steps of a path to `time` at the step `dt`: T > 0 a whole number of steps
/// (to 10⁻⁹ relative), 1 ≤ K < 4·10⁹.
///
/// # Errors
/// [`EnsembleError::Invalid`] naming `--time`.
pub fn steps(time: f64, dt: f64) -> Result<u64, EnsembleError> {
    let steps = (time / dt).round();
    if !(time.is_finite() && time > 0.0 && (1.0..4.0e9).contains(&steps))
        || (steps * dt - time).abs() > 1e-9 * time
    {
        return Err(invalid(format!(
            "--time {time}: must be > 0 and a whole number of steps of time.dt = {dt} (< 2^32)"
        )));
    }
    Ok(steps as u64)
}
