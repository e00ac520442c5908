//! phcf-theory: the exact theory of the linear stochastic port-Hamiltonian car-following model
//! (quadratic potential U(x) = (αx)²/2) of the seed paper, section 3, and of the paper's scheme;
//! and, through [`Linearisation`], the linearised theory of every model of the general class.
//!
//! Every function below is the theory of a linear model ([`phcf_core::Model::is_linear`]). A
//! model with another potential or a nonlinear V is linearised in one place,
//! [`Linearisation::of`] (α² → U''(h*), 1/T → V'(h*) at the uniform gap h* = L/N; refused at a
//! kink of V), and its theory is that of [`Linearisation::model`], of kind
//! [`TheoryKind::Linearised`]; a linear model's values are [`TheoryKind::Exact`] (continuous
//! time) or [`TheoryKind::Scheme`] (the scheme at δt).
//!
//! Every N×N block of the seed's B is circulant, so the unitary DFT x̂_j = N^{-1/2} Σ_n x_n ω^{-jn},
//! ω = e^{2πi/N}, splits the state z = (Δq, p) into N independent complex modes
//! ẑ_j = (Δq̂_j, p̂_j):
//!
//! - mode 0 is (L/√N, √N p̄): the gap sum is fixed, and p̄ is a Brownian motion of variance σ²t/N
//!   without control, an Ornstein-Uhlenbeck process of stationary variance σ²/(2γN) with it;
//! - each mode j ≥ 1 is a 2-dim OU process dẑ_j = B_j ẑ_j dt + σ dŴ_j (0, 1)ᵀ ([`mode_drift`]),
//!   whose characteristic polynomial λ² + λ(βμ_j + γ) + α²μ_j + (γ/T)(1 − ω^j) is the factor j
//!   of the seed's characteristic equation, μ_j = 2 − 2cos(2πj/N) (the last term for the closed
//!   loop only);
//! - the paper's scheme (Euler-Maruyama for the speeds, then the gaps with the new speeds) is,
//!   mode by mode, an exact 2-dim linear recursion ẑ⁺ = M_j ẑ + noise of covariance Q_j
//!   ([`scheme_step`], [`scheme_noise`]), which gives the moments a simulation at step δt must
//!   match exactly.
//!
//! - the BAOAB splitting of [`phcf_core::Baoab`] is likewise an exact linear recursion per mode
//!   ([`baoab_step`], [`baoab_noise`]), with p̄ the exact OU process ([`baoab_transient`],
//!   [`baoab_stationary`]); [`stability_limit`] is the largest stable step of each scheme.
//!
//! From these: the eigenvalues and stability verdicts ([`eigenvalues`], [`stability`],
//! [`scheme_stability`]), the Gaussian limit laws ([`stationary`], [`scheme_stationary`]), the
//! transient moments from the uniform start ([`scheme_transient`], [`continuous_transient`]) and
//! the power balance of the Hamiltonian ([`power_balance`]). Everything is a pure function of
//! validated [`phcf_core`] parameters; nothing is simulated.
//!
//! # Example
//!
//! ```
//! use phcf_core::{Control, Model, TimeGrid};
//!
//! // The closed loop of the seed's Fig. 3: unstable, although p̄ still converges.
//! let fig3 = Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0)?)?;
//! let s = phcf_theory::stability(&fig3);
//! assert!(!s.stable && s.max_re_lambda > 0.0);
//! assert_eq!(s.sufficient.map(|c| c.holds), Some(false)); // γT + 2(αT)² = 1.5 ≯ 2
//!
//! // The open loop of Fig. 2 converges to a Gaussian law with Var[p̄] = σ²/(2γN).
//! let fig2 = Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::open_loop(0.1, 2.05)?)?;
//! let law = phcf_theory::stationary(&fig2);
//! assert!((law.mean_speed_variance.unwrap() - 1.0 / (2.0 * 0.1 * 20.0)).abs() < 1e-15);
//!
//! // The scheme at δt = 0.01 has its own law, which its transient moments approach.
//! let grid = TimeGrid::new(0.01, 400.0, 100.0)?;
//! let tr = phcf_theory::scheme_transient(&fig2, &grid, fig2.uniform_speed());
//! let limit = phcf_theory::scheme_stationary(&fig2, grid.dt()).speed_variance.unwrap();
//! assert!((tr.speed_variance[4] / limit - 1.0).abs() < 1e-6);
//! # Ok::<(), phcf_core::ParamError>(())
//! ```
#![deny(missing_docs)]

mod baoab;
#[cfg(test)]
mod dense;
mod eigen;
mod exact;
#[cfg(test)]
mod fixtures;
mod linearisation;
mod lyapunov;
mod modes;
mod moments;
mod parallel;
mod power;
mod scheme;
mod stability;
mod stationary;
mod transient;
mod waves;

pub use baoab::{
    baoab_moments, baoab_noise, baoab_stability, baoab_stationary, baoab_step, baoab_transient,
    stability_limit, stability_of, stationary_of, transient_of,
};
pub use eigen::{eigenvalues, max_re_lambda};
pub use exact::{ExactTransition, exact_step, exact_transition};
pub use linearisation::{Linearisation, TheoryKind, kink_note};
pub use modes::{ModeMatrix, mode_drift, mode_noise};
pub use moments::Moments;
pub use nalgebra::Complex;
pub use power::{PowerBalance, power_balance};
pub use scheme::{
    SchemeStability, scheme_eigenvalues, scheme_growth_rate, scheme_noise, scheme_stability,
    scheme_step,
};
pub use stability::{Criterion, Stability, Sufficient, stability};
pub use stationary::{Stationary, scheme_stationary, stationary};
pub use transient::{
    Transient, continuous_moments, continuous_transient, scheme_moments, scheme_transient,
};
pub use waves::{ModeWave, dominant_wave, long_wave_speed, mode_waves};
