//! The power balance of the port-Hamiltonian structure (seed Eq. (PHS)) in the simulation.
//!
//! # The identity
//! H = ½|p|² + ½α²|Δq|² and, with dΔq = Ap dt, dp = [γ(u − p) − βAᵀAp − α²AᵀΔq] dt + σ dW,
//! Itô's formula gives (the potential terms cancel: α²Δq·Ap − α²p·AᵀΔq = 0, the skew symmetry
//! of J)
//!
//! ```text
//! dE[H]/dt = r := −β E|Ap|² − γ E|p|² + γ E[p·u] + Nσ²/2
//!            (alignment and relaxation dissipate, −∇HᵀR∇H; the control port works, ∇HᵀU;
//!             the noise injects ½ tr ΣᵀΣ = σ²/2 per vehicle)
//! ```
//!
//! (phcf_theory::power::balance). Integrated: E[H(t)] − H(0) = ∫₀ᵗ r(s) ds.
//!
//! # The scheme's exact discrete balance
//! One step p⁺ = p + δt a + s ξ (s = σ√δt), Δq⁺ = Δq + δt A p⁺ changes H by exactly
//! H⁺ − H = δt[γp·(u − p) − β|Ap|²] + ½|δt a + sξ|² + α²δt Δq·A(δt a + sξ) + ½α²δt²|Ap⁺|²
//! + s p·ξ, so, given the state,
//!
//! ```text
//! E[H⁺ − H | z] = δt r(z) + δt² c(z),
//! c(z) = ½|a|² + α² Δq·Aa + ½α²|A(p + δt a)|² + α²Nσ²δt      (tr AᵀA = 2N)
//! ```
//!
//! with r(z) = −β|Ap|² − γ|p|² + γ p·u + Nσ²/2 the Itô rate at the state. The residual
//! D(t) = H(t) − H(0) − Σ_k [δt r(z_k) + δt² c(z_k)] is a sum of martingale increments: its
//! mean is exactly 0 at every δt, and the correction Σ δt² c = O(δt) vanishes as δt → 0, where
//! the balance becomes the Itô one.

use crate::weak_common::*;
use phcf_core::{Control, EulerMaruyama, Model, ReplicaStream, State, TimeGrid};
use phcf_theory::{continuous, euler_maruyama, power};

/// H = ½|p|² + ½α²|Δq|² of a state.
fn hamiltonian(model: &Model, s: &State) -> f64 {
    let a2 = model.alpha() * model.alpha();
    0.5 * s.speeds().iter().map(|p| p * p).sum::<f64>()
        + 0.5 * a2 * s.gaps().iter().map(|g| g * g).sum::<f64>()
}

/// r(z) and c(z) of the module doc at a state, from the seed's formulas with modular indices
/// (slow and plain; the step itself is phcf-core's kernel).
fn rates(model: &Model, dt: f64, s: &State) -> (f64, f64) {
    let d = model.drift();
    let (g, p) = (s.gaps(), s.speeds());
    let n = p.len();
    let (next, prev) = (|i: usize| (i + 1) % n, |i: usize| (i + n - 1) % n);
    // a_n = γ(u_n − p_n) + β(Δp_n − Δp_{n−1}) + α²(Δq_n − Δq_{n−1}), γu_n = c0 + c_gap Δq_n.
    let a: Vec<f64> = (0..n)
        .map(|i| {
            d.c0 + d.c_gap * g[i] - d.gamma * p[i]
                + d.beta * ((p[next(i)] - p[i]) - (p[i] - p[prev(i)]))
                + d.alpha2 * (g[i] - g[prev(i)])
        })
        .collect();
    let ap2: f64 = (0..n).map(|i| (p[next(i)] - p[i]).powi(2)).sum();
    let p2: f64 = p.iter().map(|x| x * x).sum();
    let pu: f64 = (0..n).map(|i| p[i] * (d.c0 + d.c_gap * g[i])).sum();
    let s2 = model.sigma() * model.sigma();
    let r = -d.beta * ap2 - d.gamma * p2 + pu + 0.5 * n as f64 * s2;
    let a2: f64 = a.iter().map(|x| x * x).sum();
    let dq_aa: f64 = (0..n).map(|i| g[i] * (a[next(i)] - a[i])).sum();
    let w: Vec<f64> = (0..n).map(|i| p[i] + dt * a[i]).collect();
    let aw2: f64 = (0..n).map(|i| (w[next(i)] - w[i]).powi(2)).sum();
    let c = 0.5 * a2 + d.alpha2 * dq_aa + 0.5 * d.alpha2 * aw2 + d.alpha2 * n as f64 * s2 * dt;
    (r, c)
}

/// Per replica and record time (t > 0): (H(t) − H(0), Σ δt r, Σ δt² c), replicas in order, on
/// the same counter-based streams as the engine.
fn balances(
    model: &Model,
    grid: &TimeGrid,
    p0: f64,
    seed: u64,
    replicas: u32,
) -> Vec<Vec<[f64; 3]>> {
    let scheme = EulerMaruyama::new(model, grid.dt());
    let dt = grid.dt();
    let one = |r: u32| -> Vec<[f64; 3]> {
        let mut s = State::uniform(model, Some(p0)).unwrap();
        let h0 = hamiltonian(model, &s);
        let mut stream = ReplicaStream::new(seed, r);
        let mut xi = vec![0.0; model.vehicles()];
        let (mut ito, mut corr) = (0.0, 0.0);
        let mut out = Vec::with_capacity(grid.records() - 1);
        for _ in 1..grid.records() {
            for _ in 0..grid.record_every() {
                let (rate, c) = rates(model, dt, &s);
                ito += dt * rate;
                corr += dt * dt * c;
                stream.fill_step(&mut xi);
                scheme.step(&mut s, &xi);
            }
            out.push([hamiltonian(model, &s) - h0, ito, corr]);
        }
        out
    };
    let workers = threads() as u32;
    let mut per: Vec<Vec<[f64; 3]>> = vec![Vec::new(); replicas as usize];
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                let one = &one;
                scope.spawn(move || {
                    (w..replicas).step_by(workers as usize).map(|r| (r, one(r))).collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            for (r, v) in h.join().unwrap() {
                per[r as usize] = v;
            }
        }
    });
    per
}

fn closed_loop() -> Model {
    Model::new(8, 48.0, 0.8, 0.7, 1.0, Control::closed_loop(1.2, 1.0, 5.0).unwrap()).unwrap()
}

/// The scheme's exact discrete balance, per replica: E[D(t)] = 0 at every record time, for the
/// three controls (uncontrolled: alignment and noise only; open loop: relaxation and the port
/// c0 = γx; closed loop: every term, the port also through c_gap Δq). δt = 0.02, t ≤ 10,
/// records every 0.5, 8000 replicas per regime (seeds 71–73), from speeds away from the
/// uniform flow so that the port works. 3 × 20 CLT z-checks at α/60 each (α = 10⁻⁴).
///
/// Also checked, without noise: the Itô residual H − H(0) − Σδt r has the mean of the O(δt)
/// correction, so at this δt the Itô form alone is off by E[Σδt²c], which the test prints.
#[test]
fn power_balance_of_the_scheme_holds_exactly_in_mean() {
    let grid = TimeGrid::new(0.02, 10.0, 0.5).unwrap();
    let regimes = [
        (Model::new(7, 35.0, 1.1, 0.5, 1.2, Control::None).unwrap(), 0.8),
        (Model::new(9, 40.0, 0.7, 0.9, 0.8, Control::open_loop(0.6, 1.4).unwrap()).unwrap(), 0.2),
        (closed_loop(), 0.0),
    ];
    let z = z_crit(ALPHA, 3 * 20);
    for (k, (model, p0)) in regimes.iter().enumerate() {
        let per = balances(model, &grid, *p0, 71 + k as u64, 8000);
        for i in 0..grid.records() - 1 {
            let t = grid.record_time(i + 1);
            let d: Vec<f64> = per.iter().map(|v| v[i][0] - v[i][1] - v[i][2]).collect();
            let (m, se) = mean_se(&d);
            assert!(
                m.abs() < z * se,
                "{model:?} t = {t}: E[H − H(0) − Σ(δt r + δt² c)] = {m} ± {se}"
            );
        }
        let last = grid.records() - 2;
        let (dh, _) = mean_se(&per.iter().map(|v| v[last][0]).collect::<Vec<_>>());
        let (c, _) = mean_se(&per.iter().map(|v| v[last][2]).collect::<Vec<_>>());
        println!(
            "{}: E[H(10)] − H(0) = {dh:.4}, of which the O(δt) correction {c:.4}",
            model.control().kind()
        );
    }
}

/// The Itô form against the simulated E[H(t)], at every record time: E[H(t)] − H(0) =
/// ∫₀ᵗ r(s) ds with r from phcf_theory::power::balance on the continuous-time moments,
/// integrated by Simpson's rule (h = 0.01; checked against the exact continuous E[H] to
/// 10⁻⁸ relative).
///
/// The simulation's E[H] carries the scheme's O(δt) bias, so it is removed by Richardson
/// extrapolation: Ĥ = 2Ĥ(δt = 0.01) − Ĥ(δt = 0.02), from independent runs (seeds 74, 75) of
/// 20000 replicas, SE = √(4 SE₁² + SE₂²). The extrapolation's remaining O(δt²) bias, from the
/// scheme's exact moments, is asserted below 0.1 SE at every time (it is below 0.02 SE; δt =
/// 0.01 alone would be biased by up to 2.7 SE, at t = 0.5). Closed loop N = 8, L = 48,
/// α = 0.8, β = 0.7, σ = 1, γ = 1.2, T = 1, ℓ = 5, speeds 0 at t = 0 (the uniform flow is 1);
/// t ≤ 10, records every 0.5: 20 CLT z-checks at α/20 each (α = 10⁻⁴).
#[test]
fn ito_power_balance_matches_the_simulated_energy() {
    let model = closed_loop();
    let (p0, n) = (0.0, model.vehicles() as f64);
    let coarse = TimeGrid::new(0.02, 10.0, 0.5).unwrap();
    let fine = TimeGrid::new(0.01, 10.0, 0.5).unwrap();
    let h = 0.01;
    let fine_times: Vec<f64> = (0..=1000).map(|k| k as f64 * h).collect();
    let rate: Vec<f64> = fine_times
        .iter()
        .map(|&t| power::balance(&model, &continuous::moments(&model, t, p0)).total())
        .collect();
    let h0 = n * continuous::moments(&model, 0.0, p0).energy(&model);
    let mut integral = vec![0.0];
    for i in 1..coarse.records() {
        let (a, b) = ((i - 1) * 50, i * 50);
        let simpson: f64 =
            (a..b).step_by(2).map(|k| h / 3.0 * (rate[k] + 4.0 * rate[k + 1] + rate[k + 2])).sum();
        integral.push(integral[i - 1] + simpson);
    }
    let s_coarse = euler_maruyama::transient(&model, &coarse, p0);
    let s_fine = euler_maruyama::transient(&model, &fine, p0);
    let run_c = simulate(model, coarse, Some(p0), 74, 20_000, false);
    let run_f = simulate(model, fine, Some(p0), 75, 20_000, false);
    let z = z_crit(ALPHA, 20);
    for (i, integral) in integral.iter().enumerate().skip(1) {
        let t = coarse.record_time(i);
        let ito = h0 + integral;
        let exact = n * continuous::moments(&model, t, p0).energy(&model);
        assert!((ito - exact).abs() < 1e-8 * exact, "t = {t}: ∫ r = {ito} vs E[H] = {exact}");
        let (c, f) = (run_c.at(i, "energy"), run_f.at(i, "energy"));
        let est = n * (2.0 * f.mean() - c.mean());
        let se = n * (4.0 * f.std_error().powi(2) + c.std_error().powi(2)).sqrt();
        let extrapolated = n * (2.0 * s_fine.energy[i] - s_coarse.energy[i]);
        assert!(
            (extrapolated - ito).abs() < 0.1 * se,
            "t = {t}: O(δt²) bias {}",
            extrapolated - ito
        );
        let zi = (est - ito) / se;
        assert!(
            zi.abs() < z,
            "t = {t}: extrapolated E[H] = {est} ± {se} vs H(0) + ∫r = {ito}: z = {zi}"
        );
    }
}
