//! The row files of a run, `trajectories.parquet` and `replicas.parquet`: the trajectories
//! streamed into the work folder as the replicas run ([`TrajectoryParts`]), and the assembly of
//! row files in block segments ([`concat_blocks`]), for a run's publish and for `phcf merge`.
//!
//! The files have always been written one batch per block (the block's rows, in replica order);
//! [`SegmentWriter`] keeps those bytes while holding only a piece of rows at a time. Each kept
//! replica streams into its own part file `parts/{block}.{replica}.traj` as it runs, finished
//! when its block is done (before any checkpoint counts the block, so a resume finds every part
//! of the blocks it does not run again, see [`Work::restore`](crate::work::Work::restore)). A
//! run that keeps one replica writes that part as the final file itself (row groups, metadata
//! and all), so publishing it is a rename; otherwise the parts are concatenated, a piece at a
//! time, in block segments.

use crate::{
    Batches, Column, ColumnType, Metadata, OutputError, SegmentWriter, Table, schema,
    trajectory_rows_table,
};
use phcf_ensemble::{BLOCK, TrajectoryRow, TrajectorySink, TrajectoryWriter};
use std::path::{Path, PathBuf};

/// The extension of the trajectory parts in a work folder's `parts/`.
pub(crate) const TRAJ: &str = "traj";

/// The sink of a run's kept trajectories: one part file per kept replica in `parts`.
#[derive(Debug)]
pub struct TrajectoryParts {
    parts: PathBuf,
    meta: Metadata,
    single: bool,
}

impl TrajectoryParts {
    /// The parts in the folder `parts`; `single` when the run keeps one replica (its part is
    /// then written as the final `trajectories.parquet`, with `meta`).
    pub(crate) fn new(parts: PathBuf, meta: &Metadata, single: bool) -> Self {
        TrajectoryParts { parts, meta: meta.clone(), single }
    }
}

/// A part being written.
struct Part(SegmentWriter);

impl TrajectorySink for TrajectoryParts {
    fn open(&self, replica: u64) -> Result<Box<dyn TrajectoryWriter>, String> {
        let block = replica / BLOCK;
        let path = self.parts.join(format!("{block:012}.{replica:012}.{TRAJ}"));
        let w = if self.single {
            SegmentWriter::create(&path, schema::TRAJECTORIES, &self.meta)
        } else {
            // Concatenated later: small row groups keep the replicas written at once cheap.
            let meta = Metadata::default();
            SegmentWriter::with_row_groups(&path, schema::TRAJECTORIES, &meta, crate::PIECE)
        };
        Ok(Box::new(Part(w.map_err(|e| e.to_string())?)))
    }
}

impl TrajectoryWriter for Part {
    fn write(&mut self, rows: &[TrajectoryRow]) -> Result<(), String> {
        self.0.push(&trajectory_rows_table(rows)).map_err(|e| e.to_string())
    }

    fn finish(self: Box<Self>) -> Result<(), String> {
        self.0.finish().map_err(|e| e.to_string())
    }
}

/// Whether the replicas `0..kept` of a run of `replicas` replicas meet the blocks `blocks` of
/// it in exactly one replica (then [`TrajectoryParts`] writes the final file directly).
pub fn keeps_one(kept: u64, replicas: u64, blocks: std::ops::Range<u64>) -> bool {
    let first = blocks.start * BLOCK;
    let end = (blocks.end * BLOCK).min(replicas);
    kept.min(end).saturating_sub(first) == 1
}

/// The block of each row of `t` (its `replica` column over [`BLOCK`]).
fn blocks_of(t: &Table, file: &Path) -> Result<Vec<u64>, OutputError> {
    match t.column("replica") {
        Some(Column::U64(r)) => Ok(r.iter().map(|r| r / BLOCK).collect()),
        _ => Err(OutputError::refused(format!("{}: no u64 column `replica`", file.display()))),
    }
}

/// Writes the rows of `sources`, in order, into `out` (columns `fields`, metadata `meta`) with
/// the bytes of one batch per block (a segment starts wherever `replica / 64` changes), a
/// piece at a time.
pub fn concat_blocks(
    sources: &[PathBuf],
    out: &Path,
    fields: &[(&str, ColumnType)],
    meta: &Metadata,
) -> Result<(), OutputError> {
    let mut w = SegmentWriter::create(out, fields, meta)?;
    let mut block = None;
    for source in sources {
        let mut batches = Batches::open(source)?;
        while let Some(t) = batches.next_table()? {
            let blocks = blocks_of(&t, source)?;
            let mut from = 0;
            while from < blocks.len() {
                let b = blocks[from];
                let to = from + blocks[from..].iter().take_while(|&&x| x == b).count();
                if block != Some(b) {
                    w.segment()?;
                    block = Some(b);
                }
                w.push(&slice(&t, from..to))?;
                from = to;
            }
        }
    }
    w.finish()
}

/// The rows `rows` of `t` (the whole table when they are all of it).
fn slice(t: &Table, rows: std::ops::Range<usize>) -> std::borrow::Cow<'_, Table> {
    if rows.start == 0 && rows.end == t.num_rows() {
        return std::borrow::Cow::Borrowed(t);
    }
    let columns = t.columns.iter().map(|(n, c)| (n.clone(), c.select(rows.clone()))).collect();
    std::borrow::Cow::Owned(Table { columns })
}

/// The replicas of the row file `path`, in order of first appearance, read a piece at a time.
pub fn replicas_in(path: &Path) -> Result<Vec<u64>, OutputError> {
    let mut batches = Batches::open_column(path, "replica")?;
    let mut seen: Vec<u64> = Vec::new();
    while let Some(t) = batches.next_table()? {
        let Some(Column::U64(r)) = t.column("replica") else {
            return Err(OutputError::refused(format!(
                "{}: no u64 column `replica`",
                path.display()
            )));
        };
        for &x in r {
            if seen.last() != Some(&x) {
                seen.push(x);
            }
        }
    }
    Ok(seen)
}
