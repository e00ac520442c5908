//! `phcf plot`: the seed's Figures 1–3 (section 4) from a run folder, as PNG and SVG.
//!
//! Three figures, each written as `NAME.png` and `NAME.svg`:
//!
//! - `spacetime`: the upper panels of the seed's figures, the trajectories of one replica on
//!   the ring (position qₙ mod L against t), coloured by speed; needs `trajectories.parquet`
//!   (`phcf run --trajectories K`);
//! - `timeseries`: the lower panels, the mean speed p̄(t), the speed variance V(t) and the speed
//!   of vehicle 1 of that replica, beside the ensemble mean and its 5–95 % and 25–75 % bands
//!   across replicas (the quantile columns of `timeseries.parquet`; mean ± 2 sd in older
//!   folders) and the exact moments of the scheme (phcf-theory's transient moments from the
//!   uniform start); needs `replicas.parquet` (`--per-replica`) or the replica's trajectories;
//! - `histogram`: the limit laws at the horizon, the histograms of p̄, pₙ − p̄ and Δqₙ
//!   (`histograms.parquet`) against their Gaussian law under the scheme.
//!
//! Everything is read and checked before anything is drawn. A figure whose file is missing is
//! left out and named on stderr with the `phcf run` flag that writes it; only when no figure
//! asked for can be drawn is it a bad input (exit 2). Files are written under a temporary
//! name and renamed into place, so a reader never sees half a figure.

use crate::fail::{Fail, bad_input};
use phcf_core::{Control, Potential, SpeedFunction};
use phcf_output::{Column, Table, read_table, schema};
use phcf_scenario::{self as scenario, Scenario};
use phcf_theory::Transient;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::BTreeMap;
use std::error::Error;
use std::path::{Path, PathBuf};

/// The pixel size of `spacetime.png` (and the SVG's size in px).
pub const SPACETIME_SIZE: (u32, u32) = (1200, 640);
/// The pixel size of `timeseries.png`.
pub const TIMESERIES_SIZE: (u32, u32) = (1200, 960);
/// The pixel size of `histogram.png`.
pub const HISTOGRAM_SIZE: (u32, u32) = (1500, 540);

/// The figures `phcf plot` can draw.
#[derive(Clone, Copy, PartialEq, Eq, Debug, clap::ValueEnum)]
pub enum Figure {
    /// The space–time diagram of one replica (needs `trajectories.parquet`).
    Spacetime,
    /// p̄, V and p₁ of one replica beside the ensemble and theory (needs `replicas.parquet`).
    Timeseries,
    /// The final-time histograms against their Gaussian laws.
    Histogram,
}

impl Figure {
    fn name(self) -> &'static str {
        match self {
            Figure::Spacetime => "spacetime",
            Figure::Timeseries => "timeseries",
            Figure::Histogram => "histogram",
        }
    }
}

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
        default_values_t = [Figure::Spacetime, Figure::Timeseries, Figure::Histogram]
    )]
    pub figures: Vec<Figure>,
    /// On a sweep folder: the quantity of `sweep.parquet` drawn (default
    /// `speed_variance_growth_rate`).
    #[arg(long)]
    pub quantity: Option<String>,
}

/// Reads the run folder, then draws every figure asked for that its files allow into the
/// output folder. A figure the folder cannot give is named on stderr with the `phcf run` flag
/// that would give it; it is a bad input (exit 2, nothing written) only when no figure at all
/// can be drawn.
pub fn plot(args: PlotArgs) -> Result<(), Fail> {
    if crate::diagram::is_sweep(&args.dir) {
        return crate::diagram::plot(&args.dir, args.out.as_deref(), args.quantity.as_deref());
    }
    let run = Run::open(&args.dir)?;
    let replica = args.replica;
    if replica >= run.scenario.replicas {
        return Err(bad_input(format!(
            "--replica {replica}: the run has replicas 0..{}",
            run.scenario.replicas
        )));
    }
    let wants = |f: Figure| args.figures.contains(&f);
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

    let out = args.out.clone().unwrap_or_else(|| run.dir.clone());
    std::fs::create_dir_all(&out)
        .map_err(|e| bad_input(format!("--out {}: cannot create it: {e}", out.display())))?;
    register_fonts()?;
    let mut written = Vec::new();
    if let Some(tr) = &spacetime {
        let fig = SpaceTime { run: &run, tr };
        written.extend(save(&out, Figure::Spacetime, SPACETIME_SIZE, &fig)?);
    }
    if let (Some(s), Some(theory)) = (&series, &theory) {
        let fig = TimeSeries { run: &run, s, theory };
        written.extend(save(&out, Figure::Timeseries, TIMESERIES_SIZE, &fig)?);
    }
    if let (Some(h), Some(theory)) = (&hists, &theory) {
        let fig = LimitLaws { run: &run, h, theory };
        written.extend(save(&out, Figure::Histogram, HISTOGRAM_SIZE, &fig)?);
    }
    for path in written {
        println!("wrote {}", path.display());
    }
    for why in missing {
        eprintln!("not drawn: {why}");
    }
    Ok(())
}

/// A figure's data, or `None` with the reason pushed onto `missing` when the folder cannot
/// give it (a bad input of that figure alone); other failures pass through.
fn unless_missing<T>(
    missing: &mut Vec<String>,
    read: Result<Option<T>, Fail>,
) -> Result<Option<T>, Fail> {
    match read {
        Err(Fail::BadInput(why)) => {
            missing.push(why);
            Ok(None)
        }
        other => other,
    }
}

/// The reason a figure cannot be drawn from `run`: its file is missing.
fn no_file(run: &Run, file: &str, how: &str, what: &str) -> Fail {
    bad_input(format!("{}: no {file}: run with {how} to draw {what}", run.dir.display()))
}

// ---------------------------------------------------------------------------------------------
// Reading the run folder

/// A run folder: its scenario (from the `phcf.scenario` metadata) and its ensemble time series.
struct Run {
    dir: PathBuf,
    scenario: Scenario,
    meta: BTreeMap<String, String>,
    /// `timeseries.parquet` by observable, per record.
    ensemble: BTreeMap<String, Vec<EnsembleRow>>,
}

/// One row of `timeseries.parquet`.
#[derive(Clone, Copy)]
struct EnsembleRow {
    t: f64,
    mean: f64,
    variance: f64,
    /// q05, q25, q50, q75, q95 (None in folders written before the quantile columns).
    quantiles: Option<[f64; 5]>,
}

type DrawResult = Result<(), Box<dyn Error>>;

/// A curve of (t, y) points.
type Curve = Vec<(f64, f64)>;

fn read(dir: &Path, file: &str) -> Result<(Table, BTreeMap<String, String>), Fail> {
    read_table(&dir.join(file)).map_err(|e| bad_input(format!("{}: {e}", dir.join(file).display())))
}

fn f64s<'a>(t: &'a Table, file: &str, name: &str) -> Result<&'a [f64], Fail> {
    match t.column(name) {
        Some(Column::F64(v)) => Ok(v),
        _ => Err(bad_input(format!("{file}: no f64 column `{name}`: not a phcf output file"))),
    }
}

fn strs<'a>(t: &'a Table, file: &str, name: &str) -> Result<&'a [String], Fail> {
    match t.column(name) {
        Some(Column::Utf8(v)) => Ok(v),
        _ => Err(bad_input(format!("{file}: no string column `{name}`: not a phcf output file"))),
    }
}

fn u64s(t: &Table, file: &str, name: &str) -> Result<Vec<u64>, Fail> {
    match t.column(name) {
        Some(Column::U64(v)) => Ok(v.clone()),
        Some(Column::U32(v)) => Ok(v.iter().map(|&x| u64::from(x)).collect()),
        _ => Err(bad_input(format!("{file}: no integer column `{name}`: not a phcf output file"))),
    }
}

impl Run {
    fn open(dir: &Path) -> Result<Run, Fail> {
        if !dir.is_dir() {
            return Err(bad_input(format!("{}: no such run folder", dir.display())));
        }
        if !dir.join(schema::TIMESERIES_FILE).is_file() {
            return Err(bad_input(format!(
                "{}: not a phcf run folder (no {})",
                dir.display(),
                schema::TIMESERIES_FILE
            )));
        }
        let (ts, meta) = read(dir, schema::TIMESERIES_FILE)?;
        let file = schema::TIMESERIES_FILE;
        let text = meta.get(phcf_output::KEY_SCENARIO).ok_or_else(|| {
            bad_input(format!("{}: no {} metadata", file, phcf_output::KEY_SCENARIO))
        })?;
        let origin = format!("{} ({})", dir.join(file).display(), phcf_output::KEY_SCENARIO);
        let scenario = scenario::parse(text, &origin, &[]).map_err(|e| bad_input(e.to_string()))?;
        let (t, obs) = (f64s(&ts, file, "t")?, strs(&ts, file, "observable")?);
        let (mean, var) = (f64s(&ts, file, "mean")?, f64s(&ts, file, "variance")?);
        let q: Option<Vec<&[f64]>> = ["q05", "q25", "q50", "q75", "q95"]
            .iter()
            .map(|name| match ts.column(name) {
                Some(Column::F64(v)) => Some(v.as_slice()),
                _ => None,
            })
            .collect();
        let mut ensemble: BTreeMap<String, Vec<EnsembleRow>> = BTreeMap::new();
        for i in 0..ts.num_rows() {
            ensemble.entry(obs[i].clone()).or_default().push(EnsembleRow {
                t: t[i],
                mean: mean[i],
                variance: var[i],
                quantiles: q.as_ref().map(|q| [q[0][i], q[1][i], q[2][i], q[3][i], q[4][i]]),
            });
        }
        for rows in ensemble.values_mut() {
            rows.sort_by(|a, b| a.t.total_cmp(&b.t));
        }
        Ok(Run { dir: dir.to_path_buf(), scenario, meta, ensemble })
    }

    /// The exact moments of the scheme at every record time, from the run's uniform start (of
    /// the linearisation for a nonlinear model; none where V has a kink at h*).
    fn theory(&self) -> Result<Transient, String> {
        let s = &self.scenario;
        let lin =
            phcf_theory::Linearisation::of(&s.model).map_err(|k| phcf_theory::kink_note(&k))?;
        let p0 = s.initial_speed.unwrap_or(s.model.uniform_speed());
        Ok(phcf_theory::scheme_transient(lin.model(), &s.grid, p0))
    }

    /// True when `timeseries.parquet` has the quantile columns.
    fn has_quantiles(&self) -> bool {
        self.ensemble.values().flatten().all(|r| r.quantiles.is_some())
    }

    fn ensemble(&self, observable: &str) -> &[EnsembleRow] {
        self.ensemble.get(observable).map_or(&[], Vec::as_slice)
    }

    /// The first line of every title: the regime in the seed's words, and its parameters.
    fn regime(&self) -> String {
        let m = &self.scenario.model;
        match m.control() {
            Control::None => "uncontrolled, γ = 0".to_string(),
            Control::OpenLoop { gamma, speed } => {
                format!("open-loop control uₙ ≡ x = {speed}, γ = {gamma}")
            }
            Control::ClosedLoop { gamma, time_gap, vehicle_length } => format!(
                "closed-loop control uₙ = (Δqₙ − ℓ)/T, γ = {gamma}, T = {time_gap}, \
                 ℓ = {vehicle_length}"
            ),
            Control::Feedback { gamma, function } => match function {
                SpeedFunction::Bando { max_speed, critical_gap, width } => format!(
                    "closed-loop control uₙ = V(Δqₙ), Bando's V, γ = {gamma}, v_max = {max_speed}, \
                     h_c = {critical_gap}, w = {width}"
                ),
                SpeedFunction::Saturated { time_gap, vehicle_length, max_speed } => format!(
                    "closed-loop control uₙ = V(Δqₙ), saturated V, γ = {gamma}, T = {time_gap}, \
                     ℓ = {vehicle_length}, v_max = {max_speed}"
                ),
            },
        }
    }

    /// The parameters and the stability verdict of phcf-theory.
    fn parameters(&self) -> String {
        let s = &self.scenario;
        let m = &s.model;
        let st = phcf_theory::stability(m);
        let verdict = if !st.stable {
            let suff = st
                .sufficient
                .map_or(String::new(), |c| format!(", γT + 2(αT)² = {} ≤ 2", round(c.value, 4)));
            format!("unstable: max Re λ = {}{suff}", round(st.max_re_lambda, 5))
        } else if st.mean_speed_converges {
            format!("stable: max Re λ = {}", round(st.max_re_lambda, 5))
        } else {
            format!(
                "deviations stable (max Re λ = {}), p̄ a Brownian motion",
                round(st.max_re_lambda, 5)
            )
        };
        let barrier = match m.potential() {
            Potential::Quadratic => String::new(),
            Potential::LogBarrier { barrier, contact } => {
                format!(", log barrier κ = {barrier}, d = {contact}")
            }
        };
        format!(
            "scenario {}: N = {}, L = {}, α = {}{barrier}, β = {}, σ = {}, δt = {}; {} replicas, \
             seed {}; {verdict}",
            s.name,
            m.vehicles(),
            m.length(),
            m.alpha(),
            m.beta(),
            m.sigma(),
            s.grid.dt(),
            s.replicas,
            s.seed
        )
    }

    fn version(&self) -> &str {
        self.meta.get(phcf_output::KEY_VERSION).map_or("?", String::as_str)
    }
}

fn round(x: f64, digits: i32) -> f64 {
    let f = 10f64.powi(digits);
    (x * f).round() / f
}

/// The trajectories of one replica, per vehicle: (t, position, speed) in time order.
struct Trajectories {
    replica: u64,
    vehicles: Vec<Vec<(f64, f64, f64)>>,
}

impl Trajectories {
    fn read(run: &Run, replica: u64) -> Result<Trajectories, Fail> {
        let file = schema::TRAJECTORIES_FILE;
        if !run.dir.join(file).is_file() {
            return Err(no_file(run, file, "--trajectories K", "the space-time diagram"));
        }
        let (t, _) = read(&run.dir, file)?;
        let reps = u64s(&t, file, "replica")?;
        let veh = u64s(&t, file, "vehicle")?;
        let (ts, pos, speed) =
            (f64s(&t, file, "t")?, f64s(&t, file, "position")?, f64s(&t, file, "speed")?);
        let kept = reps.iter().max().map_or(0, |&m| m + 1);
        let n = run.scenario.model.vehicles();
        let mut vehicles = vec![Vec::new(); n];
        for i in (0..t.num_rows()).filter(|&i| reps[i] == replica) {
            let v = veh[i] as usize;
            if !(1..=n).contains(&v) {
                return Err(bad_input(format!("{file}: vehicle {v} outside 1..={n}")));
            }
            vehicles[v - 1].push((ts[i], pos[i], speed[i]));
        }
        if t.num_rows() == 0 {
            return Err(bad_input(format!(
                "--replica {replica}: {} holds no trajectories (a shard keeps only its own \
                 replicas): plot the folder of the run or shard that holds replica {replica}, \
                 or run with --trajectories {}",
                run.dir.join(file).display(),
                replica + 1
            )));
        }
        if vehicles[0].is_empty() {
            return Err(bad_input(format!(
                "--replica {replica}: {} holds the trajectories of replicas 0..{kept}: pass a \
                 replica below {kept} or run with --trajectories {}",
                run.dir.join(file).display(),
                replica + 1
            )));
        }
        for v in &mut vehicles {
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        Ok(Trajectories { replica, vehicles })
    }
}

/// The observables of one replica from `replicas.parquet`.
struct Series {
    replica: u64,
    t: Vec<f64>,
    mean_speed: Vec<f64>,
    speed_variance: Vec<f64>,
    vehicle_speed: Vec<f64>,
}

impl Series {
    /// From `replicas.parquet`, else from the trajectories of the replica.
    fn read(run: &Run, replica: u64) -> Result<Series, Fail> {
        let file = schema::REPLICAS_FILE;
        if !run.dir.join(file).is_file() {
            let traj = run.dir.join(schema::TRAJECTORIES_FILE).is_file();
            return match Trajectories::read(run, replica) {
                Ok(tr) => Ok(Series::of_trajectories(&tr)),
                Err(e) if traj => Err(e),
                Err(_) => Err(bad_input(format!(
                    "{}: no {file} nor {}: run with --per-replica or --trajectories {} to draw \
                     the time series of replica {replica}",
                    run.dir.display(),
                    schema::TRAJECTORIES_FILE,
                    replica + 1
                ))),
            };
        }
        let (t, _) = read(&run.dir, file)?;
        let reps = u64s(&t, file, "replica")?;
        let cols = [
            f64s(&t, file, "t")?,
            f64s(&t, file, "mean_speed")?,
            f64s(&t, file, "speed_variance")?,
            f64s(&t, file, "vehicle_speed")?,
        ];
        let mut rows: Vec<[f64; 4]> = (0..t.num_rows())
            .filter(|&i| reps[i] == replica)
            .map(|i| [cols[0][i], cols[1][i], cols[2][i], cols[3][i]])
            .collect();
        if rows.is_empty() {
            return Err(bad_input(format!(
                "--replica {replica}: not in {}",
                run.dir.join(file).display()
            )));
        }
        rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let col = |k: usize| rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
        Ok(Series {
            replica,
            t: col(0),
            mean_speed: col(1),
            speed_variance: col(2),
            vehicle_speed: col(3),
        })
    }

    /// p̄ = (1/N) Σ pₙ, V = (1/(N − 1)) Σ (pₙ − p̄)² and p₁ at every record time of a kept
    /// trajectory (DESIGN.md, the observables; the engine's values up to rounding).
    fn of_trajectories(tr: &Trajectories) -> Series {
        let n = tr.vehicles.len();
        let records = tr.vehicles.iter().map(Vec::len).min().unwrap_or(0);
        let mut s = Series {
            replica: tr.replica,
            t: Vec::with_capacity(records),
            mean_speed: Vec::with_capacity(records),
            speed_variance: Vec::with_capacity(records),
            vehicle_speed: Vec::with_capacity(records),
        };
        for k in 0..records {
            let speeds = tr.vehicles.iter().map(|v| v[k].2);
            let mean = speeds.clone().sum::<f64>() / n as f64;
            let var = speeds.map(|p| (p - mean) * (p - mean)).sum::<f64>() / (n as f64 - 1.0);
            s.t.push(tr.vehicles[0][k].0);
            s.mean_speed.push(mean);
            s.speed_variance.push(var);
            s.vehicle_speed.push(tr.vehicles[0][k].2);
        }
        s
    }
}

/// One histogram of `histograms.parquet`: (bin_lo, bin_hi, density) per bin.
struct Histogram {
    bins: Vec<(f64, f64, f64)>,
    count: u64,
}

/// The final-time histograms, and the KS distance of p̄ from `summary.parquet` if present.
struct Histograms {
    by_observable: BTreeMap<String, Histogram>,
    ks: Option<(f64, f64)>,
}

impl Histograms {
    fn read(run: &Run) -> Result<Histograms, Fail> {
        let file = schema::HISTOGRAMS_FILE;
        if !run.dir.join(file).is_file() {
            return Err(no_file(run, file, "a current phcf", "the limit laws"));
        }
        let (t, _) = read(&run.dir, file)?;
        let obs = strs(&t, file, "observable")?;
        let (lo, hi) = (f64s(&t, file, "bin_lo")?, f64s(&t, file, "bin_hi")?);
        let dens = f64s(&t, file, "density")?;
        let count = u64s(&t, file, "count")?;
        let mut by_observable: BTreeMap<String, Histogram> = BTreeMap::new();
        for i in 0..t.num_rows() {
            let h = by_observable
                .entry(obs[i].clone())
                .or_insert_with(|| Histogram { bins: Vec::new(), count: 0 });
            h.bins.push((lo[i], hi[i], dens[i]));
            h.count += count[i];
        }
        let ks = if run.dir.join(schema::SUMMARY_FILE).is_file() {
            let file = schema::SUMMARY_FILE;
            let (s, _) = read(&run.dir, file)?;
            let q = strs(&s, file, "quantity")?;
            let (est, se) = (f64s(&s, file, "estimate")?, f64s(&s, file, "std_error")?);
            q.iter().position(|q| q == "mean_speed_ks").map(|i| (est[i], se[i]))
        } else {
            None
        };
        Ok(Histograms { by_observable, ks })
    }
}

// ---------------------------------------------------------------------------------------------
// Drawing

/// DejaVu Sans, embedded: the figures render the same on any machine, with or without fonts.
pub(crate) fn register_fonts() -> Result<(), Fail> {
    let bad = |_| Fail::Run("phcf plot: the embedded DejaVu Sans font does not load".into());
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(bad)?;
    plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold())
        .map_err(bad)?;
    Ok(())
}

type Area<DB> = DrawingArea<DB, Shift>;

/// A figure that draws itself on any plotters backend.
trait Draw {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, tx: Tx) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Renders one figure as PNG and SVG into `out`, each under a temporary name then renamed.
fn save(
    out: &Path,
    figure: Figure,
    size: (u32, u32),
    fig: &impl Draw,
) -> Result<Vec<PathBuf>, Fail> {
    let name = figure.name();
    let fail = |e: Box<dyn Error>| Fail::Io(format!("{name}: {e}"));
    let mut rgb = vec![255u8; 3 * size.0 as usize * size.1 as usize];
    (|| -> DrawResult {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        fig.draw(&root, Tx { bitmap: true })?;
        root.present()?;
        Ok(())
    })()
    .map_err(fail)?;
    let png = encode_png(&rgb, size).map_err(|e| fail(e.into()))?;
    let mut svg = String::new();
    (|| -> DrawResult {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE)?;
        fig.draw(&root, Tx { bitmap: false })?;
        root.present()?;
        Ok(())
    })()
    .map_err(fail)?;
    write_figure(out, name, png, svg)
}

/// Writes `name.png` and `name.svg` into `out`, each under a temporary name then renamed, so a
/// reader never sees half a file.
pub(crate) fn write_figure(
    out: &Path,
    name: &str,
    png: Vec<u8>,
    svg: String,
) -> Result<Vec<PathBuf>, Fail> {
    let mut written = Vec::new();
    for (ext, bytes) in [("png", png), ("svg", svg.into_bytes())] {
        let path = out.join(format!("{name}.{ext}"));
        let tmp = out.join(format!(".{name}.{}.partial.{ext}", std::process::id()));
        std::fs::write(&tmp, bytes).map_err(|e| Fail::Io(format!("{}: {e}", tmp.display())))?;
        rename(&tmp, &path)?;
        written.push(path);
    }
    Ok(written)
}

/// An 8-bit RGB PNG, compressed harder than plotters' own encoder does (figures for a README
/// stay small).
pub(crate) fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::High);
    let mut writer = enc.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(out)
}

fn rename(from: &Path, to: &Path) -> Result<(), Fail> {
    std::fs::rename(from, to).map_err(|e| {
        let _ = std::fs::remove_file(from);
        Fail::Io(format!("{}: {e}", to.display()))
    })
}

/// Text for one backend. plotters' bitmap text places every glyph at the left edge of its
/// bounding box, so a combining mark (the macron of p̄) lands after its base letter; for the
/// bitmap the mark is put first, where it is drawn over the letter. SVG text is left as is.
#[derive(Clone, Copy)]
struct Tx {
    bitmap: bool,
}

impl Tx {
    fn s(self, text: &str) -> String {
        if !self.bitmap {
            return text.to_string();
        }
        let mut out: Vec<char> = Vec::with_capacity(text.len());
        for c in text.chars() {
            match out.last() {
                Some(&base) if ('\u{300}'..='\u{36f}').contains(&c) => {
                    out.pop();
                    out.push(c);
                    out.push(base);
                }
                _ => out.push(c),
            }
        }
        out.into_iter().collect()
    }
}

const FONT: &str = "sans-serif";
const TITLE: (&str, u32) = (FONT, 22);
const SUBTITLE: (&str, u32) = (FONT, 16);
const LABEL: (&str, u32) = (FONT, 16);
const TICK: (&str, u32) = (FONT, 14);
const REPLICA: RGBColor = RGBColor(31, 90, 180);
const ENSEMBLE: RGBColor = RGBColor(20, 20, 20);
const BAND: RGBColor = RGBColor(120, 150, 200);
const THEORY: RGBColor = RGBColor(210, 30, 30);

/// A tick label: at most 4 decimals, no trailing zeros.
fn tick(v: &f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".to_string() } else { s.to_string() }
}

/// Two title lines at the top of `root`; returns the area below them.
fn titled<DB: DrawingBackend>(
    root: &Area<DB>,
    tx: Tx,
    line1: &str,
    line2: &str,
) -> Result<Area<DB>, Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let (top, rest) = root.split_vertically(64);
    let w = top.dim_in_pixel().0 as i32;
    let centred = |(family, size): (&'static str, u32)| {
        TextStyle::from((family, size).into_font()).pos(Pos::new(HPos::Center, VPos::Top))
    };
    top.draw(&Text::new(tx.s(line1), (w / 2, 8), centred(TITLE)))?;
    top.draw(&Text::new(tx.s(line2), (w / 2, 39), centred(SUBTITLE)))?;
    Ok(rest)
}

/// How a legend entry is drawn.
enum Swatch {
    Band(RGBAColor),
    Line(RGBColor, u32),
    Dashed(RGBColor, u32, i32, i32),
}

/// A one-row legend centred in `area`.
fn legend_row<DB: DrawingBackend>(
    area: &Area<DB>,
    tx: Tx,
    entries: &[(Swatch, String)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let style = TextStyle::from(TICK.into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let (gap, swatch) = (28, 26);
    let widths: Vec<i32> = entries
        .iter()
        .map(|(_, t)| area.estimate_text_size(&tx.s(t), &style).map_or(100, |(w, _)| w as i32))
        .collect();
    let total: i32 =
        widths.iter().map(|w| w + swatch + 6).sum::<i32>() + gap * (entries.len() as i32 - 1);
    let (w, h) = area.dim_in_pixel();
    let (mut x, y) = (((w as i32) - total).max(0) / 2, h as i32 / 2);
    for ((sw, text), tw) in entries.iter().zip(widths) {
        match sw {
            Swatch::Band(c) => {
                area.draw(&Rectangle::new([(x, y - 6), (x + swatch, y + 6)], c.filled()))?
            }
            Swatch::Line(c, width) => {
                area.draw(&PathElement::new(vec![(x, y), (x + swatch, y)], c.stroke_width(*width)))?
            }
            Swatch::Dashed(c, width, dash, space) => area.draw(&DashedPathElement::new(
                vec![(x, y), (x + swatch, y)],
                *dash,
                *space,
                c.stroke_width(*width),
            ))?,
        }
        area.draw(&Text::new(tx.s(text), (x + swatch + 6, y), style.clone()))?;
        x += swatch + 6 + tw + gap;
    }
    Ok(())
}

/// Splits a series at non-finite values into drawable pieces.
fn pieces(t: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for (&t, &y) in t.iter().zip(y) {
        if t.is_finite() && y.is_finite() {
            out.last_mut().expect("non-empty").push((t, y));
        } else if !out.last().expect("non-empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|p| !p.is_empty());
    out
}

/// The range [lo, hi] of the finite values, widened by 5 % (and never empty).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 * lo.abs().max(1.0) };
    (lo - pad, hi + pad)
}

/// The q-quantile of the finite values (nearest rank).
fn quantile(values: &mut Vec<f64>, q: f64) -> f64 {
    values.retain(|v| v.is_finite());
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    values[((values.len() - 1) as f64 * q).round() as usize]
}

/// The speed colour map: red (slow) through orange, yellow and green to blue (fast).
fn speed_colour(x: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 7] = [
        (165, 0, 38),
        (230, 85, 30),
        (240, 170, 30),
        (170, 200, 60),
        (50, 160, 110),
        (40, 110, 185),
        (45, 35, 140),
    ];
    let x = if x.is_finite() { x.clamp(0.0, 1.0) } else { 0.0 };
    let s = x * (STOPS.len() - 1) as f64;
    let i = (s.floor() as usize).min(STOPS.len() - 2);
    let f = s - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The trajectory of one vehicle as polylines of one colour level each: every `stride` records
/// a segment coloured by the level of the mean recorded speed along it, joined to the previous
/// one when the level is the same. A jump of more than `wrap` between records is a lap of the
/// ring, not a move, and breaks the line, as do non-finite values.
fn polylines(
    v: &[(f64, f64, f64)],
    stride: usize,
    wrap: f64,
    level: impl Fn(f64) -> usize,
) -> Vec<(usize, Vec<(f64, f64)>)> {
    let finite = |r: &(f64, f64, f64)| r.0.is_finite() && r.1.is_finite() && r.2.is_finite();
    let breaks =
        |k: usize| !(finite(&v[k]) && finite(&v[k + 1])) || (v[k + 1].1 - v[k].1).abs() >= wrap;
    let mut lines: Vec<(usize, Vec<(f64, f64)>)> = Vec::new();
    let mut i = 0;
    while i + 1 < v.len() {
        let j = (i + stride).min(v.len() - 1);
        let cut = (i..j).find(|&k| breaks(k));
        let end = cut.unwrap_or(j);
        if end > i {
            let mean = v[i..=end].iter().map(|r| r.2).sum::<f64>() / (end - i + 1) as f64;
            let (k, start, stop) = (level(mean), (v[i].0, v[i].1), (v[end].0, v[end].1));
            match lines.last_mut() {
                Some((last, pts)) if *last == k && pts.last() == Some(&start) => pts.push(stop),
                _ => lines.push((k, vec![start, stop])),
            }
        }
        i = if cut.is_some() { end + 1 } else { j };
    }
    lines
}

/// Figure 1: the upper panels of the seed's figures.
struct SpaceTime<'a> {
    run: &'a Run,
    tr: &'a Trajectories,
}

impl Draw for SpaceTime<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, tx: Tx) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (run, tr) = (self.run, self.tr);
        let s = &run.scenario;
        let length = s.model.length();
        let horizon = s.grid.horizon();
        let body = titled(
            root,
            tx,
            &format!("Trajectories of replica {} on the ring: {}", tr.replica, run.regime()),
            &run.parameters(),
        )?;
        let (plot, bar) = body.split_horizontally(body.dim_in_pixel().0 - 110);
        let mut speeds: Vec<f64> = tr.vehicles.iter().flatten().map(|r| r.2).collect();
        let (lo, hi) = (quantile(&mut speeds, 0.005), quantile(&mut speeds, 0.995));
        let (lo, hi) = if hi > lo { (lo, hi) } else { (lo - 0.5, lo + 0.5) };
        // 24 levels of colour: a discrete scale reads as well and compresses three times better.
        const LEVELS: usize = 24;
        let level =
            |v: f64| (((v - lo) / (hi - lo) * LEVELS as f64).max(0.0) as usize).min(LEVELS - 1);
        let shade = |k: usize| speed_colour(k as f64 / (LEVELS - 1) as f64);

        let mut chart = ChartBuilder::on(&plot)
            .margin(10)
            .margin_right(20)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(0.0..horizon, 0.0..length)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(tx.s("time t (model time units)"))
            .y_desc(tx.s("position qₙ mod L (model length units)"))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style(LABEL)
            .label_style(TICK)
            .draw()?;
        // About one segment per two pixel columns and vehicle.
        let records = tr.vehicles[0].len().max(2);
        let stride = records.div_ceil(550).max(1);
        let wrap = 0.5 * length;
        for v in &tr.vehicles {
            chart.draw_series(
                polylines(v, stride, wrap, level)
                    .into_iter()
                    .map(|(k, pts)| PathElement::new(pts, shade(k).stroke_width(2))),
            )?;
        }

        // The colour bar.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(10)
            .margin_bottom(55)
            .margin_right(12)
            .y_label_area_size(62)
            .build_cartesian_2d(0.0..1.0, lo..hi)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(tx.s("speed pₙ"))
            .y_label_formatter(&tick)
            .axis_desc_style(LABEL)
            .label_style(TICK)
            .draw()?;
        let step = (hi - lo) / LEVELS as f64;
        cb.draw_series((0..LEVELS).map(|k| {
            let a = lo + step * k as f64;
            Rectangle::new([(0.0, a), (1.0, a + step)], shade(k).filled())
        }))?;
        Ok(())
    }
}

/// Figure 2: the lower panels of the seed's figures.
struct TimeSeries<'a> {
    run: &'a Run,
    s: &'a Series,
    theory: &'a Transient,
}

/// One panel of the time-series figure.
struct Panel<'a> {
    title: &'a str,
    y_desc: &'a str,
    observable: &'a str,
    replica: &'a [f64],
    theory_mean: &'a [f64],
    /// Var of the observable under the scheme, for a ± 2 sd band, where it is known.
    theory_variance: Option<&'a [f64]>,
}

impl Draw for TimeSeries<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, tx: Tx) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (run, s, th) = (self.run, self.s, self.theory);
        let body = titled(
            root,
            tx,
            &format!("Replica {}, the ensemble and the theory: {}", s.replica, run.regime()),
            &run.parameters(),
        )?;
        let (strip, body) = body.split_vertically(30);
        let replicas = run.scenario.replicas;
        let mut legend = if run.has_quantiles() {
            vec![
                (Swatch::Band(BAND.mix(0.25)), format!("5–95 % of {replicas} replicas")),
                (Swatch::Band(BAND.mix(0.6)), "25–75 %".to_string()),
            ]
        } else {
            vec![(
                Swatch::Band(BAND.mix(0.35)),
                format!("ensemble mean ± 2 sd across {replicas} replicas"),
            )]
        };
        legend.extend([
            (Swatch::Line(ENSEMBLE, 1), "ensemble mean".to_string()),
            (Swatch::Line(REPLICA, 2), format!("replica {}", s.replica)),
            (Swatch::Dashed(THEORY, 2, 8, 5), "theory: expectation under the scheme".into()),
            (Swatch::Dashed(THEORY, 1, 2, 4), "theory: expectation ± 2 sd".into()),
        ]);
        legend_row(&strip, tx, &legend)?;
        let panels = [
            Panel {
                title: "mean speed p̄(t) = (1/N) Σ pₙ",
                y_desc: "p̄",
                observable: "mean_speed",
                replica: &s.mean_speed,
                theory_mean: &th.mean_speed,
                theory_variance: Some(&th.mean_speed_variance),
            },
            Panel {
                title: "speed variance V(t) = (1/(N − 1)) Σ (pₙ − p̄)²",
                y_desc: "V",
                observable: "speed_variance",
                replica: &s.speed_variance,
                theory_mean: &th.speed_variance,
                theory_variance: None,
            },
            Panel {
                title: "speed of vehicle 1, p₁(t)",
                y_desc: "p₁",
                observable: "vehicle_speed",
                replica: &s.vehicle_speed,
                theory_mean: &th.mean_speed,
                theory_variance: Some(&th.vehicle_speed_variance),
            },
        ];
        let areas = body.split_evenly((panels.len(), 1));
        for (p, area) in panels.iter().zip(&areas) {
            self.panel(area, tx, p)?;
        }
        Ok(())
    }
}

impl TimeSeries<'_> {
    fn panel<DB: DrawingBackend>(&self, area: &Area<DB>, tx: Tx, p: &Panel) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (run, s, th) = (self.run, self.s, self.theory);
        let horizon = run.scenario.grid.horizon();
        let ens = run.ensemble(p.observable);
        let sd = |v: f64| if v.is_finite() && v >= 0.0 { v.sqrt() } else { f64::NAN };
        // The bands of the ensemble, (lower, upper, opacity), widest first: the 5–95 % and
        // 25–75 % quantiles across replicas, or mean ± 2 sd in folders without quantiles.
        let bands: Vec<(Curve, Curve, f64)> = if run.has_quantiles() {
            let q = |k: usize| -> Vec<(f64, f64)> {
                ens.iter().map(|r| (r.t, r.quantiles.map_or(f64::NAN, |q| q[k]))).collect()
            };
            vec![(q(0), q(4), 0.25), (q(1), q(3), 0.45)]
        } else {
            let lo = ens.iter().map(|r| (r.t, r.mean - 2.0 * sd(r.variance))).collect();
            let hi = ens.iter().map(|r| (r.t, r.mean + 2.0 * sd(r.variance))).collect();
            vec![(lo, hi, 0.35)]
        };
        let theory_band: Option<(Vec<f64>, Vec<f64>)> = p.theory_variance.map(|var| {
            let up = p.theory_mean.iter().zip(var).map(|(m, v)| m + 2.0 * sd(*v)).collect();
            let down = p.theory_mean.iter().zip(var).map(|(m, v)| m - 2.0 * sd(*v)).collect();
            (up, down)
        });
        let mut all: Vec<f64> = p.replica.to_vec();
        for (lo, hi, _) in &bands {
            all.extend(lo.iter().chain(hi).map(|r| r.1));
        }
        all.extend(p.theory_mean);
        if let Some((up, down)) = &theory_band {
            all.extend(up.iter().chain(down));
        }
        let (ylo, yhi) = range(all.into_iter());

        let mut chart = ChartBuilder::on(area)
            .caption(tx.s(p.title), LABEL)
            .margin(8)
            .margin_right(20)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..horizon, ylo..yhi)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.08))
            .x_desc(tx.s("time t (model time units)"))
            .y_desc(tx.s(p.y_desc))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style(LABEL)
            .label_style(TICK)
            .draw()?;

        // The bands of the ensemble (none where a bound is NaN: mean ± 2 sd with fewer than two
        // replicas counting, or no replica left).
        let finite = |r: &(f64, f64)| r.0.is_finite() && r.1.is_finite();
        for (lo, hi, opacity) in &bands {
            if !lo.is_empty() && lo.iter().chain(hi).all(finite) {
                let poly: Vec<(f64, f64)> =
                    lo.iter().copied().chain(hi.iter().rev().copied()).collect();
                let fill = BAND.mix(*opacity).filled();
                chart.draw_series(std::iter::once(Polygon::new(poly, fill)))?;
            }
        }
        let line = |t: &[f64], y: &[f64], style: ShapeStyle| {
            pieces(t, y)
                .into_iter()
                .map(move |pts| PathElement::new(pts, style))
                .collect::<Vec<_>>()
        };
        let dashed = |y: &[f64], dash: i32, space: i32, width: u32| {
            pieces(&th.times, y)
                .into_iter()
                .map(|pts| DashedPathElement::new(pts, dash, space, THEORY.stroke_width(width)))
                .collect::<Vec<_>>()
        };
        let ens_t: Vec<f64> = ens.iter().map(|r| r.t).collect();
        let ens_m: Vec<f64> = ens.iter().map(|r| r.mean).collect();
        chart.draw_series(line(&s.t, p.replica, REPLICA.stroke_width(1)))?;
        chart.draw_series(line(&ens_t, &ens_m, ENSEMBLE.stroke_width(1)))?;
        if let Some((up, down)) = &theory_band {
            chart.draw_series(dashed(down, 2, 4, 1))?;
            chart.draw_series(dashed(up, 2, 4, 1))?;
        }
        chart.draw_series(dashed(p.theory_mean, 8, 5, 2))?;
        Ok(())
    }
}

/// Figure 3: the limit laws at the horizon.
struct LimitLaws<'a> {
    run: &'a Run,
    h: &'a Histograms,
    theory: &'a Transient,
}

impl Draw for LimitLaws<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, tx: Tx) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (run, th) = (self.run, self.theory);
        let m = &run.scenario.model;
        let horizon = run.scenario.grid.horizon();
        let body = titled(
            root,
            tx,
            &format!(
                "Distributions at the horizon t = {horizon} and their Gaussian laws: {}",
                run.regime()
            ),
            &run.parameters(),
        )?;
        let last = th.times.len().saturating_sub(1);
        let at = |v: &[f64]| v.get(last).copied().unwrap_or(f64::NAN);
        let ks = self.h.ks.map_or(String::new(), |(d, c)| {
            format!(": KS distance {d:.3} (1 % critical value {c:.3})")
        });
        let panels = [
            (
                "mean_speed",
                format!("mean speed p̄{ks}"),
                "p̄",
                at(&th.mean_speed),
                at(&th.mean_speed_variance),
            ),
            (
                "speed_deviation",
                "speed deviations pₙ − p̄, all vehicles".to_string(),
                "pₙ − p̄",
                0.0,
                at(&th.relative_speed_variance),
            ),
            (
                "gap",
                "gaps Δqₙ, all vehicles".to_string(),
                "Δqₙ",
                m.mean_gap(),
                at(&th.vehicle_gap_variance),
            ),
        ];
        let areas = body.split_evenly((1, panels.len()));
        for ((obs, title, x_desc, mean, var), area) in panels.iter().zip(&areas) {
            let Some(h) = self.h.by_observable.get(*obs) else { continue };
            let sd = var.sqrt();
            let filled: Vec<&(f64, f64, f64)> = h.bins.iter().filter(|b| b.2 > 0.0).collect();
            let (xlo, xhi) = if sd.is_finite() && sd > 0.0 {
                let (lo, hi) = range(filled.iter().flat_map(|b| [b.0, b.1]));
                (lo.min(mean - 4.0 * sd), hi.max(mean + 4.0 * sd))
            } else {
                range(h.bins.iter().flat_map(|b| [b.0, b.1]))
            };
            // The Gaussian density N(m, s²) of the scheme at the horizon (phcf-theory).
            let pdf = |x: f64| {
                let z = (x - mean) / sd;
                (-0.5 * z * z).exp() / (sd * (2.0 * std::f64::consts::PI).sqrt())
            };
            let curve: Vec<(f64, f64)> = (0..=400)
                .map(|k| xlo + (xhi - xlo) * f64::from(k) / 400.0)
                .map(|x| (x, pdf(x)))
                .filter(|p| p.1.is_finite())
                .collect();
            let ytop = h
                .bins
                .iter()
                .map(|b| b.2)
                .chain(curve.iter().map(|p| p.1))
                .filter(|y| y.is_finite())
                .fold(0.0, f64::max);
            let ytop = if ytop > 0.0 { 1.25 * ytop } else { 1.0 };
            let mut chart = ChartBuilder::on(area)
                .caption(tx.s(title), TICK)
                .margin(10)
                .margin_right(18)
                .x_label_area_size(45)
                .y_label_area_size(65)
                .build_cartesian_2d(xlo..xhi, 0.0..ytop)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(tx.s(x_desc))
                .y_desc("probability density")
                .x_label_formatter(&tick)
                .y_label_formatter(&tick)
                .axis_desc_style(LABEL)
                .label_style(TICK)
                .draw()?;
            chart
                .draw_series(
                    h.bins
                        .iter()
                        .filter(|b| b.2.is_finite())
                        .map(|b| Rectangle::new([(b.0, 0.0), (b.1, b.2)], BAND.mix(0.6).filled())),
                )?
                .label(format!("histogram, {} values", h.count))
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], BAND.mix(0.6).filled())
                });
            chart
                .draw_series(std::iter::once(PathElement::new(curve, THEORY.stroke_width(2))))?
                .label(format!("theory N({}, {}²)", round(*mean, 4), round(sd, 4)))
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], THEORY.stroke_width(2))
                });
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.3))
                .label_font(TICK)
                .draw()?;
        }
        let (w, h) = root.dim_in_pixel();
        root.draw(&Text::new(
            format!("phcf {}", run.version()),
            (w as i32 - 80, h as i32 - 18),
            (FONT, 12).into_font().color(&BLACK.mix(0.4)),
        ))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_time_series_of_a_trajectory_are_the_observables_of_its_speeds() {
        // Three vehicles, two record times; speeds (1, 2, 6) and (0, 0, 3):
        // p̄ = 3 and 1, V = ((−2)² + (−1)² + 3²)/2 = 7 and (1 + 1 + 4)/2 = 3, p₁ = 1 and 0.
        let at = |t: f64, p: f64| (t, 0.0, p);
        let tr = Trajectories {
            replica: 4,
            vehicles: vec![
                vec![at(0.0, 1.0), at(0.5, 0.0)],
                vec![at(0.0, 2.0), at(0.5, 0.0)],
                vec![at(0.0, 6.0), at(0.5, 3.0)],
            ],
        };
        let s = Series::of_trajectories(&tr);
        assert_eq!(s.replica, 4);
        assert_eq!(s.t, [0.0, 0.5]);
        assert_eq!(s.mean_speed, [3.0, 1.0]);
        assert_eq!(s.speed_variance, [7.0, 3.0]);
        assert_eq!(s.vehicle_speed, [1.0, 0.0]);
    }
}
