//! `phcf convergence`: the weak error of the scheme (being built).

use crate::fail::Fail;
use std::path::PathBuf;

/// The arguments of `phcf convergence`.
#[derive(clap::Args)]
pub struct ConvergenceArgs {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
}

/// Measures the weak error.
pub fn convergence(args: ConvergenceArgs) -> Result<(), Fail> {
    Err(Fail::Run(format!("phcf convergence {}: not built yet", args.scenario.display())))
}
