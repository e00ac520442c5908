//! The theory of the integrator a run chose ([`Integrator`]: Euler–Maruyama, BAOAB or the exact
//! transition), one call for any of them: its stability at step δt ([`stability`], of type
//! [`Stability`]), its limit law ([`stationary`]), its transient moments ([`transient`]), and
//! the largest stable step of each ([`stability_limit`]).
//!
//! The theory of each integrator is in the module of its name ([`crate::euler_maruyama`],
//! [`crate::baoab`], [`crate::exact`]); the exact transition samples the continuous-time law
//! ([`crate::continuous`]).

use crate::modes::{characteristic, quadratic_roots};
use crate::parallel::map_modes;
use crate::stationary::Stationary;
use crate::transient::Transient;
use crate::{baoab, continuous, euler_maruyama, exact};
use euler_maruyama::{kappa_of, radius_of};
use nalgebra::Complex;
use phcf_core::{Integrator, Model, TimeGrid, TransientMethod};

/// The stability of an integrator at step δt: the spectral radius of its one-step map on every
/// Fourier mode ([`euler_maruyama::stability`], [`baoab::stability`], or that of the exact
/// transition over δt).
#[derive(Debug, Clone, PartialEq)]
pub struct Stability {
    /// δt.
    pub dt: f64,
    /// ρ(M_j) for j = 0, …, N−1 (Euler–Maruyama: ρ(M_0) = max(1, |1 − γδt|), the structural gap
    /// sum; BAOAB: 1).
    pub spectral_radius: Vec<f64>,
    /// max_{j≥1} ln ρ(M_j)/δt.
    pub growth_rate: f64,
    /// The mode j ≥ 1 of the growth rate (the smallest such j).
    pub worst_mode: usize,
    /// ρ(M_j) < 1 for every j ≥ 1: the integrator's deviation modes converge.
    pub stable: bool,
    /// The integrator's p̄ converges: 0 < γδt < 2 for Euler–Maruyama, p̄⁺ = p̄ + δt(c0 +
    /// c_gap L/N − γp̄) + σ√δt mean(ξ); γ > 0 for BAOAB and the exact transition (the exact
    /// Ornstein–Uhlenbeck process).
    pub mean_speed_converges: bool,
}

impl Stability {
    /// The integrator's whole state converges in law: `stable` and `mean_speed_converges`.
    pub fn converges(&self) -> bool {
        self.stable && self.mean_speed_converges
    }
}

/// Panics unless δt is finite and > 0.
pub(crate) fn check_dt(dt: f64) {
    assert!(dt > 0.0 && dt.is_finite(), "δt = {dt} must be finite and > 0");
}

/// The stability of a one-step map of `model` at δt whose mode j has the spectral radius
/// `spectral_radius[j]` and grows at `rates[j]` per unit time (p̄ converges iff γ > 0: BAOAB's
/// and the exact transition's p̄ are the exact OU process).
pub(crate) fn from_modes(
    model: &Model,
    dt: f64,
    spectral_radius: Vec<f64>,
    rates: &[f64],
) -> Stability {
    let (worst_mode, growth_rate) = (1..model.vehicles())
        .map(|j| (j, rates[j]))
        .fold((0, f64::NEG_INFINITY), |b, x| if x.1 > b.1 { x } else { b });
    Stability {
        dt,
        spectral_radius,
        growth_rate,
        worst_mode,
        stable: growth_rate < 0.0,
        mean_speed_converges: model.gamma() > 0.0,
    }
}

/// The transient moments of `integrator` at step δt (what a simulation must match).
pub fn transient(integrator: Integrator, model: &Model, grid: &TimeGrid, p0: f64) -> Transient {
    match integrator {
        Integrator::EulerMaruyama => euler_maruyama::transient(model, grid, p0),
        Integrator::Baoab => baoab::transient(model, grid, p0),
        // The exact sampler samples the continuous-time law at the record times.
        Integrator::Exact => {
            let times: Vec<f64> = (0..grid.records()).map(|i| grid.record_time(i)).collect();
            continuous::transient(model, &times, p0)
        }
    }
}

/// [`transient`] computed by `method` (`analysis.transient`): step by step (the default, the
/// same as [`transient`]) or from record to record with each mode's S-step map, the same
/// moments with their own rounding. The exact sampler has no steps: `method` changes nothing.
pub fn transient_by(
    integrator: Integrator,
    model: &Model,
    grid: &TimeGrid,
    p0: f64,
    method: TransientMethod,
) -> Transient {
    use crate::transient::at_records_per_record;
    match (integrator, method) {
        (_, TransientMethod::Stepwise) | (Integrator::Exact, _) => {
            transient(integrator, model, grid, p0)
        }
        (Integrator::EulerMaruyama, TransientMethod::PerRecord) => {
            at_records_per_record(model, grid, euler_maruyama::recursion(model, grid.dt(), p0))
        }
        (Integrator::Baoab, TransientMethod::PerRecord) => {
            at_records_per_record(model, grid, baoab::recursion(model, grid.dt(), p0))
        }
    }
}

/// The stationary moments of `integrator` at step δt.
pub fn stationary(integrator: Integrator, model: &Model, dt: f64) -> Stationary {
    match integrator {
        Integrator::EulerMaruyama => euler_maruyama::stationary(model, dt),
        Integrator::Baoab => baoab::stationary(model, dt),
        Integrator::Exact => continuous::stationary(model),
    }
}

/// The stability of `integrator` at step δt.
pub fn stability(integrator: Integrator, model: &Model, dt: f64) -> Stability {
    match integrator {
        Integrator::EulerMaruyama => euler_maruyama::stability(model, dt),
        Integrator::Baoab => baoab::stability(model, dt),
        Integrator::Exact => exact::stability(model, dt),
    }
}

/// ρ(M_j) above 1 by more than this counts as growth (neutral modes have ρ = 1 to rounding).
const NEUTRAL: f64 = 1e-9;

/// Whether `integrator` at δt keeps bounded every mode that is bounded in continuous time
/// (Re λ_{j,k} ≤ 0 for both roots; modes that grow in continuous time are left out), and, for
/// Euler–Maruyama, p̄ (0 < γδt < 2 when γ > 0; BAOAB's p̄ is exact at every δt).
///
/// `chars[j]` = `characteristic(model, j)`, which does not depend on δt: Euler–Maruyama's
/// ρ(M_j) is computed from it as [`euler_maruyama::stability`] computes it (the same bits), only
/// for the bounded modes.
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
    let radius = stability(integrator, model, dt).spectral_radius;
    bounded.iter().all(|&j| radius[j] <= 1.0 + NEUTRAL)
}

/// A root λ of a mode's characteristic polynomial with |Re λ| ≤ `MARGINAL` |λ| is marginal: on
/// the imaginary axis to rounding (Bando's mode j = N/4 at γ = V'(h*), λ = i, computes as
/// Re λ = ±10⁻¹⁷), neither decaying nor growing.
pub const MARGINAL: f64 = 1e-9;

/// Whether the largest stable step checks mode j, whose characteristic polynomial is
/// λ² + aλ + b (`chars[j]`): every root decays (Re λ < −`MARGINAL` |λ|), or the mode is
/// conservative (a = 0: both roots marginal, and both schemes are symplectic on it, ρ = 1
/// exactly below their limit), or its only marginal root is λ = 0 exactly (b = 0: a conserved
/// quantity both schemes keep exactly). Left out: a mode with a growing root, and a damped mode
/// with a marginal root λ ≠ 0, on which a scheme's ρ is 1 + O(δt³) from its consistency error
/// (BAOAB's ρ = 1 + δt³/12 on Bando's λ = i), neither decay nor growth.
fn checked(a: Complex<f64>, b: Complex<f64>) -> bool {
    if a == Complex::ZERO {
        return true;
    }
    quadratic_roots(a, b).iter().all(|l| {
        let marginal = l.re.abs() <= MARGINAL * l.norm();
        (l.re < 0.0 && !marginal) || *l == Complex::ZERO
    })
}

/// The largest stable step of `integrator` for the linear `model`: the smallest δt > 0 at which
/// a mode that decays in continuous time grows (or, for Euler–Maruyama, p̄ diverges: γδt ≥ 2).
/// The modes checked are those of `checked`: modes that grow in continuous time are left out,
/// and so are damped modes with a marginal root (|Re λ| ≤ [`MARGINAL`] |λ|), which neither
/// decay nor grow. Found by `first_failure`: a geometric scan from 10⁻⁴ by factors 1.05 (from
/// below 10⁻⁴ by halving first when δt = 10⁻⁴ already fails, as for a stiff control, γδt ≥ 2
/// at δt = 10⁻⁴), refined by bisection to a relative 10⁻¹⁰. `None` when no δt up to 10⁴ is
/// unstable (or no mode is checked and γ = 0, so that there is nothing to keep);
/// `Some(0.0)` when every δt down to the smallest positive f64 is unstable.
pub fn stability_limit(integrator: Integrator, model: &Model) -> Option<f64> {
    stability_limit_below(integrator, model, f64::INFINITY)
}

/// [`stability_limit`] when `dt` is beyond it (`dt > limit`), else `None`: the same scan and
/// bisection, stopped as soon as a stable step reaches `dt` (the limit found is never below a
/// stable step of the scan), so that a stable `dt` costs the scan up to `dt` only — the
/// warning of a run needs no more (on a ring of 10⁵ vehicles at δt = 10⁻³: 47 steps of the
/// scan instead of about 230, each the eigenvalues of every mode).
pub fn stability_limit_below(integrator: Integrator, model: &Model, dt: f64) -> Option<f64> {
    if integrator == Integrator::Exact {
        return None; // exact at every step
    }
    let chars = map_modes(model.vehicles(), |j| characteristic(model, j));
    let bounded: Vec<usize> =
        (1..model.vehicles()).filter(|&j| checked(chars[j].0, chars[j].1)).collect();
    first_failure_below(|dt| keeps_stable_modes(integrator, model, dt, &bounded, &chars), dt)
}

/// The smallest δt > 0 at which `ok` fails: a geometric scan from 10⁻⁴ by factors 1.05, then a
/// bisection to a relative 10⁻¹⁰; when `ok` fails at 10⁻⁴ already, δt is halved until `ok`
/// holds and the scan starts there (`Some(0.0)` if it never holds down to the smallest
/// subnormal). `None` when `ok` holds up to 10⁴.
#[cfg(test)]
fn first_failure(ok: impl Fn(f64) -> bool) -> Option<f64> {
    first_failure_below(ok, f64::INFINITY)
}

/// [`first_failure`] when it is below `cap`, else `None`, found with the same calls of `ok` up
/// to the first δt ≥ `cap` at which `ok` holds: the result is never below such a δt (`lo` only
/// grows), so the search stops there.
fn first_failure_below(ok: impl Fn(f64) -> bool, cap: f64) -> Option<f64> {
    let below = |lo: f64| (lo < cap).then_some(lo);
    let mut lo = 1e-4;
    if !ok(lo) {
        // Stiff: halve down to a stable δt (at most ~1000 halvings to the smallest subnormal).
        loop {
            lo *= 0.5;
            if lo == 0.0 {
                return below(0.0);
            }
            if ok(lo) {
                break;
            }
        }
    }
    below(lo)?;
    // `ok(lo)` holds here: scan up from it.
    let mut hi = loop {
        let hi = lo * 1.05;
        if hi > 1e4 {
            return None;
        }
        if !ok(hi) {
            break hi;
        }
        lo = hi;
        below(lo)?;
    };
    while hi - lo > 1e-10 * lo {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break; // adjacent floats (subnormal δt)
        }
        if ok(mid) {
            lo = mid;
            below(lo)?;
        } else {
            hi = mid
        }
    }
    below(lo)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{close, models};
    use crate::{baoab, continuous, euler_maruyama};
    use phcf_core::Control;

    #[test]
    fn stability_limits_of_the_undamped_oscillator_and_of_the_mean_speed() {
        // γ = β = 0: both integrators are Störmer–Verlet-like on the modes ω_j² = α²μ_j, stable iff
        // δt α √μ_j < 2 for every j; μ_max = 4 for an even N, so the limit is 1/α.
        let m = Model::new(6, 30.0, 0.8, 0.0, 1.0, Control::None).unwrap();
        for integrator in [Integrator::EulerMaruyama, Integrator::Baoab] {
            let limit = stability_limit(integrator, &m).unwrap();
            assert!(close(limit, 1.0 / 0.8, 1e-8), "{integrator:?}: {limit}");
        }
        // The exact sampler is exact at every step: no limit.
        assert_eq!(stability_limit(Integrator::Exact, &m), None);
        // Euler–Maruyama loses p̄ at γδt = 2 (its strongly damped modes a little earlier);
        // BAOAB's O step is exact, so its limit is far larger.
        let slow =
            Model::new(6, 42.0, 0.1, 0.0, 1.0, Control::open_loop(5.0, 2.0).unwrap()).unwrap();
        let em = stability_limit(Integrator::EulerMaruyama, &slow).unwrap();
        assert!(em <= 0.4 * (1.0 + 1e-9) && em > 0.39, "2/γ: {em}");
        assert!(stability_limit(Integrator::Baoab, &slow).unwrap() > em);
        // At the limit the integrator's own verdict flips (stable models).
        for m in &models(8)[1..3] {
            for integrator in [Integrator::EulerMaruyama, Integrator::Baoab] {
                let limit = stability_limit(integrator, m).unwrap();
                let s = |dt| stability(integrator, m, dt);
                assert!(s(0.99 * limit).stable, "{integrator:?} {m:?} below {limit}");
                assert!(!s(1.01 * limit).converges(), "{integrator:?} {m:?} above {limit}");
            }
        }
    }

    /// The limit stopped at a step is the limit when the step is beyond it, and nothing when
    /// it is not: steps far below, just below, at, just above and far above the limit, for
    /// both integrators, stable models, a stiff control (halving below 10⁻⁴) and a model
    /// without a limit; `cap` = ∞ is `first_failure` itself.
    #[test]
    fn the_limit_stopped_at_a_step_decides_as_the_whole_limit() {
        let stiff =
            Model::new(6, 42.0, 0.5, 0.0, 1.0, Control::open_loop(1e5, 2.0).unwrap()).unwrap();
        let mut ms = models(8);
        ms.push(stiff);
        ms.push(Model::new(6, 30.0, 0.8, 0.0, 1.0, Control::None).unwrap());
        let mut decided = [0; 2];
        for m in &ms {
            for integrator in [Integrator::EulerMaruyama, Integrator::Baoab] {
                let whole = stability_limit(integrator, m);
                let l = whole.unwrap_or(1.0);
                for dt in [1e-9, 1e-5, 1e-4, 0.5 * l, 0.999 * l, l, 1.001 * l, 3.0 * l, 1e5] {
                    let want = whole.filter(|&limit| dt > limit);
                    let got = stability_limit_below(integrator, m, dt);
                    assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{m:?} {dt}");
                    decided[usize::from(want.is_some())] += 1;
                }
            }
        }
        assert!(decided[0] > 10 && decided[1] > 10, "both verdicts: {decided:?}");
    }

    /// `stability_limit` as it was: the same scan and bisection ([`first_failure`]) with the whole
    /// `stability` at every δt.
    fn stability_limit_reference(integrator: Integrator, model: &Model) -> Option<f64> {
        let bounded: Vec<usize> = (1..model.vehicles())
            .filter(|&j| {
                let (a, b) = characteristic(model, j);
                checked(a, b)
            })
            .collect();
        first_failure(|dt: f64| {
            if integrator == Integrator::EulerMaruyama && model.gamma() * dt >= 2.0 {
                return false;
            }
            let radius = stability(integrator, model, dt).spectral_radius;
            bounded.iter().all(|&j| radius[j] <= 1.0 + NEUTRAL)
        })
    }

    #[test]
    fn stability_limits_from_the_reused_coefficients_are_those_of_the_whole_stability() {
        for n in [5, 20, 300] {
            for m in models(n) {
                for dt in [1e-3, 0.05, 0.7] {
                    let whole = euler_maruyama::stability(&m, dt).spectral_radius;
                    for (j, r) in whole.iter().enumerate() {
                        let fast = radius_of(kappa_of(characteristic(&m, j), dt), dt);
                        assert_eq!(fast.to_bits(), r.to_bits(), "{m:?}, δt = {dt}, mode {j}");
                    }
                }
                for integrator in [Integrator::EulerMaruyama, Integrator::Baoab] {
                    let want = stability_limit_reference(integrator, &m).map(f64::to_bits);
                    assert_eq!(stability_limit(integrator, &m).map(f64::to_bits), want, "{m:?}");
                    let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
                    let par = pool.install(|| stability_limit(integrator, &m)).map(f64::to_bits);
                    assert_eq!(par, want, "{m:?}, 3 threads");
                }
            }
        }
    }

    /// Bando's model on the shipped ring, linearised (α = β = 0, γ = V'(h*) = 1, T = 1): mode
    /// j = N/4 = 5 has the root λ = i exactly.
    fn bando() -> Model {
        Model::new(20, 141.0, 0.0, 0.0, 0.1, Control::closed_loop(1.0, 1.0, 6.05).unwrap()).unwrap()
    }

    /// The first δt of a fine geometric grid (factor 1.0005) at which a mode whose continuous
    /// roots both have Re λ < −10⁻⁶ gets an eigenvalue of its one-step map outside the unit
    /// circle, the eigenvalues from tr/2 ± √(tr²/4 − det) of `step(j)`; or γδt ≥ 2 for
    /// Euler–Maruyama.
    fn scanned_limit(integrator: Integrator, m: &Model, from: f64) -> f64 {
        let decaying: Vec<usize> = (1..m.vehicles())
            .filter(|&j| continuous::eigenvalues(m)[j].iter().all(|l| l.re < -1e-6))
            .collect();
        let radius = |dt: f64, j: usize| {
            let mj = match integrator {
                Integrator::Baoab => baoab::step(m, dt, j),
                _ => euler_maruyama::step(m, dt, j),
            };
            let (half, det) = (0.5 * mj.trace(), mj.determinant());
            let d = (half * half - det).sqrt();
            (half + d).norm().max((half - d).norm())
        };
        let mut dt = from;
        loop {
            let em = integrator == Integrator::EulerMaruyama && m.gamma() * dt >= 2.0;
            if em || decaying.iter().any(|&j| radius(dt, j) > 1.0 + 1e-12) {
                return dt;
            }
            dt *= 1.0005;
        }
    }

    #[test]
    fn a_marginal_mode_does_not_set_the_limit() {
        let m = bando();
        let roots = continuous::eigenvalues(&m)[5];
        assert!(roots.iter().any(|l| l.re.abs() < 1e-15 && (l.im - 1.0).abs() < 1e-15));
        // BAOAB's ρ on the marginal mode is 1 + δt³/12: growth of 10⁻⁹ at δt = 0.0023, once the
        // limit printed for the shipped scenario.
        assert!(baoab::stability(&m, 0.01).spectral_radius[5] > 1.0 + 1e-8);
        for integrator in [Integrator::Baoab, Integrator::EulerMaruyama] {
            let limit = stability_limit(integrator, &m).unwrap();
            let scan = scanned_limit(integrator, &m, 1e-3);
            assert!(
                limit < scan && scan < limit * 1.0006,
                "{integrator:?}: limit {limit}, scan {scan}"
            );
            assert!(limit > 0.5, "{integrator:?}: {limit}");
        }
    }

    #[test]
    fn an_exactly_marginal_mode_of_an_open_loop() {
        // β = 0, α = 0 for the open loop: every mode j ≥ 1 has the roots 0 (the gap, conserved)
        // and −γ; they stay checked (λ = 0 is kept exactly), and Euler–Maruyama's limit is 2/γ.
        let m = Model::new(8, 40.0, 0.0, 0.0, 1.0, Control::open_loop(4.0, 2.0).unwrap()).unwrap();
        let em = stability_limit(Integrator::EulerMaruyama, &m).unwrap();
        assert!(close(em, 0.5, 1e-9), "{em}");
        // The undamped oscillator's modes are conservative: checked, ρ = 1 below 1/α exactly
        // (tested above); a damped mode with a marginal root λ ≠ 0 is not.
        let (a, b) = characteristic(&bando(), 5);
        assert!(!checked(a, b));
        let (a, b) = characteristic(&bando(), 6);
        assert!(checked(a, b));
    }

    #[test]
    fn stiff_controls_have_their_limit_below_the_old_floor() {
        // The shipped closed loop (α = 0.5, β = 1, T = 1, ℓ = 5) with a stiff γ: Euler–Maruyama
        // loses p̄ at γδt = 2, δt = 2/γ, far below the old scan's start at 10⁻⁴.
        for gamma in [1e4, 1e6, 1e8, 1e12] {
            let m = Model::new(
                20,
                141.0,
                0.5,
                1.0,
                1.0,
                Control::closed_loop(gamma, 1.0, 5.0).unwrap(),
            )
            .unwrap();
            let em = stability_limit(Integrator::EulerMaruyama, &m).unwrap();
            assert!(em <= 2.0 / gamma && em > 0.999 * 2.0 / gamma, "γ = {gamma}: {em}");
            for integrator in [Integrator::EulerMaruyama, Integrator::Baoab] {
                let limit = stability_limit(integrator, &m).unwrap();
                let s = |dt| stability(integrator, &m, dt);
                assert!(s(0.99 * limit).converges(), "{integrator:?} γ = {gamma} below {limit}");
                assert!(!s(1.01 * limit).converges(), "{integrator:?} γ = {gamma} above {limit}");
                let scan = scanned_limit(integrator, &m, 1e-3 * limit);
                assert!(limit < scan && scan < limit * 1.0006, "{integrator:?}: {limit}, {scan}");
            }
        }
        // At the edge of f64: γ = 10³⁰⁸ needs δt < 2·10⁻³⁰⁸ (Euler–Maruyama); BAOAB loses the
        // modes at δt ≈ √2·10⁻¹⁵⁴ (the gap feedback γ/T = 10³⁰⁸ in the kick, as √2/√γ above).
        let m =
            Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1e308, 1.0, 5.0).unwrap())
                .unwrap();
        let em = stability_limit(Integrator::EulerMaruyama, &m).unwrap();
        assert!(em < 2e-308 && em > 1.99e-308, "{em}");
        let baoab = stability_limit(Integrator::Baoab, &m).expect("a limit");
        assert!(baoab > 1e-155 && baoab < 1e-153, "{baoab}");
        assert!(stability(Integrator::Baoab, &m, 0.99 * baoab).stable, "{baoab}");
        assert!(!stability(Integrator::Baoab, &m, 1.01 * baoab).stable, "{baoab}");
    }
}
