//! The `phcf` command line: `run` a scenario's ensemble to Parquet, print its `theory`.
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

mod args;
mod convergence;
mod fail;
mod mlmc;
mod plot;
mod rare;
mod results;
mod run;
mod scenario_args;
mod shard;
mod sweep;
mod theory_cmd;
mod theory_fleet;

use fail::Fail;
use phcf_output::work::{Finished, Job, output_folder};

/// Monte-Carlo ensembles of the stochastic port-Hamiltonian car-following model.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the replicas of a scenario and write Parquet statistics to an output folder.
    Run {
        /// The scenario file (TOML); not with --resume.
        #[arg(required_unless_present = "resume")]
        scenario: Option<PathBuf>,
        /// Continue the interrupted run in this output folder, from its checkpoint.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["out", "sets", "unsets", "replicas", "seed", "trajectories", "per_replica", "shard", "force"])]
        resume: Option<PathBuf>,
        /// Run part I of N of the replicas (0 <= I < N), or `slurm` for the job-array task.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Seconds between checkpoints.
        #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
        checkpoint_every: f64,
        #[command(flatten)]
        ensemble: args::EnsembleArgs,
        #[command(flatten)]
        overrides: scenario_args::OverrideArgs,
        /// Write `trajectories.parquet` for replicas 0..K (default 1: replica 0; 0: none).
        #[arg(long, value_name = "K", default_value_t = 1)]
        trajectories: u64,
        /// Write `replicas.parquet`: every replica's observables at every record time.
        #[arg(long)]
        per_replica: bool,
        /// No progress bar and no tables.
        #[arg(long)]
        quiet: bool,
        /// Replace an existing result in the output folder.
        #[arg(long)]
        force: bool,
    },
    /// Run a scenario over a grid of parameters: `sweep.parquet`, `cells.parquet`.
    Sweep(sweep::SweepArgs),
    /// Print the theory of a scenario: stability, eigenvalues, limit laws, growth rates.
    Theory {
        #[command(flatten)]
        scenario: scenario_args::ScenarioArgs,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Table)]
        format: Format,
    },
    /// Merge the folders of the shards of one run into its result, bit-identical to one run.
    Merge {
        /// The shard folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The output folder.
        #[arg(long)]
        out: PathBuf,
        /// Replace an existing result in the output folder.
        #[arg(long)]
        force: bool,
    },
    /// Draw the seed's figures (space-time diagram, time series, limit law) from a run folder.
    Plot(plot::PlotArgs),
    /// Measure the weak error and order of the scheme against the continuous-time theory.
    Convergence(convergence::ConvergenceArgs),
    /// Multilevel Monte Carlo of E[P(X_T)] to RMSE ε (Giles), or with --test his mlmc_test.
    Mlmc(mlmc::MlmcArgs),
    /// The probability of a rare event before T by adaptive multilevel splitting.
    Rare(rare::RareArgs),
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Format {
    Table,
    Json,
}

fn main_inner(cli: Cli) -> Result<(), Fail> {
    match cli.command {
        Command::Run {
            scenario,
            resume,
            shard,
            checkpoint_every,
            ensemble,
            overrides,
            trajectories,
            per_replica,
            quiet,
            force,
        } => {
            let threads = ensemble.common.threads()?;
            let checkpoint_every = args::checkpoint_every(checkpoint_every)?;
            let args = if let Some(dir) = resume {
                let (scenario, opts) = phcf_output::work::Work::of(&dir).load_scenario()?;
                run::RunArgs {
                    scenario,
                    dir,
                    threads,
                    trajectories: opts.trajectories,
                    per_replica: opts.per_replica,
                    shard: shard::parse(&opts.shard)?,
                    partial: opts.partial,
                    checkpoint_every,
                    resume: true,
                    quiet,
                }
            } else {
                let path = scenario.expect("clap requires SCENARIO without --resume");
                let sets = ensemble.sets();
                let partial = shard.is_some();
                let shard = shard.as_deref().map_or(Ok(shard::Shard::WHOLE), shard::parse)?;
                let scenario = overrides.load(&path, &sets)?;
                let dir = phcf_output::work::folder(ensemble.common.out, &scenario.name);
                // A requeued array task whose shard is finished succeeds without touching it.
                let done = || Finished::shard(&scenario, trajectories, per_replica, &shard);
                if partial && !force && done().is_in(&dir) {
                    eprintln!(
                        "phcf: --out {}: already holds the finished result of this run (shard \
                         {shard}, the same scenario, seed, replicas and options): nothing to do",
                        dir.display()
                    );
                    return Ok(());
                }
                let dir = output_folder(Some(dir), "", Job::Run, force)?;
                run::RunArgs {
                    scenario,
                    dir,
                    threads,
                    trajectories,
                    per_replica,
                    shard,
                    partial,
                    checkpoint_every,
                    resume: false,
                    quiet,
                }
            };
            run::run(args)
        }
        Command::Sweep(args) => sweep::sweep(args),
        Command::Merge { dirs, out, force } => shard::merge(&dirs, &out, force),
        Command::Plot(args) => plot::plot(args),
        Command::Convergence(args) => convergence::convergence(args),
        Command::Mlmc(args) => mlmc::mlmc(args),
        Command::Rare(args) => rare::rare(args),
        Command::Theory { scenario, format } => {
            let s = scenario.load(&[])?;
            let (v, mixed) = phcf_output::theory_report::theory_json(&s)
                .map_err(|e| fail::bad_input(e.to_string()))?;
            match format {
                Format::Json => println!("{}", serde_json::to_string_pretty(&v).expect("json")),
                Format::Table if mixed => theory_fleet::print_fleet_table(&v),
                Format::Table => theory_cmd::print_table(&v),
            }
            Ok(())
        }
    }
}

fn main() {
    // Die quietly on a closed pipe (`phcf theory … | head`) as command-line tools do, rather
    // than panicking in println!.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    if let Err(e) = main_inner(cli) {
        eprintln!("phcf: {e}");
        std::process::exit(e.code());
    }
}
