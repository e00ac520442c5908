//! Tests of [`Baoab`] and [`BaoabGroup`] against a slow, obviously correct reference.
#![allow(clippy::needless_range_loop)] // the reference indexes as the seed's formulas do

use super::*;
use crate::baoab_group::BaoabGroup;
use crate::functions::SpeedFunction;
use crate::isa::Isa;
use crate::rng::ReplicaStream;

/// Dense N×N matrices, row-major.
type Dense = Vec<Vec<f64>>;

fn matmul(a: &Dense, b: &Dense) -> Dense {
    let n = a.len();
    (0..n).map(|i| (0..n).map(|j| (0..n).map(|k| a[i][k] * b[k][j]).sum()).collect()).collect()
}

/// Γ = γI + β·(graph Laplacian of the ring), written entry by entry.
fn friction(model: &Model) -> Dense {
    let n = model.vehicles();
    let (g, b) = (model.gamma(), model.beta());
    let mut m = vec![vec![0.0; n]; n];
    for i in 0..n {
        m[i][i] += g + 2.0 * b;
        m[i][(i + 1) % n] -= b;
        m[i][(i + n - 1) % n] -= b;
    }
    m
}

/// e^{X} by a Taylor series after scaling by 2^-s, then s squarings.
fn expm(x: &Dense) -> Dense {
    let n = x.len();
    let norm = x.iter().map(|r| r.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max);
    let s = (norm.max(1e-300).log2().ceil() + 4.0).max(0.0) as i32;
    let y: Dense = x.iter().map(|r| r.iter().map(|v| v / 2f64.powi(s)).collect()).collect();
    let mut sum: Dense = (0..n).map(|i| (0..n).map(|j| f64::from(i == j)).collect()).collect();
    let mut term = sum.clone();
    for k in 1..30 {
        term = matmul(&term, &y);
        term.iter_mut().flatten().for_each(|v| *v /= k as f64);
        sum.iter_mut().flatten().zip(term.iter().flatten()).for_each(|(a, t)| *a += t);
    }
    for _ in 0..s {
        sum = matmul(&sum, &sum);
    }
    sum
}

/// The dense matrices of the O step, entry (i, j) = c_{|i−j| on the ring} of [`Baoab::entries`].
fn dense_of(b: &Baoab, n: usize) -> (Dense, Dense) {
    let (a, s) = b.entries();
    let k = b.band();
    let entry = |c: &[f64], i: usize, j: usize| {
        let d = (i + n - j) % n;
        let d = d.min(n - d);
        if d > k {
            0.0
        } else if 2 * d == n {
            2.0 * c[d] // stored halved: ±N/2 are the same vehicle
        } else {
            c[d]
        }
    };
    let m = |c: &[f64]| (0..n).map(|i| (0..n).map(|j| entry(c, i, j)).collect()).collect();
    (m(a), m(s))
}

/// The slow reference: positions on the real line, gaps with modular indices and the +L wrap,
/// the force term by term, the O step with the dense matrices p* + A(p − p*) + Sξ.
struct Reference {
    model: Model,
    q: Vec<f64>,
    p: Vec<f64>,
    a: Dense,
    s: Dense,
    target: f64,
}

impl Reference {
    fn gap(&self, n: usize) -> f64 {
        crate::fixtures::line_gap(&self.q, self.model.length(), n)
    }
    fn kick(&mut self, h: f64) {
        let big_n = self.p.len();
        let a2 = self.model.alpha() * self.model.alpha();
        let u = |x: f64| self.model.potential().derivative(a2, x);
        let f: Vec<f64> = (0..big_n)
            .map(|n| {
                let prev = (n + big_n - 1) % big_n;
                let control = match self.model.control() {
                    Control::None => 0.0,
                    Control::OpenLoop { gamma, speed } => gamma * (speed - self.target),
                    Control::ClosedLoop { gamma, time_gap, vehicle_length } => {
                        gamma * ((self.gap(n) - vehicle_length) / time_gap - self.target)
                    }
                    Control::Feedback { gamma, function } => {
                        gamma * (function.value(self.gap(n)) - self.target)
                    }
                };
                u(self.gap(n)) - u(self.gap(prev)) + control
            })
            .collect();
        for n in 0..big_n {
            self.p[n] += h * f[n];
        }
    }
    fn step(&mut self, dt: f64, xi: &[f64]) {
        let big_n = self.p.len();
        self.kick(dt / 2.0);
        for n in 0..big_n {
            self.q[n] += dt / 2.0 * self.p[n];
        }
        let dev: Vec<f64> = self.p.iter().map(|p| p - self.target).collect();
        for n in 0..big_n {
            let relaxed: f64 = (0..big_n).map(|m| self.a[n][m] * dev[m]).sum();
            let noise: f64 = (0..big_n).map(|m| self.s[n][m] * xi[m]).sum();
            self.p[n] = self.target + relaxed + noise;
        }
        for n in 0..big_n {
            self.q[n] += dt / 2.0 * self.p[n];
        }
        self.kick(dt / 2.0);
    }
}

fn models() -> Vec<Model> {
    let (n, l) = (7, 50.0);
    let none = Control::None;
    let open = Control::open_loop(0.3, 1.7).unwrap();
    let closed = Control::closed_loop(0.8, 1.3, 4.0).unwrap();
    let bando = Control::feedback(1.2, SpeedFunction::bando(2.0, 6.0, 1.5).unwrap()).unwrap();
    let sat = Control::feedback(0.9, SpeedFunction::saturated(1.1, 4.0, 3.0).unwrap()).unwrap();
    let mut out: Vec<Model> = [none, open, closed, bando, sat]
        .into_iter()
        .map(|c| Model::new(n, l, 0.7, 0.6, 0.9, c).unwrap())
        .collect();
    let barrier = Potential::log_barrier(0.4, 2.0).unwrap();
    out.push(Model::new(n, l, 0.3, 0.6, 0.9, closed).unwrap().with_potential(barrier).unwrap());
    out.push(Model::new(8, 56.0, 0.0, 0.0, 0.5, bando).unwrap()); // Bando's OV model, N even
    out
}

#[test]
fn o_step_matrices_are_the_exact_ou_step_of_the_friction() {
    // A = e^{−Γh} by scaling and squaring; S S = σ² ∫_0^h e^{−2Γs} ds by Simpson's rule on
    // e^{−2Γs} (smooth: its error is far below the tolerance at 400 panels).
    for model in models() {
        for dt in [0.05, 0.4] {
            let n = model.vehicles();
            let b = Baoab::new(&model, dt);
            let (a, s) = dense_of(&b, n);
            let gamma = friction(&model);
            let scaled =
                |c: f64| gamma.iter().map(|r| r.iter().map(|v| -c * v).collect()).collect();
            let exact = expm(&scaled(dt));
            let panels = 400;
            let mut integral = vec![vec![0.0; n]; n];
            for i in 0..=panels {
                let w = if i == 0 || i == panels {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let e = expm(&scaled(2.0 * dt * i as f64 / panels as f64));
                for (row, er) in integral.iter_mut().zip(&e) {
                    for (x, y) in row.iter_mut().zip(er) {
                        *x += w * y * dt / (3.0 * panels as f64);
                    }
                }
            }
            let ss = matmul(&s, &s);
            let s2 = model.sigma() * model.sigma();
            for i in 0..n {
                for j in 0..n {
                    let what = format!("{model:?} δt = {dt} ({i}, {j})");
                    assert!((a[i][j] - exact[i][j]).abs() < 1e-13, "A {what}");
                    assert!((ss[i][j] - s2 * integral[i][j]).abs() < 1e-10 * s2 * dt, "S² {what}");
                    assert_eq!(s[i][j], s[j][i], "S symmetric {what}");
                }
            }
        }
    }
}

#[test]
fn the_band_drops_only_entries_below_the_rounding() {
    // A long ring at a small step: the entries decay like (βh/π)^k, so K is far below N/2,
    // and every dropped entry (computed here by the DFT formula with `cos`) is below 8 ulp of
    // the diagonal.
    let c = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    let model = Model::new(400, 2820.0, 0.5, 1.0, 1.0, c).unwrap();
    for dt in [0.001, 0.01, 0.1] {
        let b = Baoab::new(&model, dt);
        assert!(b.band() < 40, "δt = {dt}: K = {}", b.band());
        let entry = |k: usize| {
            let (mut a, mut s) = (0.0, 0.0);
            for j in 0..400 {
                let angle = |m: usize| std::f64::consts::TAU * (m % 400) as f64 / 400.0;
                let (aj, sj) = mode_values(&model, dt, 2.0 - 2.0 * angle(j).cos());
                a += aj * angle(j * k).cos() / 400.0;
                s += sj * angle(j * k).cos() / 400.0;
            }
            (a, s)
        };
        let (a0, s0) = entry(0);
        for k in b.band() + 1..=200 {
            let (a, s) = entry(k);
            let ulp = 8.0 * f64::EPSILON;
            assert!(a.abs() <= ulp * a0 && s.abs() <= ulp * s0, "δt = {dt}: entry {k}");
        }
        // The row sums of e^{−Γh} are e^{−γh} (Γ1 = γ1), to rounding, with the band.
        let a = b.entries().0;
        let sum = a[0] + 2.0 * a[1..].iter().sum::<f64>();
        assert!((sum - (-dt).exp()).abs() < 1e-14, "δt = {dt}: Σ a = {sum}");
    }
}

#[test]
fn fast_kernel_and_group_match_the_reference_for_every_model() {
    let dt = 0.05;
    for model in models() {
        let n = model.vehicles();
        let b = Baoab::new(&model, dt);
        let (a, s) = dense_of(&b, n);
        let target = if model.control() == Control::None { 0.0 } else { model.uniform_speed() };
        let mut fast = State::uniform(&model, None).unwrap();
        let mut slow = Reference {
            model,
            q: (0..n).map(|i| i as f64 * model.mean_gap()).collect(),
            p: fast.speeds().to_vec(),
            a,
            s,
            target,
        };
        let mut scratch = b.scratch();
        let mut stream = ReplicaStream::new(5, 1);
        let mut xi = vec![0.0; n];
        let steps = 2000;
        for _ in 0..steps {
            stream.fill_step(&mut xi);
            b.step(&mut fast, &xi, &mut scratch);
            slow.step(dt, &xi);
        }
        let mut positions = Vec::new();
        fast.positions_into(&mut positions);
        let scale = 1.0 + slow.q.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let what = format!("{:?}", model.control());
        for i in 0..n {
            assert!((positions[i] - slow.q[i]).abs() <= 1e-11 * scale, "{what}: q_{i}");
            assert!((fast.speeds()[i] - slow.p[i]).abs() <= 1e-11 * scale, "{what}: p_{i}");
            assert!((fast.gaps()[i] - slow.gap(i)).abs() <= 1e-11 * scale, "{what}: gap {i}");
        }
        // Every lane of a group (8 and 3 lanes, each ISA) is the replica alone, bit for bit.
        for isa in [Isa::Portable, Isa::best()] {
            for lanes in [8, 3] {
                let mut group = BaoabGroup::new(&model, &b, None, 5, 0, lanes).unwrap();
                group.set_isa(isa);
                group.advance(&b, steps / 2);
                group.advance(&b, steps / 2);
                assert_eq!(group.steps_done(), steps);
                assert_eq!(group.state(1), fast, "{what}: lane 1, {lanes} lanes, {isa:?}");
            }
        }
    }
}

/// `model` with σ = 0.
fn quiet(model: &Model) -> Model {
    Model::new(model.vehicles(), model.length(), model.alpha(), model.beta(), 0.0, model.control())
        .unwrap()
        .with_potential(model.potential())
        .unwrap()
}

#[test]
fn uniform_flow_is_an_equilibrium_without_noise() {
    for model in models() {
        let model = quiet(&model);
        let b = Baoab::new(&model, 0.1);
        let mut s = State::uniform(&model, None).unwrap();
        let start = s.clone();
        let mut scratch = b.scratch();
        let xi = vec![0.0; model.vehicles()];
        for _ in 0..10_000 {
            b.step(&mut s, &xi, &mut scratch);
        }
        for n in 0..model.vehicles() {
            let what = format!("{:?}", model.control());
            assert!((s.speeds()[n] - start.speeds()[n]).abs() <= 1e-12, "{what}");
            assert!((s.gaps()[n] - start.gaps()[n]).abs() <= 1e-11, "{what}");
        }
    }
}

#[test]
fn deterministic_error_has_order_two() {
    // σ = 0, a perturbed start: BAOAB is a Strang splitting, so its error at T = 4 against a
    // step 64 times finer falls by 4 (order 2) per halving of δt: the ratio is in (3.4, 4.6).
    for model in models() {
        let quiet = quiet(&model);
        let run = |dt: f64| {
            let b = Baoab::new(&quiet, dt);
            let mut s = State::perturbed(&quiet, None, 1, 0.8).unwrap();
            let mut scratch = b.scratch();
            let xi = vec![0.0; quiet.vehicles()];
            for _ in 0..(4.0 / dt).round() as u64 {
                b.step(&mut s, &xi, &mut scratch);
            }
            s
        };
        let fine = run(0.1 / 64.0);
        let err = |dt: f64| {
            let s = run(dt);
            s.speeds().iter().zip(fine.speeds()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
        };
        let e: Vec<f64> = [0.1, 0.05, 0.025].into_iter().map(err).collect();
        for w in e.windows(2) {
            let ratio = w[0] / w[1];
            assert!((3.4..4.6).contains(&ratio), "{:?}: errors {e:?}", quiet.control());
        }
    }
}

#[test]
fn sum_of_gaps_is_kept() {
    // A stable closed loop (γT + 2(αT)² = 3 > 2), so that the state stays of order one.
    let model =
        Model::new(20, 141.0, 1.0, 0.5, 1.3, Control::closed_loop(1.0, 1.0, 5.0).unwrap()).unwrap();
    let b = Baoab::new(&model, 0.05);
    let mut s = State::uniform(&model, None).unwrap();
    let mut scratch = b.scratch();
    let mut stream = ReplicaStream::new(1, 0);
    let mut xi = vec![0.0; 20];
    for _ in 0..100_000 {
        stream.fill_step(&mut xi);
        b.step(&mut s, &xi, &mut scratch);
    }
    let sum: f64 = s.gaps().iter().sum();
    assert!(((sum - 141.0) / 141.0).abs() <= 1e-9, "Σ gaps = {sum}");
}
