//! The random numbers of phcf, in one room: the generator (Philox4x32-10, `philox.rs`), the
//! normals (rand_distr's ziggurat with its common case inlined, `ziggurat.rs`), the stream of
//! one replica (`stream.rs`), the streams of a group of replicas drawn one SIMD lane per
//! replica (`lanes.rs`), and every stream family's key, counter layout and tag with its
//! value-stability statement ([`families`]), the discrete increments of `time.noise`
//! ([`discrete`]) and the coarse increments of MLMC under them ([`coarse`]).

pub mod coarse;
pub mod discrete;
pub mod families;
pub(crate) mod lanes;
pub(crate) mod philox;
mod stream;
pub(crate) mod ziggurat;

pub use families::{
    CELL_SEED_WORD, EXACT_STREAM_TAG, LEVEL_TAG, cell_seed, exact_stream_step, level_seed,
};
pub use philox::{philox4x32_10, philox4x32_10_lanes};
pub use stream::ReplicaStream;
