//! Studies built on the runner, as library code: the weak-error study of `phcf convergence`
//! ([`convergence`]), the grid, cell seeds and cell checkpoints of `phcf sweep` ([`grid`],
//! [`cell_checkpoint`]), the partition of a run or a sweep into shards ([`shard`]), and the
//! least-squares fits they and the MLMC exponents share ([`fit`]). Printing, flags and files
//! stay with the callers (the binary, phcf-output).

pub mod cell_checkpoint;
pub mod convergence;
pub mod fit;
pub mod grid;
pub mod shard;
