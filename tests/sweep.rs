//! `phcf sweep`: a sweep equals the `phcf run`s of its cells bit for bit; it resumes after
//! SIGINT and SIGKILL and its shards merge bit for bit; bad grids are refused before any work;
//! and on a closed loop over (γ, T) the measured growth rate of V agrees in sign with the exact
//! stability verdict.

use crate::util::*;
use phcf_output::{Column, Table};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// The small closed loop every check below sweeps (2 blocks of replicas per cell).
const SMALL: [&str; 10] = [
    "--replicas",
    "128",
    "--seed",
    "7",
    "--set",
    "time.dt=0.01",
    "--set",
    "time.horizon=4",
    "--set",
    "analysis.stationary_from=2",
];

const GRID: [&str; 4] = ["--grid", "control.gamma=0.5:1.5:3", "--grid", "control.time_gap=0.5,1,2"];

fn closed_loop() -> String {
    scenario("closed-loop").to_str().unwrap().to_string()
}

fn sweep_args(out: &Path, extra: &[&str]) -> Vec<String> {
    sweep_args_with(&SMALL, out, extra)
}

fn sweep_args_with(base: &[&str], out: &Path, extra: &[&str]) -> Vec<String> {
    let mut a = vec!["sweep".to_string(), closed_loop()];
    a.extend(base.iter().chain(&GRID).map(|s| s.to_string()));
    a.extend(["--quiet", "--out", out.to_str().unwrap()].map(String::from));
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn ok(args: &[String]) {
    phcf_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
}

fn u32s<'a>(t: &'a Table, name: &str) -> &'a [u32] {
    match t.column(name) {
        Some(Column::U32(v)) => v,
        other => panic!("column {name}: {other:?}"),
    }
}

/// The rows of cell `c` of `t`, without the cell and key columns.
fn cell_rows(t: &Table, c: u32, skip: usize) -> Table {
    let rows: Vec<usize> = (0..t.num_rows()).filter(|&i| u32s(t, "cell")[i] == c).collect();
    let pick = |col: &Column| col.select(rows.iter().copied());
    Table { columns: t.columns[skip..].iter().map(|(n, c)| (n.clone(), pick(c))).collect() }
}

#[test]
fn a_three_by_three_sweep_equals_the_nine_runs_of_its_cells_bit_for_bit() {
    let dir = temp_dir("sweep-runs");
    let out = dir.join("sweep");
    ok(&sweep_args(&out, &["--threads", "1", "--timeseries"]));
    let (sweep, meta) = read(&out, "sweep.parquet");
    let (cells, _) = read(&out, "cells.parquet");
    assert_eq!(meta["phcf.grid"], r#"["control.gamma=0.5:1.5:3","control.time_gap=0.5,1,2"]"#);
    assert_eq!(meta["phcf.cells"], "9");
    assert_eq!(meta["phcf.streams"], "common");
    let names: Vec<&str> = sweep.columns.iter().take(3).map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["cell", "control.gamma", "control.time_gap"]);
    let (gammas, gaps) = ([0.5, 1.0, 1.5], [0.5, 1.0, 2.0]);
    for c in 0..9u32 {
        let (g, tg) = (gammas[c as usize / 3], gaps[c as usize % 3]);
        let run = dir.join(format!("run-{c}"));
        let mut args = vec!["run".to_string(), closed_loop()];
        args.extend(SMALL.iter().map(|s| s.to_string()));
        args.extend(
            [
                "--set",
                &format!("control.gamma={g}"),
                "--set",
                &format!("control.time_gap={tg}"),
                "--threads",
                "2",
                "--quiet",
                "--out",
                run.to_str().unwrap(),
            ]
            .map(String::from),
        );
        ok(&args);
        let rows: Vec<usize> =
            (0..sweep.num_rows()).filter(|&i| u32s(&sweep, "cell")[i] == c).collect();
        assert!(rows.iter().all(|&i| f64s(&sweep, "control.gamma")[i] == g));
        assert!(rows.iter().all(|&i| f64s(&sweep, "control.time_gap")[i] == tg));
        // sweep.parquet: the summary columns of the cell's run, row for row.
        let (summary, _) = read(&run, "summary.parquet");
        assert!(bits(&cell_rows(&sweep, c, 3)) == bits(&summary), "cell {c}: summary differs");
        // cells.parquet: the final-time rows of the run's time series.
        let (ts, run_meta) = read(&run, "timeseries.parquet");
        let mine = cell_rows(&cells, c, 3);
        let last: Vec<_> = series_at_end(&ts);
        assert_eq!(strs(&mine, "observable").len(), last.len());
        for (k, (obs, count, mean, var)) in last.iter().enumerate() {
            assert_eq!(&strs(&mine, "observable")[k], obs);
            assert_eq!(f64s(&mine, "mean")[k].to_bits(), mean.to_bits(), "cell {c} {obs} mean");
            assert_eq!(f64s(&mine, "variance")[k].to_bits(), var.to_bits(), "cell {c} {obs}");
            match mine.column("count") {
                Some(Column::U64(v)) => assert_eq!(v[k], *count),
                other => panic!("count: {other:?}"),
            }
        }
        // --timeseries: the run's timeseries.parquet, metadata included.
        let (cell_ts, cell_meta) =
            read(&out.join("cells").join(c.to_string()), "timeseries.parquet");
        assert!(bits(&cell_ts) == bits(&ts), "cell {c}: time series differs");
        assert_eq!(cell_meta, run_meta, "cell {c}: metadata differs");
    }
}

/// The last record time's (observable, count, mean, variance) of a timeseries table.
fn series_at_end(ts: &Table) -> Vec<(String, u64, f64, f64)> {
    let t = f64s(ts, "t");
    let end = t.iter().cloned().fold(f64::MIN, f64::max);
    let count = match ts.column("count") {
        Some(Column::U64(v)) => v,
        other => panic!("count: {other:?}"),
    };
    (0..t.len())
        .filter(|&i| t[i] == end)
        .map(|i| {
            let o = strs(ts, "observable")[i].clone();
            (o, count[i], f64s(ts, "mean")[i], f64s(ts, "variance")[i])
        })
        .collect()
}

#[test]
fn independent_cells_run_with_the_documented_derived_seeds() {
    let dir = temp_dir("sweep-seeds");
    let out = dir.join("sweep");
    let mut args = vec!["sweep".to_string(), closed_loop()];
    args.extend(SMALL.iter().map(|s| s.to_string()));
    args.extend(
        ["--grid", "control.gamma=1,2", "--independent-cells", "--quiet", "--out"]
            .map(String::from),
    );
    args.push(out.to_str().unwrap().into());
    ok(&args);
    let (sweep, meta) = read(&out, "sweep.parquet");
    assert_eq!(meta["phcf.streams"], "independent");
    for (c, g) in [(0u32, 1.0), (1, 2.0)] {
        // README "Randomness": the first 63 bits of Philox4x32-10 keyed by the seed (7) at the
        // counter [c, 0, 0, 0x53574545].
        let x = phcf_core::philox4x32_10([c, 0, 0, 0x5357_4545], [7, 0]);
        let seed = ((u64::from(x[1]) << 32 | u64::from(x[0])) >> 1).to_string();
        let run = dir.join(format!("run-{c}"));
        let mut args = vec!["run".to_string(), closed_loop()];
        // SMALL without its `--seed 7`.
        args.extend(SMALL.iter().take(2).chain(&SMALL[4..]).map(|s| s.to_string()));
        args.extend(
            ["--set", &format!("control.gamma={g}"), "--seed", &seed, "--quiet", "--out"]
                .map(String::from),
        );
        args.push(run.to_str().unwrap().into());
        ok(&args);
        let (summary, _) = read(&run, "summary.parquet");
        assert!(bits(&cell_rows(&sweep, c, 2)) == bits(&summary), "cell {c} differs");
    }
}

/// Starts a sweep, waits until it has finished a cell and checkpointed another, sends
/// `signal`, returns the exit code; then resumes it.
fn interrupt_and_resume(out: &Path, signal: &str, args: &[String]) -> i32 {
    let mut child = spawn_quiet(args);
    let work = out.join(".phcf-work");
    let (cell, checkpoint) =
        (work.join("cells").join("00000001.sweep.parquet"), work.join("checkpoint.bin"));
    let ready = || cell.exists() && checkpoint.exists();
    for _ in 0..3000 {
        if ready() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(ready(), "{signal}: no finished cell and checkpoint to resume from");
    let pid = child.id().to_string();
    assert!(Command::new("kill").args([signal, &pid]).status().unwrap().success());
    let code = child.wait().unwrap().code().unwrap_or(-1);
    assert!(!out.join("sweep.parquet").exists(), "{signal}: the sweep finished before the signal");
    let resumed = phcf(&["sweep", "--resume", out.to_str().unwrap(), "--quiet"]);
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    code
}

#[test]
fn an_interrupted_sweep_resumes_bit_for_bit() {
    let dir = temp_dir("sweep-resume");
    // More blocks (10) and steps per cell than SMALL, so that cells checkpoint and the signal
    // lands inside the sweep.
    let long = [
        "--replicas",
        "640",
        "--seed",
        "7",
        "--set",
        "time.dt=0.005",
        "--set",
        "time.horizon=10",
        "--set",
        "analysis.stationary_from=5",
    ];
    let extra = |out: &Path| -> Vec<String> {
        let mut a = sweep_args_with(&long, out, &["--timeseries"]);
        a.extend(["--checkpoint-every", "0.01", "--threads", "2"].map(String::from));
        a
    };
    let full = dir.join("full");
    ok(&extra(&full));
    for signal in ["-INT", "-KILL"] {
        let out: PathBuf = dir.join(signal.trim_start_matches('-'));
        let code = interrupt_and_resume(&out, signal, &extra(&out));
        if signal == "-INT" {
            assert_eq!(code, 130, "SIGINT: exits 130 after the checkpoint");
        }
        for f in ["sweep.parquet", "cells.parquet", "cells/4/timeseries.parquet"] {
            let (a, ma) = read(&full, f);
            let (b, mb) = read(&out, f);
            assert!(bits(&a) == bits(&b), "{signal}: {f} differs from the uninterrupted sweep");
            assert_eq!(ma, mb, "{signal}: {f} metadata");
        }
        assert!(!out.join(".phcf-work").exists(), "{signal}: work folder left behind");
    }
}

#[test]
fn two_shards_merge_to_the_single_sweep_bit_for_bit() {
    let dir = temp_dir("sweep-shards");
    let single = dir.join("single");
    ok(&sweep_args(&single, &["--timeseries"]));
    let shards: Vec<PathBuf> = (0..2).map(|i| dir.join(format!("shard-{i}"))).collect();
    for (i, s) in shards.iter().enumerate() {
        ok(&sweep_args(s, &["--timeseries", "--shard", &format!("{i}/2")]));
        let (t, meta) = read(s, "sweep.parquet");
        assert_eq!(meta["phcf.shard"], format!("{i}/2"));
        let want: Vec<u32> = if i == 0 { (0..4).collect() } else { (4..9).collect() };
        let mut got = u32s(&t, "cell").to_vec();
        got.dedup();
        assert_eq!(got, want, "shard {i}: contiguous cells");
    }
    let merged = dir.join("merged");
    let (a, b) = (shards[0].to_str().unwrap(), shards[1].to_str().unwrap());
    phcf_ok(&["merge", b, a, "--out", merged.to_str().unwrap()]);
    for f in [
        "sweep.parquet",
        "cells.parquet",
        "cells/0/timeseries.parquet",
        "cells/8/timeseries.parquet",
    ] {
        let bytes = |d: &Path| std::fs::read(d.join(f)).unwrap();
        assert!(bytes(&single) == bytes(&merged), "{f}: merged differs from the single sweep");
    }
    // A shard of another sweep (another seed) is refused.
    let other = dir.join("other");
    let mut reseeded = SMALL;
    reseeded[3] = "8";
    ok(&sweep_args_with(&reseeded, &other, &["--shard", "1/2"]));
    let c = other.to_str().unwrap();
    for (args, needle) in [
        (vec!["merge", a], "a shard is missing"),
        (vec!["merge", a, a, b], "overlapping shards"),
        (vec!["merge", a, c], "not shards of one sweep"),
    ] {
        let out = dir.join("bad");
        let mut args = args.clone();
        args.extend(["--out", out.to_str().unwrap()]);
        let r = phcf(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn bad_grids_exit_2_with_one_line_and_create_nothing() {
    let dir = temp_dir("sweep-bad");
    let cases: [(&[&str], &str); 10] = [
        (&[], "no --grid"),
        (&["--grid", "control.gamma="], "no values"),
        (&["--grid", "control.gamma=0.5:1.5:0"], "COUNT"),
        (&["--grid", "control.gamma=1.5:0.5:3"], "must be < STOP"),
        (&["--grid", "control.gama=0.5:1.5:3"], "unknown key"),
        (&["--grid", "control.kind=1,2"], "not a numeric scenario key"),
        (&["--grid", "control.gamma=1,2", "--grid", "control.gamma=3"], "give each key once"),
        (&["--grid", "control.gamma=1,x"], "not a finite number"),
        (&["--grid", "control.time_gap=1,-1"], "cell 1 (control.time_gap=-1)"),
        (&["--grid", "control.gamma=1", "--shard", "1/2"], "exceeds the 1 cells"),
    ];
    for (k, (grid, needle)) in cases.iter().enumerate() {
        let out = dir.join(format!("case-{k}"));
        let mut args = vec!["sweep".to_string(), closed_loop()];
        args.extend(SMALL.iter().chain(grid.iter()).map(|s| s.to_string()));
        args.extend(["--out".to_string(), out.to_str().unwrap().to_string()]);
        let r = phcf(&args.iter().map(String::as_str).collect::<Vec<_>>());
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{grid:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{grid:?}: one line: {err}");
        assert!(err.contains(needle), "{grid:?}: `{needle}` not in: {err}");
        assert!(!out.exists(), "{grid:?}: created the output folder");
    }
    // The invalid cell names the key.
    let out = dir.join("cell");
    let mut args = vec!["sweep".to_string(), closed_loop()];
    args.extend(SMALL.iter().map(|s| s.to_string()));
    args.extend(
        ["--grid", "control.time_gap=1,-1", "--out", out.to_str().unwrap()].map(String::from),
    );
    let err =
        String::from_utf8_lossy(&phcf(&args.iter().map(String::as_str).collect::<Vec<_>>()).stderr)
            .to_string();
    assert!(err.contains("control.time_gap") && err.contains("cell 1"), "{err}");
}

/// The one-sided critical value: z > 5.5 (or < 5.5) for each of the 12 cells. Under the
/// normal limit of the mean of R = 128 per-replica slopes, a wrong verdict on a stable cell
/// (z > 5.5 when the slope's mean is ≤ 0) has probability Φ(−5.5) = 1.9e-8; on an unstable cell
/// (z < 5.5) at most Φ(5.5 − z*) ≤ Φ(−5.3) = 5.8e-8 when the theory's rate is z* ≥ 10.8
/// standard errors (asserted). In all at most 12 × 5.8e-8 = 7e-7 < 1e-6.
const CRITICAL: f64 = 5.5;
const POWER_MARGIN: f64 = 5.3;

/// Closed loop (α = 0.5, β = 1, N = 20, ℓ = 5) over γ ∈ {0.5, 1, 2} × T ∈ {0.25, 0.5, 2, 4}:
/// every cell's exact margin is at least 0.146 from the boundary (asserted; the (γ, T) = (1, 1)
/// of Fig. 3 has growth rate 0.0078 and is left out). The window [150, 300] starts when the
/// slowest stable mode (max Re λ ≤ −0.0208 in the stable cells, asserted < −0.02) has decayed
/// by e^{2·max Re λ·150} ≤ e^{−6}, so the stable cells' slope is that of a stationary V, of
/// mean 0; the unstable cells' slope is 2 max Re λ of the scheme (≥ 0.087).
#[test]
fn the_growth_rate_of_v_agrees_in_sign_with_the_exact_verdict() {
    let dir = temp_dir("sweep-sign");
    let out = dir.join("sweep");
    let args: Vec<String> = [
        "sweep",
        &closed_loop(),
        "--grid",
        "control.gamma=0.5,1,2",
        "--grid",
        "control.time_gap=0.25,0.5,2,4",
        "--replicas",
        "128",
        "--seed",
        "11",
        "--set",
        "time.dt=0.02",
        "--set",
        "time.horizon=300",
        "--set",
        "time.record_every=0.5",
        "--set",
        "analysis.stationary_from=150",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec();
    ok(&args);
    let (t, _) = read(&out, "sweep.parquet");
    let cell = u32s(&t, "cell");
    let q = strs(&t, "quantity");
    let find = |c: u32, name: &str| (0..q.len()).find(|&i| cell[i] == c && q[i] == name).unwrap();
    let (est, se) = (f64s(&t, "estimate"), f64s(&t, "std_error"));
    let theory = match t.column("theory") {
        Some(Column::OptF64(v)) => v,
        other => panic!("theory: {other:?}"),
    };
    let (mut stable_cells, mut unstable_cells) = (0, 0);
    for c in 0..12u32 {
        let i = find(c, "speed_variance_growth_rate");
        let (g, tg) = (f64s(&t, "control.gamma")[i], f64s(&t, "control.time_gap")[i]);
        let model = phcf_core::Model::new(
            20,
            141.0,
            0.5,
            1.0,
            1.0,
            phcf_core::Control::closed_loop(g, tg, 5.0).unwrap(),
        )
        .unwrap();
        let s = phcf_theory::continuous::stability(&model);
        assert!(s.margin.abs() >= 0.146, "cell {c}: margin {} too near the boundary", s.margin);
        let stable = est[find(c, "stable")] == 1.0;
        assert_eq!(stable, s.stable);
        let rate = theory[i].expect("a theory growth rate");
        assert_eq!(rate == 0.0, stable, "cell {c}: the scheme's verdict at δt agrees");
        let z = est[i] / se[i];
        if stable {
            stable_cells += 1;
            assert!(s.max_re_lambda < -0.02, "cell {c}: slow transient {}", s.max_re_lambda);
            assert!(z < CRITICAL, "cell ({g}, {tg}) stable but V grows: z = {z}");
        } else {
            unstable_cells += 1;
            assert!(rate / se[i] >= CRITICAL + POWER_MARGIN, "cell {c}: too little power");
            assert!(z > CRITICAL, "cell ({g}, {tg}) unstable but V does not grow: z = {z}");
        }
    }
    assert_eq!((stable_cells, unstable_cells), (6, 6));
}

#[test]
fn plot_draws_the_stability_diagram_of_a_sweep_folder() {
    let dir = temp_dir("sweep-plot");
    let two = dir.join("two");
    ok(&sweep_args(&two, &[]));
    phcf_ok(&["plot", two.to_str().unwrap()]);
    let one = dir.join("one");
    let mut args = vec!["sweep".to_string(), closed_loop()];
    args.extend(SMALL.iter().map(|s| s.to_string()));
    args.extend(["--grid", "control.time_gap=0.5:2:4", "--quiet", "--out"].map(String::from));
    args.push(one.to_str().unwrap().into());
    ok(&args);
    phcf_ok(&["plot", one.to_str().unwrap(), "--quantity", "speed_variance_limit_mean"]);
    for d in [&two, &one] {
        for ext in ["png", "svg"] {
            let f = d.join(format!("stability.{ext}"));
            assert!(std::fs::metadata(&f).map(|m| m.len() > 1000).unwrap_or(false), "{f:?}");
        }
    }
    let svg = std::fs::read_to_string(two.join("stability.svg")).unwrap();
    assert!(svg.contains("exact stability boundary") && svg.contains("γT + 2(αT)² = 2"));
    let r = phcf(&["plot", one.to_str().unwrap(), "--quantity", "no_such_quantity"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("speed_variance_growth_rate"));
}
