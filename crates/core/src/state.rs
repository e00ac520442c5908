//! The state of one replica, as structure of arrays.

use crate::error::{ErrorKind, ParamError, check};
use crate::params::Model;

/// The state of one replica: gaps Δq_n, speeds p_n and the position q_1 of vehicle 1.
///
/// Gaps rather than positions are the state, so the drift sees no cancellation of large
/// positions; positions are recovered as q_n = q_1 + Σ_{m<n} Δq_m.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub(crate) gaps: Vec<f64>,
    pub(crate) speeds: Vec<f64>,
    pub(crate) lead: f64,
}

impl State {
    /// The uniform initial condition of the seed (section 4): equal gaps L/N, q_1 = 0, every
    /// speed at `speed` (finite), or at the uniform-flow speed of the model when `None`.
    pub fn uniform(model: &Model, speed: Option<f64>) -> Result<Self, ParamError> {
        let p0 = match speed {
            Some(s) => check("initial.speed", s, "a real number", |_| true)?,
            None => model.uniform_speed(),
        };
        let n = model.vehicles();
        Ok(State { gaps: vec![model.mean_gap(); n], speeds: vec![p0; n], lead: 0.0 })
    }

    /// The uniform flow with the gaps perturbed in one Fourier mode over the vehicles (the
    /// scenario's `initial.mode` j and `initial.amplitude` a): Δq_n = L/N + a cos(2πj(n−1)/N)
    /// for n = 1..N, speeds as in [`State::uniform`]. For 1 ≤ j ≤ N − 1 the perturbation sums
    /// to zero, so Σ Δq_n = L (to rounding); the mode j and N − j are the same real mode.
    pub fn perturbed(
        model: &Model,
        speed: Option<f64>,
        mode: usize,
        amplitude: f64,
    ) -> Result<Self, ParamError> {
        let n = model.vehicles();
        if mode == 0 || mode >= n {
            return Err(ParamError::new(
                ErrorKind::OutOfRange,
                "initial.mode (j)",
                mode,
                format!("an integer from 1 to N - 1 = {}", n - 1),
            ));
        }
        let amplitude = check("initial.amplitude (a)", amplitude, "a real number", |_| true)?;
        let mut state = State::uniform(model, speed)?;
        let w = std::f64::consts::TAU * mode as f64 / n as f64;
        for (k, g) in state.gaps.iter_mut().enumerate() {
            *g += amplitude * (w * k as f64).cos();
        }
        Ok(state)
    }

    /// A state from its parts (e.g. a checkpoint).
    ///
    /// # Panics
    /// If `gaps` and `speeds` differ in length or have fewer than 2 vehicles.
    pub fn from_parts(gaps: Vec<f64>, speeds: Vec<f64>, lead_position: f64) -> Self {
        assert!(gaps.len() == speeds.len() && gaps.len() >= 2, "gaps and speeds of N >= 2");
        State { gaps, speeds, lead: lead_position }
    }

    /// N, the number of vehicles.
    pub fn vehicles(&self) -> usize {
        self.speeds.len()
    }
    /// The gaps Δq_n (Δq_N = L + q_1 − q_N).
    pub fn gaps(&self) -> &[f64] {
        &self.gaps
    }
    /// The speeds p_n.
    pub fn speeds(&self) -> &[f64] {
        &self.speeds
    }
    /// q_1, the position of vehicle 1 (on the real line, not wrapped).
    pub fn lead_position(&self) -> f64 {
        self.lead
    }
    /// True when every gap, speed and q_1 is finite.
    pub fn is_finite(&self) -> bool {
        self.lead.is_finite() && self.gaps.iter().chain(&self.speeds).all(|x| x.is_finite())
    }

    /// The positions q_n = q_1 + Σ_{m<n} Δq_m (not wrapped onto the ring), into `out`.
    pub fn positions_into(&self, out: &mut Vec<f64>) {
        out.clear();
        let mut q = self.lead;
        for &g in &self.gaps {
            out.push(q);
            q += g;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::fig3;

    #[test]
    fn a_perturbed_start_keeps_the_ring_length() {
        let m = fig3();
        let s = State::perturbed(&m, None, 1, 0.5).unwrap();
        assert!((s.gaps().iter().sum::<f64>() - 141.0).abs() < 1e-12);
        assert_eq!(s.gaps()[0], 7.05 + 0.5);
        assert!(s.speeds().iter().all(|&p| p == m.uniform_speed()));
        assert_eq!(State::perturbed(&m, None, 0, 0.5).unwrap_err().key(), "initial.mode");
        assert_eq!(State::perturbed(&m, None, 20, 0.5).unwrap_err().key(), "initial.mode");
        let nan = State::perturbed(&m, None, 1, f64::NAN).unwrap_err();
        assert_eq!(nan.key(), "initial.amplitude");
    }
}
