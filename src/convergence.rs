//! `phcf convergence`: the weak error of the scenario's integrator (`time.scheme`: the paper's
//! by default, or `baoab`) and its order, the study of `phcf_ensemble::studies::convergence`
//! (what is estimated and how the orders are fitted is documented there).
//!
//! Step i (0-based, in the order given) uses the seed S + i, so the estimates of different
//! steps are independent, as the weighted fit assumes.
//!
//! The table is printed and written to `convergence.parquet` in `--out` (default
//! `runs/<name>-convergence`, so that a later `phcf run` into `runs/<name>` does not remove
//! it), replaced atomically. Columns: `quantity, dt, steps, replicas, seed, count, estimate,
//! std_error, scheme, continuous, error, bias, z` with z = (estimate − scheme)/SE (≈ N(0, 1)
//! when the simulation is right). The file carries the run metadata (`phcf.scenario` is the
//! resolved scenario before `--dt` and `--time`) plus `phcf.convergence.time`,
//! `phcf.convergence.dt` and, per quantity q, `phcf.convergence.<q>.order_scheme`,
//! `.order_scheme_se`, `.order_mc`, `.order_mc_se` and `.order_scheme_weighted`.

use crate::fail::{Fail, bad_input};
use phcf_ensemble::studies::convergence::{
    Fit, MIN_ERROR_SE, Progress, Row, Study, check, exact_orders, metadata, study, versus_exact,
};
use phcf_output::work::study_folder;
use phcf_output::{Metadata, convergence_table, run_metadata, write_table};
use phcf_scenario::Scenario;
use std::io::IsTerminal;

/// The name of the output file.
const CONVERGENCE_FILE: &str = "convergence.parquet";

/// The arguments of `phcf convergence`.
#[derive(clap::Args)]
#[command(
    mut_arg("replicas", |a| a.help("Override `ensemble.replicas` (at least 2)")),
    mut_arg("seed", |a| a.help("Override `ensemble.seed` (step i uses seed + i)")),
    mut_arg("out", |a| a.help("The output folder (default `runs/<name>-convergence`)")),
    // Help lists --time after --seed (the flattened flags take 3..=6; ties go by name).
    mut_arg("time", |a| a.display_order(4))
)]
pub(crate) struct ConvergenceArgs {
    #[command(flatten)]
    scenario: crate::scenario_args::ScenarioArgs,
    /// The steps δt, comma-separated (at least two, distinct, each dividing --time).
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.05,0.025,0.0125")]
    dt: Vec<f64>,
    #[command(flatten)]
    ensemble: crate::args::EnsembleArgs,
    /// The time T of the estimates (default: the scenario's horizon).
    #[arg(long)]
    time: Option<f64>,
    /// The reference of the weak error: `closed-form` (phcf-theory's continuous-time moments,
    /// always shown) or `exact` (also an ensemble of the exact sampler, `time.scheme =
    /// "exact"`, at T, and each step's difference to it beside the closed-form error).
    #[arg(long, default_value = "closed-form", value_parser = ["closed-form", "exact"])]
    reference: String,
}

fn print(s: &Scenario, t: f64, rows: &[Row], fits: &[Fit], path: &std::path::Path) {
    println!(
        "{}: weak error at T = {t}, {} replicas per step, seeds {}..",
        s.name, s.replicas, s.seed
    );
    println!(
        "{:<20} {:>8} {:>28} {:>14} {:>14} {:>24} {:>7}",
        "quantity", "dt", "estimate ± SE", "scheme", "continuous", "error ± SE", "z"
    );
    for r in rows {
        let mark = if r.is_noise() { "*" } else { " " };
        println!(
            "{:<20} {:>8} {:>14.6e} ± {:<11.3e} {:>14.6e} {:>14.6e} {:>11.3e} ± {:<9.2e}{mark} {:>6.2}",
            r.quantity,
            r.dt,
            r.estimate,
            r.std_error,
            r.scheme,
            r.continuous,
            r.error(),
            r.std_error,
            r.z()
        );
    }
    println!("\nweak order p of |error| ≈ C δt^p (log-log least squares):");
    for f in fits {
        let scheme = if f.scheme.points == 0 {
            "exact for this quantity (no bias)".to_string()
        } else {
            format!("p = {:.4} ± {:.4}", f.scheme.order, f.scheme.std_error)
        };
        let mc = if f.mc.points < 2 {
            format!("none ({} steps with |error| ≥ {MIN_ERROR_SE} SE)", f.mc.points)
        } else {
            format!(
                "p = {:.4} ± {:.4} ({} steps; the same weighted fit to the exact biases: {:.4})",
                f.mc.order, f.mc.std_error, f.mc.points, f.scheme_weighted
            )
        };
        println!("  {:<20} scheme (exact values, no Monte-Carlo noise): {scheme}", f.quantity);
        println!("  {:<20} Monte Carlo (estimates, SE of the slope):     {mc}", "");
    }
    if rows.iter().any(Row::is_noise) {
        println!(
            "  * |error| < {MIN_ERROR_SE} SE: noise-dominated, left out of the Monte-Carlo fit"
        );
    }
    println!("\nwrote {}", path.display());
}

/// Measures the weak error at every step, prints the table and the fitted orders, and writes
/// `convergence.parquet`.
pub(crate) fn convergence(args: ConvergenceArgs) -> Result<(), Fail> {
    let s = args.scenario.load(&args.ensemble.sets())?;
    let threads = args.ensemble.common.threads()?;
    let t = args.time.unwrap_or(s.grid.horizon());
    if s.fleet.as_ref().is_some_and(|f| !f.is_homogeneous()) {
        return Err(bad_input(
            "fleet: phcf convergence compares with the circulant theory of one control and one \
             σ; a mixed [[fleet]] is not supported yet",
        ));
    }
    let base = crate::results::ensemble(&s, 0, false);
    check(&base, t, &args.dt).map_err(|e| bad_input(e.to_string()))?;
    let name = format!("{}-convergence", s.name);
    let dir = study_folder(args.ensemble.common.out.clone(), &name, false)?;
    let tty = std::io::stderr().is_terminal();
    let mut progress = |p: Progress| match p {
        Progress::Step(dt) if tty => {
            eprintln!("δt = {dt}: {} replicas × {} steps …", s.replicas, (t / dt).round());
        }
        Progress::Measured(dt, pair) if pair[0].count < s.replicas => eprintln!(
            "warning: δt = {dt}: {} of {} replicas diverged before T = {t}; the estimates use \
             the others",
            s.replicas - pair[0].count,
            s.replicas
        ),
        Progress::Exact if tty => {
            eprintln!("exact sampler: {} replicas, one exact step to T = {t} …", s.replicas);
        }
        _ => {}
    };
    let exact = args.reference == "exact";
    let Study { rows, fits, exact: reference } =
        study(&base, t, &args.dt, threads, exact, &mut progress)
            .map_err(|e| Fail::Run(e.to_string()))?;
    let extra = metadata(&rows, &fits, reference.as_ref(), &args.reference, t, &args.dt);
    let meta = Metadata { extra, ..run_metadata(&s, "0/1") };
    std::fs::create_dir_all(&dir)
        .map_err(|e| bad_input(format!("--out {}: cannot create it: {e}", dir.display())))?;
    let path = dir.join(CONVERGENCE_FILE);
    write_table(&path, &convergence_table(&rows), &meta).map_err(|e| Fail::Io(e.to_string()))?;
    print(&s, t, &rows, &fits, &path);
    if let Some(x) = &reference {
        print_exact(&rows, x);
    }
    Ok(())
}

fn print_exact(rows: &[Row], exact: &[Row; 2]) {
    println!(
        "
reference: the exact sampler (time.scheme = \"exact\", seed {}):",
        exact[0].seed
    );
    println!(
        "{:<20} {:>8} {:>28} {:>24} {:>24}",
        "quantity", "dt", "exact sampler ± SE", "estimate − exact ± SE", "closed-form error"
    );
    for x in exact {
        for r in rows.iter().filter(|r| r.quantity == x.quantity) {
            let (d, se) = versus_exact(r, x);
            let mark = if d.abs() < MIN_ERROR_SE * se { "*" } else { " " };
            println!(
                "{:<20} {:>8} {:>14.6e} ± {:<11.3e} {:>11.3e} ± {:<9.2e}{mark} {:>11.3e} ± {:<9.2e}",
                r.quantity,
                r.dt,
                x.estimate,
                x.std_error,
                d,
                se,
                r.error(),
                r.std_error
            );
        }
        println!(
            "{:<20} {:>8} closed form (continuous time) {:.6e}: exact sampler z = {:.2}",
            "",
            "",
            x.continuous,
            (x.estimate - x.continuous) / x.std_error
        );
    }
    for (x, o) in exact.iter().zip(exact_orders(rows, exact)) {
        let order = if o.points < 2 {
            format!("none ({} steps with |difference| ≥ {MIN_ERROR_SE} SE)", o.points)
        } else {
            format!("p = {:.4} ± {:.4} ({} steps)", o.order, o.std_error, o.points)
        };
        println!("  {:<20} order of |estimate − exact sampler|: {order}", x.quantity);
    }
}
