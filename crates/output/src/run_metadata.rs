//! The metadata of a run's files, from its scenario.

use crate::Metadata;
use phcf_core::Integrator;
use phcf_scenario::Scenario;

/// The metadata of every file of a run of `s`, shard `shard` ("I/N").
/// Besides the five `phcf.*` keys of docs/DESIGN.md: `phcf.scheme` (the integrator, `time.scheme`)
/// and, for the exact sampler, `phcf.scheme_note` (what is exact and what is sampled only at
/// record times).
pub fn run_metadata(s: &Scenario, shard: &str) -> Metadata {
    let mut extra = std::collections::BTreeMap::new();
    extra.insert(KEY_SCHEME.to_string(), s.integrator.name().to_string());
    if s.integrator == Integrator::Exact {
        extra.insert(KEY_SCHEME_NOTE.to_string(), EXACT_NOTE.to_string());
    }
    Metadata {
        version: env!("CARGO_PKG_VERSION").to_string(),
        scenario: s.resolved.clone(),
        seed: s.seed,
        replicas: s.replicas,
        shard: shard.to_string(),
        extra,
    }
}

/// The metadata key of the integrator.
pub const KEY_SCHEME: &str = "phcf.scheme";
/// The metadata key of the exact sampler's note.
pub const KEY_SCHEME_NOTE: &str = "phcf.scheme_note";
/// The note of an exact run.
pub const EXACT_NOTE: &str = "exact: the continuous-time law of the linear model sampled at the \
    record times (one exact Gaussian step per record interval, no time-step bias); min_gap and \
    collisions are evaluated at the record times only, not in continuous time between them; \
    theory values are the continuous-time model's";
