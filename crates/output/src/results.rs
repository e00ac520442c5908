//! The ensemble's results as the tables of the output folder (docs/DESIGN.md, "Output folder"):
//! the files of a run ([`schema`](crate::schema) gives their columns), and the tables of the
//! studies (`convergence.parquet`, the rows of a sweep's cells).

use crate::{Column, Metadata, OutputError, Table, schema, write_table};
use phcf_core::{OBSERVABLES, TimeGrid};
use phcf_ensemble::studies::convergence::Row;
use phcf_ensemble::studies::grid::Grid;
use phcf_ensemble::{
    Accumulator, BlockRows, NOBS, Predictions, QUANTILES, SummaryRow, TrajectoryRow, summary,
};
use std::path::Path;

/// `timeseries.parquet`: one row per (record time, observable), a fleet's class observables
/// (`mean_speed[C]`, …, [`phcf_ensemble::Classes`]) after the ring's at each record time.
pub fn timeseries_table(acc: &Accumulator, grid: &TimeGrid) -> Table {
    let class_names = acc.classes().names();
    let rows = grid.records() * NOBS;
    let (mut t, mut obs, mut count) = (Vec::with_capacity(rows), Vec::new(), Vec::new());
    let (mut mean, mut var, mut min, mut max) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut q: [Vec<f64>; 5] = Default::default();
    for record in 0..grid.records() {
        for (k, name) in OBSERVABLES.iter().enumerate() {
            let m = acc.at(record, k);
            t.push(grid.record_time(record));
            obs.push(name.to_string());
            count.push(m.count());
            mean.push(m.mean());
            var.push(m.variance());
            min.push(m.min());
            max.push(m.max());
            let values = acc.quantiles_at(record, k).quantiles();
            q.iter_mut().zip(values).for_each(|(col, v)| col.push(v));
        }
        // A fleet's class observables (`mean_speed[C]`, …) after the ring's (none without).
        for (k, name) in class_names.iter().enumerate() {
            let c = acc.classes();
            let m = c.at(record, k);
            t.push(grid.record_time(record));
            obs.push(name.clone());
            count.push(m.count());
            mean.push(m.mean());
            var.push(m.variance());
            min.push(m.min());
            max.push(m.max());
            let values = c.quantiles_at(record, k).quantiles();
            q.iter_mut().zip(values).for_each(|(col, v)| col.push(v));
        }
    }
    let mut table = Table::new()
        .with("t", Column::F64(t))
        .with("observable", Column::Utf8(obs))
        .with("count", Column::U64(count))
        .with("mean", Column::F64(mean))
        .with("variance", Column::F64(var))
        .with("min", Column::F64(min))
        .with("max", Column::F64(max));
    for ((name, _), col) in QUANTILES.iter().zip(q) {
        table = table.with(*name, Column::F64(col));
    }
    table
}

/// `summary.parquet`: one row per estimated quantity.
pub fn summary_rows_table(rows: &[SummaryRow]) -> Table {
    Table::new()
        .with("quantity", Column::Utf8(rows.iter().map(|r| r.quantity.to_string()).collect()))
        .with("estimate", Column::F64(rows.iter().map(|r| r.estimate).collect()))
        .with("std_error", Column::F64(rows.iter().map(|r| r.std_error).collect()))
        .with("theory", Column::OptF64(rows.iter().map(|r| r.theory).collect()))
        .with("z", Column::OptF64(rows.iter().map(|r| r.z).collect()))
        .with(
            "theory_kind",
            Column::OptUtf8(rows.iter().map(|r| r.theory_kind.map(|k| k.name().into())).collect()),
        )
}

/// `histograms.parquet`: the final-time distributions of p̄, p_n − p̄ and the gaps.
pub fn histograms_table(acc: &Accumulator) -> Table {
    let e = acc.estimators();
    let hists = [
        ("mean_speed", e.hist_mean_speed()),
        ("speed_deviation", e.hist_deviation()),
        ("gap", e.hist_gap()),
    ];
    let (mut obs, mut lo, mut hi, mut count, mut dens, mut theory) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (name, h) in hists {
        for (l, u, c, d, t) in h.rows() {
            obs.push(name.to_string());
            lo.push(l);
            hi.push(u);
            count.push(c);
            dens.push(d);
            theory.push(Some(t));
        }
    }
    Table::new()
        .with("observable", Column::Utf8(obs))
        .with("bin_lo", Column::F64(lo))
        .with("bin_hi", Column::F64(hi))
        .with("count", Column::U64(count))
        .with("density", Column::F64(dens))
        .with("theory_density", Column::OptF64(theory))
}

/// A batch of `trajectories.parquet`: the rows a block kept in memory.
pub fn trajectories_table(rows: &BlockRows) -> Table {
    trajectory_rows_table(rows.trajectories.rows())
}

/// A batch of `trajectories.parquet`.
pub fn trajectory_rows_table(r: &[TrajectoryRow]) -> Table {
    Table::new()
        .with("replica", Column::U64(r.iter().map(|x| x.replica).collect()))
        .with("t", Column::F64(r.iter().map(|x| x.t).collect()))
        .with("vehicle", Column::U32(r.iter().map(|x| x.vehicle).collect()))
        .with("position", Column::F64(r.iter().map(|x| x.position).collect()))
        .with("speed", Column::F64(r.iter().map(|x| x.speed).collect()))
}

/// A batch of `replicas.parquet`.
pub fn replicas_table(rows: &BlockRows) -> Table {
    let r = &rows.replicas;
    let mut t = Table::new()
        .with("replica", Column::U64(r.iter().map(|x| x.replica).collect()))
        .with("t", Column::F64(r.iter().map(|x| x.t).collect()));
    for (k, name) in OBSERVABLES.iter().enumerate() {
        t = t.with(*name, Column::F64(r.iter().map(|x| x.values[k]).collect()));
    }
    t
}

/// The table of `summary.parquet`: the one code that builds it, for `phcf run`, `phcf merge`
/// and the summary columns of `phcf sweep`'s `sweep.parquet`.
///
/// A fleet's classes add the rows `<observable>_limit_mean[C]` (the per-replica window average
/// across replicas, without theory) after the ring's.
pub fn summary_table(acc: &Accumulator, predictions: &Predictions) -> Table {
    let rows = summary(acc.estimators(), predictions);
    let c = acc.classes();
    if c.width() == 0 {
        return summary_rows_table(&rows);
    }
    let class_rows = (0..c.width()).map(|k| {
        let name = &c.names()[k];
        let (obs, class) = name.split_once('[').expect("`observable[class]`");
        let m = c.limit(k);
        (format!("{obs}_limit_mean[{class}"), m.mean(), m.std_error())
    });
    let ring = rows.iter().map(|r| (r.quantity.to_string(), r.estimate, r.std_error));
    let (mut q, mut est, mut se): (Vec<String>, Vec<f64>, Vec<f64>) = Default::default();
    for (name, e, s) in ring.chain(class_rows) {
        q.push(name);
        est.push(e);
        se.push(s);
    }
    let extra = c.width();
    let theory: Vec<Option<f64>> = rows.iter().map(|r| r.theory).chain(vec![None; extra]).collect();
    let z: Vec<Option<f64>> = rows.iter().map(|r| r.z).chain(vec![None; extra]).collect();
    let kinds = rows.iter().map(|r| r.theory_kind.map(|k| k.name().into()));
    let kinds: Vec<Option<String>> = kinds.chain(vec![None; extra]).collect();
    Table::new()
        .with("quantity", Column::Utf8(q))
        .with("estimate", Column::F64(est))
        .with("std_error", Column::F64(se))
        .with("theory", Column::OptF64(theory))
        .with("z", Column::OptF64(z))
        .with("theory_kind", Column::OptUtf8(kinds))
}

/// Writes `timeseries.parquet`, `summary.parquet` and `histograms.parquet` of a run on `grid`
/// into `dir`.
pub fn write_results(
    acc: &Accumulator,
    grid: &TimeGrid,
    predictions: &Predictions,
    dir: &Path,
    meta: &Metadata,
) -> Result<(), OutputError> {
    write_table(&dir.join(schema::TIMESERIES_FILE), &timeseries_table(acc, grid), meta)?;
    write_table(&dir.join(schema::SUMMARY_FILE), &summary_table(acc, predictions), meta)?;
    write_table(&dir.join(schema::HISTOGRAMS_FILE), &histograms_table(acc), meta)
}

/// The table of `convergence.parquet`: the rows of the weak-error study, with their error,
/// bias and z.
pub fn convergence_table(rows: &[Row]) -> Table {
    let f = |g: &dyn Fn(&Row) -> f64| Column::F64(rows.iter().map(g).collect());
    let u = |g: &dyn Fn(&Row) -> u64| Column::U64(rows.iter().map(g).collect());
    Table::new()
        .with("quantity", Column::Utf8(rows.iter().map(|r| r.quantity.to_string()).collect()))
        .with("dt", f(&|r| r.dt))
        .with("steps", u(&|r| r.steps))
        .with("replicas", u(&|r| r.replicas))
        .with("seed", u(&|r| r.seed))
        .with("count", u(&|r| r.count))
        .with("estimate", f(&|r| r.estimate))
        .with("std_error", f(&|r| r.std_error))
        .with("scheme", f(&|r| r.scheme))
        .with("continuous", f(&|r| r.continuous))
        .with("error", f(&|r| r.error()))
        .with("bias", f(&|r| r.bias()))
        .with("z", f(&|r| r.z()))
}

/// The key columns of `rows` rows of a sweep's cell `cell`: `cell` and one column per axis.
pub fn cell_key_columns(grid: &Grid, cell: u32, rows: usize) -> Table {
    let mut t = Table::new().with("cell", Column::U32(vec![cell; rows]));
    for (a, x) in grid.axes.iter().zip(grid.point(cell)) {
        t = t.with(a.key.clone(), Column::F64(vec![x; rows]));
    }
    t
}

/// The rows of `cells.parquet` of a finished cell run on `time`: per observable at the final
/// time, the count of finite values, the ensemble mean, its variance and the standard error of
/// the mean.
pub fn cell_table(grid: &Grid, cell: u32, acc: &Accumulator, time: &TimeGrid) -> Table {
    let last = time.records() - 1;
    let n = OBSERVABLES.len();
    let m: Vec<_> = (0..n).map(|k| acc.at(last, k)).collect();
    let mut t = cell_key_columns(grid, cell, n);
    t.columns.extend(
        Table::new()
            .with("observable", Column::Utf8(OBSERVABLES.iter().map(|o| o.to_string()).collect()))
            .with("t", Column::F64(vec![time.horizon(); n]))
            .with("count", Column::U64(m.iter().map(|m| m.count()).collect()))
            .with("mean", Column::F64(m.iter().map(|m| m.mean()).collect()))
            .with("variance", Column::F64(m.iter().map(|m| m.variance()).collect()))
            .with("std_error", Column::F64(m.iter().map(|m| m.std_error()).collect()))
            .columns,
    );
    t
}

/// The rows of `sweep.parquet` of a finished cell: its key columns, then `summary.parquet`'s.
pub fn cell_summary_table(
    grid: &Grid,
    cell: u32,
    acc: &Accumulator,
    predictions: &Predictions,
) -> Table {
    let summary = summary_table(acc, predictions);
    let mut rows = cell_key_columns(grid, cell, summary.num_rows());
    rows.columns.extend(summary.columns);
    rows
}
