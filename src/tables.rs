//! The ensemble's results as the tables of the output folder (DESIGN.md, "Output folder").

use phcf_core::{OBSERVABLES, TimeGrid};
use phcf_ensemble::{Accumulator, BlockRows, NOBS, QUANTILES, SummaryRow};
use phcf_output::{Column, Table};

/// `timeseries.parquet`: one row per (record time, observable).
pub fn timeseries(acc: &Accumulator, grid: &TimeGrid) -> Table {
    let rows = grid.records() * NOBS;
    let (mut t, mut obs, mut count) = (Vec::with_capacity(rows), Vec::new(), Vec::new());
    let (mut mean, mut var, mut min, mut max) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut q: [Vec<f64>; 5] = Default::default();
    for record in 0..grid.records() {
        for (k, name) in OBSERVABLES.iter().enumerate() {
            let m = acc.at(record, k);
            t.push(grid.record_time(record));
            obs.push(name.to_string());
            count.push(m.count);
            mean.push(m.mean());
            var.push(m.variance());
            min.push(m.min());
            max.push(m.max());
            let values = acc.quantiles_at(record, k).quantiles();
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
pub fn summary(rows: &[SummaryRow]) -> Table {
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
pub fn histograms(acc: &Accumulator) -> Table {
    let e = &acc.estimators;
    let hists = [
        ("mean_speed", &e.hist_mean_speed),
        ("speed_deviation", &e.hist_deviation),
        ("gap", &e.hist_gap),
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

/// A batch of `trajectories.parquet`.
pub fn trajectories(rows: &BlockRows) -> Table {
    let r = &rows.trajectories;
    Table::new()
        .with("replica", Column::U64(r.iter().map(|x| x.replica).collect()))
        .with("t", Column::F64(r.iter().map(|x| x.t).collect()))
        .with("vehicle", Column::U32(r.iter().map(|x| x.vehicle).collect()))
        .with("position", Column::F64(r.iter().map(|x| x.position).collect()))
        .with("speed", Column::F64(r.iter().map(|x| x.speed).collect()))
}

/// A batch of `replicas.parquet`.
pub fn replicas(rows: &BlockRows) -> Table {
    let r = &rows.replicas;
    let mut t = Table::new()
        .with("replica", Column::U64(r.iter().map(|x| x.replica).collect()))
        .with("t", Column::F64(r.iter().map(|x| x.t).collect()));
    for (k, name) in OBSERVABLES.iter().enumerate() {
        t = t.with(*name, Column::F64(r.iter().map(|x| x.values[k]).collect()));
    }
    t
}
