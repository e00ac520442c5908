//! Overrides through the binary: switching the kind of a shipped scenario from the command line
//! (`--set` of the new kind's keys drops the file's keys of the old kind), wrong-kind `--set`s,
//! and `--unset`, for `phcf run`, `phcf theory` and `phcf convergence`.
//!
//! The kernels of the nonlinear models are another branch's: these tests check exit codes,
//! messages and files, never simulated values.

use crate::util::*;
use std::path::Path;
use toml::{Table, Value};

/// The shipped scenarios whose kinds are switched.
const SHIPPED: [&str; 5] = ["closed-loop", "open-loop", "uncontrolled", "bando", "log-barrier"];

/// Every control kind with the `--set`s of its keys.
const CONTROLS: [(&str, &[&str]); 5] = [
    ("none", &["control.kind=none"]),
    ("open-loop", &["control.kind=open-loop", "control.gamma=0.1", "control.speed=2.05"]),
    (
        "linear",
        &[
            "control.kind=closed-loop",
            "control.function=linear",
            "control.gamma=1",
            "control.time_gap=1",
            "control.vehicle_length=5",
        ],
    ),
    (
        "bando",
        &[
            "control.kind=closed-loop",
            "control.function=bando",
            "control.gamma=1",
            "control.max_speed=2",
            "control.critical_gap=7.05",
            "control.width=1",
        ],
    ),
    (
        "saturated",
        &[
            "control.kind=closed-loop",
            "control.function=saturated",
            "control.gamma=1",
            "control.time_gap=1",
            "control.vehicle_length=5",
            "control.max_speed=3",
        ],
    ),
];

/// Every potential with the `--set`s of its keys.
const POTENTIALS: [(&str, &[&str]); 2] = [
    ("quadratic", &["model.potential=quadratic"]),
    ("log-barrier", &["model.potential=log-barrier", "model.barrier=1", "model.contact=1"]),
];

/// A run of 10 steps, 2 replicas.
const TINY: [&str; 6] = [
    "--set",
    "time.horizon=0.01",
    "--set",
    "time.record_every=0.01",
    "--set",
    "analysis.stationary_from=0",
];

fn table(text: &str) -> Table {
    text.parse().unwrap_or_else(|e| panic!("{e}: {text}"))
}

/// The keys of `[name]` in a scenario table.
fn keys(t: &Table, name: &str) -> Vec<String> {
    t.get(name).and_then(Value::as_table).map_or(vec![], |t| t.keys().cloned().collect())
}

/// `phcf <command> FILE --set …` for the switch of `table` to a kind with `sets`: exit 0, one
/// warning line naming the file's keys of the old kind (if any), and for `run` a resolved
/// scenario whose `[table]` holds exactly the common keys and the typed ones.
fn switch(dir: &Path, command: &str, file: &str, table_name: &str, kind: &str, sets: &[&str]) {
    let path = scenario(file);
    let text = std::fs::read_to_string(&path).unwrap();
    let out = dir.join(format!("{command}-{file}-{kind}"));
    let mut args = vec![command, path.to_str().unwrap()];
    for s in sets {
        args.extend(["--set", s]);
    }
    if command == "run" {
        args.extend(TINY);
        args.extend(["--replicas", "2", "--quiet", "--out", out.to_str().unwrap()]);
    }
    let o = phcf(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{file} → {kind}: {err}");
    let typed: Vec<String> = sets
        .iter()
        .filter_map(|s| s.split_once('=').map(|(k, _)| k))
        .filter_map(|k| k.strip_prefix(&format!("{table_name}.")))
        .map(str::to_string)
        .collect();
    let common = |k: &String| table_name == "model" && ["alpha", "beta", "sigma"].contains(&&k[..]);
    let gone: Vec<String> = keys(&table(&text), table_name)
        .into_iter()
        .filter(|k| !common(k) && !typed.contains(k))
        .collect();
    let dropped: Vec<&str> = err.lines().filter(|l| l.contains("dropped the file's")).collect();
    if gone.is_empty() {
        assert!(dropped.is_empty(), "{file} → {kind}: {err}");
    } else {
        assert_eq!(dropped.len(), 1, "{file} → {kind}: {err}");
        assert!(dropped[0].starts_with("warning: ") && dropped[0].contains(path.to_str().unwrap()));
        for k in &gone {
            assert!(dropped[0].contains(&format!("{table_name}.{k}")), "{k}: {}", dropped[0]);
        }
    }
    if command == "run" {
        let (_, meta) = read(&out, "summary.parquet");
        let resolved = table(&meta["phcf.scenario"]);
        let mut have = keys(&resolved, table_name);
        have.retain(|k| !common(k));
        let mut want = typed.clone();
        if table_name == "model" && kind != "quadratic" {
            // The default written into the resolved scenario of a nonlinear model.
            want.retain(|k| k != "potential");
            want.push("potential".into());
        }
        have.sort();
        want.sort();
        assert_eq!(have, want, "{file} → {kind}: {}", meta["phcf.scenario"]);
        // What ran reloads: the resolved scenario is a valid scenario.
        let again = dir.join(format!("{file}-{kind}-resolved.toml"));
        std::fs::write(&again, &meta["phcf.scenario"]).unwrap();
        phcf_ok(&["theory", again.to_str().unwrap()]);
    }
}

#[test]
fn every_shipped_scenario_switches_to_every_control_and_potential() {
    let dir = temp_dir("overrides-switch");
    for command in ["run", "theory"] {
        for file in SHIPPED {
            for (kind, sets) in CONTROLS {
                switch(&dir, command, file, "control", kind, sets);
            }
            for (kind, sets) in POTENTIALS {
                switch(&dir, command, file, "model", kind, sets);
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `phcf ARGS` is exit 2 with one line on stderr containing each of `needles`, and writes no
/// `out`.
fn refused(args: &[&str], out: &Path, needles: &[&str]) {
    let o = phcf(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: not one line: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: {err:?} lacks {n:?}");
    }
    assert!(!out.exists(), "{args:?}: created {}", out.display());
}

#[test]
fn wrong_kind_sets_and_bad_unsets_are_refused() {
    let dir = temp_dir("overrides-refused");
    let closed = scenario("closed-loop");
    let open = scenario("open-loop");
    let (closed, open) = (closed.to_str().unwrap(), open.to_str().unwrap());
    let out = dir.join("out");
    let out_s = out.to_str().unwrap();
    let cases: [(&str, Vec<&str>, Vec<&str>); 5] = [
        // A typed key of the old kind stays an error after the switch.
        (
            closed,
            vec![
                "--set",
                "control.kind=open-loop",
                "--set",
                "control.speed=2",
                "--set",
                "control.time_gap=1",
            ],
            vec!["control.time_gap = 1: must be absent for control.kind = \"open-loop\""],
        ),
        (
            closed,
            vec![
                "--set",
                "control.function=bando",
                "--set",
                "control.max_speed=2",
                "--set",
                "control.critical_gap=7",
                "--set",
                "control.vehicle_length=5",
            ],
            vec!["control.vehicle_length = 5: must be absent for control.function = \"bando\""],
        ),
        (
            open,
            vec!["--set", "model.barrier=1"],
            vec!["model.barrier = 1: must be absent for model.potential = \"quadratic\""],
        ),
        (
            open,
            vec!["--unset", "control.sped"],
            vec![
                "--unset `control.sped`: the file has no key `control.sped` (the closest key it has is `control.speed`)",
            ],
        ),
        (closed, vec!["--unset", "control.speed"], vec!["the file has no key `control.speed`"]),
    ];
    for (file, args, needles) in &cases {
        for command in ["run", "theory", "convergence", "sweep", "mlmc"] {
            let mut all = vec![command, *file];
            match command {
                "sweep" => all.extend(["--grid", "control.gamma=1,2"]),
                "mlmc" => all.extend(["--quantity", "speed_variance", "--epsilon", "0.1"]),
                _ => {}
            }
            all.extend(args);
            if command != "theory" {
                all.extend(["--out", out_s]);
            }
            let mut needles = needles.clone();
            needles.push(file);
            refused(&all, &out, &needles);
        }
    }
    // The unset key is gone before validation: a required one is then missing.
    refused(
        &["run", closed, "--unset", "control.time_gap", "--out", out_s],
        &out,
        &["missing key `control.time_gap`"],
    );
    refused(&["theory", closed, "--unset", "control"], &out, &["expected --unset table.key"]);
    // `--unset` of the old kind's keys switches without a warning.
    let o = phcf_ok(&[
        "theory",
        closed,
        "--unset",
        "control.time_gap",
        "--unset",
        "control.vehicle_length",
        "--set",
        "control.kind=open-loop",
        "--set",
        "control.speed=2",
    ]);
    assert!(o.stderr.is_empty(), "{}", String::from_utf8_lossy(&o.stderr));
    // --resume takes no overrides: refused on a real checkpointed folder (so the refusal
    // cannot come from a missing folder), naming the override, and the checkpoint is kept.
    let interrupted = checkpointed_run(&dir.join("interrupted"));
    let checkpoint = interrupted.join(".phcf-work").join("checkpoint.bin");
    let before = std::fs::read(&checkpoint).unwrap();
    let i_s = interrupted.to_str().unwrap();
    for (flag, value) in [("--unset", "control.gamma"), ("--set", "control.gamma=2")] {
        let o = phcf(&["run", "--resume", i_s, flag, value, "--quiet"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "--resume with {flag}: {err}");
        assert!(err.contains(flag) && err.contains("--resume"), "{flag}: {err:?}");
        assert_eq!(std::fs::read(&checkpoint).unwrap(), before, "{flag} touched the checkpoint");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run of the closed loop stopped by SIGINT after its first checkpoint (exit 130, as
/// `tests/reliability.rs` checks): a folder `phcf run --resume` continues.
fn checkpointed_run(out: &Path) -> std::path::PathBuf {
    use std::process::{Command, Stdio};
    let sc = scenario("closed-loop");
    let mut child = Command::new(env!("CARGO_BIN_EXE_phcf"))
        .args(["run", sc.to_str().unwrap(), "--replicas", "6144", "--seed", "5"])
        .args(["--set", "time.dt=0.005", "--set", "time.horizon=40"])
        .args(["--set", "analysis.stationary_from=20"])
        .args(["--trajectories", "0", "--threads", "1", "--quiet", "--checkpoint-every", "0.05"])
        .args(["--out", out.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let checkpoint = out.join(".phcf-work").join("checkpoint.bin");
    for _ in 0..1000 {
        if checkpoint.exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(checkpoint.exists(), "no checkpoint was written");
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
    assert_eq!(child.wait().unwrap().code(), Some(130), "SIGINT after the checkpoint");
    assert!(checkpoint.exists() && out.join(".phcf-work").join("run.json").exists());
    out.to_path_buf()
}

/// Issue 16: an override that makes a key of the file invalid is exit 2 with one line ending
/// in the exact fix, and the command with the fix added runs.
#[test]
fn an_override_that_invalidates_the_file_says_the_exact_fix() {
    let dir = temp_dir("overrides-fix");
    let closed = scenario("closed-loop");
    let closed = closed.to_str().unwrap();
    let out = dir.join("out");
    let out_s = out.to_str().unwrap();
    let cases: [(&[&str], &str); 3] = [
        (&["time.horizon=5"], "; add --set analysis.stationary_from=2"),
        (
            &["time.horizon=0.15"],
            "; add --set time.record_every=0.075 --set analysis.stationary_from=0.06",
        ),
        (
            &["time.horizon=0.4", "time.dt=0.2"],
            "; add --set time.record_every=0.2 --set analysis.stationary_from=0.16",
        ),
    ];
    for (sets, fix) in cases {
        for command in ["run", "theory"] {
            let mut args = vec![command, closed];
            for s in sets {
                args.extend(["--set", s]);
            }
            if command == "run" {
                args.extend(["--replicas", "2", "--quiet", "--out", out_s]);
            }
            let o = phcf(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert_eq!(err.trim_end().lines().count(), 1, "{err}");
            assert!(err.trim_end().ends_with(fix), "{err:?} does not end with {fix:?}");
            assert!(!out.exists(), "{args:?} wrote {out_s}");
            let (_, added) = err.trim_end().rsplit_once("; add ").unwrap();
            args.extend(added.split(' '));
            let o = phcf(&args);
            assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
            if command == "run" {
                std::fs::remove_dir_all(&out).unwrap();
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
