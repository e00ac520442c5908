//! The results of a run, shared by `phcf run` and `phcf merge`: the ensemble and metadata of a
//! scenario, the three result files and the tables on stdout.

use crate::fail::{Fail, bad_input};
use crate::tables;
use crate::work::Work;
use phcf_core::OBSERVABLES;
use phcf_ensemble::{Accumulator, Ensemble, Predictions, summary};
use phcf_output::{Metadata, schema, write_table};
use phcf_scenario::Scenario;
use std::path::{Path, PathBuf};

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
    if Work::of(&dir).exists() && !force {
        return Err(bad_input(format!(
            "--out {}: holds an interrupted run; continue it with `phcf run --resume {}` or \
             pass --force to start over",
            dir.display(),
            dir.display()
        )));
    }
    Ok(dir)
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
        scheme: s.scheme,
        initial_speed: s.initial_speed,
        seed: s.seed,
        replicas: s.replicas,
        stationary_from: s.stationary_from,
        trajectories: trajectories.min(s.replicas),
        per_replica,
    }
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
