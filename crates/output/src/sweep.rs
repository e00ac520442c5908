//! The files and work folder of `phcf sweep`: the plan a resume repeats, the finished cells'
//! parts, the checkpoint of the cell in progress, and the final `sweep.parquet`,
//! `cells.parquet` and `cells/<cell>/timeseries.parquet`.
//!
//! The work folder `DIR/.phcf-work/` holds the plan (`sweep.json`), every finished cell's rows
//! (`cells/NNNNNNNN.*.parquet`, each written atomically, the `.sweep` file last) and the
//! checkpoint of the cell in progress (`checkpoint.bin`). Memory is that of one cell: rows are
//! streamed from the parts into the final files.

use crate::error::OutputError;
use crate::work::{WORK, fresh_dir, publish};
use crate::{
    Column, Metadata, Table, TableWriter, atomic_write, read_table, run_metadata, write_table,
};
use phcf_ensemble::studies::cell_checkpoint::decode_cell_checkpoint;
use phcf_ensemble::studies::grid::{Grid, cell_seed};
use phcf_ensemble::{Accumulator, Ensemble, Predictions};
use phcf_scenario::{self as scenario, Scenario};
use std::ops::Range;
use std::path::{Path, PathBuf};

pub use crate::schema::SWEEP_FILE;
/// `cells.parquet`.
pub const CELLS_FILE: &str = "cells.parquet";
/// The folder of the per-cell time series (`--timeseries`): `cells/<cell>/timeseries.parquet`.
pub const CELLS_DIR: &str = "cells";
/// Metadata key: the `--grid` axes as given, a JSON array of strings.
pub const KEY_GRID: &str = "phcf.grid";
/// Metadata key: the number of cells of the whole grid.
pub const KEY_CELLS: &str = "phcf.cells";
/// Metadata key: `common` (every cell the scenario's seed) or `independent` (`--independent-cells`).
pub const KEY_STREAMS: &str = "phcf.streams";

fn io(path: &Path, e: impl std::fmt::Display) -> OutputError {
    OutputError::at_path(path, e)
}

/// What a sweep is, stored in the work folder so that `--resume` repeats it exactly.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Plan {
    /// The scenario file's text.
    pub text: String,
    /// The scenario file's name, for messages.
    pub origin: String,
    /// The `--set`s of every cell (with `--replicas` and `--seed` last).
    pub sets: Vec<String>,
    /// The `--unset`s of every cell (keys of the file removed before validation).
    #[serde(default)]
    pub unsets: Vec<String>,
    /// The `--grid` axes as given.
    pub grid: Vec<String>,
    /// `--independent-cells`.
    pub independent: bool,
    /// `--timeseries`.
    pub timeseries: bool,
    /// `--shard` as "I/N".
    pub shard: String,
    /// The version of phcf that started the sweep.
    pub version: String,
}

impl Plan {
    /// The scenario with the sweep's `--set`s and no grid key: its name, seed and metadata.
    pub fn base(&self) -> Result<Scenario, OutputError> {
        self.load(self.sets.clone())
            .map(|l| l.scenario)
            .map_err(|e| OutputError::refused(e.to_string()))
    }

    /// The scenario file with the `--unset`s and these `--set`s.
    pub fn load(&self, sets: Vec<String>) -> Result<scenario::Loaded, scenario::ScenarioError> {
        let overrides = scenario::Overrides { sets, unsets: self.unsets.clone() };
        scenario::parse_with(&self.text, &self.origin, &overrides)
    }

    /// The grid of the `--grid` texts, every key a numeric key of the scenario format.
    pub fn grid(&self) -> Result<Grid, OutputError> {
        Grid::parse(&self.grid, &scenario::is_numeric_key)
            .map_err(|e| OutputError::refused(e.to_string()))
    }

    /// The `--set`s of cell `cell`: the sweep's, then the cell's seed (independent cells), then
    /// the grid's keys.
    pub fn cell_sets(&self, grid: &Grid, base_seed: u64, cell: u32) -> Vec<String> {
        let mut sets = self.sets.clone();
        if self.independent {
            sets.push(format!("ensemble.seed={}", cell_seed(base_seed, cell)));
        }
        sets.extend(grid.sets(cell));
        sets
    }

    /// The validated scenario of cell `cell`; an error names the cell and the key.
    pub fn cell(&self, grid: &Grid, base_seed: u64, cell: u32) -> Result<Scenario, OutputError> {
        let sets = self.cell_sets(grid, base_seed, cell);
        self.load(sets).map(|l| l.scenario).map_err(|e| {
            OutputError::refused(format!("--grid: cell {cell} ({}): {e}", grid.describe(cell)))
        })
    }

    /// The replicas of the cells `cells` (a shard's), once every cell of the grid is validated:
    /// an error names the first invalid cell and its key.
    pub fn replicas(
        &self,
        grid: &Grid,
        base_seed: u64,
        cells: Range<u32>,
    ) -> Result<u64, OutputError> {
        let mut total = 0;
        for c in 0..grid.cells() {
            let s = self.cell(grid, base_seed, c)?;
            if cells.contains(&c) {
                total += s.replicas;
            }
        }
        Ok(total)
    }

    /// The metadata of the sweep's files: as every phcf file (the scenario `base` with the
    /// sweep's `--set`s but no grid key), plus the grid, the number of cells and the streams.
    pub fn metadata(&self, base: &Scenario, cells: u32) -> Metadata {
        let mut meta = run_metadata(base, "0/1");
        meta.shard = self.shard.clone();
        meta.extra.insert(KEY_GRID.into(), serde_json::to_string(&self.grid).expect("strings"));
        meta.extra.insert(KEY_CELLS.into(), cells.to_string());
        let streams = if self.independent { "independent" } else { "common" };
        meta.extra.insert(KEY_STREAMS.into(), streams.into());
        meta
    }
}

/// A cell of a finished sweep as its report shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct CellLine {
    /// The cell.
    pub cell: u32,
    /// Its point, one value per axis.
    pub point: Vec<f64>,
    /// The theory's verdict (the `stable` row), if the cell has one.
    pub stable: Option<bool>,
    /// The growth rate of V and its SE (the `speed_variance_growth_rate` row), if any.
    pub rate: Option<(f64, f64)>,
}

/// The cells `cells` of the finished sweep in `dir` (its `sweep.parquet`) on `grid`; `None`
/// when the file has not the columns `cell`, `quantity`, `estimate`, `std_error`.
pub fn cell_lines(
    dir: &Path,
    grid: &Grid,
    cells: Range<u32>,
) -> Result<Option<Vec<CellLine>>, OutputError> {
    let path = dir.join(SWEEP_FILE);
    let (t, _) = read_table(&path).map_err(|e| io(&path, e))?;
    let (
        Some(Column::U32(cell)),
        Some(Column::Utf8(q)),
        Some(Column::F64(est)),
        Some(Column::F64(se)),
    ) = (t.column("cell"), t.column("quantity"), t.column("estimate"), t.column("std_error"))
    else {
        return Ok(None);
    };
    let lines = cells.map(|c| {
        let find = |name: &str| (0..q.len()).find(|&i| cell[i] == c && q[i] == name);
        CellLine {
            cell: c,
            point: grid.point(c),
            stable: find("stable").map(|i| est[i] == 1.0),
            rate: find("speed_variance_growth_rate").map(|i| (est[i], se[i])),
        }
    });
    Ok(Some(lines.collect()))
}

/// The work folder of a sweep, `dir/.phcf-work`.
#[derive(Debug)]
pub struct SweepWork {
    /// The output folder.
    pub dir: PathBuf,
    /// `dir/.phcf-work`.
    pub path: PathBuf,
}

impl SweepWork {
    /// The work folder of `dir` (not created).
    pub fn of(dir: &Path) -> Self {
        SweepWork { dir: dir.to_path_buf(), path: dir.join(WORK) }
    }

    /// The plan of the interrupted sweep in `dir`.
    pub fn load(&self) -> Result<Plan, OutputError> {
        let (dir, path) = (self.dir.display(), self.path.join("sweep.json"));
        let json = std::fs::read_to_string(&path).map_err(|e| {
            OutputError::refused(format!(
                "--resume {dir}: no interrupted sweep to resume ({}: {e})",
                path.display()
            ))
        })?;
        serde_json::from_str(&json).map_err(|e| {
            OutputError::refused(format!("--resume {dir}: sweep.json is damaged: {e}"))
        })
    }

    /// Creates a fresh work folder (removing an old one) holding `plan`.
    pub fn create(&self, plan: &Plan) -> Result<(), OutputError> {
        let work = &self.path;
        if work.exists() {
            std::fs::remove_dir_all(work).map_err(|e| io(work, e))?;
        }
        let dir = self.dir.display();
        std::fs::create_dir_all(work.join("cells")).map_err(|e| {
            OutputError::refused(format!("--out {dir}: cannot create the folder: {e}"))
        })?;
        let json = serde_json::to_string_pretty(plan).expect("the plan serialises");
        atomic_write(&work.join("sweep.json"), json.as_bytes())
            .map_err(|e| OutputError::refused(format!("--out {dir}: cannot write: {e}")))
    }

    fn part(&self, cell: u32, kind: &str) -> PathBuf {
        self.path.join("cells").join(format!("{cell:08}.{kind}.parquet"))
    }

    /// True when cell `cell` is finished (its `.sweep` part is written).
    pub fn is_done(&self, cell: u32) -> bool {
        self.part(cell, "sweep").exists()
    }

    /// The checkpoint file of the cell in progress.
    pub fn checkpoint_path(&self) -> PathBuf {
        self.path.join("checkpoint.bin")
    }

    /// The checkpoint of `cell`, if the work folder holds one for it.
    pub fn restore(&self, cell: u32) -> Result<Option<Accumulator>, OutputError> {
        let path = self.checkpoint_path();
        let Ok(bytes) = std::fs::read(&path) else { return Ok(None) };
        decode_cell_checkpoint(&bytes, cell).map_err(|e| io(&path, e))
    }

    /// Writes the parts of the finished cell `c` (scenario `s`, ensemble `ens`), each
    /// atomically, the `.sweep` part (the mark of a finished cell) last.
    #[allow(clippy::too_many_arguments)]
    pub fn write_cell(
        &self,
        grid: &Grid,
        c: u32,
        s: &Scenario,
        acc: &Accumulator,
        ens: &Ensemble,
        predictions: &Predictions,
        timeseries: bool,
    ) -> Result<(), OutputError> {
        let put = |kind: &str, t: &Table, meta: &Metadata| {
            let p = self.part(c, kind);
            write_table(&p, t, meta).map_err(|e| io(&p, e))
        };
        let none = Metadata::default();
        if timeseries {
            let t = crate::timeseries_table(acc, ens.grid());
            put("timeseries", &t, &run_metadata(s, "0/1"))?;
        }
        put("cells", &crate::cell_table(grid, c, acc, &s.grid), &none)?;
        put("sweep", &crate::cell_summary_table(grid, c, acc, predictions), &none)
    }

    /// Writes the final files of `cells` with `meta` (the time series too when `timeseries`),
    /// moves them into the output folder and removes the work folder.
    pub fn finish(
        &self,
        cells: Range<u32>,
        timeseries: bool,
        meta: &Metadata,
    ) -> Result<(), OutputError> {
        let out = fresh_dir(&self.path.join("out"))?;
        let parts = |kind: &'static str| cells.clone().map(move |c| self.part(c, kind));
        gather(parts("sweep"), &out.join(SWEEP_FILE), meta)?;
        gather(parts("cells"), &out.join(CELLS_FILE), meta)?;
        if timeseries {
            for c in cells.clone() {
                let to = out.join(CELLS_DIR).join(c.to_string());
                std::fs::create_dir_all(&to).map_err(|e| io(&to, e))?;
                // Copied, not moved: the parts stay complete until the work folder goes, so a
                // sweep killed while publishing resumes.
                let from = self.part(c, "timeseries");
                std::fs::copy(&from, to.join(crate::schema::TIMESERIES_FILE))
                    .map_err(|e| io(&from, e))?;
            }
        }
        publish_sweep(&out, &self.dir)?;
        std::fs::remove_dir_all(&self.path).map_err(|e| io(&self.path, e))
    }
}

/// Moves `sweep.parquet`, `cells.parquet` and `cells/` from `from` into `dir` (each rename is
/// atomic), removing the ones of an older sweep that this one does not have.
pub fn publish_sweep(from: &Path, dir: &Path) -> Result<(), OutputError> {
    publish(from, dir, &[SWEEP_FILE, CELLS_FILE, CELLS_DIR])
}

/// Streams the tables at `parts` into one file `out`, one batch per part.
fn gather(
    parts: impl Iterator<Item = PathBuf>,
    out: &Path,
    meta: &Metadata,
) -> Result<(), OutputError> {
    let mut writer: Option<TableWriter> = None;
    for p in parts {
        let (t, _) = read_table(&p).map_err(|e| io(&p, e))?;
        let w = match &mut writer {
            Some(w) => w,
            None => {
                writer.insert(TableWriter::create(out, &t.schema(), meta).map_err(|e| io(out, e))?)
            }
        };
        w.write_batch(&t).map_err(|e| io(out, e))?;
    }
    writer.expect("a shard has at least one cell").finish().map_err(|e| io(out, e))
}
