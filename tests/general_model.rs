//! The general model class through the library (issue 12, the engine): the perturbed start,
//! Bando's optimal-velocity model, the linearised rates at σ = 0, the small-noise limit and
//! the collision watch. Models are built in code (phcf_core), the theory is phcf_theory's on
//! `model.linearised()`.

use crate::weak_common::threads;
use phcf_core::{Control, Model, Potential, ReplicaStream, Scheme, SpeedFunction, State, TimeGrid};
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
        collision_gap: model.default_collision_gap(),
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

/// The collision state of one replica computed in the test from its per-step states
/// (`ReplicaStream` + `Scheme::step`, the minimum gap taken here from the state): the first
/// step with a gap below `c` (or at contact), and the step of the contact (gap ≤ d), if any.
fn collisions_by_hand(ens: &Ensemble, r: u32, c: f64, d: f64) -> (Option<u64>, Option<u64>) {
    let scheme = Scheme::new(&ens.model, ens.grid.dt());
    let mut s = ens.start().unwrap();
    let mut stream = ReplicaStream::new(ens.seed, r);
    let mut xi = vec![0.0; ens.model.vehicles()];
    let mut first = None;
    for k in 0..=ens.grid.steps() {
        if k > 0 {
            stream.fill_step(&mut xi);
            scheme.step(&mut s, &xi);
        }
        let m = s.gaps().iter().copied().fold(f64::INFINITY, f64::min);
        if first.is_none() && (m < c || m <= d) {
            first = Some(k);
        }
        if m <= d {
            return (first, Some(k));
        }
    }
    (first, None)
}

/// collision_probability, earliest_collision_time and collided_replicas of the runner against
/// an independent count from the per-step states of every replica: equal exactly (the same
/// states), for the paper's closed loop (collision gap 5.6, above ℓ = 5) and for a weak log
/// barrier that the explicit step overshoots (κ = 0.02, d = 5.5 < L/N = 7.05, collision gap
/// 5.8), to t = 20. A collided replica contributes its records before the contact only, and nothing to
/// the estimators; the binomial standard error is √(p(1 − p)/R).
#[test]
fn collisions_match_an_independent_count_from_per_step_states() {
    let closed = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    let model = Model::new(7, 7.05 * 7.0, 0.5, 1.0, 1.0, closed).unwrap();
    let barrier = model.with_potential(Potential::log_barrier(0.02, 5.5).unwrap()).unwrap();
    for (model, c, d) in [(model, 5.6, f64::NEG_INFINITY), (barrier, 5.8, 5.5)] {
        let grid = TimeGrid::new(0.01, 20.0, 0.5).unwrap();
        let mut ens = ensemble(model, grid, 150, 11);
        ens.collision_gap = c;
        let (acc, rows) = run(&ens);
        let e = &acc.estimators;
        let (mut count, mut earliest, mut contacts) = (0u64, f64::INFINITY, 0u64);
        for r in 0..ens.replicas as u32 {
            let (first, contact) = collisions_by_hand(&ens, r, c, d);
            if let Some(k) = first {
                count += 1;
                earliest = earliest.min(grid.time(k));
            }
            let records = match contact {
                Some(k) => {
                    contacts += 1;
                    // The records at steps before the contact.
                    k.div_ceil(grid.record_every()) as usize
                }
                None => grid.records(),
            };
            assert_eq!(
                rows[r as usize].len(),
                records,
                "{}: replica {r}",
                model.potential().name()
            );
        }
        let name = model.potential().name();
        assert!(0 < count && count < ens.replicas, "{name}: {count} collisions, the test can fail");
        assert_eq!(e.replicas, ens.replicas);
        assert_eq!((e.collisions, e.earliest_collision), (count, earliest), "{name}");
        assert_eq!(e.collided, contacts, "{name}");
        if d.is_finite() {
            assert!(0 < contacts && contacts < ens.replicas, "{name}: {contacts} contacts");
        }
        let rows = phcf_ensemble::summary(e, &predictions(&ens));
        let get = |q: &str| rows.iter().find(|r| r.quantity == q).unwrap().clone();
        let p = count as f64 / ens.replicas as f64;
        let row = get("collision_probability");
        assert_eq!((row.estimate, row.theory), (p, None));
        assert_eq!(row.std_error, (p * (1.0 - p) / ens.replicas as f64).sqrt());
        assert_eq!(get("earliest_collision_time").estimate, earliest);
        assert_eq!(get("collided_replicas").estimate, contacts as f64);
        // Collided replicas are not in the estimators, nor in the last record.
        assert_eq!(e.window_speed_variance.count, ens.replicas - contacts - e.diverged);
        assert_eq!(acc.at(grid.records() - 1, 0).count, ens.replicas - contacts - e.diverged);
    }
}

/// The collision state (collisions, contacts, their earliest times, the replica count) goes
/// through checkpoints and shards exactly: the full run, encoded and decoded, and the blocks
/// of two shards (0..2 and 2..5) simulated apart, encoded, decoded and folded in block order
/// (as `phcf merge` does) give the bytes of the single run, for a weak log barrier with
/// contacts.
#[test]
fn shards_and_checkpoints_carry_the_collision_state_exactly() {
    use phcf_ensemble::{decode_accumulator, encode_accumulator, simulate_block};
    let closed = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    let model = Model::new(7, 7.05 * 7.0, 0.5, 1.0, 1.0, closed).unwrap();
    let model = model.with_potential(Potential::log_barrier(0.02, 5.5).unwrap()).unwrap();
    let mut ens = ensemble(model, TimeGrid::new(0.01, 20.0, 0.5).unwrap(), 300, 4);
    (ens.collision_gap, ens.per_replica) = (5.8, false);
    let pred = predictions(&ens);
    let through_bytes = |acc: &Accumulator| {
        let bytes = encode_accumulator(acc);
        let (back, rest) = decode_accumulator(&bytes).unwrap();
        assert!(rest.is_empty() && encode_accumulator(&back) == bytes);
        back
    };
    let mut full = Accumulator::new(&ens, &pred, 0..ens.blocks());
    let hooks = Hooks { progress: &|_| {}, cancel: &AtomicBool::new(false), rows: &mut |_| Ok(()) };
    phcf_ensemble::run(&ens, &pred, threads(), &mut full, hooks).unwrap();
    let full = through_bytes(&full);
    let e = &full.estimators;
    assert!(e.collided > 0 && e.collisions > e.collided && e.collisions < ens.replicas);
    let shards = [0..2, 2..ens.blocks()];
    let parts: Vec<Accumulator> = shards
        .into_iter()
        .flat_map(|blocks| {
            blocks.map(|b| through_bytes(&simulate_block(&ens, &pred, b, &|_| {}).0))
        })
        .collect();
    let mut merged = Accumulator::new(&ens, &pred, 0..ens.blocks());
    parts.iter().for_each(|b| merged.merge(b));
    assert!(encode_accumulator(&merged) == encode_accumulator(&full));
}

/// An independent implementation of Bando et al.'s optimal-velocity model (Phys. Rev. E 51
/// (1995) 1035), dx_n/dt = v_n, dv_n/dt = a [V(x_{n+1} − x_n) − v_n] + σ dW_n/dt with
/// V(h) = tanh(h − 2) + tanh(2) (std's tanh) on a ring of length L, positions on the real
/// line, discretised by the seed's scheme (Euler–Maruyama for v, then x with the new v).
struct Bando1995 {
    a: f64,
    sigma: f64,
    length: f64,
    x: Vec<f64>,
    v: Vec<f64>,
}

impl Bando1995 {
    fn step(&mut self, dt: f64, xi: &[f64]) {
        let n = self.x.len();
        let ov = |h: f64| (h - 2.0).tanh() + 2.0f64.tanh();
        let headway = |i: usize| {
            if i + 1 < n { self.x[i + 1] - self.x[i] } else { self.length + self.x[0] - self.x[i] }
        };
        let v: Vec<f64> = (0..n)
            .map(|i| {
                self.v[i]
                    + self.a * (ov(headway(i)) - self.v[i]) * dt
                    + self.sigma * dt.sqrt() * xi[i]
            })
            .collect();
        for (x, v) in self.x.iter_mut().zip(&v) {
            *x += dt * v;
        }
        self.v = v;
    }
}

/// With α = β = 0 and bando's V of 1995 (v_max = 2, h_c = 2, w = 1) the model is Bando's
/// optimal-velocity model with sensitivity a = γ. On a ring of N = 20, L = 40 (h* = 2,
/// V'(h*) = 1) the uniform flow is unstable for a = 1 < V'(h*)(1 + cos 2π/N) = 1.95 (jams
/// form) and stable for a = 2.5. At every step of 2·10⁴ steps of δt = 0.01 (σ = 0.1, from a
/// perturbed start) the kernel's one-step map equals the independent one from the kernel's
/// state, to 1e-13 relative to 1 + max|x_n| (the tanh's differ by ≤ 4 ulp, (h − h_c)/w by one
/// rounding, the positions by the rounding of their sums); over the whole stable run the two
/// trajectories agree to 1e-10 (the rounding differences do not grow in a stable flow).
#[test]
fn bando_is_the_optimal_velocity_model_of_1995() {
    for (a, stable) in [(1.0, false), (2.5, true)] {
        let control = Control::feedback(a, bando_1995()).unwrap();
        let model = Model::new(20, 40.0, 0.0, 0.0, 0.1, control).unwrap();
        let dt = 0.01;
        let scheme = Scheme::new(&model, dt);
        let mut s = State::perturbed(&model, None, 1, 0.1).unwrap();
        let mut stream = ReplicaStream::new(7, 0);
        let mut xi = vec![0.0; 20];
        let mut positions = Vec::new();
        s.positions_into(&mut positions);
        let mut alone =
            Bando1995 { a, sigma: 0.1, length: 40.0, x: positions.clone(), v: s.speeds().to_vec() };
        let mut worst = 0.0f64;
        for k in 0..20_000 {
            stream.fill_step(&mut xi);
            s.positions_into(&mut positions);
            let mut one = Bando1995 { x: positions.clone(), v: s.speeds().to_vec(), ..alone };
            one.step(dt, &xi);
            alone.step(dt, &xi);
            scheme.step(&mut s, &xi);
            s.positions_into(&mut positions);
            let scale = 1.0 + positions.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            for n in 0..20 {
                let (dx, dv) = ((positions[n] - one.x[n]).abs(), (s.speeds()[n] - one.v[n]).abs());
                assert!(
                    dx.max(dv) <= 1e-13 * scale,
                    "a = {a}, step {k}, vehicle {n}: {dx:e} {dv:e}"
                );
                worst = worst.max(
                    (positions[n] - alone.x[n]).abs().max((s.speeds()[n] - alone.v[n]).abs())
                        / scale,
                );
            }
        }
        if stable {
            assert!(worst <= 1e-10, "a = {a}: the trajectories part by {worst:e}");
        }
        // The verdict of the linearisation: a jam (gap spread ≫ the start's 0.1) iff unstable.
        let spread = s.gaps().iter().fold(0.0f64, |m, g| m.max((g - 2.0).abs()));
        assert_eq!(spread > 0.5, !stable, "a = {a}: gap spread {spread}");
    }
}
