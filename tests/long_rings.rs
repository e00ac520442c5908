//! Long rings (issue 19, target 4): a block's groups run in parallel, each on a tape replayed
//! in group order, so every output file keeps the bytes of the scalar reference (replica by
//! replica, straight into the block) for any thread count.

use crate::util::*;
use std::collections::BTreeMap;
use std::path::Path;

/// Every file of a run folder, by name.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap())
        })
        .collect()
}

/// Runs the closed-loop scenario with `sets` under `kernel` (None: the default groups) on
/// `threads` threads, with trajectories and per-replica rows, and returns its files.
fn run(
    dir: &Path,
    tag: &str,
    replicas: &str,
    sets: &[&str],
    kernel: Option<&str>,
    threads: &str,
) -> BTreeMap<String, Vec<u8>> {
    let out = dir.join(tag);
    let mut args: Vec<&str> = vec!["run", "--replicas", replicas, "--threads", threads];
    for s in sets {
        args.extend(["--set", s]);
    }
    let scenario = scenario("closed-loop");
    let out_s = out.to_str().unwrap();
    args.extend([scenario.to_str().unwrap(), "--trajectories", "3", "--per-replica"]);
    args.extend(["--quiet", "--out", out_s]);
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_phcf"));
    if let Some(k) = kernel {
        cmd.env("PHCF_KERNEL", k);
    }
    let o = cmd.args(&args).output().expect("phcf runs");
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    let f = files(&out);
    for name in ["timeseries.parquet", "summary.parquet", "histograms.parquet", "replicas.parquet"]
    {
        assert!(f.contains_key(name), "{tag}: no {name}");
    }
    f
}

/// The cases: (tag, replicas, overrides). N = 1000 with 70 replicas is a block of 8 groups
/// and a block of one group of 6 lanes; N = 10⁴ with 8 replicas is a block of one group.
/// The collision gap is crossed in some replicas and not in others (seed 1), so both paths
/// of the collision rows are compared too.
const CASES: [(&str, &str, &[&str]); 3] = [
    (
        "n1000-em",
        "70",
        &[
            "road.vehicles=1000",
            "road.length=7050",
            "time.horizon=0.4",
            "analysis.stationary_from=0.2",
            "analysis.collision_gap=6.7",
        ],
    ),
    (
        "n1000-baoab",
        "70",
        &[
            "road.vehicles=1000",
            "road.length=7050",
            "time.horizon=0.4",
            "analysis.stationary_from=0.2",
            "analysis.collision_gap=6.7",
            "time.scheme=baoab",
        ],
    ),
    (
        "n10000-em",
        "8",
        &[
            "road.vehicles=10000",
            "road.length=70500",
            "time.horizon=0.2",
            "analysis.stationary_from=0.1",
            "analysis.collision_gap=6.85",
        ],
    ),
];

#[test]
fn long_rings_give_the_scalar_bytes_on_any_thread_count() {
    let dir = temp_dir("long-rings");
    for (tag, replicas, sets) in CASES {
        let reference = run(&dir, &format!("{tag}-scalar"), replicas, sets, Some("scalar"), "1");
        let (summary, _) = read(&dir.join(format!("{tag}-scalar")), "summary.parquet");
        let (p, _, _, _) = quantity(&summary, "collision_probability");
        assert!(p > 0.0 && p < 1.0, "{tag}: collisions in some replicas only, not {p}");
        for threads in ["1", "2", "3"] {
            let f = run(&dir, &format!("{tag}-{threads}"), replicas, sets, None, threads);
            for (name, bytes) in &reference {
                assert!(
                    f.get(name) == Some(bytes),
                    "{tag}: {name} on {threads} threads differs from scalar"
                );
            }
            assert_eq!(f.len(), reference.len(), "{tag}: the same files");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
