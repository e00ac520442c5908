//! The tables of `phcf mlmc`: `mlmc.parquet` (one row per ε and level) and its
//! `summary.parquet` (one row per ε).

use crate::{Column, Table};
use phcf_ensemble::mlmc::{Estimate, LevelSums, Problem, consistency};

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
