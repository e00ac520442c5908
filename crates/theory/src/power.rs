//! The power balance of the Hamiltonian in continuous time (Itô's formula for H): [`balance`]
//! of the moments at one time, its terms in [`Balance`].

use crate::modes::wave;
use crate::moments::Moments;
use phcf_core::Model;

/// The terms of dE\[H\]/dt, H = ½|p|² + ½α²|Δq|² (the total, not per vehicle; divide by N for
/// the observable `energy`).
///
/// The model (Eq. (ModMicro) with U(x) = (αx)²/2) is dΔq = Ap dt and
/// dp = [γ(u − p) − βAᵀAp − α²AᵀΔq] dt + σ dW, where γu = c0 + c_gap Δq ([`Drift`]: open loop
/// u ≡ x, closed loop u_n = (Δq_n − ℓ)/T, uncontrolled γ = 0). Itô's formula for H, whose
/// Hessian in p is the identity, gives
///
/// ```text
/// dH = α² Δq·dΔq + p·dp + ½σ²N dt
///    = [−β|Ap|² − γ|p|² + γ p·u + Nσ²/2] dt + σ p·dW,
/// ```
///
/// because the potential terms cancel, α²Δq·Ap − α²p·AᵀΔq = 0 (the skew symmetry of J in
/// Eq. (PHS)). The martingale term has mean 0, so
///
/// ```text
/// dE[H]/dt = −β E|Ap|² − γ E|p|² + γ E[p·u] + Nσ²/2
///          = −E[∇Hᵀ R ∇H]  +  E[∇Hᵀ U]  +  ½ tr(ΣᵀΣ)
///            (dissipation)    (port)       (noise)
/// ```
///
/// and the relaxation and the port together are −γ E[Σ p_n (p_n − u_n)]. In Fourier modes
/// (Parseval; the modes are uncorrelated and the deviation modes have mean 0):
///
/// ```text
/// E|Ap|²   = Σ_{j≥1} μ_j E|p̂_j|²
/// E|p|²    = N (E[p̄]² + Var p̄) + Σ_{j≥1} E|p̂_j|²
/// γE[p·u]  = c0 N E[p̄] + c_gap (L E[p̄] + Σ_{j≥1} Re E[p̂_j conj(Δq̂_j)])
/// ```
///
/// [`Drift`]: phcf_core::Drift
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Balance {
    /// −β E|Ap|², the dissipation of the speed alignment.
    pub alignment: f64,
    /// −γ E|p|², the dissipation of the relaxation.
    pub relaxation: f64,
    /// γ E[p·u] = c0 E\[Σp_n\] + c_gap E\[Σp_nΔq_n\], the work of the control port.
    pub port: f64,
    /// Nσ²/2, the power injected by the noise.
    pub noise: f64,
}

impl Balance {
    /// dE\[H\]/dt, the sum of the four terms.
    pub fn total(&self) -> f64 {
        self.alignment + self.relaxation + self.port + self.noise
    }
}

/// The right-hand side of the power balance dE\[H\]/dt at the moments of one time (continuous
/// time; see [`Balance`] for the identity).
///
/// # Panics
/// If `moments` is not for `model.vehicles()` vehicles.
pub fn balance(model: &Model, moments: &Moments) -> Balance {
    let n = model.vehicles();
    assert_eq!(moments.vehicles(), n, "moments of another ring size");
    let d = model.drift();
    let (m, v) = (moments.mean_speed, moments.mean_speed_variance);
    let mut ap2 = 0.0;
    let mut p2 = n as f64 * (m * m + v);
    let mut p_dq = model.length() * m;
    for (j, pj) in (1..n).zip(&moments.modes) {
        ap2 += wave(n, j).mu * pj[(1, 1)].re;
        p2 += pj[(1, 1)].re;
        p_dq += pj[(1, 0)].re;
    }
    let s2 = model.sigma() * model.sigma();
    Balance {
        alignment: -d.beta * ap2,
        relaxation: -d.gamma * p2,
        port: d.c0 * n as f64 * m + d.c_gap * p_dq,
        noise: 0.5 * n as f64 * s2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::continuous;
    use crate::fixtures::{fig3, models};
    use phcf_core::Control;

    #[test]
    fn balance_is_the_time_derivative_of_the_expected_energy() {
        // Uncontrolled, open loop, the seed's Fig. 3 and a stable closed loop.
        let models = [models(6)[0], models(7)[1], fig3(8), models(5)[2]];
        for m in models {
            let n = m.vehicles() as f64;
            let h = |t: f64| n * continuous::moments(&m, t, 0.4).energy(&m);
            for t in [0.3, 2.0, 6.0] {
                let dh = 1e-4;
                let fd = (h(t + dh) - h(t - dh)) / (2.0 * dh);
                let b = balance(&m, &continuous::moments(&m, t, 0.4));
                let scale = b.alignment.abs() + b.relaxation.abs() + b.port.abs() + b.noise;
                assert!((fd - b.total()).abs() < 1e-7 * scale, "{m:?} t = {t}: {fd} vs {b:?}");
            }
        }
    }

    #[test]
    fn at_the_start_only_the_deterministic_terms_and_the_noise_act() {
        // All speeds p0, all gaps L/N: E|Ap|² = 0, E|p|² = N p0², E[p·u]·γ = N p0 (c0 + c_gap L/N).
        let m = Model::new(4, 20.0, 0.5, 1.0, 2.0, Control::closed_loop(0.5, 2.0, 1.0).unwrap())
            .unwrap();
        let b = balance(&m, &continuous::moments(&m, 0.0, 3.0));
        assert_eq!(b.alignment, 0.0);
        assert_eq!(b.relaxation, -0.5 * 4.0 * 9.0);
        assert!((b.port - 4.0 * 3.0 * (-0.25 + 0.25 * 5.0)).abs() < 1e-14);
        assert_eq!(b.noise, 8.0);
    }
}
