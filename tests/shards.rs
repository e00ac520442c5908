//! Shards run as separate processes and merged: bit-identical to one run; bad sets refused.

use crate::util::*;
use std::path::Path;

fn run_args<'a>(name: &'a str, out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "run",
        Box::leak(scenario(name).to_str().unwrap().to_string().into_boxed_str()),
        "--replicas",
        "600",
        "--seed",
        "5",
        "--set",
        "time.dt=0.01",
        "--set",
        "time.horizon=4",
        "--set",
        "analysis.stationary_from=2",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    a
}

const FILES: [&str; 3] = ["timeseries.parquet", "summary.parquet", "histograms.parquet"];

#[test]
fn one_three_and_five_shards_merge_to_the_single_run_bit_for_bit() {
    let dir = temp_dir("shards");
    for name in ["open-loop", "closed-loop"] {
        let single = dir.join(format!("{name}-single"));
        phcf_ok(&run_args(name, &single, &[]));
        for n in [1, 3, 5] {
            let mut shards = Vec::new();
            for i in 0..n {
                let out = dir.join(format!("{name}-{n}-{i}"));
                let shard = format!("{i}/{n}");
                let shard: &str = Box::leak(shard.into_boxed_str());
                phcf_ok(&run_args(name, &out, &["--shard", shard]));
                let (_, meta) = read(&out, "timeseries.parquet");
                assert_eq!(meta["phcf.shard"], shard);
                shards.push(out);
            }
            let merged = dir.join(format!("{name}-{n}-merged"));
            let mut args = vec!["merge"];
            args.extend(shards.iter().rev().map(|p| p.to_str().unwrap())); // any order
            args.extend(["--out", merged.to_str().unwrap()]);
            phcf_ok(&args);
            // Including the quantile columns (600 replicas: the summary compresses).
            assert!(read(&merged, "timeseries.parquet").0.column("q95").is_some());
            for f in FILES {
                assert!(
                    bits(&read(&single, f).0) == bits(&read(&merged, f).0),
                    "{name}, {n} shards: {f} differs from the single run"
                );
            }
        }
    }
}

#[test]
fn missing_overlapping_and_mismatched_shards_are_refused() {
    let dir = temp_dir("badshards");
    let part = |i: u32, seed: &'static str| {
        let out = dir.join(format!("p{i}-{seed}"));
        let shard: &str = Box::leak(format!("{i}/3").into_boxed_str());
        let mut args = run_args("open-loop", &out, &["--shard", shard]);
        let k = args.iter().position(|a| *a == "5").unwrap();
        args[k] = seed;
        phcf_ok(&args);
        out
    };
    let (p0, p1, p2, q1) = (part(0, "5"), part(1, "5"), part(2, "5"), part(1, "6"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let merged = dir.join("merged");
    let cases: [(Vec<String>, &str); 4] = [
        (vec![s(&p0), s(&p2)], "missing"),
        (vec![s(&p0), s(&p1), s(&p1), s(&p2)], "overlapping"),
        (vec![s(&p0), s(&q1), s(&p2)], "phcf.scenario"),
        (vec![s(&p0), s(&dir.join("nowhere")), s(&p2)], "nowhere"),
    ];
    for (dirs, needle) in cases {
        let mut args: Vec<&str> = vec!["merge"];
        args.extend(dirs.iter().map(String::as_str));
        args.extend(["--out", merged.to_str().unwrap()]);
        let out = phcf(&args);
        let msg = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{needle}: {msg}");
        assert!(msg.contains(needle) && msg.lines().count() == 1, "{needle}: {msg}");
        assert!(!merged.exists(), "{needle}: a refused merge wrote {}", merged.display());
    }
    // The other seed is named by the shard folder that differs.
    let out = phcf(&["merge", &s(&p0), &s(&q1), &s(&p2), "--out", merged.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&out.stderr).contains(&s(&q1)));
}

/// The shipped job-array scripts, run as Slurm would (one process per task, with the
/// SLURM_ARRAY_* variables), give the single run's files.
#[test]
fn slurm_array_scripts_reproduce_the_single_run() {
    let dir = temp_dir("slurm");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let single = dir.join("single");
    let sc = scenario("closed-loop");
    let common =
        ["--set", "time.dt=0.01", "--set", "time.horizon=4", "--set", "analysis.stationary_from=2"];
    let mut args = vec!["run", sc.to_str().unwrap(), "--replicas", "400", "--seed", "8", "--quiet"];
    args.extend(common);
    args.extend(["--out", single.to_str().unwrap()]);
    phcf_ok(&args);
    // The scripts take no --set: give them a scenario file with the same resolved values.
    let text = std::fs::read_to_string(&sc).unwrap();
    let text = text
        .replace("dt = 0.001", "dt = 0.01")
        .replace("horizon = 250.0", "horizon = 4.0")
        .replace("stationary_from = 100.0", "stationary_from = 2.0");
    let small = dir.join("small.toml");
    std::fs::write(&small, text).unwrap();
    let out = dir.join("array");
    for task in 0..3 {
        let status = std::process::Command::new("bash")
            .arg(root.join("scripts/slurm/run_array.sbatch"))
            .args([small.to_str().unwrap(), out.to_str().unwrap(), "400", "8"])
            .env("PHCF", env!("CARGO_BIN_EXE_phcf"))
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .env("SLURM_ARRAY_TASK_MIN", "0")
            .status()
            .unwrap();
        assert!(status.success(), "task {task}");
    }
    let status = std::process::Command::new("bash")
        .arg(root.join("scripts/slurm/merge.sbatch"))
        .args([out.to_str().unwrap(), "3"])
        .env("PHCF", env!("CARGO_BIN_EXE_phcf"))
        .status()
        .unwrap();
    assert!(status.success());
    for f in FILES {
        let merged = bits(&read(&out.join("merged"), f).0);
        assert!(bits(&read(&single, f).0) == merged, "{f} differs from the single run");
    }
}
