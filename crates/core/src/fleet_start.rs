//! The start of a mixed fleet: its uniform-speed equilibrium ([`Equilibrium`]), and the
//! perturbed start around it (scenario `initial.kind = "uniform"`, `initial.mode`,
//! `initial.amplitude`).

use crate::equilibrium::Equilibrium;
use crate::error::{ParamError, check};
use crate::fleet::Fleet;
use crate::params::Model;
use crate::state::State;

impl State {
    /// The start of a mixed fleet: the gaps h_n of its [`Equilibrium`], every speed at `speed`
    /// (finite) or at the equilibrium speed v* when `None` (a fleet without any control keeps
    /// `speed`, 0 if `None`); with `perturbation` (mode j, amplitude a) the gaps
    /// h_n + a cos(2πj(n−1)/N), as [`State::perturbed`] does to the uniform flow.
    ///
    /// # Errors
    /// A speed that is not finite, a mode outside 1..N − 1, an amplitude that is not finite,
    /// or no equilibrium ([`Equilibrium::of`]).
    pub fn fleet_start(
        model: &Model,
        fleet: &Fleet,
        speed: Option<f64>,
        perturbation: Option<(usize, f64)>,
    ) -> Result<Self, ParamError> {
        let speed =
            speed.map(|s| check("initial.speed", s, "a real number", |_| true)).transpose()?;
        let eq = Equilibrium::of(model, fleet, speed)?;
        let n = model.vehicles();
        let mut gaps = eq.gaps().to_vec();
        if let Some((mode, a)) = perturbation {
            // The checks of the perturbed uniform start (mode in 1..N − 1, a finite).
            State::perturbed(model, Some(0.0), mode, a)?;
            let w = std::f64::consts::TAU * mode as f64 / n as f64;
            for (k, g) in gaps.iter_mut().enumerate() {
                *g += a * (w * k as f64).cos();
            }
        }
        let p0 = speed.unwrap_or(eq.speed());
        Ok(State { gaps, speeds: vec![p0; n], lead: 0.0 })
    }
}
