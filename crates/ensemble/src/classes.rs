//! The observables of each class of a mixed fleet (README, "Mixed fleets"): the mean speed,
//! the speed variance and the minimum gap of the class's vehicles at every record time, and
//! their limit estimates (the per-replica average over the window, across replicas).
//!
//! For a class of vehicles C (n_C of them, Δq_n the gap of vehicle n to its leader n + 1):
//! p̄_C = (1/n_C) Σ_{n∈C} p_n, V_C = (1/(n_C − 1)) Σ_{n∈C} (p_n − p̄_C)² (only for n_C ≥ 2) and
//! min_{n∈C} Δq_n. Their names are `mean_speed[C]`, `speed_variance[C]` and `min_gap[C]` in
//! `timeseries.parquet` (after the ring's observables at each record time) and
//! `<observable>_limit_mean[C]` in `summary.parquet`: a scenario without `[[fleet]]` has none,
//! and its files are those it always had.
//!
//! The statistics sit beside the ring's in the [`crate::Accumulator`], pushed in the same
//! replica order and merged in the same block order, so they are bit-identical for any thread
//! count, shard split and resume.

use crate::moments::Moments;
use crate::quantiles::QuantileSketch;
use phcf_core::{Fleet, State};

/// The observables of each class, by name.
pub const CLASS_OBSERVABLES: [&str; 3] = ["mean_speed", "speed_variance", "min_gap"];

/// The classes with vehicles of a fleet: their members and the names of their observables.
#[derive(Debug, Clone, PartialEq)]
pub struct Classes {
    /// Per class with at least one vehicle: its name and its vehicles (0-based ring indices).
    members: Vec<(String, Vec<usize>)>,
    /// The names of the observables, class by class (`mean_speed[C]`, …; no speed variance
    /// for a class of one vehicle).
    names: Vec<String>,
}

impl Classes {
    /// The classes of `fleet` that have vehicles, in the fleet's order.
    pub fn of(fleet: &Fleet) -> Self {
        let mut members = Vec::new();
        let mut names = Vec::new();
        for (c, name) in fleet.classes().iter().enumerate() {
            let m: Vec<usize> = fleet.members(c).collect();
            if m.is_empty() {
                continue;
            }
            for obs in CLASS_OBSERVABLES {
                if obs != "speed_variance" || m.len() >= 2 {
                    names.push(format!("{obs}[{name}]"));
                }
            }
            members.push((name.clone(), m));
        }
        Classes { members, names }
    }

    /// The names of the observables, in the order of [`Classes::values`].
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The number of observables.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there is none (a fleet has at least one class with vehicles).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The classes with vehicles: name and ring indices.
    pub fn members(&self) -> &[(String, Vec<usize>)] {
        &self.members
    }

    /// The observables of `state`, into `out` (cleared first), in the order of the names.
    pub fn values(&self, state: &State, out: &mut Vec<f64>) {
        out.clear();
        let (p, g) = (state.speeds(), state.gaps());
        for (_, m) in &self.members {
            let k = m.len() as f64;
            let mean = m.iter().map(|&n| p[n]).sum::<f64>() / k;
            out.push(mean);
            if m.len() >= 2 {
                let dev = m.iter().map(|&n| (p[n] - mean) * (p[n] - mean)).sum::<f64>();
                out.push(dev / (k - 1.0));
            }
            out.push(m.iter().map(|&n| g[n]).fold(f64::INFINITY, f64::min));
        }
    }
}

/// The statistics of the class observables: moments and quantile sketches per (record,
/// observable) at `record * width + k`, and the moments of the per-replica window averages.
/// Empty (width 0) without a fleet.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ClassStats {
    /// The names of the observables ([`Classes::names`]).
    pub(crate) names: Vec<String>,
    pub(crate) timeseries: Vec<Moments>,
    pub(crate) quantiles: Vec<QuantileSketch>,
    pub(crate) limits: Vec<Moments>,
}

impl ClassStats {
    /// Empty statistics of the observables `names` over `records` record times.
    pub(crate) fn new(names: &[String], records: usize) -> Self {
        let width = names.len();
        ClassStats {
            names: names.to_vec(),
            timeseries: vec![Moments::default(); records * width],
            quantiles: vec![QuantileSketch::default(); records * width],
            limits: vec![Moments::default(); width],
        }
    }

    /// The number of observables (0 without a fleet).
    pub fn width(&self) -> usize {
        self.names.len()
    }

    /// The names of the observables ([`Classes::names`]).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The moments of observable `k` at record `record`.
    pub fn at(&self, record: usize, k: usize) -> &Moments {
        &self.timeseries[record * self.width() + k]
    }

    /// The quantile sketch of observable `k` at record `record`.
    pub fn quantiles_at(&self, record: usize, k: usize) -> &QuantileSketch {
        &self.quantiles[record * self.width() + k]
    }

    /// The moments of the per-replica window averages of observable `k`.
    pub fn limit(&self, k: usize) -> &Moments {
        &self.limits[k]
    }

    /// Pushes one replica's values at record `record`.
    pub(crate) fn push(&mut self, record: usize, values: &[f64]) {
        let w = self.width();
        for (k, &x) in values.iter().enumerate() {
            self.timeseries[record * w + k].push(x);
            self.quantiles[record * w + k].push(x);
        }
    }

    /// Folds in the statistics of the blocks that come next, in order (moments; the sketches
    /// by [`ClassStats::merge_sketches`]).
    pub(crate) fn merge_moments(&mut self, other: &ClassStats) {
        for (a, b) in self.timeseries.iter_mut().zip(&other.timeseries) {
            a.merge(b);
        }
        for (a, b) in self.limits.iter_mut().zip(&other.limits) {
            a.merge(b);
        }
    }

    /// Folds in the sketches of `blocks`, in order.
    pub(crate) fn merge_sketches(&mut self, blocks: &[&ClassStats]) {
        for (k, a) in self.quantiles.iter_mut().enumerate() {
            for b in blocks {
                a.merge(&b.quantiles[k]);
            }
        }
    }
}

/// A replica's sums of its class observables over the window, and its count of records.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct ClassTrace {
    sums: Vec<f64>,
    n: u64,
}

impl ClassTrace {
    /// Adds the values of a record in the window.
    pub(crate) fn record(&mut self, values: &[f64]) {
        if self.sums.is_empty() {
            self.sums = vec![0.0; values.len()];
        }
        for (s, x) in self.sums.iter_mut().zip(values) {
            *s += x;
        }
        self.n += 1;
    }

    /// Pushes the replica's window averages into `stats` (a replica that diverged or
    /// collided, `counted` false, contributes none, as to the ring's estimators).
    pub(crate) fn finish(&self, counted: bool, stats: &mut ClassStats) {
        if !counted || self.n == 0 {
            return;
        }
        let n = self.n as f64;
        for (m, s) in stats.limits.iter_mut().zip(&self.sums) {
            m.push(s / n);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use phcf_core::{Control, Vehicle};

    #[test]
    fn class_observables_of_a_state() {
        let c = Control::None;
        let v = |class| Vehicle { class, control: c, sigma: 0.0 };
        let fleet =
            Fleet::new(vec!["a".into(), "empty".into(), "b".into()], vec![v(0), v(2), v(0), v(0)])
                .unwrap();
        let classes = Classes::of(&fleet);
        assert_eq!(
            classes.names(),
            ["mean_speed[a]", "speed_variance[a]", "min_gap[a]", "mean_speed[b]", "min_gap[b]"]
        );
        let state = State::from_parts(vec![1.0, 2.0, 3.0, 4.0], vec![1.0, 5.0, 2.0, 3.0], 0.0);
        let mut out = Vec::new();
        classes.values(&state, &mut out);
        assert_eq!(out, [2.0, 1.0, 1.0, 5.0, 2.0]);
    }
}
