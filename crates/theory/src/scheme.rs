//! The paper's scheme mode by mode: its one-step map M_j, its noise covariance Q_j and its
//! spectrum (seed, section 4: explicit Euler-Maruyama for the speeds, then implicit Euler for
//! the positions with the new speeds).

use crate::eigen::quadratic_roots;
use crate::modes::{ModeMatrix, characteristic, mode_drift};
use crate::parallel::map_modes;
use nalgebra::Complex;
use phcf_core::Model;

pub(crate) fn check_dt(dt: f64) {
    assert!(dt > 0.0 && dt.is_finite(), "δt = {dt} must be finite and > 0");
}

/// M_j, the one-step map of mode j of the scheme
/// p⁺ = p + δt a(Δq, p) + σ√δt ξ, Δq⁺ = Δq + δt (p⁺_{n+1} − p⁺_n).
///
/// With B_j = [[0, e], [b, d]] ([`mode_drift`](crate::mode_drift); e = ω^j − 1), the mode
/// recursion is p̂⁺ = p̂ + δt(b Δq̂ + d p̂) + σ√δt ξ̂_j and Δq̂⁺ = Δq̂ + δt e p̂⁺, so
///
/// ```text
///        ⎡ 1 + δt² e b    δt e (1 + δt d) ⎤
/// M_j =  ⎣ δt b           1 + δt d        ⎦
/// ```
///
/// (not I + δt B_j: the gap update sees the new speed). det M_j = 1 + δt d = 1 − δt(βμ_j + γ).
///
/// # Panics
/// If j ≥ N or δt is not finite and > 0.
pub fn scheme_step(model: &Model, dt: f64, j: usize) -> ModeMatrix {
    check_dt(dt);
    let b = mode_drift(model, j);
    let (e, g, d) = (b[(0, 1)], b[(1, 0)], b[(1, 1)]);
    let one = Complex::new(1.0, 0.0);
    ModeMatrix::new(one + e * g * (dt * dt), e * (one + d * dt) * dt, g * dt, one + d * dt)
}

/// Q_j, the covariance of the noise of mode j in one step of the scheme: the speed noise
/// σ√δt ξ̂_j (E|ξ̂_j|² = 1) enters p̂⁺ and, through δt e p̂⁺, also Δq̂⁺, so
///
/// ```text
/// Q_j = σ²δt ⎡ δt² |e|²   δt e ⎤ ,   |e|² = μ_j.
///            ⎣ δt ē       1    ⎦
/// ```
///
/// # Panics
/// If j ≥ N or δt is not finite and > 0.
pub fn scheme_noise(model: &Model, dt: f64, j: usize) -> ModeMatrix {
    check_dt(dt);
    let e = mode_drift(model, j)[(0, 1)];
    let s2dt = model.sigma() * model.sigma() * dt;
    ModeMatrix::new(
        Complex::new(dt * dt * e.norm_sqr(), 0.0),
        e * dt,
        e.conj() * dt,
        Complex::new(1.0, 0.0),
    ) * Complex::new(s2dt, 0.0)
}

/// κ_{j,k} = (m_{j,k} − 1)/δt for the eigenvalues m_{j,k} of M_j. With K = (M_j − I)/δt,
/// tr K = −a_j − δt b_j and det K = b_j, so κ solves κ² + (a_j + δt b_j)κ + b_j = 0: the
/// continuous polynomial λ² + a_j λ + b_j of the mode with a linear coefficient shifted by δt b_j.
fn scheme_kappa(model: &Model, dt: f64, j: usize) -> [Complex<f64>; 2] {
    kappa_of(characteristic(model, j), dt)
}

/// κ of a mode from its coefficients (a_j, b_j) = `characteristic(model, j)` (see
/// `scheme_kappa`), for callers that reuse them over many δt.
pub(crate) fn kappa_of((a, b): (Complex<f64>, Complex<f64>), dt: f64) -> [Complex<f64>; 2] {
    quadratic_roots(a + b * dt, b)
}

/// ρ(M_j) = max_k |1 + δt κ_{j,k}| from the κ of the mode.
pub(crate) fn radius_of(kappa: [Complex<f64>; 2], dt: f64) -> f64 {
    (1.0 + kappa[0] * dt).norm().max((1.0 + kappa[1] * dt).norm())
}

/// ln |1 + δt κ| / δt without cancellation.
fn log_modulus_rate(kappa: Complex<f64>, dt: f64) -> f64 {
    0.5 * (2.0 * dt * kappa.re + dt * dt * kappa.norm_sqr()).ln_1p() / dt
}

/// The eigenvalues [m_{j,0}, m_{j,1}] = 1 + δt κ_{j,k} of M_j for every j = 0, …, N−1
/// (m_{j,k} → 1 + δt λ_{j,k} as δt → 0; mode 0 gives 1 and 1 − γδt).
///
/// # Panics
/// If δt is not finite and > 0.
pub fn scheme_eigenvalues(model: &Model, dt: f64) -> Vec<[Complex<f64>; 2]> {
    check_dt(dt);
    (0..model.vehicles()).map(|j| scheme_kappa(model, dt, j).map(|k| 1.0 + k * dt)).collect()
}

/// The scheme's growth rate max_{j≥1} ln ρ(M_j)/δt (ρ the spectral radius): the exponential
/// rate of the deviation modes per unit time, → max Re λ as δt → 0 (with an O(δt) error).
///
/// # Panics
/// If δt is not finite and > 0.
pub fn scheme_growth_rate(model: &Model, dt: f64) -> f64 {
    scheme_stability(model, dt).growth_rate
}

/// The stability of the scheme at step δt.
#[derive(Debug, Clone, PartialEq)]
pub struct SchemeStability {
    /// δt.
    pub dt: f64,
    /// ρ(M_j) for j = 0, …, N−1 (ρ(M_0) = max(1, |1 − γδt|), the structural gap sum).
    pub spectral_radius: Vec<f64>,
    /// max_{j≥1} ln ρ(M_j)/δt.
    pub growth_rate: f64,
    /// The mode j ≥ 1 of the growth rate (the smallest such j).
    pub worst_mode: usize,
    /// ρ(M_j) < 1 for every j ≥ 1: the scheme's deviation modes converge.
    pub stable: bool,
    /// 0 < γδt < 2: the scheme's p̄, p̄⁺ = p̄ + δt(c0 + c_gap L/N − γp̄) + σ√δt mean(ξ), converges.
    pub mean_speed_converges: bool,
}

impl SchemeStability {
    /// The scheme's whole state converges in law: `stable` and `mean_speed_converges`.
    pub fn converges(&self) -> bool {
        self.stable && self.mean_speed_converges
    }
}

/// The stability of the scheme at step δt, from the eigenvalues of every M_j.
///
/// # Panics
/// If δt is not finite and > 0.
pub fn scheme_stability(model: &Model, dt: f64) -> SchemeStability {
    check_dt(dt);
    let n = model.vehicles();
    // Mode by mode on the current pool's threads for long rings ([`map_modes`]); the maximum
    // over the modes in mode order on this thread (the same bits).
    let kappas: Vec<_> = map_modes(n, |j| scheme_kappa(model, dt, j));
    let spectral_radius = map_modes(n, |j| radius_of(kappas[j], dt));
    let rates = map_modes(n, |j| {
        log_modulus_rate(kappas[j][0], dt).max(log_modulus_rate(kappas[j][1], dt))
    });
    let (worst_mode, growth_rate) = (1..n)
        .map(|j| (j, rates[j]))
        .fold((0, f64::NEG_INFINITY), |b, x| if x.1 > b.1 { x } else { b });
    let gdt = model.gamma() * dt;
    SchemeStability {
        dt,
        spectral_radius,
        growth_rate,
        worst_mode,
        stable: growth_rate < 0.0,
        mean_speed_converges: gdt > 0.0 && gdt < 2.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{dense, max_re_lambda};
    use phcf_core::Control;

    fn models() -> Vec<Model> {
        let c = |g, t, l| Control::closed_loop(g, t, l).unwrap();
        vec![
            Model::new(5, 35.0, 0.7, 0.4, 1.0, Control::None).unwrap(),
            Model::new(6, 42.0, 0.5, 1.0, 0.8, Control::open_loop(0.1, 2.05).unwrap()).unwrap(),
            Model::new(7, 49.35, 0.5, 1.0, 1.0, c(1.0, 1.0, 5.0)).unwrap(),
            Model::new(8, 56.4, 1.0, 0.5, 1.3, c(1.0, 1.0, 5.0)).unwrap(),
        ]
    }

    #[test]
    fn mode_maps_are_the_dft_blocks_of_the_dense_scheme() {
        for m in models() {
            for dt in [0.3, 0.01] {
                let (dm, dq) = dense::scheme(&m, dt);
                for (j, (mj, qj)) in
                    dense::to_modes(&dm).iter().zip(dense::to_modes(&dq)).enumerate()
                {
                    assert!((mj - scheme_step(&m, dt, j)).norm() < 1e-13, "M_{j} of {m:?}");
                    let q = scheme_noise(&m, dt, j);
                    assert!((qj - q).norm() < 1e-13 * q.norm(), "Q_{j} of {m:?}");
                }
            }
        }
    }

    #[test]
    fn eigenvalues_match_the_mode_maps_and_the_dense_scheme() {
        for m in models() {
            let dt = 0.05;
            let eig = scheme_eigenvalues(&m, dt);
            for (j, [m0, m1]) in eig.iter().enumerate() {
                let mj = scheme_step(&m, dt, j);
                let (tr, det) = (mj.trace(), mj.determinant());
                assert!((m0 + m1 - tr).norm() < 1e-14 && (m0 * m1 - det).norm() < 1e-14);
                let w = 1.0 - dt * (m.beta() * crate::modes::wave(m.vehicles(), j).mu + m.gamma());
                assert!((det - w).norm() < 1e-15, "det M_j = 1 − δt(βμ_j + γ)");
            }
            let mut dense: Vec<_> =
                dense::scheme(&m, dt).0.complex_eigenvalues().iter().copied().collect();
            for l in eig.iter().flatten() {
                let i = (0..dense.len())
                    .min_by(|&a, &b| (dense[a] - l).norm().total_cmp(&(dense[b] - l).norm()))
                    .unwrap();
                assert!((dense.swap_remove(i) - l).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn mode_zero_and_the_mean_speed() {
        let m = &models()[2];
        let s = scheme_stability(m, 0.01);
        let [m0, m1] = scheme_eigenvalues(m, 0.01)[0];
        assert!(m0 == Complex::new(1.0, 0.0) && (m1 - 0.99).norm() < 1e-15);
        assert_eq!(s.spectral_radius[0], 1.0);
        assert!(s.mean_speed_converges);
        assert!(!scheme_stability(m, 2.5).mean_speed_converges, "γδt > 2");
        assert!(!scheme_stability(&models()[0], 0.01).mean_speed_converges, "γ = 0");
    }

    #[test]
    fn growth_rate_converges_to_max_re_lambda_with_order_one() {
        for m in models() {
            let exact = max_re_lambda(&m);
            let err: Vec<f64> = [0.04, 0.02, 0.01, 0.005]
                .iter()
                .map(|&dt| scheme_growth_rate(&m, dt) - exact)
                .collect();
            for w in err.windows(2) {
                let ratio = w[0] / w[1];
                assert!((1.6..2.5).contains(&ratio), "{m:?}: errors {err:?}");
            }
            assert_eq!(scheme_stability(&m, 0.005).stable, exact < 0.0);
        }
    }

    #[test]
    fn symplectic_oscillator_is_neutral_and_large_steps_are_unstable() {
        // γ = β = 0: det M_j = 1 and |tr M_j| < 2 for δt α√μ_j < 2: |m_{j,k}| = 1 exactly.
        let m = Model::new(6, 30.0, 1.0, 0.0, 1.0, Control::None).unwrap();
        let s = scheme_stability(&m, 0.5);
        assert!(s.growth_rate.abs() < 1e-14, "neutral up to rounding: {}", s.growth_rate);
        assert!(scheme_stability(&m, 1.1).growth_rate > 0.0, "δt α √4 > 2 is unstable");
        let stable = &models()[3];
        assert!(scheme_stability(stable, 0.01).stable && !scheme_stability(stable, 1.5).stable);
    }
}
