//! The BAOAB scheme (`time.scheme = "baoab"`): transient moments at every record time against
//! its exact moments (phcf-theory's `baoab_transient`) in the three regimes, at the paper's
//! parameters and away from them; its weak order 2 by `phcf convergence` on the linear model
//! and, on the nonlinear Bando model, against a fine-step reference.

use crate::util::*;
use crate::weak_common::*;
use phcf_core::{
    Baoab, BaoabGroup, Control, Integrator, LANES, Model, Observables, ReplicaStream,
    SpeedFunction, State, TimeGrid,
};
use phcf_ensemble::studies::fit::{Slope, wls};
use phcf_theory::{baoab, continuous, euler_maruyama};

/// Runs 10000 replicas with BAOAB at step `dt` for 50 record intervals of 2δt, and checks at
/// every record time E[V(t)], E[G(t)], E[p̄(t)] (CLT z of the replica mean) and Var[p̄(t)] (χ²
/// law of the sample variance of the Gaussian p̄, Wilson–Hilferty) against BAOAB's exact
/// moments. The total false-alarm probability α = 10⁻⁴ is split in halves (Bonferroni): the
/// 150 mean checks at α/300 each, z = Φ⁻¹(1 − α/600) = 5.10 (the CLT), and the 50 variance
/// checks at α/100 each, z = Φ⁻¹(1 − α/200) = 4.89, inside the |z| ≤ 4.9 over which the
/// Wilson–Hilferty tails were checked against the exact χ² (`tests/weak_common.rs`).
///
/// Power: it also requires that the exact moments of the paper's scheme at the same δt lie more
/// than 2z SE (z of the mean checks) from BAOAB's at some record time (E[V] or E[G]), so that
/// the test tells the two schemes apart.
fn check_baoab(model: Model, p0: Option<f64>, seed: u64, dt: f64) {
    let grid = TimeGrid::new(dt, 100.0 * dt, 2.0 * dt).unwrap();
    let replicas = 10_000u64;
    let ens = test_ensemble(Integrator::Baoab, model, grid, p0, seed, replicas, false);
    let run = simulate_ensemble(&ens);
    let start = p0.unwrap_or(model.uniform_speed());
    let tr = baoab::transient(&model, &grid, start);
    let em = euler_maruyama::transient(&model, &grid, start);
    let (z_mean, z_var) = (z_crit(ALPHA / 2.0, 3 * 50), z_crit(ALPHA / 2.0, 50));
    assert!(z_var <= 4.9, "z = {z_var} beyond the checked Wilson–Hilferty range");
    let what = format!("{model:?} δt = {dt}");
    let mut power = 0.0f64;
    for (i, &t) in tr.times.iter().enumerate().skip(1) {
        for (name, expected) in [
            ("speed_variance", tr.speed_variance[i]),
            ("gap_variance", tr.gap_variance[i]),
            ("mean_speed", tr.mean_speed[i]),
        ] {
            let m = run.at(i, name);
            assert_eq!(m.count(), replicas);
            let zm = mean_z(m, expected);
            assert!(zm.abs() < z_mean, "{what} t = {t}: E[{name}] vs BAOAB {expected}: z = {zm}");
        }
        let m = run.at(i, "mean_speed");
        let zv = variance_z(m.variance(), tr.mean_speed_variance[i], m.count());
        assert!(zv.abs() < z_var, "{what} t = {t}: Var p̄ = {} vs BAOAB: z = {zv}", m.variance());
        let (v, g) = (run.at(i, "speed_variance"), run.at(i, "gap_variance"));
        let pv = (em.speed_variance[i] - tr.speed_variance[i]).abs() / v.std_error();
        let pg = (em.gap_variance[i] - tr.gap_variance[i]).abs() / g.std_error();
        power = power.max(pv).max(pg);
    }
    assert!(power > 2.0 * z_mean, "{what}: the paper's scheme is only {power} SE from BAOAB");
}

fn paper(alpha: f64, control: Control) -> Model {
    Model::new(20, 141.0, alpha, 1.0, 1.0, control).unwrap()
}

/// The shipped uncontrolled scenario (α = 1) at δt = 0.2; seed 71.
#[test]
fn baoab_moments_uncontrolled_paper() {
    check_baoab(paper(1.0, Control::None), None, 71, 0.2);
}

/// The open loop of the seed's Fig. 2 (γ = 0.1, x = 2.05) at δt = 0.2; seed 72.
#[test]
fn baoab_moments_open_loop_paper() {
    check_baoab(paper(0.5, Control::open_loop(0.1, 2.05).unwrap()), None, 72, 0.2);
}

/// The closed loop of the seed's Fig. 3 (unstable) at δt = 0.2; seed 73.
#[test]
fn baoab_moments_closed_loop_paper() {
    check_baoab(paper(0.5, Control::closed_loop(1.0, 1.0, 5.0).unwrap()), None, 73, 0.2);
}

/// Away from the paper: the models of `weak_transient` (uncontrolled from speed 0.4, open loop
/// from 0, stable closed loop from 2, unstable closed loop), at δt = 0.1; seeds 74–77.
#[test]
fn baoab_moments_away_from_the_paper() {
    let none = Model::new(12, 50.0, 0.8, 0.6, 1.3, Control::None).unwrap();
    check_baoab(none, Some(0.4), 74, 0.1);
    let open = Model::new(9, 40.0, 1.2, 0.4, 0.7, Control::open_loop(0.8, 1.1).unwrap()).unwrap();
    check_baoab(open, Some(0.0), 75, 0.1);
    let stable =
        Model::new(15, 90.0, 0.9, 0.3, 1.1, Control::closed_loop(1.4, 1.6, 4.0).unwrap()).unwrap();
    assert!(continuous::stability(&stable).stable);
    check_baoab(stable, Some(2.0), 76, 0.1);
    let unstable =
        Model::new(25, 150.0, 0.4, 0.8, 0.9, Control::closed_loop(1.2, 0.7, 3.0).unwrap()).unwrap();
    assert!(!continuous::stability(&unstable).stable);
    check_baoab(unstable, None, 77, 0.1);
}

/// `phcf convergence --set time.scheme=baoab` on the closed loop of Fig. 3 at T = 4,
/// δt = 0.4, 0.2, 0.1, 300000 replicas per step (seeds 9..11).
///
/// The exact bias of E[V(T)] (BAOAB − continuous, no Monte-Carlo noise) has a fitted order
/// ≥ 1.8. The Monte-Carlo order p̂ (weighted least squares, weights (e_i/SE_i)²) is ≈ N(p_w, SE²)
/// by the delta method, p_w the same weighted fit of the exact biases: the test fails if
/// |p̂ − p_w| > z·SE. With each step's estimate against the exact BAOAB value these are 4
/// statistical checks at α/4 each (Bonferroni, α = 10⁻⁴): z = Φ⁻¹(1 − α/8) = 4.21.
#[test]
fn convergence_measures_weak_order_two() {
    let dir = temp_dir("weak-order-baoab");
    phcf_ok(&[
        "convergence",
        scenario("closed-loop").to_str().unwrap(),
        "--set",
        "time.scheme=baoab",
        "--dt",
        "0.4,0.2,0.1",
        "--time",
        "4",
        "--replicas",
        "300000",
        "--seed",
        "9",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let (t, meta) = read(&dir, "convergence.parquet");
    let q = strs(&t, "quantity");
    let pick = |name: &str| -> Vec<f64> {
        let col = f64s(&t, name);
        q.iter().zip(col).filter(|(q, _)| *q == "speed_variance").map(|(_, x)| *x).collect()
    };
    let (est, se, scheme) = (pick("estimate"), pick("std_error"), pick("scheme"));
    let z = z_crit(ALPHA, 4);
    for i in 0..3 {
        let zi = (est[i] - scheme[i]) / se[i];
        assert!(zi.abs() < z, "step {i}: {} ± {} vs BAOAB {}: z = {zi}", est[i], se[i], scheme[i]);
    }
    let get =
        |k: &str| -> f64 { meta[&format!("phcf.convergence.speed_variance.{k}")].parse().unwrap() };
    let (exact, p, p_se, p_w) =
        (get("order_scheme"), get("order_mc"), get("order_mc_se"), get("order_scheme_weighted"));
    assert!(exact >= 1.8, "exact order {exact}");
    assert!((p - p_w).abs() <= z * p_se, "Monte-Carlo order {p} ± {p_se} vs exact weighted {p_w}");
    assert!(p_se < 0.3, "the fit is too noisy to tell an order: SE {p_se}");
    // Var[p̄] is exact under BAOAB: no bias at any step.
    let v: Vec<f64> = {
        let col = f64s(&t, "bias");
        q.iter().zip(col).filter(|(q, _)| *q == "mean_speed_variance").map(|(_, x)| *x).collect()
    };
    assert!(v.iter().all(|b| b.abs() < 1e-15), "Var p̄ biases {v:?}");
}

/// E[G(T)] (the gap variance) of one step size δt = M h against the fine step h, on common
/// noise: the coarse step takes ξ = (ξ_1 + … + ξ_M)/√M of the M fine steps it spans (standard
/// normals, so its law is BAOAB's at δt), and the difference G_coarse − G_fine of each replica
/// is averaged. Returns
/// (mean, SE) over `replicas` replicas of `seed`.
fn coupled_difference(
    model: &Model,
    h: f64,
    m: u64,
    t: f64,
    seed: u64,
    replicas: u32,
) -> (f64, f64) {
    let (fine, coarse) = (Baoab::new(model, h), Baoab::new(model, h * m as f64));
    let n = model.vehicles();
    let steps = (t / (h * m as f64)).round() as u64;
    let diffs: Vec<f64> = (0..replicas)
        .map(|r| {
            let (mut f, mut c) =
                (State::uniform(model, None).unwrap(), State::uniform(model, None).unwrap());
            let (mut sf, mut sc) = (fine.scratch(), coarse.scratch());
            let mut stream = ReplicaStream::new(seed, r);
            let (mut xi, mut sum) = (vec![0.0; n], vec![0.0; n]);
            for _ in 0..steps {
                sum.iter_mut().for_each(|x| *x = 0.0);
                for _ in 0..m {
                    stream.fill_step(&mut xi);
                    fine.step(&mut f, &xi, &mut sf);
                    sum.iter_mut().zip(&xi).for_each(|(s, x)| *s += x);
                }
                sum.iter_mut().for_each(|s| *s /= (m as f64).sqrt());
                coarse.step(&mut c, &sum, &mut sc);
            }
            Observables::of(model, &c).gap_variance - Observables::of(model, &f).gap_variance
        })
        .collect();
    mean_se(&diffs)
}

/// Bando's optimal-velocity model (N = 6, L = 15, α = 0, β = 0.5, σ = 1, γ = 2,
/// V(h) = tanh(h − 2) + tanh 2, a stable uniform flow at h* = 2.5, near the inflection where
/// the nonlinearity is strongest): the weak error d(δt) = E[G_δt(T)] − E[G_h(T)] of the gap
/// variance at T = 4 against the fine step h = 0.025, for
/// δt = 0.4, 0.2, 0.1 (common noise, 40000 replicas each, seeds 81–83).
///
/// If the bias is c δt² + O(δt³), d(δt) = c(δt² − h²) + O(δt³), and the log-log slope of |d|
/// over 0.4 → 0.1 is ≥ 1.8 up to the O(δt³) term. The slope is fitted by weighted least
/// squares (weights (d_i/SE_i)², SE by the delta method, as `phcf convergence`); the test
/// fails if the slope is below 1.8 by more than z·SE, or if a d_i is not resolved (|d_i| <
/// 2z SE_i: the fit would be noise). 4 checks at α/4 (Bonferroni, α = 10⁻⁴): z = 4.21.
///
/// Power: the fit's SE must be at most 0.8/(2z) = 0.095, so that a first-order scheme (slope 1)
/// passes the check only if its fitted slope is ≥ 1.8 − z·SE ≥ 1 + z·SE, z SE above its own
/// order: probability ≤ α/8 = 1.25·10⁻⁵.
#[test]
fn bando_weak_order_is_two_against_a_fine_step() {
    let bando = SpeedFunction::bando(2.0, 2.0, 1.0).unwrap();
    let model = Model::new(6, 15.0, 0.0, 0.5, 1.0, Control::feedback(2.0, bando).unwrap()).unwrap();
    assert!(continuous::stability(&model.linearised().unwrap()).stable);
    let z = z_crit(ALPHA, 4);
    let h = 0.025;
    let points: Vec<(f64, f64, f64)> = [(16u64, 81u64), (8, 82), (4, 83)]
        .into_iter()
        .map(|(m, seed)| {
            let (d, se) = coupled_difference(&model, h, m, 4.0, seed, 40_000);
            (h * m as f64, d, se)
        })
        .collect();
    for &(dt, d, se) in &points {
        assert!(d.abs() > 2.0 * z * se, "δt = {dt}: d = {d} ± {se} is not resolved");
    }
    let x: Vec<f64> = points.iter().map(|p| p.0.ln()).collect();
    let y: Vec<f64> = points.iter().map(|p| p.1.abs().ln()).collect();
    let w: Vec<f64> = points.iter().map(|p| (p.1 / p.2).powi(2)).collect();
    let Slope { slope, std_error: se } = wls(&x, &y, &w);
    assert!(slope > 1.8 - z * se, "weak order {slope} ± {se} on Bando's model: {points:?}");
    eprintln!("Bando weak order: {slope:.3} ± {se:.3} (z = {z:.2}), {points:?}");
    assert!(se <= 0.8 / (2.0 * z), "the fit is too noisy to tell order 2 from 1: {slope} ± {se}");
}

/// The fast group kernel runs a nonlinear model the same as the scalar kernel (every lane
/// bit-identical), through the runner's groups of [`LANES`].
#[test]
fn bando_group_lanes_are_the_replicas_alone() {
    let bando = SpeedFunction::bando(2.0, 2.0, 1.0).unwrap();
    let model = Model::new(6, 24.0, 0.3, 0.5, 0.6, Control::feedback(1.5, bando).unwrap()).unwrap();
    let b = Baoab::new(&model, 0.1);
    let mut g = BaoabGroup::new(&model, &b, None, 3, 16, LANES).unwrap();
    g.advance(&b, 50);
    for lane in 0..LANES {
        let mut s = State::uniform(&model, None).unwrap();
        let mut scratch = b.scratch();
        let mut stream = ReplicaStream::new(3, 16 + lane as u32);
        let mut xi = vec![0.0; 6];
        for _ in 0..50 {
            stream.fill_step(&mut xi);
            b.step(&mut s, &xi, &mut scratch);
        }
        assert_eq!(g.state(lane), s, "lane {lane}");
    }
}

/// Bad input: an unknown scheme is an error naming the key and the allowed values (exit 2,
/// nothing written); a step beyond the stability limit warns once, with the limit.
#[test]
fn unknown_scheme_is_refused_and_a_large_step_warns() {
    let dir = temp_dir("baoab-bad");
    let out = dir.join("r");
    let sc = scenario("open-loop");
    let o = phcf(&[
        "run",
        sc.to_str().unwrap(),
        "--set",
        "time.scheme=rk4",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("time.scheme") && err.contains("\"euler-maruyama\", \"exact\", \"baoab\""),
        "{err}"
    );
    assert!(err.lines().count() == 1 && !out.exists(), "{err}");
    let run = |dt: &str| {
        let dt = format!("time.dt={dt}");
        let out = out.to_str().unwrap();
        phcf_ok(&[
            "run",
            sc.to_str().unwrap(),
            "--set",
            "time.scheme=baoab",
            "--set",
            &dt,
            "--set",
            "time.horizon=10",
            "--set",
            "time.record_every=2.5",
            "--set",
            "analysis.stationary_from=5",
            "--replicas",
            "16",
            "--quiet",
            "--force",
            "--out",
            out,
        ])
    };
    let o = run("2.5");
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().filter(|l| l.contains("stability limit")).collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].contains("time.dt = 2.5") && lines[0].contains("δt < 2.000000"), "{err}");
    // Within the limit: no such warning.
    let o = run("0.5");
    assert!(!String::from_utf8_lossy(&o.stderr).contains("stability limit"));
}

/// `time.scheme = "baoab"` through the whole program: 1 and 2 threads, and 3 shards merged,
/// give the single run bit for bit (the streams are a pure function of seed, replica, step).
#[test]
fn baoab_runs_are_bit_identical_across_threads_and_shards() {
    let dir = temp_dir("baoab-shards");
    let args = |out: &std::path::Path, extra: &[&str]| {
        small_run_args(out, "11", &["time.scheme=baoab"], extra)
    };
    let run = |out: &std::path::Path, extra: &[&str]| {
        let a = args(out, extra);
        phcf_ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    };
    let single = dir.join("single");
    run(&single, &["--threads", "2"]);
    let one = dir.join("one");
    run(&one, &["--threads", "1"]);
    let mut shards = Vec::new();
    for i in 0..3 {
        let out = dir.join(format!("shard-{i}"));
        run(&out, &["--shard", &format!("{i}/3")]);
        shards.push(out);
    }
    let merged = dir.join("merged");
    merge_ok(&shards, &merged);
    for f in ["timeseries.parquet", "summary.parquet", "histograms.parquet"] {
        let base = bits(&read(&single, f).0);
        assert!(base == bits(&read(&one, f).0), "{f}: 1 thread differs from 2");
        assert!(base == bits(&read(&merged, f).0), "{f}: 3 shards merged differ");
    }
}

/// `phcf theory` reports the largest stable step of each scheme: for the open loop of Fig. 2
/// (no gap feedback) BAOAB's is the Störmer–Verlet bound δt α √μ_max < 2, i.e. 1/α = 2 on the
/// even ring (the O step is exact at any δt); the paper's scheme's is smaller.
#[test]
fn theory_reports_the_stability_limit_of_each_scheme() {
    let out = phcf_ok(&["theory", scenario("open-loop").to_str().unwrap(), "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let baoab = v["stability_limit"]["baoab"].as_f64().unwrap();
    let em = v["stability_limit"]["euler-maruyama"].as_f64().unwrap();
    assert!((baoab - 2.0).abs() < 1e-8, "BAOAB limit {baoab}");
    assert!(em > 0.1 && em < baoab, "Euler–Maruyama limit {em}");
    let out = phcf_ok(&["theory", scenario("open-loop").to_str().unwrap()]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("largest stable δt    euler-maruyama"), "{table}");
}
