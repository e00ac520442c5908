//! Integration tests of the whole program, one binary with topic modules (as ripgrep).

mod util;

mod determinism;
mod files;
mod plot;
mod reliability;
mod shards;
mod statistics;
mod summary;
mod value_stability;
mod weak_baoab;
mod weak_common;
mod weak_limits;
mod weak_order;
mod weak_power;
mod weak_transient;
mod weak_uncontrolled;
mod weak_unstable;
