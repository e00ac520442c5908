//! Reading a run folder: its scenario (the `phcf.scenario` metadata of `timeseries.parquet`),
//! the ensemble's time series, and the typed columns of its Parquet files, with the messages
//! that say which file or column is missing.

use crate::error::{PlotError, bad_input};
use phcf_core::{Control, Potential, SpeedFunction};
use phcf_output::{Column, Table, read_table, schema};
use phcf_scenario::{self as scenario, Scenario};
use phcf_theory::Transient;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The reason a figure cannot be drawn from `run`: its file is missing.
pub(crate) fn no_file(run: &Run, file: &str, how: &str, what: &str) -> PlotError {
    bad_input(format!("{}: no {file}: run with {how} to draw {what}", run.dir.display()))
}

/// A run folder: its scenario (from the `phcf.scenario` metadata) and its ensemble time series.
pub(crate) struct Run {
    pub(crate) dir: PathBuf,
    pub(crate) scenario: Scenario,
    meta: BTreeMap<String, String>,
    /// `timeseries.parquet` by observable, per record.
    ensemble: BTreeMap<String, Vec<EnsembleRow>>,
}

/// One row of `timeseries.parquet`.
#[derive(Clone, Copy)]
pub(crate) struct EnsembleRow {
    pub(crate) t: f64,
    pub(crate) mean: f64,
    pub(crate) variance: f64,
    /// q05, q25, q50, q75, q95 (None in folders written before the quantile columns).
    pub(crate) quantiles: Option<[f64; 5]>,
}

pub(crate) fn read(dir: &Path, file: &str) -> Result<(Table, BTreeMap<String, String>), PlotError> {
    read_table(&dir.join(file)).map_err(|e| bad_input(format!("{}: {e}", dir.join(file).display())))
}

pub(crate) fn f64s<'a>(t: &'a Table, file: &str, name: &str) -> Result<&'a [f64], PlotError> {
    match t.column(name) {
        Some(Column::F64(v)) => Ok(v),
        _ => Err(bad_input(format!("{file}: no f64 column `{name}`: not a phcf output file"))),
    }
}

pub(crate) fn strs<'a>(t: &'a Table, file: &str, name: &str) -> Result<&'a [String], PlotError> {
    match t.column(name) {
        Some(Column::Utf8(v)) => Ok(v),
        _ => Err(bad_input(format!("{file}: no string column `{name}`: not a phcf output file"))),
    }
}

pub(crate) fn u64s(t: &Table, file: &str, name: &str) -> Result<Vec<u64>, PlotError> {
    match t.column(name) {
        Some(Column::U64(v)) => Ok(v.clone()),
        Some(Column::U32(v)) => Ok(v.iter().map(|&x| u64::from(x)).collect()),
        _ => Err(bad_input(format!("{file}: no integer column `{name}`: not a phcf output file"))),
    }
}

impl Run {
    pub(crate) fn open(dir: &Path) -> Result<Run, PlotError> {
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
    pub(crate) fn theory(&self) -> Result<Transient, String> {
        let s = &self.scenario;
        // A mixed fleet: the dense theory at its equilibrium (phcf_theory::mixed).
        if let Some(f) = s.fleet.as_ref().filter(|f| !f.is_homogeneous()) {
            use phcf_theory::mixed::{Clock, Ring};
            let ring = Ring::of(&s.model, f, s.initial_speed).map_err(|e| e.to_string())?;
            let start = phcf_core::State::fleet_start(&s.model, f, s.initial_speed, s.perturbation)
                .map_err(|e| e.to_string())?;
            let clock = Clock::EulerMaruyama { dt: s.grid.dt() };
            return Ok(ring.transient(clock, &s.grid, start.gaps(), start.speeds()));
        }
        let lin = phcf_theory::linearisation::Linearisation::of(&s.model)
            .map_err(|k| phcf_theory::linearisation::kink_note(&k))?;
        let p0 = s.initial_speed.unwrap_or(s.model.uniform_speed());
        Ok(phcf_theory::euler_maruyama::transient(lin.model(), &s.grid, p0))
    }

    /// True when `timeseries.parquet` has the quantile columns.
    pub(crate) fn has_quantiles(&self) -> bool {
        self.ensemble.values().flatten().all(|r| r.quantiles.is_some())
    }

    pub(crate) fn ensemble(&self, observable: &str) -> &[EnsembleRow] {
        self.ensemble.get(observable).map_or(&[], Vec::as_slice)
    }

    /// The first line of every title: the regime in the seed's words, and its parameters.
    pub(crate) fn regime(&self) -> String {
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
                SpeedFunction::Tanh { v1, v2, c1, c2, l_c } => format!(
                    "closed-loop control uₙ = V(Δqₙ), V = V1 + V2 tanh(C1 (h − l_c) − C2), \
                     γ = {gamma}, V1 = {v1}, V2 = {v2}, C1 = {c1}, C2 = {c2}, l_c = {l_c}"
                ),
                SpeedFunction::Cosine { max_speed, h_st, h_go } => format!(
                    "closed-loop control uₙ = V(Δqₙ), cosine V, γ = {gamma}, v_max = {max_speed}, \
                     h_st = {h_st}, h_go = {h_go}"
                ),
            },
        }
    }

    /// The parameters and the stability verdict of phcf-theory.
    pub(crate) fn parameters(&self) -> String {
        let s = &self.scenario;
        let m = &s.model;
        let st = phcf_theory::continuous::stability(m);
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

    pub(crate) fn version(&self) -> &str {
        self.meta.get(phcf_output::KEY_VERSION).map_or("?", String::as_str)
    }
}

pub(crate) fn round(x: f64, digits: i32) -> f64 {
    let f = 10f64.powi(digits);
    (x * f).round() / f
}
