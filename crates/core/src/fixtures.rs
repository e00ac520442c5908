//! What the unit tests of several modules share: the seed's models of Figs. 1–3 (the shipped
//! scenarios `uncontrolled`, `open-loop` and `closed-loop`: N = 20, L = 141, so h* = 7.05),
//! the gap of the slow references' positions on the real line, and the ulp measure of the
//! vectorised functions' accuracy tests.

use crate::params::{Control, Model};

/// The uncontrolled model of the seed's Fig. 1 (α = 1, β = 1, σ = 1, γ = 0).
pub(crate) fn fig1() -> Model {
    Model::new(20, 141.0, 1.0, 1.0, 1.0, Control::None).unwrap()
}

/// The open loop of the seed's Fig. 2 (α = 0.5, β = 1, σ = 1, γ = 0.1, x = 2.05).
pub(crate) fn fig2() -> Model {
    Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::open_loop(0.1, 2.05).unwrap()).unwrap()
}

/// The closed loop of the seed's Fig. 3 (α = 0.5, β = 1, σ = 1, γ = T = 1, ℓ = 5).
pub(crate) fn fig3() -> Model {
    Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0).unwrap()).unwrap()
}

/// The relative error of `got` against `want` in units of f64::EPSILON (∞ where `want` is 0
/// and `got` is not).
pub(crate) fn ulps(got: f64, want: f64) -> f64 {
    if want == 0.0 {
        return if got == 0.0 { 0.0 } else { f64::INFINITY };
    }
    ((got - want) / want).abs() / f64::EPSILON
}

/// The gap of vehicle n of the positions `q` on the real line around a ring of length
/// `length`: q_{n+1} − q_n, and for the last vehicle the +L wrap L + q_0 − q_{N−1} (the slow
/// references of the integrators' tests).
pub(crate) fn line_gap(q: &[f64], length: f64, n: usize) -> f64 {
    if n + 1 < q.len() { q[n + 1] - q[n] } else { length + q[0] - q[n] }
}
