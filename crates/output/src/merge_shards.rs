//! `phcf merge` from its folders to its result: the shard folders read back, checked to be
//! shards of one run (or one sweep) that hold every block (or cell) exactly once, then merged
//! by [`crate::merge`]. Every refusal names the folders and the blocks or cells concerned.

use crate::error::OutputError;
use crate::merge::{
    RUN_SAME, RunShard, SWEEP_SAME, SweepShard, differs, write_merged_run, write_merged_sweep,
};
use crate::sweep::KEY_CELLS;
use crate::work::{Job, output_folder};
use crate::{Metadata, run_ensemble};
use phcf_ensemble::studies::shard::{Gap, cover};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// What a merge wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Merged {
    /// The shards merged.
    pub shards: usize,
    /// The replicas of the run, or the cells of the sweep.
    pub items: u64,
    /// The output folder.
    pub dir: PathBuf,
}

/// The refusal of a [`Gap`] between the shard folders `dirs`, whose items are `noun`s of
/// `whole` (`block` of `the run`, `cell` of `the grid`); `detail` adds to a range of items
/// (the replicas of blocks, say).
fn gap_refusal(
    gap: Gap,
    dirs: &[&Path],
    (noun, whole): (&str, &str),
    detail: &dyn Fn(Range<u64>) -> String,
) -> OutputError {
    let d = |i: usize| dirs[i].display();
    OutputError::refused(match gap {
        Gap::Past { part, item } => {
            format!("phcf merge: {} holds {noun} {item}, past {whole}", d(part))
        }
        Gap::Twice { first, second, item } => format!(
            "phcf merge: {} and {} both hold {noun} {item}{}: overlapping shards",
            d(first),
            d(second),
            detail(item..item + 1)
        ),
        Gap::Missing(r) => format!(
            "phcf merge: no shard holds {noun}s {}..{}{}: a shard is missing",
            r.start,
            r.end,
            detail(r.clone())
        ),
    })
}

/// A merge of no folder is refused.
fn some_shards(dirs: &[PathBuf]) -> Result<(), OutputError> {
    if dirs.is_empty() {
        return Err(OutputError::refused("phcf merge: give the shard folders to merge"));
    }
    Ok(())
}

/// Merges the run shard folders `dirs` into `out` (refused if it holds a result, unless
/// `force`): every shard with the same [`RUN_SAME`] metadata, every block of the run exactly
/// once; the result is bit-identical to a single run.
pub fn merge_runs(dirs: &[PathBuf], out: &Path, force: bool) -> Result<Merged, OutputError> {
    some_shards(dirs)?;
    let out_dir = output_folder(Some(out.to_path_buf()), "", Job::Run, force)?;
    let mut parts: Vec<RunShard> = Vec::new();
    for dir in dirs {
        let part = RunShard::read(dir)?;
        if let Some(key) =
            parts.first().and_then(|p0: &RunShard| differs(&p0.meta, &part.meta, &RUN_SAME))
        {
            return Err(OutputError::refused(format!(
                "phcf merge: {} has another {key} than {}",
                dir.display(),
                parts[0].dir.display()
            )));
        }
        parts.push(part);
    }
    let (d0, meta) = (&parts[0].dir, &parts[0].meta);
    let text = meta.get("phcf.scenario").cloned().unwrap_or_default();
    let origin = format!("{}: phcf.scenario", d0.display());
    let s = phcf_scenario::parse(&text, &origin, &[])
        .map_err(|e| OutputError::refused(e.to_string()))?;
    let ens = run_ensemble(&s, 0, false);
    // Every block exactly once, named by shard.
    let held: Vec<Vec<u64>> =
        parts.iter().map(|p| p.blocks.iter().map(|b| b.blocks().start).collect()).collect();
    let replicas = |r: Range<u64>| {
        format!(
            " (replicas {}..{})",
            ens.block_replicas(r.start).start,
            ens.block_replicas(r.end - 1).end
        )
    };
    let dirs: Vec<&Path> = parts.iter().map(|p| p.dir.as_path()).collect();
    cover(ens.blocks(), &held)
        .map_err(|gap| gap_refusal(gap, &dirs, ("block", "the run"), &replicas))?;
    write_merged_run(&parts, &s, &ens, &out_dir)?;
    Ok(Merged { shards: parts.len(), items: s.replicas, dir: out_dir })
}

/// Merges the sweep shard folders `dirs` into `out` (refused if it holds a sweep, unless
/// `force`): every shard with the same [`SWEEP_SAME`] metadata, every cell of the grid exactly
/// once; the result is bit-identical to a single sweep.
pub fn merge_sweeps(dirs: &[PathBuf], out: &Path, force: bool) -> Result<Merged, OutputError> {
    some_shards(dirs)?;
    let out_dir = output_folder(Some(out.to_path_buf()), "", Job::SweepMerge, force)?;
    let mut parts: Vec<SweepShard> = Vec::new();
    for dir in dirs {
        let part = SweepShard::read(dir, |meta| match parts.first() {
            Some(p0) => differs(&p0.meta, meta, &SWEEP_SAME).map_or(Ok(()), |key| {
                Err(OutputError::refused(format!(
                    "phcf merge: {} has another {key} than {}: not shards of one sweep",
                    dir.display(),
                    p0.dir.display()
                )))
            }),
            None => Ok(()),
        })?;
        parts.push(part);
    }
    let meta = &parts[0].meta;
    let total: u32 = meta
        .get(KEY_CELLS)
        .and_then(|c| c.parse().ok())
        .ok_or_else(|| OutputError::refused(format!("phcf merge: no {KEY_CELLS} metadata")))?;
    // Every cell exactly once.
    let held: Vec<Vec<u64>> =
        parts.iter().map(|p| p.sweep.iter().map(|(c, _)| u64::from(*c)).collect()).collect();
    let dirs: Vec<&Path> = parts.iter().map(|p| p.dir.as_path()).collect();
    let owner = cover(u64::from(total), &held)
        .map_err(|gap| gap_refusal(gap, &dirs, ("cell", "the grid"), &|_| String::new()))?;
    let m =
        Metadata::from_map(meta).map_err(|e| OutputError::refused(format!("phcf merge: {e}")))?;
    write_merged_sweep(&parts, &owner, m, &out_dir)?;
    Ok(Merged { shards: parts.len(), items: u64::from(total), dir: out_dir })
}
