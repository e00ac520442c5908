//! Bit-identical output for any thread count (issue: ensembles to Parquet).

use crate::util::*;
use std::path::Path;

/// The values of a run folder's timeseries, summary and histograms, bit for bit.
fn result_bits(out: &Path) -> Vec<Bits> {
    ["timeseries.parquet", "summary.parquet", "histograms.parquet"]
        .iter()
        .map(|f| bits(&read(out, f).0))
        .collect()
}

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
            let files = result_bits(&out);
            match &reference {
                None => reference = Some(files),
                Some(r) => assert!(r == &files, "{name}: {threads} threads differ from 1"),
            }
        }
    }
}

/// Every kernel (`PHCF_KERNEL` = scalar, portable, avx2, avx512, the best groups; an
/// instruction set this host lacks is skipped with a printed line) gives the same bytes for
/// every integrator that steps (the paper's scheme and BAOAB) on the nonlinear models, from a
/// perturbed start and with collisions checked at every step (a collision gap that the runs
/// cross, so that the collision rows are not all zero).
#[test]
fn every_kernel_and_scheme_gives_identical_files_for_the_general_model() {
    let dir = temp_dir("kernels-general");
    let cases: [(&str, &[&str]); 2] = [
        ("bando", &["initial.mode=1", "initial.amplitude=0.5", "analysis.collision_gap=6.9"]),
        ("log-barrier", &["analysis.collision_gap=6.5"]),
    ];
    for (name, sets) in cases {
        for scheme in ["euler-maruyama", "baoab"] {
            let mut reference = None;
            for kernel in ["scalar", "portable", "avx2", "avx512", "best"] {
                if !host_runs(kernel) {
                    eprintln!("{name} {scheme}: this host has no {kernel}, skipped");
                    continue;
                }
                let out = dir.join(format!("{name}-{scheme}-{kernel}"));
                let mut args = vec![
                    "run".to_string(),
                    scenario(name).to_str().unwrap().to_string(),
                    "--replicas".into(),
                    "70".into(),
                    "--quiet".into(),
                    "--out".into(),
                    out.to_str().unwrap().into(),
                ];
                let scheme_set = format!("time.scheme={scheme}");
                let all = ["time.horizon=4", "analysis.stationary_from=2", "time.dt=0.01"];
                for s in all.iter().chain(sets).chain([&scheme_set.as_str()]) {
                    args.extend(["--set".to_string(), s.to_string()]);
                }
                let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_phcf"));
                if kernel != "best" {
                    cmd.env("PHCF_KERNEL", kernel);
                }
                let o = cmd.args(&args).output().expect("phcf runs");
                assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
                let (summary, _) = read(&out, "summary.parquet");
                let (p, _, _, _) = quantity(&summary, "collision_probability");
                assert!(p > 0.0, "{name} {scheme}: no collision to compare");
                let files = result_bits(&out);
                match &reference {
                    None => reference = Some(files),
                    Some(r) => {
                        assert!(r == &files, "{name} {scheme}: {kernel} differs from scalar")
                    }
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// True when this host runs the kernel `kernel` (`PHCF_KERNEL` would silently fall back to the
/// best one otherwise, and the comparison would test nothing new).
fn host_runs(kernel: &str) -> bool {
    match kernel {
        "avx2" | "avx512" => phcf_core::Isa::from_name(kernel).is_some(),
        _ => true,
    }
}
