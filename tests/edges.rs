//! Issue 27, items 3–5: stability limits that are not artefacts (a marginal mode, a stiff
//! control), the words of the warnings and of the summary table, numbers of any magnitude, and
//! the messages of extreme input.

use crate::util::{phcf, phcf_ok, scenario, temp_dir};

fn theory_json(name: &str, sets: &[&str]) -> serde_json::Value {
    let path = scenario(name);
    let mut args = vec!["theory", path.to_str().unwrap(), "--format", "json"];
    for s in sets {
        args.extend(["--set", s]);
    }
    serde_json::from_slice(&phcf_ok(&args).stdout).unwrap()
}

/// The shipped Bando scenario has the marginal mode j = N/4 (λ = i): it no longer sets BAOAB's
/// limit (once 0.002289, from BAOAB's ρ = 1 + δt³/12 on it); the decaying modes do, at ≈ 0.834,
/// and the run at δt = 0.01 under BAOAB gives no step warning.
#[test]
fn the_bando_limit_is_not_set_by_its_marginal_mode() {
    let v = theory_json("bando", &[]);
    let baoab = v["stability_limit"]["baoab"].as_f64().unwrap();
    assert!(baoab > 0.8 && baoab < 0.9, "{baoab}");
    let dir = temp_dir("edges-bando");
    let out = dir.join("out");
    let o = phcf(&[
        "run",
        scenario("bando").to_str().unwrap(),
        "--set",
        "time.scheme=baoab",
        "--set",
        "time.dt=0.01",
        "--set",
        "time.horizon=1",
        "--set",
        "time.record_every=0.5",
        "--set",
        "analysis.stationary_from=0.5",
        "--replicas",
        "4",
        "--force",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("stability limit"), "{err}");
    // The instability warning is in the linearisation's words, by Bando's criterion.
    assert!(
        err.contains("the linearised closed loop violates Bando's stability criterion")
            && err.contains("γ = 1.0000 <= 1.9511"),
        "{err}"
    );
    // The summary table explains its collision rows.
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("collision_probability: the fraction of replicas in which some gap fell")
            && table.contains("collided_replicas: the replicas stopped at a contact"),
        "{table}"
    );
}

/// Stiff controls: Euler–Maruyama's limit is 2/γ (p̄ at γδt = 2), also below the old scan's
/// start at 10⁻⁴; the table prints it with its digits and `run` quotes it.
#[test]
fn stiff_controls_have_the_limit_two_over_gamma() {
    for gamma in [1e4, 1e6, 1e8] {
        let set = format!("control.gamma={gamma}");
        let v = theory_json("closed-loop", &[&set]);
        let em = v["stability_limit"]["euler-maruyama"].as_f64().unwrap();
        let want = 2.0 / gamma;
        assert!(em <= want && em > 0.999 * want, "γ = {gamma}: {em} vs {want}");
    }
    let path = scenario("closed-loop");
    let o = phcf_ok(&["theory", path.to_str().unwrap(), "--set", "control.gamma=1e6"]);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("largest stable δt    euler-maruyama 1.99999e-6"), "{table}");
    // Extreme magnitudes in scientific notation, ordinary ones as before.
    let o = phcf_ok(&["theory", path.to_str().unwrap(), "--set", "control.gamma=1e308"]);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("sufficient γT+2(αT)²  1.00000e308 > 2 holds"), "{table}");
    assert!(table.contains("max Re λ (j >= 1)    -0.048943 (exact)"), "{table}");
    assert!(table.lines().all(|l| l.len() < 200), "{table}");
    let o = phcf_ok(&["theory", path.to_str().unwrap()]);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("max Re λ (j >= 1)    0.004186 (exact)"), "{table}");
    // `run` quotes the limit it warns about.
    let dir = temp_dir("edges-stiff");
    let out = dir.join("out");
    let o = phcf(&[
        "run",
        path.to_str().unwrap(),
        "--set",
        "control.gamma=1e6",
        "--set",
        "time.horizon=0.01",
        "--set",
        "time.record_every=0.005",
        "--set",
        "analysis.stationary_from=0.005",
        "--replicas",
        "2",
        "--force",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("(δt < 1.99999e-6)"), "{err}");
}

/// `--epsilon -1` reaches the range check, as `--epsilon 0` does.
#[test]
fn a_negative_epsilon_gets_the_range_message() {
    let dir = temp_dir("edges-eps");
    let out = dir.join("out");
    for eps in ["-1", "0"] {
        let o = phcf(&[
            "mlmc",
            scenario("open-loop").to_str().unwrap(),
            "--quantity",
            "mean_speed",
            "--epsilon",
            eps,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{eps}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&format!("--epsilon {eps}: every ε must be finite and > 0")), "{err}");
    }
}

/// `--set time.dt=1e300` names the typed key out of range instead of a 300-digit horizon.
#[test]
fn an_absurd_step_names_the_key_out_of_range() {
    let dir = temp_dir("edges-dt");
    let out = dir.join("out");
    let o = phcf(&[
        "run",
        scenario("closed-loop").to_str().unwrap(),
        "--set",
        "time.dt=1e300",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("the typed time.dt = 1e300 is out of range"), "{err}");
    assert!(!err.contains("add --set") && err.len() < 400, "{err}");
}

/// A nonlinear model that is not Bando's (the log barrier, U''(h*) ≠ 0) is judged by the
/// linear condition on its equivalent parameters, named as such.
#[test]
fn a_linearised_warning_names_the_equivalent_parameters() {
    let dir = temp_dir("edges-barrier");
    let out = dir.join("out");
    let mut args = vec!["run".to_string(), scenario("log-barrier").to_str().unwrap().to_string()];
    for s in [
        "control.gamma=0.05",
        "model.beta=0",
        "time.horizon=1",
        "time.record_every=0.5",
        "analysis.stationary_from=0.5",
    ] {
        args.extend(["--set".to_string(), s.to_string()]);
    }
    args.extend(["--replicas", "2", "--force", "--out"].map(String::from));
    args.push(out.to_str().unwrap().to_string());
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let err = String::from_utf8_lossy(&phcf(&args).stderr).to_string();
    assert!(
        err.contains("the linearised closed loop at the uniform gap h* = 7.0500")
            && err.contains("T_eq = 1/V'(h*) = 1.0000 and α_eq² = U''(h*) = 0.3690")
            && err.contains("theory (linearised) predicts"),
        "{err}"
    );
}
