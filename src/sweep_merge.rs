//! `phcf merge` of the shards of a sweep (`phcf sweep --shard I/N`): every cell of the grid
//! exactly once, concatenated in cell order one batch per cell, as a single sweep writes them,
//! so the merged files are bit-identical to one sweep.

use crate::fail::{Fail, bad_input};
use crate::sweep::{CELLS_DIR, CELLS_FILE, KEY_CELLS, KEY_GRID, KEY_STREAMS, SWEEP_FILE, publish};
use phcf_ensemble::studies::shard::{Gap, cover};
use phcf_output::{Column, Metadata, Table, TableWriter, read_table};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The metadata that must agree between the shards of one sweep.
const SAME: [&str; 7] = [
    "phcf.version",
    "phcf.scenario",
    "phcf.seed",
    "phcf.replicas",
    KEY_GRID,
    KEY_CELLS,
    KEY_STREAMS,
];

/// The rows `range` of every column of `t`.
fn slice(t: &Table, range: std::ops::Range<usize>) -> Table {
    let cols = t.columns.iter().map(|(name, c)| (name.clone(), c.select(range.clone())));
    Table { columns: cols.collect() }
}

/// The table split into the runs of equal `cell`, as (cell, rows).
fn by_cell(t: &Table, file: &Path) -> Result<Vec<(u32, Table)>, Fail> {
    let Some(Column::U32(cell)) = t.column("cell") else {
        return Err(bad_input(format!("{}: no u32 column `cell`: not a sweep", file.display())));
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

struct Part {
    dir: PathBuf,
    sweep: Vec<(u32, Table)>,
    cells: BTreeMap<u32, Table>,
}

/// `phcf merge DIR… --out OUT` on sweep folders.
pub(crate) fn merge(dirs: &[PathBuf], out: &Path, force: bool) -> Result<(), Fail> {
    let out_dir = out.to_path_buf();
    if out_dir.is_file() {
        return Err(bad_input(format!("--out {}: is a file, not a folder", out_dir.display())));
    }
    if out_dir.join(SWEEP_FILE).exists() && !force {
        return Err(bad_input(format!(
            "--out {}: holds a finished sweep; pass --force to replace it",
            out_dir.display()
        )));
    }
    let mut parts = Vec::new();
    let mut first: Option<(PathBuf, BTreeMap<String, String>)> = None;
    for dir in dirs {
        let read = |name: &str| {
            let p = dir.join(name);
            read_table(&p).map_err(|e| {
                bad_input(format!("{}: not a finished sweep shard folder: {e}", dir.display()))
            })
        };
        let (sweep, meta) = read(SWEEP_FILE)?;
        let (cells, _) = read(CELLS_FILE)?;
        if let Some((d0, m0)) = &first {
            for key in SAME {
                if meta.get(key) != m0.get(key) {
                    return Err(bad_input(format!(
                        "phcf merge: {} has another {key} than {}: not shards of one sweep",
                        dir.display(),
                        d0.display()
                    )));
                }
            }
        } else {
            first = Some((dir.clone(), meta));
        }
        parts.push(Part {
            dir: dir.clone(),
            sweep: by_cell(&sweep, &dir.join(SWEEP_FILE))?,
            cells: by_cell(&cells, &dir.join(CELLS_FILE))?.into_iter().collect(),
        });
    }
    let (_, meta) = first.expect("clap requires at least one folder");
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
    let mut m = Metadata::from_map(&meta).map_err(|e| bad_input(format!("phcf merge: {e}")))?;
    m.shard = "0/1".into();
    let work = out_dir.join(crate::work::WORK);
    let stage = work.join("out");
    if stage.exists() {
        std::fs::remove_dir_all(&stage).map_err(|e| Fail::Io(e.to_string()))?;
    }
    std::fs::create_dir_all(&stage)
        .map_err(|e| bad_input(format!("--out {}: cannot create: {e}", out_dir.display())))?;
    let io = |e: phcf_output::OutputError| Fail::Io(e.to_string());
    for file in [SWEEP_FILE, CELLS_FILE] {
        let path = stage.join(file);
        let mut w: Option<TableWriter> = None;
        for (c, &(k, i)) in owner.iter().enumerate() {
            let p = &parts[k];
            let t = if file == SWEEP_FILE {
                &p.sweep[i].1
            } else {
                p.cells.get(&(c as u32)).ok_or_else(|| {
                    bad_input(format!("phcf merge: {}: no cell {c} in {file}", p.dir.display()))
                })?
            };
            let writer = match &mut w {
                Some(w) => w,
                None => w.insert(TableWriter::create(&path, &t.schema(), &m).map_err(io)?),
            };
            writer.write_batch(t).map_err(io)?;
        }
        w.expect("a cell").finish().map_err(io)?;
    }
    for (c, &(k, _)) in owner.iter().enumerate() {
        let from = parts[k].dir.join(CELLS_DIR).join(c.to_string());
        if from.is_dir() {
            let to = stage.join(CELLS_DIR).join(c.to_string());
            std::fs::create_dir_all(&to).map_err(|e| Fail::Io(e.to_string()))?;
            let name = phcf_output::schema::TIMESERIES_FILE;
            std::fs::copy(from.join(name), to.join(name))
                .map_err(|e| Fail::Io(format!("{}: {e}", from.display())))?;
        }
    }
    publish(&stage, &out_dir)?;
    std::fs::remove_dir_all(&work).map_err(|e| Fail::Io(e.to_string()))?;
    println!("merged {} sweep shards ({total} cells) into {}", parts.len(), out_dir.display());
    Ok(())
}
