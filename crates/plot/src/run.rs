//! The figures of a run folder: which there are, and [`run_figures`], which reads everything
//! first and then draws what the folder allows.

use crate::data::{Histograms, Series, Trajectories};
use crate::error::{ErrorKind, PlotError, bad_input};
use crate::folder::Run;
use crate::histogram::LimitLaws;
use crate::save::save;
use crate::spacetime::SpaceTime;
use crate::style::register_fonts;
use crate::timeseries::TimeSeries;
use std::path::{Path, PathBuf};

/// A figure of a run folder, written as `NAME.png` and `NAME.svg`.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Figure {
    /// The space–time diagram of one replica (needs `trajectories.parquet`).
    Spacetime,
    /// p̄, V and p₁ of one replica beside the ensemble and theory (needs `replicas.parquet`).
    Timeseries,
    /// The final-time histograms against their Gaussian laws.
    Histogram,
}

impl Figure {
    /// Every figure, in the order they are drawn.
    pub const ALL: [Figure; 3] = [Figure::Spacetime, Figure::Timeseries, Figure::Histogram];

    /// The file name without its extension: `spacetime`, `timeseries`, `histogram`.
    pub fn name(self) -> &'static str {
        match self {
            Figure::Spacetime => "spacetime",
            Figure::Timeseries => "timeseries",
            Figure::Histogram => "histogram",
        }
    }

    /// The size in pixels (width, height) of the PNG, and of the SVG in px.
    pub fn size(self) -> (u32, u32) {
        match self {
            Figure::Spacetime => (1200, 640),
            Figure::Timeseries => (1200, 960),
            Figure::Histogram => (1500, 540),
        }
    }
}

/// What [`run_figures`] did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Drawn {
    /// The files written, in order (each figure's PNG, then its SVG).
    pub written: Vec<PathBuf>,
    /// One line per figure asked for that the folder cannot give, naming the `phcf run` flag
    /// that writes the file it needs.
    pub not_drawn: Vec<String>,
}

/// Reads the run folder `dir`, then draws every figure of `figures` that its files allow for
/// replica `replica` into the folder `out` (created if needed).
///
/// Everything is read and checked before anything is drawn. A figure the folder cannot give
/// is left out and named in [`Drawn::not_drawn`]; only when no figure asked for can be drawn
/// is it an [`ErrorKind::BadInput`] error, with nothing written.
pub fn run_figures(
    dir: &Path,
    out: &Path,
    replica: u64,
    figures: &[Figure],
) -> Result<Drawn, PlotError> {
    let run = Run::open(dir)?;
    if replica >= run.scenario.replicas {
        return Err(bad_input(format!(
            "--replica {replica}: the run has replicas 0..{}",
            run.scenario.replicas
        )));
    }
    let wants = |f: Figure| figures.contains(&f);
    // Read everything first; a figure whose files are missing is left out, with its reason.
    let mut missing: Vec<String> = Vec::new();
    let spacetime = unless_missing(
        &mut missing,
        wants(Figure::Spacetime).then(|| Trajectories::read(&run, replica)).transpose(),
    )?;
    let series = unless_missing(
        &mut missing,
        wants(Figure::Timeseries).then(|| Series::read(&run, replica)).transpose(),
    )?;
    let hists = unless_missing(
        &mut missing,
        wants(Figure::Histogram).then(|| Histograms::read(&run)).transpose(),
    )?;
    // The exact moments of the scheme, step by step to the horizon: only when drawn. A model
    // with no linearisation (a kink of V at h*) has no theory to draw beside its series.
    let theory = match (series.is_some() || hists.is_some()).then(|| run.theory()) {
        Some(Ok(t)) => Some(t),
        Some(Err(note)) => {
            missing.push(format!(
                "{}: {note}: the time series and histogram figures draw the theory",
                run.dir.display()
            ));
            None
        }
        None => None,
    };
    if spacetime.is_none() && theory.is_none() {
        return Err(bad_input(missing.join("; ")));
    }

    std::fs::create_dir_all(out)
        .map_err(|e| bad_input(format!("--out {}: cannot create it: {e}", out.display())))?;
    register_fonts()?;
    let mut written = Vec::new();
    if let Some(tr) = &spacetime {
        let fig = SpaceTime { run: &run, tr };
        written.extend(save(out, Figure::Spacetime.name(), Figure::Spacetime.size(), &fig)?);
    }
    if let (Some(s), Some(theory)) = (&series, &theory) {
        let fig = TimeSeries { run: &run, s, theory };
        written.extend(save(out, Figure::Timeseries.name(), Figure::Timeseries.size(), &fig)?);
    }
    if let (Some(h), Some(theory)) = (&hists, &theory) {
        let fig = LimitLaws { run: &run, h, theory };
        written.extend(save(out, Figure::Histogram.name(), Figure::Histogram.size(), &fig)?);
    }
    Ok(Drawn { written, not_drawn: missing })
}

/// A figure's data, or `None` with the reason pushed onto `missing` when the folder cannot
/// give it (a bad input of that figure alone); other failures pass through.
fn unless_missing<T>(
    missing: &mut Vec<String>,
    read: Result<Option<T>, PlotError>,
) -> Result<Option<T>, PlotError> {
    match read {
        Err(e) if e.kind() == ErrorKind::BadInput => {
            missing.push(e.message().to_string());
            Ok(None)
        }
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_that_is_not_there_is_a_bad_input_and_nothing_is_written() {
        let dir = std::env::temp_dir().join(format!("phcf-plot-none-{}", std::process::id()));
        let out = dir.join("figures");
        let e = run_figures(&dir, &out, 0, &Figure::ALL).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::BadInput);
        assert_eq!(e.to_string(), format!("{}: no such run folder", dir.display()));
        assert!(!crate::is_sweep(&dir) && !out.exists());
    }
}
