//! The Gaussian limit laws of the controlled rings (seed sections 3.2–3.3): p̄ → N(x, σ²/(2γN))
//! (x = (L/N − ℓ)/T for the closed loop), and the deviation process → the stationary covariance.

use crate::weak_common::*;
use phcf_core::{Control, Model, TimeGrid};
use phcf_theory::{continuous, euler_maruyama};

/// Runs `replicas` replicas of `model` at step δt to `horizon` from every speed at `p0`, and
/// checks the law at the horizon against the limit law (6 checks at α/6 each, Bonferroni):
///
/// 1. E[p̄(T)] = the limit mean (CLT z);
/// 2. Var[p̄(T)] = σ²/(Nγ(2 − γδt)), the scheme's limit (χ² law of the sample variance,
///    Wilson–Hilferty) — σ²/(2γN) as δt → 0;
/// 3. the KS distance of p̄(T) to the paper's N(x, σ²/(2γN)) is below the DKW bound plus the
///    KS distance between that law and the scheme's exact law at T (triangle inequality; the
///    extra term is a few 10⁻⁴, from γδt/2);
/// 4. E[V(T)] = the scheme's stationary moment (CLT z);
/// 5. E[G(T)] likewise;
/// 6. the KS distance of p₁(T) − p̄(T) to the scheme's stationary N(0, Var(p_n − p̄)).
///
/// The horizon must be past the transient: every exact transient moment at T is asserted
/// within 10⁻² SE of its limit, so the checks are against the limit itself.
fn check_limit_law(model: Model, dt: f64, horizon: f64, p0: f64, seed: u64, replicas: u64) {
    let grid = TimeGrid::new(dt, horizon, horizon).unwrap();
    let run = simulate(model, grid, Some(p0), seed, replicas, true);
    let tr = euler_maruyama::transient(&model, &grid, p0);
    let st = euler_maruyama::stationary(&model, dt);
    let ct = continuous::stationary(&model);
    let checks = 6;
    let z = z_crit(ALPHA, checks);
    let what = format!("{model:?}");

    let pbar = run.at(1, "mean_speed");
    assert_eq!(pbar.count(), replicas, "{what}: no replica diverged");
    let (x, v) = (st.mean_speed.unwrap(), st.mean_speed_variance.unwrap());
    let (x_c, v_c) = (ct.mean_speed.unwrap(), ct.mean_speed_variance.unwrap());
    let n = model.vehicles() as f64;
    assert!((x - x_c).abs() < 1e-12 * x.abs().max(1.0), "{what}: the limit mean is exact");
    let gamma = model.gamma();
    let s2 = model.sigma() * model.sigma();
    assert!((v_c - s2 / (2.0 * gamma * n)).abs() < 1e-14 * v_c, "σ²/(2γN)");
    assert!((v - s2 / (n * gamma * (2.0 - gamma * dt))).abs() < 1e-14 * v);
    let var_se = v * (2.0 / (replicas as f64 - 1.0)).sqrt();
    assert!((tr.mean_speed[1] - x).abs() < 1e-2 * pbar.std_error(), "{what}: transient of E p̄");
    assert!((tr.mean_speed_variance[1] - v).abs() < 1e-2 * var_se, "{what}: transient of Var p̄");

    let zm = mean_z(pbar, x);
    assert!(
        zm.abs() < z,
        "{what}: E p̄(T) = {} ± {} vs {x}: z = {zm}",
        pbar.mean(),
        pbar.std_error()
    );
    let zv = variance_z(pbar.variance(), v, pbar.count());
    assert!(zv.abs() < z, "{what}: Var p̄(T) = {} vs {v}: z = {zv}", pbar.variance());

    let crit = ks_crit(ALPHA / checks as f64, replicas as usize);
    let values = run.values(1, "mean_speed");
    let exact_vs_paper = ks_between_normals(v_c, tr.mean_speed_variance[1])
        + (tr.mean_speed[1] - x_c).abs()
            / (2.0 * std::f64::consts::PI * tr.mean_speed_variance[1]).sqrt();
    let d = ks_normal(&values, x_c, v_c);
    assert!(
        d < crit + exact_vs_paper,
        "{what}: KS of p̄(T) to N({x_c}, σ²/(2γN) = {v_c}): {d} >= {crit} + {exact_vs_paper}"
    );

    for (name, limit, transient) in [
        ("speed_variance", st.speed_variance.unwrap(), tr.speed_variance[1]),
        ("gap_variance", st.gap_variance.unwrap(), tr.gap_variance[1]),
    ] {
        let m = run.at(1, name);
        assert!((transient - limit).abs() < 1e-2 * m.std_error(), "{what}: transient of {name}");
        let zm = mean_z(m, limit);
        assert!(
            zm.abs() < z,
            "{what}: E[{name}(T)] = {} ± {} vs {limit}: z = {zm}",
            m.mean(),
            m.std_error()
        );
    }
    let dev: Vec<f64> =
        run.values(1, "vehicle_speed").iter().zip(&values).map(|(p1, pb)| p1 - pb).collect();
    let rel = st.relative_speed_variance.unwrap();
    let d = ks_normal(&dev, 0.0, rel);
    assert!(d < crit, "{what}: KS of p₁ − p̄ to N(0, {rel}): {d} >= {crit}");
}

/// Open loop: N = 10, L = 60, α = 1, β = 0.5, σ = 0.8, γ = 0.5, x = 1.5, all speeds 3 at
/// t = 0 (so E p̄ relaxes from 3 to x); δt = 0.01, T = 25 (the slowest deviation mode decays at
/// 2 max Re λ = −0.69); 10000 replicas, seed 41. α = 10⁻⁴ in total.
#[test]
fn open_loop_limit_law_of_mean_speed_and_deviations() {
    let model = Model::new(10, 60.0, 1.0, 0.5, 0.8, Control::open_loop(0.5, 1.5).unwrap()).unwrap();
    assert!(continuous::stability(&model).stable);
    check_limit_law(model, 0.01, 25.0, 3.0, 41, 10_000);
}

/// Closed loop, stable by the seed's exact condition although its sufficient condition fails:
/// N = 8, L = 56, α = 0.6, β = 2, σ = 1.1, γ = 1, T = 0.8, ℓ = 4, so γT + 2(αT)² = 1.26 < 2
/// while every mode satisfies the exact condition (max Re λ = −0.17, the alignment β carries
/// it). x = (L/N − ℓ)/T = 3.75; all speeds 4.75 at t = 0; δt = 0.01, T = 45; 8000 replicas,
/// seed 43. α = 10⁻⁴ in total.
#[test]
fn closed_loop_stable_limit_law_of_mean_speed_and_deviations() {
    let model =
        Model::new(8, 56.0, 0.6, 2.0, 1.1, Control::closed_loop(1.0, 0.8, 4.0).unwrap()).unwrap();
    let s = continuous::stability(&model);
    assert!(s.stable && s.max_re_lambda < -0.1, "{s:?}");
    assert!(!s.sufficient.unwrap().holds, "the sufficient condition fails: {s:?}");
    assert!((model.uniform_speed() - 3.75).abs() < 1e-12);
    check_limit_law(model, 0.01, 45.0, 4.75, 43, 8_000);
}
