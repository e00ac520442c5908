//! The tables of `phcf rare`: `rare.parquet` (one row per AMS run), `levels.parquet` (one row
//! per run and iteration: the level sequence, long format so that Polars filters and groups
//! it directly) and its `summary.parquet` (one row: the estimate of the R runs beside theory),
//! and the JSON printed with `--format json`.

use crate::{Column, Metadata, Table};
pub use phcf_ensemble::rare::RareTheory;
use phcf_ensemble::rare::{Estimate, Problem, RunResult};
use serde_json::json;
use std::path::Path;

/// The name of the per-run file of `phcf rare`.
pub const RARE_FILE: &str = "rare.parquet";
/// The name of the per-iteration file of `phcf rare`.
pub const LEVELS_FILE: &str = "levels.parquet";

/// The table of `rare.parquet`: `run, estimate, iterations, killed, reached, final_level,
/// extinct, cost, replay_cost, contacts, diverged` (cost in vehicle-steps, replays
/// included; `final_level` the last level below the target, null when there was none).
pub fn rare_table(results: &[RunResult], vehicles: usize) -> Table {
    let n = vehicles as u64;
    let u64s = |g: &dyn Fn(&RunResult) -> u64| Column::U64(results.iter().map(g).collect());
    Table::new()
        .with("run", Column::U32(results.iter().map(|r| r.run).collect()))
        .with("estimate", Column::F64(results.iter().map(|r| r.estimate).collect()))
        .with("iterations", u64s(&|r| r.iterations() as u64))
        .with("killed", u64s(&|r| r.levels.iter().map(|l| u64::from(l.killed)).sum()))
        .with("reached", u64s(&|r| u64::from(r.reached)))
        .with(
            "final_level",
            Column::OptF64(results.iter().map(|r| r.levels.last().map(|l| l.level)).collect()),
        )
        .with("extinct", u64s(&|r| u64::from(r.extinct)))
        .with("cost", u64s(&|r| r.steps * n))
        .with("replay_cost", u64s(&|r| r.replay_steps * n))
        .with("contacts", u64s(&|r| r.contacts))
        .with("diverged", u64s(&|r| r.diverged))
}

/// The table of `levels.parquet`: `run, iteration, level, killed` (iteration q = 1, 2, …;
/// `level` is Z_q in the event's coordinate ξ: −min_gap, ±mean_speed or speed_variance).
pub fn levels_table(results: &[RunResult]) -> Table {
    let rows = || results.iter().flat_map(|r| r.levels.iter().enumerate().map(move |l| (r, l)));
    Table::new()
        .with("run", Column::U32(rows().map(|(r, _)| r.run).collect()))
        .with("iteration", Column::U32(rows().map(|(_, (q, _))| q as u32 + 1).collect()))
        .with("level", Column::F64(rows().map(|(_, (_, l))| l.level).collect()))
        .with("killed", Column::U32(rows().map(|(_, (_, l))| l.killed).collect()))
}

/// The table of `phcf rare`'s `summary.parquet`, one row: `quantity` (`probability`),
/// `event`, `time`, `estimate`, `std_error`, `relative_error`, `ci_low`, `ci_high`, `runs`,
/// `replicas`, `kill`, `mean_iterations`, `extinct_runs`, `cost`, `replay_cost`,
/// `plain_mc_cost`, `saving` (plain_mc_cost / cost), `theory`, `z`, `theory_kind`.
pub fn rare_summary_table(
    p: &Problem,
    time: f64,
    e: &Estimate,
    theory: Option<RareTheory>,
) -> Table {
    let z = theory.map(|t| t.z(e));
    let one = |x: f64| Column::F64(vec![x]);
    Table::new()
        .with("quantity", Column::Utf8(vec!["probability".into()]))
        .with("event", Column::Utf8(vec![p.dynamics.event().name()]))
        .with("time", one(time))
        .with("estimate", one(e.estimate))
        .with("std_error", one(e.std_error))
        .with("relative_error", one(e.relative_error))
        .with("ci_low", one(e.ci_low))
        .with("ci_high", one(e.ci_high))
        .with("runs", Column::U32(vec![e.runs]))
        .with("replicas", Column::U32(vec![p.replicas]))
        .with("kill", Column::U32(vec![p.kill]))
        .with("mean_iterations", one(e.mean_iterations))
        .with("extinct_runs", Column::U32(vec![e.extinct]))
        .with("cost", Column::U64(vec![e.cost]))
        .with("replay_cost", Column::U64(vec![e.replay_cost]))
        .with("plain_mc_cost", Column::OptF64(vec![e.plain_mc_cost]))
        .with("saving", Column::OptF64(vec![e.plain_mc_cost.map(|c| c / e.cost as f64)]))
        .with("theory", Column::OptF64(vec![theory.map(|t| t.value)]))
        .with("z", Column::OptF64(vec![z]))
        .with("theory_kind", Column::OptUtf8(vec![theory.map(|t| t.kind.to_string())]))
}

/// Adds the `phcf.rare.*` keys to the run metadata `meta` (and `phcf.replicas` = n).
pub fn rare_metadata(meta: &mut Metadata, p: &Problem, time: f64, runs: u32) {
    meta.replicas = u64::from(p.replicas);
    let n = p.dynamics.model().vehicles();
    let extra = [
        ("phcf.rare.event", p.dynamics.event().name()),
        ("phcf.rare.time", time.to_string()),
        ("phcf.rare.replicas", p.replicas.to_string()),
        ("phcf.rare.kill", p.kill.to_string()),
        ("phcf.rare.score", p.dynamics.score().name().to_string()),
        ("phcf.rare.runs", runs.to_string()),
        ("phcf.rare.monitoring", "every step of the scheme".to_string()),
        ("phcf.rare.cost_unit", "vehicle-steps".to_string()),
        (
            "phcf.rare.streams",
            "rare (Philox4x32-10, derived keys per run; counter [i, step, iteration, replica])"
                .to_string(),
        ),
        (
            "phcf.rare.memory",
            format!(
                "one state per replica: {} bytes of state for N = {n} (branch points recomputed \
                 from the survivor's stream)",
                (2 * n + 1) * 8
            ),
        ),
    ];
    meta.extra.extend(extra.map(|(k, v)| (k.to_string(), v)));
}

/// The JSON of `phcf rare --format json`: the problem, the estimate of the R runs beside the
/// theory `theory` and its z, the costs (in vehicle-steps), each run's estimate, iterations
/// and cost, and the output folder `out`.
pub fn rare_json(
    name: &str,
    p: &Problem,
    time: f64,
    est: &Estimate,
    theory: Option<RareTheory>,
    results: &[RunResult],
    out: &Path,
) -> serde_json::Value {
    let (th, n) = (theory, p.dynamics.model().vehicles());
    let z = th.map(|t| t.z(est));
    json!({
        "scenario": name, "event": p.dynamics.event().name(), "time": time,
        "seed": p.seed, "score": p.dynamics.score().name(), "replicas": p.replicas, "kill": p.kill, "runs": est.runs,
        "estimate": est.estimate, "std_error": est.std_error,
        "relative_error": est.relative_error, "ci_low": est.ci_low,
        "ci_high": est.ci_high, "mean_iterations": est.mean_iterations,
        "extinct_runs": est.extinct, "cost": est.cost, "replay_cost": est.replay_cost,
        "plain_mc_cost": est.plain_mc_cost, "theory": th.map(|t| t.value), "z": z,
        "theory_kind": th.map(|t| t.kind), "cost_unit": "vehicle-steps",
        "runs_detail": results.iter().map(|r| json!({
            "run": r.run, "estimate": r.estimate, "iterations": r.iterations(),
            "cost": r.steps * n as u64,
        })).collect::<Vec<_>>(),
        "out": out.display().to_string(),
    })
}
