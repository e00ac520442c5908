//! Rare events by adaptive multilevel splitting (`phcf rare`): the probability that the
//! path of the scheme reaches an event before T — a gap below x, the mean speed or the speed
//! variance past x — far below what plain Monte Carlo sees.
//!
//! One idea per file: `event.rs` (the events and their score, the running maximum of a
//! coordinate ξ), `path.rs` (a path as its own segment on the AMS stream family, watched at
//! every step; the branch point recomputed from the stream), `ams.rs` (one run of the
//! generalised AMS of Bréhier et al. 2016), `runs.rs` (R runs: the estimate, its SE and
//! confidence interval, the costs), `applies.rs` (which models, events and counts a problem applies to), `theory.rs`
//! (the theory beside it, where phcf-theory has one).

mod ams;
mod applies;
mod event;
mod path;
mod runs;
#[cfg(test)]
mod tests;
mod theory;

pub use ams::{Level, Problem, RunResult};
pub use applies::{DEFAULT_REPLICAS, applies, counts, steps};
pub use event::{EVENTS, Event, Score, Watch};
pub use path::Dynamics;
pub use runs::{Estimate, Z95, run_all};
pub use theory::{RareTheory, THEORY_BUDGET, TooManySteps, theory};
