//! `phcf sweep`: a scenario run over a grid of parameters, cell after cell, into one tidy
//! `sweep.parquet` (one row per (cell, quantity)) and `cells.parquet` (per cell the final-time
//! ensemble mean and variance of each observable).
//!
//! Each cell is the scenario with the grid's keys set ([`phcf_ensemble::studies::grid`]) and is
//! run exactly as `phcf run` runs it (the same ensemble, predictions and summary code): its
//! replicas spread over the threads, folded in replica order, so a cell's rows are bit-identical
//! to `phcf run SCENARIO --set …` of that cell, for any thread count.
//!
//! Streams: every cell uses the scenario's seed (common random numbers: neighbouring cells
//! differ by the parameters, not by the noise); `--independent-cells` gives cell c the seed
//! `cell_seed(seed, c)` of [`phcf_ensemble::studies::grid`].
//!
//! The work folder `DIR/.phcf-work/` holds the plan (`sweep.json`), every finished cell's rows
//! (`cells/NNNNNNNN.*.parquet`, each written atomically, the `.sweep` file last) and the
//! checkpoint of the cell in progress; `--resume` continues at the first unfinished cell (from
//! its checkpoint), and the finished files are then bit-identical to an uninterrupted sweep.
//! Memory is that of one cell: rows are streamed from the parts into the final files.

use crate::fail::{Fail, bad_input};
use crate::results::{ensemble, metadata};
use crate::shard::{self, Shard};
use phcf_ensemble::studies::cell_checkpoint::{decode_cell_checkpoint, encode_cell_checkpoint};
use phcf_ensemble::studies::grid::{Grid, cell_seed, format_value};
use phcf_ensemble::{Accumulator, Observer, Predictions};
use phcf_output::{Column, Metadata, Table, TableWriter, atomic_write, read_table, write_table};
use phcf_scenario::{self as scenario, Scenario};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// `sweep.parquet`.
pub(crate) use phcf_output::schema::SWEEP_FILE;
/// `cells.parquet`.
pub(crate) const CELLS_FILE: &str = "cells.parquet";
/// The folder of the per-cell time series (`--timeseries`): `cells/<cell>/timeseries.parquet`.
pub(crate) const CELLS_DIR: &str = "cells";
/// Metadata key: the `--grid` axes as given, a JSON array of strings.
pub(crate) const KEY_GRID: &str = "phcf.grid";
/// Metadata key: the number of cells of the whole grid.
pub(crate) const KEY_CELLS: &str = "phcf.cells";
/// Metadata key: `common` (every cell the scenario's seed) or `independent` (`--independent-cells`).
pub(crate) const KEY_STREAMS: &str = "phcf.streams";

const WORK: &str = crate::work::WORK;

/// The arguments of `phcf sweep`.
#[derive(clap::Args)]
#[command(
    mut_arg("replicas", |a| a.help("Override `ensemble.replicas` in every cell")),
    mut_arg("out", |a| a.help("The output folder (default `runs/<name>-sweep`)"))
)]
pub(crate) struct SweepArgs {
    /// The scenario file (TOML); not with --resume.
    #[arg(required_unless_present = "resume")]
    pub(crate) scenario: Option<PathBuf>,
    /// An axis: `table.key=START:STOP:COUNT` (linear) or `table.key=v1,v2,…` (repeatable; the
    /// grid is the product of the axes, the first varying slowest).
    #[arg(long = "grid", value_name = "TABLE.KEY=START:STOP:COUNT")]
    pub(crate) grids: Vec<String>,
    /// Continue the interrupted sweep in this output folder, at its first unfinished cell.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scenario", "grids", "out", "sets", "unsets", "replicas", "seed", "shard", "force", "independent_cells", "timeseries"])]
    pub(crate) resume: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) ensemble: crate::args::EnsembleArgs,
    /// `--set table.key=value` and `--unset table.key` for every cell, before the grid.
    #[command(flatten)]
    pub(crate) overrides: crate::scenario_args::OverrideArgs,
    /// Run part I of N of the cells (contiguous ranges), or `slurm` for the job-array task.
    #[arg(long, value_name = "I/N")]
    pub(crate) shard: Option<String>,
    /// Seconds between checkpoints of the cell in progress.
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
    pub(crate) checkpoint_every: f64,
    /// No progress bar and no table.
    #[arg(long)]
    pub(crate) quiet: bool,
    /// Replace an existing sweep in the output folder.
    #[arg(long)]
    pub(crate) force: bool,
    /// One seed per cell, derived from the seed and the cell (default: every cell the same seed).
    #[arg(long)]
    pub(crate) independent_cells: bool,
    /// Keep each cell's time series in `cells/<cell>/timeseries.parquet`.
    #[arg(long)]
    pub(crate) timeseries: bool,
}

/// What a sweep is, stored in the work folder so that `--resume` repeats it exactly.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct Plan {
    /// The scenario file's text.
    pub(crate) text: String,
    /// The scenario file's name, for messages.
    pub(crate) origin: String,
    /// The `--set`s of every cell (with `--replicas` and `--seed` last).
    pub(crate) sets: Vec<String>,
    /// The `--unset`s of every cell (keys of the file removed before validation).
    #[serde(default)]
    pub(crate) unsets: Vec<String>,
    /// The `--grid` axes as given.
    pub(crate) grid: Vec<String>,
    /// `--independent-cells`.
    pub(crate) independent: bool,
    /// `--timeseries`.
    pub(crate) timeseries: bool,
    /// `--shard` as "I/N".
    pub(crate) shard: String,
    /// The version of phcf that started the sweep.
    pub(crate) version: String,
}

impl Plan {
    /// The scenario with the sweep's `--set`s and no grid key: its name, seed and metadata.
    pub(crate) fn base(&self) -> Result<Scenario, Fail> {
        self.load(self.sets.clone()).map(|l| l.scenario).map_err(|e| bad_input(e.to_string()))
    }

    /// The scenario file with the `--unset`s and these `--set`s.
    fn load(&self, sets: Vec<String>) -> Result<scenario::Loaded, scenario::ScenarioError> {
        let overrides = scenario::Overrides { sets, unsets: self.unsets.clone() };
        scenario::parse_with(&self.text, &self.origin, &overrides)
    }

    /// The `--set`s of cell `cell`: the sweep's, then the cell's seed (independent cells), then
    /// the grid's keys.
    pub(crate) fn cell_sets(&self, grid: &Grid, base_seed: u64, cell: u32) -> Vec<String> {
        let mut sets = self.sets.clone();
        if self.independent {
            sets.push(format!("ensemble.seed={}", cell_seed(base_seed, cell)));
        }
        sets.extend(grid.sets(cell));
        sets
    }

    /// The validated scenario of cell `cell`; an error names the cell and the key.
    pub(crate) fn cell(&self, grid: &Grid, base_seed: u64, cell: u32) -> Result<Scenario, Fail> {
        let sets = self.cell_sets(grid, base_seed, cell);
        self.load(sets)
            .map(|l| l.scenario)
            .map_err(|e| bad_input(format!("--grid: cell {cell} ({}): {e}", grid.describe(cell))))
    }
}

/// The metadata of the sweep's files: as every phcf file (the scenario with the sweep's `--set`s
/// but no grid key), plus the grid, the number of cells and the streams.
pub(crate) fn sweep_metadata(base: &Scenario, plan: &Plan, cells: u32) -> Metadata {
    let mut meta = metadata(base, "0/1");
    meta.shard = plan.shard.clone();
    meta.extra.insert(KEY_GRID.into(), serde_json::to_string(&plan.grid).expect("strings"));
    meta.extra.insert(KEY_CELLS.into(), cells.to_string());
    let streams = if plan.independent { "independent" } else { "common" };
    meta.extra.insert(KEY_STREAMS.into(), streams.into());
    meta
}

/// The grid of the `--grid` texts, every key a numeric key of the scenario format.
fn parse_grid(given: &[String]) -> Result<Grid, Fail> {
    Grid::parse(given, &scenario::is_numeric_key).map_err(|e| bad_input(e.to_string()))
}

/// Set by SIGINT or SIGTERM: the sweep stops after the blocks in flight.
static CANCEL: AtomicBool = AtomicBool::new(false);

fn io(path: &Path, e: impl std::fmt::Display) -> Fail {
    Fail::Io(format!("{}: {e}", path.display()))
}

/// The output folder of a new sweep, checked before any work.
fn output_folder(out: Option<PathBuf>, name: &str, force: bool) -> Result<PathBuf, Fail> {
    let dir = out.unwrap_or_else(|| Path::new("runs").join(format!("{name}-sweep")));
    if dir.is_file() {
        return Err(bad_input(format!("--out {}: is a file, not a folder", dir.display())));
    }
    if dir.join(SWEEP_FILE).exists() && !force {
        return Err(bad_input(format!(
            "--out {}: holds a finished sweep; pass --force to replace it",
            dir.display()
        )));
    }
    if dir.join(WORK).exists() && !force {
        return Err(bad_input(format!(
            "--out {}: holds an interrupted sweep or run; continue it with `phcf sweep --resume \
             {}` or pass --force to start over",
            dir.display(),
            dir.display()
        )));
    }
    Ok(dir)
}

fn part(work: &Path, cell: u32, kind: &str) -> PathBuf {
    work.join("cells").join(format!("{cell:08}.{kind}.parquet"))
}

/// Checkpoints the cell in progress every so often.
struct Saver<'a> {
    path: PathBuf,
    cell: u32,
    every: Duration,
    last: Instant,
    error: &'a mut Option<Fail>,
}

fn checkpoint(path: &Path, cell: u32, acc: &Accumulator) -> Result<(), Fail> {
    atomic_write(path, &encode_cell_checkpoint(cell, acc)).map_err(|e| io(path, e))
}

impl Observer for Saver<'_> {
    fn folded(&mut self, acc: &Accumulator) -> Result<(), String> {
        if self.last.elapsed() >= self.every && !acc.is_complete() {
            self.last = Instant::now();
            if let Err(e) = checkpoint(&self.path, self.cell, acc) {
                let msg = e.to_string();
                *self.error = Some(e);
                return Err(msg);
            }
        }
        Ok(())
    }
}

/// The checkpoint of `cell`, if the work folder holds one for it.
fn restore(path: &Path, cell: u32) -> Result<Option<Accumulator>, Fail> {
    let Ok(bytes) = std::fs::read(path) else { return Ok(None) };
    decode_cell_checkpoint(&bytes, cell).map_err(|e| io(path, e))
}

/// `phcf sweep`: parses and validates everything, then runs (or resumes) the sweep.
pub(crate) fn sweep(args: SweepArgs) -> Result<(), Fail> {
    let threads = args.ensemble.common.threads()?;
    if !(args.checkpoint_every.is_finite() && args.checkpoint_every > 0.0) {
        return Err(bad_input(format!(
            "--checkpoint-every {}: must be a number of seconds > 0",
            args.checkpoint_every
        )));
    }
    let (plan, dir, resume) = if let Some(dir) = args.resume {
        let path = dir.join(WORK).join("sweep.json");
        let json = std::fs::read_to_string(&path).map_err(|e| {
            bad_input(format!(
                "--resume {}: no interrupted sweep to resume ({}: {e})",
                dir.display(),
                path.display()
            ))
        })?;
        let plan: Plan = serde_json::from_str(&json).map_err(|e| {
            bad_input(format!("--resume {}: sweep.json is damaged: {e}", dir.display()))
        })?;
        (plan, dir, true)
    } else {
        let path = args.scenario.expect("clap requires SCENARIO without --resume");
        let text = std::fs::read_to_string(&path)
            .map_err(|e| bad_input(format!("{}: cannot read the file: {e}", path.display())))?;
        let mut sets = args.overrides.sets;
        sets.extend(args.ensemble.sets());
        let shard = args.shard.as_deref().map_or(Ok(Shard::WHOLE), shard::parse)?;
        let plan = Plan {
            text,
            origin: path.display().to_string(),
            sets,
            unsets: args.overrides.unsets,
            grid: args.grids,
            independent: args.independent_cells,
            timeseries: args.timeseries,
            shard: shard.to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
        };
        // Everything is checked before the folder is made.
        parse_grid(&plan.grid)?;
        let loaded = plan.load(plan.sets.clone()).map_err(|e| bad_input(e.to_string()))?;
        for w in &loaded.warnings {
            eprintln!("warning: {w}");
        }
        let base = loaded.scenario;
        let dir = output_folder(args.ensemble.common.out, &base.name, args.force)?;
        (plan, dir, false)
    };
    let grid = parse_grid(&plan.grid)?;
    let base = plan.base()?;
    let cells =
        shard::parse(&plan.shard)?.cells(grid.cells()).map_err(|e| bad_input(e.to_string()))?;
    // Every cell of the grid (not only this shard's) is validated before anything runs.
    let mut total = 0;
    for c in 0..grid.cells() {
        let s = plan.cell(&grid, base.seed, c)?;
        if cells.contains(&c) {
            total += s.replicas;
        }
    }
    let work = dir.join(WORK);
    if !resume {
        if work.exists() {
            std::fs::remove_dir_all(&work).map_err(|e| io(&work, e))?;
        }
        std::fs::create_dir_all(work.join("cells")).map_err(|e| {
            bad_input(format!("--out {}: cannot create the folder: {e}", dir.display()))
        })?;
        let json = serde_json::to_string_pretty(&plan).expect("the plan serialises");
        atomic_write(&work.join("sweep.json"), json.as_bytes())
            .map_err(|e| bad_input(format!("--out {}: cannot write: {e}", dir.display())))?;
    }
    let meta = sweep_metadata(&base, &plan, grid.cells());
    let _ = ctrlc::set_handler(|| CANCEL.store(true, Ordering::SeqCst));
    let template = "{bar:40} cells {msg}  {pos}/{len} replicas  elapsed {elapsed}  ETA {eta}";
    let bar = crate::run::progress_bar(total, args.quiet, template);
    let ckpt = work.join("checkpoint.bin");
    let mut done = 0;
    for c in cells.clone() {
        let s = plan.cell(&grid, base.seed, c)?;
        bar.set_message(format!("{}/{}", c - cells.start, cells.len()));
        if part(&work, c, "sweep").exists() {
            done += s.replicas;
            bar.set_position(done);
            continue;
        }
        let ens = ensemble(&s, 0, false);
        // The theory on the sweep's threads (the same bits as on one).
        let predictions = Predictions::on_threads(&ens, threads)
            .map_err(|e| Fail::Run(format!("cell {c} ({}): {e}", grid.describe(c))))?;
        let mut acc = Accumulator::new(&ens, &predictions, 0..ens.blocks());
        if let Some(saved) = restore(&ckpt, c)? {
            if saved.blocks() != acc.blocks() || saved.timeseries().len() != acc.timeseries().len()
            {
                return Err(bad_input(format!(
                    "--resume {}: the checkpoint does not belong to this sweep",
                    dir.display()
                )));
            }
            acc = saved;
        }
        bar.set_position(done + (acc.next() * phcf_ensemble::BLOCK).min(s.replicas));
        let progress = |n: u64| bar.inc(n);
        let mut error = None;
        let mut saver = Saver {
            path: ckpt.clone(),
            cell: c,
            every: Duration::from_secs_f64(args.checkpoint_every),
            last: Instant::now(),
            error: &mut error,
        };
        let result = phcf_ensemble::run_observed(
            &ens,
            &predictions,
            threads,
            &mut acc,
            &progress,
            &CANCEL,
            &mut saver,
        );
        if let Some(e) = error {
            bar.finish_and_clear();
            return Err(e);
        }
        result.map_err(|e| Fail::Run(format!("cell {c} ({}): {e}", grid.describe(c))))?;
        if !acc.is_complete() {
            bar.finish_and_clear();
            checkpoint(&ckpt, c, &acc)?;
            return Err(Fail::Interrupted(format!(
                "interrupted in cell {c} of cells {}..{}; the finished cells and a checkpoint \
                 are in {}: continue with `phcf sweep --resume {}`",
                cells.start,
                cells.end,
                dir.display(),
                dir.display()
            )));
        }
        write_cell(&work, &grid, c, &s, &acc, &ens, &predictions, plan.timeseries)?;
        done += s.replicas;
    }
    bar.finish_and_clear();
    let out = work.join("out");
    if out.exists() {
        std::fs::remove_dir_all(&out).map_err(|e| io(&out, e))?;
    }
    std::fs::create_dir_all(&out).map_err(|e| io(&out, e))?;
    let parts = |kind: &'static str| -> Vec<PathBuf> {
        cells.clone().map(|c| part(&work, c, kind)).collect()
    };
    gather(parts("sweep").into_iter(), &out.join(SWEEP_FILE), &meta)?;
    gather(parts("cells").into_iter(), &out.join(CELLS_FILE), &meta)?;
    if plan.timeseries {
        for c in cells.clone() {
            let to = out.join(CELLS_DIR).join(c.to_string());
            std::fs::create_dir_all(&to).map_err(|e| io(&to, e))?;
            // Copied, not moved: the parts stay complete until the work folder goes, so a sweep
            // killed while publishing resumes.
            let from = part(&work, c, "timeseries");
            std::fs::copy(&from, to.join(phcf_output::schema::TIMESERIES_FILE))
                .map_err(|e| io(&from, e))?;
        }
    }
    publish(&out, &dir)?;
    std::fs::remove_dir_all(&work).map_err(|e| io(&work, e))?;
    if !args.quiet {
        report(&dir, &grid, cells)?;
    }
    Ok(())
}

/// Writes the parts of a finished cell into the work folder, each atomically, the `.sweep`
/// part (the mark of a finished cell) last.
#[allow(clippy::too_many_arguments)]
fn write_cell(
    work: &Path,
    grid: &Grid,
    c: u32,
    s: &Scenario,
    acc: &Accumulator,
    ens: &phcf_ensemble::Ensemble,
    predictions: &Predictions,
    timeseries: bool,
) -> Result<(), Fail> {
    let put = |kind: &str, t: &Table, meta: &Metadata| {
        let p = part(work, c, kind);
        write_table(&p, t, meta).map_err(|e| io(&p, e))
    };
    let none = Metadata::default();
    if timeseries {
        let t = phcf_output::timeseries_table(acc, ens.grid());
        put("timeseries", &t, &metadata(s, "0/1"))?;
    }
    put("cells", &phcf_output::cell_table(grid, c, acc, &s.grid), &none)?;
    put("sweep", &phcf_output::cell_summary_table(grid, c, acc, predictions), &none)
}

/// Streams the tables at `parts` into one file `out`, one batch per part.
pub(crate) fn gather(
    parts: impl Iterator<Item = PathBuf>,
    out: &Path,
    meta: &Metadata,
) -> Result<(), Fail> {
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

/// Moves `sweep.parquet`, `cells.parquet` and `cells/` from `from` into `dir` (each rename is
/// atomic), removing the ones of an older sweep that this one does not have.
pub(crate) fn publish(from: &Path, dir: &Path) -> Result<(), Fail> {
    for name in [SWEEP_FILE, CELLS_FILE, CELLS_DIR] {
        let (src, dst) = (from.join(name), dir.join(name));
        if dst.is_dir() {
            std::fs::remove_dir_all(&dst).map_err(|e| io(&dst, e))?;
        }
        if src.exists() {
            std::fs::rename(&src, &dst).map_err(|e| io(&dst, e))?;
        } else if dst.exists() {
            std::fs::remove_file(&dst).map_err(|e| io(&dst, e))?;
        }
    }
    Ok(())
}

/// The most cells whose lines are printed at the end (memory stays flat for big sweeps).
const REPORT_CELLS: usize = 200;

/// One line per cell on stdout: the keys, the theory's verdict and the growth rate of V.
fn report(dir: &Path, grid: &Grid, cells: Range<u32>) -> Result<(), Fail> {
    if cells.len() > REPORT_CELLS {
        println!("{} cells (see sweep.parquet)\n\nwrote {}", cells.len(), dir.display());
        return Ok(());
    }
    let path = dir.join(SWEEP_FILE);
    let (t, _) = read_table(&path).map_err(|e| io(&path, e))?;
    let (
        Some(Column::U32(cell)),
        Some(Column::Utf8(q)),
        Some(Column::F64(est)),
        Some(Column::F64(se)),
    ) = (t.column("cell"), t.column("quantity"), t.column("estimate"), t.column("std_error"))
    else {
        return Ok(());
    };
    let keys: Vec<&str> = grid.axes.iter().map(|a| a.key.as_str()).collect();
    println!(
        "{:>6}  {}  {:>8}  {:>26}",
        "cell",
        keys.join("  "),
        "stable",
        "growth rate of V ± SE"
    );
    for c in cells {
        let find = |name: &str| (0..q.len()).find(|&i| cell[i] == c && q[i] == name);
        let point: Vec<String> = grid
            .point(c)
            .iter()
            .zip(&keys)
            .map(|(x, k)| format!("{:>w$}", format_value(*x), w = k.len()))
            .collect();
        let stable = find("stable").map_or("-", |i| if est[i] == 1.0 { "yes" } else { "no" });
        let rate = find("speed_variance_growth_rate")
            .map_or("-".to_string(), |i| format!("{:.4e} ± {:.2e}", est[i], se[i]));
        println!("{c:>6}  {}  {stable:>8}  {rate:>26}", point.join("  "));
    }
    println!("\nwrote {}", dir.display());
    Ok(())
}
