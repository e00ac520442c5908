//! Warnings for input that is valid but physically doubtful: one line each, saying what
//! theory predicts.

use phcf_core::Control;
use phcf_ensemble::{Predictions, normal_cdf};
use phcf_scenario::Scenario;

/// P(Δq_n < 0) at the horizon above which a warning is given.
const NEGATIVE_GAP: f64 = 1e-6;

/// The warnings for a scenario, given its predictions.
pub fn physical(s: &Scenario, p: &Predictions) -> Vec<String> {
    // A nonlinear closed loop is judged by its linearisation (none at a kink of V).
    let stab = phcf_theory::continuous::stability(&s.model);
    let closed = matches!(s.model.control(), Control::ClosedLoop { .. } | Control::Feedback { .. });
    if closed
        && !stab.stable
        && stab.criterion != phcf_theory::continuous::Criterion::NoLinearisation
    {
        let suff = stab
            .sufficient
            .map_or(String::new(), |c| format!(", γT + 2(αT)² = {:.4} <= 2", c.value));
        return vec![format!(
            "closed-loop parameters violate the exact stability condition (mode j = {}{suff}): \
             theory predicts the speed variance grows like exp({:.4} t) (2 max Re λ) into \
             stop-and-go waves, while the mean speed still converges to {:.4}",
            stab.worst_mode,
            2.0 * stab.max_re_lambda,
            s.model.uniform_speed()
        )];
    }
    let p_neg = normal_cdf(-p.gap_mean() / p.final_gap_sd());
    if p_neg > NEGATIVE_GAP {
        return vec![format!(
            "gaps may become negative (the quadratic potential does not prevent collisions): \
             theory gives P(gap < 0) = {p_neg:.2e} per vehicle at t = {}",
            p.horizon()
        )];
    }
    Vec::new()
}

/// The warning for a step beyond the largest stable step of the scenario's scheme
/// (phcf-theory's `stability_limit`, of the linearisation for a nonlinear model), if any.
pub fn step_size(s: &Scenario) -> Option<String> {
    let linear = s.model.linearised().ok()?;
    let limit = phcf_theory::integrator::stability_limit(s.scheme, &linear)?;
    let dt = s.grid.dt();
    (dt > limit).then(|| {
        format!(
            "time.dt = {dt} is beyond the stability limit of the {} scheme for this model \
             (δt < {limit:.6}): modes that decay in continuous time grow in the simulation",
            s.scheme.name()
        )
    })
}
