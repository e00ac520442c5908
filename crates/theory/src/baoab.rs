//! The BAOAB scheme of [`phcf_core::Baoab`] mode by mode: its one-step map, its noise, its exact
//! moments from the uniform start, its limit law and its stability; and the largest stable step
//! of each scheme.

use crate::eigen::quadratic_roots;
use crate::lyapunov::discrete_lyapunov;
use crate::modes::{ModeMatrix, characteristic, mode_drift, wave};
use crate::moments::Moments;
use crate::parallel::map_modes;
use crate::scheme::{SchemeStability, check_dt, kappa_of, radius_of, scheme_stability};
use crate::stationary::Stationary;
use crate::transient::{MeanStep, Recursion, Transient, after_steps, at_records, half};
use nalgebra::Complex;
use phcf_core::{Integrator, Model, TimeGrid};

/// (e^{−λh}, σ²(1 − e^{−2λh})/(2λ)) at λ = γ + βμ_j: the O step of mode j (σ²h for λ = 0).
fn ou(model: &Model, dt: f64, mu: f64) -> (f64, f64) {
    let lambda = model.gamma() + model.beta() * mu;
    let s2 = model.sigma() * model.sigma();
    let var = if lambda > 0.0 { -(-2.0 * lambda * dt).exp_m1() / (2.0 * lambda) } else { dt };
    ((-lambda * dt).exp(), s2 * var)
}

/// The half kick and the half drift of mode j: K = [[1, 0], [h b/2, 1]], D = [[1, h e/2], [0, 1]]
/// with B_j = [[0, e], [b, d]] ([`mode_drift`]).
fn kick_drift(model: &Model, dt: f64, j: usize) -> (ModeMatrix, ModeMatrix) {
    let b = mode_drift(model, j);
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
pub fn baoab_step(model: &Model, dt: f64, j: usize) -> ModeMatrix {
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
pub fn baoab_noise(model: &Model, dt: f64, j: usize) -> ModeMatrix {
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
pub fn baoab_stability(model: &Model, dt: f64) -> SchemeStability {
    check_dt(dt);
    let n = model.vehicles();
    let spectral_radius: Vec<f64> =
        map_modes(n, |j| if j == 0 { 1.0 } else { spectral_radius(&baoab_step(model, dt, j)) });
    let rates: Vec<f64> = spectral_radius.iter().map(|r| r.ln() / dt).collect();
    from_modes(model, dt, spectral_radius, &rates)
}

/// The stability of a one-step map of `model` at δt whose mode j has the spectral radius
/// `spectral_radius[j]` and grows at `rates[j]` per unit time (p̄ converges iff γ > 0: BAOAB's
/// and the exact step's p̄ are the exact OU process).
fn from_modes(model: &Model, dt: f64, spectral_radius: Vec<f64>, rates: &[f64]) -> SchemeStability {
    let (worst_mode, growth_rate) = (1..model.vehicles())
        .map(|j| (j, rates[j]))
        .fold((0, f64::NEG_INFINITY), |b, x| if x.1 > b.1 { x } else { b });
    SchemeStability {
        dt,
        spectral_radius,
        growth_rate,
        worst_mode,
        stable: growth_rate < 0.0,
        mean_speed_converges: model.gamma() > 0.0,
    }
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
    let maps = half(n).map(|j| (baoab_step(model, dt, j), baoab_noise(model, dt, j))).collect();
    Recursion::new(model, p0, mean_step, maps)
}

/// The exact moments of BAOAB after `steps` steps of δt from the uniform start at speed p0.
///
/// # Panics
/// If δt is not finite and > 0.
pub fn baoab_moments(model: &Model, dt: f64, steps: u64, p0: f64) -> Moments {
    after_steps(recursion(model, dt, p0), steps)
}

/// The exact expected observables of BAOAB at every record time of `grid` (t = 0 included),
/// from the uniform start at speed p0 (O(steps · N), stable or not).
pub fn baoab_transient(model: &Model, grid: &TimeGrid, p0: f64) -> Transient {
    at_records(model, grid, recursion(model, grid.dt(), p0))
}

/// The stationary moments of BAOAB at step δt: p̄ has the continuous limit
/// N(p*, σ²/(2γN)) exactly (γ > 0); each deviation mode solves P = M_j P M_j* + Q_j when every
/// ρ(M_j) < 1.
///
/// # Panics
/// If δt is not finite and > 0.
pub fn baoab_stationary(model: &Model, dt: f64) -> Stationary {
    let n = model.vehicles();
    let s = baoab_stability(model, dt);
    let mean = s.mean_speed_converges.then(|| {
        let s2 = model.sigma() * model.sigma();
        (model.uniform_speed(), s2 / (2.0 * model.gamma() * n as f64))
    });
    let modes = if s.stable {
        map_modes(n - 1, |i| {
            let j = i + 1;
            discrete_lyapunov(&baoab_step(model, dt, j), &baoab_noise(model, dt, j))
        })
        .into_iter()
        .collect()
    } else {
        None
    };
    Stationary::assemble(model, mean, modes)
}

/// The transient moments of `integrator` at step δt (what a simulation must match).
pub fn transient_of(integrator: Integrator, model: &Model, grid: &TimeGrid, p0: f64) -> Transient {
    match integrator {
        Integrator::EulerMaruyama => crate::scheme_transient(model, grid, p0),
        Integrator::Baoab => baoab_transient(model, grid, p0),
        // The exact sampler samples the continuous-time law at the record times.
        Integrator::Exact => {
            let times: Vec<f64> = (0..grid.records()).map(|i| grid.record_time(i)).collect();
            crate::continuous_transient(model, &times, p0)
        }
    }
}

/// The stationary moments of `integrator` at step δt.
pub fn stationary_of(integrator: Integrator, model: &Model, dt: f64) -> Stationary {
    match integrator {
        Integrator::EulerMaruyama => crate::scheme_stationary(model, dt),
        Integrator::Baoab => baoab_stationary(model, dt),
        Integrator::Exact => crate::stationary(model),
    }
}

/// The stability of `integrator` at step δt.
pub fn stability_of(integrator: Integrator, model: &Model, dt: f64) -> SchemeStability {
    match integrator {
        Integrator::EulerMaruyama => scheme_stability(model, dt),
        Integrator::Baoab => baoab_stability(model, dt),
        Integrator::Exact => exact_stability(model, dt),
    }
}

/// The stability of the exact transition over δt: ρ_j = e^{max_k Re λ_{j,k} δt}, the growth
/// rate max_{j≥1} Re λ_j of continuous time (the exact sampler has no step limit).
fn exact_stability(model: &Model, dt: f64) -> SchemeStability {
    check_dt(dt);
    let eig = crate::eigenvalues(model);
    let re = |j: usize| eig[j][0].re.max(eig[j][1].re);
    let rates: Vec<f64> = (0..model.vehicles()).map(re).collect();
    let spectral_radius = rates.iter().map(|r| (r * dt).exp()).collect();
    from_modes(model, dt, spectral_radius, &rates)
}

/// ρ(M_j) above 1 by more than this counts as growth (neutral modes have ρ = 1 to rounding).
const NEUTRAL: f64 = 1e-9;

/// Whether `integrator` at δt keeps bounded every mode that is bounded in continuous time
/// (Re λ_{j,k} ≤ 0 for both roots; modes that grow in continuous time are left out), and, for
/// the paper's scheme, p̄ (0 < γδt < 2 when γ > 0; BAOAB's p̄ is exact at every δt).
///
/// `chars[j]` = `characteristic(model, j)`, which does not depend on δt: the paper's scheme's
/// ρ(M_j) is computed from it as [`scheme_stability`] computes it (the same bits), only for the
/// bounded modes.
fn keeps_stable_modes(
    integrator: Integrator,
    model: &Model,
    dt: f64,
    bounded: &[usize],
    chars: &[(Complex<f64>, Complex<f64>)],
) -> bool {
    let gdt = model.gamma() * dt;
    if integrator == Integrator::EulerMaruyama && gdt >= 2.0 {
        return false;
    }
    if integrator == Integrator::EulerMaruyama {
        let kept = map_modes(bounded.len(), |i| {
            radius_of(kappa_of(chars[bounded[i]], dt), dt) <= 1.0 + NEUTRAL
        });
        return kept.into_iter().all(|k| k);
    }
    let radius = stability_of(integrator, model, dt).spectral_radius;
    bounded.iter().all(|&j| radius[j] <= 1.0 + NEUTRAL)
}

/// The largest stable step of `integrator` for the linear `model`: the smallest δt > 0 at which
/// a mode that is bounded in continuous time grows (or, for the paper's scheme, p̄ diverges:
/// γδt ≥ 2), found on a geometric scan from 10⁻⁴ by factors 1.05 and refined by bisection to a
/// relative 10⁻¹⁰. `None` when no δt up to 10⁴ is unstable (or every mode grows in continuous
/// time and γ = 0, so that there is nothing to keep).
pub fn stability_limit(integrator: Integrator, model: &Model) -> Option<f64> {
    if integrator == Integrator::Exact {
        return None; // exact at every step
    }
    let chars = map_modes(model.vehicles(), |j| characteristic(model, j));
    let bounded: Vec<usize> = (1..model.vehicles())
        .filter(|&j| {
            let (a, b) = chars[j];
            quadratic_roots(a, b).iter().all(|l| l.re <= 0.0)
        })
        .collect();
    first_failure(|dt| keeps_stable_modes(integrator, model, dt, &bounded, &chars))
}

/// The smallest δt > 0 at which `ok` fails: a geometric scan from 10⁻⁴ by factors 1.05, then a
/// bisection to a relative 10⁻¹⁰ (10⁻⁴ itself when `ok` fails there); `None` when `ok` holds up
/// to 10⁴.
pub(crate) fn first_failure(ok: impl Fn(f64) -> bool) -> Option<f64> {
    let mut lo = 1e-4;
    if !ok(lo) {
        return Some(lo);
    }
    let mut hi = lo;
    while ok(hi) {
        lo = hi;
        hi *= 1.05;
        if hi > 1e4 {
            return None;
        }
    }
    while hi - lo > 1e-10 * lo {
        let mid = 0.5 * (lo + hi);
        if ok(mid) { lo = mid } else { hi = mid }
    }
    Some(lo)
}

#[cfg(test)]
#[path = "baoab_tests.rs"]
mod tests;
