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
