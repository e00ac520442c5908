//! R independent AMS runs and their estimate: the mean, its standard error and confidence
//! interval, the cost in vehicle-steps, and plain Monte Carlo's cost at the same relative
//! error.

use super::ams::{Problem, RunResult};
use crate::error::EnsembleError;
use rayon::prelude::*;

/// The two-sided 95 % quantile of the standard normal law.
pub const Z95: f64 = 1.959_963_984_540_054;

/// Runs 0..R of `problem` in parallel (each a pure function of (seed, run)), calling
/// `done` as each finishes; the results in run order.
pub fn run_all(
    problem: &Problem,
    runs: u32,
    done: &(dyn Fn(&RunResult) + Sync),
) -> Result<Vec<RunResult>, EnsembleError> {
    (0..runs)
        .into_par_iter()
        .map(|r| {
            let out = problem.run(r)?;
            done(&out);
            Ok(out)
        })
        .collect()
}

/// The estimate of R runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// R.
    pub runs: u32,
    /// p̂ = the mean of the runs' estimates (unbiased).
    pub estimate: f64,
    /// s/√R, s the sample standard deviation of the runs' estimates.
    pub std_error: f64,
    /// std_error / estimate (NaN when the estimate is 0).
    pub relative_error: f64,
    /// The 95 % interval p̂ ± 1.96 SE (normal; cut at 0).
    pub ci_low: f64,
    /// Its upper end.
    pub ci_high: f64,
    /// The mean number of iterations per run.
    pub mean_iterations: f64,
    /// The runs that ended extinct (every replica killed: p̂ = 0).
    pub extinct: u32,
    /// Vehicle-steps of all runs (N × steps, replays included).
    pub cost: u64,
    /// Of them, the replays of branch points.
    pub replay_cost: u64,
    /// Vehicle-steps of plain Monte Carlo at the same relative error: n_MC paths of N·K
    /// vehicle-steps with p(1 − p)/(n_MC p²) = (SE/p̂)², i.e. n_MC = (1 − p̂)/(p̂ (SE/p̂)²).
    /// None when p̂ = 0 or SE = 0.
    pub plain_mc_cost: Option<f64>,
}

impl Estimate {
    /// The estimate of `results` for paths of `vehicles` × `steps` vehicle-steps.
    ///
    /// # Panics
    /// If there are fewer than 2 results.
    pub fn of(results: &[RunResult], vehicles: usize, steps: u64) -> Estimate {
        assert!(results.len() >= 2, "an SE needs 2 runs");
        let r = results.len() as f64;
        let mean = results.iter().map(|x| x.estimate).sum::<f64>() / r;
        let var = results.iter().map(|x| (x.estimate - mean).powi(2)).sum::<f64>() / (r - 1.0);
        let se = (var / r).sqrt();
        let rel = se / mean;
        let n = vehicles as u64;
        let plain = (mean > 0.0 && se > 0.0)
            .then(|| (1.0 - mean) / (mean * rel * rel) * (vehicles as f64) * steps as f64);
        Estimate {
            runs: results.len() as u32,
            estimate: mean,
            std_error: se,
            relative_error: if mean > 0.0 { rel } else { f64::NAN },
            ci_low: (mean - Z95 * se).max(0.0),
            ci_high: mean + Z95 * se,
            mean_iterations: results.iter().map(|x| x.iterations() as f64).sum::<f64>() / r,
            extinct: results.iter().filter(|x| x.extinct).count() as u32,
            cost: results.iter().map(|x| x.steps * n).sum(),
            replay_cost: results.iter().map(|x| x.replay_steps * n).sum(),
            plain_mc_cost: plain,
        }
    }
}
