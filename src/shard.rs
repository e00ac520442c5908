//! Shards of a run (`--shard I/N`) and their exact merge (`phcf merge`).
//!
//! Shard I of N runs the blocks ⌊I·B/N⌋ .. ⌊(I+1)·B/N⌋ of the B = ⌈R/64⌉ blocks of the run
//! and keeps the state of every block in `partial.bin`; the merge folds the blocks of all
//! shards in replica order, exactly as a single run does, so its files are bit-identical.

use crate::fail::{Fail, bad_input};
use std::path::{Path, PathBuf};

pub(crate) use phcf_ensemble::studies::shard::Shard;

/// Parses `--shard`: `I/N` (0 ≤ I < N) or `slurm` (SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN of
/// SLURM_ARRAY_TASK_COUNT).
pub(crate) fn parse(text: &str) -> Result<Shard, Fail> {
    let bad = |why: &str| bad_input(format!("--shard {text}: {why}"));
    let new = |i, n| Shard::new(i, n).map_err(|e| bad(&e.to_string()));
    if text == "slurm" {
        let var = |name: &str| -> Result<Option<u64>, Fail> {
            match std::env::var(name) {
                Err(_) => Ok(None),
                Ok(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| bad(&format!("{name} = {v:?} is not a non-negative integer"))),
            }
        };
        let id = var("SLURM_ARRAY_TASK_ID")?
            .ok_or_else(|| bad("SLURM_ARRAY_TASK_ID is not set (not inside a Slurm job array?)"))?;
        let count = var("SLURM_ARRAY_TASK_COUNT")?
            .ok_or_else(|| bad("SLURM_ARRAY_TASK_COUNT is not set"))?;
        let min = var("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let index = id.checked_sub(min).ok_or_else(|| bad("task id below the array's min"))?;
        return new(index, count);
    }
    let (i, n) =
        text.split_once('/').ok_or_else(|| bad("must be I/N with 0 <= I < N, or `slurm`"))?;
    let parse = |x: &str| x.trim().parse::<u64>().ok();
    match (parse(i), parse(n)) {
        (Some(i), Some(n)) => new(i, n),
        _ => Err(bad("must be I/N with integers 0 <= I < N, or `slurm`")),
    }
}

/// `phcf merge DIR… --out OUT`: the shards of a run or, if any folder holds a sweep, of a
/// sweep, checked and merged by phcf-output.
pub(crate) fn merge(dirs: &[PathBuf], out: &Path, force: bool) -> Result<(), Fail> {
    if dirs.iter().any(|d| d.join(phcf_output::sweep::SWEEP_FILE).is_file()) {
        let m = phcf_output::merge_sweeps(dirs, out, force)?;
        let (n, cells, dir) = (m.shards, m.items, m.dir.display());
        println!("merged {n} sweep shards ({cells} cells) into {dir}");
    } else {
        let m = phcf_output::merge_runs(dirs, out, force)?;
        println!("merged {} shards ({} replicas) into {}", m.shards, m.items, m.dir.display());
    }
    Ok(())
}
