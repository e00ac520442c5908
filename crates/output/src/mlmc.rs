//! The tables of `phcf mlmc`: `mlmc.parquet` (one row per ε and level) and its
//! `summary.parquet` (one row per ε).

use crate::{Column, Table};
use phcf_ensemble::mlmc::{Estimate, LevelSums, Options, Problem, TestReport, consistency};
use serde_json::json;

/// The name of the per-level file of `phcf mlmc`.
pub const MLMC_FILE: &str = "mlmc.parquet";

/// The rows of `mlmc.parquet` and `summary.parquet`: the convergence test's levels (if it
/// ran), then per ε its levels and its estimate beside `theory` and the standard Monte-Carlo
/// cost (the test's, else [`Estimate::standard_cost`] with `theta`).
pub fn mlmc_rows<'a>(
    p: &Problem,
    test: Option<&TestReport>,
    estimates: &'a [Estimate],
    theory: Option<f64>,
    theta: f64,
) -> (Vec<MlmcLevel>, Vec<MlmcSummary<'a>>) {
    let mut levels: Vec<MlmcLevel> = Vec::new();
    if let Some(r) = test {
        levels.extend(r.levels.iter().map(|l| MlmcLevel {
            epsilon: None,
            level: l.level,
            dt: l.dt,
            sums: l.sums,
            check: l.check,
        }));
    }
    let mut summary = Vec::new();
    for (i, e) in estimates.iter().enumerate() {
        levels.extend(mlmc_levels(p, e));
        let std_cost = match test {
            Some(r) => r.complexity[i].std_cost,
            None => e.standard_cost(p, e.var_for_standard_cost(), theta),
        };
        summary.push(MlmcSummary { estimate: e, theory, std_cost });
    }
    (levels, summary)
}

/// Adds to the run metadata `meta` the `phcf.mlmc.*` keys of `phcf mlmc` (and the replicas:
/// every sample of every level).
pub fn mlmc_metadata(
    meta: &mut crate::Metadata,
    p: &Problem,
    dt0_source: &str,
    theta: f64,
    opts: &Options,
    estimates: &[Estimate],
    test: Option<&TestReport>,
) {
    meta.replicas = estimates.iter().flat_map(|e| e.levels.iter().map(|l| l.samples)).sum();
    let extra = [
        ("phcf.mlmc.quantity", p.quantity().name()),
        ("phcf.mlmc.time", p.horizon().to_string()),
        ("phcf.mlmc.dt0", p.dt(0).to_string()),
        ("phcf.mlmc.dt0_source", dt0_source.to_string()),
        ("phcf.mlmc.theta", theta.to_string()),
        ("phcf.mlmc.initial_samples", opts.initial_samples.to_string()),
        ("phcf.mlmc.max_level", opts.max_level.to_string()),
        ("phcf.mlmc.cost_unit", "vehicle-steps".to_string()),
        ("phcf.mlmc.streams", "mlmc-level (Philox4x32-10, derived key per level)".to_string()),
    ];
    meta.extra.extend(extra.map(|(k, v)| (k.to_string(), v)));
    // A discrete time.noise (also in the resolved scenario, `phcf.scenario`) and its coupling;
    // nothing is added under the Gaussian noise, whose files keep their bytes.
    if !p.noise().is_gaussian() {
        meta.extra.insert("phcf.mlmc.noise".into(), p.noise().name().to_string());
        meta.extra.insert("phcf.mlmc.coupling".into(), COUPLING_NOTE.to_string());
    }
    if let Some(r) = test {
        meta.extra.insert("phcf.mlmc.test.alpha".into(), r.alpha.to_string());
        meta.extra.insert("phcf.mlmc.test.beta".into(), r.beta.to_string());
        meta.extra.insert("phcf.mlmc.test.gamma".into(), r.gamma.to_string());
        meta.extra.insert("phcf.mlmc.test.samples".into(), r.samples.to_string());
    }
}

/// `phcf.mlmc.coupling` under a discrete noise: how the coarse path is driven.
pub const COUPLING_NOTE: &str = "coarse step k takes a function of the fine pair (2k, 2k+1) \
    with exactly the fine law (phcf_core::coarse: two-point the first of the pair, three-point \
    the quantile coupling of the two words), so the levels telescope exactly; the paths do not \
    converge as dt -> 0 (beta = 0), so MLMC saves nothing over plain Monte Carlo";

/// One row of `mlmc.parquet`: a level of the convergence test (no ε) or of the adaptive run
/// at ε.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MlmcLevel {
    /// ε of the adaptive run (None: the convergence test).
    pub epsilon: Option<f64>,
    /// The level l.
    pub level: u32,
    /// δt_l.
    pub dt: f64,
    /// The sums of its samples.
    pub sums: LevelSums,
    /// Giles' consistency check (0 on level 0).
    pub check: f64,
}

/// One row of `phcf mlmc`'s `summary.parquet`: the estimate at one ε.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MlmcSummary<'a> {
    /// The adaptive run's estimate.
    pub estimate: &'a Estimate,
    /// The exact value, when the theory has one.
    pub theory: Option<f64>,
    /// The standard Monte-Carlo cost for the same RMSE, in vehicle-steps.
    pub std_cost: f64,
}

impl MlmcSummary<'_> {
    /// (estimate − theory)/SE.
    pub fn z(&self) -> Option<f64> {
        self.theory.map(|t| (self.estimate.estimate - t) / self.estimate.std_error)
    }
}

/// The levels of the adaptive run `e` of `p`, with their consistency checks.
pub fn mlmc_levels(p: &Problem, e: &Estimate) -> Vec<MlmcLevel> {
    (0..e.levels.len())
        .map(|l| MlmcLevel {
            epsilon: Some(e.epsilon),
            level: l as u32,
            dt: p.dt(l as u32),
            sums: e.levels[l],
            check: if l == 0 { 0.0 } else { consistency(&e.levels[l - 1], &e.levels[l]) },
        })
        .collect()
}

/// The table of `mlmc.parquet`.
pub fn mlmc_table(rows: &[MlmcLevel]) -> Table {
    let f = |g: &dyn Fn(&MlmcLevel) -> f64| Column::F64(rows.iter().map(g).collect());
    Table::new()
        .with("epsilon", Column::OptF64(rows.iter().map(|r| r.epsilon).collect()))
        .with("level", Column::U32(rows.iter().map(|r| r.level).collect()))
        .with("dt", f(&|r| r.dt))
        .with("samples", Column::U64(rows.iter().map(|r| r.sums.samples).collect()))
        .with("mean_diff", f(&|r| r.sums.mean_diff()))
        .with("var_diff", f(&|r| r.sums.var_diff()))
        .with("mean_fine", f(&|r| r.sums.mean_fine()))
        .with("var_fine", f(&|r| r.sums.var_fine()))
        .with("kurtosis", f(&|r| r.sums.kurtosis()))
        .with("check", f(&|r| r.check))
        .with("cost", f(&|r| r.sums.cost_per_sample()))
}

/// The table of `phcf mlmc`'s `summary.parquet`.
pub fn mlmc_summary_table(p: &Problem, rows: &[MlmcSummary]) -> Table {
    let f = |g: &dyn Fn(&MlmcSummary) -> f64| Column::F64(rows.iter().map(g).collect());
    let kind = |r: &MlmcSummary| r.theory.map(|_| "exact".to_string());
    Table::new()
        .with("quantity", Column::Utf8(rows.iter().map(|_| p.quantity().name()).collect()))
        .with("epsilon", f(&|r| r.estimate.epsilon))
        .with("estimate", f(&|r| r.estimate.estimate))
        .with("std_error", f(&|r| r.estimate.std_error))
        .with("theory", Column::OptF64(rows.iter().map(|r| r.theory).collect()))
        .with("z", Column::OptF64(rows.iter().map(MlmcSummary::z).collect()))
        .with(
            "theory_kind",
            Column::Utf8(rows.iter().map(|r| kind(r).unwrap_or_default()).collect()),
        )
        .with("bias", f(&|r| r.estimate.bias))
        .with("levels", Column::U32(rows.iter().map(|r| r.estimate.finest() + 1).collect()))
        .with("dt_finest", f(&|r| p.dt(r.estimate.finest())))
        .with("mlmc_cost", Column::U64(rows.iter().map(|r| r.estimate.cost()).collect()))
        .with("std_cost", f(&|r| r.std_cost))
        .with("saving", f(&|r| r.std_cost / r.estimate.cost() as f64))
        .with("alpha", f(&|r| r.estimate.alpha))
        .with("beta", f(&|r| r.estimate.beta))
        .with("gamma", f(&|r| r.estimate.gamma))
}

impl MlmcLevel {
    /// The row as the JSON of `phcf mlmc --format json`.
    pub fn json(&self) -> serde_json::Value {
        let r = self;
        json!({
            "epsilon": r.epsilon, "level": r.level, "dt": r.dt, "samples": r.sums.samples,
            "mean_diff": r.sums.mean_diff(), "var_diff": r.sums.var_diff(),
            "mean_fine": r.sums.mean_fine(), "var_fine": r.sums.var_fine(),
            "kurtosis": r.sums.kurtosis(), "check": r.check, "cost": r.sums.cost_per_sample(),
        })
    }
}

impl MlmcSummary<'_> {
    /// The row as the JSON of `phcf mlmc --format json`.
    pub fn json(&self, p: &Problem) -> serde_json::Value {
        let r = self;
        let e = r.estimate;
        let mut v = json!({
            "quantity": p.quantity().name(), "epsilon": e.epsilon, "estimate": e.estimate,
            "std_error": e.std_error, "theory": r.theory, "z": r.z(),
            "theory_kind": r.theory.map(|_| "exact"), "bias": e.bias, "levels": e.finest() + 1,
            "dt_finest": p.dt(e.finest()), "mlmc_cost": e.cost(), "std_cost": r.std_cost,
            "saving": r.std_cost / e.cost() as f64, "alpha": e.alpha, "beta": e.beta,
            "gamma": e.gamma, "reached_max_level": e.reached_max_level,
        });
        // Under a discrete noise only (the Gaussian rows keep their keys).
        if !p.noise().is_gaussian() {
            v["noise"] = json!(p.noise().name());
        }
        v
    }
}
