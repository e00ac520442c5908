//! Integration tests of the whole program, one binary with topic modules (as ripgrep).

mod util;

mod determinism;
mod edges;
mod exact;
mod files;
mod fleet;
mod general_model;
mod long_rings;
mod mlmc;
mod noise;
mod overrides;
mod plot;
mod quantiles;
mod rare;
mod reliability;
mod requeue;
mod scenarios;
mod shards;
mod speed_functions;
mod statistics;
mod stats_stability;
mod streamed_rows;
mod summary;
mod sweep;
mod value_stability;
mod weak_baoab;
mod weak_common;
mod weak_fleet;
mod weak_fleet_nonlinear;
mod weak_limits;
mod weak_order;
mod weak_power;
mod weak_transient;
mod weak_uncontrolled;
mod weak_unstable;
