//! The exact sampler (`time.scheme = "exact"`, issue 15): its law against the continuous-time
//! theory, its streams, determinism across threads, shards and resume, and the scheme's weak
//! error measured against it.
//!
//! Statistical tests follow `weak_common`: a fixed seed per case, a total false-alarm
//! probability of [`ALPHA`] = 10⁻⁴ per test, split by Bonferroni over its checks.

use crate::util::*;
use crate::weak_common::*;
use phcf_core::{
    Control, Integrator, Model, Observables, ReplicaStream, State, TimeGrid, exact_stream_step,
};
use phcf_ensemble::studies::fit::{Slope, wls};
use phcf_theory::{continuous, euler_maruyama, exact};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Runs 10000 replicas of `model` under the exact sampler on `grid` and checks, at every
/// record time t > 0, E[V(t)], E[G(t)], E[p̄(t)] (CLT z of the replica mean) and Var[p̄(t)]
/// (χ² law of the sample variance of the Gaussian p̄, Wilson–Hilferty) against phcf-theory's
/// continuous-time transient moments — 4 × records checks sharing α/2 — and the KS distance of
/// p̄ at the horizon to its Gaussian law N(E p̄(T), Var p̄(T)) at α/2 (DKW–Massart).
///
/// Power: the test also requires that the paper's scheme at δt = `grid.dt()` has E[V] or E[G]
/// more than 2z SE from the continuous moments at some record time, so a sampler with the
/// scheme's O(δt) bias at that step would fail it.
fn check_exact(model: Model, p0: Option<f64>, grid: TimeGrid, seed: u64) {
    let replicas = 10_000u64;
    let run =
        simulate_ensemble(&test_ensemble(Integrator::Exact, model, grid, p0, seed, replicas, true));
    let start = p0.unwrap_or(model.uniform_speed());
    let times: Vec<f64> = (0..grid.records()).map(|i| grid.record_time(i)).collect();
    let ct = continuous::transient(&model, &times, start);
    let sc = euler_maruyama::transient(&model, &grid, start);
    let z = z_crit(ALPHA / 2.0, 4 * (grid.records() - 1));
    let what = format!("{model:?}, record every {}", grid.record_time(1));
    let power = check_moments(&run, replicas, &ct, &sc, z, &what, "continuous");
    let last = grid.records() - 1;
    let pbar = run.values(last, "mean_speed");
    let d = ks_normal(&pbar, ct.mean_speed[last], ct.mean_speed_variance[last]);
    let crit = ks_crit(ALPHA / 2.0, pbar.len());
    assert!(d < crit, "{what}: KS of p̄(T) = {d} ≥ {crit}");
    assert!(power > 2.0 * z, "{what}: the scheme at δt = {} is only {power} SE off", grid.dt());
}

/// Uncontrolled: N = 11, L = 47, α = 0.7, β = 0.45, σ = 1.2, speeds 0.3 at t = 0, records every
/// 0.35 to t = 10.5 (30 record times); seed 151.
#[test]
fn exact_sampler_uncontrolled_has_the_continuous_law() {
    let model = Model::new(11, 47.0, 0.7, 0.45, 1.2, Control::None).unwrap();
    check_exact(model, Some(0.3), TimeGrid::new(0.05, 10.5, 0.35).unwrap(), 151);
}

/// Open loop: N = 8, L = 37, α = 1.1, β = 0.35, σ = 0.8, γ = 0.6, x = 1.3, speeds 0 at t = 0,
/// records every 0.5 to t = 12; seed 152.
#[test]
fn exact_sampler_open_loop_has_the_continuous_law() {
    let model = Model::new(8, 37.0, 1.1, 0.35, 0.8, Control::open_loop(0.6, 1.3).unwrap()).unwrap();
    check_exact(model, Some(0.0), TimeGrid::new(0.05, 12.0, 0.5).unwrap(), 152);
}

/// Closed loop, stable: N = 14, L = 84, α = 0.85, β = 0.25, σ = 1.0, γ = 1.3, T = 1.7, ℓ = 3.5,
/// speeds 2.2 at t = 0 (the uniform flow is 1.47), records every 0.25 to t = 10; seed 153.
#[test]
fn exact_sampler_closed_loop_stable_has_the_continuous_law() {
    let c = Control::closed_loop(1.3, 1.7, 3.5).unwrap();
    let model = Model::new(14, 84.0, 0.85, 0.25, 1.0, c).unwrap();
    assert!(continuous::stability(&model).stable);
    check_exact(model, Some(2.2), TimeGrid::new(0.05, 10.0, 0.25).unwrap(), 153);
}

/// Closed loop, unstable (the exact condition fails): N = 25, L = 150, α = 0.4, β = 0.8,
/// σ = 0.8, γ = 1.2, T = 0.7, ℓ = 3, from the uniform flow, records every 1.5 to t = 45
/// (E V grows by e^{2 max Re λ · 45}); seed 154.
#[test]
fn exact_sampler_closed_loop_unstable_has_the_continuous_law() {
    let c = Control::closed_loop(1.2, 0.7, 3.0).unwrap();
    let model = Model::new(25, 150.0, 0.4, 0.8, 0.8, c).unwrap();
    let s = continuous::stability(&model);
    assert!(!s.stable && s.max_re_lambda > 0.0, "{s:?}");
    check_exact(model, None, TimeGrid::new(0.05, 45.0, 1.5).unwrap(), 154);
}

/// The stream contract: the observables of replica r at record m are those of
/// `ExactStep::step_one` applied m times with the normals of `ReplicaStream::new(seed, r)` at
/// the steps `exact_stream_step(k, 0)` (N normals) and `exact_stream_step(k, 1)` (N more),
/// k = 0, …, m − 1 — a pure function of (seed, r, m),
/// bit for bit (so the 8-lane kernel and the block layout change nothing) — and the gaps
/// sum to L to rounding after 2000 exact steps.
#[test]
fn exact_streams_are_a_pure_function_of_seed_replica_and_record() {
    let model = fig3();
    let grid = TimeGrid::new(0.01, 200.0, 0.1).unwrap();
    let run = simulate_ensemble(&test_ensemble(Integrator::Exact, model, grid, None, 17, 75, true));
    let step = exact::kernel(&model, grid.record_time(1));
    for r in [0u32, 7, 8, 63, 64, 74] {
        let mut stream = ReplicaStream::new(17, r);
        let mut state = State::uniform(&model, None).unwrap();
        let mut xi = vec![0.0; step.dim()];
        for m in 0..grid.records() {
            if m > 0 {
                let n = model.vehicles();
                for h in 0..2 {
                    stream.seek(exact_stream_step(m as u64 - 1, h));
                    stream.fill_step(&mut xi[h as usize * n..(h as usize + 1) * n]);
                }
                state = step.step_one(&state, &xi);
            }
            if [0, 1, 2, 999, 2000].contains(&m) {
                let want = Observables::of(&model, &state).to_array();
                assert_eq!(run.replicas[m][r as usize], want, "replica {r}, record {m}");
            }
        }
        let sum: f64 = state.gaps().iter().sum();
        assert!((sum - 141.0).abs() <= 1e-12 * 141.0, "Σ Δq = {sum}");
    }
}

/// The weak error of the paper's scheme against the exact sampler, on the seed's closed loop
/// (Fig. 3) at T = 2: for δt = 0.1, 0.05, 0.025 (100000 replicas each, seeds 160–162) the
/// difference d(δt) of E[V(T)] between `euler-maruyama` and `exact` (100000 replicas, seed 163)
/// equals the scheme's exact bias b(δt) (phcf-theory) within z SE, SE = √(SE²_em + SE²_exact)
/// (3 checks); and the weighted log-log slope of |d| on δt (weights (d/SE)², its SE by the
/// delta method) is within z SE of the same fit to the biases, which is order 1 (checked
/// deterministically to lie in [0.95, 1.2]): 4 checks at α/4 each.
#[test]
fn the_schemes_weak_error_against_the_exact_sampler_is_order_one() {
    let model = fig3();
    let (t, replicas) = (2.0, 100_000u64);
    let v = obs("speed_variance");
    let grid = TimeGrid::new(0.025, t, t).unwrap();
    let exact = simulate_ensemble(&test_ensemble(
        Integrator::Exact,
        model,
        grid,
        None,
        163,
        replicas,
        false,
    ));
    let ex = exact.acc.at(1, v);
    let cont = continuous::transient(&model, &[t], model.uniform_speed()).speed_variance[0];
    let z = z_crit(ALPHA, 4);
    let (mut x, mut y, mut w, mut yb) = (vec![], vec![], vec![], vec![]);
    for (i, dt) in [0.1, 0.05, 0.025].into_iter().enumerate() {
        let grid = TimeGrid::new(dt, t, t).unwrap();
        let em = simulate(model, grid, None, 160 + i as u64, replicas, false);
        let m = em.acc.at(1, v);
        let d = m.mean() - ex.mean();
        let se = m.std_error().hypot(ex.std_error());
        let bias = euler_maruyama::transient(&model, &grid, model.uniform_speed()).speed_variance
            [1]
            - cont;
        assert!((d - bias).abs() < z * se, "δt = {dt}: d = {d} ± {se}, exact bias {bias}");
        assert!(d.abs() > 10.0 * se, "δt = {dt}: d = {d} ± {se} is too noisy for the slope");
        x.push(dt.ln());
        y.push(d.abs().ln());
        yb.push(bias.abs().ln());
        w.push((d / se).powi(2));
    }
    let Slope { slope: p, std_error: se } = wls(&x, &y, &w);
    let pb = wls(&x, &yb, &w).slope;
    assert!((0.95..1.2).contains(&pb), "the exact biases have order {pb}");
    assert!((p - pb).abs() < z * se, "order {p} ± {se} vs the biases' {pb}");
}

fn exact_args(out: &Path, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = [
        "run",
        scenario("closed-loop").to_str().unwrap(),
        "--replicas",
        "600",
        "--seed",
        "5",
        "--set",
        "time.scheme=exact",
        "--set",
        "time.horizon=20",
        "--set",
        "analysis.stationary_from=10",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec();
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn ok(args: &[String]) {
    phcf_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
}

const FILES: [&str; 3] = ["timeseries.parquet", "summary.parquet", "histograms.parquet"];

/// One, two and three threads, and 3 shards merged, give the same files bit for bit; the
/// metadata names the scheme and says that min_gap is at record times only.
#[test]
fn exact_runs_are_identical_for_threads_and_shards() {
    let dir = temp_dir("exact-threads");
    let single = dir.join("t1");
    ok(&exact_args(&single, &["--threads", "1"]));
    let (_, meta) = read(&single, "timeseries.parquet");
    assert_eq!(meta["phcf.scheme"], "exact");
    assert!(meta["phcf.scheme_note"].contains("record times only"));
    let files = |d: &Path| FILES.map(|f| bits(&read(d, f).0));
    let want = files(&single);
    for threads in ["2", "3"] {
        let out = dir.join(format!("t{threads}"));
        ok(&exact_args(&out, &["--threads", threads]));
        assert!(files(&out) == want, "{threads} threads differ from 1");
    }
    let mut shards = Vec::new();
    for i in 0..3 {
        let out = dir.join(format!("shard{i}"));
        ok(&exact_args(&out, &["--shard", &format!("{i}/3")]));
        shards.push(out);
    }
    let merged = dir.join("merged");
    merge_ok(&shards, &merged);
    assert!(files(&merged) == want, "3 shards merged differ from the single run");
    // The scheme's run of the same scenario is another stream family: different values.
    let em = dir.join("em");
    let mut em_args = exact_args(&em, &[]);
    let k = em_args.iter().position(|a| a == "time.scheme=exact").unwrap();
    em_args[k] = "time.scheme=euler-maruyama".into();
    ok(&em_args);
    assert_eq!(read(&em, "timeseries.parquet").1["phcf.scheme"], "euler-maruyama");
    assert!(files(&em)[0] != want[0]);
}

/// An exact run interrupted by SIGINT or SIGKILL after a checkpoint resumes to the files of the
/// uninterrupted run, bit for bit.
#[test]
fn interrupted_exact_runs_resume_bit_for_bit() {
    let dir = temp_dir("exact-resume");
    let long = |out: &Path| {
        let mut a = exact_args(out, &["--threads", "2", "--checkpoint-every", "0.1"]);
        for (k, v) in [("--replicas", "1536"), ("time.horizon=20", "time.horizon=400")] {
            let i = a.iter().position(|x| x == k).unwrap();
            if k.starts_with("--") {
                a[i + 1] = v.into();
            } else {
                a[i] = v.into();
            }
        }
        let i = a.iter().position(|x| x == "analysis.stationary_from=10").unwrap();
        a[i] = "analysis.stationary_from=200".into();
        a.extend(["--trajectories".into(), "3".into()]);
        a
    };
    let full = dir.join("full");
    ok(&long(&full));
    for signal in ["-INT", "-KILL"] {
        let out: PathBuf = dir.join(signal.trim_start_matches('-'));
        let seen = interrupt_at_checkpoint(&long(&out), &out, signal, Duration::from_secs(15));
        assert!(seen, "{signal}: no checkpoint was written");
        resume_ok(&out);
        for f in FILES.iter().chain(&["trajectories.parquet"]) {
            assert!(bits(&read(&full, f).0) == bits(&read(&out, f).0), "{signal}: {f} differs");
        }
    }
}

/// An unknown scheme is refused with one line naming the key and the allowed values.
#[test]
fn an_unknown_scheme_is_refused() {
    let dir = temp_dir("exact-refused");
    let out = dir.join("out");
    let mut args = exact_args(&out, &[]);
    let k = args.iter().position(|a| a == "time.scheme=exact").unwrap();
    args[k] = "time.scheme=rk4".into();
    let o = phcf(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("time.scheme") && err.contains("\"exact\""), "{err}");
    assert!(!out.exists(), "nothing written");
}

/// `exact` for a model that is not linear (the two shipped nonlinear scenarios) is refused with
/// one line naming `time.scheme`, by `run` and by `theory`, and nothing is written.
#[test]
fn exact_is_refused_for_a_nonlinear_model() {
    let dir = temp_dir("exact-nonlinear");
    let out = dir.join("out");
    for name in ["bando", "log-barrier"] {
        let file = scenario(name);
        let file = file.to_str().unwrap();
        for command in ["run", "theory"] {
            let mut args = vec![command, file, "--set", "time.scheme=exact"];
            if command == "run" {
                args.extend(["--out", out.to_str().unwrap()]);
            }
            let o = phcf(&args);
            assert_eq!(o.status.code(), Some(2), "{args:?}");
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(err.lines().count(), 1, "{err}");
            assert!(err.contains("time.scheme = \"exact\"") && err.contains("linear"), "{err}");
            assert!(!out.exists(), "nothing written");
        }
    }
}

/// `phcf convergence --reference exact` prints the exact sampler's reference beside the
/// closed-form errors and records it in the metadata of `convergence.parquet`.
#[test]
fn convergence_against_the_exact_sampler() {
    let dir = temp_dir("exact-convergence");
    let out = dir.join("conv");
    let o = phcf_ok(&[
        "convergence",
        scenario("open-loop").to_str().unwrap(),
        "--dt",
        "0.1,0.05",
        "--time",
        "1",
        "--replicas",
        "2000",
        "--seed",
        "3",
        "--reference",
        "exact",
        "--out",
        out.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("reference: the exact sampler"), "{text}");
    assert!(text.contains("estimate − exact"), "{text}");
    let (_, meta) = read(&out, "convergence.parquet");
    assert_eq!(meta["phcf.convergence.reference"], "exact");
    assert_eq!(meta["phcf.convergence.speed_variance.exact_seed"], "5", "seed S + steps");
    let v: f64 = meta["phcf.convergence.speed_variance.exact_estimate"].parse().unwrap();
    assert!(v.is_finite() && v > 0.0);
    let bad = phcf(&["convergence", scenario("open-loop").to_str().unwrap(), "--reference", "x"]);
    assert_eq!(bad.status.code(), Some(2));
}

/// Under the exact sampler collisions are counted at the record times (it has no steps in
/// between): `collision_probability`, its binomial SE and `earliest_collision_time` equal a
/// count made in the test from `replicas.parquet`, the first record time at which a replica's
/// `min_gap` is below `analysis.collision_gap` (5.4, between ℓ = 5 and h* = 7.05, so that some of
/// the 600 replicas collide and others do not: the comparison can fail either way).
#[test]
fn exact_collisions_are_counted_at_the_record_times() {
    let dir = temp_dir("exact-collisions");
    let out = dir.join("run");
    ok(&exact_args(&out, &["--set", "analysis.collision_gap=5.4", "--per-replica"]));
    let (reps, _) = read(&out, "replicas.parquet");
    let replica = match reps.column("replica") {
        Some(phcf_output::Column::U64(v)) => v,
        other => panic!("replica: {other:?}"),
    };
    let (t, min_gap) = (f64s(&reps, "t"), f64s(&reps, "min_gap"));
    let mut first = std::collections::BTreeMap::new();
    for ((&r, &t), &g) in replica.iter().zip(t).zip(min_gap) {
        if g < 5.4 {
            let e = first.entry(r).or_insert(t);
            *e = f64::min(*e, t);
        }
    }
    let count = first.len() as f64;
    assert!(0.0 < count && count < 600.0, "{count} of 600 collide: the check would be empty");
    let (summary, _) = read(&out, "summary.parquet");
    let (p, se, _, _) = quantity(&summary, "collision_probability");
    assert_eq!(p, count / 600.0);
    assert_eq!(se, (p * (1.0 - p) / 600.0).sqrt());
    let earliest = first.values().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(quantity(&summary, "earliest_collision_time").0, earliest);
}
