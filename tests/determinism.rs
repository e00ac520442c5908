//! Bit-identical output for any thread count (issue: ensembles to Parquet).

use crate::util::*;

#[test]
fn one_two_and_seven_threads_give_identical_files() {
    let dir = temp_dir("threads");
    for name in ["uncontrolled", "open-loop", "closed-loop"] {
        let mut reference = None;
        for threads in ["1", "2", "7"] {
            let out = dir.join(format!("{name}-{threads}"));
            phcf_ok(&[
                "run",
                scenario(name).to_str().unwrap(),
                "--replicas",
                "200",
                "--set",
                "time.horizon=2",
                "--set",
                "analysis.stationary_from=1",
                "--threads",
                threads,
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ]);
            // The quantile columns are compared too: with 200 replicas ⌊2εn⌋ = 2, so the
            // quantile summary compresses across the 4 blocks.
            assert!(read(&out, "timeseries.parquet").0.column("q50").is_some());
            let files: Vec<_> = ["timeseries.parquet", "summary.parquet", "histograms.parquet"]
                .iter()
                .map(|f| bits(&read(&out, f).0))
                .collect();
            match &reference {
                None => reference = Some(files),
                Some(r) => assert!(r == &files, "{name}: {threads} threads differ from 1"),
            }
        }
    }
}
