//! `phcf theory`: the predictions of section 3 for a scenario, without simulating.
//!
//! A nonlinear model is linearised at its uniform flow (phcf_theory::linearisation::Linearisation): every
//! number is then of kind `linearised`; for the linear model the continuous-time values are
//! `exact` and the scheme's values `scheme`. At a kink of V there is a note instead of numbers.

//! The JSON comes from `phcf_output::theory_report`; this file prints it as a table.

use phcf_core::Integrator;
use serde_json::Value;

/// Prints the theory as a readable table.
pub(crate) fn print_table(v: &Value) {
    let (f, s) = (cell, text);
    println!(
        "scenario {} ({}{}, potential {})",
        s(&v["scenario"]),
        s(&v["control"]),
        v["function"].as_str().map_or(String::new(), |f| format!(", function {f}")),
        s(&v["potential"])
    );
    if let Some(note) = v["note"].as_str() {
        println!("note                 {note}");
        return;
    }
    let (kc, ks) = (s(&v["kind"]["continuous"]), s(&v["kind"]["scheme"]));
    println!("kind                 continuous: {kc}, scheme: {ks}");
    let l = &v["linearisation"];
    println!(
        "linearisation        h* = {}, U''(h*) = {}, V(h*) = {}, V'(h*) = {}",
        f(&l["gap"]),
        f(&l["curvature"]),
        f(&l["speed"]),
        f(&l["slope"])
    );
    println!(
        "  equivalent         {}: α = {}, T = {}, ℓ = {}",
        s(&l["control"]),
        f(&l["alpha"]),
        f(&l["time_gap"]),
        f(&l["vehicle_length"])
    );
    let verdict = if v["stable"] == true { "stable" } else { "UNSTABLE" };
    println!("verdict              {verdict}, by the {} ({kc})", s(&v["criterion"]));
    println!("worst mode j         {} (margin {})", v["worst_mode"], f(&v["margin"]));
    println!("max Re λ (j >= 1)    {} ({kc})", f(&v["max_re_lambda"]));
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
    println!("growth rate of V     {} ({kc})", f(&v["speed_variance_growth_rate"]));
    println!("D in Var p̄ ≈ D t     {} ({kc})", f(&v["mean_speed_diffusion"]));
    let limits: Vec<String> = Integrator::ALL
        .iter()
        .map(|i| {
            let limit = &v["stability_limit"][i.name()];
            let shown = if limit.is_null() { "none".to_string() } else { f(limit) };
            format!("{} {shown}", i.name())
        })
        .collect();
    println!("largest stable δt    {}", limits.join(", "));
    let w = &v["waves"];
    println!(
        "wave speed           c_{} = {} (the dominant mode; {kc})",
        w["dominant_mode"],
        f(&w["dominant_speed"])
    );
    println!("long-wave limit      V(h*) − h*V'(h*) = {} ({kc})", f(&w["long_wave_speed"]));
    println!();
    let scheme =
        format!("{} δt={}", v["scheme"]["name"].as_str().unwrap_or("scheme"), v["scheme"]["dt"]);
    print_limits(
        &format!("limit ({kc} / {ks})"),
        "continuous",
        &scheme,
        &v["limits"],
        &v["scheme"]["limits"],
    );
}

/// A number of the JSON as the tables print it (`-` for null).
pub(crate) fn cell(x: &Value) -> String {
    match x {
        Value::Null => "-".to_string(),
        Value::Number(n) => phcf_output::number(n.as_f64().unwrap_or(f64::NAN), 6),
        other => other.to_string(),
    }
}

/// A string of the JSON (`-` if it is none).
pub(crate) fn text(x: &Value) -> String {
    x.as_str().unwrap_or("-").to_string()
}

/// The table of the limit laws: one row per observable, the columns `c` and `d` of the JSON.
pub(crate) fn print_limits(header: &str, left: &str, right: &str, c: &Value, d: &Value) {
    println!("{header:<26} {left:>14} {right:>14}");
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
        println!("{key:<26} {:>14} {:>14}", cell(&c[key]), cell(&d[key]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use phcf_core::{Control, Model};
    use phcf_core::{Potential, SpeedFunction};
    use phcf_output::theory_report::model_json;
    use serde_json::json;

    #[test]
    fn the_linear_model_is_exact_with_the_waves_of_fig3() {
        let c = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
        let m = Model::new(20, 141.0, 0.5, 1.0, 1.0, c).unwrap();
        let v = model_json("fig3", &m, Integrator::EulerMaruyama, 0.001);
        assert_eq!(v["kind"], json!({ "continuous": "exact", "scheme": "scheme" }));
        assert_eq!(v["linearisation"]["slope"], json!(1.0));
        assert_eq!(v["linearisation"]["vehicle_length"], json!(5.0));
        assert_eq!(v["waves"]["dominant_mode"], json!(1));
        let c1 = v["waves"]["dominant_speed"].as_f64().unwrap();
        assert!((c1 + 4.2185).abs() < 1e-3, "{c1}");
        assert!((v["waves"]["long_wave_speed"].as_f64().unwrap() + 5.0).abs() < 1e-14);
        print_table(&v);
    }

    #[test]
    fn a_nonlinear_model_is_linearised_and_a_kink_is_a_note() {
        let bando = SpeedFunction::bando(2.0, 2.0, 1.0).unwrap();
        let m = Model::new(20, 40.0, 0.5, 0.0, 0.1, Control::feedback(1.0, bando).unwrap())
            .unwrap()
            .with_potential(Potential::log_barrier(0.5, 1.0).unwrap())
            .unwrap();
        let v = model_json("bando", &m, Integrator::EulerMaruyama, 0.01);
        assert_eq!(v["kind"], json!({ "continuous": "linearised", "scheme": "linearised" }));
        let l = &v["linearisation"];
        // h* = 2: U'' = 0.25 + 0.5/1², V = tanh 2, V' = 1, so T = 1 and ℓ = 2 − tanh 2.
        assert_eq!((l["curvature"].as_f64(), l["slope"].as_f64()), (Some(0.75), Some(1.0)));
        let ell = l["vehicle_length"].as_f64().unwrap();
        assert!((ell - (2.0 - 2.0f64.tanh())).abs() < 1e-15);
        assert!((l["alpha"].as_f64().unwrap() - 0.75f64.sqrt()).abs() < 1e-15);
        print_table(&v);
        let sat = SpeedFunction::saturated(1.0, 2.0, 3.0).unwrap();
        let m = Model::new(20, 40.0, 0.5, 0.0, 0.1, Control::feedback(1.0, sat).unwrap()).unwrap();
        let v = model_json("kink", &m, Integrator::EulerMaruyama, 0.01);
        assert!(v["note"].as_str().unwrap().contains("not differentiable"), "{v}");
        assert!(v.get("stable").is_none() && v.get("waves").is_none());
        print_table(&v);
    }
}
