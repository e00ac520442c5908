//! phcf-core: the stochastic port-Hamiltonian car-following model of the seed paper
//! (Ackermann, Ehrhardt, Kruse, Tordeux), section 2, and the paper's scheme.
#![deny(missing_docs)]

mod error;
mod params;

pub use error::{ErrorKind, ParamError};
pub use params::{Control, Drift, Model, TimeGrid};
