//! The row files as the run goes (issue 27): the kept trajectories stream into Parquet in
//! bounded pieces with the bytes of the files written whole (before the streaming), through a
//! resume and through `phcf merge` of shards, and a merged folder draws every figure.
//!
//! Files are compared by their bytes, not only their values: the bytes of the old path are
//! the stronger contract (a reader that checksums files, or a cache keyed on them, sees no
//! change), and the merged folder's metadata is the single run's (`phcf.shard = "0/1"`).

use crate::util::*;
use phcf_ensemble::{Accumulator, BlockRows, Ensemble, Hooks, Predictions};
use phcf_output::{TableWriter, run_metadata, schema, trajectories_table};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// A long ring: N = 2000 at Fig. 3's gap, 601 record times, so replica 0 alone has 1.2 · 10⁶
/// rows (two row groups, many pieces).
const LONG: [&str; 7] = [
    "road.vehicles=2000",
    "road.length=14100",
    "time.dt=0.01",
    "time.horizon=60",
    "analysis.stationary_from=30",
    "ensemble.replicas=8",
    "ensemble.seed=4",
];

fn sets_args(sets: &[&str]) -> Vec<String> {
    sets.iter().flat_map(|s| ["--set".to_string(), s.to_string()]).collect()
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// `trajectories.parquet` of the closed loop with `sets` and `--trajectories k` as phcf wrote
/// it before the rows were streamed: every block's rows in memory, one batch per block.
fn old_trajectories(sets: &[&str], k: u64, path: &Path) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let s = phcf_scenario::load(&scenario("closed-loop"), &sets).unwrap();
    let ens = Ensemble::new(s.model, s.grid, s.seed, s.replicas)
        .unwrap()
        .with_initial_speed(s.initial_speed)
        .with_perturbation(s.perturbation)
        .with_collision_gap(s.collision_gap)
        .with_stationary_from(s.stationary_from)
        .with_trajectories(k)
        .with_integrator(s.integrator);
    let p = Predictions::new(&ens);
    let mut acc = Accumulator::new(&ens, &p, 0..ens.blocks());
    let mut tables = Vec::new();
    let mut keep = |rows: &BlockRows| -> Result<(), String> {
        tables.push(trajectories_table(rows));
        Ok(())
    };
    let cancel = AtomicBool::new(false);
    let hooks = Hooks { progress: &|_| {}, cancel: &cancel, rows: &mut keep };
    phcf_ensemble::run(&ens, &p, 0, &mut acc, hooks).unwrap();
    let mut w = TableWriter::create(path, schema::TRAJECTORIES, &run_metadata(&s, "0/1")).unwrap();
    for t in &tables {
        w.write_batch(t).unwrap();
    }
    w.finish().unwrap();
}

fn run_closed_loop(sets: &[&str], extra: &[&str], out: &Path) {
    let mut args: Vec<String> = vec!["run".into(), scenario("closed-loop").display().to_string()];
    args.extend(sets_args(sets));
    args.extend(extra.iter().map(|s| s.to_string()));
    args.extend(["--quiet".into(), "--out".into(), out.display().to_string()]);
    phcf_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
}

/// A long ring's trajectories (the default replica 0, whose part is the final file, and two
/// replicas, whose parts are concatenated) have the bytes of the old in-memory path.
#[test]
fn a_long_rings_trajectories_have_the_bytes_of_the_in_memory_path() {
    let dir = temp_dir("streamed-long");
    for k in [1, 2] {
        let out = dir.join(format!("k{k}"));
        run_closed_loop(&LONG, &["--trajectories", &k.to_string()], &out);
        let old = dir.join(format!("old-k{k}.parquet"));
        old_trajectories(&LONG, k, &old);
        let new = out.join(schema::TRAJECTORIES_FILE);
        let (t, _) = read(&out, schema::TRAJECTORIES_FILE);
        assert_eq!(t.num_rows() as u64, k * 601 * 2000, "k = {k}: every row");
        assert!(bytes(&old) == bytes(&new), "k = {k}: the trajectories' bytes changed");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run of 3 blocks, 2 at a time on one thread, checkpointing after each batch (every 1 ms);
/// replica 0's trajectory (5 · 10⁵ rows) streams while the first batch runs.
const RESUMED: [&str; 6] = [
    "road.vehicles=500",
    "road.length=3525",
    "time.dt=0.01",
    "time.horizon=100",
    "analysis.stationary_from=50",
    "ensemble.replicas=192",
];

fn resume_args(out: &Path) -> Vec<String> {
    let mut a = vec!["run".to_string(), scenario("closed-loop").display().to_string()];
    a.extend(sets_args(&RESUMED));
    a.extend(
        ["--threads", "1", "--checkpoint-every", "0.001", "--quiet", "--out"].map(String::from),
    );
    a.push(out.display().to_string());
    a
}

/// Whether the work folder of `out` shows `what`: a trajectory part being written, or a
/// checkpoint.
fn shows(out: &Path, what: &str) -> bool {
    let work = out.join(".phcf-work");
    match what {
        "streaming" => std::fs::read_dir(work.join("parts")).is_ok_and(|d| {
            d.flatten().any(|e| e.file_name().to_string_lossy().contains(".traj.tmp-"))
        }),
        _ => work.join("checkpoint.bin").exists(),
    }
}

/// A run killed (SIGKILL) while replica 0's trajectory streams, before any checkpoint, and
/// one killed after a checkpoint (with replica 0's part finished), each resumed: every file
/// has the bytes of the uninterrupted run.
#[test]
fn a_resumed_run_streams_the_same_bytes() {
    let dir = temp_dir("streamed-resume");
    let full = dir.join("full");
    phcf_ok(&resume_args(&full).iter().map(String::as_str).collect::<Vec<_>>());
    for when in ["streaming", "checkpoint"] {
        let out = dir.join(when);
        let mut child = Command::new(env!("CARGO_BIN_EXE_phcf"))
            .args(resume_args(&out))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut seen = false;
        for _ in 0..6000 {
            if shows(&out, when) {
                seen = true;
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        assert!(seen, "{when}: never seen");
        if when == "streaming" {
            assert!(!shows(&out, "checkpoint"), "the checkpoint came before replica 0 was done");
        }
        let pid = child.id().to_string();
        assert!(Command::new("kill").args(["-KILL", &pid]).status().unwrap().success());
        child.wait().unwrap();
        assert!(!out.join(schema::TRAJECTORIES_FILE).exists(), "{when}: killed after the end");
        phcf_ok(&["run", "--resume", out.to_str().unwrap(), "--quiet"]);
        for f in [schema::TRAJECTORIES_FILE, schema::TIMESERIES_FILE, schema::SUMMARY_FILE] {
            assert!(bytes(&full.join(f)) == bytes(&out.join(f)), "{when}: {f} differs");
        }
        assert!(!out.join(".phcf-work").exists(), "{when}: work folder left behind");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

const SHARDED: [&str; 5] = [
    "time.dt=0.01",
    "time.horizon=4",
    "analysis.stationary_from=2",
    "ensemble.replicas=200",
    "ensemble.seed=6",
];

fn merge(shards: &[PathBuf], out: &Path) -> std::process::Output {
    let mut args = vec!["merge"];
    args.extend(shards.iter().rev().map(|p| p.to_str().unwrap())); // any order
    args.extend(["--out", out.to_str().unwrap()]);
    phcf(&args)
}

/// Shards merged into one folder carry the trajectories and per-replica rows: 2 and 3 shards of
/// 200 replicas (4 blocks) keeping 70 trajectories (across the first two blocks, so across
/// shards) and every replica's rows give the single run's files byte for byte; and the
/// default (replica 0's trajectory) merged from 2 shards draws every figure, the space–time
/// diagram as the single run draws it.
#[test]
fn merged_shards_carry_the_rows_of_the_single_run() {
    let dir = temp_dir("streamed-merge");
    let kept = ["--trajectories", "70", "--per-replica"];
    let single = dir.join("single");
    run_closed_loop(&SHARDED, &kept, &single);
    for n in [2, 3] {
        let shards: Vec<PathBuf> = (0..n).map(|i| dir.join(format!("{n}-{i}"))).collect();
        for (i, out) in shards.iter().enumerate() {
            let shard = format!("{i}/{n}");
            run_closed_loop(&SHARDED, &[&kept[..], &["--shard", &shard]].concat(), out);
        }
        let merged = dir.join(format!("{n}-merged"));
        let o = merge(&shards, &merged);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        for f in [schema::TRAJECTORIES_FILE, schema::REPLICAS_FILE] {
            assert!(bytes(&single.join(f)) == bytes(&merged.join(f)), "{n} shards: {f} differs");
        }
        let (t, _) = read(&merged, schema::TRAJECTORIES_FILE);
        assert_eq!(t.num_rows(), 70 * 41 * 20, "{n} shards: replicas 0..70");
    }
    // The default run, merged, then drawn.
    let single = dir.join("default");
    run_closed_loop(&SHARDED, &[], &single);
    let shards: Vec<PathBuf> = (0..2).map(|i| dir.join(format!("default-{i}"))).collect();
    for (i, out) in shards.iter().enumerate() {
        run_closed_loop(&SHARDED, &["--shard", &format!("{i}/2")], out);
    }
    let merged = dir.join("default-merged");
    assert!(merge(&shards, &merged).status.success());
    let f = schema::TRAJECTORIES_FILE;
    assert!(bytes(&single.join(f)) == bytes(&merged.join(f)), "default: {f} differs");
    assert!(!merged.join(schema::REPLICAS_FILE).exists(), "no per-replica rows were kept");
    for d in [&single, &merged] {
        let o = phcf_ok(&["plot", d.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("not drawn"), "{}: {err}", d.display());
        for fig in ["spacetime", "timeseries", "histogram"] {
            assert!(d.join(format!("{fig}.svg")).is_file(), "{}: no {fig}", d.display());
        }
    }
    let svg = "spacetime.svg";
    assert!(bytes(&single.join(svg)) == bytes(&merged.join(svg)), "the space-time diagram");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Shards that kept different trajectories (a gap in the kept replicas) or per-replica rows in
/// some shards only cannot merge into one run's files: exit 2, one line naming the shard,
/// nothing written.
#[test]
fn shards_with_other_rows_are_refused() {
    let dir = temp_dir("streamed-refused");
    let shard = |i: u32, extra: &[&str]| {
        let out = dir.join(format!("{i}-{}", extra.join("")));
        run_closed_loop(&SHARDED, &[extra, &["--shard", &format!("{i}/2")]].concat(), &out);
        out
    };
    // Shard 1 holds blocks 2 and 3 (replicas 128..200): with 150 kept, replicas 128..150.
    let (a, b) = (shard(0, &[]), shard(1, &["--trajectories", "150"]));
    let c = shard(1, &["--per-replica"]);
    let merged = dir.join("merged");
    for (pair, needle) in [([&a, &b], "--trajectories"), ([&a, &c], "--per-replica")] {
        let o = merge(&[pair[0].clone(), pair[1].clone()], &merged);
        let msg = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{needle}: {msg}");
        assert!(msg.contains(needle) && msg.lines().count() == 1, "{needle}: {msg}");
        assert!(!merged.exists(), "{needle}: a refused merge wrote {}", merged.display());
    }
    // The control: the same shards with matching rows merge.
    let b0 = shard(1, &[]);
    assert!(merge(&[a, b0], &merged).status.success());
    let _ = std::fs::remove_dir_all(&dir);
}
