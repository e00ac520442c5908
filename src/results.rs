//! The results of a run, shared by `phcf run` and `phcf merge`: the ensemble and metadata of a
//! scenario (phcf-output's) and the tables on stdout.

use phcf_core::OBSERVABLES;
use phcf_ensemble::{Accumulator, Ensemble, Predictions, summary};
use phcf_output::{explain, number};
use phcf_theory::TheoryKind;
use std::path::Path;

pub(crate) use phcf_output::{run_ensemble as ensemble, run_metadata as metadata};

/// The tables on stdout: the final-time ensemble mean ± SE of each observable, then the
/// estimates beside theory; a warning line on stderr for each |z| > 4 and for divergence.
pub(crate) fn report(acc: &Accumulator, ens: &Ensemble, predictions: &Predictions, dir: &Path) {
    let last = ens.grid().records() - 1;
    println!(
        "{} replicas, t = {}: the observables across the replicas",
        ens.replicas(),
        ens.grid().horizon()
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
            m.count()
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
    for r in summary(acc.estimators(), predictions) {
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
    if let Some(note) = predictions.note() {
        println!("note: {note}");
    }
    if !ens.noise().is_gaussian() {
        println!(
            "note: time.noise = \"{}\": collision_probability and earliest_collision_time are NaN \
             (bounded increments bias first passages beyond the weak order; README, \"The \
             noise\")",
            ens.noise().name()
        );
    }
    explain::estimators(ens, linearised).iter().for_each(|l| println!("{l}"));
    let e = acc.estimators();
    if e.diverged() > 0 {
        eprintln!(
            "warning: {} replicas diverged (non-finite state), the first at t = {}; they count \
             only up to then",
            e.diverged(),
            e.earliest_divergence()
        );
    }
    if e.collided() > 0 {
        eprintln!(
            "warning: {} replicas collided (a gap reached the log barrier's contact distance d), \
             the first at t = {}; they count only up to then",
            e.collided(),
            e.earliest_contact()
        );
    }
    println!("\nwrote {}", dir.display());
}
