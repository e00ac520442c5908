//! The exact merges of `phcf merge`: the shards of a run (every block once, folded in replica
//! order, as a single run folds them) and the shards of a sweep (every cell once, concatenated
//! in cell order one batch per cell, as a single sweep writes them), so the merged files are
//! bit-identical to one run or one sweep. The checks that name a missing or doubled block or
//! cell, and the whole command, are [`crate::merge_runs`] and [`crate::merge_sweeps`].

use crate::error::OutputError;
use crate::sweep::{CELLS_DIR, CELLS_FILE, SWEEP_FILE, publish_sweep};
use crate::work::{PARTIAL_FILE, WORK, Work};
use crate::{
    Column, Metadata, Table, TableWriter, read_metadata, read_table, run_metadata, schema,
};
use phcf_ensemble::{Accumulator, Ensemble, Predictions, decode_accumulator};
use phcf_scenario::Scenario;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The metadata that must agree between the shards of one sweep.
pub const SWEEP_SAME: [&str; 7] = [
    "phcf.version",
    "phcf.scenario",
    "phcf.seed",
    "phcf.replicas",
    crate::sweep::KEY_GRID,
    crate::sweep::KEY_CELLS,
    crate::sweep::KEY_STREAMS,
];

/// The metadata that must agree between the shards of one run.
pub const RUN_SAME: [&str; 4] = ["phcf.version", "phcf.scenario", "phcf.seed", "phcf.replicas"];

/// The first of `keys` whose value differs between `a` and `b`.
pub fn differs<'k>(
    a: &BTreeMap<String, String>,
    b: &BTreeMap<String, String>,
    keys: &[&'k str],
) -> Option<&'k str> {
    keys.iter().copied().find(|key| a.get(*key) != b.get(*key))
}

/// A finished run shard's folder, read back.
#[derive(Debug)]
pub struct RunShard {
    /// The folder.
    pub dir: PathBuf,
    /// The metadata of its `timeseries.parquet`.
    pub meta: BTreeMap<String, String>,
    /// The state of each of its blocks, from `partial.bin`.
    pub blocks: Vec<Accumulator>,
}

impl RunShard {
    /// Reads the shard folder `dir`.
    pub fn read(dir: &Path) -> Result<Self, OutputError> {
        let name = dir.display();
        let refused = OutputError::refused;
        let meta = read_metadata(&dir.join(schema::TIMESERIES_FILE))
            .map_err(|e| refused(format!("{name}: not a finished shard folder: {e}")))?;
        let bytes = std::fs::read(dir.join(PARTIAL_FILE)).map_err(|e| {
            refused(format!("{name}: no {PARTIAL_FILE} (run with --shard I/N): {e}"))
        })?;
        let mut rest = &bytes[..];
        let mut blocks = Vec::new();
        while !rest.is_empty() {
            let (acc, tail) = decode_accumulator(rest)
                .map_err(|e| refused(format!("{name}/{PARTIAL_FILE}: {e}")))?;
            blocks.push(acc);
            rest = tail;
        }
        Ok(RunShard { dir: dir.to_path_buf(), meta, blocks })
    }
}

/// The row files of the shards to carry into the merged folder, in block order: the
/// trajectories (the shards that have the file) and the per-replica rows (all shards or none).
struct RowFiles {
    trajectories: Vec<PathBuf>,
    replicas: Vec<PathBuf>,
}

/// The row files of `shards`, checked: the kept trajectories are those of replicas 0, 1, …
/// without a gap (as one run keeps them), and every shard or none has `replicas.parquet`.
fn row_files(shards: &[RunShard]) -> Result<RowFiles, OutputError> {
    let mut order: Vec<&RunShard> = shards.iter().collect();
    order.sort_by_key(|p| p.blocks.first().map(|b| b.blocks().start));
    let has = |p: &RunShard, f: &str| p.dir.join(f).is_file();
    let (traj, reps) = (schema::TRAJECTORIES_FILE, schema::REPLICAS_FILE);
    let trajectories: Vec<PathBuf> =
        order.iter().filter(|p| has(p, traj)).map(|p| p.dir.join(traj)).collect();
    let mut next = 0;
    for f in &trajectories {
        for r in crate::row_files::replicas_in(f)? {
            if r != next {
                return Err(OutputError::refused(format!(
                    "phcf merge: {} holds the trajectories of replica {r} where replica {next} \
                     comes next: the shards kept different --trajectories",
                    f.display()
                )));
            }
            next += 1;
        }
    }
    let with: Vec<&&RunShard> = order.iter().filter(|p| has(p, reps)).collect();
    if let (Some(a), Some(b)) = (with.first(), order.iter().find(|p| !has(p, reps))) {
        return Err(OutputError::refused(format!(
            "phcf merge: {} has {reps} and {} has not: run every shard with --per-replica, \
             or none",
            a.dir.display(),
            b.dir.display()
        )));
    }
    let replicas = with.iter().map(|p| p.dir.join(reps)).collect();
    Ok(RowFiles { trajectories, replicas })
}

/// Folds the blocks of `shards` (each block exactly once, checked by the caller) in block
/// order and writes the run's result files into `out_dir`, as a single run of `s` would: the
/// statistics, and the kept trajectories and per-replica rows of the shards that have them,
/// concatenated in block order with the bytes of the single run's files.
pub fn write_merged_run(
    shards: &[RunShard],
    s: &Scenario,
    ens: &Ensemble,
    out_dir: &Path,
) -> Result<(), OutputError> {
    let rows = row_files(shards)?;
    let predictions = Predictions::new(ens);
    let mut acc = Accumulator::new(ens, &predictions, 0..ens.blocks());
    let mut by_block: Vec<&Accumulator> = shards.iter().flat_map(|p| &p.blocks).collect();
    by_block.sort_by_key(|b| b.blocks().start);
    for b in by_block {
        acc.merge(b);
    }
    std::fs::create_dir_all(out_dir).map_err(|e| {
        OutputError::refused(format!("--out {}: cannot create: {e}", out_dir.display()))
    })?;
    let w = Work::of(out_dir);
    let stage = {
        std::fs::create_dir_all(&w.path).map_err(|e| OutputError::Failed(e.to_string()))?;
        w.out()?
    };
    let meta = run_metadata(s, "0/1");
    let failed = |e: OutputError| OutputError::Failed(e.to_string());
    crate::write_results(&acc, ens.grid(), &predictions, &stage, &meta).map_err(failed)?;
    let concat = |files: &[PathBuf], name: &str, fields: schema::Schema| {
        crate::row_files::concat_blocks(files, &stage.join(name), fields, &meta).map_err(failed)
    };
    if !rows.trajectories.is_empty() {
        concat(&rows.trajectories, schema::TRAJECTORIES_FILE, schema::TRAJECTORIES)?;
    }
    if !rows.replicas.is_empty() {
        concat(&rows.replicas, schema::REPLICAS_FILE, schema::REPLICAS)?;
    }
    w.publish()
}

/// A finished sweep shard's folder, read back: its rows split by cell.
#[derive(Debug)]
pub struct SweepShard {
    /// The folder.
    pub dir: PathBuf,
    /// The metadata of its `sweep.parquet`.
    pub meta: BTreeMap<String, String>,
    /// The rows of `sweep.parquet`, per cell in file order.
    pub sweep: Vec<(u32, Table)>,
    /// The rows of `cells.parquet`, per cell.
    pub cells: BTreeMap<u32, Table>,
}

impl SweepShard {
    /// Reads the sweep shard folder `dir`; `check` sees its metadata before the rows are split.
    pub fn read<E: From<OutputError>>(
        dir: &Path,
        check: impl FnOnce(&BTreeMap<String, String>) -> Result<(), E>,
    ) -> Result<Self, E> {
        let read = |name: &str| {
            read_table(&dir.join(name)).map_err(|e| {
                OutputError::refused(format!(
                    "{}: not a finished sweep shard folder: {e}",
                    dir.display()
                ))
            })
        };
        let (sweep, meta) = read(SWEEP_FILE)?;
        let (cells, _) = read(CELLS_FILE)?;
        check(&meta)?;
        Ok(SweepShard {
            dir: dir.to_path_buf(),
            meta,
            sweep: by_cell(&sweep, &dir.join(SWEEP_FILE))?,
            cells: by_cell(&cells, &dir.join(CELLS_FILE))?.into_iter().collect(),
        })
    }
}

/// The rows `range` of every column of `t`.
fn slice(t: &Table, range: std::ops::Range<usize>) -> Table {
    let cols = t.columns.iter().map(|(name, c)| (name.clone(), c.select(range.clone())));
    Table { columns: cols.collect() }
}

/// The table split into the runs of equal `cell`, as (cell, rows).
fn by_cell(t: &Table, file: &Path) -> Result<Vec<(u32, Table)>, OutputError> {
    let Some(Column::U32(cell)) = t.column("cell") else {
        return Err(OutputError::refused(format!(
            "{}: no u32 column `cell`: not a sweep",
            file.display()
        )));
    };
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=cell.len() {
        if i == cell.len() || cell[i] != cell[start] {
            out.push((cell[start], slice(t, start..i)));
            start = i;
        }
    }
    Ok(out)
}

/// Writes the merged sweep into `out_dir`: for each cell in order, the rows of the shard
/// `owner[cell]` = (shard, position) holds it, with the metadata `meta` of the first shard
/// (its shard made "0/1"); then each cell's time series, if the shard kept it.
pub fn write_merged_sweep(
    shards: &[SweepShard],
    owner: &[(usize, usize)],
    mut meta: Metadata,
    out_dir: &Path,
) -> Result<(), OutputError> {
    meta.shard = "0/1".into();
    let failed = |e: std::io::Error| OutputError::Failed(e.to_string());
    let work = out_dir.join(WORK);
    let stage = work.join("out");
    if stage.exists() {
        std::fs::remove_dir_all(&stage).map_err(failed)?;
    }
    std::fs::create_dir_all(&stage).map_err(|e| {
        OutputError::refused(format!("--out {}: cannot create: {e}", out_dir.display()))
    })?;
    let io = |e: OutputError| OutputError::Failed(e.to_string());
    for file in [SWEEP_FILE, CELLS_FILE] {
        let path = stage.join(file);
        let mut w: Option<TableWriter> = None;
        for (c, &(k, i)) in owner.iter().enumerate() {
            let p = &shards[k];
            let t = if file == SWEEP_FILE {
                &p.sweep[i].1
            } else {
                p.cells.get(&(c as u32)).ok_or_else(|| {
                    OutputError::refused(format!(
                        "phcf merge: {}: no cell {c} in {file}",
                        p.dir.display()
                    ))
                })?
            };
            let writer = match &mut w {
                Some(w) => w,
                None => w.insert(TableWriter::create(&path, &t.schema(), &meta).map_err(io)?),
            };
            writer.write_batch(t).map_err(io)?;
        }
        w.expect("a cell").finish().map_err(io)?;
    }
    for (c, &(k, _)) in owner.iter().enumerate() {
        let from = shards[k].dir.join(CELLS_DIR).join(c.to_string());
        if from.is_dir() {
            let to = stage.join(CELLS_DIR).join(c.to_string());
            std::fs::create_dir_all(&to).map_err(failed)?;
            let name = schema::TIMESERIES_FILE;
            std::fs::copy(from.join(name), to.join(name))
                .map_err(|e| OutputError::Failed(format!("{}: {e}", from.display())))?;
        }
    }
    publish_sweep(&stage, out_dir)?;
    std::fs::remove_dir_all(&work).map_err(failed)
}
