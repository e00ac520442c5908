//! `analysis.transient = "per-record"`: the theory's transient moments from record to record
//! (README, "Long rings"). The simulation is untouched (the time series bit for bit), the
//! theory and what leans on it (the deviations centred on E p̄, the histograms' bins) agree
//! with the step-by-step default up to the rounding, the same bits on any thread count, and a
//! bad value is refused with one line.

use crate::util::{bits, phcf, read, small_run_args, strs, temp_dir};
use phcf_output::{Column, Table};
use std::path::Path;

/// The f64 or nullable f64 column `name` of `t` (nulls as NaN).
fn numbers(t: &Table, name: &str) -> Vec<f64> {
    match t.column(name) {
        Some(Column::F64(v)) => v.clone(),
        Some(Column::OptF64(v)) => v.iter().map(|x| x.unwrap_or(f64::NAN)).collect(),
        Some(Column::U64(v)) => v.iter().map(|&x| x as f64).collect(),
        other => panic!("column {name}: {other:?}"),
    }
}

/// Asserts the columns `names` of two tables agree within a relative 10⁻⁹ (NaN with NaN).
fn close(a: &Table, b: &Table, names: &[&str], what: &str) {
    for name in names {
        for (k, (x, y)) in numbers(a, name).iter().zip(numbers(b, name)).enumerate() {
            let ok = (x.is_nan() && y.is_nan()) || (x - y).abs() <= 1e-9 * x.abs().max(y.abs());
            assert!(ok, "{what}: {name}, row {k}: {x} against {y}");
        }
    }
}

fn run(dir: &Path, tag: &str, sets: &[&str], threads: &str) -> [Table; 3] {
    let out = dir.join(tag);
    let args = small_run_args(&out, "7", sets, &["--threads", threads]);
    let o = phcf(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{tag}: {}", String::from_utf8_lossy(&o.stderr));
    ["timeseries.parquet", "summary.parquet", "histograms.parquet"].map(|f| read(&out, f).0)
}

#[test]
fn the_per_record_transient_changes_only_the_theorys_rounding() {
    let dir = temp_dir("transient-method");
    for (ring, sets) in
        [("N = 20", vec![]), ("N = 300", vec!["road.vehicles=300", "road.length=2115"])]
    {
        let with = |m: &'static str| {
            let mut s = sets.clone();
            s.push(m);
            s
        };
        let step = run(&dir, &format!("{ring}-step"), &with("analysis.transient=stepwise"), "2");
        let jump = run(&dir, &format!("{ring}-jump"), &with("analysis.transient=per-record"), "2");
        let jump1 =
            run(&dir, &format!("{ring}-jump1"), &with("analysis.transient=per-record"), "1");
        for (a, b) in jump.iter().zip(&jump1) {
            assert_eq!(bits(a), bits(b), "{ring}: per-record on 1 and 2 threads");
        }
        assert_eq!(bits(&step[0]), bits(&jump[0]), "{ring}: the time series is the simulation's");
        assert_eq!(strs(&step[1], "quantity"), strs(&jump[1], "quantity"));
        close(&step[1], &jump[1], &["estimate", "std_error", "theory", "z"], ring);
        assert_eq!(numbers(&step[2], "count"), numbers(&jump[2], "count"), "{ring}: histograms");
        close(&step[2], &jump[2], &["bin_lo", "bin_hi", "density", "theory_density"], ring);
        // The theory is there: the closeness of the theory columns above is not vacuous.
        let th = |t: &Table| numbers(t, "theory").iter().filter(|x| x.is_finite()).count();
        assert!(th(&step[1]) > 5, "{ring}: theory values");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_transient_method_is_refused_with_one_line() {
    let dir = temp_dir("transient-bad");
    let out = dir.join("bad");
    let args = small_run_args(&out, "7", &["analysis.transient=fast"], &[]);
    let o = phcf(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("analysis.transient") && err.contains("\"per-record\""), "{err}");
    assert!(!out.exists(), "nothing written");
    let _ = std::fs::remove_dir_all(&dir);
}
