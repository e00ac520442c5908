//! BAOAB, the weak-order-2 splitting of [`phcf_core::Baoab`] ([`Integrator::Baoab`]), mode by
//! mode: its one-step map M_j ([`step`]), its noise Q_j ([`noise`]), its stability at δt
//! ([`stability`]), its limit law ([`stationary`]) and its exact moments from the uniform start
//! ([`moments`], [`transient`]), with p̄ the exact Ornstein–Uhlenbeck process.
//!
//! [`Integrator::Baoab`]: phcf_core::Integrator::Baoab

use crate::integrator::{Stability, check_dt, from_modes};
use crate::modes::{ModeMatrix, drift, quadratic_roots, wave};
use crate::moments::Moments;
use crate::parallel::map_modes;
use crate::stationary::{Stationary, discrete_modes};
use crate::transient::{MeanStep, Recursion, Transient, after_steps, at_records, half};
use nalgebra::Complex;
use phcf_core::{Model, TimeGrid};

/// (e^{−λh}, σ²(1 − e^{−2λh})/(2λ)) at λ = γ + βμ_j: the O step of mode j (σ²h for λ = 0).
fn ou(model: &Model, dt: f64, mu: f64) -> (f64, f64) {
    let lambda = model.gamma() + model.beta() * mu;
    let s2 = model.sigma() * model.sigma();
    let var = if lambda > 0.0 { -(-2.0 * lambda * dt).exp_m1() / (2.0 * lambda) } else { dt };
    ((-lambda * dt).exp(), s2 * var)
}

/// The half kick and the half drift of mode j: K = [[1, 0], [h b/2, 1]], D = [[1, h e/2], [0, 1]]
/// with B_j = [[0, e], [b, d]] ([`drift`]).
fn kick_drift(model: &Model, dt: f64, j: usize) -> (ModeMatrix, ModeMatrix) {
    let b = drift(model, j);
    let (e, g) = (b[(0, 1)], b[(1, 0)]);
    let (one, zero, h) = (Complex::new(1.0, 0.0), Complex::ZERO, Complex::new(0.5 * dt, 0.0));
    (ModeMatrix::new(one, zero, g * h, one), ModeMatrix::new(one, e * h, zero, one))
}

/// M_j, the one-step map of mode j ≥ 1 of BAOAB for the linear model:
/// M_j = K D O D K with the half kick K, the half drift D (see `kick_drift`) and the exact OU
/// step O = diag(1, e^{−(γ + βμ_j)δt}) of the friction.
///
/// # Panics
/// If j ≥ N or δt is not finite and > 0.
pub fn step(model: &Model, dt: f64, j: usize) -> ModeMatrix {
    check_dt(dt);
    let (k, d) = kick_drift(model, dt, j);
    let (a, _) = ou(model, dt, wave(model.vehicles(), j).mu);
    let one = Complex::new(1.0, 0.0);
    let o = ModeMatrix::new(one, Complex::ZERO, Complex::ZERO, Complex::new(a, 0.0));
    k * d * o * d * k
}

/// Q_j, the covariance of the noise of mode j in one step of BAOAB: the O step's noise
/// (0, s_j ξ̂_j), E|ξ̂_j|² = 1, s_j² = σ²(1 − e^{−2λ_j δt})/(2λ_j), carried by the second half
/// drift and kick: Q_j = (K D) diag(0, s_j²) (K D)*.
///
/// # Panics
/// If j ≥ N or δt is not finite and > 0.
pub fn noise(model: &Model, dt: f64, j: usize) -> ModeMatrix {
    check_dt(dt);
    let (k, d) = kick_drift(model, dt, j);
    let (_, s2) = ou(model, dt, wave(model.vehicles(), j).mu);
    let z = Complex::ZERO;
    let kd = k * d;
    kd * ModeMatrix::new(z, z, z, Complex::new(s2, 0.0)) * kd.adjoint()
}

/// The stability of BAOAB at step δt, from the eigenvalues of every M_j. Mode 0 (p̄) is the
/// exact OU step of the friction, so `mean_speed_converges` is γ > 0 at every δt.
///
/// # Panics
/// If δt is not finite and > 0.
pub fn stability(model: &Model, dt: f64) -> Stability {
    check_dt(dt);
    let n = model.vehicles();
    let spectral_radius: Vec<f64> =
        map_modes(n, |j| if j == 0 { 1.0 } else { spectral_radius(&step(model, dt, j)) });
    let rates: Vec<f64> = spectral_radius.iter().map(|r| r.ln() / dt).collect();
    from_modes(model, dt, spectral_radius, &rates)
}

/// ρ(M), from the roots of m² − tr M m + det M.
fn spectral_radius(m: &ModeMatrix) -> f64 {
    let [a, b] = quadratic_roots(-m.trace(), m.determinant());
    a.norm().max(b.norm())
}

/// The exact moment recursion of BAOAB from the uniform start: p̄ is the exact OU step,
/// m⁺ = p* + e^{−γδt}(m − p*), v⁺ = e^{−2γδt} v + σ²(1 − e^{−2γδt})/(2γN) (σ²δt/N for γ = 0),
/// and every mode P⁺ = M_j P M_j* + Q_j.
pub(crate) fn recursion(model: &Model, dt: f64, p0: f64) -> Recursion<'_> {
    check_dt(dt);
    let n = model.vehicles();
    let (decay, s2) = ou(model, dt, 0.0);
    let target = if model.gamma() > 0.0 { model.uniform_speed() } else { 0.0 };
    let mean_step = MeanStep::Ou { decay, target, fresh: s2 / n as f64 };
    let maps = half(n).map(|j| (step(model, dt, j), noise(model, dt, j))).collect();
    Recursion::new(model, p0, mean_step, maps)
}

/// The exact moments of BAOAB after `steps` steps of δt from the uniform start at speed p0.
///
/// # Panics
/// If δt is not finite and > 0.
pub fn moments(model: &Model, dt: f64, steps: u64, p0: f64) -> Moments {
    after_steps(recursion(model, dt, p0), steps)
}

/// The exact expected observables of BAOAB at every record time of `grid` (t = 0 included),
/// from the uniform start at speed p0 (O(steps · N), stable or not).
pub fn transient(model: &Model, grid: &TimeGrid, p0: f64) -> Transient {
    at_records(model, grid, recursion(model, grid.dt(), p0))
}

/// The stationary moments of BAOAB at step δt: p̄ has the continuous limit
/// N(p*, σ²/(2γN)) exactly (γ > 0); each deviation mode solves P = M_j P M_j* + Q_j when every
/// ρ(M_j) < 1.
///
/// # Panics
/// If δt is not finite and > 0.
pub fn stationary(model: &Model, dt: f64) -> Stationary {
    let n = model.vehicles();
    let s = stability(model, dt);
    let mean = s.mean_speed_converges.then(|| {
        let s2 = model.sigma() * model.sigma();
        (model.uniform_speed(), s2 / (2.0 * model.gamma() * n as f64))
    });
    Stationary::assemble(model, mean, discrete_modes(model, dt, s.stable, step, noise))
}

#[cfg(test)]
mod tests;
