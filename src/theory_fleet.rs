//! `phcf theory` for a mixed fleet: the uniform-speed equilibrium (gaps and speed per class),
//! the dense linearisation's verdict, its worst eigenvalue and which classes carry that mode,
//! and the limit law (phcf_theory::mixed). Beyond phcf_theory::mixed::DENSE_LIMIT vehicles the
//! dense theory is not computed and a note says so; the equilibrium is (it is O(N)).

//! The JSON comes from `phcf_output::theory_report::fleet_json`; this file prints it.

use crate::theory_cmd::{cell, print_limits, text};
use serde_json::{Value, json};

/// Prints the fleet theory as a readable table.
pub(crate) fn print_fleet_table(v: &Value) {
    let (f, s) = (cell, text);
    println!("scenario {} (a mixed fleet of {} vehicles)", s(&v["scenario"]), v["vehicles"]);
    let e = &v["equilibrium"];
    println!("equilibrium speed    v* = {}", f(&e["speed"]));
    println!(
        "{:<16} {:>5} {:<12} {:<10} {:>12} {:>12} {:>12}",
        "class", "count", "control", "function", "gap mean", "gap min", "gap max"
    );
    for c in e["classes"].as_array().into_iter().flatten() {
        println!(
            "{:<16} {:>5} {:<12} {:<10} {:>12} {:>12} {:>12}",
            s(&c["class"]),
            c["count"],
            s(&c["control"]),
            s(&c["function"]),
            f(&c["gap_mean"]),
            f(&c["gap_min"]),
            f(&c["gap_max"])
        );
    }
    if let Some(note) = v["note"].as_str() {
        println!("note                 {note}");
        return;
    }
    let (kc, ks) = (s(&v["kind"]["continuous"]), s(&v["kind"]["scheme"]));
    let verdict = match (v["stable"] == true, v["marginal"] == true) {
        (true, _) => "stable",
        (false, true) => "marginal",
        _ => "UNSTABLE",
    };
    println!(
        "verdict              {verdict}, by the eigenvalues of the dense 2N×2N linearisation ({kc})"
    );
    let w = &v["worst_eigenvalue"];
    let im = w["im"].as_f64().map_or(Value::Null, |x| json!(x.abs()));
    println!("worst eigenvalue     {} ± {} i ({kc})", f(&w["re"]), f(&im));
    println!(
        "worst mode by class  share of its speed oscillation (per vehicle: 1 = its share of N)"
    );
    for c in v["worst_mode_weights"].as_array().into_iter().flatten() {
        println!("  {:<18} {:>12} {:>12}", s(&c["class"]), f(&c["share"]), f(&c["per_vehicle"]));
    }
    let mean =
        if v["mean_speed_converges"] == true { "converges" } else { "diverges (no control)" };
    println!("mean speed           {mean}");
    let sc = &v["scheme"];
    println!(
        "paper's scheme       δt = {}: spectral radius {} ({ks})",
        f(&sc["dt"]),
        f(&sc["spectral_radius"])
    );
    println!();
    print_limits(
        &format!("limit ({kc} / {ks})"),
        "continuous",
        "scheme",
        &v["limits"],
        &sc["limits"],
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use phcf_core::{Control, SpeedFunction, Vehicle};
    use phcf_core::{Fleet, Model};
    use phcf_output::theory_report::fleet_json;
    use phcf_theory::mixed::DENSE_LIMIT;

    /// 20 Bando humans and 2 linear controlled vehicles: the equilibrium per class, a verdict,
    /// class weights that add up to 1, limits of both clocks when stable.
    #[test]
    fn a_mixed_fleet_has_its_equilibrium_verdict_and_weights() {
        let bando = SpeedFunction::bando(2.0, 7.0, 1.5).unwrap();
        let human = Control::feedback(0.8, bando).unwrap();
        let model = Model::new(22, 22.0 * 7.05, 0.5, 0.6, 0.3, human).unwrap();
        let acc = Control::closed_loop(2.0, 1.0, 5.0).unwrap();
        let vehicles = (0..22)
            .map(|i| match i {
                0 | 11 => Vehicle { class: 1, control: acc, sigma: 0.1 },
                _ => Vehicle { class: 0, control: human, sigma: 0.3 },
            })
            .collect();
        let fleet = Fleet::new(vec!["human".into(), "automated".into()], vehicles).unwrap();
        let v = fleet_json("mixed", &model, &fleet, 0.01, None).unwrap();
        print_fleet_table(&v);
        let classes = v["equilibrium"]["classes"].as_array().unwrap();
        assert_eq!(
            (classes[0]["count"].as_u64(), classes[1]["count"].as_u64()),
            (Some(20), Some(2))
        );
        let total: f64 = v["worst_mode_weights"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| w["share"].as_f64().unwrap())
            .sum();
        assert!((total - 1.0).abs() < 1e-12);
        assert_eq!(v["kind"]["continuous"], "linearised");
        assert!(v["stable"].is_boolean() && v["max_re_lambda"].is_number());
        // Beyond the limit: the equilibrium and a note.
        let big =
            Model::new(DENSE_LIMIT + 1, (DENSE_LIMIT + 1) as f64 * 7.05, 0.5, 0.6, 0.3, human)
                .unwrap();
        let mut vs = Fleet::homogeneous(&big, "human").vehicles().to_vec();
        vs[0] = Vehicle { class: 1, control: acc, sigma: 0.1 };
        let fleet = Fleet::new(vec!["human".into(), "automated".into()], vs).unwrap();
        let v = fleet_json("big", &big, &fleet, 0.01, None).unwrap();
        assert!(v["note"].as_str().unwrap().contains("computed up to N"), "{v}");
        print_fleet_table(&v);
        // No equilibrium: the error of the scenario's exit 2.
        let short = Model::new(4, 16.0, 0.0, 0.0, 0.1, Control::None).unwrap();
        let a = Control::closed_loop(1.0, 1.0, 0.0).unwrap();
        let b = Control::closed_loop(1.0, 10.0, 9.0).unwrap();
        let vs = [b, a, b, a].into_iter().map(|control| Vehicle { class: 0, control, sigma: 0.1 });
        let fleet = Fleet::new(vec!["x".into()], vs.collect()).unwrap();
        assert_eq!(fleet_json("none", &short, &fleet, 0.01, None).unwrap_err().key(), "fleet");
    }
}
