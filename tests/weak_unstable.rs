//! The unstable closed loop of the seed's Fig. 3 (γT + 2(αT)² = 1.5 < 2 and the exact condition
//! fails for j = 1, N − 1): V grows exponentially, yet p̄ still converges, because Σ gaps = L
//! makes p̄ an OU process for any stability.

use crate::util::fig3;
use crate::weak_common::*;
use phcf_core::TimeGrid;
use phcf_theory::{continuous, euler_maruyama};

/// The growth rate of E[V] over [600, 1000] at δt = 0.01, from 128 replicas (seed 51):
/// ĝ = ln(V̄(t₂)/V̄(t₁))/(t₂ − t₁), the ensemble means V̄. Its standard error is the delta
/// method's with the correlation of the two times: SE = sd(d)/(√R (t₂ − t₁)),
/// d_r = V_r(t₂)/V̄(t₂) − V_r(t₁)/V̄(t₁); ĝ is compared with the same log-ratio of the scheme's
/// exact E[V] at z = Φ⁻¹(1 − α/2) = 3.89, α = 10⁻⁴.
///
/// Which rate: a finite-δt simulation grows at the scheme's rate 2 max_j ln ρ(M_j)/δt = 0.00776
/// (phcf_theory::euler_maruyama::growth_rate), not at the continuous 2 max Re λ = 0.00837: the scheme's
/// mode maps M_j have eigenvalues 1 + δt κ with κ² + (a_j + δt b_j)κ + b_j = 0, a shift O(δt)
/// of the linear coefficient, which at δt = 0.01 lowers this slow rate by 7%. By t = 600 the
/// exact log-slope of E[V] is within 0.5% of the scheme's asymptotic rate (asserted), and the
/// test asserts that its SE is small enough to tell the two rates apart (the continuous rate is
/// more than 2z SE away, so a simulation growing at 2 max Re λ would fail it).
#[test]
fn fig3_speed_variance_grows_at_the_schemes_rate() {
    let model = fig3();
    let s = continuous::stability(&model);
    assert!(!s.stable && s.max_re_lambda > 0.0 && !s.sufficient.unwrap().holds);
    let dt = 0.01;
    let grid = TimeGrid::new(dt, 1000.0, 200.0).unwrap();
    let replicas = 128u64;
    let run = simulate(model, grid, None, 51, replicas, true);
    let (i1, i2) = (3, 5);
    let (t1, t2) = (grid.record_time(i1), grid.record_time(i2));
    assert_eq!((t1, t2), (600.0, 1000.0));
    let (v1, v2) = (run.values(i1, "speed_variance"), run.values(i2, "speed_variance"));
    assert!(v1.len() == replicas as usize && v2.iter().all(|v| v.is_finite()));
    let (m1, m2) = (mean_se(&v1).0, mean_se(&v2).0);
    let rate = (m2 / m1).ln() / (t2 - t1);
    let d: Vec<f64> = v1.iter().zip(&v2).map(|(a, b)| b / m2 - a / m1).collect();
    let se = mean_se(&d).1 / (t2 - t1);

    let tr = euler_maruyama::transient(&model, &grid, model.uniform_speed());
    let exact = (tr.speed_variance[i2] / tr.speed_variance[i1]).ln() / (t2 - t1);
    let asymptotic = 2.0 * euler_maruyama::growth_rate(&model, dt);
    let continuous = 2.0 * s.max_re_lambda;
    assert!((exact / asymptotic - 1.0).abs() < 5e-3, "exact slope {exact} vs {asymptotic}");
    assert!((asymptotic / continuous - 1.0 + 0.073).abs() < 0.005, "7% below the continuous");
    let z = z_crit(ALPHA, 1);
    assert!(
        (rate - exact).abs() < z * se,
        "growth rate {rate} ± {se} vs the scheme's {exact} (asymptotic {asymptotic}, \
         continuous {continuous})"
    );
    assert!((continuous - exact).abs() > 2.0 * z * se, "SE {se} cannot tell the rates apart");
}

/// p̄ of Fig. 3 converges although V diverges: at δt = 0.01, T = 12 (Var p̄ relaxes as
/// e^{−2γt} = e^{−24}), 6000 replicas (seed 53), E p̄(T) = (L/N − ℓ)/T = 2.05 (CLT z),
/// Var p̄(T) = σ²/(Nγ(2 − γδt)) (χ² law, Wilson–Hilferty) and the KS distance of p̄(T) to the
/// paper's N(2.05, σ²/(2γN)) below the DKW bound plus the exact-vs-paper KS distance; 3 checks
/// at α/3 each, α = 10⁻⁴. The deviations meanwhile have no limit (scheme_stationary says so).
#[test]
fn fig3_mean_speed_still_converges() {
    let model = fig3();
    let dt = 0.01;
    let grid = TimeGrid::new(dt, 12.0, 12.0).unwrap();
    let replicas = 6000u64;
    let run = simulate(model, grid, None, 53, replicas, true);
    let st = euler_maruyama::stationary(&model, dt);
    assert!(st.speed_variance.is_none(), "no limit of the deviations");
    let (x, v) = (st.mean_speed.unwrap(), st.mean_speed_variance.unwrap());
    assert!((x - 2.05).abs() < 1e-12 && (v - 1.0 / (20.0 * (2.0 - dt))).abs() < 1e-15);
    let tr = euler_maruyama::transient(&model, &grid, 2.05);
    assert!((tr.mean_speed_variance[1] - v).abs() < 1e-9 * v, "past the transient");
    let z = z_crit(ALPHA, 3);
    let m = run.at(1, "mean_speed");
    let zm = mean_z(m, x);
    assert!(zm.abs() < z, "E p̄(T) = {} ± {} vs {x}: z = {zm}", m.mean(), m.std_error());
    let zv = variance_z(m.variance(), v, m.count());
    assert!(zv.abs() < z, "Var p̄(T) = {} vs {v}: z = {zv}", m.variance());
    let paper = 1.0 / (2.0 * 20.0);
    let crit = ks_crit(ALPHA / 3.0, replicas as usize) + ks_between_normals(paper, v);
    let d = ks_normal(&run.values(1, "mean_speed"), 2.05, paper);
    assert!(d < crit, "KS of p̄(T) to N(2.05, σ²/(2γN)): {d} >= {crit}");
}
