//! Value stability of the paper's model: the output files of the quadratic potential with the
//! three linear controls are pinned by digests recorded before the general model class was
//! added (recorded with the binary of commit fa536c3, December 2026). A change of any
//! value of the pinned columns is a breaking change for users with results on disk.
//!
//! Only the columns that existed when the digests were recorded are hashed, by name and in that
//! order, so columns appended later (the contract is extended, never changed) do not move them;
//! likewise only the summary rows (quantities) that existed then, in their order, so rows added
//! later (`wave_speed`, …) do not move them either.

use crate::util::*;
use phcf_output::{Column, Table, schema};

/// FNV-1a (64 bit) over the bytes of the named columns: floats by their bit patterns, strings
/// by their UTF-8 bytes with a terminator, optional floats with a marker for null.
fn digest(t: &Table, columns: &[&str]) -> u64 {
    let t = &pinned_rows(t);
    let mut h = Fnv::new();
    for &name in columns {
        h.eat(name.as_bytes());
        h.column(t.column(name).unwrap_or_else(|| panic!("column {name}")));
    }
    h.0
}

/// The quantities of summary.parquet when the digests were recorded, in their order.
const QUANTITIES: &[&str] = &[
    "mean_speed_limit_mean",
    "mean_speed_limit_variance",
    "speed_variance_limit_mean",
    "gap_variance_limit_mean",
    "mean_speed_diffusion",
    "speed_variance_growth_rate",
    "mean_speed_ks",
    "max_re_lambda",
    "stable",
    "diverged_replicas",
    "earliest_divergence_time",
];

/// A summary table (one with a `quantity` column) restricted to the rows of [`QUANTITIES`],
/// which must all be there, in that order; any other table unchanged.
fn pinned_rows(t: &Table) -> Table {
    let Some(Column::Utf8(q)) = t.column("quantity") else { return t.clone() };
    let keep: Vec<usize> = (0..q.len()).filter(|&i| QUANTITIES.contains(&q[i].as_str())).collect();
    let kept: Vec<&str> = keep.iter().map(|&i| q[i].as_str()).collect();
    assert_eq!(kept, QUANTITIES, "the pinned summary rows, in order");
    let pick = |c: &Column| c.select(keep.iter().copied());
    Table { columns: t.columns.iter().map(|(n, c)| (n.clone(), pick(c))).collect() }
}

const TIMESERIES: &[&str] = &["t", "observable", "count", "mean", "variance", "min", "max"];
const SUMMARY: &[&str] = &["quantity", "estimate", "std_error", "theory", "z"];
const HISTOGRAMS: &[&str] =
    &["observable", "bin_lo", "bin_hi", "count", "density", "theory_density"];
const TRAJECTORIES: &[&str] = &["replica", "t", "vehicle", "position", "speed"];
const REPLICAS: &[&str] = &[
    "replica",
    "t",
    "mean_speed",
    "speed_variance",
    "gap_variance",
    "min_gap",
    "vehicle_speed",
    "energy",
];

/// The digests of (timeseries, summary, histograms, trajectories, replicas) of each shipped
/// scenario at 70 replicas (a full block of 64 and a partial one), seed 11, horizon 2,
/// stationary_from 1, two trajectories and the per-replica file.
const RECORDED: [(&str, [u64; 5]); 3] = [
    (
        "uncontrolled",
        [
            0xe319f011cec8af43,
            0x16599f63e9b21ca8,
            0x14f2ae8a39b8ce95,
            0x6a5d2d42f954900d,
            0xe8420f6f86ade3fa,
        ],
    ),
    (
        "open-loop",
        [
            0xb8d4c1da8c5293f8,
            0x64e821a74108c8b6,
            0x5fa1b56069583bfd,
            0xee0c245fd017623b,
            0x29b2b3e49e989ed7,
        ],
    ),
    (
        "closed-loop",
        [
            0xbc39029221eceebc,
            0x5e76bb4bf6340b5d,
            0xabaf355073b35948,
            0x8e534157d1581941,
            0x1dea99c6922fd9a7,
        ],
    ),
];

#[test]
fn linear_model_outputs_are_value_stable() {
    let dir = temp_dir("value-stability");
    let mut got = Vec::new();
    for (name, _) in RECORDED {
        let out = dir.join(name);
        phcf_ok(&[
            "run",
            scenario(name).to_str().unwrap(),
            "--replicas",
            "70",
            "--seed",
            "11",
            "--set",
            "time.horizon=2",
            "--set",
            "analysis.stationary_from=1",
            "--trajectories",
            "2",
            "--per-replica",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        let files = [
            (schema::TIMESERIES_FILE, TIMESERIES),
            (schema::SUMMARY_FILE, SUMMARY),
            (schema::HISTOGRAMS_FILE, HISTOGRAMS),
            (schema::TRAJECTORIES_FILE, TRAJECTORIES),
            (schema::REPLICAS_FILE, REPLICAS),
        ];
        let d: Vec<u64> = files.iter().map(|(f, cols)| digest(&read(&out, f).0, cols)).collect();
        got.push((name, d));
    }
    let shown: Vec<String> = got.iter().map(|(n, d)| format!("(\"{n}\", {:x?})", d)).collect();
    for ((name, want), (_, d)) in RECORDED.iter().zip(&got) {
        assert_eq!(&want[..], &d[..], "{name}: the pinned outputs changed; now {shown:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
