//! Giles' adaptive MLMC algorithm (Oper. Res. 56 (2008) 607–617; Acta Numer. 24 (2015) 259–328,
//! Algorithm 1 and the `mlmc.m` of 2015) and his `mlmc_test` (the convergence and complexity
//! tests of the level estimator).

use super::level::{LevelSums, sample_level};
use super::problem::{MAX_LEVEL, Problem};
use crate::error::EnsembleError;
use crate::studies::fit::ols;

/// The options of the adaptive algorithm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// N_0, the initial samples of each new level (Giles' `N0`), ≥ 2.
    pub initial_samples: u64,
    /// The levels 0..=L_min to start with (Giles' `Lmin` = 2), ≥ 2.
    pub min_level: u32,
    /// The finest level allowed (Giles' `Lmax`), ≤ [`MAX_LEVEL`].
    pub max_level: u32,
    /// θ, the share of ε² given to the bias: variance ≤ (1 − θ)ε², bias ≤ √θ ε (Giles: 0.5).
    pub theta: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options { initial_samples: 200, min_level: 2, max_level: 10, theta: 0.5 }
    }
}

impl Options {
    /// Checks the ranges (the message names the flag).
    pub fn validate(&self) -> Result<(), EnsembleError> {
        let bad = |m: String| Err(EnsembleError::Invalid(m));
        if self.initial_samples < 2 {
            return bad(format!("--initial-samples {}: must be >= 2", self.initial_samples));
        }
        if self.min_level < 2 {
            return bad(format!("the minimum level {}: must be >= 2", self.min_level));
        }
        if self.max_level < self.min_level || self.max_level > MAX_LEVEL {
            return bad(format!(
                "--max-level {}: must be from {} to {MAX_LEVEL}",
                self.max_level, self.min_level
            ));
        }
        if !(self.theta > 0.0 && self.theta < 1.0) {
            return bad(format!("theta {}: must be in (0, 1)", self.theta));
        }
        Ok(())
    }
}

/// The result of [`mlmc`] at one ε.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// ε, the RMSE target.
    pub epsilon: f64,
    /// The MLMC estimate Σ_l mean(P_l − P_{l−1}) of E\[P_L\].
    pub estimate: f64,
    /// Its standard error √(Σ_l V_l/N_l).
    pub std_error: f64,
    /// The estimated remaining bias |E\[P − P_L\]| (Giles 2015: max over the last three levels
    /// of |mean correction|·2^{−α(L−l)}, divided by 2^α − 1).
    pub bias: f64,
    /// The sums of each level 0..=L.
    pub levels: Vec<LevelSums>,
    /// The fitted weak order α, variance order β and cost order γ (each ≥ 0.5, as Giles).
    pub alpha: f64,
    /// See `alpha`.
    pub beta: f64,
    /// See `alpha`.
    pub gamma: f64,
    /// The bias estimate still exceeded √θ ε at the finest level allowed (Giles' "failed to
    /// achieve weak convergence").
    pub reached_max_level: bool,
}

impl Estimate {
    /// The MLMC cost Σ_l N_l C_l, in vehicle-steps.
    pub fn cost(&self) -> u64 {
        self.levels.iter().map(|s| s.cost).sum()
    }

    /// The standard Monte-Carlo cost for the same RMSE, in vehicle-steps: with the variance
    /// `var_fine` of P_L, the V\[P_L\]/((1 − θ)ε²) samples one fine path each, N T/δt_L
    /// vehicle-steps (the same bias, since it runs at δt_L; Giles counts a coupled sample's
    /// cost instead, 1.5 times more).
    pub fn standard_cost(&self, p: &Problem, var_fine: f64, theta: f64) -> f64 {
        let fine = (p.model().vehicles() as u64 * p.steps(self.finest())) as f64;
        var_fine * fine / ((1.0 - theta) * self.epsilon * self.epsilon)
    }

    /// V\[P\] for [`Estimate::standard_cost`] without a convergence test: V\[P_l\] of the level
    /// with the most samples (level 0 in practice; V\[P_l\] changes by O(δt_l) between levels,
    /// while the finest levels hold a handful of samples).
    pub fn var_for_standard_cost(&self) -> f64 {
        let most = self.levels.iter().max_by_key(|s| s.samples).expect("a level");
        most.var_fine()
    }

    /// The finest level L.
    pub fn finest(&self) -> u32 {
        self.levels.len() as u32 - 1
    }
}

/// The least-squares slope ([`ols`]) of log₂ y_l on l over the levels `from..y.len()` with a
/// finite log, or None with fewer than two such levels.
pub fn log2_slope(y: &[f64], from: usize) -> Option<f64> {
    let (x, ly): (Vec<f64>, Vec<f64>) =
        (from..y.len()).map(|l| (l as f64, y[l].log2())).filter(|(_, v)| v.is_finite()).unzip();
    (x.len() >= 2).then(|| ols(&x, &ly).slope)
}

/// Giles' optimal samples N_l = ⌈√(V_l/C_l) Σ_k √(V_k C_k) / ((1 − θ)ε²)⌉, which minimise the
/// cost Σ N_l C_l subject to Σ V_l/N_l ≤ (1 − θ)ε².
pub fn optimal_samples(v: &[f64], c: &[f64], epsilon: f64, theta: f64) -> Vec<u64> {
    let total: f64 = v.iter().zip(c).map(|(v, c)| (v * c).sqrt()).sum();
    v.iter()
        .zip(c)
        .map(|(v, c)| ((v / c).sqrt() * total / ((1.0 - theta) * epsilon * epsilon)).ceil() as u64)
        .collect()
}

/// Giles' adaptive MLMC estimate of E\[P\] to RMSE ε, on the current rayon pool.
///
/// Start with levels 0..=L_min and N_0 samples each; then repeat: (1) add the missing samples
/// dN_l of each level (samples N_l..N_l + dN_l of its streams, so the run is a pure function
/// of the seed); (2) from the sums, m_l = |mean(P_l − P_{l−1})|, V_l its variance, C_l the
/// vehicle-steps per sample (measured by counting, so deterministic: N(T/δt_l + T/δt_{l−1}));
/// for l ≥ 2, m_l ← max(m_l, ½ m_{l−1}/2^α) and V_l ← max(V_l, ½ V_{l−1}/2^β) (Giles' guard
/// against a correction that is zero by chance); α, β, γ by least squares of log₂ m_l, log₂ V_l,
/// log₂ C_l on l over l = 1..L (each at least ½); (3) N_l by [`optimal_samples`], dN_l =
/// max(0, N_l − samples so far); (4) once no level needs more than 1 % more samples, the bias
/// estimate [`Estimate::bias`]; if it exceeds √θ ε, add level L + 1 (V_{L+1} = V_L/2^β,
/// C_{L+1} = C_L 2^γ) unless L is the finest allowed. Stops when no samples are missing.
pub fn mlmc(p: &Problem, epsilon: f64, opts: &Options) -> Result<Estimate, EnsembleError> {
    opts.validate()?;
    if !(epsilon.is_finite() && epsilon > 0.0) {
        return Err(EnsembleError::Invalid(format!("--epsilon {epsilon}: must be > 0")));
    }
    let theta = opts.theta;
    let (mut alpha, mut beta, mut gamma) = (0.0f64, 0.0f64, 0.0f64);
    let mut big_l = opts.min_level as usize;
    let mut sums = vec![LevelSums::default(); big_l + 1];
    let mut dn = vec![opts.initial_samples; big_l + 1];
    let mut reached_max_level = false;
    let mut ml = Vec::new();
    while dn.iter().any(|&d| d > 0) {
        if let Some(l) = dn.iter().zip(&sums).position(|(d, s)| d + s.samples > 1 << 32) {
            return Err(EnsembleError::Invalid(format!(
                "--epsilon {epsilon}: level {l} would need more than 2^32 samples"
            )));
        }
        for (l, &d) in dn.iter().enumerate() {
            if d > 0 {
                check_steps(p, l as u32)?;
                let from = sums[l].samples;
                let s = sample_level(p, l as u32, from..from + d);
                if s.non_finite > 0 {
                    return Err(diverged(p, l as u32));
                }
                sums[l].merge(&s);
            }
        }
        ml = sums.iter().map(|s| s.mean_diff().abs()).collect::<Vec<_>>();
        let mut vl: Vec<f64> = sums.iter().map(LevelSums::var_diff).collect();
        let cl: Vec<f64> = sums.iter().map(LevelSums::cost_per_sample).collect();
        for l in 2..=big_l {
            ml[l] = ml[l].max(0.5 * ml[l - 1] / 2f64.powf(alpha));
            vl[l] = vl[l].max(0.5 * vl[l - 1] / 2f64.powf(beta));
        }
        alpha = log2_slope(&ml, 1).map_or(alpha, |s| -s).max(0.5);
        beta = log2_slope(&vl, 1).map_or(beta, |s| -s).max(0.5);
        gamma = log2_slope(&cl, 1).map_or(gamma, |s| s).max(0.5);
        let ns = optimal_samples(&vl, &cl, epsilon, theta);
        dn = ns.iter().zip(&sums).map(|(n, s)| n.saturating_sub(s.samples)).collect();
        let converged = dn.iter().zip(&sums).all(|(&d, s)| d as f64 <= 0.01 * s.samples as f64);
        if converged && remaining_bias(&ml, alpha) > theta.sqrt() * epsilon {
            if big_l as u32 >= opts.max_level {
                reached_max_level = true;
            } else {
                big_l += 1;
                let mut vl = vl;
                let mut cl = cl;
                vl.push(vl[big_l - 1] / 2f64.powf(beta));
                cl.push(cl[big_l - 1] * 2f64.powf(gamma));
                sums.push(LevelSums::default());
                let ns = optimal_samples(&vl, &cl, epsilon, theta);
                dn = ns.iter().zip(&sums).map(|(n, s)| n.saturating_sub(s.samples)).collect();
            }
        }
    }
    let estimate = sums.iter().map(LevelSums::mean_diff).sum();
    let variance: f64 = sums.iter().map(|s| s.var_diff() / s.samples as f64).sum();
    Ok(Estimate {
        epsilon,
        estimate,
        std_error: variance.sqrt(),
        bias: remaining_bias(&ml, alpha),
        levels: sums,
        alpha,
        beta,
        gamma,
        reached_max_level,
    })
}

/// Giles' 2015 bias estimate: max_{i=0,1,2} m_{L−i} 2^{−αi} / (2^α − 1).
fn remaining_bias(ml: &[f64], alpha: f64) -> f64 {
    let big_l = ml.len() - 1;
    let m = (0..3.min(big_l + 1)).map(|i| ml[big_l - i] * 2f64.powf(-alpha * i as f64));
    m.fold(0.0, f64::max) / (2f64.powf(alpha) - 1.0)
}

/// The discrete increments count the time step in 32 bits (`phcf_core::discrete`'s contract:
/// k < 2³²), so under a discrete noise a level of 2³² fine steps or more is refused (the
/// Gaussian streams count in 64 bits).
pub(super) fn check_steps(p: &Problem, level: u32) -> Result<(), EnsembleError> {
    if p.noise().is_gaussian() || p.steps(level) < 1 << 32 {
        return Ok(());
    }
    Err(EnsembleError::Invalid(format!(
        "level {level} would take {} steps: under time.noise = \"{}\" a level takes fewer \
         than 2^32 (lower --max-level or --levels)",
        p.steps(level),
        p.noise().name()
    )))
}

fn diverged(p: &Problem, level: u32) -> EnsembleError {
    EnsembleError::Invalid(format!(
        "a path of MLMC level {level} (δt = {}) is not finite at T = {}: the scheme diverges",
        p.dt(level),
        p.horizon()
    ))
}

/// Giles' consistency check of level l against level l − 1:
/// |m_d + m_{l−1} − m_l| / (3(√(V_d/N_l) + √(V_{l−1}/N_{l−1}) + √(V_l/N_l))), with m_d, V_d the
/// mean and variance of P_l − P_{l−1} and m_l, V_l those of P_l: above 1, the identity
/// E\[P_l − P_{l−1}\] = E\[P_l\] − E\[P_{l−1}\] fails at 3 standard errors (with equal N this is
/// `mlmc_test`'s formula).
pub fn consistency(prev: &LevelSums, cur: &LevelSums) -> f64 {
    let se = |v: f64, s: &LevelSums| (v / s.samples as f64).sqrt();
    let num = (cur.mean_diff() + prev.mean_fine() - cur.mean_fine()).abs();
    num / (3.0 * (se(cur.var_diff(), cur) + se(prev.var_fine(), prev) + se(cur.var_fine(), cur)))
}

/// One level of the convergence test of [`mlmc_test`].
#[derive(Debug, Clone, PartialEq)]
pub struct TestLevel {
    /// The level l.
    pub level: u32,
    /// δt_l.
    pub dt: f64,
    /// The sums of its N samples.
    pub sums: LevelSums,
    /// Giles' consistency check |E\[P_l − P_{l−1}\] − (E\[P_l\] − E\[P_{l−1}\])| /
    /// (3(√V\[P_l − P_{l−1}\] + √V\[P_{l−1}\] + √V\[P_l\])/√N), 0 on level 0: above 1 the identity
    /// E\[P_l − P_{l−1}\] = E\[P_l\] − E\[P_{l−1}\] fails at 3 standard errors (a coupling error).
    pub check: f64,
}

/// The MLMC complexity test at one ε.
#[derive(Debug, Clone, PartialEq)]
pub struct Complexity {
    /// The adaptive estimate.
    pub estimate: Estimate,
    /// The standard Monte-Carlo cost for the same RMSE: V\[P_L\] · N T/δt_L / ((1 − θ)ε²)
    /// vehicle-steps (samples for the variance (1 − θ)ε² at the finest step, each one fine path;
    /// V\[P_L\] from the convergence test when it ran level L, else [`Estimate::var_for_standard_cost`]).
    pub std_cost: f64,
}

impl Complexity {
    /// The saving, standard cost / MLMC cost.
    pub fn saving(&self) -> f64 {
        self.std_cost / self.estimate.cost() as f64
    }
}

/// Giles' `mlmc_test` report.
#[derive(Debug, Clone, PartialEq)]
pub struct TestReport {
    /// The samples per level of the convergence test.
    pub samples: u64,
    /// Levels 0..=L of the convergence test.
    pub levels: Vec<TestLevel>,
    /// α, β by least squares of −log₂|mean(P_l − P_{l−1})| and −log₂ V\[P_l − P_{l−1}\] on l over
    /// l = ⌈0.4 L⌉..L (at least from 1; Giles' asymptotic range), γ = log₂(C_L/C_{L−1}).
    pub alpha: f64,
    /// See `alpha`.
    pub beta: f64,
    /// See `alpha`.
    pub gamma: f64,
    /// The complexity test, one per ε.
    pub complexity: Vec<Complexity>,
}

impl TestReport {
    /// Giles' warnings of the convergence test, in his words: kurtosis > 100 on the finest
    /// level, and any consistency check > 1.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if let Some(last) = self.levels.last() {
            let k = last.sums.kurtosis();
            if k > 100.0 {
                w.push(format!(
                    "WARNING: kurtosis on finest level = {k:.3}: indicates MLMC correction \
                     dominated by a few rare paths; for information on the connection to \
                     variance of sample variances, see http://mathworld.wolfram.com/\
                     SampleVarianceDistribution.html"
                ));
            }
        }
        let worst = self.levels.iter().map(|l| l.check).fold(0.0, f64::max);
        if worst > 1.0 {
            w.push(format!(
                "WARNING: maximum consistency error = {worst:.3}: indicates identity \
                 E[Pf-Pc] = E[Pf] - E[Pc] not satisfied"
            ));
        }
        w
    }
}

/// Giles' `mlmc_test`: N samples on each level 0..=L (the samples 0..N of each level's
/// streams), the per-level statistics and fitted orders, then [`mlmc`] at each ε with its cost
/// beside the standard Monte-Carlo cost.
pub fn mlmc_test(
    p: &Problem,
    samples: u64,
    levels: u32,
    epsilons: &[f64],
    opts: &Options,
) -> Result<TestReport, EnsembleError> {
    opts.validate()?;
    if samples < 2 {
        return Err(EnsembleError::Invalid(format!("--samples {samples}: must be >= 2")));
    }
    if !(1..=MAX_LEVEL).contains(&levels) {
        return Err(EnsembleError::Invalid(format!(
            "--levels {levels}: must be from 1 to {MAX_LEVEL}"
        )));
    }
    let mut rows: Vec<TestLevel> = Vec::new();
    for l in 0..=levels {
        check_steps(p, l)?;
        let sums = sample_level(p, l, 0..samples);
        if sums.non_finite > 0 {
            return Err(diverged(p, l));
        }
        let check = rows.last().map_or(0.0, |prev| consistency(&prev.sums, &sums));
        rows.push(TestLevel { level: l, dt: p.dt(l), sums, check });
    }
    let from = ((0.4 * levels as f64).ceil() as usize).max(1);
    let means: Vec<f64> = rows.iter().map(|r| r.sums.mean_diff().abs()).collect();
    let vars: Vec<f64> = rows.iter().map(|r| r.sums.var_diff()).collect();
    let fit =
        |y: &[f64]| log2_slope(y, from.min(levels as usize - 1).max(1)).map_or(f64::NAN, |s| -s);
    let (alpha, beta) = (fit(&means), fit(&vars));
    let cost = |l: usize| rows[l].sums.cost_per_sample();
    let gamma = if levels >= 2 {
        (cost(levels as usize) / cost(levels as usize - 1)).log2()
    } else {
        f64::NAN
    };
    let mut complexity = Vec::new();
    for &eps in epsilons {
        let estimate = mlmc(p, eps, opts)?;
        let finest = estimate.finest();
        let var = match rows.get(finest as usize) {
            Some(r) => r.sums.var_fine(),
            None => estimate.var_for_standard_cost(),
        };
        let std_cost = estimate.standard_cost(p, var, opts.theta);
        complexity.push(Complexity { estimate, std_cost });
    }
    Ok(TestReport { samples, levels: rows, alpha, beta, gamma, complexity })
}
