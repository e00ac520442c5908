//! phcf-plot: the figures of phcf, drawn from the Parquet files of an output folder and saved
//! as PNG and SVG.
//!
//! Two calls draw every figure:
//!
//! - [`run_figures`] on a run folder (`phcf run`): the seed's Figures 1–3 (section 4), each a
//!   [`Figure`] written as `NAME.png` and `NAME.svg`:
//!   - `spacetime`: the upper panels of the seed's figures, the trajectories of one replica on
//!     the ring (position qₙ mod L against t), coloured by speed; needs
//!     `trajectories.parquet` (`phcf run --trajectories K`);
//!   - `timeseries`: the lower panels, the mean speed p̄(t), the speed variance V(t) and the
//!     speed of vehicle 1 of that replica, beside the ensemble mean and its 5–95 % and
//!     25–75 % bands across replicas (the quantile columns of `timeseries.parquet`; mean ± 2 sd
//!     in older folders) and the exact moments of the scheme (phcf-theory's transient moments
//!     from the uniform start); needs `replicas.parquet` (`--per-replica`) or the replica's
//!     trajectories;
//!   - `histogram`: the limit laws at the horizon, the histograms of p̄, pₙ − p̄ and Δqₙ
//!     (`histograms.parquet`) against their Gaussian law under the scheme.
//! - [`stability_diagram`] on a sweep folder (`phcf sweep`, see [`is_sweep`]):
//!   `stability.png` and `.svg`, a heat map of a quantity of `sweep.parquet` over two swept
//!   keys with the exact and the sufficient stability boundaries of phcf-theory traced over
//!   it, or the quantity against one swept key beside its theory.
//!
//! Everything is read and checked before anything is drawn; a folder that cannot give a figure
//! is a [`PlotError`] of kind [`ErrorKind::BadInput`] with nothing written. Each file is
//! written through [`phcf_output::atomic_write`] (a temporary file renamed into place), so a
//! reader never sees half a figure. The text is set in DejaVu Sans, embedded, so the figures
//! render the same on any machine.
//!
//! ```no_run
//! use std::path::Path;
//!
//! let run = Path::new("runs/closed-loop");
//! let drawn = phcf_plot::run_figures(run, run, 0, &phcf_plot::Figure::ALL)?;
//! for path in &drawn.written {
//!     println!("wrote {}", path.display());
//! }
//! for why in &drawn.not_drawn {
//!     eprintln!("not drawn: {why}");
//! }
//! # Ok::<(), phcf_plot::PlotError>(())
//! ```
#![deny(missing_docs)]

mod data;
mod diagram;
mod error;
mod folder;
mod heat_map;
mod histogram;
mod profile;
mod run;
mod save;
mod spacetime;
mod style;
mod sweep;
mod timeseries;
mod zero_line;

pub use diagram::{STABILITY_SIZE, is_sweep, stability_diagram};
pub use error::{ErrorKind, PlotError};
pub use run::{Drawn, Figure, run_figures};
pub use sweep::DEFAULT_QUANTITY;
