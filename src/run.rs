//! `phcf run`: the main job.

use crate::fail::{Fail, bad_input};
use crate::results::{ensemble, metadata, report};
use crate::shard::Shard;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use phcf_ensemble::{Accumulator, Predictions};
use phcf_output::warnings;
use phcf_output::work::{self, Finished, Options, Saver, Work};
use phcf_output::{row_files, schema};
use phcf_scenario::Scenario;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// What `phcf run` was asked, after parsing.
pub(crate) struct RunArgs {
    /// The loaded scenario.
    pub(crate) scenario: Scenario,
    /// The output folder.
    pub(crate) dir: PathBuf,
    /// Worker threads.
    pub(crate) threads: usize,
    /// Keep the trajectories of replicas 0..K.
    pub(crate) trajectories: u64,
    /// Write `replicas.parquet`.
    pub(crate) per_replica: bool,
    /// The part of the run (the whole run by default).
    pub(crate) shard: Shard,
    /// Keep every block's state in `partial.bin` for `phcf merge` (with `--shard`).
    pub(crate) partial: bool,
    /// The time between checkpoints.
    pub(crate) checkpoint_every: Duration,
    /// Continue the interrupted run in `dir`.
    pub(crate) resume: bool,
    /// No progress bar, no tables.
    pub(crate) quiet: bool,
}

/// Set by SIGINT or SIGTERM: the run stops after the blocks in flight.
static CANCEL: AtomicBool = AtomicBool::new(false);

/// A progress bar of `total` on stderr in `template`, hidden with `--quiet` or when stderr is
/// not a terminal.
pub(crate) fn progress_bar(total: u64, quiet: bool, template: &str) -> ProgressBar {
    let target = if quiet || !std::io::stderr().is_terminal() {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    };
    let bar = ProgressBar::with_draw_target(Some(total), target);
    bar.set_style(ProgressStyle::with_template(template).expect("a valid template"));
    bar
}

/// Runs the scenario (or resumes it) and writes the output folder.
pub(crate) fn run(args: RunArgs) -> Result<(), Fail> {
    let s = &args.scenario;
    let ens = ensemble(s, args.trajectories, args.per_replica);
    let blocks = args.shard.blocks(ens.blocks()).map_err(|e| bad_input(e.to_string()))?;
    // The theory and the warnings on the run's threads (the same bits as on one).
    let pool = phcf_ensemble::pool(args.threads).map_err(|e| Fail::Run(e.to_string()))?;
    let (predictions, warns) = pool.install(|| {
        let p = Predictions::new(&ens);
        let w: Vec<String> =
            warnings::step_size(s).into_iter().chain(warnings::physical(s, &p)).collect();
        (p, w)
    });
    drop(pool);
    let work = Work::of(&args.dir);
    let shard = args.shard.to_string();
    let meta = metadata(s, &shard);
    // The kept trajectories stream into the work folder as the replicas run.
    let single = row_files::keeps_one(ens.trajectories(), s.replicas, blocks.clone());
    let ens = match ens.trajectories() {
        0 => ens,
        _ => ens.with_trajectory_sink(Arc::new(work.trajectory_parts(&meta, single))),
    };
    let mut acc = Accumulator::new(&ens, &predictions, blocks.clone());
    if args.resume {
        if let Some(saved) = work.restore()? {
            if saved.blocks() != blocks || saved.timeseries().len() != acc.timeseries().len() {
                return Err(bad_input(format!(
                    "--resume {}: the checkpoint does not belong to this run",
                    args.dir.display()
                )));
            }
            acc = saved;
        }
    } else {
        work.create(&s.resolved, &Options::of(&ens, &args.shard, args.partial))?;
    }
    for w in warns {
        eprintln!("warning: {w}");
    }
    let _ = ctrlc::set_handler(|| CANCEL.store(true, Ordering::SeqCst));
    let done = (acc.next() - blocks.start) * phcf_ensemble::BLOCK;
    let total = ens.block_replicas(blocks.end.max(1) - 1).end.min(s.replicas)
        - ens.block_replicas(blocks.start).start;
    let template = "{bar:40} {pos}/{len} replicas  {per_sec}  elapsed {elapsed}  ETA {eta}";
    let bar = progress_bar(total, args.quiet, template);
    bar.set_position(done.min(total));
    bar.reset_eta();
    let progress = |n: u64| bar.inc(n);
    let mut saver = Saver::run(&work, args.partial, args.checkpoint_every);
    let result = phcf_ensemble::run_observed(
        &ens,
        &predictions,
        args.threads,
        &mut acc,
        &progress,
        &CANCEL,
        &mut saver,
    );
    bar.finish_and_clear();
    if let Some(e) = saver.take_error() {
        return Err(e.into());
    }
    result.map_err(|e| Fail::Run(e.to_string()))?;
    if !acc.is_complete() {
        work.checkpoint(&acc)?;
        return Err(Fail::Interrupted(format!(
            "interrupted after {} of {} replicas; the checkpoint is in {}: continue with \
             `phcf run --resume {}`",
            (acc.next() - blocks.start) * phcf_ensemble::BLOCK,
            total,
            args.dir.display(),
            args.dir.display()
        )));
    }
    let out = work.out()?;
    if ens.trajectories() > 0 {
        let f = out.join(schema::TRAJECTORIES_FILE);
        work.gather_rows("traj", &f, schema::TRAJECTORIES, &meta, single)?;
    }
    if ens.per_replica() {
        let f = out.join(schema::REPLICAS_FILE);
        work.gather_rows("reps", &f, schema::REPLICAS, &meta, false)?;
    }
    if args.partial {
        work.gather_blocks(&out.join(work::PARTIAL_FILE))?;
        let options = Options::of(&ens, &args.shard, true);
        Finished { scenario: s.resolved.clone(), options }.write(&out)?;
    }
    phcf_output::write_results(&acc, ens.grid(), &predictions, &out, &meta)?;
    work.publish()?;
    if !args.quiet {
        report(&acc, &ens, &predictions, &args.dir);
    }
    Ok(())
}
