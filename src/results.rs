//! The results of a run, shared by `phcf run` and `phcf merge`: the ensemble and metadata of a
//! scenario, the three result files and the tables on stdout.

use crate::explain;
use crate::fail::{Fail, bad_input};
use crate::work::Work;
use phcf_core::{Integrator, OBSERVABLES};
use phcf_ensemble::{Accumulator, Ensemble, Predictions, summary};
use phcf_output::{Metadata, number, schema};
use phcf_scenario::Scenario;
use phcf_theory::TheoryKind;
use std::path::{Path, PathBuf};

/// The folder the results go to, checked before any work: an existing result is never
/// overwritten without `--force`, and a path that is a file is refused.
pub(crate) fn output_folder(
    out: Option<PathBuf>,
    name: &str,
    force: bool,
) -> Result<PathBuf, Fail> {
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
/// Besides the five `phcf.*` keys of docs/DESIGN.md: `phcf.scheme` (the integrator, `time.scheme`)
/// and, for the exact sampler, `phcf.scheme_note` (what is exact and what is sampled only at
/// record times).
pub(crate) fn metadata(s: &Scenario, shard: &str) -> Metadata {
    let mut extra = std::collections::BTreeMap::new();
    extra.insert(KEY_SCHEME.to_string(), s.scheme.name().to_string());
    if s.scheme == Integrator::Exact {
        extra.insert(KEY_SCHEME_NOTE.to_string(), EXACT_NOTE.to_string());
    }
    Metadata {
        version: env!("CARGO_PKG_VERSION").to_string(),
        scenario: s.resolved.clone(),
        seed: s.seed,
        replicas: s.replicas,
        shard: shard.to_string(),
        extra,
    }
}

/// The metadata key of the integrator.
pub(crate) const KEY_SCHEME: &str = "phcf.scheme";
/// The metadata key of the exact sampler's note.
pub(crate) const KEY_SCHEME_NOTE: &str = "phcf.scheme_note";
/// The note of an exact run.
pub(crate) const EXACT_NOTE: &str = "exact: the continuous-time law of the linear model sampled at the \
    record times (one exact Gaussian step per record interval, no time-step bias); min_gap and \
    collisions are evaluated at the record times only, not in continuous time between them; \
    theory values are the continuous-time model's";

/// The ensemble of a scenario.
pub(crate) fn ensemble(s: &Scenario, trajectories: u64, per_replica: bool) -> Ensemble {
    Ensemble {
        model: s.model,
        grid: s.grid,
        initial_speed: s.initial_speed,
        perturbation: s.perturbation,
        collision_gap: s.collision_gap,
        seed: s.seed,
        replicas: s.replicas,
        stationary_from: s.stationary_from,
        trajectories: trajectories.min(s.replicas),
        per_replica,
        scheme: s.scheme,
    }
}

/// The tables on stdout: the final-time ensemble mean ± SE of each observable, then the
/// estimates beside theory; a warning line on stderr for each |z| > 4 and for divergence.
pub(crate) fn report(acc: &Accumulator, ens: &Ensemble, predictions: &Predictions, dir: &Path) {
    let last = ens.grid.records() - 1;
    println!(
        "{} replicas, t = {}: the observables across the replicas",
        ens.replicas,
        ens.grid.horizon()
    );
    println!(
        "  {:<16} {:>14}   {:<12} {:>10}  {:<22} {:>8}",
        "observable", "mean", "± SE", "median", "[5 %, 95 %]", "count"
    );
    for (k, name) in OBSERVABLES.iter().enumerate() {
        let m = acc.at(last, k);
        let q = acc.quantiles_at(last, k).quantiles();
        let range = format!("[{}, {}]", number(q[0], 4), number(q[4], 4));
        println!(
            "  {name:<16} {:>14} ± {:<12.3e} {:>10}  {range:<22} {:>8}",
            number(m.mean(), 6),
            m.std_error(),
            number(q[2], 4),
            m.count
        );
    }
    explain::observables().iter().for_each(|l| println!("{l}"));
    println!();
    println!(
        "{:<28} {:>14} {:>12} {:>14} {:>8}  kind",
        "quantity", "estimate", "± SE", "theory", "z"
    );
    // A linearised theory is a small-noise approximation: its z measures the nonlinearity, so
    // it does not warn row by row (one line under the table says so instead).
    let mut linearised = false;
    for r in summary(&acc.estimators, predictions) {
        linearised |= r.theory_kind == Some(TheoryKind::Linearised);
        let theory = r.theory.map_or("-".to_string(), |t| number(t, 6));
        let z = r.z.map_or("-".to_string(), |z| format!("{z:.2}"));
        let kind = r.theory_kind.map_or("-", |k| k.name());
        println!(
            "{:<28} {:>14} {:>12.3e} {:>14} {:>8}  {kind}",
            r.quantity,
            number(r.estimate, 6),
            r.std_error,
            theory,
            z
        );
        let exact_kind = r.theory_kind != Some(TheoryKind::Linearised);
        if let Some(z) = r.z.filter(|z| z.abs() > 4.0 && exact_kind) {
            eprintln!("warning: {} is {z:.1} standard errors from theory", r.quantity);
        }
    }
    if let Some(note) = &predictions.note {
        println!("note: {note}");
    }
    explain::estimators(ens, linearised).iter().for_each(|l| println!("{l}"));
    let e = &acc.estimators;
    if e.diverged > 0 {
        eprintln!(
            "warning: {} replicas diverged (non-finite state), the first at t = {}; they count \
             only up to then",
            e.diverged, e.earliest_divergence
        );
    }
    if e.collided > 0 {
        eprintln!(
            "warning: {} replicas collided (a gap reached the log barrier's contact distance d), \
             the first at t = {}; they count only up to then",
            e.collided, e.earliest_contact
        );
    }
    println!("\nwrote {}", dir.display());
}
