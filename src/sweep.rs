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
use crate::results::ensemble;
use crate::shard::{self, Shard};
use phcf_ensemble::studies::grid::{Grid, format_value};
use phcf_ensemble::{Accumulator, Predictions};
use phcf_output::sweep::{Plan, SweepWork, cell_lines};
use phcf_output::work::{Job, Saver, output_folder};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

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

/// Set by SIGINT or SIGTERM: the sweep stops after the blocks in flight.
static CANCEL: AtomicBool = AtomicBool::new(false);

/// `phcf sweep`: parses and validates everything, then runs (or resumes) the sweep.
pub(crate) fn sweep(args: SweepArgs) -> Result<(), Fail> {
    let threads = args.ensemble.common.threads()?;
    let every = crate::args::checkpoint_every(args.checkpoint_every)?;
    let (plan, dir, resume) = if let Some(dir) = args.resume {
        let plan = SweepWork::of(&dir).load()?;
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
        plan.grid()?;
        let loaded = plan.load(plan.sets.clone()).map_err(|e| bad_input(e.to_string()))?;
        for w in &loaded.warnings {
            eprintln!("warning: {w}");
        }
        let base = loaded.scenario;
        let name = format!("{}-sweep", base.name);
        let dir = output_folder(args.ensemble.common.out, &name, Job::Sweep, args.force)?;
        (plan, dir, false)
    };
    let grid = plan.grid()?;
    let base = plan.base()?;
    let cells =
        shard::parse(&plan.shard)?.cells(grid.cells()).map_err(|e| bad_input(e.to_string()))?;
    // Every cell of the grid (not only this shard's) is validated before anything runs.
    let total = plan.replicas(&grid, base.seed, cells.clone())?;
    let work = SweepWork::of(&dir);
    if !resume {
        work.create(&plan)?;
    }
    let meta = plan.metadata(&base, grid.cells());
    let _ = ctrlc::set_handler(|| CANCEL.store(true, Ordering::SeqCst));
    let template = "{bar:40} cells {msg}  {pos}/{len} replicas  elapsed {elapsed}  ETA {eta}";
    let bar = crate::run::progress_bar(total, args.quiet, template);
    let ckpt = work.checkpoint_path();
    let mut done = 0;
    for c in cells.clone() {
        let s = plan.cell(&grid, base.seed, c)?;
        bar.set_message(format!("{}/{}", c - cells.start, cells.len()));
        if work.is_done(c) {
            done += s.replicas;
            bar.set_position(done);
            continue;
        }
        let ens = ensemble(&s, 0, false);
        // The theory on the sweep's threads (the same bits as on one).
        let predictions = Predictions::on_threads(&ens, threads)
            .map_err(|e| Fail::Run(format!("cell {c} ({}): {e}", grid.describe(c))))?;
        let mut acc = Accumulator::new(&ens, &predictions, 0..ens.blocks());
        if let Some(saved) = work.restore(c)? {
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
        let mut saver = Saver::cell(&ckpt, c, every);
        let result = phcf_ensemble::run_observed(
            &ens,
            &predictions,
            threads,
            &mut acc,
            &progress,
            &CANCEL,
            &mut saver,
        );
        if let Some(e) = saver.take_error() {
            bar.finish_and_clear();
            return Err(e.into());
        }
        result.map_err(|e| Fail::Run(format!("cell {c} ({}): {e}", grid.describe(c))))?;
        if !acc.is_complete() {
            bar.finish_and_clear();
            saver.checkpoint(&acc)?;
            return Err(Fail::Interrupted(format!(
                "interrupted in cell {c} of cells {}..{}; the finished cells and a checkpoint \
                 are in {}: continue with `phcf sweep --resume {}`",
                cells.start,
                cells.end,
                dir.display(),
                dir.display()
            )));
        }
        work.write_cell(&grid, c, &s, &acc, &ens, &predictions, plan.timeseries)?;
        done += s.replicas;
    }
    bar.finish_and_clear();
    work.finish(cells.clone(), plan.timeseries, &meta)?;
    if !args.quiet {
        report(&dir, &grid, cells)?;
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
    let Some(lines) = cell_lines(dir, grid, cells)? else { return Ok(()) };
    let keys: Vec<&str> = grid.axes.iter().map(|a| a.key.as_str()).collect();
    println!(
        "{:>6}  {}  {:>8}  {:>26}",
        "cell",
        keys.join("  "),
        "stable",
        "growth rate of V ± SE"
    );
    for l in lines {
        let point: Vec<String> = (l.point.iter().zip(&keys))
            .map(|(x, k)| format!("{:>w$}", format_value(*x), w = k.len()))
            .collect();
        let stable = l.stable.map_or("-", |s| if s { "yes" } else { "no" });
        let rate = l.rate.map_or("-".to_string(), |(e, se)| format!("{e:.4e} ± {se:.2e}"));
        println!("{:>6}  {}  {stable:>8}  {rate:>26}", l.cell, point.join("  "));
    }
    println!("\nwrote {}", dir.display());
    Ok(())
}
