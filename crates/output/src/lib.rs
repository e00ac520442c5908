//! phcf-output: the output folder's files, written and read back.
//!
//! Every table is a [`Table`] of named, typed [`Column`]s, written to Parquet (zstd) by
//! [`write_table`] or, batch by batch, by a [`TableWriter`]. Each file carries the run's
//! [`Metadata`] (`phcf.version`, `phcf.scenario`, `phcf.seed`, `phcf.replicas`,
//! `phcf.shard`) both as the file's key-value metadata, which Polars reads, and as the Arrow
//! schema's metadata, which pyarrow reads. Every write is atomic: a temporary file in the
//! same directory, fsynced and renamed over the target, so a reader never sees half a file
//! and a failed write leaves the old one; [`atomic_write`] does the same for other files.
//! The exact columns of each file of DESIGN.md are in [`schema`]; [`write_results`] and the
//! `*_table` functions build the tables of a run, of a sweep's cells and of the studies from the
//! results of phcf-ensemble.
//!
//! ```
//! use phcf_output::{Column, Metadata, Table, read_table, schema, write_table};
//!
//! let dir = std::env::temp_dir().join(format!("phcf-output-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let path = dir.join(schema::SUMMARY_FILE);
//!
//! let summary = Table::new()
//!     .with("quantity", Column::Utf8(vec!["mean_speed".into(), "energy".into()]))
//!     .with("estimate", Column::F64(vec![4.05, 12.5]))
//!     .with("std_error", Column::F64(vec![0.02, 0.3]))
//!     .with("theory", Column::OptF64(vec![Some(4.0), None]))
//!     .with("z", Column::OptF64(vec![Some(2.5), None]))
//!     .with("theory_kind", Column::OptUtf8(vec![Some("scheme".into()), None]));
//! summary.check(schema::SUMMARY)?;
//! let meta = Metadata { version: "0.1.0".into(), seed: 42, replicas: 1000, ..Metadata::default() };
//! write_table(&path, &summary, &meta)?;
//!
//! let (back, kv) = read_table(&path)?;
//! assert_eq!(back, summary);
//! assert_eq!(Metadata::from_map(&kv)?, meta);
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod atomic;
mod convert;
mod error;
pub mod explain;
pub mod merge;
mod merge_shards;
mod metadata;
mod mlmc;
mod number;
mod rare;
mod reader;
mod results;
pub mod row_files;
mod run_ensemble;
mod run_metadata;
pub mod schema;
mod segments;
pub mod sweep;
mod table;
#[cfg(test)]
mod tests;
pub mod theory_report;
pub mod warnings;
pub mod work;
mod writer;

pub use atomic::atomic_write;
pub use error::{ErrorKind, OutputError};
pub use merge_shards::{Merged, merge_runs, merge_sweeps};
pub use metadata::{KEY_REPLICAS, KEY_SCENARIO, KEY_SEED, KEY_SHARD, KEY_VERSION, Metadata};
pub use mlmc::{
    MLMC_FILE, MlmcLevel, MlmcSummary, mlmc_levels, mlmc_metadata, mlmc_rows, mlmc_summary_table,
    mlmc_table,
};
pub use number::number;
pub use rare::{
    LEVELS_FILE, RARE_FILE, RareTheory, levels_table, rare_json, rare_metadata, rare_summary_table,
    rare_table,
};
pub use reader::{read_metadata, read_table};
pub use results::{
    cell_key_columns, cell_summary_table, cell_table, convergence_table, histograms_table,
    replicas_table, summary_rows_table, summary_table, timeseries_table, trajectories_table,
    trajectory_rows_table, write_results,
};
pub use run_ensemble::run_ensemble;
pub use run_metadata::{EXACT_NOTE, KEY_SCHEME, KEY_SCHEME_NOTE, run_metadata};
pub use segments::{Batches, PIECE, SegmentWriter};
pub use table::{Column, ColumnType, Table};
pub use writer::{ROW_GROUP_ROWS, TableWriter, write_table};
