//! The estimators of `summary.parquet` against theory on the three shipped scenarios.
//!
//! Each z = (estimate − theory)/SE is asymptotically standard normal (a mean over independent
//! replicas); a test fails when |z| > 4.9, a two-sided false-alarm probability of 1·10⁻⁶ per
//! quantity. The KS distance of p̄(T) is compared with the DKW–Massart bound at α = 10⁻⁴,
//! √(ln(2/α)/(2R)). Runs use δt = 0.01, where the scheme's exact moments (the theory
//! column) differ from the continuous ones, so a wrong scheme would show.

use crate::util::*;
use phcf_output::schema;

const Z_MAX: f64 = 4.9;

fn run(name: &str, replicas: &str, sets: &[&str]) -> phcf_output::Table {
    let dir = temp_dir(&format!("summary-{name}-{}", sets.len()));
    let out = dir.join("run");
    let mut args = vec![
        "run",
        scenario_path(name),
        "--replicas",
        replicas,
        "--seed",
        "2024",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    for s in sets {
        args.extend(["--set", s]);
    }
    phcf_ok(&args);
    read(&out, schema::SUMMARY_FILE).0
}

fn scenario_path(name: &str) -> &'static str {
    Box::leak(scenario(name).to_str().unwrap().to_string().into_boxed_str())
}

const SHORT: [&str; 3] = ["time.dt=0.01", "time.horizon=80", "analysis.stationary_from=40"];

fn check_z(summary: &phcf_output::Table, q: &str) {
    let (est, se, theory, z) = quantity(summary, q);
    let (theory, z) = (theory.expect(q), z.expect(q));
    assert!(z.abs() < Z_MAX, "{q}: {est} ± {se} vs theory {theory}: z = {z}");
}

fn check_ks(summary: &phcf_output::Table, replicas: f64) {
    let (d, _, _, _) = quantity(summary, "mean_speed_ks");
    let crit = ((2.0f64 / 1e-4).ln() / (2.0 * replicas)).sqrt();
    assert!(d < crit, "KS distance {d} >= {crit}");
}

#[test]
fn open_loop_limit_laws_match_theory() {
    let s = run("open-loop", "500", &SHORT);
    for q in [
        "mean_speed_limit_mean",
        "mean_speed_limit_variance",
        "speed_variance_limit_mean",
        "gap_variance_limit_mean",
        "mean_speed_diffusion",
    ] {
        check_z(&s, q);
    }
    check_ks(&s, 500.0);
    assert_eq!(quantity(&s, "stable").0, 1.0);
    assert!(quantity(&s, "max_re_lambda").0 < 0.0);
    // The kind of each theory value of the linear model; null where there is no theory.
    for (q, kind) in [
        ("mean_speed_limit_mean", Some("scheme")),
        ("mean_speed_diffusion", Some("scheme")),
        ("max_re_lambda", Some("exact")),
        ("stable", Some("exact")),
        ("mean_speed_ks", None),
        ("diverged_replicas", None),
    ] {
        assert_eq!(theory_kind(&s, q).as_deref(), kind, "{q}");
    }
}

#[test]
fn uncontrolled_diffusion_and_deviation_limits_match_theory() {
    let s = run("uncontrolled", "500", &SHORT);
    for q in ["speed_variance_limit_mean", "gap_variance_limit_mean", "mean_speed_diffusion"] {
        check_z(&s, q);
    }
    // D = σ²/N = 0.05 exactly for the scheme too.
    let d = quantity(&s, "mean_speed_diffusion").2.unwrap();
    assert!((d - 0.05).abs() < 1e-12, "D = {d}");
    assert_eq!(quantity(&s, "mean_speed_limit_mean").2, None, "p̄ has no limit when γ = 0");
    check_ks(&s, 500.0);
}

#[test]
fn closed_loop_fig3_is_unstable_but_its_mean_speed_converges() {
    let s = run("closed-loop", "500", &SHORT);
    assert_eq!(quantity(&s, "stable").0, 0.0);
    assert!(quantity(&s, "max_re_lambda").0 > 0.0);
    for q in ["mean_speed_limit_mean", "mean_speed_limit_variance", "mean_speed_diffusion"] {
        check_z(&s, q);
    }
    assert_eq!(quantity(&s, "speed_variance_limit_mean").2, None, "no limit when unstable");
    check_ks(&s, 500.0);
}

/// Fig. 3 over a long horizon: the slope of log V over [1500, 3000] approaches the scheme's
/// asymptotic growth rate 2 max_j ln ρ(M_j)/δt (→ 2 max Re λ = 0.00837 as δt → 0).
#[test]
fn closed_loop_fig3_growth_rate_over_a_long_horizon() {
    let sets = [
        "time.dt=0.01",
        "time.horizon=3000",
        "time.record_every=1",
        "analysis.stationary_from=1500",
    ];
    let s = run("closed-loop", "128", &sets);
    check_z(&s, "speed_variance_growth_rate");
    let (est, _, theory, _) = quantity(&s, "speed_variance_growth_rate");
    let theory = theory.unwrap();
    assert!(theory > 0.0 && est > 0.0, "growth rate {est}, theory {theory}");
    // At δt = 0.01 the scheme's rate (0.00776) is 7% below the continuous 2 max Re λ
    // (0.00837); the z test above is against the scheme's, which is what the simulation has.
    let continuous = 2.0 * quantity(&s, "max_re_lambda").0;
    assert!(theory < continuous, "{theory} vs {continuous}");
}
