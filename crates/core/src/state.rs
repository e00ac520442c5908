//! The state of one replica, as structure of arrays.

use crate::error::{ParamError, check};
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
