//! `phcf run`: the main job.

use crate::fail::{Fail, bad_input};
use crate::scenario::Scenario;
use crate::tables;
use crate::warnings;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use phcf_core::OBSERVABLES;
use phcf_ensemble::{Accumulator, BlockRows, Ensemble, Hooks, Predictions, summary};
use phcf_output::{Metadata, TableWriter, schema, write_table};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// What `phcf run` was asked, after parsing.
pub struct RunArgs {
    /// The loaded scenario.
    pub scenario: Scenario,
    /// The output folder (`runs/<name>` by default).
    pub out: Option<PathBuf>,
    /// Worker threads.
    pub threads: usize,
    /// Keep the trajectories of replicas 0..K.
    pub trajectories: u64,
    /// Write `replicas.parquet`.
    pub per_replica: bool,
    /// No progress bar, no tables.
    pub quiet: bool,
    /// Replace an existing result.
    pub force: bool,
}

/// The folder the results go to, checked before any work: an existing result is never
/// overwritten without `--force`, and a path that is a file is refused.
pub fn output_folder(out: Option<PathBuf>, name: &str, force: bool) -> Result<PathBuf, Fail> {
    let dir = out.unwrap_or_else(|| Path::new("runs").join(name));
    if dir.is_file() {
        return Err(bad_input(format!("--out {}: is a file, not a folder", dir.display())));
    }
    if dir.join(schema::TIMESERIES_FILE).exists() && !force {
        return Err(bad_input(format!(
            "--out {}: holds a finished result; pass --force to replace it",
            dir.display()
        )));
    }
    Ok(dir)
}

/// A sibling folder of `dir` to write into before the results are moved in place.
fn staging(dir: &Path, tag: &str) -> Result<PathBuf, Fail> {
    let parent = dir.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| {
        bad_input(format!("--out {}: cannot create {}: {e}", dir.display(), parent.display()))
    })?;
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or("run".into());
    let stage = parent.join(format!(".{name}.{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&stage);
    std::fs::create_dir(&stage).map_err(|e| {
        bad_input(format!("--out {}: cannot write in {}: {e}", dir.display(), parent.display()))
    })?;
    Ok(stage)
}

/// Moves the staged results into `dir`: files of an older result in `dir` that this run did
/// not write are removed with it, so the folder never mixes two runs.
fn publish(stage: &Path, dir: &Path) -> Result<(), Fail> {
    if dir.exists() {
        let old = staging(dir, "old")?;
        std::fs::remove_dir(&old).map_err(|e| Fail::Io(e.to_string()))?;
        std::fs::rename(dir, &old).map_err(|e| Fail::Io(format!("{}: {e}", dir.display())))?;
        std::fs::rename(stage, dir).map_err(|e| Fail::Io(format!("{}: {e}", dir.display())))?;
        let _ = std::fs::remove_dir_all(&old);
    } else {
        std::fs::rename(stage, dir).map_err(|e| Fail::Io(format!("{}: {e}", dir.display())))?;
    }
    Ok(())
}

/// The metadata of every file of a run.
pub fn metadata(s: &Scenario, shard: &str) -> Metadata {
    Metadata {
        version: env!("CARGO_PKG_VERSION").to_string(),
        scenario: s.resolved.clone(),
        seed: s.seed,
        replicas: s.replicas,
        shard: shard.to_string(),
        ..Metadata::default()
    }
}

/// The ensemble of a scenario.
pub fn ensemble(s: &Scenario, trajectories: u64, per_replica: bool) -> Ensemble {
    Ensemble {
        model: s.model,
        grid: s.grid,
        initial_speed: s.initial_speed,
        seed: s.seed,
        replicas: s.replicas,
        stationary_from: s.stationary_from,
        trajectories,
        per_replica,
    }
}

fn progress_bar(replicas: u64, quiet: bool) -> ProgressBar {
    let target = if quiet || !std::io::stderr().is_terminal() {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    };
    let bar = ProgressBar::with_draw_target(Some(replicas), target);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} replicas  {per_sec}  elapsed {elapsed}  ETA {eta}",
        )
        .expect("a valid template"),
    );
    bar
}

/// Runs the scenario and writes the output folder.
pub fn run(args: RunArgs) -> Result<(), Fail> {
    let s = &args.scenario;
    let dir = output_folder(args.out.clone(), &s.name, args.force)?;
    let ens = ensemble(s, args.trajectories.min(s.replicas), args.per_replica);
    let predictions = Predictions::new(&ens);
    for w in warnings::physical(s, &predictions) {
        eprintln!("warning: {w}");
    }
    let stage = staging(&dir, "staging")?;
    let result = run_into(&args, &ens, &predictions, &stage);
    match result {
        Ok(acc) => {
            publish(&stage, &dir)?;
            if !args.quiet {
                report(&acc, &ens, &predictions, &dir);
            }
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&stage);
            Err(e)
        }
    }
}

fn run_into(
    args: &RunArgs,
    ens: &Ensemble,
    predictions: &Predictions,
    stage: &Path,
) -> Result<Accumulator, Fail> {
    let s = &args.scenario;
    let meta = metadata(s, "0/1");
    let out = |e: phcf_output::OutputError| Fail::Io(e.to_string());
    let mut traj = (ens.trajectories > 0)
        .then(|| {
            TableWriter::create(&stage.join(schema::TRAJECTORIES_FILE), schema::TRAJECTORIES, &meta)
        })
        .transpose()
        .map_err(out)?;
    let mut reps = ens
        .per_replica
        .then(|| TableWriter::create(&stage.join(schema::REPLICAS_FILE), schema::REPLICAS, &meta))
        .transpose()
        .map_err(out)?;
    let mut sink = |rows: &BlockRows| -> Result<(), String> {
        if let Some(w) = traj.as_mut().filter(|_| !rows.trajectories.is_empty()) {
            w.write_batch(&tables::trajectories(rows)).map_err(|e| e.to_string())?;
        }
        if let Some(w) = reps.as_mut().filter(|_| !rows.replicas.is_empty()) {
            w.write_batch(&tables::replicas(rows)).map_err(|e| e.to_string())?;
        }
        Ok(())
    };
    let bar = progress_bar(s.replicas, args.quiet);
    let progress = |n: u64| bar.inc(n);
    let cancel = AtomicBool::new(false);
    let mut acc = Accumulator::new(ens, predictions, 0..ens.blocks());
    let hooks = Hooks { progress: &progress, cancel: &cancel, rows: &mut sink };
    phcf_ensemble::run(ens, predictions, args.threads, &mut acc, hooks)
        .map_err(|e| Fail::Run(e.to_string()))?;
    bar.finish_and_clear();
    if let Some(w) = traj {
        w.finish().map_err(out)?;
    }
    if let Some(w) = reps {
        w.finish().map_err(out)?;
    }
    write_results(&acc, ens, predictions, stage, &meta)?;
    Ok(acc)
}

/// Writes `timeseries.parquet`, `summary.parquet` and `histograms.parquet` into `dir`.
pub fn write_results(
    acc: &Accumulator,
    ens: &Ensemble,
    predictions: &Predictions,
    dir: &Path,
    meta: &Metadata,
) -> Result<(), Fail> {
    let out = |e: phcf_output::OutputError| Fail::Io(e.to_string());
    let rows = summary(&acc.estimators, predictions);
    write_table(&dir.join(schema::TIMESERIES_FILE), &tables::timeseries(acc, &ens.grid), meta)
        .map_err(out)?;
    write_table(&dir.join(schema::SUMMARY_FILE), &tables::summary(&rows), meta).map_err(out)?;
    write_table(&dir.join(schema::HISTOGRAMS_FILE), &tables::histograms(acc), meta).map_err(out)?;
    Ok(())
}

/// The tables on stdout: the final-time ensemble mean ± SE of each observable, then the
/// estimates beside theory; a warning line on stderr for each |z| > 4 and for divergence.
pub fn report(acc: &Accumulator, ens: &Ensemble, predictions: &Predictions, dir: &Path) {
    let last = ens.grid.records() - 1;
    println!(
        "{} replicas, t = {}: ensemble mean ± standard error",
        ens.replicas,
        ens.grid.horizon()
    );
    for (k, name) in OBSERVABLES.iter().enumerate() {
        let m = acc.at(last, k);
        println!("  {name:<16} {:>14.6} ± {:<12.3e} (count {})", m.mean(), m.std_error(), m.count);
    }
    println!();
    println!("{:<28} {:>14} {:>12} {:>14} {:>8}", "quantity", "estimate", "± SE", "theory", "z");
    for r in summary(&acc.estimators, predictions) {
        let theory = r.theory.map_or("-".to_string(), |t| format!("{t:.6}"));
        let z = r.z.map_or("-".to_string(), |z| format!("{z:.2}"));
        println!(
            "{:<28} {:>14.6} {:>12.3e} {:>14} {:>8}",
            r.quantity, r.estimate, r.std_error, theory, z
        );
        if let Some(z) = r.z.filter(|z| z.abs() > 4.0) {
            eprintln!("warning: {} is {z:.1} standard errors from theory", r.quantity);
        }
    }
    let e = &acc.estimators;
    if e.diverged > 0 {
        eprintln!(
            "warning: {} replicas diverged (non-finite state), the first at t = {}; they count \
             only up to then",
            e.diverged, e.earliest_divergence
        );
    }
    println!("\nwrote {}", dir.display());
}
