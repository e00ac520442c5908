//! `phcf rare` (adaptive multilevel splitting): against the exact first-passage law of the
//! mean speed's walk down to p ≈ 10⁻¹², against plain Monte Carlo on the nonlinear log
//! barrier, unbiasedness at n = 20 (with a biased estimator as the negative control), the same
//! bits for any thread count, and bad input.
//!
//! Every statistical check is a z-test of the mean of R independent AMS runs with the SE of
//! their sample standard deviation (the CLT over the runs: the false-alarm probabilities are
//! nominal, for the normal limit), at the suite's total α = 10⁻⁴ per test, Bonferroni over
//! its checks; each case has a fixed seed.

use crate::util::*;
use crate::weak_common::{ALPHA, threads, z_crit};
use phcf_ensemble::rare::{Dynamics, Estimate, Event, Problem, RunResult, Score, run_all};
use phcf_scenario::{Overrides, Scenario};
use phcf_theory::first_passage::Ar1;
use std::path::Path;

/// The scenario `name` with `sets`.
fn load(name: &str, sets: &[&str]) -> Scenario {
    let o = Overrides { sets: sets.iter().map(|s| s.to_string()).collect(), unsets: vec![] };
    phcf_scenario::load_with(&scenario(name), &o).expect("a valid scenario").scenario
}

/// The AMS problem of `s` for `event` to T = the horizon with n, k and the max score.
fn problem(s: &Scenario, event: &str, n: u32, k: u32) -> Problem {
    scored(s, event, n, k, Score::Max)
}

/// [`problem`] with `score`.
fn scored(s: &Scenario, event: &str, n: u32, k: u32, score: Score) -> Problem {
    let e = Event::parse(event).unwrap();
    let steps = (s.grid.horizon() / s.grid.dt()).round() as u64;
    let dynamics =
        Dynamics::with_score(s.model, s.integrator, s.grid.dt(), steps, e, score).unwrap();
    let initial = phcf_core::State::uniform(&s.model, s.initial_speed).unwrap();
    Problem { dynamics, initial, replicas: n, kill: k, seed: s.seed }
}

/// R runs on the machine's threads.
fn runs(p: &Problem, r: u32) -> (Estimate, Vec<RunResult>) {
    let pool = phcf_ensemble::pool(threads()).unwrap();
    let res = pool.install(|| run_all(p, r, &|_| {})).unwrap();
    (Estimate::of(&res, p.dynamics.model().vehicles(), p.dynamics.steps()), res)
}

/// P(max_k ±p̄_k > ±x) of the scheme's exact walk (quadrature, independent of AMS).
fn walk_probability(s: &Scenario, p: &Problem) -> f64 {
    let e = p.dynamics.event();
    let w = Ar1::of_scheme(&s.model, s.grid.dt()).unwrap();
    let w = if e.below { Ar1 { b: -w.b, ..w } } else { w };
    let x = w.exceedance(e.coordinate(&p.initial), e.target(), p.dynamics.steps());
    assert!(x.error < 1e-2 * x.probability, "{x:?}");
    x.probability
}

/// The uncontrolled ring: p̄ is the Gaussian random walk of steps σ√δt/√N under both schemes
/// (the forces sum to 0 on the ring, and BAOAB's friction has no mean mode without control).
/// AMS (n = 200, k = 1, R = 40) against the walk's exact first-passage probability: at
/// p ≈ 10⁻⁹ with the max score and with the time-to-go score, at p ≈ 10⁻¹² with the
/// time-to-go score (Euler–Maruyama), and at 10⁻⁶ below (BAOAB, `mean_speed<x`, max score):
/// four checks. (At 10⁻¹² the max score's runs are too heavy-tailed for 40 of them: 15 went
/// extinct and their mean was 3.3 SE low; see README. The continuous-time reflection formula
/// 2Φ̄(x√N/(σ√T)) is 15–25 % above the walk at these K = 250 steps: `first_passage`'s tests
/// check the walk against it with the Broadie–Glasserman–Kou shift.)
#[test]
fn uncontrolled_first_passage_equals_the_walk_down_to_1e_12() {
    let common = ["time.dt=0.01", "time.horizon=2.5", "analysis.stationary_from=1"];
    let cases = [
        ("euler-maruyama", "mean_speed>2.16", Score::Max, 11u64),
        ("euler-maruyama", "mean_speed>2.16", Score::TimeToGo, 14),
        ("euler-maruyama", "mean_speed>2.485", Score::TimeToGo, 12),
        ("baoab", "mean_speed<-1.73", Score::Max, 13),
    ];
    let crit = z_crit(ALPHA, cases.len());
    for (scheme, event, score, seed) in cases {
        let mut sets = common.to_vec();
        let scheme_set = format!("time.scheme={scheme}");
        let seed_set = format!("ensemble.seed={seed}");
        sets.extend([scheme_set.as_str(), seed_set.as_str()]);
        let s = load("uncontrolled", &sets);
        let p = scored(&s, event, 200, 1, score);
        let truth = walk_probability(&s, &p);
        let (e, _) = runs(&p, 40);
        let z = (e.estimate - truth) / e.std_error;
        eprintln!("{scheme} {event} {score:?}: {e:?}, truth {truth:.4e}, z {z:.2}");
        assert!(z.abs() < crit, "{scheme} {event}: {} ± {} vs {truth}", e.estimate, e.std_error);
        assert!(e.relative_error < 0.5, "{scheme} {event}: {e:?}");
    }
    // The levels ask for what is checked: p ≤ 10⁻⁹ and ≤ 10⁻¹¹.
    let s = load("uncontrolled", &common);
    assert!(walk_probability(&s, &problem(&s, "mean_speed>2.16", 2, 1)) < 1.5e-9);
    assert!(walk_probability(&s, &problem(&s, "mean_speed>2.485", 2, 1)) < 1e-11);
}

/// The open and the closed loop: p̄ is the Ornstein–Uhlenbeck AR(1) walk of the scheme
/// (a = 1 − γδt); AMS against its first-passage probability by quadrature at p ≈ 5·10⁻⁶ and
/// 10⁻⁵. Two checks.
#[test]
fn ou_first_passage_equals_the_quadrature() {
    let common = ["time.dt=0.02", "time.horizon=5", "analysis.stationary_from=2"];
    let cases = [("open-loop", "mean_speed>3.9", 21u64), ("closed-loop", "mean_speed>2.85", 22)];
    let crit = z_crit(ALPHA, cases.len());
    for (name, event, seed) in cases {
        let seed_set = format!("ensemble.seed={seed}");
        let mut sets = common.to_vec();
        sets.push(&seed_set);
        let s = load(name, &sets);
        let p = problem(&s, event, 200, 1);
        let truth = walk_probability(&s, &p);
        let (e, _) = runs(&p, 40);
        let z = (e.estimate - truth) / e.std_error;
        eprintln!("{name} {event}: {e:?}, truth {truth:.4e}, z {z:.2}");
        assert!(truth < 2e-5, "{name}: {truth}");
        assert!(z.abs() < crit, "{name} {event}: {} ± {} vs {truth}", e.estimate, e.std_error);
    }
}

/// Unbiasedness at n = 20, k = 1 (the generalised estimator is unbiased for any n, with ties:
/// here many paths never rise above p̄(0) = 0 and share the score 0): the mean of 4000 runs
/// equals the walk's probability (p ≈ 4·10⁻⁴, N = 4, K = 50) within its SE. Negative
/// control: Cérou and Guyader's weight (1 − k/n)^Q, which ignores the ties (K_q > k), is
/// biased on the same runs and must be rejected at the same critical value. Two checks.
#[test]
fn unbiased_at_twenty_replicas_and_the_tie_blind_weight_is_not() {
    let sets = [
        "road.vehicles=4",
        "road.length=28.2",
        "time.dt=0.02",
        "time.horizon=1",
        "analysis.stationary_from=0.4",
        "ensemble.seed=31",
    ];
    let s = load("uncontrolled", &sets);
    let p = problem(&s, "mean_speed>1.7", 20, 1);
    let truth = walk_probability(&s, &p);
    let (e, res) = runs(&p, 4000);
    let crit = z_crit(ALPHA, 2);
    let z = (e.estimate - truth) / e.std_error;
    eprintln!("n = 20: {e:?}, truth {truth:.4e}, z {z:.2}");
    assert!(z.abs() < crit, "{} ± {} vs {truth}", e.estimate, e.std_error);
    let blind: Vec<f64> = res
        .iter()
        .map(|r| {
            let w = (19.0f64 / 20.0).powi(r.iterations() as i32);
            if r.extinct { 0.0 } else { w * f64::from(r.reached) / 20.0 }
        })
        .collect();
    let (m, se) = mean_se(&blind);
    let zb = (m - truth) / se;
    eprintln!("tie-blind: {m:.4e} ± {se:.2e}, z {zb:.2}");
    assert!(zb.abs() > crit, "the tie-blind weight is not rejected: {m} ± {se} vs {truth}");
}

fn mean_se(xs: &[f64]) -> (f64, f64) {
    crate::weak_common::mean_se(xs)
}

/// The log barrier (a nonlinear potential; no closed form): P(some gap < x before T) by AMS
/// against `phcf run`'s `collision_probability` with `analysis.collision_gap = x` (the same
/// event, checked at every step), within the combined SE, at p ≈ 5·10⁻³; then at x = 5.05,
/// where the same plain run sees no collision, AMS gives a positive estimate below the plain
/// run's 95 % upper bound 3/R_MC (and below the first). Two checks of the first kind.
#[test]
fn barrier_collisions_equal_plain_monte_carlo_then_go_beyond_it() {
    let dir = temp_dir("rare-barrier");
    let sets = ["time.dt=0.01", "time.horizon=5", "analysis.stationary_from=2"];
    let s = load("log-barrier", &sets);
    let mc_replicas = 20_000u64;
    let plain = |x: f64| {
        let out = dir.join(format!("run-{x}"));
        let mut a = vec!["run".to_string(), scenario("log-barrier").to_str().unwrap().to_string()];
        for set in sets.iter().map(|s| s.to_string()).chain([format!("analysis.collision_gap={x}")])
        {
            a.extend(["--set".to_string(), set]);
        }
        a.extend(
            ["--replicas", &mc_replicas.to_string(), "--seed", "41", "--quiet", "--trajectories"]
                .map(String::from),
        );
        a.extend(["0".to_string(), "--out".to_string(), out.to_str().unwrap().to_string()]);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        phcf_ok(&a);
        let (t, _) = read(&out, "summary.parquet");
        let (est, se, _, _) = quantity(&t, "collision_probability");
        (est, se)
    };
    let (mc, mc_se) = plain(5.45);
    let p = problem(&s, "min_gap<5.45", 200, 1);
    let (e, _) = runs(&p, 40);
    let z = (e.estimate - mc) / (e.std_error.powi(2) + mc_se.powi(2)).sqrt();
    eprintln!("min_gap<5.45: AMS {e:?}; plain {mc} ± {mc_se}; z {z:.2}");
    assert!(mc > 1e-3 && mc < 2e-2, "the level is in plain Monte Carlo's range: {mc}");
    assert!(
        z.abs() < z_crit(ALPHA, 1),
        "AMS {} ± {} vs plain {mc} ± {mc_se}",
        e.estimate,
        e.std_error
    );
    let (mc0, _) = plain(5.05);
    assert_eq!(mc0, 0.0, "plain Monte Carlo sees a collision below 5.05");
    let p = problem(&s, "min_gap<5.05", 200, 1);
    let (far, _) = runs(&p, 20);
    eprintln!("min_gap<5.05: AMS {far:?}");
    assert!(far.estimate > 0.0 && far.relative_error < 0.5, "{far:?}");
    assert!(far.ci_high < 3.0 / mc_replicas as f64 && far.estimate < e.estimate, "{far:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn rare_cli(args: &[&str], out: &Path) -> std::process::Output {
    let mut all = vec!["rare"];
    all.extend_from_slice(args);
    all.extend(["--out", out.to_str().unwrap()]);
    phcf(&all)
}

/// The files, their columns and metadata, and the same bits for 1 and 3 threads (each run is
/// a pure function of (seed, run) on the AMS stream family).
#[test]
fn files_and_the_same_bits_for_any_thread_count() {
    let dir = temp_dir("rare-threads");
    let open = scenario("open-loop");
    let base = [
        open.to_str().unwrap(),
        "--event",
        "mean_speed>3.4",
        "--set",
        "time.dt=0.02",
        "--set",
        "time.horizon=5",
        "--set",
        "analysis.stationary_from=2",
        "--replicas",
        "50",
        "--kill",
        "3",
        "--runs",
        "5",
        "--quiet",
    ];
    let mut outs = Vec::new();
    for t in ["1", "3"] {
        let out = dir.join(format!("t{t}"));
        let mut a = base.to_vec();
        a.extend(["--threads", t]);
        let o = rare_cli(&a, &out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        outs.push(out);
    }
    for f in ["rare.parquet", "levels.parquet", "summary.parquet"] {
        let (a, ma) = read(&outs[0], f);
        let (b, _) = read(&outs[1], f);
        assert_eq!(bits(&a), bits(&b), "{f} differs between 1 and 3 threads");
        assert_eq!(ma["phcf.rare.event"], "mean_speed>3.4");
        assert_eq!(ma["phcf.rare.replicas"], "50");
        assert_eq!(ma["phcf.replicas"], "50");
        assert!(ma.contains_key("phcf.scenario") && ma.contains_key("phcf.rare.streams"));
    }
    let (runs, _) = read(&outs[0], "rare.parquet");
    let (levels, _) = read(&outs[0], "levels.parquet");
    let (summary, _) = read(&outs[0], "summary.parquet");
    assert_eq!(runs.num_rows(), 5);
    let iters: u64 = match runs.column("iterations") {
        Some(phcf_output::Column::U64(v)) => v.iter().sum(),
        other => panic!("{other:?}"),
    };
    assert_eq!(levels.num_rows() as u64, iters, "one level row per run and iteration");
    let est = f64s(&runs, "estimate");
    let mean = est.iter().sum::<f64>() / 5.0;
    assert_eq!(f64s(&summary, "estimate")[0], mean);
    let (_, se, theory, z) = quantity(&summary, "probability");
    assert!(theory.is_some() && z.is_some() && se > 0.0);
    assert_eq!(theory_kind(&summary, "probability").as_deref(), Some("scheme"));
    for c in ["relative_error", "ci_low", "ci_high", "mean_iterations"] {
        assert!(f64s(&summary, c)[0].is_finite(), "{c}");
    }
    // The JSON twin.
    let mut a = base.to_vec();
    a.extend(["--format", "json"]);
    let o = rare_cli(&a, &dir.join("json"));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["estimate"].as_f64(), Some(mean));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Bad input: exit 2, one line naming the flag or key and the allowed values, nothing written.
#[test]
fn bad_rare_input_exits_2_with_one_line_and_writes_nothing() {
    let dir = temp_dir("rare-bad");
    let open = scenario("open-loop");
    let barrier = scenario("log-barrier");
    let (open, barrier) = (open.to_str().unwrap(), barrier.to_str().unwrap());
    let cases: Vec<(&str, Vec<&str>, &str)> = vec![
        ("unknown-event", vec![open, "--event", "energy>3"], "--event energy>3: must be"),
        ("no-threshold", vec![open, "--event", "mean_speed>"], "--event"),
        ("gap-above", vec![open, "--event", "min_gap>3"], "--event min_gap>3"),
        ("reached-at-0", vec![open, "--event", "mean_speed>2"], "already reached at t = 0"),
        ("reached-gap", vec![open, "--event", "min_gap<8"], "already reached at t = 0"),
        (
            "n-le-k",
            vec![open, "--event", "mean_speed>3", "--replicas", "5", "--kill", "5"],
            "--kill 5",
        ),
        ("kill-0", vec![open, "--event", "mean_speed>3", "--kill", "0"], "--kill 0"),
        ("one-run", vec![open, "--event", "mean_speed>3", "--runs", "1"], "--runs 1"),
        ("barrier-gap", vec![barrier, "--event", "min_gap<4.5"], "model.contact"),
        (
            "exact",
            vec![open, "--event", "mean_speed>3", "--set", "time.scheme=exact"],
            "time.scheme",
        ),
        (
            "no-noise",
            vec![open, "--event", "mean_speed>3", "--set", "model.sigma=0"],
            "model.sigma",
        ),
        (
            "two-point",
            vec![open, "--event", "mean_speed>3", "--set", "time.noise=two-point"],
            "time.noise = \"two-point\"",
        ),
        ("time-off-grid", vec![open, "--event", "mean_speed>3", "--time", "0.0005"], "--time"),
        ("variance-0", vec![open, "--event", "speed_variance>0"], "speed_variance>0"),
        ("threads-0", vec![open, "--event", "mean_speed>3", "--threads", "0"], "--threads"),
        ("bad-score", vec![open, "--event", "mean_speed>3", "--score", "min"], "--score min"),
    ];
    for (tag, args, needle) in cases {
        let out = dir.join(tag);
        let o = rare_cli(&args, &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{tag}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{tag}: {err}");
        assert!(err.contains(needle), "{tag}: {err}");
        assert!(!out.exists(), "{tag}: wrote {}", out.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
