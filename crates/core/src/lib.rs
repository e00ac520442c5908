//! phcf-core: the stochastic port-Hamiltonian car-following model of the seed paper
//! (Ackermann, Ehrhardt, Kruse, Tordeux, section 2) and the paper's scheme.
//!
//! N vehicles on a ring of length L follow Eq. (ModMicro) with U(x) = (αx)²/2; the
//! [`EulerMaruyama`] advances one replica by explicit Euler–Maruyama for the speeds and then the
//! positions with the new speeds, and [`ReplicaStream`] gives the counter-based normals of
//! every (seed, replica, step).
//!
//! ```
//! use phcf_core::{Control, Model, Observables, ReplicaStream, EulerMaruyama, State, TimeGrid};
//!
//! let control = Control::closed_loop(1.0, 1.0, 5.0)?; // γ, T, ℓ
//! let model = Model::new(20, 141.0, 0.5, 1.0, 1.0, control)?; // N, L, α, β, σ
//! let grid = TimeGrid::new(0.001, 1.0, 0.1)?; // δt, horizon, record interval
//! let scheme = EulerMaruyama::new(&model, grid.dt());
//! let mut state = State::uniform(&model, None)?; // equal gaps, speed (L/N − ℓ)/T
//! let mut stream = ReplicaStream::new(42, 0); // seed, replica
//! let mut xi = vec![0.0; model.vehicles()];
//! for _ in 0..grid.steps() {
//!     stream.fill_step(&mut xi);
//!     scheme.step(&mut state, &xi);
//! }
//! let obs = Observables::of(&model, &state);
//! assert!((state.gaps().iter().sum::<f64>() - 141.0).abs() < 1e-9);
//! assert!(obs.speed_variance > 0.0);
//! # Ok::<(), phcf_core::ParamError>(())
//! ```
#![deny(missing_docs)]

mod baoab;
mod baoab_group;
mod collision;
mod cosine;
mod equilibrium;
mod error;
mod euler_maruyama;
mod exact;
#[cfg(test)]
mod fixtures;
mod fleet;
mod fleet_start;
mod functions;
mod group;
mod isa;
mod observables;
mod params;
mod per_vehicle;
mod rng;
mod rows;
mod simd;
mod state;
mod tanh;
mod terms;

pub use baoab::{Baoab, BaoabScratch};
pub use baoab_group::BaoabGroup;
pub use collision::CollisionWatch;
pub use equilibrium::Equilibrium;
pub use error::{ErrorKind, ParamError};
pub use euler_maruyama::EulerMaruyama;
pub use exact::{EXACT_LANES, ExactStep};
pub use fleet::{Fleet, Vehicle};
pub use functions::{Kink, Potential, SpeedFunction};
pub use group::ReplicaGroup;
pub use isa::Isa;
pub use observables::{OBSERVABLES, Observables};
pub use params::{Control, Drift, Integrator, Model, Noise, TimeGrid, TransientMethod};
pub use rng::{
    CELL_SEED_WORD, EXACT_STREAM_TAG, LEVEL_TAG, ReplicaStream, cell_seed, coarse, discrete,
    exact_stream_step, families, level_seed, philox4x32_10, philox4x32_10_lanes,
};
pub use rows::LANES;
pub use state::State;
