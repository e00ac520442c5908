//! What the comments of the shipped scenarios of the general model class say theory predicts,
//! checked through `phcf theory --format json` against the closed forms computed here from the
//! files' own parameters.

use crate::util::*;
use serde_json::Value as Json;
use toml::Table;

fn theory(file: &str, sets: &[&str]) -> Json {
    let path = scenario(file);
    let mut args = vec!["theory", path.to_str().unwrap(), "--format", "json"];
    for s in sets {
        args.extend(["--set", s]);
    }
    serde_json::from_slice(&phcf_ok(&args).stdout).expect("json")
}

fn params(file: &str) -> Table {
    std::fs::read_to_string(scenario(file)).unwrap().parse().unwrap()
}

fn real(t: &Table, table: &str, key: &str) -> f64 {
    let v = &t[table][key];
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64)).unwrap_or_else(|| panic!("{key}"))
}

/// Bando's criterion (α = β = 0): the uniform flow is unstable iff γ < V'(h*)(1 + cos 2π/N);
/// the exact condition's margin of mode 1 is γ − V'(h*)(1 + cos 2π/N).
#[test]
fn bando_is_linearly_unstable_by_bandos_criterion() {
    let t = params("bando");
    assert_eq!((real(&t, "model", "alpha"), real(&t, "model", "beta")), (0.0, 0.0));
    let n = t["road"]["vehicles"].as_integer().unwrap() as f64;
    let h = real(&t, "road", "length") / n;
    let (v_max, h_c, w) = (
        real(&t, "control", "max_speed"),
        real(&t, "control", "critical_gap"),
        real(&t, "control", "width"),
    );
    let slope = 0.5 * v_max / w * (1.0 - ((h - h_c) / w).tanh().powi(2));
    let critical = slope * (1.0 + (std::f64::consts::TAU / n).cos());
    let gamma = real(&t, "control", "gamma");
    assert!(gamma < critical);
    let v = theory("bando", &[]);
    assert_eq!(v["stable"], false, "{v}");
    assert_eq!(v["worst_mode"], 1);
    let margin = v["margin"].as_f64().unwrap();
    assert!((margin - (gamma - critical)).abs() < 1e-9, "{margin} vs {}", gamma - critical);
    assert!(v["max_re_lambda"].as_f64().unwrap() > 0.0);
}

/// The log barrier's linearisation α² → U''(h*) = α² + κ/(h* − d)² is stable, while the
/// quadratic potential alone is not. (Until phcf-theory linearises the potential, the
/// linearisation is given by hand as the quadratic model of that α.)
#[test]
fn the_log_barriers_linearisation_is_stable_and_the_quadratic_alone_is_not() {
    let t = params("log-barrier");
    let h = real(&t, "road", "length") / t["road"]["vehicles"].as_integer().unwrap() as f64;
    let (alpha, kappa, d) =
        (real(&t, "model", "alpha"), real(&t, "model", "barrier"), real(&t, "model", "contact"));
    let effective = (alpha * alpha + kappa / ((h - d) * (h - d))).sqrt();
    let alone = theory("log-barrier", &["model.potential=quadratic"]);
    assert_eq!(alone["stable"], false, "{alone}");
    let set = format!("model.alpha={effective}");
    let linearised = theory("log-barrier", &["model.potential=quadratic", &set]);
    assert_eq!(linearised["stable"], true, "{linearised}");
    assert!(linearised["max_re_lambda"].as_f64().unwrap() < 0.0);
}
