//! Statistical: a linear mixed fleet (three classes of the linear closed loop with different
//! γ, T, ℓ and σ, one with a quenched list of time gaps) simulated by the per-vehicle kernels
//! against the exact moments of the paper's scheme on the dense mixed ring
//! (phcf_theory::mixed: the one-step map of the deviations at the equilibrium, stepped a record
//! interval at a time) at every record time: for each class and for the whole ring, E p̄_C
//! and E V_C (CLT z of the replica mean) and Var p̄_C (the χ² law of the sample variance of the
//! Gaussian p̄_C, Wilson–Hilferty). False-alarm probability [`ALPHA`] over all checks
//! (Bonferroni). Negative control: the same checks against the moments of the fleet with the
//! automated class's σ set to the humans' must fail.

use crate::weak_common::*;
use phcf_core::{Control, Fleet, Model, State, TimeGrid, Vehicle};
use phcf_ensemble::{Accumulator, Ensemble, Hooks, Predictions};
use phcf_theory::mixed::{Clock, Ring};
use std::sync::atomic::AtomicBool;

/// N = 12: humans (γ = 1, T = 1, ℓ = 5, σ = 1), automated (γ = 2, T per vehicle, ℓ = 4,
/// σ = 0.3), trucks (γ = 0.7, T = 1.8, ℓ = 7, σ = 0.6), interleaved.
fn fleet(automated_sigma: f64) -> Fleet {
    let human = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    let truck = Control::closed_loop(0.7, 1.8, 7.0).unwrap();
    let gaps = [1.1, 1.3, 1.6];
    let classes = [0, 0, 1, 0, 2, 0, 1, 0, 0, 2, 1, 0];
    let mut automated = 0;
    let vehicles = classes
        .iter()
        .map(|&c| match c {
            0 => Vehicle { class: 0, control: human, sigma: 1.0 },
            1 => {
                let t = gaps[automated];
                automated += 1;
                let control = Control::closed_loop(2.0, t, 4.0).unwrap();
                Vehicle { class: 1, control, sigma: automated_sigma }
            }
            _ => Vehicle { class: 2, control: truck, sigma: 0.6 },
        })
        .collect();
    Fleet::new(vec!["human".into(), "automated".into(), "truck".into()], vehicles).unwrap()
}

/// The expected class observables at every record time: per class with its members, and for
/// the whole ring, (E p̄_C, Var p̄_C, E V_C), from the start `start`.
fn theory(model: &Model, fleet: &Fleet, grid: &TimeGrid, start: &State) -> Vec<Vec<[f64; 3]>> {
    let n = model.vehicles();
    let ring = Ring::of(model, fleet, None).unwrap();
    let (a, q) =
        ring.record_map(Clock::EulerMaruyama { dt: grid.dt() }, grid.dt(), grid.record_every());
    let rest = ring.rest();
    let mut dev = ring.rest();
    for (i, x) in start.gaps().iter().chain(start.speeds()).enumerate() {
        dev[i] = x - rest[i];
    }
    let mut cov = &q * 0.0;
    let mut groups: Vec<Vec<usize>> =
        (0..fleet.classes().len()).map(|c| fleet.members(c).collect()).collect();
    groups.push((0..n).collect());
    let mut out = Vec::new();
    for i in 0..grid.records() {
        if i > 0 {
            dev = &a * &dev;
            cov = &a * &cov * a.transpose() + &q;
        }
        let row = groups
            .iter()
            .map(|g| {
                let k = g.len() as f64;
                let mu: Vec<f64> = g.iter().map(|&m| rest[n + m] + dev[n + m]).collect();
                let mbar = mu.iter().sum::<f64>() / k;
                let var_mean = g
                    .iter()
                    .flat_map(|&i| g.iter().map(move |&j| (i, j)))
                    .map(|(i, j)| cov[(n + i, n + j)])
                    .sum::<f64>()
                    / (k * k);
                let trace: f64 = g.iter().map(|&m| cov[(n + m, n + m)]).sum();
                let spread: f64 = mu.iter().map(|m| (m - mbar) * (m - mbar)).sum();
                let ev = (trace - k * var_mean + spread) / (k - 1.0);
                [mbar, var_mean, ev]
            })
            .collect();
        out.push(row);
    }
    out
}

/// The z of every check of `acc` against `theory` (per record ≥ 1: per class and the ring,
/// the mean and the variance of p̄_C and the mean of V_C).
fn zs(acc: &Accumulator, fleet: &Fleet, theory: &[Vec<[f64; 3]>]) -> Vec<(String, f64)> {
    let c = acc.classes();
    let find = |name: &str| c.names().iter().position(|x| x == name).unwrap();
    let mut out = Vec::new();
    for (i, row) in theory.iter().enumerate().skip(1) {
        for (g, [mean, var, ev]) in row.iter().enumerate() {
            let (m, v) = match fleet.classes().get(g) {
                Some(name) => (
                    c.at(i, find(&format!("mean_speed[{name}]"))),
                    c.at(i, find(&format!("speed_variance[{name}]"))),
                ),
                None => (acc.at(i, obs("mean_speed")), acc.at(i, obs("speed_variance"))),
            };
            let label = fleet.classes().get(g).map_or("ring", String::as_str);
            out.push((format!("record {i} E p̄[{label}]"), mean_z(m, *mean)));
            out.push((
                format!("record {i} Var p̄[{label}]"),
                variance_z(m.variance(), *var, m.count()),
            ));
            out.push((format!("record {i} E V[{label}]"), mean_z(v, *ev)));
        }
    }
    out
}

#[test]
fn a_linear_mixed_fleet_has_the_exact_moments_of_the_scheme_at_every_record_time() {
    let human = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    let model = Model::new(12, 90.0, 0.5, 0.6, 1.0, human).unwrap();
    let grid = TimeGrid::new(0.01, 4.0, 0.5).unwrap();
    let mixed = fleet(0.3);
    let replicas = 4000;
    let ens = Ensemble::new(model, grid, 2024, replicas)
        .unwrap()
        .with_perturbation(Some((1, 0.8)))
        .with_stationary_from(2.0)
        .with_fleet(Some(mixed.clone()));
    let start = ens.start().unwrap();
    let pred = Predictions::new(&ens);
    let mut acc = Accumulator::new(&ens, &pred, 0..ens.blocks());
    let hooks = Hooks { progress: &|_| {}, cancel: &AtomicBool::new(false), rows: &mut |_| Ok(()) };
    phcf_ensemble::run(&ens, &pred, threads(), &mut acc, hooks).unwrap();
    let exact = zs(&acc, &mixed, &theory(&model, &mixed, &grid, &start));
    let z = z_crit(ALPHA, exact.len());
    let max = exact.iter().map(|(_, z)| z.abs()).fold(0.0, f64::max);
    eprintln!("weak_fleet: {} checks, max |z| = {max:.2}, critical {z:.2}", exact.len());
    for (what, zi) in &exact {
        assert!(zi.abs() < z, "{what}: z = {zi} (critical {z})");
    }
    // Negative control: the automated vehicles with the humans' σ (same equilibrium and start)
    // are rejected by the same checks.
    let wrong = zs(&acc, &mixed, &theory(&model, &fleet(1.0), &grid, &start));
    let worst = wrong.iter().map(|(_, z)| z.abs()).fold(0.0, f64::max);
    eprintln!("weak_fleet: the wrong σ: max |z| = {worst:.1}");
    assert!(worst > z, "the wrong σ passes: max |z| = {worst} < {z}");
}
