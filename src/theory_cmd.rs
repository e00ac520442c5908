//! `phcf theory`: the predictions of section 3 for a scenario, without simulating.

use phcf_core::Integrator;
use phcf_scenario::Scenario;
use phcf_theory::{Criterion, stability, stability_limit, stability_of, stationary, stationary_of};
use serde_json::{Value, json};

/// The theory of a scenario as JSON (the `--format json` output; the table prints the same).
pub fn theory_json(s: &Scenario) -> Value {
    let m = &s.model;
    let dt = s.grid.dt();
    let st = stability(m);
    let ss = stability_of(s.scheme, m, dt);
    let cont = stationary(m);
    let disc = stationary_of(s.scheme, m, dt);
    // The largest stable δt of each scheme (of the linearisation for a nonlinear model).
    let limits_dt: serde_json::Map<String, Value> = Integrator::ALL
        .iter()
        .map(|&i| {
            let limit = m.linearised().ok().and_then(|l| stability_limit(i, &l));
            (i.name().to_string(), json!(limit))
        })
        .collect();
    let criterion = match st.criterion {
        Criterion::ExactCondition => "exact closed-loop condition (Frank's criterion, every j)",
        Criterion::Eigenvalues => "eigenvalues of the modes j >= 1",
    };
    let limits = |x: &phcf_theory::Stationary| {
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
    };
    json!({
        "scenario": s.name,
        "control": m.control().kind(),
        "stable": st.stable,
        "criterion": criterion,
        "margin": st.margin,
        "worst_mode": st.worst_mode,
        "max_re_lambda": st.max_re_lambda,
        "sufficient_condition": st.sufficient.map(|c| json!({
            "gamma_T_plus_2_alpha_T_squared": c.value, "holds": c.holds })),
        "mean_speed_converges": st.mean_speed_converges,
        "speed_variance_growth_rate": if st.stable { 0.0 } else { 2.0 * st.max_re_lambda },
        "stability_limit": limits_dt,
        "scheme": {
            "name": s.scheme.name(),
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

/// Prints the theory as a readable table.
pub fn print_table(v: &Value) {
    let f = |x: &Value| match x {
        Value::Null => "-".to_string(),
        Value::Number(n) => format!("{:.6}", n.as_f64().unwrap_or(f64::NAN)),
        other => other.to_string(),
    };
    let verdict = if v["stable"] == true { "stable" } else { "UNSTABLE" };
    println!("scenario {} ({})", v["scenario"].as_str().unwrap_or(""), v["control"]);
    println!("verdict              {verdict}, by the {}", v["criterion"].as_str().unwrap_or(""));
    println!("worst mode j         {} (margin {})", v["worst_mode"], f(&v["margin"]));
    println!("max Re λ (j >= 1)    {}", f(&v["max_re_lambda"]));
    if let Some(c) = v["sufficient_condition"].as_object() {
        let holds = if c["holds"] == true { "holds" } else { "fails" };
        println!("sufficient γT+2(αT)²  {} > 2 {holds}", f(&c["gamma_T_plus_2_alpha_T_squared"]));
    }
    let mean = if v["mean_speed_converges"] == true {
        "converges (OU)"
    } else {
        "diverges (Brownian motion)"
    };
    println!("mean speed           {mean}");
    println!("growth rate of V     {}", f(&v["speed_variance_growth_rate"]));
    println!("D in Var p̄ ≈ D t     {}", f(&v["mean_speed_diffusion"]));
    let limits: Vec<String> = Integrator::ALL
        .iter()
        .map(|i| {
            let limit = &v["stability_limit"][i.name()];
            let shown = if limit.is_null() { "none".to_string() } else { f(limit) };
            format!("{} {shown}", i.name())
        })
        .collect();
    println!("largest stable δt    {}", limits.join(", "));
    println!();
    println!(
        "{:<26} {:>14} {:>14}",
        "limit",
        "continuous",
        format!("{} δt={}", v["scheme"]["name"].as_str().unwrap_or("scheme"), v["scheme"]["dt"])
    );
    let (c, d) = (&v["limits"], &v["scheme"]["limits"]);
    for key in [
        "mean_speed",
        "mean_speed_variance",
        "speed_variance",
        "gap_variance",
        "vehicle_speed_variance",
        "speed_deviation_variance",
        "vehicle_gap_variance",
        "energy",
    ] {
        println!("{key:<26} {:>14} {:>14}", f(&c[key]), f(&d[key]));
    }
}
