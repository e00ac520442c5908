//! What the unit tests of several modules share: the seed's Fig. 3 model, on its ring of 20 or
//! on a ring of any size at the same gap.

use phcf_core::{Control, Model};

/// The closed loop of the seed's Fig. 3 (α = 0.5, β = 1, σ = 1, γ = T = 1, ℓ = 5) on its ring
/// of N = 20, L = 141 (the shipped `closed-loop` scenario).
pub(crate) fn fig3() -> Model {
    Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0).unwrap()).unwrap()
}

/// Fig. 3's closed loop on a ring of `n` at its gap h* = 7.05 (L = 7.05 n).
pub(crate) fn fig3_ring(n: usize) -> Model {
    let c = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    Model::new(n, 7.05 * n as f64, 0.5, 1.0, 1.0, c).unwrap()
}
