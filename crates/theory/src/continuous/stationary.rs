//! The limit law of the continuous-time model (seed, section 3).

use super::stability::stability;
use crate::lyapunov::continuous_lyapunov;
use crate::modes::{drift, noise};
use crate::parallel::map_modes;
use crate::stationary::Stationary;
use phcf_core::Model;

/// The stationary moments of the continuous-time model (seed, section 3): p̄ is an OU process
/// dp̄ = (c0 + c_gap L/N − γp̄)dt + (σ/N)ΣdW_n with limit N((c0 + c_gap L/N)/γ, σ²/(2γN)) when
/// γ > 0; each deviation mode j ≥ 1 has the stationary covariance B_j P + P B_j* + Q = 0,
/// Q = diag(0, σ²), when [`stability`] says `stable`.
pub fn stationary(model: &Model) -> Stationary {
    let n = model.vehicles();
    let d = model.drift();
    let mean = (d.gamma > 0.0).then(|| {
        let s2 = model.sigma() * model.sigma();
        ((d.c0 + d.c_gap * model.mean_gap()) / d.gamma, s2 / (2.0 * d.gamma * n as f64))
    });
    let q = noise(model);
    let modes = if stability(model).stable {
        map_modes(n - 1, |i| continuous_lyapunov(&drift(model, i + 1), &q)).into_iter().collect()
    } else {
        None
    };
    Stationary::assemble(model, mean, modes)
}
