//! `phcf plot`: the figures of a run folder, or the stability diagram of a sweep folder, drawn
//! by phcf-plot; this prints what was written and maps its errors to the exit codes.

use crate::fail::Fail;
use phcf_plot::{ErrorKind, Figure, PlotError};
use std::path::PathBuf;

/// The arguments of `phcf plot`.
#[derive(clap::Args)]
pub struct PlotArgs {
    /// The run folder.
    pub dir: PathBuf,
    /// Where to write the figures (default: the run folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The replica whose trajectories and time series are drawn (< K of `--trajectories K`).
    #[arg(long, default_value_t = 0)]
    pub replica: u64,
    /// The figures to draw (comma-separated; default all three).
    #[arg(
        long = "figure",
        value_enum,
        value_delimiter = ',',
        default_values_t = Figure::ALL
    )]
    pub figures: Vec<Figure>,
    /// On a sweep folder: the quantity of `sweep.parquet` drawn (default
    /// `speed_variance_growth_rate`).
    #[arg(long)]
    pub quantity: Option<String>,
}

/// Draws the stability diagram of a sweep folder, else every figure asked for that the run
/// folder's files allow; a figure the folder cannot give is named on stderr with the
/// `phcf run` flag that would give it.
pub fn plot(args: PlotArgs) -> Result<(), Fail> {
    let out = args.out.unwrap_or_else(|| args.dir.clone());
    let (written, not_drawn) = if phcf_plot::is_sweep(&args.dir) {
        let quantity = args.quantity.as_deref().unwrap_or(phcf_plot::DEFAULT_QUANTITY);
        (phcf_plot::stability_diagram(&args.dir, &out, quantity)?, Vec::new())
    } else {
        let drawn = phcf_plot::run_figures(&args.dir, &out, args.replica, &args.figures)?;
        (drawn.written, drawn.not_drawn)
    };
    for path in written {
        println!("wrote {}", path.display());
    }
    for why in not_drawn {
        eprintln!("not drawn: {why}");
    }
    Ok(())
}

impl From<PlotError> for Fail {
    fn from(e: PlotError) -> Fail {
        let message = e.message().to_string();
        match e.kind() {
            ErrorKind::BadInput => Fail::BadInput(message),
            ErrorKind::Render | ErrorKind::Write => Fail::Io(message),
            ErrorKind::Font => Fail::Run(message),
        }
    }
}
