//! Mixed fleets (`[[fleet]]`, README "Mixed fleets"): a homogeneous fleet gives today's rows
//! bit for bit; a mixed fleet's files are the same for every thread count, kernel, shard split
//! and resume; its class observables are where the README says; bad input is refused with one
//! line naming the class and the key, and nothing is written.

use crate::util::*;
use phcf_output::{Column, Table};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// The shipped closed-loop scenario with `fleet` appended (TOML text), written to `dir`.
fn with_fleet(dir: &Path, tag: &str, fleet: &str) -> PathBuf {
    let base = std::fs::read_to_string(scenario("closed-loop")).unwrap();
    let path = dir.join(format!("{tag}.toml"));
    std::fs::write(&path, format!("{base}\n{fleet}")).unwrap();
    path
}

/// Two classes with different γ, T, ℓ and σ, one with a quenched list of time gaps, spread
/// around the ring (vehicles of both kinds of steering: the linear loop and Bando's V).
const MIXED: &str = r#"
[[fleet]]
name = "human"
function = "bando"
max_speed = 4.0
critical_gap = 7.0
gamma = 0.8
[[fleet]]
name = "automated"
count = 4
gamma = 2.0
time_gap = [1.2, 1.4, 1.6, 1.8]
vehicle_length = 4.5
sigma = 0.2
[[fleet]]
name = "idle"
count = 0
"#;

/// `phcf run` of `file` into `out`, short, with `extra` arguments.
fn run(file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
    for s in ["time.horizon=6", "analysis.stationary_from=3", "time.dt=0.01"] {
        args.extend(["--set", s]);
    }
    args.extend(["--replicas", "150"]);
    args.extend(extra);
    phcf(&args)
}

fn ok(file: &Path, out: &Path, extra: &[&str]) {
    let o = run(file, out, extra);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

const FILES: [&str; 4] =
    ["timeseries.parquet", "summary.parquet", "histograms.parquet", "trajectories.parquet"];

/// The rows of `t` whose column `col` is not a class's (no `[`).
fn ring_rows(t: &Table, col: &str) -> Table {
    let Some(Column::Utf8(names)) = t.column(col) else { return t.clone() };
    let keep: Vec<usize> = (0..names.len()).filter(|&i| !names[i].contains('[')).collect();
    let pick = |c: &Column| c.select(keep.iter().copied());
    Table { columns: t.columns.iter().map(|(n, c)| (n.clone(), pick(c))).collect() }
}

/// A homogeneous fleet — one class, or two of the same law, or one class overriding
/// `[control]` back to the plain ring's values — gives the plain ring's rows bit for bit,
/// and the class of the whole ring has the ring's mean speed and speed variance.
#[test]
fn a_homogeneous_fleet_gives_todays_rows_bit_for_bit() {
    let dir = temp_dir("fleet-homogeneous");
    let plain = dir.join("plain");
    ok(&scenario("closed-loop"), &plain, &[]);
    let fleets = [
        ("one", "[[fleet]]\nname = \"all-of-them\"\n"),
        ("two", "[[fleet]]\nname = \"a\"\ncount = 7\n[[fleet]]\nname = \"b\"\n"),
        ("override", "[[fleet]]\nname = \"h\"\ngamma = 1.0\nsigma = 1.0\n"),
    ];
    for (tag, fleet) in fleets {
        let file = with_fleet(&dir, tag, fleet);
        let out = dir.join(tag);
        let extra: &[&str] = if tag == "override" {
            &["--set", "control.gamma=3", "--set", "model.sigma=0.1"]
        } else {
            &[]
        };
        ok(&file, &out, extra);
        for (f, col) in [("timeseries.parquet", "observable"), ("summary.parquet", "quantity")] {
            let got = ring_rows(&read(&out, f).0, col);
            assert!(bits(&read(&plain, f).0) == bits(&got), "{tag}: {f} differs");
        }
        for f in ["histograms.parquet", "trajectories.parquet"] {
            assert!(bits(&read(&plain, f).0) == bits(&read(&out, f).0), "{tag}: {f} differs");
        }
        if tag == "one" {
            let (ts, _) = read(&out, "timeseries.parquet");
            for obs in ["mean_speed", "speed_variance", "min_gap"] {
                let (ring, class) = (series(&ts, obs), series(&ts, &format!("{obs}[all-of-them]")));
                assert!(ring == class, "{obs}: the one class is the ring");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A mixed fleet: the same files on 1 and 3 threads, on every kernel this host runs, in two
/// shards merged; its class rows are there, in the README's names.
#[test]
fn a_mixed_fleet_is_the_same_on_every_thread_count_kernel_and_shard_split() {
    let dir = temp_dir("fleet-determinism");
    let file = with_fleet(&dir, "mixed", MIXED);
    let one = dir.join("one");
    ok(&file, &one, &["--threads", "1"]);
    let files = |out: &Path| FILES.map(|f| bits(&read(out, f).0));
    let want = files(&one);
    let three = dir.join("three");
    ok(&file, &three, &["--threads", "3"]);
    assert!(files(&three) == want, "3 threads differ from 1");
    for kernel in ["scalar", "portable", "avx2", "avx512"] {
        if ["avx2", "avx512"].contains(&kernel) && phcf_core::Isa::from_name(kernel).is_none() {
            eprintln!("fleet: this host has no {kernel}, skipped");
            continue;
        }
        let out = dir.join(kernel);
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_phcf"));
        cmd.env("PHCF_KERNEL", kernel);
        let mut args = vec!["run".to_string(), file.to_str().unwrap().into()];
        for s in ["time.horizon=6", "analysis.stationary_from=3", "time.dt=0.01"] {
            args.extend(["--set".into(), s.into()]);
        }
        args.extend(["--replicas", "150", "--quiet", "--out"].map(String::from));
        args.push(out.to_str().unwrap().into());
        let o = cmd.args(&args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(files(&out) == want, "PHCF_KERNEL={kernel} differs");
    }
    let shards: Vec<PathBuf> = (0..2).map(|i| dir.join(format!("shard{i}"))).collect();
    for (i, s) in shards.iter().enumerate() {
        ok(&file, s, &["--shard", &format!("{i}/2")]);
    }
    let merged = dir.join("merged");
    merge_ok(&shards, &merged);
    for f in ["timeseries.parquet", "summary.parquet", "histograms.parquet"] {
        assert!(bits(&read(&one, f).0) == bits(&read(&merged, f).0), "merged {f} differs");
    }
    let (ts, _) = read(&one, "timeseries.parquet");
    let names = strs(&ts, "observable");
    for class in ["human", "automated"] {
        for obs in ["mean_speed", "speed_variance", "min_gap"] {
            let name = format!("{obs}[{class}]");
            assert!(names.contains(&name), "{name} in timeseries.parquet");
        }
    }
    assert!(!names.iter().any(|n| n.contains("[idle]")), "an empty class has no rows");
    let (summary, _) = read(&one, "summary.parquet");
    let (v, se, theory, _) = quantity(&summary, "speed_variance_limit_mean[automated]");
    assert!(v > 0.0 && se > 0.0 && theory.is_none(), "{v} ± {se}");
    // The ring's rows carry the dense theory of the mixed ring (Bando humans: linearised;
    // unstable here, so no limits).
    let (_, _, theory, _) = quantity(&summary, "max_re_lambda");
    assert!(theory.is_some_and(|l| l > 0.0), "the mixed ring's theory: {theory:?}");
    assert_eq!(theory_kind(&summary, "max_re_lambda").as_deref(), Some("linearised"));
    // The classes differ: their limit speed variances are far apart (σ 1 against 0.2).
    let (h, hse, _, _) = quantity(&summary, "speed_variance_limit_mean[human]");
    assert!((h - v) / (hse * hse + se * se).sqrt() > 10.0, "{h} ± {hse} vs {v} ± {se}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A mixed run interrupted by SIGKILL after a checkpoint resumes to the files of the
/// uninterrupted run, bit for bit.
#[test]
fn an_interrupted_mixed_run_resumes_bit_for_bit() {
    let dir = temp_dir("fleet-resume");
    let file = with_fleet(&dir, "mixed", MIXED);
    let long = |out: &Path| -> Vec<String> {
        let mut a = vec!["run".to_string(), file.to_str().unwrap().into()];
        for s in ["time.horizon=40", "analysis.stationary_from=20", "time.dt=0.01"] {
            a.extend(["--set".into(), s.into()]);
        }
        let rest = ["--replicas", "1024", "--threads", "2", "--checkpoint-every", "0.1", "--quiet"];
        a.extend(rest.map(String::from));
        a.extend(["--out".into(), out.to_str().unwrap().into()]);
        a
    };
    let full = dir.join("full");
    let o = phcf(&long(&full).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("killed");
    let seen = interrupt_at_checkpoint(&long(&out), &out, "-KILL", Duration::from_secs(30));
    assert!(seen, "no checkpoint was written");
    resume_ok(&out);
    for f in FILES {
        assert!(bits(&read(&full, f).0) == bits(&read(&out, f).0), "{f} differs");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--set`, `--unset` and `phcf sweep --grid` reach the keys of a class.
#[test]
fn overrides_and_sweeps_reach_class_keys() {
    let dir = temp_dir("fleet-overrides");
    let file = with_fleet(&dir, "mixed", MIXED);
    // Moving the automated vehicles' σ to the humans' makes their variance limits meet.
    let out = dir.join("set");
    ok(&file, &out, &["--set", "fleet.automated.sigma=1", "--set", "fleet.human.gamma=0.5"]);
    let resolved = &read(&out, "summary.parquet").1["phcf.scenario"];
    assert!(resolved.contains("gamma = 0.5") && resolved.contains("sigma = 1"), "{resolved}");
    // --unset of the class's list: the class takes [control]'s time gap.
    let out = dir.join("unset");
    ok(&file, &out, &["--unset", "fleet.automated.time_gap"]);
    let resolved = &read(&out, "summary.parquet").1["phcf.scenario"];
    assert!(!resolved.contains("1.4"), "{resolved}");
    let sweep = dir.join("sweep");
    let mut args = vec!["sweep", file.to_str().unwrap(), "--out", sweep.to_str().unwrap()];
    args.extend(["--grid", "fleet.automated.count=0:4:3", "--quiet", "--replicas", "40"]);
    for s in [
        "time.horizon=2",
        "analysis.stationary_from=1",
        "time.dt=0.01",
        "fleet.automated.time_gap=1.5",
    ] {
        args.extend(["--set", s]);
    }
    phcf_ok(&args);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Bad input: exit 2, one line naming the class (or road key) and the key, nothing written.
#[test]
fn bad_fleets_are_refused_with_one_line() {
    let dir = temp_dir("fleet-bad");
    let cases: [(&str, &str, &[&str]); 11] = [
        ("[[fleet]]\nname = \"a\"\ncount = 3\n", "fleet.a.count", &[]),
        ("[[fleet]]\nname = \"a\"\n[[fleet]]\nname = \"b\"\n", "fleet.b.count", &[]),
        ("[[fleet]]\nname = \"a\"\ncount = 30\n[[fleet]]\nname = \"b\"\n", "fleet.a.count", &[]),
        (
            "[[fleet]]\nname = \"a\"\ncount = 2\ntime_gap = [1.0]\n[[fleet]]\nname = \"b\"\n",
            "fleet.a.time_gap",
            &[],
        ),
        ("[[fleet]]\nname = \"a\"\nspeed = 2.0\n", "fleet.a.speed", &[]),
        ("[[fleet]]\nname = \"a\"\nkind = \"open-loop\"\n", "fleet.a.speed", &[]),
        ("[[fleet]]\nname = \"a\"\ngamma = -1.0\n", "fleet.a.gamma", &[]),
        ("[[fleet]]\nname = \"a\"\nsigma = -1.0\n", "fleet.a.sigma", &[]),
        ("[[fleet]]\nname = \"a\"\n[[fleet]]\nname = \"a\"\ncount = 1\n", "fleet.a.name", &[]),
        ("[[fleet]]\nname = \"a\"\nwheels = 4\n", "fleet.a", &[]),
        (
            "[[fleet]]\nname = \"a\"\n[[fleet]]\nname = \"b\"\ncount = 1\ngamma = 2.0\n",
            "road.order[3]",
            &["--set", "road.order=[\"a\",\"a\",\"c\"]"],
        ),
    ];
    for (i, (fleet, key, extra)) in cases.iter().enumerate() {
        let file = with_fleet(&dir, &format!("bad{i}"), fleet);
        let out = dir.join(format!("out{i}"));
        let o = run(&file, &out, extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{fleet}: {err}");
        assert_eq!(err.lines().count(), 1, "{fleet}: {err}");
        assert!(err.contains(key), "{fleet}: {err} should name {key}");
        assert!(!out.exists(), "{fleet}: nothing written");
    }
    // A mixed fleet under another scheme than the paper's names time.scheme.
    let file = with_fleet(&dir, "scheme", MIXED);
    for scheme in ["baoab", "exact"] {
        let out = dir.join(scheme);
        let o = run(&file, &out, &["--set", &format!("time.scheme={scheme}")]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("time.scheme") && err.lines().count() == 1, "{err}");
        assert!(!out.exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `phcf rare` and `phcf mlmc` step one control and one σ, and `phcf convergence` compares with
/// the circulant theory: a mixed fleet is refused with one line naming `fleet` (exit 2, nothing
/// written) rather than run as, or compared with, the ring of `[control]`.
#[test]
fn rare_mlmc_and_convergence_refuse_a_mixed_fleet() {
    let dir = temp_dir("fleet-refused");
    let mixed = scenario("mixed-ring");
    let file = mixed.to_str().unwrap();
    let cases: [(&str, Vec<&str>); 3] = [
        ("rare", vec!["rare", file, "--event", "mean_speed>3", "--quiet"]),
        ("convergence", vec!["convergence", file]),
        ("mlmc", vec!["mlmc", file, "--quantity", "energy", "--epsilon", "0.1"]),
    ];
    for (tag, mut args) in cases {
        let out = dir.join(tag);
        args.extend(["--out", out.to_str().unwrap()]);
        let o = phcf(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{tag}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{tag}: {err}");
        assert!(err.contains("fleet: phcf"), "{tag}: {err}");
        assert!(!out.exists(), "{tag}: wrote {}", out.display());
    }
}
