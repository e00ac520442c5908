//! Integration tests of the whole program, one binary with topic modules (as ripgrep).

mod util;

mod determinism;
mod files;
mod plot;
mod reliability;
mod shards;
mod statistics;
mod summary;
