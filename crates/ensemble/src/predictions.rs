//! The theory beside the estimates, from phcf-theory.

use crate::estimators::Predictions;
use crate::runner::Ensemble;
use phcf_core::Integrator;
use phcf_theory::{
    Transient, continuous_transient, scheme_stability, scheme_stationary, scheme_transient,
    stability, stationary,
};

/// |growth rate| below which the deviation process is called marginal (no theory value).
const MARGINAL: f64 = 1e-12;

impl Predictions {
    /// The predictions for `ens`: the scheme's exact moments at its step δt (what a finite-δt
    /// simulation must match), and the continuous-time stability verdict and max Re λ. Under
    /// the exact sampler (`Integrator::Exact`) the moments are those of the continuous-time
    /// model itself (transient at the record times, stationary, growth rate 2 max Re λ), which
    /// is what it samples ([`theory_kind`] = `exact`).
    ///
    /// The theory of a limit estimate (a per-replica average over the window) is the window
    /// average of the scheme's exact transient moment, which is the estimator's exact
    /// expectation and equals the stationary limit once the window is past the transient; it
    /// is `None` when the regime has no limit.
    pub fn new(ens: &Ensemble) -> Self {
        let (model, grid) = (&ens.model, &ens.grid);
        let p0 = ens.initial_speed.unwrap_or(model.uniform_speed());
        let exact = stability(model);
        let (tr, st, rate) = match ens.scheme {
            Integrator::EulerMaruyama => {
                let ss = scheme_stability(model, grid.dt());
                let rate = (ss.stable, ss.growth_rate);
                (scheme_transient(model, grid, p0), scheme_stationary(model, grid.dt()), rate)
            }
            Integrator::Exact => {
                let tr = continuous_at_records(ens, p0);
                (tr, stationary(model), (exact.stable, exact.max_re_lambda))
            }
        };
        let last = tr.mean_speed.len() - 1;
        let window = ens.window_start();
        // The expectation of a window average is the window average of the exact transient
        // moment; past the transient it is the stationary limit itself.
        let avg = |v: &[f64]| v[window..].iter().sum::<f64>() / (v.len() - window) as f64;
        let growth_rate = match rate {
            (true, _) => Some(0.0),
            (false, r) if r > MARGINAL => Some(2.0 * r),
            _ => None,
        };
        Predictions {
            mean_speed: tr.mean_speed.clone(),
            final_mean_speed_variance: tr.mean_speed_variance[last],
            final_deviation_sd: tr.relative_speed_variance[last].sqrt(),
            gap_mean: model.mean_gap(),
            final_gap_sd: tr.vehicle_gap_variance[last].sqrt(),
            horizon: grid.horizon(),
            window_times: (window..grid.records()).map(|i| grid.record_time(i)).collect(),
            limit_mean_speed: st.mean_speed.map(|_| avg(&tr.mean_speed)),
            limit_mean_speed_variance: st.mean_speed_variance.map(|_| avg(&tr.mean_speed_variance)),
            limit_speed_variance: st.speed_variance.map(|_| avg(&tr.speed_variance)),
            limit_gap_variance: st.gap_variance.map(|_| avg(&tr.gap_variance)),
            growth_rate,
            max_re_lambda: exact.max_re_lambda,
            stable: exact.stable,
        }
    }
}

/// The continuous-time transient moments at the record times of `ens` (t = 0 included).
fn continuous_at_records(ens: &Ensemble, p0: f64) -> Transient {
    let times: Vec<f64> = (0..ens.grid.records()).map(|i| ens.grid.record_time(i)).collect();
    continuous_transient(&ens.model, &times, p0)
}

/// What the theory values of a run are (the seam for the `theory_kind` column of
/// summary.parquet, DESIGN.md "The general model class"): `exact` (the continuous-time
/// model) under the exact sampler, `scheme` (exact under the paper's scheme at δt) otherwise.
pub fn theory_kind(scheme: Integrator) -> &'static str {
    match scheme {
        Integrator::EulerMaruyama => "scheme",
        Integrator::Exact => "exact",
    }
}
