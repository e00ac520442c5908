//! The theory of a mixed ring ([`phcf_core::Fleet`]: every vehicle with its own control port
//! and σ_n), where the blocks of B are no longer circulant and the Fourier modes no longer
//! decouple. Everything is dense, in the seed's coordinates z = (Δq, p) ∈ R^{2N}, at the
//! uniform-speed equilibrium z* = (h, v*) of [`phcf_core::Equilibrium`]:
//!
//! - [`Ring`] (`linear.rs`): the linearisation dδz = B δz dt + Σ dW at z*, with
//!   (B δz)_{Δq_n} = δp_{n+1} − δp_n and
//!   (B δz)_{p_n} = (γ_n u_n'(h_n) + U''(h_n)) δΔq_n − U''(h_{n−1}) δΔq_{n−1} − γ_n δp_n +
//!   β (δp_{n+1} − 2δp_n + δp_{n−1}), ΣΣᵀ = diag(0, σ_n²) — exact for a fleet of linear
//!   controls under the quadratic potential (an Ornstein–Uhlenbeck process), the
//!   small-noise linearisation otherwise;
//! - `spectrum.rs`: its eigenvalues with the structural zero set aside, the verdict, the worst
//!   eigenvalue and its eigenvector's weight per class;
//! - `moments.rs`: the mean and covariance at every record time and in the limit, in
//!   continuous time (the exact transition over a record interval by Van Loan's exponential;
//!   the limit solves B C + C Bᵀ + ΣΣᵀ = 0) and under the paper's scheme at δt (the dense
//!   one-step map z⁺ = M z + c, its record-interval map by squaring, C ← A C Aᵀ + Q), and the
//!   observables they give, in [`crate::Transient`] and [`crate::Stationary`];
//! - `lyapunov.rs`: the discrete Lyapunov equation by doubling; `hqr.rs`: eigenvalues by the
//!   Francis iteration with exceptional shifts.
//!
//! # The structural zero
//!
//! Σ_n Δq_n = L is conserved: w = (1, …, 1, 0, …, 0) has wᵀB = 0 (every column of the
//! Δq-rows sums to zero), so B has the eigenvalue 0 with the left eigenvector w whatever the
//! fleet, and the hyperplane wᵀδz = 0 is invariant. The deviations of a run live in it. The
//! verdict is that of B on the hyperplane: with V the map (x_1..x_{N−1}, p) ↦
//! (x_1..x_{N−1}, −Σx, p) onto it and P the map that drops δΔq_N (P V = I), B V = V (P B V), so
//! the eigenvalues of the (2N−1)×(2N−1) matrix P B V are those of B but the structural zero.
//! Without any control (every γ_n = 0) Σ p_n is conserved too (the mean speed is a Brownian
//! motion, section 3.1 of the seed) and is set aside the same way; the mean speed then has no
//! limit. For a homogeneous fleet the eigenvalues are the circulant theory's of the modes
//! j ≥ 1 and −γ (mode 0), and the moments are those of [`crate::continuous`] and
//! [`crate::euler_maruyama`] (tested to 1e-10 relative).
//!
//! # Cost
//!
//! Dense: the eigenvalues are one Hessenberg reduction and QR iteration of order 2N − 1; the moments cost
//! two products of order 2N per record time. `phcf theory` computes the dense theory up to
//! [`DENSE_LIMIT`] vehicles (README, "Theory of a mixed ring", gives the measured times).

mod hqr;
mod linear;
mod lyapunov;
mod moments;
mod spectrum;
#[cfg(test)]
mod tests;

pub use linear::{MixedError, Ring};
pub use moments::Clock;
pub use spectrum::{ClassWeight, Spectrum};

/// The largest N for which `phcf theory` computes the dense theory of a mixed ring (its
/// eigenvalues, equilibrium and limit law take well under a second there; see the README).
pub const DENSE_LIMIT: usize = 200;
