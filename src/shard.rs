//! Shards of a run (`--shard I/N`) and their exact merge (`phcf merge`).
//!
//! Shard I of N runs the blocks ⌊I·B/N⌋ .. ⌊(I+1)·B/N⌋ of the B = ⌈R/64⌉ blocks of the run
//! and keeps the state of every block in `partial.bin`; the merge folds the blocks of all
//! shards in replica order, exactly as a single run does, so its files are bit-identical.

use crate::fail::{Fail, bad_input};
use crate::results::ensemble;
use phcf_output::merge::{RUN_SAME, RunShard, differs, write_merged_run};
use phcf_output::work::{Job, output_folder};
use phcf_scenario::{self as scenario, Scenario};
use std::path::{Path, PathBuf};

pub(crate) use phcf_ensemble::studies::shard::Shard;
use phcf_ensemble::studies::shard::{Gap, cover};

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

/// `phcf merge DIR… --out OUT`: checks the shards and writes the merged result.
pub(crate) fn merge(dirs: &[PathBuf], out: &Path, force: bool) -> Result<(), Fail> {
    if dirs.is_empty() {
        return Err(bad_input("phcf merge: give the shard folders to merge"));
    }
    if dirs.iter().any(|d| d.join(phcf_output::sweep::SWEEP_FILE).is_file()) {
        return crate::sweep_merge::merge(dirs, out, force);
    }
    let out_dir = output_folder(Some(out.to_path_buf()), "", Job::Run, force)?;
    let mut parts: Vec<RunShard> = Vec::new();
    for dir in dirs {
        let part = RunShard::read(dir)?;
        if let Some(key) =
            parts.first().and_then(|p0: &RunShard| differs(&p0.meta, &part.meta, &RUN_SAME))
        {
            return Err(bad_input(format!(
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
    let s: Scenario = scenario::parse(&text, &origin, &[]).map_err(|e| bad_input(e.to_string()))?;
    let ens = ensemble(&s, 0, false);
    // Every block exactly once, named by shard.
    let held: Vec<Vec<u64>> =
        parts.iter().map(|p| p.blocks.iter().map(|b| b.blocks().start).collect()).collect();
    let replicas = |r: std::ops::Range<u64>| {
        format!(
            "replicas {}..{}",
            ens.block_replicas(r.start).start,
            ens.block_replicas(r.end - 1).end
        )
    };
    cover(ens.blocks(), &held).map_err(|gap| match gap {
        Gap::Past { part, item } => bad_input(format!(
            "phcf merge: {} holds block {item}, past the run",
            parts[part].dir.display()
        )),
        Gap::Twice { first, second, item } => bad_input(format!(
            "phcf merge: {} and {} both hold block {item} ({}): overlapping shards",
            parts[first].dir.display(),
            parts[second].dir.display(),
            replicas(item..item + 1)
        )),
        Gap::Missing(r) => bad_input(format!(
            "phcf merge: no shard holds blocks {}..{} ({}): a shard is missing",
            r.start,
            r.end,
            replicas(r.clone())
        )),
    })?;
    write_merged_run(&parts, &s, &ens, &out_dir)?;
    println!("merged {} shards ({} replicas) into {}", parts.len(), s.replicas, out_dir.display());
    Ok(())
}
