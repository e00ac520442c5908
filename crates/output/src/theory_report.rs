//! The theory of a scenario as the JSON of `phcf theory` (the table the binary prints reads the
//! same values): the predictions of the seed's section 3 for a homogeneous ring (linearised at
//! its uniform flow for a nonlinear model: every number is then of kind `linearised`; for the
//! linear model the continuous-time values are `exact` and the scheme's `scheme`; at a kink of V
//! a note instead of numbers), and for a mixed fleet its equilibrium per class, the dense
//! linearisation's verdict, worst eigenvalue, class weights and limits (phcf_theory::mixed;
//! beyond phcf_theory::mixed::DENSE_LIMIT vehicles the equilibrium only, with a note).

use phcf_core::{Control, Fleet, Integrator, Model, ParamError};
use phcf_scenario::Scenario;
use phcf_theory::mixed::{Clock, DENSE_LIMIT, MixedError, Ring};
use phcf_theory::{
    continuous, continuous::Criterion, integrator, linearisation, linearisation::Linearisation,
    waves,
};
use serde_json::{Value, json};

/// The theory of a scenario as JSON (the `--format json` output; the table prints the same):
/// [`fleet_json`] for a mixed fleet (then `true`), else [`model_json`] of its ring.
///
/// # Errors
/// The mixed fleet has no uniform-speed equilibrium (the scenario's exit 2).
pub fn theory_json(s: &Scenario) -> Result<(Value, bool), ParamError> {
    match s.fleet.as_ref().filter(|f| !f.is_homogeneous()) {
        Some(f) => Ok((fleet_json(&s.name, &s.model, f, s.grid.dt(), s.initial_speed)?, true)),
        None => Ok((model_json(&s.name, &s.model, s.integrator, s.grid.dt()), false)),
    }
}

/// The limit law `x` as JSON: one number per observable, by the names the tables print.
fn limits(x: &phcf_theory::Stationary) -> Value {
    json!({
        "mean_speed": x.mean_speed,
        "mean_speed_variance": x.mean_speed_variance,
        "speed_variance": x.speed_variance,
        "gap_variance": x.gap_variance,
        "vehicle_speed_variance": x.vehicle_speed_variance,
        "speed_deviation_variance": x.relative_speed_variance,
        "vehicle_gap_variance": x.vehicle_gap_variance,
        "energy": x.energy,
    })
}

/// The theory of `model` under `scheme` at step δt as JSON.
pub fn model_json(name: &str, model: &Model, scheme: Integrator, dt: f64) -> Value {
    let control = model.control().kind();
    let function = model.control().function_name();
    let potential = model.potential().name();
    let lin = match Linearisation::of(model) {
        Ok(lin) => lin,
        Err(kink) => {
            return json!({ "scenario": name, "control": control, "function": function,
                           "potential": potential, "note": linearisation::kink_note(&kink) });
        }
    };
    let m = lin.model();
    let st = continuous::stability(m);
    let ss = integrator::stability(scheme, m, dt);
    let cont = continuous::stationary(m);
    let disc = integrator::stationary(scheme, m, dt);
    // The largest stable δt of each scheme (of the linearisation for a nonlinear model).
    let limits_dt: serde_json::Map<String, Value> = Integrator::ALL
        .iter()
        .map(|&i| {
            let limit = integrator::stability_limit(i, m);
            (i.name().to_string(), json!(limit))
        })
        .collect();
    let criterion = match st.criterion {
        Criterion::ExactCondition => "exact closed-loop condition (Frank's criterion, every j)",
        Criterion::Eigenvalues => "eigenvalues of the modes j >= 1",
        Criterion::NoLinearisation => "none: V has a kink at the uniform gap",
    };
    let (time_gap, vehicle_length) = match m.control() {
        Control::ClosedLoop { time_gap, vehicle_length, .. } => {
            (Some(time_gap), Some(vehicle_length))
        }
        _ => (None, None),
    };
    let dominant = waves::dominant(m);
    let waves: Vec<Value> = waves::per_mode(m)
        .iter()
        .map(|w| {
            json!({ "mode": w.mode, "speed": w.speed, "re_lambda": w.lambda.re,
                         "im_lambda": w.lambda.im })
        })
        .collect();
    json!({
        "scenario": name,
        "control": control,
        "function": function,
        "potential": potential,
        "kind": { "continuous": lin.continuous().name(), "scheme": lin.integrator().name() },
        "linearisation": {
            "gap": lin.gap(),
            "curvature": lin.curvature(),
            "speed": lin.speed(),
            "slope": lin.slope(),
            "control": m.control().kind(),
            "alpha": m.alpha(),
            "time_gap": time_gap,
            "vehicle_length": vehicle_length,
        },
        "stable": st.stable,
        "criterion": criterion,
        "margin": st.margin,
        "worst_mode": st.worst_mode,
        "max_re_lambda": st.max_re_lambda,
        "sufficient_condition": st.sufficient.map(|c| json!({
            "gamma_T_plus_2_alpha_T_squared": c.value, "holds": c.holds })),
        "mean_speed_converges": st.mean_speed_converges,
        "speed_variance_growth_rate": if st.stable { 0.0 } else { 2.0 * st.max_re_lambda },
        "waves": {
            "dominant_mode": dominant.mode,
            "dominant_speed": dominant.speed,
            "long_wave_speed": waves::long_wave_speed(m),
            "modes": waves,
        },
        "stability_limit": limits_dt,
        "scheme": {
            "name": scheme.name(),
            "dt": dt,
            "stable": ss.stable,
            "growth_rate_of_modes": ss.growth_rate,
            "speed_variance_growth_rate": if ss.stable { 0.0 } else { 2.0 * ss.growth_rate },
            "limits": limits(&disc),
        },
        "limits": limits(&cont),
        "mean_speed_diffusion": if m.gamma() == 0.0 {
            Some(m.sigma() * m.sigma() / m.vehicles() as f64) } else { None },
    })
}

/// The theory of `fleet` on the ring of `model`, as JSON; `dt` is the paper's scheme's step,
/// `speed` the initial speed (the speed of a fleet without any control).
///
/// # Errors
/// The fleet has no uniform-speed equilibrium (the scenario's exit 2).
pub fn fleet_json(
    name: &str,
    model: &Model,
    fleet: &Fleet,
    dt: f64,
    speed: Option<f64>,
) -> Result<Value, ParamError> {
    let n = model.vehicles();
    let eq = phcf_core::Equilibrium::of(model, fleet, speed)?;
    let classes: Vec<Value> = fleet
        .classes()
        .iter()
        .enumerate()
        .map(|(c, class)| {
            let members: Vec<usize> = fleet.members(c).collect();
            let gaps: Vec<f64> = members.iter().map(|&i| eq.gaps()[i]).collect();
            let (lo, hi) = gaps
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &g| (a.min(g), b.max(g)));
            let first = members.first().map(|&i| fleet.vehicles()[i]);
            json!({
                "class": class,
                "count": members.len(),
                "control": first.map(|v| v.control.kind()),
                "function": first.and_then(|v| v.control.function_name()),
                "gap_mean": if gaps.is_empty() { None } else {
                    Some(gaps.iter().sum::<f64>() / gaps.len() as f64) },
                "gap_min": (!gaps.is_empty()).then_some(lo),
                "gap_max": (!gaps.is_empty()).then_some(hi),
            })
        })
        .collect();
    let mut v = json!({
        "scenario": name,
        "fleet": true,
        "vehicles": n,
        "equilibrium": { "speed": eq.speed(), "classes": classes },
    });
    if n > DENSE_LIMIT {
        v["note"] = json!(format!(
            "the dense theory of a mixed ring is computed up to N = {DENSE_LIMIT}; this ring has \
             N = {n}: equilibrium only"
        ));
        return Ok(v);
    }
    let ring = match Ring::of(model, fleet, speed) {
        Ok(ring) => ring,
        Err(MixedError::Equilibrium(e)) => return Err(e),
        Err(kink) => {
            v["note"] = json!(kink.to_string());
            return Ok(v);
        }
    };
    let s = ring.spectrum();
    let weights: Vec<Value> = s
        .weights
        .iter()
        .map(|w| {
            json!({ "class": w.class, "count": w.count, "share": w.share,
                         "per_vehicle": w.per_vehicle })
        })
        .collect();
    let radius = ring.scheme_radius(dt);
    v["kind"] = json!({ "continuous": ring.continuous().name(), "scheme": ring.scheme().name() });
    v["equilibrium"]["gaps"] = json!(eq.gaps());
    v["stable"] = json!(s.stable);
    v["marginal"] = json!(s.marginal);
    v["max_re_lambda"] = json!(s.max_re_lambda);
    v["worst_eigenvalue"] = json!({ "re": s.worst.re, "im": s.worst.im });
    v["worst_mode_weights"] = json!(weights);
    v["mean_speed_converges"] = json!(ring.controlled());
    v["scheme"] = json!({
        "name": "euler-maruyama",
        "dt": dt,
        "spectral_radius": radius,
        "stable": radius < 1.0,
        "limits": limits(&ring.stationary(Clock::EulerMaruyama { dt })),
    });
    v["limits"] = limits(&ring.stationary(Clock::Continuous));
    Ok(v)
}
