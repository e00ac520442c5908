//! Reliability: bad input is refused before any work, an interrupted run resumes bit for bit,
//! and blow-up is accounted for.

use crate::util::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

const BASE: &str = r#"name = "base"
[road]
vehicles = 6
length = 30.0
[model]
alpha = 0.8
beta = 0.5
sigma = 1.0
[control]
kind = "closed-loop"
gamma = 1.0
time_gap = 1.5
vehicle_length = 2.0
[time]
dt = 0.01
horizon = 1.0
record_every = 0.1
[ensemble]
replicas = 10
seed = 1
[analysis]
stationary_from = 0.5
"#;

fn edit(from: &str, to: &str) -> Vec<u8> {
    assert!(BASE.contains(from), "{from}");
    BASE.replacen(from, to, 1).into_bytes()
}

/// Runs `phcf run FILE ARGS --out OUT` on a scenario of `bytes` and checks the refusal: exit
/// code 2, one line on stderr naming the file (for scenario errors) and containing `needle`,
/// and no output folder.
fn refused(dir: &Path, case: &str, bytes: &[u8], args: &[&str], needle: &str, names_file: bool) {
    let file = dir.join(format!("{case}.toml"));
    std::fs::write(&file, bytes).unwrap();
    let out = dir.join(format!("{case}-out"));
    let mut all = vec!["run", file.to_str().unwrap(), "--quiet"];
    all.extend_from_slice(args);
    if !args.contains(&"--out") {
        all.extend(["--out", out.to_str().unwrap()]);
    }
    let o = phcf(&all);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{case}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{case}: not one line: {err}");
    assert!(err.contains(needle), "{case}: {err:?} lacks {needle:?}");
    if names_file {
        assert!(err.contains(file.to_str().unwrap()), "{case}: {err} does not name the file");
    }
    assert!(!out.exists(), "{case}: created {}", out.display());
}

#[test]
fn every_kind_of_bad_input_is_refused_before_any_work() {
    let dir = temp_dir("badinput");
    let ok = BASE.as_bytes();
    let scenario_cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("missing-table", edit("[road]\nvehicles = 6\nlength = 30.0\n", ""), "[road]"),
        ("missing-key", edit("length = 30.0\n", ""), "road.length"),
        ("wrong-type", edit("vehicles = 6", "vehicles = \"six\""), "road.vehicles"),
        ("unknown-key", edit("alpha = 0.8", "alpah = 0.8"), "did you mean `model.alpha`"),
        ("n-below-2", edit("vehicles = 6", "vehicles = 1"), ">= 2"),
        ("l-not-positive", edit("length = 30.0", "length = 0.0"), "road.length"),
        ("non-finite", edit("sigma = 1.0", "sigma = nan"), "model.sigma"),
        ("negative-alpha", edit("alpha = 0.8", "alpha = -0.8"), "model.alpha"),
        ("negative-beta", edit("beta = 0.5", "beta = -0.5"), "model.beta"),
        ("negative-sigma", edit("sigma = 1.0", "sigma = -1.0"), "model.sigma"),
        ("negative-gamma", edit("gamma = 1.0", "gamma = -1.0"), "control.gamma"),
        ("zero-gamma-with-control", edit("gamma = 1.0", "gamma = 0.0"), "control.gamma"),
        ("t-not-positive", edit("time_gap = 1.5", "time_gap = 0.0"), "control.time_gap"),
        ("l-negative", edit("vehicle_length = 2.0", "vehicle_length = -1.0"), "vehicle_length"),
        ("dt-not-positive", edit("dt = 0.01", "dt = 0.0"), "time.dt"),
        ("horizon-below-dt", edit("horizon = 1.0", "horizon = 0.001"), "time.horizon"),
        ("record-not-whole", edit("record_every = 0.1", "record_every = 0.015"), "record_every"),
        (
            "too-many-rows",
            edit("horizon = 1.0\nrecord_every = 0.1", "horizon = 20000.0\nrecord_every = 0.01"),
            "10^7",
        ),
        ("zero-replicas", edit("replicas = 10", "replicas = 0"), "ensemble.replicas"),
        ("unknown-kind", edit("kind = \"closed-loop\"", "kind = \"cruise\""), "control.kind"),
        ("not-toml", b"this is [not toml".to_vec(), "TOML"),
        ("not-utf8", vec![0x6e, 0x61, 0xff, 0xfe, 0x3d], "UTF-8"),
    ];
    for (case, bytes, needle) in &scenario_cases {
        refused(&dir, case, bytes, &[], needle, true);
    }
    let file_out = dir.join("a-file");
    std::fs::write(&file_out, b"x").unwrap();
    let flag_cases: Vec<(&str, Vec<&str>, &str)> = vec![
        ("bad-set", vec!["--set", "model.alpha"], "--set"),
        ("bad-set-key", vec!["--set", "model.alpah=1"], "model.alpha"),
        ("bad-shard", vec!["--shard", "3/2"], "--shard"),
        ("bad-shard-text", vec!["--shard", "half"], "--shard"),
        ("out-is-a-file", vec!["--out", file_out.to_str().unwrap()], "is a file"),
        ("unwritable", vec!["--out", "/proc/phcf-cannot-create/out"], "cannot"),
        ("zero-threads", vec!["--threads", "0"], "--threads"),
    ];
    for (case, args, needle) in &flag_cases {
        refused(&dir, case, ok, args, needle, false);
    }
    assert_eq!(std::fs::read(&file_out).unwrap(), b"x", "the file given as --out is untouched");
    // An existing result without --force: refused, and the result is unchanged.
    let done = dir.join("done");
    let file = dir.join("ok.toml");
    std::fs::write(&file, ok).unwrap();
    phcf_ok(&["run", file.to_str().unwrap(), "--quiet", "--out", done.to_str().unwrap()]);
    let before = std::fs::read(done.join("summary.parquet")).unwrap();
    let o = phcf(&["run", file.to_str().unwrap(), "--quiet", "--out", done.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert_eq!(std::fs::read(done.join("summary.parquet")).unwrap(), before);
}

#[test]
fn doubtful_but_valid_input_runs_with_one_warning_line() {
    let dir = temp_dir("doubtful");
    let cases = [
        (
            "unstable",
            BASE.replace("alpha = 0.8", "alpha = 0.1")
                .replace("beta = 0.5", "beta = 0.0")
                .replace("time_gap = 1.5", "time_gap = 0.5")
                .into_bytes(),
            "stability condition",
        ),
        ("negative-gaps", edit("length = 30.0", "length = 1.0"), "negative"),
    ];
    for (case, bytes, needle) in cases {
        let file = dir.join(format!("{case}.toml"));
        std::fs::write(&file, &bytes).unwrap();
        let out = dir.join(case);
        let o =
            phcf_ok(&["run", file.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning:")).collect();
        assert_eq!(warnings.len(), 1, "{case}: {err}");
        assert!(warnings[0].contains(needle) && warnings[0].contains("theory"), "{case}: {err}");
    }
}

fn run_args(out: &Path) -> Vec<String> {
    [
        "run",
        scenario("closed-loop").to_str().unwrap(),
        "--replicas",
        "768",
        "--seed",
        "3",
        "--set",
        "time.dt=0.005",
        "--set",
        "time.horizon=40",
        "--set",
        "analysis.stationary_from=20",
        "--trajectories",
        "70",
        "--per-replica",
        "--threads",
        "2",
        "--quiet",
        "--checkpoint-every",
        "0.1",
        "--out",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec()
}

/// Starts a run, waits until it has written a checkpoint, sends `signal`, and returns the exit
/// status; then resumes it.
fn interrupt_and_resume(out: &Path, signal: &str) -> i32 {
    let mut child = Command::new(env!("CARGO_BIN_EXE_phcf"))
        .args(run_args(out))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let checkpoint = out.join(".phcf-work").join("checkpoint.bin");
    for _ in 0..600 {
        if checkpoint.exists() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(checkpoint.exists(), "no checkpoint was written");
    let pid = child.id().to_string();
    assert!(Command::new("kill").args([signal, &pid]).status().unwrap().success());
    let status = child.wait().unwrap();
    let code = status.code().unwrap_or(-1);
    let resumed = phcf(&["run", "--resume", out.to_str().unwrap(), "--quiet"]);
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    code
}

#[test]
fn interrupted_runs_resume_bit_for_bit() {
    let dir = temp_dir("resume");
    let full = dir.join("full");
    let args = run_args(&full);
    phcf_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let files = [
        "timeseries.parquet",
        "summary.parquet",
        "histograms.parquet",
        "trajectories.parquet",
        "replicas.parquet",
    ];
    // The checkpoint carries the quantile summaries exactly (768 replicas: they compress).
    assert!(read(&full, "timeseries.parquet").0.column("q05").is_some());
    for signal in ["-INT", "-KILL"] {
        let out: PathBuf = dir.join(signal.trim_start_matches('-'));
        let code = interrupt_and_resume(&out, signal);
        if signal == "-INT" {
            assert_eq!(code, 130, "SIGINT: exits non-zero after writing the checkpoint");
        }
        for f in files {
            assert!(
                bits(&read(&full, f).0) == bits(&read(&out, f).0),
                "{signal}: {f} differs from the uninterrupted run"
            );
        }
        assert!(!out.join(".phcf-work").exists(), "{signal}: work folder left behind");
    }
    // The checkpoints carried a collision state that matters (gaps below ℓ = 5 in part of the
    // replicas), and it resumed exactly (summary.parquet above).
    let (summary, _) = read(&full, "summary.parquet");
    let p = quantity(&summary, "collision_probability").0;
    assert!(p > 0.0 && p < 1.0, "collision_probability {p}");
    assert!(quantity(&summary, "earliest_collision_time").0 > 0.0);
}

/// A strongly unstable closed loop (max Re λ = 0.139) over a long horizon overflows: replicas
/// drop out as they diverge, no statistic is NaN while at least two replicas remain, and the
/// summary counts them.
#[test]
fn blow_up_is_accounted_for() {
    let dir = temp_dir("blowup");
    let text = BASE
        .replace("vehicles = 6", "vehicles = 10")
        .replace("length = 30.0", "length = 20.0")
        .replace("alpha = 0.8", "alpha = 0.1")
        .replace("beta = 0.5", "beta = 0.0")
        .replace("gamma = 1.0", "gamma = 2.0")
        .replace("time_gap = 1.5", "time_gap = 0.5")
        .replace("vehicle_length = 2.0", "vehicle_length = 0.0")
        .replace("dt = 0.01", "dt = 0.05")
        .replace("horizon = 1.0", "horizon = 4000.0")
        .replace("record_every = 0.1", "record_every = 5.0")
        .replace("replicas = 10", "replicas = 200")
        .replace("stationary_from = 0.5", "stationary_from = 10.0");
    let file = dir.join("blowup.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("run");
    let o = phcf_ok(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("diverged").count(), 1, "stderr says so once: {err}");
    let (ts, _) = read(&out, "timeseries.parquet");
    let mut first_drop = None;
    for obs in phcf_core::OBSERVABLES {
        let rows = series(&ts, obs);
        for w in rows.windows(2) {
            assert!(w[1].1 <= w[0].1, "{obs}: count grows at t = {}", w[1].0);
        }
        for &(t, count, mean, var) in &rows {
            if count >= 1 {
                assert!(mean.is_finite(), "{obs} at t = {t}: mean {mean} with {count} replicas");
            }
            if count >= 2 {
                assert!(var.is_finite(), "{obs} at t = {t}: variance {var} ({count} replicas)");
            }
            if count < 200 && first_drop.is_none() {
                first_drop = Some(t);
            }
        }
        assert!(rows.iter().any(|r| r.1 > 0 && r.1 < 200), "{obs}: no partial count");
    }
    let (summary, _) = read(&out, "summary.parquet");
    let diverged = quantity(&summary, "diverged_replicas").0;
    assert!(diverged > 0.0 && diverged <= 200.0);
    assert_eq!(Some(quantity(&summary, "earliest_divergence_time").0), first_drop);
}
