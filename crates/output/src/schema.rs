//! The schemas of the output folder's files (DESIGN.md, "Output folder"): exact column names,
//! types and order, for [`Table::check`](crate::Table::check) and
//! [`TableWriter::create`](crate::TableWriter::create).
//!
//! ```
//! use phcf_output::{Column, Table, schema};
//!
//! let row = Table::new()
//!     .with("quantity", Column::Utf8(vec!["mean_speed".into()]))
//!     .with("estimate", Column::F64(vec![4.1]))
//!     .with("std_error", Column::F64(vec![0.02]))
//!     .with("theory", Column::OptF64(vec![Some(4.0)]))
//!     .with("z", Column::OptF64(vec![Some(5.0)]))
//!     .with("theory_kind", Column::OptUtf8(vec![Some("scheme".into())]));
//! row.check(schema::SUMMARY)?;
//! # Ok::<(), phcf_output::OutputError>(())
//! ```

use crate::ColumnType::{self, F64, OptF64, OptUtf8, U32, U64, Utf8};

/// A schema: `(column name, column type)` in column order.
pub type Schema = &'static [(&'static str, ColumnType)];

/// `timeseries.parquet`, one row per (record time, observable): the across-replica count of
/// finite values, mean, unbiased variance, min and max, then the 5, 25, 50, 75 and 95 %
/// quantiles across replicas (from a summary with rank error ≤ 0.5 % of the count).
pub const TIMESERIES: Schema = &[
    ("t", F64),
    ("observable", Utf8),
    ("count", U64),
    ("mean", F64),
    ("variance", F64),
    ("min", F64),
    ("max", F64),
    ("q05", F64),
    ("q25", F64),
    ("q50", F64),
    ("q75", F64),
    ("q95", F64),
];

/// `summary.parquet`, one row per estimated quantity; `theory`, `z` and `theory_kind` are null
/// where there is no theoretical value. `theory_kind` says what the theory is: `exact` (the
/// linear model in continuous time), `scheme` (the linear model under the scheme at δt) or
/// `linearised` (the linearisation of a nonlinear model at its uniform flow).
pub const SUMMARY: Schema = &[
    ("quantity", Utf8),
    ("estimate", F64),
    ("std_error", F64),
    ("theory", OptF64),
    ("z", OptF64),
    ("theory_kind", OptUtf8),
];

/// `histograms.parquet`, one row per (observable, bin) of the limit distributions at the end of
/// the run; `theory_density` is null where there is no theoretical density.
pub const HISTOGRAMS: Schema = &[
    ("observable", Utf8),
    ("bin_lo", F64),
    ("bin_hi", F64),
    ("count", U64),
    ("density", F64),
    ("theory_density", OptF64),
];

/// `trajectories.parquet` (on request), one row per (replica, record time, vehicle).
pub const TRAJECTORIES: Schema =
    &[("replica", U64), ("t", F64), ("vehicle", U32), ("position", F64), ("speed", F64)];

/// `replicas.parquet` (on request), one row per (replica, record time) with every observable.
pub const REPLICAS: Schema = &[
    ("replica", U64),
    ("t", F64),
    ("mean_speed", F64),
    ("speed_variance", F64),
    ("gap_variance", F64),
    ("min_gap", F64),
    ("vehicle_speed", F64),
    ("energy", F64),
];

/// The file name of [`TIMESERIES`].
pub const TIMESERIES_FILE: &str = "timeseries.parquet";
/// The file name of [`SUMMARY`].
pub const SUMMARY_FILE: &str = "summary.parquet";
/// The file name of [`HISTOGRAMS`].
pub const HISTOGRAMS_FILE: &str = "histograms.parquet";
/// The file name of [`TRAJECTORIES`].
pub const TRAJECTORIES_FILE: &str = "trajectories.parquet";
/// The file name of [`REPLICAS`].
pub const REPLICAS_FILE: &str = "replicas.parquet";
/// The file name of `phcf sweep`'s table: one row per (cell, quantity), the cell, one column
/// per swept key, then the columns of [`SUMMARY`].
pub const SWEEP_FILE: &str = "sweep.parquet";
