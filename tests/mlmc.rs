//! `phcf mlmc` through the binary: bad input is refused before any work, the output files and
//! their JSON twin, and bit-identical results for any thread count.

use crate::util::*;
use phcf_output::Column;
use std::path::Path;

fn mlmc(args: &[&str], out: &Path) -> std::process::Output {
    let mut all = vec!["mlmc", args[0]];
    all.extend_from_slice(&args[1..]);
    all.extend(["--out", out.to_str().unwrap()]);
    phcf(&all)
}

#[test]
fn bad_mlmc_input_exits_2_with_one_line_and_writes_nothing() {
    let dir = temp_dir("mlmc-bad");
    let open = scenario("open-loop");
    let open = open.to_str().unwrap();
    let cases: Vec<(&str, Vec<&str>, &str)> = vec![
        ("unknown-quantity", vec!["--quantity", "speed", "--epsilon", "0.1"], "--quantity"),
        ("zero-epsilon", vec!["--quantity", "energy", "--epsilon", "0.1,0"], "--epsilon"),
        ("negative-epsilon", vec!["--quantity", "energy", "--epsilon=-1"], "--epsilon"),
        (
            "time-off-records",
            vec!["--quantity", "energy", "--epsilon", "0.1", "--time", "1.05"],
            "record_every",
        ),
        (
            "unstable-dt0",
            vec!["--quantity", "energy", "--epsilon", "0.1", "--time", "10", "--dt0", "5"],
            "--dt0 5",
        ),
        (
            "dt0-not-dividing",
            vec!["--quantity", "energy", "--epsilon", "0.1", "--time", "1", "--dt0", "0.3"],
            "--dt0 0.3",
        ),
        (
            "zero-threads",
            vec!["--quantity", "energy", "--epsilon", "0.1", "--threads", "0"],
            "--threads",
        ),
        (
            "test-one-sample",
            vec!["--quantity", "energy", "--epsilon", "0.1", "--test", "--samples", "1"],
            "--samples",
        ),
        (
            "max-level-1",
            vec!["--quantity", "energy", "--epsilon", "0.1", "--max-level", "1"],
            "--max-level 1: must be from 2 to 20",
        ),
        (
            "one-initial-sample",
            vec!["--quantity", "energy", "--epsilon", "0.1", "--initial-samples", "1"],
            "--initial-samples",
        ),
        (
            "test-levels-0",
            vec!["--quantity", "energy", "--epsilon", "0.1", "--test", "--levels", "0"],
            "--levels 0",
        ),
        (
            "bad-set",
            vec!["--quantity", "energy", "--epsilon", "0.1", "--set", "model.alpah=1"],
            "model.alpha",
        ),
    ];
    // A folder that holds a `phcf run` result is refused (its summary.parquet is not ours).
    let run_dir = dir.join("a-run");
    std::fs::create_dir_all(&run_dir).unwrap();
    std::fs::write(run_dir.join("timeseries.parquet"), b"x").unwrap();
    let o = mlmc(&[open, "--quantity", "energy", "--epsilon", "0.1"], &run_dir);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!run_dir.join("summary.parquet").exists() && !run_dir.join("mlmc.parquet").exists());
    for (case, args, needle) in cases {
        let out = dir.join(case);
        let mut all = vec![open];
        all.extend(args);
        let o = mlmc(&all, &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{case}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{case}: not one line: {err}");
        assert!(err.contains(needle), "{case}: {err:?} lacks {needle:?}");
        assert!(!out.exists(), "{case}: created {}", out.display());
    }
}

fn f64_col<'a>(t: &'a phcf_output::Table, name: &str) -> &'a [f64] {
    f64s(t, name)
}

#[test]
fn mlmc_writes_its_files_and_json_and_is_thread_independent() {
    let dir = temp_dir("mlmc-files");
    let closed = scenario("closed-loop");
    let args = |threads: &'static str| {
        vec![
            closed.to_str().unwrap().to_string(),
            "--quantity".into(),
            "speed_variance".into(),
            "--time".into(),
            "1".into(),
            "--epsilon".into(),
            "0.02,0.01".into(),
            "--test".into(),
            "--levels".into(),
            "3".into(),
            "--samples".into(),
            "300".into(),
            "--threads".into(),
            threads.into(),
            "--format".into(),
            "json".into(),
        ]
    };
    let mut reference = None;
    for threads in ["1", "2", "5"] {
        let out = dir.join(threads);
        let a = args(threads);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = mlmc(&a, &out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("δt_0 = 0.1 (default"), "the chosen δt_0 is said: {err}");
        let (levels, meta) = read(&out, "mlmc.parquet");
        let (summary, _) = read(&out, "summary.parquet");
        let names: Vec<&str> = levels.columns.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "epsilon",
                "level",
                "dt",
                "samples",
                "mean_diff",
                "var_diff",
                "mean_fine",
                "var_fine",
                "kurtosis",
                "check",
                "cost"
            ]
        );
        assert_eq!(meta.get("phcf.mlmc.dt0").map(String::as_str), Some("0.1"));
        assert_eq!(meta.get("phcf.mlmc.quantity").map(String::as_str), Some("speed_variance"));
        assert!(meta.contains_key("phcf.scenario") && meta.contains_key("phcf.version"));
        // The convergence test's 4 rows (ε null) come first, then each ε's levels.
        let Some(Column::OptF64(eps)) = levels.column("epsilon") else { panic!("epsilon") };
        assert!(eps[..4].iter().all(Option::is_none) && eps[4..].iter().all(Option::is_some));
        assert_eq!(f64_col(&summary, "epsilon"), [0.02, 0.01]);
        let (est, se, theory, z) = quantity(&summary, "speed_variance");
        let theory = theory.expect("the linear model has E[V(T)] in continuous time");
        assert!((z.unwrap() - (est - theory) / se).abs() < 1e-9);
        // JSON on stdout is the same numbers.
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
        assert_eq!(v["summary"][0]["estimate"].as_f64(), Some(est));
        assert_eq!(v["levels"].as_array().unwrap().len(), levels.num_rows());
        let files = (bits(&levels), bits(&summary));
        match &reference {
            None => reference = Some(files),
            Some(r) => assert!(r == &files, "{threads} threads differ from 1"),
        }
    }
}

/// Issue 14's check on a nonlinear model: on Bando's optimal-velocity model (the shipped
/// `bando` scenario, the closed loop with the tanh speed function), the MLMC estimate of
/// E[V(T)] (`speed_variance` at T = 5) agrees with a plain Monte-Carlo `phcf run` of the same
/// scenario at the finest step δt_L that MLMC used (`dt_finest`).
///
/// Setting: σ = 0.5 (`--set model.sigma=0.5`, five times the file's) so that the speeds deviate
/// by ≈ 0.4 and the gaps reach the curved part of V; T = 5 is short against the growth time
/// 1/0.151 of the scenario's linear instability, so V(T) stays moderate (≈ 0.19) and no replica
/// collides or diverges (asserted: `count` = replicas). ε = 10⁻³ gives SE_mlmc ≈ 7·10⁻⁴.
///
/// Bias: the MLMC estimator Σ_l mean(P_l − P_{l−1}) telescopes, so it is an *unbiased*
/// estimator of E[P_L], the expectation of the scheme at δt_L — which is exactly what the run
/// at δt = δt_L estimates, without bias. The MLMC bias estimate (`bias`, ≤ ε/√2 by design)
/// bounds E[P_L] − E[P] against continuous time; both sides share that discretisation bias, so
/// it cancels and the bias term of the tolerance is 0 (adding it would only weaken the test).
///
/// Statistic: the two estimates are independent (MLMC level streams and the run's replica
/// streams are different Philox families; different seeds too), each a mean of many i.i.d.
/// samples (≥ 10⁴ on level 0, which carries almost all of the MLMC variance, and 2·10⁴ run
/// replicas), so D = MLMC − run is ≈ N(0, SE_mlmc² + SE_run²) with SE_run = √(variance/count)
/// at t = T. One two-sided check at false-alarm probability 10⁻⁴: z = Φ⁻¹(1 − 5·10⁻⁵) = 3.89.
///
/// Power: the test must be able to fail. The discretisation bias between δt_0 = 0.1 and δt_L,
/// Σ_{l≥1} mean(P_l − P_{l−1}), is asserted to exceed the tolerance: an MLMC whose levels did
/// not converge to the run's scheme at δt_L (or a run on the level-0 step) would be caught.
#[test]
fn mlmc_on_bando_agrees_with_a_plain_run_at_its_finest_step() {
    let dir = temp_dir("mlmc-bando");
    let bando = scenario("bando");
    let bando = bando.to_str().unwrap();
    let (time, sigma) = ("5", "model.sigma=0.5");
    let out = dir.join("mlmc");
    let o = mlmc(
        &[
            bando,
            "--quantity",
            "speed_variance",
            "--time",
            time,
            "--epsilon",
            "0.001",
            "--seed",
            "7",
            "--set",
            sigma,
            "--format",
            "json",
        ],
        &out,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let s = &v["summary"][0];
    let field = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("summary.{k}: {s}"));
    let (est, se_mlmc, dt_finest) = (field("estimate"), field("std_error"), field("dt_finest"));
    let levels = v["levels"].as_array().unwrap();
    let corrections: f64 = levels[1..].iter().map(|l| l["mean_diff"].as_f64().unwrap()).sum();
    // The same numbers are in summary.parquet.
    let (summary, _) = read(&out, "summary.parquet");
    assert_eq!(f64s(&summary, "dt_finest"), [dt_finest]);

    let run_dir = dir.join("run");
    let dt = format!("time.dt={dt_finest}");
    let replicas: u64 = 20_000;
    phcf_ok(&[
        "run",
        bando,
        "--set",
        sigma,
        "--set",
        &format!("time.horizon={time}"),
        "--set",
        "analysis.stationary_from=2",
        "--set",
        &dt,
        "--replicas",
        &replicas.to_string(),
        "--seed",
        "8",
        "--trajectories",
        "0",
        "--quiet",
        "--out",
        run_dir.to_str().unwrap(),
    ]);
    let (ts, _) = read(&run_dir, "timeseries.parquet");
    let &(t, count, mean, variance) =
        series(&ts, "speed_variance").last().expect("speed_variance rows");
    assert!((t - 5.0).abs() < 1e-9, "last record at {t}");
    assert_eq!(count, replicas, "no replica collided or diverged");
    let se_run = (variance / count as f64).sqrt();

    let z = 3.89; // two-sided, false-alarm probability 1e-4
    let tolerance = z * (se_mlmc * se_mlmc + se_run * se_run).sqrt();
    let diff = est - mean;
    eprintln!(
        "bando E[V(5)]: mlmc {est:.6} ± {se_mlmc:.2e} (δt_L = {dt_finest}, {} levels), \
         run {mean:.6} ± {se_run:.2e} ({count} replicas); diff {diff:.2e}, tolerance {tolerance:.2e} \
         (z = {z}); corrections Σ_(l≥1) {corrections:.2e}",
        levels.len()
    );
    assert!(diff.abs() <= tolerance, "mlmc {est} ± {se_mlmc} vs run {mean} ± {se_run}");
    assert!(corrections.abs() > tolerance, "no power: Σ corrections {corrections} ≤ {tolerance}");
}

/// Issue 26: `phcf mlmc` under `time.noise = "two-point"` and `"three-point"` on the shipped
/// closed loop (E[V(T)], T = 1, ε = 0.01, with `--test` on levels 0..=4, 2000 samples each).
///
/// - It runs, says on stderr that β = 0, and records the noise: `phcf.mlmc.noise`,
///   `phcf.mlmc.coupling`, the resolved scenario (`phcf.scenario`) and the JSON summary's
///   `noise`; bit-identical files for 1 and 2 threads.
/// - The estimate against the exact values, as the Gaussian tests of
///   `crates/ensemble/src/mlmc/tests.rs` do: the linear model's scheme has the Gaussian mean and
///   covariance under either law, so E[P_L] is phcf-theory's scheme moment at δt_L
///   (`Quantity::scheme_theory`); |estimate − E[P_L]|/SE < 4.6 (2 cases at 4.2·10⁻⁶), and
///   |estimate − E[P]| ≤ kε against the continuous theory, k = (z + 1)/√2, z = 4.42 (2 cases at
///   10⁻⁵), after Giles' bias estimate kept |E[P_L] − E[P]| ≤ ε/√2 (asserted with the exact b).
/// - The fitted β of the convergence test (levels 2..=4): each log₂ V_l has SE
///   √((κ − 1)/N)/ln 2 ≈ 0.05 (κ ≈ 3.6, N = 2000), the slope over 3 levels √(1/2) of that,
///   ≈ 0.036; |β| < 0.18 (5 SE, false alarm 5.7·10⁻⁷ per fit) and not near 1.
#[test]
fn mlmc_under_discrete_noise_runs_and_is_thread_independent() {
    use phcf_core::{Control, Model};
    use phcf_ensemble::mlmc::Quantity;
    let dir = temp_dir("mlmc-noise");
    let closed = scenario("closed-loop");
    let model =
        Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0).unwrap()).unwrap();
    let q = Quantity::parse("speed_variance").unwrap();
    let eps = 0.01;
    let k = (4.42 + 1.0) / 2f64.sqrt();
    for noise in ["two-point", "three-point"] {
        let mut reference = None;
        for threads in ["1", "2"] {
            let out = dir.join(format!("{noise}-{threads}"));
            let set = format!("time.noise={noise}");
            let o = mlmc(
                &[
                    closed.to_str().unwrap(),
                    "--quantity",
                    "speed_variance",
                    "--time",
                    "1",
                    "--epsilon",
                    "0.01",
                    "--test",
                    "--levels",
                    "4",
                    "--samples",
                    "2000",
                    "--set",
                    &set,
                    "--threads",
                    threads,
                    "--format",
                    "json",
                ],
                &out,
            );
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(o.status.success(), "{noise}: {err}");
            assert!(err.contains(&format!("note: time.noise = \"{noise}\"")), "{err}");
            let (levels, meta) = read(&out, "mlmc.parquet");
            let (summary, smeta) = read(&out, "summary.parquet");
            for m in [&meta, &smeta] {
                assert_eq!(m.get("phcf.mlmc.noise").map(String::as_str), Some(noise));
                assert!(m.contains_key("phcf.mlmc.coupling"));
                let sc = m.get("phcf.scenario").expect("phcf.scenario");
                assert!(sc.contains(&format!("noise = \"{noise}\"")), "{sc}");
            }
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
            assert_eq!(v["summary"][0]["noise"].as_str(), Some(noise));
            let files = (bits(&levels), bits(&summary));
            match &reference {
                None => reference = Some(files),
                Some(r) => assert!(r == &files, "{noise}: {threads} threads differ from 1"),
            }
            if threads == "2" {
                continue;
            }
            let s = &v["summary"][0];
            let field = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("summary.{k}: {s}"));
            let (est, se, dt_finest) = (field("estimate"), field("std_error"), field("dt_finest"));
            let theory = field("theory");
            assert_eq!(s["reached_max_level"].as_bool(), Some(false));
            let finest = q.scheme_theory(&model, dt_finest, 1.0, 2.05).unwrap();
            let b = (finest - theory).abs();
            let z = (est - finest) / se;
            let beta = v["test"]["beta"].as_f64().unwrap();
            eprintln!(
                "{noise}: estimate {est:.5} ± {se:.1e}, E[P_L] {finest:.5} (δt_L = {dt_finest}), \
                 theory {theory:.5}: z = {z:.2}, |error| = {:.2} ε, |b| = {:.2} ε; test β = {beta:.3}",
                (est - theory).abs() / eps,
                b / eps
            );
            assert!(z.abs() < 4.6, "{noise}: z = {z} against the scheme at δt_L");
            assert!(b <= eps / 2f64.sqrt(), "{noise}: bias {b} at δt_L = {dt_finest}");
            assert!((est - theory).abs() <= k * eps, "{noise}: |{est} − {theory}| > {k} ε");
            assert!(beta.abs() < 0.18, "{noise}: β = {beta}");
        }
    }
}
