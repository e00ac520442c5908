//! Euler–Maruyama, the paper's scheme ([`Integrator::EulerMaruyama`]; seed, section 4: explicit
//! Euler–Maruyama for the speeds, then implicit Euler for the positions with the new speeds),
//! mode by mode: its one-step map M_j ([`step`]), its noise covariance Q_j ([`noise`]), its
//! spectrum ([`eigenvalues`], [`growth_rate`], [`stability`]), its limit law at δt
//! ([`stationary`]) and its exact moments from the uniform start ([`moments`], [`transient`]):
//! what a simulation at step δt must match exactly (up to Monte-Carlo error).
//!
//! [`Integrator::EulerMaruyama`]: phcf_core::Integrator::EulerMaruyama

use crate::integrator::{Stability, check_dt, from_modes};
use crate::modes::{ModeMatrix, characteristic, drift, quadratic_roots};
use crate::moments::Moments;
use crate::parallel::map_modes;
use crate::stationary::{Stationary, discrete_modes};
use crate::transient::{MeanStep, Recursion, Transient, after_steps, at_records, half};
use nalgebra::Complex;
use phcf_core::{Model, TimeGrid};

/// M_j, the one-step map of mode j of Euler–Maruyama
/// p⁺ = p + δt a(Δq, p) + σ√δt ξ, Δq⁺ = Δq + δt (p⁺_{n+1} − p⁺_n).
///
/// With B_j = [[0, e], [b, d]] ([`drift`]; e = ω^j − 1), the mode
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
pub fn step(model: &Model, dt: f64, j: usize) -> ModeMatrix {
    check_dt(dt);
    let b = drift(model, j);
    let (e, g, d) = (b[(0, 1)], b[(1, 0)], b[(1, 1)]);
    let one = Complex::new(1.0, 0.0);
    ModeMatrix::new(one + e * g * (dt * dt), e * (one + d * dt) * dt, g * dt, one + d * dt)
}

/// Q_j, the covariance of the noise of mode j in one step of Euler–Maruyama: the speed noise
/// σ√δt ξ̂_j (E|ξ̂_j|² = 1) enters p̂⁺ and, through δt e p̂⁺, also Δq̂⁺, so
///
/// ```text
/// Q_j = σ²δt ⎡ δt² |e|²   δt e ⎤ ,   |e|² = μ_j.
///            ⎣ δt ē       1    ⎦
/// ```
///
/// # Panics
/// If j ≥ N or δt is not finite and > 0.
pub fn noise(model: &Model, dt: f64, j: usize) -> ModeMatrix {
    check_dt(dt);
    let e = drift(model, j)[(0, 1)];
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
fn kappa(model: &Model, dt: f64, j: usize) -> [Complex<f64>; 2] {
    kappa_of(characteristic(model, j), dt)
}

/// κ of a mode from its coefficients (a_j, b_j) = `characteristic(model, j)` (see `kappa`), for
/// callers that reuse them over many δt.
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
pub fn eigenvalues(model: &Model, dt: f64) -> Vec<[Complex<f64>; 2]> {
    check_dt(dt);
    (0..model.vehicles()).map(|j| kappa(model, dt, j).map(|k| 1.0 + k * dt)).collect()
}

/// The growth rate of Euler–Maruyama, max_{j≥1} ln ρ(M_j)/δt (ρ the spectral radius): the
/// exponential rate of the deviation modes per unit time, → max Re λ as δt → 0 (with an O(δt)
/// error).
///
/// # Panics
/// If δt is not finite and > 0.
pub fn growth_rate(model: &Model, dt: f64) -> f64 {
    stability(model, dt).growth_rate
}

/// The stability of Euler–Maruyama at step δt, from the eigenvalues of every M_j (p̄ converges
/// iff 0 < γδt < 2).
///
/// # Panics
/// If δt is not finite and > 0.
pub fn stability(model: &Model, dt: f64) -> Stability {
    check_dt(dt);
    let n = model.vehicles();
    // Mode by mode on the current pool's threads for long rings ([`map_modes`]); the maximum
    // over the modes in mode order on this thread (the same bits).
    let kappas: Vec<_> = map_modes(n, |j| kappa(model, dt, j));
    let spectral_radius = map_modes(n, |j| radius_of(kappas[j], dt));
    let rates = map_modes(n, |j| {
        log_modulus_rate(kappas[j][0], dt).max(log_modulus_rate(kappas[j][1], dt))
    });
    // p̄ converges under Euler–Maruyama only for 0 < γδt < 2 (not for every γ > 0).
    let gdt = model.gamma() * dt;
    Stability {
        mean_speed_converges: gdt > 0.0 && gdt < 2.0,
        ..from_modes(model, dt, spectral_radius, &rates)
    }
}

/// The stationary moments of Euler–Maruyama at step δt, which a long simulation at that δt
/// matches exactly (up to Monte-Carlo error): p̄ follows
/// p̄⁺ = p̄ + δt(c0 + c_gap L/N − γp̄) + σ√δt mean(ξ), so v⁺ = (1 − γδt)² v + σ²δt/N with the limit
/// σ²/(Nγ(2 − γδt)) when 0 < γδt < 2; each deviation mode solves P = M_j P M_j* + Q_j
/// ([`step`], [`noise`]) when every ρ(M_j) < 1.
///
/// # Panics
/// If δt is not finite and > 0.
pub fn stationary(model: &Model, dt: f64) -> Stationary {
    let n = model.vehicles();
    let d = model.drift();
    let s = stability(model, dt);
    let mean = s.mean_speed_converges.then(|| {
        let s2 = model.sigma() * model.sigma();
        let gdt = d.gamma * dt;
        ((d.c0 + d.c_gap * model.mean_gap()) / d.gamma, s2 / (n as f64 * d.gamma * (2.0 - gdt)))
    });
    Stationary::assemble(model, mean, discrete_modes(model, dt, s.stable, step, noise))
}

/// The exact moment recursion of Euler–Maruyama at step δt from the uniform start at speed p0:
/// E p̄ and Var p̄ by [`MeanStep::EulerMaruyama`], every mode by P⁺ = M_j P M_j* + Q_j.
pub(crate) fn recursion(model: &Model, dt: f64, p0: f64) -> Recursion<'_> {
    check_dt(dt);
    let maps = half(model.vehicles()).map(|j| (step(model, dt, j), noise(model, dt, j))).collect();
    Recursion::new(model, p0, MeanStep::EulerMaruyama { dt }, maps)
}

/// The exact moments of Euler–Maruyama after `steps` steps of δt from the uniform start at
/// speed p0 (e.g. `model.uniform_speed()`).
///
/// # Panics
/// If δt is not finite and > 0.
pub fn moments(model: &Model, dt: f64, steps: u64, p0: f64) -> Moments {
    after_steps(recursion(model, dt, p0), steps)
}

/// The exact expected observables of Euler–Maruyama at every record time of `grid` (t = 0
/// included), from the uniform start at speed p0: the per-mode recursion P⁺ = M_j P M_j* + Q_j
/// iterated every step (O(steps · N)), stable or not.
pub fn transient(model: &Model, grid: &TimeGrid, p0: f64) -> Transient {
    at_records(model, grid, recursion(model, grid.dt(), p0))
}

#[cfg(test)]
mod tests;
