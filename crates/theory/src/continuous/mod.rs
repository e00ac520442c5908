//! The exact theory of the linear model in continuous time (seed, section 3): the eigenvalues of
//! every Fourier mode, the stability verdict, the Gaussian limit law and the moments from the
//! uniform start at any time. The reference the integrators converge to as δt → 0.
//!
//! - [`eigenvalues`], [`max_re_lambda`]: the roots λ_{j,k} of the factor j of the seed's
//!   characteristic equation;
//! - [`stability`] ([`Stability`], [`Criterion`], [`Sufficient`]): the seed's exact closed-loop
//!   condition, its sufficient condition, and the eigenvalue verdict of the other regimes;
//! - [`stationary`]: the limit law (p̄ an Ornstein–Uhlenbeck process, each deviation mode the
//!   solution of its Lyapunov equation);
//! - [`moments`], [`transient`]: the exact moments at one time, and the expected observables at
//!   many (the exact sampler's law at its record times, [`crate::integrator::transient`]).
//!
//! The drift B_j and noise Q of each mode are [`crate::modes::drift`] and
//! [`crate::modes::noise`].

mod eigen;
mod stability;
mod stationary;
mod transient;

pub use eigen::{eigenvalues, max_re_lambda};
pub use stability::{Criterion, Stability, Sufficient, stability};
pub use stationary::stationary;
pub use transient::{moments, transient};

#[cfg(test)]
pub(crate) use transient::{transient_sequential, transient_windowed};
