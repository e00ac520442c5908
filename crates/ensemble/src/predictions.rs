//! The theory beside the estimates, from phcf-theory.

use crate::estimators::Predictions;
use crate::runner::Ensemble;
use phcf_theory::{stability, stability_of, stationary_of, transient_of};

/// |growth rate| below which the deviation process is called marginal (no theory value).
const MARGINAL: f64 = 1e-12;

impl Predictions {
    /// The predictions for `ens`: the exact moments of its scheme (`ens.scheme`: the paper's or
    /// BAOAB) at its step δt (what a finite-δt simulation must match), and the continuous-time stability verdict and max Re λ.
    ///
    /// The theory of a limit estimate (a per-replica average over the window) is the window
    /// average of the scheme's exact transient moment, which is the estimator's exact
    /// expectation and equals the stationary limit once the window is past the transient; it
    /// is `None` when the regime has no limit.
    pub fn new(ens: &Ensemble) -> Self {
        let (model, grid) = (&ens.model, &ens.grid);
        let p0 = ens.initial_speed.unwrap_or(model.uniform_speed());
        let tr = transient_of(ens.scheme, model, grid, p0);
        let st = stationary_of(ens.scheme, model, grid.dt());
        let ss = stability_of(ens.scheme, model, grid.dt());
        let exact = stability(model);
        let last = tr.mean_speed.len() - 1;
        let window = ens.window_start();
        // The expectation of a window average is the window average of the exact transient
        // moment; past the transient it is the stationary limit itself.
        let avg = |v: &[f64]| v[window..].iter().sum::<f64>() / (v.len() - window) as f64;
        let growth_rate = if ss.stable {
            Some(0.0)
        } else if ss.growth_rate > MARGINAL {
            Some(2.0 * ss.growth_rate)
        } else {
            None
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
