//! Value stability of the per-record statistics that `value_stability` does not pin: every
//! column of `timeseries.parquet` (the quantile columns q05 … q95 included) and of
//! `summary.parquet` (every row: `wave_speed`, `wave_mode`, the collision rows, …), and the
//! histograms, of a small closed-loop run under the paper's scheme and under the exact
//! sampler. The digests were recorded with the binary of commit b5d1a73 (before the quantile
//! fold, the wave estimator, the observables and the exact block were made faster), so they
//! assert that those speed-ups changed no output bit. One digest was re-recorded since, for a
//! bug fix: the exact sampler's summary (b5d1a73 counted no collisions under `exact`; it now
//! counts them at the record times, `exact::exact_collisions_are_counted_at_the_record_times`);
//! its time series and histograms are still b5d1a73's.
//!
//! 300 replicas (four full blocks of 64 and a partial one) make the quantile summaries cross
//! n = 200, where ⌊2εn⌋ ≥ 2 first allows compression; `analysis.collision_gap = 6` makes the
//! collision rows of the scheme non-trivial.

use crate::util::*;
use phcf_output::{Table, schema};

/// FNV-1a (64 bit) over every column of `t`, by name and in file order: floats by their bit
/// patterns, strings by their UTF-8 bytes with a terminator, null with a marker.
fn digest(t: &Table) -> u64 {
    let mut h = Fnv::new();
    for (name, column) in &t.columns {
        h.eat(name.as_bytes());
        h.eat(&[0]);
        h.column(column);
    }
    h.0
}

/// The digests of (timeseries, summary, histograms) per scheme, recorded with b5d1a73 (the
/// exact summary after the collision fix, see the module documentation).
const RECORDED: [(&str, [u64; 3]); 2] = [
    ("euler-maruyama", [0x68e69aba61e4f68d, 0x8596e398522955fe, 0x104f3756e747d382]),
    ("exact", [0x9eb4fd76ffd92c3c, 0x58906cbe790fe075, 0x1e3accf5b09cdd7b]),
];

#[test]
fn quantile_wave_and_collision_outputs_are_value_stable() {
    let dir = temp_dir("stats-stability");
    let mut got = Vec::new();
    for (scheme, _) in RECORDED {
        let out = dir.join(scheme);
        let set = format!("time.scheme={scheme}");
        phcf_ok(&[
            "run",
            scenario("closed-loop").to_str().unwrap(),
            "--replicas",
            "300",
            "--seed",
            "11",
            "--set",
            "time.horizon=10",
            "--set",
            "analysis.stationary_from=2",
            "--set",
            "analysis.collision_gap=6",
            "--set",
            &set,
            "--trajectories",
            "0",
            "--threads",
            "2",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        // The pinned rows are not vacuous: quantiles, a wave and collisions are there.
        let (ts, _) = read(&out, schema::TIMESERIES_FILE);
        assert!(f64s(&ts, "q05").iter().zip(f64s(&ts, "q95")).all(|(a, b)| a <= b));
        let (summary, _) = read(&out, schema::SUMMARY_FILE);
        let row = |q: &str| {
            let i = strs(&summary, "quantity").iter().position(|x| x == q).unwrap();
            f64s(&summary, "estimate")[i]
        };
        assert!(row("wave_speed").is_finite() && row("wave_mode") >= 1.0, "{scheme}: a wave");
        // (Under `exact` they are counted at the record times.)
        assert!(row("collision_probability") > 0.0, "{scheme}: collisions");
        let files = [schema::TIMESERIES_FILE, schema::SUMMARY_FILE, schema::HISTOGRAMS_FILE];
        let d: Vec<u64> = files.iter().map(|f| digest(&read(&out, f).0)).collect();
        got.push((scheme, d));
    }
    let shown: Vec<String> = got.iter().map(|(n, d)| format!("(\"{n}\", {:x?})", d)).collect();
    for ((name, want), (_, d)) in RECORDED.iter().zip(&got) {
        assert_eq!(&want[..], &d[..], "{name}: the outputs changed; now {shown:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
