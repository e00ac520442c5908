//! The start of a mixed fleet: its uniform-speed equilibrium, and the perturbed start around
//! it (scenario `initial.kind = "uniform"`, `initial.mode`, `initial.amplitude`).
//!
//! PLACEHOLDER (issue 24): [`equilibrium`] stands in for the equilibrium solver of
//! `crates/core/src/equilibrium.rs` (branch w3-fleettheory), which solves
//! γ_n (u_n(h_n) − v*) + U'(h_n) − U'(h_{n−1}) = 0 with Σ h_n = L. Until it lands, the gaps are
//! equal (h_n = L/N) and v* is the one speed those gaps allow: summing the equations over n the
//! potential's terms telescope, Σ γ_n (u_n(h_n) − v*) = 0, so v* = Σ γ_n u_n(L/N) / Σ γ_n
//! (the initial speed of a fleet without control, as for the homogeneous ring). Swap the body
//! of [`equilibrium`] for a call of the solver when merging.

use crate::error::{ParamError, check};
use crate::fleet::Fleet;
use crate::params::{Control, Model};
use crate::state::State;

/// The equilibrium (gaps h_n, speed v*) of `fleet` on the ring of `model` (see the module
/// documentation: a placeholder with equal gaps).
///
/// # Errors
/// None yet (the solver's: no equilibrium, or a gap at a contact distance).
pub fn equilibrium(model: &Model, fleet: &Fleet) -> Result<(Vec<f64>, f64), ParamError> {
    let h = model.mean_gap();
    let speed = |c: Control| match c {
        Control::None => 0.0,
        Control::OpenLoop { speed, .. } => speed,
        Control::ClosedLoop { time_gap, vehicle_length, .. } => (h - vehicle_length) / time_gap,
        Control::Feedback { function, .. } => function.value(h),
    };
    let (mut weighted, mut total) = (0.0, 0.0);
    for v in fleet.vehicles() {
        weighted += v.control.gamma() * speed(v.control);
        total += v.control.gamma();
    }
    let v = if total > 0.0 { weighted / total } else { 0.0 };
    Ok((vec![h; fleet.len()], v))
}

impl State {
    /// The start of a mixed fleet: its [`equilibrium`] gaps, every speed at `speed` (finite)
    /// or at the equilibrium speed v* when `None`; with `perturbation` (mode j, amplitude a)
    /// the gaps h_n + a cos(2πj(n−1)/N), as [`State::perturbed`] does to the uniform flow.
    ///
    /// # Errors
    /// A speed that is not finite, a mode outside 1..N − 1, an amplitude that is not finite,
    /// or the equilibrium's.
    pub fn fleet_start(
        model: &Model,
        fleet: &Fleet,
        speed: Option<f64>,
        perturbation: Option<(usize, f64)>,
    ) -> Result<Self, ParamError> {
        let (gaps, v) = equilibrium(model, fleet)?;
        let p0 = match speed {
            Some(s) => check("initial.speed", s, "a real number", |_| true)?,
            None => v,
        };
        // The perturbation of the uniform flow, added to the equilibrium's gaps.
        let shape = match perturbation {
            Some((mode, a)) => State::perturbed(model, Some(0.0), mode, a)?,
            None => State::uniform(model, Some(0.0))?,
        };
        let h = model.mean_gap();
        let gaps = gaps.iter().zip(&shape.gaps).map(|(g, s)| g + (s - h)).collect();
        Ok(State { gaps, speeds: vec![p0; fleet.len()], lead: 0.0 })
    }
}
