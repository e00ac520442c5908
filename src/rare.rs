//! `phcf rare`: the probability of a rare event before T by generalised adaptive multilevel
//! splitting (`phcf_ensemble::rare`), R independent runs, beside theory where phcf-theory has
//! it (the mean speed's first passage under the affine controls, `phcf_theory::first_passage`).
//!
//! Writes `rare.parquet` (one row per run), `levels.parquet` (one row per run and iteration)
//! and `summary.parquet` (one row) into `--out` (default `runs/<name>-rare`), each replaced
//! atomically, with the run metadata plus `phcf.rare.*`. Costs are in vehicle-steps.

use crate::Format;
use crate::fail::{Fail, bad_input};
use crate::results::metadata;
use phcf_ensemble::rare::{
    DEFAULT_REPLICAS, Dynamics, Estimate, Event, Problem, RunResult, Score, TooManySteps, applies,
    counts, run_all, steps, theory,
};
use phcf_output::work::study_folder;
use phcf_output::{
    LEVELS_FILE, RARE_FILE, RareTheory, levels_table, rare_json, rare_metadata, rare_summary_table,
    rare_table, write_table,
};
use phcf_scenario::Scenario;
use std::path::PathBuf;

/// The name of the summary file.
const SUMMARY_FILE: &str = "summary.parquet";

/// The arguments of `phcf rare`.
#[derive(clap::Args)]
#[command(
    mut_arg("out", |a| a.help("The output folder (default `runs/<name>-rare`)")),
    mut_arg("replicas", |a| a.help("n, the AMS replicas of each run (default 100)")),
    mut_arg("threads", |a| a.display_order(5))
)]
pub(crate) struct RareArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// The event: `min_gap<x`, `mean_speed>x`, `mean_speed<x` or `speed_variance>x` (checked at
    /// every step before T).
    #[arg(long, allow_hyphen_values = true)]
    event: String,
    /// The time T (default: the scenario's horizon); a whole number of steps.
    #[arg(long)]
    time: Option<f64>,
    #[command(flatten)]
    ensemble: crate::args::EnsembleArgs,
    /// k: the replicas of the k lowest scores (and their ties) are killed at each iteration
    /// (1 <= k < n).
    #[arg(long, default_value_t = 1)]
    kill: u32,
    /// The score: `max`, the running maximum of the event's coordinate ξ; `time`, of ξ
    /// rescaled by the time to go, target − (target − ξ)·√(K/(K − k + 1)) (the same event).
    #[arg(long, default_value = "max")]
    score: String,
    /// R, the independent AMS runs (>= 2, for the standard error).
    #[arg(long, default_value_t = 20)]
    runs: u32,
    /// `--set table.key=value` and `--unset table.key` (README "Overrides").
    #[command(flatten)]
    overrides: crate::scenario_args::OverrideArgs,
    /// Output format on stdout.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    format: Format,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// What was validated before any work.
struct Plan {
    scenario: Scenario,
    problem: Problem,
    time: f64,
    threads: usize,
    dir: PathBuf,
}

fn plan(args: &RareArgs) -> Result<Plan, Fail> {
    let threads = args.ensemble.common.threads()?;
    let seed: Vec<String> = args.ensemble.common.seed_set().into_iter().collect();
    let s = args.overrides.load(&args.scenario, &seed)?;
    let bad = |e: phcf_ensemble::EnsembleError| bad_input(e.to_string());
    let event = Event::parse(&args.event).map_err(bad)?;
    let score = Score::parse(&args.score).map_err(bad)?;
    let n = args.ensemble.replicas.unwrap_or(DEFAULT_REPLICAS);
    let replicas = counts(n, args.kill, args.runs).map_err(bad)?;
    applies(&s.model, s.integrator, s.noise, s.fleet.as_ref()).map_err(bad)?;
    let dt = s.grid.dt();
    let time = args.time.unwrap_or(s.grid.horizon());
    let steps = steps(time, dt).map_err(bad)?;
    let initial =
        crate::results::ensemble(&s, 0, false).start().map_err(|e| bad_input(e.to_string()))?;
    event.applies(&s.model, &initial).map_err(bad)?;
    let dynamics = Dynamics::with_score(s.model, s.integrator, dt, steps, event, score)
        .expect("the exact sampler is refused above");
    let problem = Problem { dynamics, initial, replicas, kill: args.kill, seed: s.seed };
    let name = format!("{}-rare", s.name);
    let dir = study_folder(args.ensemble.common.out.clone(), &name, true)?;
    Ok(Plan { scenario: s, problem, time, threads, dir })
}

/// Runs `phcf rare`.
pub(crate) fn rare(args: RareArgs) -> Result<(), Fail> {
    let Plan { scenario: s, problem: p, time, threads, dir } = plan(&args)?;
    let template = "{elapsed_precise} [{bar:40}] {pos}/{len} AMS runs, ETA {eta}";
    let bar = crate::run::progress_bar(u64::from(args.runs), args.quiet, template);
    let results: Vec<RunResult> =
        phcf_ensemble::mlmc::with_threads(threads, || run_all(&p, args.runs, &|_| bar.inc(1)))
            .and_then(|r| r)
            .map_err(|e| Fail::Run(e.to_string()))?;
    bar.finish_and_clear();
    let n = s.model.vehicles();
    let est = Estimate::of(&results, n, p.dynamics.steps());
    let th = phcf_ensemble::mlmc::with_threads(threads, || theory(&p))
        .map_err(|e| Fail::Run(e.to_string()))?
        .unwrap_or_else(|TooManySteps(steps)| {
            eprintln!("note: the theory's quadrature is skipped (too many steps: K = {steps})");
            None
        });
    let mut meta = metadata(&s, "0/1");
    rare_metadata(&mut meta, &p, time, args.runs);
    std::fs::create_dir_all(&dir).map_err(|e| Fail::Io(format!("{}: {e}", dir.display())))?;
    let io = |e: phcf_output::OutputError| Fail::Io(e.to_string());
    write_table(&dir.join(RARE_FILE), &rare_table(&results, n), &meta).map_err(io)?;
    write_table(&dir.join(LEVELS_FILE), &levels_table(&results), &meta).map_err(io)?;
    let summary = rare_summary_table(&p, time, &est, th);
    write_table(&dir.join(SUMMARY_FILE), &summary, &meta).map_err(io)?;
    let (contacts, diverged): (u64, u64) =
        results.iter().fold((0, 0), |(c, d), r| (c + r.contacts, d + r.diverged));
    if contacts + diverged > 0 {
        eprintln!(
            "warning: {contacts} paths ended at a contact of the log barrier and {diverged} \
             diverged (non-finite state); each keeps the score it had"
        );
    }
    let z = th.map(|t| t.z(&est));
    match args.format {
        Format::Json => {
            let v = rare_json(&s.name, &p, time, &est, th, &results, &dir);
            println!("{}", serde_json::to_string_pretty(&v).expect("json"));
        }
        Format::Table => print_report(&s, &p, time, &est, th, z, &dir),
    }
    Ok(())
}

fn print_report(
    s: &Scenario,
    p: &Problem,
    time: f64,
    e: &Estimate,
    th: Option<RareTheory>,
    z: Option<f64>,
    dir: &std::path::Path,
) {
    let ev = p.dynamics.event().name();
    println!("{}: P({ev} at some step before T = {time}) by adaptive multilevel splitting", s.name);
    println!(
        "n = {} replicas, k = {}, R = {} runs, score {}, {} steps of {} (δt = {})",
        p.replicas,
        p.kill,
        e.runs,
        p.dynamics.score().name(),
        p.dynamics.steps(),
        s.integrator.name(),
        s.grid.dt()
    );
    println!();
    println!(" {:>12} {:>11} {:>9} {:>25}", "estimate", "± SE", "rel. SE", "95 % interval");
    println!(
        " {:>12.4e} {:>11.3e} {:>9.3} [{:>10.3e}, {:>10.3e}]",
        e.estimate, e.std_error, e.relative_error, e.ci_low, e.ci_high
    );
    match (th, z) {
        (Some(t), Some(z)) => println!(" theory ({}): {:.4e}, z = {z:.2}", t.kind, t.value),
        _ => println!(" theory: none for this event and model"),
    }
    println!();
    println!(
        " iterations per run {:.1}; extinct runs {}; cost {:.3e} vehicle-steps ({:.1} % replays)",
        e.mean_iterations,
        e.extinct,
        e.cost as f64,
        100.0 * e.replay_cost as f64 / e.cost.max(1) as f64
    );
    match e.plain_mc_cost {
        Some(c) => println!(
            " plain Monte Carlo at the same relative error: {c:.3e} vehicle-steps ({:.3e} paths), \
             {:.1}× the AMS cost",
            c / (s.model.vehicles() as f64 * p.dynamics.steps() as f64),
            c / e.cost as f64
        ),
        None => println!(" plain Monte Carlo cost: undefined (estimate or SE 0)"),
    }
    println!(
        " estimate: the mean of the R runs' p̂ = Π(1 − K_q/n)·(reached)/n; SE their sd/√R; \
         interval ± 1.96 SE"
    );
    println!("\nwrote {}", dir.display());
}
