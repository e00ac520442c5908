//! The quantile columns of `timeseries.parquet` against the exact quantiles of
//! `replicas.parquet` (issue 16).
//!
//! The guarantee (phcf-ensemble, `QuantileSketch`): for φ ∈ {0.05, 0.25, 0.5, 0.75, 0.95} and
//! the n finite values of an observable at a record time, the column holds one of the values,
//! v, whose rank differs from r = max(1, ⌈φn⌉) by at most εn, ε = `RANK_ERROR` = 0.5 %. With
//! ties, the ranks v can hold are #{x < v} + 1 ..= #{x ≤ v}, so the test checks that this
//! interval meets [r − εn, r + εn]. The guarantee is deterministic (no false alarm: a failure
//! is a bug), so every (record time, observable, φ) is checked.

use crate::util::*;
use phcf_ensemble::{QUANTILES, RANK_ERROR};
use phcf_output::Column;

#[test]
fn quantile_columns_are_within_the_rank_error_of_the_exact_ones() {
    let dir = temp_dir("quantiles");
    // 1000 replicas: ⌊2εn⌋ = 10, so the summary compresses (below 200 values it is exact);
    // 15 full blocks and a partial one. The closed loop is unstable (skewed V), the
    // uncontrolled p̄ a Brownian motion.
    for name in ["closed-loop", "uncontrolled"] {
        let out = dir.join(name);
        phcf_ok(&[
            "run",
            scenario(name).to_str().unwrap(),
            "--replicas",
            "1000",
            "--seed",
            "4",
            "--set",
            "time.horizon=2",
            "--set",
            "time.record_every=0.25",
            "--set",
            "analysis.stationary_from=1",
            "--per-replica",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        let (ts, _) = read(&out, "timeseries.parquet");
        let (reps, _) = read(&out, "replicas.parquet");
        let (times, rep_t) = (f64s(&ts, "t"), f64s(&reps, "t"));
        let count = match ts.column("count") {
            Some(Column::U64(v)) => v.clone(),
            other => panic!("count: {other:?}"),
        };
        let mut checked = 0;
        for (i, obs) in strs(&ts, "observable").iter().enumerate() {
            let col = f64s(&reps, obs);
            let values: Vec<f64> =
                (0..rep_t.len()).filter(|&j| rep_t[j] == times[i]).map(|j| col[j]).collect();
            assert_eq!(values.len() as u64, count[i], "{name} {obs} t = {}", times[i]);
            let n = values.len() as f64;
            for (q, phi) in QUANTILES {
                let v = f64s(&ts, q)[i];
                let r = (phi * n).ceil().max(1.0);
                let below = values.iter().filter(|&&x| x < v).count() as f64;
                let upto = values.iter().filter(|&&x| x <= v).count() as f64;
                let slack = RANK_ERROR * n;
                assert!(
                    values.contains(&v),
                    "{name} {obs} t = {} {q} = {v}: not a value",
                    times[i]
                );
                assert!(
                    below + 1.0 <= r + slack && upto >= r - slack,
                    "{name} {obs} t = {} {q} = {v}: ranks {}..={upto}, target {r} ± {slack}",
                    times[i],
                    below + 1.0
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 9 * 6 * 5);
    }
}
