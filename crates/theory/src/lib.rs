//! phcf-theory: the exact theory of the linear stochastic port-Hamiltonian car-following model
//! (quadratic potential U(x) = (αx)²/2) of the seed paper, section 3, and of each integrator of
//! the simulation; and, through [`linearisation`], the linearised theory of every model of the
//! general class.
//!
//! One module per integrator and one per concept:
//!
//! - [`continuous`]: the exact continuous-time theory (eigenvalues, the stability verdict, the
//!   limit law, the moments at any time);
//! - [`euler_maruyama`]: Euler–Maruyama, the paper's scheme, at step δt (the one-step map and
//!   noise of each mode, the spectrum, the stability, the limit law, the moments);
//! - [`baoab`]: the BAOAB splitting at step δt (the same);
//! - [`exact`]: the exact transition over one record interval (the exact sampler's kernel);
//! - [`integrator`]: any of the three by its [`phcf_core::Integrator`] (stability, limit law,
//!   moments) and the largest stable step of each;
//! - [`linearisation`]: where a nonlinear model becomes the linear model every other module
//!   computes on;
//! - [`modes`]: the Fourier modes (the 2×2 matrix of a mode, its drift B_j and its noise Q);
//! - [`waves`]: the stop-and-go waves (the phase speed of each mode);
//! - [`power`]: the power balance of the Hamiltonian;
//!
//! and at the root the types they share: the moments at one time ([`Moments`]), the expected
//! observables over time ([`Transient`]), the limit law ([`Stationary`]), the kind of a value
//! ([`TheoryKind`]) and [`Complex`].
//!
//! Every function is the theory of a linear model ([`phcf_core::Model::is_linear`]). A model
//! with another potential or a nonlinear V is linearised in one place,
//! [`linearisation::Linearisation::of`] (α² → U''(h*), 1/T → V'(h*) at the uniform gap
//! h* = L/N; refused at a kink of V), and its theory is that of
//! [`linearisation::Linearisation::model`], of kind [`TheoryKind::Linearised`]; a linear
//! model's values are [`TheoryKind::Exact`] (continuous time) or [`TheoryKind::Scheme`] (the
//! integrator at δt).
//!
//! Every N×N block of the seed's B is circulant, so the unitary DFT x̂_j = N^{-1/2} Σ_n x_n ω^{-jn},
//! ω = e^{2πi/N}, splits the state z = (Δq, p) into N independent complex modes
//! ẑ_j = (Δq̂_j, p̂_j):
//!
//! - mode 0 is (L/√N, √N p̄): the gap sum is fixed, and p̄ is a Brownian motion of variance σ²t/N
//!   without control, an Ornstein-Uhlenbeck process of stationary variance σ²/(2γN) with it;
//! - each mode j ≥ 1 is a 2-dim OU process dẑ_j = B_j ẑ_j dt + σ dŴ_j (0, 1)ᵀ ([`modes::drift`]),
//!   whose characteristic polynomial λ² + λ(βμ_j + γ) + α²μ_j + (γ/T)(1 − ω^j) is the factor j
//!   of the seed's characteristic equation, μ_j = 2 − 2cos(2πj/N) (the last term for the closed
//!   loop only);
//! - Euler–Maruyama, the paper's scheme (Euler–Maruyama for the speeds, then the gaps with the
//!   new speeds), is, mode by mode, an exact 2-dim linear recursion ẑ⁺ = M_j ẑ + noise of
//!   covariance Q_j ([`euler_maruyama::step`], [`euler_maruyama::noise`]), which gives the
//!   moments a simulation at step δt must match exactly;
//! - the BAOAB splitting of [`phcf_core::Baoab`] is likewise an exact linear recursion per mode
//!   ([`baoab::step`], [`baoab::noise`]), with p̄ the exact OU process ([`baoab::transient`],
//!   [`baoab::stationary`]); [`integrator::stability_limit`] is the largest stable step of each
//!   integrator.
//!
//! From these: the eigenvalues and stability verdicts ([`continuous::eigenvalues`],
//! [`continuous::stability`], [`euler_maruyama::stability`]), the Gaussian limit laws
//! ([`continuous::stationary`], [`euler_maruyama::stationary`]), the transient moments from the
//! uniform start ([`euler_maruyama::transient`], [`continuous::transient`]) and the power balance
//! of the Hamiltonian ([`power::balance`]). Everything is a pure function of validated
//! [`phcf_core`] parameters; nothing is simulated.
//!
//! # Example
//!
//! ```
//! use phcf_core::{Control, Model, TimeGrid};
//! use phcf_theory::{continuous, euler_maruyama};
//!
//! // The closed loop of the seed's Fig. 3: unstable, although p̄ still converges.
//! let fig3 = Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0)?)?;
//! let s = continuous::stability(&fig3);
//! assert!(!s.stable && s.max_re_lambda > 0.0);
//! assert_eq!(s.sufficient.map(|c| c.holds), Some(false)); // γT + 2(αT)² = 1.5 ≯ 2
//!
//! // The open loop of Fig. 2 converges to a Gaussian law with Var[p̄] = σ²/(2γN).
//! let fig2 = Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::open_loop(0.1, 2.05)?)?;
//! let law = continuous::stationary(&fig2);
//! assert!((law.mean_speed_variance.unwrap() - 1.0 / (2.0 * 0.1 * 20.0)).abs() < 1e-15);
//!
//! // Euler–Maruyama at δt = 0.01 has its own law, which its transient moments approach.
//! let grid = TimeGrid::new(0.01, 400.0, 100.0)?;
//! let tr = euler_maruyama::transient(&fig2, &grid, fig2.uniform_speed());
//! let limit = euler_maruyama::stationary(&fig2, grid.dt()).speed_variance.unwrap();
//! assert!((tr.speed_variance[4] / limit - 1.0).abs() < 1e-6);
//! # Ok::<(), phcf_core::ParamError>(())
//! ```
#![deny(missing_docs)]

pub mod baoab;
pub mod continuous;
pub mod euler_maruyama;
pub mod exact;
pub mod first_passage;
pub mod integrator;
pub mod linearisation;
pub mod mixed;
pub mod modes;
pub mod power;
pub mod waves;

#[cfg(test)]
mod dense;
#[cfg(test)]
mod fixtures;
mod kind;
mod lyapunov;
mod moments;
mod parallel;
mod stationary;
mod transient;

pub use kind::TheoryKind;
pub use moments::Moments;
pub use nalgebra::Complex;
pub use stationary::Stationary;
pub use transient::Transient;
