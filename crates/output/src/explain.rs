//! What the columns of `phcf run`'s final tables on stdout mean: one line per group of
//! quantities, which the binary prints under each table every time (README, "The tables on
//! stdout", says why not a flag).

use phcf_core::Integrator;
use phcf_ensemble::Ensemble;

/// The lines under the table of the observables at the horizon.
pub fn observables() -> Vec<String> {
    vec![
        "  mean ± SE across the replicas; median, [5 %, 95 %]: quantiles of their values; count: \
         still finite"
            .to_string(),
    ]
}

/// The lines under the table of the estimators (`summary.parquet`); `linearised` when some
/// theory value is of kind `linearised` (a nonlinear model).
pub fn estimators(ens: &Ensemble, linearised: bool) -> Vec<String> {
    let (from, horizon, dt) = (ens.stationary_from(), ens.grid().horizon(), ens.grid().dt());
    let mut lines = vec![
        "  estimate ± SE: the mean over the replicas of a per-replica value ± its standard error"
            .to_string(),
        format!(
            "  *_limit_*: averages over t ∈ [{from}, {horizon}]; diffusion: (p̄(T) − E p̄(T))²/T; \
             growth_rate: slope of log V"
        ),
        format!(
            "  theory, kind: exact (continuous time){}, linearised, or - if none; \
             z = (estimate − theory)/SE, |z| > 4 warns",
            match ens.integrator() {
                Integrator::Exact => String::new(),
                s => format!(", scheme (exact under {} at δt = {dt})", s.name()),
            }
        ),
        "  mean_speed_ks: KS distance of the final p̄ to its Gaussian law; ± SE column: its 1 % \
         critical value"
            .to_string(),
        "  max_re_lambda, stable (1 or 0): theory only; diverged_replicas, earliest_divergence_time: \
         counts"
            .to_string(),
            format!(
            "  collision_probability: the fraction of replicas in which some gap fell below \
             analysis.collision_gap = {} at some step (every step is checked; default d under \
             the log barrier, else ℓ for the closed loop and the saturated V, else 0); \
             earliest_collision_time: the first such time; collided_replicas: the replicas \
             stopped at a contact of the log barrier (a gap reached d)",
            ens.collision_gap()
        ),
    ];
    if linearised {
        lines.push(
            "  linearised: the linearisation at the uniform flow, the small-noise limit of a \
             nonlinear model; its z measures the nonlinearity, not an error (no warnings)"
                .to_string(),
        );
    }
    lines
}
