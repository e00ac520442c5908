//! Value stability of the paper's model: the output files of the quadratic potential with the
//! three linear controls are pinned by digests recorded before the general model class was
//! added (recorded with the binary of commit fa536c3, December 2026). A change of any
//! value of the pinned columns is a breaking change for users with results on disk.
//!
//! Only the columns that existed when the digests were recorded are hashed, by name and in that
//! order, so columns appended later (the contract is extended, never changed) do not move them;
//! likewise only the rows of summary.parquet whose quantity existed then ([`SUMMARY_ROWS`]), in
//! file order, so rows appended later (e.g. the collision rows) do not move them either.

use crate::util::*;
use phcf_output::{Column, Table, schema};

/// FNV-1a (64 bit) over the bytes of the named columns (of every row, or of the rows whose
/// `quantity` is in `rows`): floats by their bit patterns, strings by their UTF-8 bytes with a
/// terminator, optional floats with a marker for null.
fn digest(t: &Table, columns: &[&str], rows: Option<&[&str]>) -> u64 {
    let keep: Vec<bool> = match (rows, t.column("quantity")) {
        (Some(names), Some(Column::Utf8(q))) => q.iter().map(|q| names.contains(&&q[..])).collect(),
        (Some(_), _) => panic!("a row filter needs the quantity column"),
        (None, _) => Vec::new(),
    };
    let kept = |i: usize| keep.is_empty() || keep[i];
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for &name in columns {
        eat(name.as_bytes());
        match t.column(name).unwrap_or_else(|| panic!("column {name}")) {
            Column::F64(v) => v
                .iter()
                .enumerate()
                .filter(|(i, _)| kept(*i))
                .for_each(|(_, x)| eat(&x.to_bits().to_le_bytes())),
            Column::OptF64(v) => {
                v.iter().enumerate().filter(|(i, _)| kept(*i)).for_each(|(_, x)| match x {
                    Some(x) => eat(&x.to_bits().to_le_bytes()),
                    None => eat(b"null"),
                })
            }
            Column::U64(v) => v
                .iter()
                .enumerate()
                .filter(|(i, _)| kept(*i))
                .for_each(|(_, x)| eat(&x.to_le_bytes())),
            Column::U32(v) => v
                .iter()
                .enumerate()
                .filter(|(i, _)| kept(*i))
                .for_each(|(_, x)| eat(&x.to_le_bytes())),
            Column::Utf8(v) => v.iter().enumerate().filter(|(i, _)| kept(*i)).for_each(|(_, s)| {
                eat(s.as_bytes());
                eat(&[0]);
            }),
        }
    }
    h
}

const TIMESERIES: &[&str] = &["t", "observable", "count", "mean", "variance", "min", "max"];
const SUMMARY: &[&str] = &["quantity", "estimate", "std_error", "theory", "z"];
/// The quantities of summary.parquet when the digests were recorded.
const SUMMARY_ROWS: &[&str] = &[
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
            (schema::TIMESERIES_FILE, TIMESERIES, None),
            (schema::SUMMARY_FILE, SUMMARY, Some(SUMMARY_ROWS)),
            (schema::HISTOGRAMS_FILE, HISTOGRAMS, None),
            (schema::TRAJECTORIES_FILE, TRAJECTORIES, None),
            (schema::REPLICAS_FILE, REPLICAS, None),
        ];
        let d: Vec<u64> =
            files.iter().map(|(f, cols, rows)| digest(&read(&out, f).0, cols, *rows)).collect();
        got.push((name, d));
    }
    let shown: Vec<String> = got.iter().map(|(n, d)| format!("(\"{n}\", {:x?})", d)).collect();
    for ((name, want), (_, d)) in RECORDED.iter().zip(&got) {
        assert_eq!(&want[..], &d[..], "{name}: the pinned outputs changed; now {shown:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
