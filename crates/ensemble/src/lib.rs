//! phcf-ensemble: many independent replicas of the model on rayon, streaming statistics with
//! a fixed-order merge, and the estimators of the limit laws and divergence rates.
//!
//! Replicas are grouped in blocks of [`BLOCK`] consecutive indices. Each block pushes its
//! replicas, in order, into its own [`Moments`] per record time and observable; blocks are
//! folded in replica order with Chan's formula. The streams depend only on (seed, replica,
//! step), so the output is bit-identical for any thread count, and memory grows with record
//! times × observables and the blocks in flight, not with the number of replicas.
//!
//! Beside the moments, each (record time, observable) keeps a [`QuantileSketch`] (Greenwald and
//! Khanna's summary, rank error ≤ [`RANK_ERROR`] of the count, deterministic): a block holds its
//! values exactly and the run folds the blocks into the summary in the same replica order, so
//! the quantiles are bit-identical for any thread count, shard split and resume too.
//!
//! The studies built on the runner (the weak-error study, the sweep's grid and cell seeds,
//! shards, the least-squares fits) are library code in [`studies`].
#![deny(missing_docs)]

mod classes;
mod codec;
mod error;
mod estimators;
mod exact;
#[cfg(test)]
mod fixtures;
mod fourier;
mod histogram;
pub mod mlmc;
mod moments;
mod pipeline;
mod predictions;
mod quantiles;
pub mod rare;
mod runner;
pub mod studies;
mod tape;
mod trajectories;

pub use classes::{CLASS_OBSERVABLES, ClassStats, Classes};
pub use codec::{CodecError, decode_accumulator, encode_accumulator};
pub use error::{EnsembleError, ErrorKind};
pub use estimators::{
    Estimators, KS_BINS, KS_CRITICAL_001, Predictions, ReplicaTrace, SummaryRow, WAVE_MODES,
    WaveSetup, summary,
};
pub use histogram::{BINS, HALF_WIDTH, Histogram, normal_cdf};
pub use moments::Moments;
pub use quantiles::{QUANTILES, QuantileSketch, RANK_ERROR, Tuple};
pub use runner::{
    Accumulator, BLOCK, BlockRows, DIVERGED, Ensemble, Hooks, NOBS, Observer, ReplicaRow,
    TrajectoryRow, pool, run, run_observed, simulate_block,
};
pub use trajectories::{Trajectories, TrajectorySink, TrajectoryWriter};
