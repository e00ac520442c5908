//! `phcf mlmc`: multilevel Monte Carlo of E\[P(X_T)\] (Giles' adaptive algorithm on coupled
//! counter-based streams, `phcf_ensemble::mlmc`), and with `--test` Giles' `mlmc_test` report.
//!
//! Writes `mlmc.parquet` (one row per ε and level: `epsilon, level, dt, samples, mean_diff,
//! var_diff, mean_fine, var_fine, kurtosis, check, cost`; with `--test` also the rows of the
//! convergence test, whose `epsilon` is null) and `summary.parquet` (one row per ε:
//! `quantity, epsilon, estimate, std_error, theory, z, theory_kind, bias, levels, dt_finest,
//! mlmc_cost, std_cost, saving, alpha, beta, gamma`) into `--out` (default
//! `runs/<name>-mlmc`), each replaced atomically, with the run metadata plus `phcf.mlmc.*`.
//! `cost` is in vehicle-steps per sample, `mlmc_cost` and `std_cost` in vehicle-steps.

use crate::Format;
use crate::fail::{Fail, bad_input};
use crate::results::metadata;
use phcf_ensemble::mlmc::{self, Estimate, Options, Problem, Quantity, TestReport};
use phcf_output::work::study_folder;
use phcf_output::{
    MLMC_FILE, MlmcLevel, MlmcSummary, mlmc_levels, mlmc_metadata, mlmc_rows, mlmc_summary_table,
    mlmc_table, write_table,
};
use phcf_scenario::Scenario;
use serde_json::json;
use std::path::PathBuf;

/// The name of the per-ε file.
const SUMMARY_FILE: &str = "summary.parquet";

/// θ, the share of ε² given to the bias (Giles' default).
const THETA: f64 = 0.5;

/// The arguments of `phcf mlmc`.
#[derive(clap::Args)]
#[command(
    mut_arg("out", |a| a.help("The output folder (default `runs/<name>-mlmc`)")),
    // Help lists --threads before --out, after --seed (ties go by name).
    mut_arg("threads", |a| a.display_order(4))
)]
pub(crate) struct MlmcArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// The quantity P: an observable (mean_speed, speed_variance, gap_variance, min_gap,
    /// vehicle_speed, energy) at T, or its square (e.g. mean_speed^2).
    #[arg(long)]
    quantity: String,
    /// The time T (default: the scenario's horizon); a multiple of time.record_every.
    #[arg(long)]
    time: Option<f64>,
    /// The RMSE targets ε, comma-separated (each > 0).
    #[arg(long, value_delimiter = ',', required = true, allow_negative_numbers = true)]
    epsilon: Vec<f64>,
    /// The step δt_0 of level 0 (default: the largest record_every/m that is stable).
    #[arg(long)]
    dt0: Option<f64>,
    #[command(flatten)]
    common: crate::args::CommonArgs,
    /// `--set table.key=value` and `--unset table.key` (README "Overrides").
    #[command(flatten)]
    overrides: crate::scenario_args::OverrideArgs,
    /// Output format on stdout.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    format: Format,
    /// Print Giles' mlmc_test report: a convergence test on levels 0..=L, then each ε.
    #[arg(long)]
    test: bool,
    /// The finest level L of the convergence test (with --test).
    #[arg(long, default_value_t = 5, requires = "test")]
    levels: u32,
    /// The samples per level of the convergence test (with --test).
    #[arg(long, default_value_t = 2000, requires = "test")]
    samples: u64,
    /// N_0, the initial samples of each new level of the adaptive algorithm (>= 2).
    #[arg(long, default_value_t = 200)]
    initial_samples: u64,
    /// The finest level the adaptive algorithm may add (2 to 20).
    #[arg(long, default_value_t = 10)]
    max_level: u32,
}

/// What was validated before any work.
struct Plan {
    scenario: Scenario,
    problem: Problem,
    dt0_source: &'static str,
    p0: f64,
    opts: Options,
    threads: usize,
    dir: PathBuf,
}

fn plan(args: &MlmcArgs) -> Result<Plan, Fail> {
    let threads = args.common.threads()?;
    let seed: Vec<String> = args.common.seed_set().into_iter().collect();
    let s = args.overrides.load(&args.scenario, &seed)?;
    let quantity = Quantity::parse(&args.quantity).map_err(|e| bad_input(e.to_string()))?;
    if let Some(e) = args.epsilon.iter().find(|e| !(e.is_finite() && **e > 0.0)) {
        return Err(bad_input(format!("--epsilon {e}: every ε must be finite and > 0")));
    }
    if s.fleet.as_ref().is_some_and(|f| !f.is_homogeneous()) {
        return Err(bad_input(
            "fleet: phcf mlmc runs a homogeneous ring only (its levels step one control and one \
             σ); a mixed [[fleet]] is not supported yet",
        ));
    }
    let h = s.grid.dt() * s.grid.record_every() as f64;
    let (t, dt0, dt0_source) =
        mlmc::time_and_dt0(&s.model, h, s.grid.horizon(), args.time, args.dt0)
            .map_err(|e| bad_input(e.to_string()))?;
    let p0 = s.initial_speed.unwrap_or(s.model.uniform_speed());
    let initial =
        crate::results::ensemble(&s, 0, false).start().map_err(|e| bad_input(e.to_string()))?;
    // Under a discrete time.noise the coarse paths take the coupled increments of
    // phcf_core::coarse (exactly the fine law), so the levels telescope (issue 26).
    let problem = Problem::new(s.model, initial, t, dt0, s.seed, quantity)
        .map_err(|e| bad_input(e.to_string()))?
        .with_noise(s.noise);
    let opts = Options {
        initial_samples: args.initial_samples,
        max_level: args.max_level,
        ..Options::default()
    };
    opts.validate().map_err(|e| bad_input(e.to_string()))?;
    if args.test {
        if args.samples < 2 {
            return Err(bad_input(format!("--samples {}: must be >= 2", args.samples)));
        }
        if !(1..=mlmc::MAX_LEVEL).contains(&args.levels) {
            return Err(bad_input(format!(
                "--levels {}: must be from 1 to {}",
                args.levels,
                mlmc::MAX_LEVEL
            )));
        }
    }
    let dir = study_folder(args.common.out.clone(), &format!("{}-mlmc", s.name), true)?;
    Ok(Plan { scenario: s, problem, dt0_source, p0, opts, threads, dir })
}

fn print_levels(rows: &[&MlmcLevel]) {
    println!(
        " {:>2} {:>12} {:>12} {:>11} {:>11} {:>9} {:>7} {:>10} {:>11}",
        "l", "ave(Pf-Pc)", "ave(Pf)", "var(Pf-Pc)", "var(Pf)", "kurtosis", "check", "cost", "N"
    );
    println!("{}", "-".repeat(95));
    for r in rows {
        let s = &r.sums;
        println!(
            " {:>2} {:>12.4e} {:>12.4e} {:>11.3e} {:>11.3e} {:>9.2} {:>7.2} {:>10.3e} {:>11}",
            r.level,
            s.mean_diff(),
            s.mean_fine(),
            s.var_diff(),
            s.var_fine(),
            s.kurtosis(),
            r.check,
            s.cost_per_sample(),
            s.samples
        );
    }
}

/// Runs `phcf mlmc`.
pub(crate) fn mlmc(args: MlmcArgs) -> Result<(), Fail> {
    let Plan { scenario: s, problem: p, dt0_source, p0, opts, threads, dir } = plan(&args)?;
    let t = p.horizon();
    eprintln!(
        "phcf mlmc: δt_0 = {} ({}{}), T = {t}, {} steps on level 0, seed {}",
        p.dt(0),
        dt0_source,
        if dt0_source == "default" {
            ": the largest time.record_every/m dividing T that is stable by phcf-theory"
        } else {
            ""
        },
        p.steps(0),
        s.seed
    );
    if !p.noise().is_gaussian() {
        eprintln!(
            "note: time.noise = \"{}\": the coarse paths take coupled increments of the fine law, \
             so the levels telescope, but the paths do not converge as δt → 0 (β = 0): MLMC \
             costs more than plain Monte Carlo here (README, \"MLMC\")",
            p.noise().name()
        );
    }
    let run =
        |e: &[f64]| -> Result<(Option<TestReport>, Vec<Estimate>), phcf_ensemble::EnsembleError> {
            if args.test {
                let r = mlmc::mlmc_test(&p, args.samples, args.levels, e, &opts)?;
                let est = r.complexity.iter().map(|c| c.estimate.clone()).collect();
                Ok((Some(r), est))
            } else {
                let est =
                    e.iter().map(|&eps| mlmc::mlmc(&p, eps, &opts)).collect::<Result<_, _>>()?;
                Ok((None, est))
            }
        };
    let (test, estimates) = mlmc::with_threads(threads, || run(&args.epsilon))
        .and_then(|r| r)
        .map_err(|e| Fail::Run(e.to_string()))?;
    let theory = p.quantity().theory(p.model(), t, p0).filter(|_| s.perturbation.is_none());
    let (levels, summary) = mlmc_rows(&p, test.as_ref(), &estimates, theory, THETA);
    let mut meta = metadata(&s, "0/1");
    mlmc_metadata(&mut meta, &p, dt0_source, THETA, &opts, &estimates, test.as_ref());
    std::fs::create_dir_all(&dir).map_err(|e| Fail::Io(format!("{}: {e}", dir.display())))?;
    let io = |e: phcf_output::OutputError| Fail::Io(e.to_string());
    write_table(&dir.join(MLMC_FILE), &mlmc_table(&levels), &meta).map_err(io)?;
    write_table(&dir.join(SUMMARY_FILE), &mlmc_summary_table(&p, &summary), &meta).map_err(io)?;
    let warn = test.as_ref().map(TestReport::warnings).unwrap_or_default();
    match args.format {
        Format::Json => {
            let v = json!({
                "scenario": s.name,
                "quantity": p.quantity().name(),
                "time": t,
                "dt0": p.dt(0),
                "dt0_source": dt0_source,
                "seed": s.seed,
                "theta": THETA,
                "cost_unit": "vehicle-steps",
                "test": test.as_ref().map(|r| json!({
                    "samples": r.samples, "alpha": r.alpha, "beta": r.beta, "gamma": r.gamma,
                    "warnings": warn,
                })),
                "levels": levels.iter().map(MlmcLevel::json).collect::<Vec<_>>(),
                "summary": summary.iter().map(|r| r.json(&p)).collect::<Vec<_>>(),
                "out": dir.display().to_string(),
            });
            println!("{}", serde_json::to_string_pretty(&v).expect("json"));
        }
        Format::Table => print_report(&s, &p, test.as_ref(), &levels, &summary, &warn),
    }
    for e in &estimates {
        if e.reached_max_level {
            eprintln!(
                "warning: ε = {}: failed to achieve weak convergence by level {} (--max-level)",
                e.epsilon,
                e.finest()
            );
        }
    }
    if matches!(args.format, Format::Table) {
        println!("\nwrote {}", dir.display());
    }
    Ok(())
}

fn print_report(
    s: &Scenario,
    p: &Problem,
    test: Option<&TestReport>,
    levels: &[MlmcLevel],
    summary: &[MlmcSummary],
    warn: &[String],
) {
    let q = p.quantity().name();
    println!("{}: MLMC of E[{q}(T)], T = {}, δt_0 = {}", s.name, p.horizon(), p.dt(0));
    println!("cost in vehicle-steps (per sample on each level; N·(T/δt_l + T/δt_(l-1)))");
    if let Some(r) = test {
        println!("\n*** Convergence tests, kurtosis, telescoping sum check ***");
        println!("*** using N = {} samples per level ***\n", r.samples);
        let rows: Vec<&MlmcLevel> = levels.iter().filter(|l| l.epsilon.is_none()).collect();
        print_levels(&rows);
        for w in warn {
            println!("\n{w}");
        }
        println!("\n*** Linear regression estimates of MLMC parameters ***\n");
        println!(" alpha = {:.4}  (exponent for MLMC weak convergence)", r.alpha);
        println!(" beta  = {:.4}  (exponent for MLMC variance)", r.beta);
        println!(" gamma = {:.4}  (exponent for MLMC cost)", r.gamma);
        println!("\n*** MLMC complexity tests ***\n");
    } else {
        println!();
    }
    println!(
        " {:>9} {:>14} {:>10} {:>14} {:>11} {:>11} {:>9}  N_l",
        "eps", "value", "± SE", "theory", "mlmc_cost", "std_cost", "savings"
    );
    println!("{}", "-".repeat(96));
    for r in summary {
        let e = r.estimate;
        let theory = r.theory.map_or("-".to_string(), |t| format!("{t:.6}"));
        let n: Vec<String> = e.levels.iter().map(|l| l.samples.to_string()).collect();
        println!(
            " {:>9.3e} {:>14.6} {:>10.2e} {:>14} {:>11.3e} {:>11.3e} {:>9.2}  {}",
            e.epsilon,
            e.estimate,
            e.std_error,
            theory,
            e.cost() as f64,
            r.std_cost,
            r.std_cost / e.cost() as f64,
            n.join(" ")
        );
    }
    if test.is_none() {
        for r in summary {
            println!("\nε = {}: levels of the adaptive run", r.estimate.epsilon);
            let rows = mlmc_levels(p, r.estimate);
            print_levels(&rows.iter().collect::<Vec<_>>());
            println!(
                " alpha = {:.3}, beta = {:.3}, gamma = {:.3}; bias estimate {:.3e}",
                r.estimate.alpha, r.estimate.beta, r.estimate.gamma, r.estimate.bias
            );
        }
    }
}
