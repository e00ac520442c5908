//! Multilevel Monte Carlo (Giles 2008, 2015) of E\[P(X_T)\] with the paper's scheme on coupled
//! counter-based streams.
//!
//! Level l steps δt_l = δt_0/2^l. Its estimator is the mean over independent samples of
//! P_l − P_{l−1}, the quantity on a fine path at δt_l minus the same quantity on a coarse path
//! at δt_{l−1} driven by the same Brownian path (P_{−1} = 0), so that
//! E\[P_L\] = Σ_{l=0}^{L} E\[P_l − P_{l−1}\] telescopes while the corrections' variances V_l decay
//! (with additive noise Euler–Maruyama has strong order 1, so V_l = O(δt_l²), β = 2, against a
//! cost C_l ∝ 2^l, γ = 1): the RMSE ε then costs O(ε⁻²) vehicle-steps instead of the O(ε⁻³) of
//! plain Monte Carlo with a first-order scheme.
//!
//! Under a discrete noise ([`Problem::with_noise`], `time.noise` two-point or three-point) the
//! fine path takes the discrete increments of the level's stream and the coarse path a coupled
//! increment of each fine pair with exactly the fine law ([`phcf_core::coarse`]), so the levels
//! still telescope exactly; but no such coupling keeps the paths together, V_l tends to a
//! constant (β = 0 < γ) and the cost is O(ε⁻³), more than plain Monte Carlo's. Giles'
//! algorithm stays correct for β = 0 (it never assumes β > γ: the samples come from the
//! measured V_l, the new level's first guess V_L/2^β with β ≥ ½ is corrected by the next
//! pass), but its bias estimate then rests on corrections as noisy as the estimate itself.
//!
//! - [`LevelStream`]: the stream family of the levels (documented contract).
//! - [`coupled_sample`], [`sample_level`], [`LevelSums`]: the coupled level estimator (under a
//!   discrete noise, `discrete.rs`).
//! - [`mlmc`]: Giles' adaptive algorithm; [`mlmc_test`]: his convergence and complexity tests.
//! - [`Problem`], [`Quantity`], [`default_dt0`]: what is estimated, and the step of level 0.
//!
//! ```
//! use phcf_core::{Control, Model, State};
//! use phcf_ensemble::mlmc::{Options, Problem, Quantity, default_dt0, mlmc, with_threads};
//!
//! let model = Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0)?)?;
//! let dt0 = default_dt0(&model, 0.1, 1.0).unwrap(); // record interval 0.1, T = 1
//! let q = Quantity::parse("speed_variance")?; // E[V(T)]
//! let p = Problem::new(model, State::uniform(&model, None)?, 1.0, dt0, 7, q)?;
//! let e = with_threads(2, || mlmc(&p, 0.02, &Options::default()))??;
//! let theory = q.theory(&model, 1.0, model.uniform_speed()).unwrap();
//! assert!(e.std_error <= 1.01 * 0.02 / 2f64.sqrt());
//! assert!((e.estimate - theory).abs() < 0.1); // a loose sanity bound, not a test
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod adaptive;
mod discrete;
mod level;
mod problem;
mod stream;

pub use adaptive::{
    Complexity, Estimate, Options, TestLevel, TestReport, consistency, log2_slope, mlmc, mlmc_test,
    optimal_samples,
};
pub use level::{Coupled, LevelSums, SAMPLE_BLOCK, coupled_sample, sample_level};
pub use problem::{MAX_LEVEL, Problem, Quantity, default_dt0, step_is_stable, time_and_dt0};
pub use stream::{LEVEL_TAG, LevelStream, level_seed};

/// Runs `f` on a rayon pool of `threads` threads (the level sums do not depend on it).
pub fn with_threads<T: Send>(
    threads: usize,
    f: impl FnOnce() -> T + Send,
) -> Result<T, crate::EnsembleError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| crate::EnsembleError::ThreadPool(e.to_string()))?;
    Ok(pool.install(f))
}

#[cfg(test)]
mod tests;
