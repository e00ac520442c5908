//! The `phcf` command line: `run` a scenario's ensemble to Parquet, print its `theory`.
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

mod convergence;
mod fail;
mod plot;
mod run;
mod scenario;
mod tables;
mod theory_cmd;
mod warnings;

use fail::{Fail, bad_input};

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
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Override `ensemble.replicas`.
        #[arg(long)]
        replicas: Option<u64>,
        /// Override `ensemble.seed`.
        #[arg(long)]
        seed: Option<u64>,
        /// The output folder (default `runs/<name>`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Override any scenario key, `table.key=value` (repeatable, applied in order).
        #[arg(long = "set", value_name = "TABLE.KEY=VALUE")]
        sets: Vec<String>,
        /// Write `trajectories.parquet` for replicas 0..K.
        #[arg(long, value_name = "K", default_value_t = 0)]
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
    /// Print the theory of a scenario: stability, eigenvalues, limit laws, growth rates.
    Theory {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Override any scenario key, `table.key=value`.
        #[arg(long = "set", value_name = "TABLE.KEY=VALUE")]
        sets: Vec<String>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Table)]
        format: Format,
    },
    /// Draw the seed's figures (space-time diagram, time series, limit law) from a run folder.
    Plot(plot::PlotArgs),
    /// Measure the weak error and order of the scheme against the continuous-time theory.
    Convergence(convergence::ConvergenceArgs),
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Format {
    Table,
    Json,
}

pub(crate) fn load(path: &std::path::Path, sets: &[String]) -> Result<scenario::Scenario, Fail> {
    scenario::load(path, sets).map_err(|e| bad_input(e.to_string()))
}

fn main_inner(cli: Cli) -> Result<(), Fail> {
    match cli.command {
        Command::Run {
            scenario,
            replicas,
            seed,
            out,
            threads,
            mut sets,
            trajectories,
            per_replica,
            quiet,
            force,
        } => {
            sets.extend(replicas.map(|r| format!("ensemble.replicas={r}")));
            sets.extend(seed.map(|s| format!("ensemble.seed={s}")));
            let scenario = load(&scenario, &sets)?;
            let threads = match threads {
                Some(0) => return Err(bad_input("--threads 0: must be >= 1")),
                Some(t) => t,
                None => std::thread::available_parallelism().map_or(1, |n| n.get()),
            };
            run::run(run::RunArgs {
                scenario,
                out,
                threads,
                trajectories,
                per_replica,
                quiet,
                force,
            })
        }
        Command::Plot(args) => plot::plot(args),
        Command::Convergence(args) => convergence::convergence(args),
        Command::Theory { scenario, sets, format } => {
            let s = load(&scenario, &sets)?;
            let v = theory_cmd::theory_json(&s);
            match format {
                Format::Json => println!("{}", serde_json::to_string_pretty(&v).expect("json")),
                Format::Table => theory_cmd::print_table(&v),
            }
            Ok(())
        }
    }
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = main_inner(cli) {
        eprintln!("phcf: {e}");
        std::process::exit(e.code());
    }
}
