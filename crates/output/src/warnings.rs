//! Warnings (printed by `phcf run` before the work) for input that is valid but physically doubtful: one line each, saying what
//! theory predicts.

use phcf_core::Control;
use phcf_ensemble::{Predictions, normal_cdf};
use phcf_scenario::Scenario;
use phcf_theory::linearisation::Linearisation;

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
        let grows = format!(
            "theory{} predicts the speed variance grows like exp({:.4} t) (2 max Re λ) into \
             stop-and-go waves, while the mean speed still converges to {:.4}",
            if s.model.is_linear() { "" } else { " (linearised)" },
            2.0 * stab.max_re_lambda,
            s.model.uniform_speed()
        );
        if !s.model.is_linear() {
            return vec![linearised_instability(s, &stab, &grows)];
        }
        let suff = stab
            .sufficient
            .map_or(String::new(), |c| format!(", γT + 2(αT)² = {:.4} <= 2", c.value));
        return vec![format!(
            "closed-loop parameters violate the exact stability condition (mode j = {}{suff}): \
             {grows}",
            stab.worst_mode,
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

/// The instability warning of a nonlinear closed loop, in the words of its linearisation at the
/// uniform gap h*: Bando's criterion γ > V'(h*)(1 + cos 2π/N) where it is the exact condition
/// (U''(h*) = 0 and β = 0, the optimal-velocity model), else the linear model's condition on
/// the equivalent parameters T_eq = 1/V'(h*) and α_eq² = U''(h*).
fn linearised_instability(
    s: &Scenario,
    stab: &phcf_theory::continuous::Stability,
    grows: &str,
) -> String {
    let Ok(lin) = Linearisation::of(&s.model) else {
        return format!("the linearised closed loop is unstable: {grows}");
    };
    let (h, a2) = (lin.gap(), lin.curvature());
    let slope = lin.slope().unwrap_or(f64::NAN);
    let n = s.model.vehicles() as f64;
    if a2 == 0.0 && s.model.beta() == 0.0 {
        let bound = slope * (1.0 + (2.0 * std::f64::consts::PI / n).cos());
        return format!(
            "the linearised closed loop violates Bando's stability criterion γ > V'(h*)(1 + cos \
             2π/N) at the uniform gap h* = {h:.4} (γ = {:.4} <= {bound:.4}, V'(h*) = {slope:.4}, \
             N = {}; mode j = {}): {grows}",
            s.model.gamma(),
            s.model.vehicles(),
            stab.worst_mode,
        );
    }
    let t = 1.0 / slope;
    let suff = stab
        .sufficient
        .map_or(String::new(), |c| format!(", γT_eq + 2(α_eq T_eq)² = {:.4} <= 2", c.value));
    format!(
        "the linearised closed loop at the uniform gap h* = {h:.4}, with the equivalent \
         parameters T_eq = 1/V'(h*) = {t:.4} and α_eq² = U''(h*) = {a2:.4}, violates the exact \
         stability condition (mode j = {}{suff}): {grows}",
        stab.worst_mode,
    )
}

/// The warning for a step beyond the largest stable step of the scenario's scheme
/// (phcf-theory's `stability_limit`, of the linearisation for a nonlinear model), if any.
pub fn step_size(s: &Scenario) -> Option<String> {
    let linear = s.model.linearised().ok()?;
    let dt = s.grid.dt();
    let limit = phcf_theory::integrator::stability_limit_below(s.integrator, &linear, dt)?;
    Some(format!(
        "time.dt = {dt} is beyond the stability limit of the {} scheme for this model ({}): \
         modes that decay in continuous time grow in the simulation",
        s.integrator.name(),
        limit_text(limit)
    ))
}

/// The largest stable step as printed: "δt < 2.000000" (6 decimals) down to 10⁻⁴, scientific
/// below ("δt < 2.00000e-6" for γ = 10⁶), and a sentence when every representable step is
/// unstable.
fn limit_text(limit: f64) -> String {
    if limit == 0.0 {
        "no representable δt is stable".to_string()
    } else {
        format!("δt < {}", crate::number(limit, 6))
    }
}
