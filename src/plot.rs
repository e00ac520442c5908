//! `phcf plot`: the seed's Figures 1–3 from a run folder (being built).

use crate::fail::Fail;
use std::path::PathBuf;

/// The arguments of `phcf plot`.
#[derive(clap::Args)]
pub struct PlotArgs {
    /// The run folder.
    pub dir: PathBuf,
    /// Where to write the figures (default: the run folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Draws the figures.
pub fn plot(args: PlotArgs) -> Result<(), Fail> {
    Err(Fail::Run(format!("phcf plot {}: not built yet", args.dir.display())))
}
