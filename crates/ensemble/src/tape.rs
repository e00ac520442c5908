//! Tapes: what a group of replicas would push into its block's accumulator, kept in push
//! order so that groups can run in parallel and be replayed into the block in group order.
//!
//! The block's statistics are sums and sketches pushed value by value: their bits depend on
//! the order of the pushes, not only on the values. A group that runs on its own thread
//! therefore records its pushes on a [`Tape`] (the observables of each (record, lane) in the
//! order `replica_group` pushes them, and each lane's trace with its final state), and
//! [`Tape::replay`] performs exactly those pushes into the block's [`Accumulator`] later,
//! group by group. The block receives the same operations in the same order as when its
//! groups run one after another, so the output bits are the same for any split and any
//! thread count.

use crate::estimators::ReplicaTrace;
use crate::runner::{Accumulator, NOBS};
use phcf_core::State;

/// Where a replica's observables of one record go: the block's accumulator, or a tape.
pub(crate) trait Record {
    /// Pushes the observables `obs` of one replica at record `record`.
    fn observables(&mut self, record: usize, obs: &[f64; NOBS]);
    /// Pushes the class observables `values` of one replica at record `record` (a fleet's).
    fn classes(&mut self, record: usize, values: &[f64]);
}

/// Where a replica's trace goes once the replica is done.
pub(crate) trait Sink<'p>: Record {
    /// Hands over the trace of a finished replica, with its final state.
    fn finish(&mut self, trace: ReplicaTrace<'p>, state: &State);
}

impl Record for Accumulator {
    fn observables(&mut self, record: usize, obs: &[f64; NOBS]) {
        for (k, &x) in obs.iter().enumerate() {
            self.timeseries[record * NOBS + k].push(x);
            self.quantiles[record * NOBS + k].push(x);
        }
    }
    fn classes(&mut self, record: usize, values: &[f64]) {
        self.classes.push(record, values);
    }
}

impl<'p> Sink<'p> for Accumulator {
    fn finish(&mut self, trace: ReplicaTrace<'p>, state: &State) {
        trace.finish_classes(&mut self.classes);
        trace.finish(state, &mut self.estimators);
    }
}

/// The pushes of a group, in order: `records × lanes × NOBS` doubles and one trace and final
/// state per lane.
#[derive(Debug, Default)]
pub(crate) struct Tape<'p> {
    /// The observables pushed, with their record, in push order.
    observables: Vec<(usize, [f64; NOBS])>,
    /// The class observables pushed, with their record, in push order.
    classes: Vec<(usize, Vec<f64>)>,
    /// The traces handed over, with their final state, in order.
    finished: Vec<(ReplicaTrace<'p>, State)>,
}

impl Record for Tape<'_> {
    fn observables(&mut self, record: usize, obs: &[f64; NOBS]) {
        self.observables.push((record, *obs));
    }
    fn classes(&mut self, record: usize, values: &[f64]) {
        self.classes.push((record, values.to_vec()));
    }
}

impl<'p> Sink<'p> for Tape<'p> {
    fn finish(&mut self, trace: ReplicaTrace<'p>, state: &State) {
        self.finished.push((trace, state.clone()));
    }
}

impl<'p> Tape<'p> {
    /// Performs the recorded pushes into `into`, in the order they were recorded: every
    /// observable first, then every trace (the order of `replica_group`).
    pub(crate) fn replay(self, into: &mut impl Sink<'p>) {
        for (record, obs) in &self.observables {
            into.observables(*record, obs);
        }
        for (record, values) in &self.classes {
            into.classes(*record, values);
        }
        for (trace, state) in self.finished {
            into.finish(trace, &state);
        }
    }
}
