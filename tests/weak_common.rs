//! Shared machinery of the weak-convergence suite (`weak_*` modules): ensembles run through the
//! library, critical values derived from a false-alarm probability, and the test statistics.
//!
//! Every statistical test of the suite has a total false-alarm probability of at most
//! [`ALPHA`] = 10⁻⁴, split by Bonferroni over its checks (record times × quantities), and a
//! fixed seed. The bounds are:
//! - a mean over R independent replicas: |m̂ − θ| ≤ z·SE, SE = s/√R, with z = Φ⁻¹(1 − α/2)
//!   (the central limit theorem; the replicas are i.i.d. with finite variance);
//! - the sample variance s² of a Gaussian quantity (p̄ is exactly Gaussian: the scheme is
//!   linear with Gaussian increments): (R − 1)s²/v ~ χ²_{R−1}, turned into a standard normal by
//!   the Wilson–Hilferty transform; for R ≥ 1000 and |z| ≤ 4.9 the exact χ² tails are 0–1.1%
//!   smaller than the normal tails (checked with mpmath), so the stated α is conservative;
//! - a Kolmogorov–Smirnov distance: the Dvoretzky–Kiefer–Wolfowitz–Massart inequality
//!   P(D_R > ε) ≤ 2e^{−2Rε²}, valid for every R (no asymptotics).

use phcf_core::{Integrator, Model, OBSERVABLES, TimeGrid};
use phcf_ensemble::{Accumulator, BlockRows, Ensemble, Hooks, Moments, Predictions, normal_cdf};
use phcf_theory::Transient;
use std::sync::atomic::AtomicBool;

/// The false-alarm probability of every statistical test of the suite.
pub const ALPHA: f64 = 1e-4;

/// The index of an observable in [`OBSERVABLES`].
pub fn obs(name: &str) -> usize {
    OBSERVABLES.iter().position(|o| *o == name).unwrap_or_else(|| panic!("observable {name}"))
}

/// Φ⁻¹(p) for 0 < p < 1, by bisection on the library's Φ (erfc from libm): 200 halvings of
/// [−40, 40] reach the resolution of f64.
pub fn normal_quantile(p: f64) -> f64 {
    assert!(p > 0.0 && p < 1.0, "p = {p}");
    let (mut lo, mut hi) = (-40.0f64, 40.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if normal_cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The two-sided critical value of one of `checks` Bonferroni-split checks at total level
/// `alpha`: Φ⁻¹(1 − α/(2·checks)).
pub fn z_crit(alpha: f64, checks: usize) -> f64 {
    // 1 − p loses digits for tiny p; use the symmetry Φ⁻¹(1 − p) = −Φ⁻¹(p).
    -normal_quantile(alpha / (2.0 * checks as f64))
}

/// The DKW–Massart critical KS distance at level `alpha` for `n` values: √(ln(2/α)/(2n)).
pub fn ks_crit(alpha: f64, n: usize) -> f64 {
    ((2.0 / alpha).ln() / (2.0 * n as f64)).sqrt()
}

/// The KS distance sup_x |F_n(x) − F(x)| of `values` to the normal law N(mean, var).
pub fn ks_normal(values: &[f64], mean: f64, var: f64) -> f64 {
    let mut v: Vec<f64> = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    let sd = var.sqrt();
    v.iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = normal_cdf((x - mean) / sd);
            (f - i as f64 / n).max((i + 1) as f64 / n - f)
        })
        .fold(0.0, f64::max)
}

/// The KS distance between two normal laws with the same mean, sd ratio r = sd₂/sd₁:
/// sup_u |Φ(u) − Φ(u/r)| (a deterministic term added to a KS bound by the triangle inequality
/// when the reference law differs from the exact one).
pub fn ks_between_normals(var1: f64, var2: f64) -> f64 {
    let r = (var2 / var1).sqrt();
    (0..=8000)
        .map(|i| i as f64 * 1e-3)
        .map(|u| (normal_cdf(u) - normal_cdf(u / r)).abs())
        .fold(0.0, f64::max)
}

/// The Wilson–Hilferty z of a sample variance `s2` of `n` Gaussian values against the true
/// variance `v`: with k = n − 1 and x = s²/v (so kx ~ χ²_k),
/// z = (x^{1/3} − (1 − 2/(9k)))/√(2/(9k)) ~ N(0, 1).
pub fn variance_z(s2: f64, v: f64, n: u64) -> f64 {
    let k = (n - 1) as f64;
    let c = 2.0 / (9.0 * k);
    ((s2 / v).cbrt() - (1.0 - c)) / c.sqrt()
}

/// z = (estimate − theory)/SE of the mean of a [`Moments`].
pub fn mean_z(m: &Moments, theory: f64) -> f64 {
    (m.mean() - theory) / m.std_error()
}

/// An ensemble run through the library.
pub struct Run {
    /// Its moments per record time and observable.
    pub acc: Accumulator,
    /// Per-replica observables, `[record][replica][observable]`, when asked for.
    pub replicas: Vec<Vec<[f64; 6]>>,
}

impl Run {
    /// The moments of observable `name` at record `record`.
    pub fn at(&self, record: usize, name: &str) -> &Moments {
        self.acc.at(record, obs(name))
    }

    /// The values of observable `name` of every replica at record `record`.
    pub fn values(&self, record: usize, name: &str) -> Vec<f64> {
        let k = obs(name);
        self.replicas[record].iter().map(|v| v[k]).collect()
    }
}

/// At every record time after 0, E[V(t)], E[G(t)], E[p̄(t)] (CLT z of the replica mean) and
/// Var[p̄(t)] (χ² law of the sample variance of the Gaussian p̄, Wilson–Hilferty) of `run` (each
/// record with `replicas` finite values) against `theory`, at the critical value `z`; `what`
/// names the case and `label` the theory in the messages. Returns the largest
/// |other − theory|/SE of E[V] and E[G] over the record times: how far the moments `other` lie
/// from what the test accepts (its power against them).
pub fn check_moments(
    run: &Run,
    replicas: u64,
    theory: &Transient,
    other: &Transient,
    z: f64,
    what: &str,
    label: &str,
) -> f64 {
    let mut power = 0.0f64;
    for (i, &t) in theory.times.iter().enumerate().skip(1) {
        for (name, expected) in [
            ("speed_variance", theory.speed_variance[i]),
            ("gap_variance", theory.gap_variance[i]),
            ("mean_speed", theory.mean_speed[i]),
        ] {
            let m = run.at(i, name);
            assert_eq!(m.count(), replicas);
            let zm = mean_z(m, expected);
            assert!(
                zm.abs() < z,
                "{what} t = {t}: E[{name}] = {} ± {} vs {label} {expected}: z = {zm}",
                m.mean(),
                m.std_error()
            );
        }
        let m = run.at(i, "mean_speed");
        let zv = variance_z(m.variance(), theory.mean_speed_variance[i], m.count());
        assert!(
            zv.abs() < z,
            "{what} t = {t}: Var p̄ = {} vs {label} {}: z = {zv}",
            m.variance(),
            theory.mean_speed_variance[i]
        );
        let (v, g) = (run.at(i, "speed_variance"), run.at(i, "gap_variance"));
        let pv = (other.speed_variance[i] - theory.speed_variance[i]).abs() / v.std_error();
        let pg = (other.gap_variance[i] - theory.gap_variance[i]).abs() / g.std_error();
        power = power.max(pv).max(pg);
    }
    power
}

/// The worker threads of a test: the machine's cores.
pub fn threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Runs `replicas` replicas of `model` on `grid` from the uniform start at speed `p0` (None:
/// the uniform-flow speed) with `seed`, keeping per-replica observables if `per_replica`.
pub fn simulate(
    model: Model,
    grid: TimeGrid,
    p0: Option<f64>,
    seed: u64,
    replicas: u64,
    per_replica: bool,
) -> Run {
    let ens =
        test_ensemble(Integrator::EulerMaruyama, model, grid, p0, seed, replicas, per_replica);
    simulate_ensemble(&ens)
}

/// The ensemble of [`simulate`] under the integrator `scheme` (run it with
/// [`simulate_ensemble`]): the collision gap the model's default, the window at the horizon.
pub fn test_ensemble(
    scheme: Integrator,
    model: Model,
    grid: TimeGrid,
    p0: Option<f64>,
    seed: u64,
    replicas: u64,
    per_replica: bool,
) -> Ensemble {
    Ensemble::new(model, grid, seed, replicas)
        .unwrap()
        .with_initial_speed(p0)
        .with_collision_gap(model.default_collision_gap())
        .with_stationary_from(grid.horizon())
        .with_per_replica(per_replica)
        .with_integrator(scheme)
}

/// Runs `ens` on the machine's cores, keeping its per-replica observables if it keeps them.
pub fn simulate_ensemble(ens: &Ensemble) -> Run {
    let grid = *ens.grid();
    let pred = Predictions::new(ens);
    let mut acc = Accumulator::new(ens, &pred, 0..ens.blocks());
    let mut per: Vec<Vec<[f64; 6]>> =
        vec![Vec::new(); if ens.per_replica() { grid.records() } else { 0 }];
    let mut sink = |rows: &BlockRows| -> Result<(), String> {
        for r in &rows.replicas {
            let record = (r.t / grid.dt() / grid.record_every() as f64).round() as usize;
            per[record].push(r.values);
        }
        Ok(())
    };
    let hooks = Hooks { progress: &|_| {}, cancel: &AtomicBool::new(false), rows: &mut sink };
    phcf_ensemble::run(ens, &pred, threads(), &mut acc, hooks).expect("the ensemble runs");
    assert!(acc.is_complete());
    Run { acc, replicas: per }
}

/// The mean and the standard error of the mean of `xs`.
pub fn mean_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (v / n).sqrt())
}
