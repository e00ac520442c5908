//! The ensemble a scenario runs: its model, time grid, seed and replicas with every option the
//! scenario resolves (the start, the perturbation, the collision gap, the stationary window,
//! the integrator, the noise, the theory's transient method, the fleet). The one place it is built, for `phcf run` and its
//! merge, the sweep's cells, the studies and the stability diagram's theory.

use phcf_ensemble::Ensemble;
use phcf_scenario::Scenario;

/// The ensemble of `s`, keeping the trajectories of replicas 0..`trajectories` and, with
/// `per_replica`, every replica's observables.
pub fn run_ensemble(s: &Scenario, trajectories: u64, per_replica: bool) -> Ensemble {
    Ensemble::new(s.model, s.grid, s.seed, s.replicas)
        .expect("the scenario validates ensemble.replicas >= 1")
        .with_initial_speed(s.initial_speed)
        .with_perturbation(s.perturbation)
        .with_collision_gap(s.collision_gap)
        .with_stationary_from(s.stationary_from)
        .with_trajectories(trajectories)
        .with_per_replica(per_replica)
        .with_integrator(s.integrator)
        .with_noise(s.noise)
        .with_transient(s.transient)
        .with_fleet(s.fleet.clone())
}
