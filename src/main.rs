//! The `phcf` command line.
use clap::Parser;

#[allow(dead_code)]
mod scenario;

/// Monte-Carlo ensembles of the stochastic port-Hamiltonian car-following model.
#[derive(Parser)]
#[command(version, about)]
struct Cli {}

fn main() {
    let _ = Cli::parse();
}
