//! The general model class through the library (issue 12, the engine): the perturbed start,
//! Bando's optimal-velocity model, the linearised rates at σ = 0, the small-noise limit and
//! the collision watch. Models are built in code (phcf_core), the theory is phcf_theory's on
//! `model.linearised()`.

use crate::util::fig3_ring;
use crate::weak_common::threads;
use phcf_core::{
    Control, EulerMaruyama, Model, Potential, ReplicaStream, SpeedFunction, State, TimeGrid,
};
use phcf_ensemble::{Accumulator, BlockRows, Ensemble, Hooks, Predictions};
use phcf_theory::Complex;
use std::sync::atomic::AtomicBool;

/// Bando's function of the 1995 paper, V(h) = tanh(h − 2) + tanh(2).
fn bando_1995() -> SpeedFunction {
    SpeedFunction::bando(2.0, 2.0, 1.0).unwrap()
}

/// The ensemble of `model` on `grid` (collision gap: the model's default).
fn ensemble(model: Model, grid: TimeGrid, replicas: u64, seed: u64) -> Ensemble {
    Ensemble::new(model, grid, seed, replicas)
        .unwrap()
        .with_collision_gap(model.default_collision_gap())
        .with_stationary_from(grid.horizon() / 2.0)
        .with_per_replica(true)
}

/// The predictions of an ensemble of a nonlinear model: those of its linearisation (the
/// estimators only need their shapes here).
fn predictions(ens: &Ensemble) -> Predictions {
    let linear = ens.clone().with_model(ens.model().linearised().unwrap());
    Predictions::new(&linear)
}

/// Runs `ens`; returns the accumulator and the per-replica rows (`[replica][record]`).
fn run(ens: &Ensemble) -> (Accumulator, Vec<Vec<[f64; 6]>>) {
    let pred = predictions(ens);
    let mut acc = Accumulator::new(ens, &pred, 0..ens.blocks());
    let mut rows: Vec<Vec<[f64; 6]>> = vec![Vec::new(); ens.replicas() as usize];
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
/// replica's observables at every record are those of `EulerMaruyama::step` run from it (exactly:
/// the same operations), for bando and for the log barrier.
#[test]
fn the_runner_starts_from_the_perturbed_state() {
    let bando = Control::feedback(1.0, bando_1995()).unwrap();
    let m = Model::new(10, 25.0, 0.0, 0.0, 0.0, bando).unwrap();
    let barrier = Potential::log_barrier(0.3, 1.0).unwrap();
    for model in [m, m.with_potential(barrier).unwrap()] {
        let grid = TimeGrid::new(0.01, 2.0, 0.5).unwrap();
        let ens = ensemble(model, grid, 10, 1).with_perturbation(Some((2, 0.3)));
        let (_, rows) = run(&ens);
        let mut s = State::perturbed(&model, None, 2, 0.3).unwrap();
        let scheme = EulerMaruyama::new(&model, grid.dt());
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
/// (`ReplicaStream` + `EulerMaruyama::step`, the minimum gap taken here from the state): the first
/// step with a gap below `c` (or at contact), and the step of the contact (gap ≤ d), if any.
fn collisions_by_hand(ens: &Ensemble, r: u32, c: f64, d: f64) -> (Option<u64>, Option<u64>) {
    let scheme = EulerMaruyama::new(ens.model(), ens.grid().dt());
    let mut s = ens.start().unwrap();
    let mut stream = ReplicaStream::new(ens.seed(), r);
    let mut xi = vec![0.0; ens.model().vehicles()];
    let mut first = None;
    for k in 0..=ens.grid().steps() {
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
    let model = fig3_ring(7);
    let barrier = model.with_potential(Potential::log_barrier(0.02, 5.5).unwrap()).unwrap();
    for (model, c, d) in [(model, 5.6, f64::NEG_INFINITY), (barrier, 5.8, 5.5)] {
        let grid = TimeGrid::new(0.01, 20.0, 0.5).unwrap();
        let ens = ensemble(model, grid, 150, 11).with_collision_gap(c);
        let (acc, rows) = run(&ens);
        let e = acc.estimators();
        let (mut count, mut earliest, mut contacts) = (0u64, f64::INFINITY, 0u64);
        for r in 0..ens.replicas() as u32 {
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
        assert!(
            0 < count && count < ens.replicas(),
            "{name}: {count} collisions, the test can fail"
        );
        assert_eq!(e.replicas(), ens.replicas());
        assert_eq!((e.collisions(), e.earliest_collision()), (count, earliest), "{name}");
        assert_eq!(e.collided(), contacts, "{name}");
        if d.is_finite() {
            assert!(0 < contacts && contacts < ens.replicas(), "{name}: {contacts} contacts");
        }
        let rows = phcf_ensemble::summary(e, &predictions(&ens));
        let get = |q: &str| rows.iter().find(|r| r.quantity == q).unwrap().clone();
        let p = count as f64 / ens.replicas() as f64;
        let row = get("collision_probability");
        assert_eq!((row.estimate, row.theory), (p, None));
        assert_eq!(row.std_error, (p * (1.0 - p) / ens.replicas() as f64).sqrt());
        assert_eq!(get("earliest_collision_time").estimate, earliest);
        assert_eq!(get("collided_replicas").estimate, contacts as f64);
        // Collided replicas are not in the estimators, nor in the last record.
        assert_eq!(e.window_speed_variance().count(), ens.replicas() - contacts - e.diverged());
        assert_eq!(acc.at(grid.records() - 1, 0).count(), ens.replicas() - contacts - e.diverged());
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
    let model = fig3_ring(7);
    let model = model.with_potential(Potential::log_barrier(0.02, 5.5).unwrap()).unwrap();
    let ens = ensemble(model, TimeGrid::new(0.01, 20.0, 0.5).unwrap(), 300, 4);
    let ens = ens.with_collision_gap(5.8).with_per_replica(false);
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
    let e = full.estimators();
    assert!(e.collided() > 0 && e.collisions() > e.collided() && e.collisions() < ens.replicas());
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
#[allow(clippy::needless_range_loop)] // vehicle n of three vectors at once
fn bando_is_the_optimal_velocity_model_of_1995() {
    for (a, stable) in [(1.0, false), (2.5, true)] {
        let control = Control::feedback(a, bando_1995()).unwrap();
        let model = Model::new(20, 40.0, 0.0, 0.0, 0.1, control).unwrap();
        let dt = 0.01;
        let scheme = EulerMaruyama::new(&model, dt);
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

/// ẑ_j = (Δq̂_j, p̂_j), mode j of the deviation of `s` from the uniform flow (h*, p*), with
/// phcf_theory's unitary DFT x̂_j = N^{-1/2} Σ_n x_n ω^{-jn}.
fn mode_of(s: &State, h: f64, p: f64, j: usize) -> [Complex<f64>; 2] {
    let n = s.vehicles();
    let mut z = [Complex::new(0.0, 0.0); 2];
    for k in 0..n {
        let w = Complex::from_polar(1.0, -std::f64::consts::TAU * ((j * k) % n) as f64 / n as f64);
        z[0] += w * (s.gaps()[k] - h);
        z[1] += w * (s.speeds()[k] - p);
    }
    z.map(|c| c / (n as f64).sqrt())
}

fn norm2(z: [Complex<f64>; 2]) -> f64 {
    (z[0].norm_sqr() + z[1].norm_sqr()).sqrt()
}

/// The spectral norm of a 2×2 complex matrix A: √λ_max(AᴴA), in closed form.
fn spectral_norm(a: &phcf_theory::modes::ModeMatrix) -> f64 {
    let h = a.adjoint() * a;
    let (tr, det) =
        ((h[(0, 0)] + h[(1, 1)]).re, (h[(0, 0)] * h[(1, 1)] - h[(0, 1)] * h[(1, 0)]).re);
    (0.5 * (tr + (tr * tr - 4.0 * det).max(0.0).sqrt())).sqrt()
}

/// sup |V''| of a speed function (bando: (v_max/2)/w² · max|2 tanh x sech² x| = (v_max/2)/w² ·
/// 4/(3√3); 0 for the affine controls) and sup |U'''| over gaps ≥ h* − D (the barrier's
/// U'''(x) = −2κ/(x − d)³ is largest in magnitude at the smallest gap; 0 for the quadratic).
fn curvatures(model: &Model, h_min: f64) -> (f64, f64) {
    let s_v = match model.control() {
        Control::Feedback { function: SpeedFunction::Bando { max_speed, width, .. }, .. } => {
            0.5 * max_speed / (width * width) * 4.0 / (3.0 * 3f64.sqrt())
        }
        _ => 0.0,
    };
    let s_u = match model.potential() {
        Potential::LogBarrier { barrier, contact } => {
            assert!(h_min > contact, "the bound needs the gaps above d");
            2.0 * barrier / (h_min - contact).powi(3)
        }
        Potential::Quadratic => 0.0,
    };
    (s_v, s_u)
}

/// σ = 0 from a perturbed start (mode j, amplitude ε): the mode of the nonlinear model follows
/// the scheme's one-step map M_j of the linearisation (phcf_theory::euler_maruyama::step on
/// `model.linearised()`), ẑ_j(k) = M_j^k ẑ_j(0), up to the nonlinear correction, which is
/// bounded along the run: with u_i the deviation before step i, the step of the nonlinear
/// model is the linear one plus r_i, whose speed part is δt(a(u_i) − a_lin(u_i)) and gap part
/// δt (ω^j − 1) times that, so ẑ_j(k) − M_j^k ẑ_j(0) = Σ_{i<k} M_j^{k−1−i} r̂_i and
/// |ẑ_j(k) − M_j^k ẑ_j(0)| ≤ Σ_{i<k} ‖M_j^{k−1−i}‖₂ · δt √(1 + 4δt²) ‖a(u_i) − a_lin(u_i)‖₂
/// (|r̂_i| ≤ its 2-norm over vehicles, Parseval), where by Taylor's theorem
/// |a_n − a_lin,n| ≤ ½γ sup|V''| δ_n² + ½ sup|U'''| (δ_n² + δ_{n−1}²) with δ_n = Δq_n − h*
/// (the sups over the gaps visited). That bound is O(ε²) against the mode's O(ε); a rounding
/// allowance of 1e-12 is added. The linearisation itself (a linear model) is run too: there the
/// bound is the rounding allowance alone, which pins the DFT convention. For each case the
/// mode decays (spectral radius ρ_j < 1) or grows (ρ_j > 1) as phcf_theory says: from the
/// middle of the run to its end (when the dominant eigenvalue of M_j has taken over) the
/// nonlinear |ẑ_j| moves that way by more than the sum of the two bounds.
#[test]
fn small_perturbations_follow_the_linearised_scheme() {
    let bando = |gamma| Control::feedback(gamma, bando_1995()).unwrap();
    let closed = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    let barrier = Potential::log_barrier(10.0, 3.0).unwrap();
    let with_barrier =
        Model::new(20, 141.0, 0.5, 1.0, 0.0, closed).unwrap().with_potential(barrier).unwrap();
    let cases = [
        (
            "bando, stable (γ = 2.5)",
            Model::new(20, 40.0, 0.0, 0.0, 0.0, bando(2.5)).unwrap(),
            0.002,
            40.0,
        ),
        (
            "bando, unstable (γ = 1)",
            Model::new(20, 40.0, 0.0, 0.0, 0.0, bando(1.0)).unwrap(),
            0.001,
            20.0,
        ),
        ("log barrier, closed loop", with_barrier, 0.005, 40.0),
        ("its linearisation", with_barrier.linearised().unwrap(), 0.005, 40.0),
    ];
    let dt = 0.01;
    for (name, model, eps, horizon) in cases {
        let linear = model.linearised().unwrap();
        let radius = phcf_theory::euler_maruyama::stability(&linear, dt).spectral_radius;
        let (h, p) = (model.mean_gap(), model.uniform_speed());
        let gamma = model.gamma();
        let steps = (horizon / dt).round() as usize;
        for j in [1, 3] {
            let m = phcf_theory::euler_maruyama::step(&linear, dt, j);
            let mut powers = vec![phcf_theory::modes::ModeMatrix::identity()];
            for _ in 0..steps {
                let next = m * powers[powers.len() - 1];
                powers.push(next);
            }
            let scheme = EulerMaruyama::new(&model, dt);
            let mut s = State::perturbed(&model, None, j, eps).unwrap();
            let z0 = mode_of(&s, h, p, j);
            let mut b = Vec::with_capacity(steps);
            let norms: Vec<f64> = powers.iter().map(spectral_norm).collect();
            let mut middle = (0.0, 0.0);
            let xi = vec![0.0; 20];
            for k in 1..=steps {
                let dev: Vec<f64> = s.gaps().iter().map(|g| g - h).collect();
                let d = dev.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let (s_v, s_u) = curvatures(&model, h - d);
                let sum2: f64 = (0..20)
                    .map(|n| {
                        let prev = dev[(n + 19) % 20];
                        let e = 0.5 * gamma * s_v * dev[n] * dev[n]
                            + 0.5 * s_u * (dev[n] * dev[n] + prev * prev);
                        e * e
                    })
                    .sum();
                b.push(dt * (1.0 + 4.0 * dt * dt).sqrt() * sum2.sqrt());
                scheme.step(&mut s, &xi);
                if k % 100 == 0 || k == steps {
                    let pk = &powers[k];
                    let want = [
                        pk[(0, 0)] * z0[0] + pk[(0, 1)] * z0[1],
                        pk[(1, 0)] * z0[0] + pk[(1, 1)] * z0[1],
                    ];
                    let got = mode_of(&s, h, p, j);
                    let err = norm2([got[0] - want[0], got[1] - want[1]]);
                    let bound: f64 = (0..k).map(|i| norms[k - 1 - i] * b[i]).sum::<f64>() + 1e-12;
                    assert!(
                        err <= bound,
                        "{name}, mode {j}, t = {}: |ẑ − M^k ẑ0| = {err:e} > {bound:e}",
                        k as f64 * dt
                    );
                    if k == steps / 2 {
                        middle = (norm2(got), bound);
                    }
                    if k == steps {
                        let ((mid, mid_bound), now) = (middle, norm2(got));
                        let grows = radius[j] > 1.0;
                        eprintln!(
                            "{name}, mode {j}: ρ_j = {:.6}, |ẑ| {:.3e} → {mid:.3e} → {now:.3e} (bounds {mid_bound:.1e}, {bound:.1e})",
                            radius[j],
                            norm2(z0)
                        );
                        let moved = if grows { now - mid } else { mid - now };
                        assert!(
                            moved > bound + mid_bound,
                            "{name}, mode {j}: moved {moved:e}, bounds {mid_bound:e} + {bound:e}"
                        );
                    }
                }
            }
        }
    }
}

/// The small-noise limit: Var p̄/σ² and E[V]/σ² approach the stationary values of the
/// linearisation (phcf_theory, the scheme's exact window averages on `model.linearised()`, as
/// `Predictions` computes them) as σ → 0, for bando and for the log barrier, by their
/// σ² scaling across σ₁ = 0.02 and σ₂ = 0.05.
///
/// Bando sits at its inflection point h* = h_c = 2 (N = 20, L = 40, α = 0.5, β = 1,
/// γ = 2.5, stable), where V'' = 0 and V − V(h*) is odd in the gap deviation δ: the drift
/// differs from the linearisation's by a cubic remainder. The log barrier is Fig. 3's closed
/// loop with κ = 10, d = 3 (stable; D = h* − d = 4.05): U'(h* + δ) − U'(h*) − U''(h*)δ =
/// −κδ²/(D²(D + δ)), an even remainder whose first-order effect on a second moment vanishes
/// (odd Gaussian moments). In both the remainder is small against the linear drift at the
/// spread of the gaps (∝ σ), so the moments of the nonlinear model divided by σ² are those of
/// the linearisation up to a relative correction r(σ) = cσ² + O(σ⁴), c unknown.
///
/// The test: r₀ = (σ₂²r₁ − σ₁²r₂)/(σ₂² − σ₁²), the intercept of r through the two σ
/// (Richardson extrapolation to σ = 0; r₀ = 0 iff r₁/r₂ = (σ₁/σ₂)², the σ² scaling), must be 0
/// within z·SE₀. Each r_i = estimate/theory − 1 has the SE s_i = SE_i/theory of the mean over
/// 512 replicas (independent window averages; the CLT). Both σ use seed 21, so r₁ and r₂ are
/// correlated; SE₀ = (σ₂²s₁ + σ₁²s₂)/(σ₂² − σ₁²) bounds the SE of r₀ whatever the correlation
/// (the triangle inequality), so the stated α holds. The O(σ⁴) term moves r₀ by
/// O(σ₁²σ₂²) = O(10⁻⁶·c'), far below SE₀. z = Φ⁻¹(1 − α/8) for α = 10⁻⁴ over the 2 models ×
/// 2 quantities (Bonferroni).
///
/// Power (a negative control, asserted): a wrong linearisation of the barrier must give an r₀
/// outside z·SE₀. U'' = α² (the barrier's curvature dropped) cannot even be tried: it is
/// Fig. 3's unstable closed loop, without stationary moments (asserted). The control is
/// therefore a 10 % error in the curvature, U'' = 1.1·(α² + κ/D²), on E[V] (Var p̄ is that
/// of the mean speed, an Ornstein–Uhlenbeck process of rate γ whatever U).
#[test]
fn small_noise_moments_approach_the_linearisation() {
    use crate::weak_common::{ALPHA, z_crit};
    const WRONG: f64 = 1.1;
    let z = z_crit(ALPHA, 4);
    // U'' = α² (the barrier's curvature dropped) is Fig. 3's unstable closed loop: it has no
    // stationary moments at all.
    let plain = Model::new(20, 141.0, 0.5, 1.0, 0.02, Control::closed_loop(1.0, 1.0, 5.0).unwrap());
    let plain = ensemble(plain.unwrap(), TimeGrid::new(0.01, 150.0, 0.5).unwrap(), 512, 21);
    assert_eq!(predictions(&plain).limit_speed_variance(), None, "U'' = α² is unstable");
    let closed = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    let barrier = Potential::log_barrier(10.0, 3.0).unwrap();
    let (s1, s2) = (0.02, 0.05);
    let grid = TimeGrid::new(0.01, 150.0, 0.5).unwrap();
    let setup = |model: Model| {
        ensemble(model, grid, 512, 21).with_stationary_from(50.0).with_per_replica(false)
    };
    // [model][quantity][σ]: (estimate/σ², SE/σ², theory/σ², wrong theory/σ²).
    let mut results = [[[(0.0, 0.0, 0.0, 0.0); 2]; 2]; 2];
    for (k, sigma) in [s1, s2].into_iter().enumerate() {
        let bando = Control::feedback(2.5, bando_1995()).unwrap();
        let bando = Model::new(20, 40.0, 0.5, 1.0, sigma, bando).unwrap();
        let plain = Model::new(20, 141.0, 0.5, 1.0, sigma, closed).unwrap();
        let with_barrier = plain.with_potential(barrier).unwrap();
        for (i, model) in [bando, with_barrier].into_iter().enumerate() {
            let ens = setup(model);
            let pred = predictions(&ens);
            // The negative control's wrong linearisation: the closed loop with a quadratic
            // potential of curvature WRONG·U''(h*) (exactly the linearisation at WRONG = 1).
            let u2 = barrier.second_derivative(0.25, plain.mean_gap());
            let wrong = |f: f64| Model::new(20, 141.0, (f * u2).sqrt(), 1.0, sigma, closed);
            let right = predictions(&setup(wrong(1.0).unwrap()));
            for (a, b) in [
                (right.limit_speed_variance(), pred.limit_speed_variance()),
                (right.limit_mean_speed_variance(), pred.limit_mean_speed_variance()),
            ] {
                let (a, b) = (a.unwrap(), b.unwrap());
                assert!(i == 0 || (a - b).abs() <= 1e-9 * b, "U'' = {u2}: {a} vs {b}");
            }
            let wrong = predictions(&setup(wrong(WRONG).unwrap()));
            let mut acc = Accumulator::new(&ens, &pred, 0..ens.blocks());
            let hooks =
                Hooks { progress: &|_| {}, cancel: &AtomicBool::new(false), rows: &mut |_| Ok(()) };
            phcf_ensemble::run(&ens, &pred, threads(), &mut acc, hooks).unwrap();
            let e = acc.estimators();
            let s2 = sigma * sigma;
            for (q, (m, theory, wrong)) in [
                (
                    e.window_mean_speed_dev2(),
                    pred.limit_mean_speed_variance().unwrap(),
                    wrong.limit_mean_speed_variance().unwrap(),
                ),
                (
                    e.window_speed_variance(),
                    pred.limit_speed_variance().unwrap(),
                    wrong.limit_speed_variance().unwrap(),
                ),
            ]
            .into_iter()
            .enumerate()
            {
                results[i][q][k] = (m.mean() / s2, m.std_error() / s2, theory / s2, wrong / s2);
            }
        }
    }
    let (w1, w2, den) = (s2 * s2, s1 * s1, s2 * s2 - s1 * s1);
    for (i, name) in ["bando", "log-barrier"].into_iter().enumerate() {
        for (q, quantity) in ["Var p̄", "E[V]"].into_iter().enumerate() {
            let [a, b] = results[i][q];
            let intercept = |ta: f64, tb: f64| {
                let (r1, r2) = (a.0 / ta - 1.0, b.0 / tb - 1.0);
                let se = (w1 * a.1 / ta + w2 * b.1 / tb) / den;
                ((w1 * r1 - w2 * r2) / den, se, r1, r2)
            };
            let (r0, se0, r1, r2) = intercept(a.2, b.2);
            eprintln!(
                "{name} {quantity}/σ²: {:.5} ± {:.1e}, {:.5} ± {:.1e}, linearised {:.5}; \
                 r = {r1:.2e}, {r2:.2e}; r₀ = {r0:.2e} ± {se0:.1e} (z = {:.2})",
                a.0,
                a.1,
                b.0,
                b.1,
                a.2,
                r0 / se0
            );
            assert!(
                r0.abs() <= z * se0,
                "{name} {quantity}: r₀ = {r0} ± {se0} (r = {r1}, {r2}): not O(σ²) about the \
                 linearisation"
            );
            if name == "log-barrier" {
                let (r0, se0, r1, r2) = intercept(a.3, b.3);
                eprintln!(
                    "  U'' × {WRONG}: linearised {:.5}; r₀ = {r0:.2e} ± {se0:.1e} (z = {:.1})",
                    a.3,
                    r0 / se0
                );
                // Var p̄ is that of the mean speed, an Ornstein–Uhlenbeck process of rate γ
                // whatever U (the potential forces cancel around the ring): no control there.
                assert!(
                    q == 0 || r0.abs() > z * se0,
                    "{name} {quantity}: the wrong linearisation passes: r₀ = {r0} ± {se0} \
                     (r = {r1}, {r2})"
                );
            }
        }
    }
}
