//! Transient moments at every record time against the exact moments of the paper's scheme
//! (phcf-theory's `scheme_transient`), for each regime, on parameters unlike the shipped
//! scenarios and at the coarse δt = 0.02, where the scheme's moments differ visibly from the
//! continuous ones — so a different scheme (e.g. positions updated with the old speeds) would
//! fail.

use crate::weak_common::*;
use phcf_core::{Control, Model, TimeGrid};
use phcf_theory::{continuous, euler_maruyama};

/// Runs 10000 replicas at δt = 0.02 to t = 10, records every 0.2 (50 record times after 0),
/// and checks at every record time E[V(t)], E[G(t)], E[p̄(t)] (CLT z of the replica mean) and
/// Var[p̄(t)] (χ² law of the sample variance of the Gaussian p̄, Wilson–Hilferty) against the
/// scheme's exact moments: 200 checks at α/200 each (Bonferroni, α = 10⁻⁴ in total).
///
/// Returns the largest |continuous − scheme|/SE of E[V] and E[G] over the record times: how
/// far the continuous-time moments (the δt → 0 limit) are from what this test accepts.
fn check_transient(model: Model, p0: Option<f64>, seed: u64) -> f64 {
    let grid = TimeGrid::new(0.02, 10.0, 0.2).unwrap();
    let replicas = 10_000u64;
    let run = simulate(model, grid, p0, seed, replicas, false);
    let start = p0.unwrap_or(model.uniform_speed());
    let tr = euler_maruyama::transient(&model, &grid, start);
    let ct = continuous::transient(&model, &tr.times, start);
    let z = z_crit(ALPHA, 4 * 50);
    let what = format!("{model:?}");
    check_moments(&run, replicas, &tr, &ct, z, &what, "scheme")
}

/// Each regime's test also requires that the continuous-time E[V] or E[G] lies more than 2z SE
/// from the scheme's at some record time (z = 4.42): the test accepts the scheme's moments and
/// rejects moments off by that much, so a wrong O(δt) term would show. The largest gap is in
/// the early gap variance (25–47 SE at t = 0.2), where updating the positions with the new
/// speeds, rather than the old, matters most; E[V] alone is 5–13 SE off.
fn assert_power(power: f64) {
    let z = z_crit(ALPHA, 4 * 50);
    assert!(power > 2.0 * z, "continuous and scheme E[V] only {power} SE apart");
}

/// Uncontrolled: N = 12, L = 50, α = 0.8, β = 0.6, σ = 1.3, speeds 0.4 at t = 0; seed 61.
#[test]
fn transient_moments_uncontrolled_match_the_scheme() {
    let model = Model::new(12, 50.0, 0.8, 0.6, 1.3, Control::None).unwrap();
    assert_power(check_transient(model, Some(0.4), 61));
}

/// Open loop: N = 9, L = 40, α = 1.2, β = 0.4, σ = 0.7, γ = 0.8, x = 1.1, speeds 0 at t = 0
/// (E p̄ relaxes to x); seed 62.
#[test]
fn transient_moments_open_loop_match_the_scheme() {
    let model = Model::new(9, 40.0, 1.2, 0.4, 0.7, Control::open_loop(0.8, 1.1).unwrap()).unwrap();
    assert_power(check_transient(model, Some(0.0), 62));
}

/// Closed loop, stable (γT + 2(αT)² = 6.39 > 2): N = 15, L = 90, α = 0.9, β = 0.3, σ = 1.1,
/// γ = 1.4, T = 1.6, ℓ = 4, speeds 2 at t = 0 (the uniform flow is 1.25); seed 63.
#[test]
fn transient_moments_closed_loop_stable_match_the_scheme() {
    let model =
        Model::new(15, 90.0, 0.9, 0.3, 1.1, Control::closed_loop(1.4, 1.6, 4.0).unwrap()).unwrap();
    assert!(continuous::stability(&model).stable);
    assert_power(check_transient(model, Some(2.0), 63));
}

/// Closed loop, unstable (γT + 2(αT)² = 1.00 and the exact condition fails; max Re λ = 0.041,
/// at j = 2): N = 25, L = 150, α = 0.4, β = 0.8, σ = 0.9, γ = 1.2, T = 0.7, ℓ = 3,
/// from the uniform flow; seed 64.
#[test]
fn transient_moments_closed_loop_unstable_match_the_scheme() {
    let model =
        Model::new(25, 150.0, 0.4, 0.8, 0.9, Control::closed_loop(1.2, 0.7, 3.0).unwrap()).unwrap();
    let s = continuous::stability(&model);
    assert!(!s.stable && s.max_re_lambda > 0.0, "{s:?}");
    assert_power(check_transient(model, None, 64));
}
