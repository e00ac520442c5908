//! The general model class through the library (issue 12, the engine): the perturbed start,
//! Bando's optimal-velocity model, the linearised rates at σ = 0, the small-noise limit and
//! the collision watch. Models are built in code (phcf_core), the theory is phcf_theory's on
//! `model.linearised()`.

use crate::weak_common::threads;
use phcf_core::{Control, Model, Potential, Scheme, SpeedFunction, State, TimeGrid};
use phcf_ensemble::{Accumulator, BlockRows, Ensemble, Hooks, Predictions};
use std::sync::atomic::AtomicBool;

/// Bando's function of the 1995 paper, V(h) = tanh(h − 2) + tanh(2).
fn bando_1995() -> SpeedFunction {
    SpeedFunction::bando(2.0, 2.0, 1.0).unwrap()
}

/// The ensemble of `model` on `grid` (collision gap: the model's default).
fn ensemble(model: Model, grid: TimeGrid, replicas: u64, seed: u64) -> Ensemble {
    Ensemble {
        model,
        grid,
        initial_speed: None,
        perturbation: None,
        seed,
        replicas,
        stationary_from: grid.horizon() / 2.0,
        trajectories: 0,
        per_replica: true,
    }
}

/// The predictions of an ensemble of a nonlinear model: those of its linearisation (the
/// estimators only need their shapes here).
fn predictions(ens: &Ensemble) -> Predictions {
    let linear = Ensemble { model: ens.model.linearised().unwrap(), ..ens.clone() };
    Predictions::new(&linear)
}

/// Runs `ens`; returns the accumulator and the per-replica rows (`[replica][record]`).
fn run(ens: &Ensemble) -> (Accumulator, Vec<Vec<[f64; 6]>>) {
    let pred = predictions(ens);
    let mut acc = Accumulator::new(ens, &pred, 0..ens.blocks());
    let mut rows: Vec<Vec<[f64; 6]>> = vec![Vec::new(); ens.replicas as usize];
    let mut sink = |b: &BlockRows| -> Result<(), String> {
        for r in &b.replicas {
            rows[r.replica as usize].push(r.values);
        }
        Ok(())
    };
    let hooks = Hooks { progress: &|_| {}, cancel: &AtomicBool::new(false), rows: &mut sink };
    phcf_ensemble::run(ens, &pred, threads(), &mut acc, hooks).expect("the ensemble runs");
    (acc, rows)
}

/// `Ensemble::perturbation` starts every replica from `State::perturbed`: at σ = 0 every
/// replica's observables at every record are those of `Scheme::step` run from it (exactly:
/// the same operations), for bando and for the log barrier.
#[test]
fn the_runner_starts_from_the_perturbed_state() {
    let bando = Control::feedback(1.0, bando_1995()).unwrap();
    let m = Model::new(10, 25.0, 0.0, 0.0, 0.0, bando).unwrap();
    let barrier = Potential::log_barrier(0.3, 1.0).unwrap();
    for model in [m, m.with_potential(barrier).unwrap()] {
        let grid = TimeGrid::new(0.01, 2.0, 0.5).unwrap();
        let mut ens = ensemble(model, grid, 10, 1);
        ens.perturbation = Some((2, 0.3));
        let (_, rows) = run(&ens);
        let mut s = State::perturbed(&model, None, 2, 0.3).unwrap();
        let scheme = Scheme::new(&model, grid.dt());
        let xi = vec![0.0; 10];
        for record in 0..grid.records() {
            if record > 0 {
                for _ in 0..grid.record_every() {
                    scheme.step(&mut s, &xi);
                }
            }
            let want = phcf_core::Observables::of(&model, &s).to_array();
            for (r, replica) in rows.iter().enumerate() {
                assert_eq!(replica[record], want, "replica {r}, record {record}");
            }
        }
        assert!(rows[0][0][2] > 0.0, "the start is perturbed");
    }
}
