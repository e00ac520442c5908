//! A requeued job-array task (Slurm requeues on node failure or preemption, also after a task
//! has finished): a shard folder that holds the finished result of the same run is accepted
//! as it is — exit 0, one line, not a byte or a modification time changed — and one that
//! holds another run's result is still refused as before (exit 2, "pass --force").

use crate::util::*;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};
use std::time::SystemTime;

/// Every file of a folder, by name: its bytes and its modification time.
fn snapshot(dir: &Path) -> BTreeMap<String, (Vec<u8>, SystemTime)> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, (std::fs::read(&p).unwrap(), p.metadata().unwrap().modified().unwrap()))
        })
        .collect()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_finished_shard_is_accepted_on_a_rerun_and_another_runs_result_refused() {
    let dir = temp_dir("requeue");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // The scripts take no --set: a small scenario file (200 replicas: 4 blocks, 2 shards).
    let text = std::fs::read_to_string(scenario("closed-loop")).unwrap();
    let text = text
        .replace("dt = 0.001", "dt = 0.01")
        .replace("horizon = 250.0", "horizon = 2.0")
        .replace("stationary_from = 100.0", "stationary_from = 1.0");
    let small = dir.join("small.toml");
    std::fs::write(&small, &text).unwrap();
    let other = dir.join("other.toml");
    std::fs::write(&other, text.replace("alpha = 0.5", "alpha = 0.6")).unwrap();
    assert_ne!(std::fs::read(&small).unwrap(), std::fs::read(&other).unwrap());
    let array = dir.join("array");
    let task = || {
        Command::new("bash")
            .arg(root.join("scripts/slurm/run_array.sbatch"))
            .args([small.to_str().unwrap(), array.to_str().unwrap(), "200", "8"])
            .env("PHCF", env!("CARGO_BIN_EXE_phcf"))
            .env("SLURM_ARRAY_TASK_ID", "1")
            .env("SLURM_ARRAY_TASK_COUNT", "2")
            .env("SLURM_ARRAY_TASK_MIN", "0")
            .output()
            .unwrap()
    };
    let first = task();
    assert!(first.status.success(), "task 1: {}", stderr(&first));
    let shard = array.join("shard-1");
    let before = snapshot(&shard);
    assert!(before.contains_key("timeseries.parquet") && before.contains_key("partial.bin"));

    // The requeue: the same task again, on its finished folder.
    let again = task();
    let msg = stderr(&again);
    assert!(again.status.success(), "the requeued task failed: {msg}");
    assert!(msg.contains("already holds the finished result") && msg.lines().count() == 1, "{msg}");
    assert!(snapshot(&shard) == before, "the requeued task changed the finished shard");

    // The same run spelled as `--shard 1/2` is the same run.
    let s = shard.to_str().unwrap();
    let run = |extra: &[&str], shard_flag: Option<&str>| {
        let mut a = vec!["run", small.to_str().unwrap(), "--quiet"];
        a.extend_from_slice(extra);
        for (flag, default) in [("--replicas", "200"), ("--seed", "8")] {
            if !extra.contains(&flag) {
                a.extend([flag, default]);
            }
        }
        if let Some(f) = shard_flag {
            a.extend(["--shard", f]);
        }
        a.extend(["--out", s]);
        phcf(&a)
    };
    let same = run(&[], Some("1/2"));
    assert!(same.status.success(), "{}", stderr(&same));
    assert!(snapshot(&shard) == before);

    // Another run's result: refused with today's message, nothing touched. Each case differs
    // from the finished shard in one thing only; the last, a flag that does not change the
    // files, is the control that must be accepted.
    let o = other.to_str().unwrap();
    let cases: [(&str, Vec<&str>, Option<&str>); 9] = [
        ("seed", vec!["--seed", "9"], Some("1/2")),
        ("replicas", vec!["--replicas", "256"], Some("1/2")),
        ("override", vec!["--set", "model.sigma=0.5"], Some("1/2")),
        ("trajectories", vec!["--trajectories", "0"], Some("1/2")),
        ("per-replica", vec!["--per-replica"], Some("1/2")),
        ("shard", vec![], Some("0/2")),
        ("shard count", vec![], Some("1/3")),
        ("unsharded", vec![], None),
        ("threads only", vec!["--threads", "1"], Some("1/2")),
    ];
    for (case, extra, shard_flag) in &cases {
        let out = run(extra, *shard_flag);
        if *case == "threads only" {
            // Threads do not change the files: still the same run.
            assert!(out.status.success(), "{case}: {}", stderr(&out));
            continue;
        }
        let msg = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{case}: {msg}");
        assert!(msg.contains("holds a finished result; pass --force"), "{case}: {msg}");
        assert_eq!(msg.lines().count(), 1, "{case}: {msg}");
        assert!(snapshot(&shard) == before, "{case}: the refused run touched the folder");
    }
    // Another scenario file (one key differs).
    let out = phcf(&[
        "run",
        o,
        "--replicas",
        "200",
        "--seed",
        "8",
        "--quiet",
        "--shard",
        "1/2",
        "--out",
        s,
    ]);
    assert_eq!(out.status.code(), Some(2), "another scenario: {}", stderr(&out));
    assert!(snapshot(&shard) == before);

    // --force still replaces the result (the run is computed again: the same bytes).
    let forced = run(&["--force"], Some("1/2"));
    assert!(forced.status.success(), "{}", stderr(&forced));
    assert!(!stderr(&forced).contains("already holds"), "--force reran nothing");
    let after = snapshot(&shard);
    assert_eq!(after.keys().collect::<Vec<_>>(), before.keys().collect::<Vec<_>>());
    for (name, (bytes, _)) in &before {
        assert!(&after[name].0 == bytes, "--force: {name} differs from the first run");
    }

    // A finished shard that lost one of its files is not the finished result.
    let aside = dir.join("partial.bin");
    std::fs::rename(shard.join("partial.bin"), &aside).unwrap();
    let lost = task();
    assert_eq!(lost.status.code(), Some(2), "no partial.bin: {}", stderr(&lost));
    std::fs::rename(&aside, shard.join("partial.bin")).unwrap();
    assert!(task().status.success(), "partial.bin back: the same run again");

    // A finished shard without its record (as an older phcf wrote it) is not recognised.
    std::fs::remove_file(shard.join("shard.json")).unwrap();
    let old = task();
    assert_eq!(old.status.code(), Some(2), "{}", stderr(&old));
    assert!(stderr(&old).contains("pass --force"));
    let _ = std::fs::remove_dir_all(&dir);
}
