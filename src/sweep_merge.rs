//! `phcf merge` of the shards of a sweep (`phcf sweep --shard I/N`): every cell of the grid
//! exactly once, concatenated in cell order one batch per cell, as a single sweep writes them,
//! so the merged files are bit-identical to one sweep.

use crate::fail::{Fail, bad_input};
use phcf_ensemble::studies::shard::{Gap, cover};
use phcf_output::Metadata;
use phcf_output::merge::{SWEEP_SAME, SweepShard, differs, write_merged_sweep};
use phcf_output::sweep::KEY_CELLS;
use phcf_output::work::{Job, output_folder};
use std::path::{Path, PathBuf};

/// `phcf merge DIR… --out OUT` on sweep folders.
pub(crate) fn merge(dirs: &[PathBuf], out: &Path, force: bool) -> Result<(), Fail> {
    let out_dir = output_folder(Some(out.to_path_buf()), "", Job::SweepMerge, force)?;
    let mut parts: Vec<SweepShard> = Vec::new();
    for dir in dirs {
        let part = SweepShard::read(dir, |meta| match parts.first() {
            Some(p0) => differs(&p0.meta, meta, &SWEEP_SAME).map_or(Ok(()), |key| {
                Err(bad_input(format!(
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
        .ok_or_else(|| bad_input(format!("phcf merge: no {KEY_CELLS} metadata")))?;
    // Every cell exactly once.
    let held: Vec<Vec<u64>> =
        parts.iter().map(|p| p.sweep.iter().map(|(c, _)| u64::from(*c)).collect()).collect();
    let owner = cover(u64::from(total), &held).map_err(|gap| match gap {
        Gap::Past { part, item } => bad_input(format!(
            "phcf merge: {} holds cell {item}, past the grid",
            parts[part].dir.display()
        )),
        Gap::Twice { first, second, item } => bad_input(format!(
            "phcf merge: {} and {} both hold cell {item}: overlapping shards",
            parts[first].dir.display(),
            parts[second].dir.display()
        )),
        Gap::Missing(r) => bad_input(format!(
            "phcf merge: no shard holds cells {}..{}: a shard is missing",
            r.start, r.end
        )),
    })?;
    let m = Metadata::from_map(meta).map_err(|e| bad_input(format!("phcf merge: {e}")))?;
    write_merged_sweep(&parts, &owner, m, &out_dir)?;
    println!("merged {} sweep shards ({total} cells) into {}", parts.len(), out_dir.display());
    Ok(())
}
