//! Uncontrolled ring (γ = 0, seed section 3.1): p̄ is a Brownian motion of variance σ²t/N and
//! diverges, while the deviation process (Δq, p − p̄) converges to a Gaussian law.

use crate::weak_common::*;
use phcf_core::{Control, Model, TimeGrid};
use phcf_theory::{continuous, euler_maruyama};

/// N = 8, L = 30, α = 0.9, β = 1.2, σ = 1.3, every speed 0.4 at t = 0; δt = 0.02 to T = 30,
/// records every 0.5 (60 record times after 0); 10000 replicas, seed 31.
///
/// At each record time t (60 × 4 checks):
/// - Var[p̄(t)] = σ²t/N (exact for the scheme too: the drift telescopes), by the χ² law of the
///   sample variance of the Gaussian p̄ (Wilson–Hilferty);
/// - E[p̄(t)] = 0.4, E[V(t)] and E[G(t)] (gap variance) equal the scheme's exact transient
///   moments, by the CLT z of the replica mean.
///
/// At T, past the transient (the slowest deviation mode decays at 2 max Re λ = −0.70, so the
/// exact transient is within 10⁻³ SE of the limit, asserted):
/// - E[V(T)] and E[G(T)] equal the scheme's stationary moments (the deviation converges);
/// - the KS distance of p̄(T) to N(0.4, σ²T/N) (the Brownian law: p̄ does not converge) and of
///   p₁(T) − p̄(T) to the stationary N(0, Var(p_n − p̄)) of the scheme are below the DKW bound.
///
/// 244 checks at α/244 each (Bonferroni), α = 10⁻⁴ in total.
#[test]
fn uncontrolled_mean_speed_diverges_as_brownian_motion_while_deviations_converge() {
    let (n, sigma, p0) = (8usize, 1.3f64, 0.4f64);
    let model = Model::new(n, 30.0, 0.9, 1.2, sigma, Control::None).unwrap();
    let grid = TimeGrid::new(0.02, 30.0, 0.5).unwrap();
    let replicas = 10_000u64;
    let run = simulate(model, grid, Some(p0), 31, replicas, true);
    let tr = euler_maruyama::transient(&model, &grid, p0);
    let checks = 60 * 4 + 4;
    let z = z_crit(ALPHA, checks);
    let s2n = sigma * sigma / n as f64;
    for i in 1..grid.records() {
        let t = grid.record_time(i);
        let pbar = run.at(i, "mean_speed");
        assert_eq!(pbar.count(), replicas);
        let zv = variance_z(pbar.variance(), s2n * t, pbar.count());
        assert!(
            zv.abs() < z,
            "t = {t}: Var p̄ = {} vs σ²t/N = {}: z = {zv}",
            pbar.variance(),
            s2n * t
        );
        assert!(
            (tr.mean_speed_variance[i] - s2n * t).abs() < 1e-12 * s2n * t,
            "exact for the scheme"
        );
        for (name, theory) in [
            ("mean_speed", p0),
            ("speed_variance", tr.speed_variance[i]),
            ("gap_variance", tr.gap_variance[i]),
        ] {
            let m = run.at(i, name);
            let zm = mean_z(m, theory);
            assert!(
                zm.abs() < z,
                "t = {t}: E[{name}] = {} ± {} vs {theory}: z = {zm}",
                m.mean(),
                m.std_error()
            );
        }
    }

    // The limit of the deviation process, at T.
    let last = grid.records() - 1;
    let st = euler_maruyama::stationary(&model, grid.dt());
    let ct = continuous::stationary(&model);
    assert_eq!((st.mean_speed, ct.mean_speed_variance), (None, None), "p̄ has no limit");
    for (name, limit, transient) in [
        ("speed_variance", st.speed_variance.unwrap(), tr.speed_variance[last]),
        ("gap_variance", st.gap_variance.unwrap(), tr.gap_variance[last]),
    ] {
        let m = run.at(last, name);
        assert!(
            (transient - limit).abs() < 1e-3 * m.std_error(),
            "{name}: T is past the transient"
        );
        let zm = mean_z(m, limit);
        assert!(
            zm.abs() < z,
            "E[{name}(T)] = {} ± {} vs limit {limit}: z = {zm}",
            m.mean(),
            m.std_error()
        );
    }
    let crit = ks_crit(ALPHA / checks as f64, replicas as usize);
    let pbar = run.values(last, "mean_speed");
    let d = ks_normal(&pbar, p0, s2n * grid.horizon());
    assert!(d < crit, "KS of p̄(T) to N(p0, σ²T/N): {d} >= {crit}");
    let dev: Vec<f64> =
        run.values(last, "vehicle_speed").iter().zip(&pbar).map(|(p1, pb)| p1 - pb).collect();
    let rel = st.relative_speed_variance.unwrap();
    assert!((tr.relative_speed_variance[last] - rel).abs() < 1e-9 * rel);
    let d = ks_normal(&dev, 0.0, rel);
    assert!(d < crit, "KS of p₁ − p̄ to its limit N(0, {rel}): {d} >= {crit}");
}
