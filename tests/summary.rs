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
        // The open loop's factors are real: each mode is a pair of equally damped waves
        // running both ways, whose mean phase speed is E p̄ (the Itô winding rate
        // Im(b P_qp/P_pp) of the mode is 0 for a real factor).
        "wave_speed",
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
    for q in [
        "speed_variance_limit_mean",
        "gap_variance_limit_mean",
        "mean_speed_diffusion",
        "wave_speed",
    ] {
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

/// The stop-and-go wave of Fig. 3 (the seed's δt = 0.001, horizon 250, window [100, 250]):
/// `wave_speed` against the linear theory c_1 = p* − h* Im λ_1/k_1 ≈ −4.22 of the unstable
/// mode j = 1 (DESIGN.md: "on N = 20 mode 1 moves at about −4.2"), |z| < 4.9.
///
/// The estimator's expectation is not exactly c_1: per replica it is the mean rate at which
/// the phase of p̂_1 winds, whose expectation at time t is, by Itô's formula for the circular
/// Gaussian mode (E dŴ² = 0), Im(b P_qp(t)/P_pp(t)) with b = (B_1)_{21} and P(t) the mode's
/// covariance: the fast root's share of P(t) pulls it off Im λ_1 until the unstable slow
/// mode dominates. The test computes that offset δ (its window average, from phcf-theory's
/// transient moments) and requires |δ| < SE/2, so that the false-alarm probability of
/// |z| > 4.9 stays below P(|Z + 0.5| > 4.9) = 5.4·10⁻⁶.
#[test]
fn closed_loop_fig3_wave_speed_matches_the_linear_theory() {
    let s = run("closed-loop", "192", &[]);
    let (est, se, theory, z) = quantity(&s, "wave_speed");
    let (theory, z) = (theory.unwrap(), z.unwrap());
    assert_eq!(theory_kind(&s, "wave_speed").as_deref(), Some("exact"));
    assert_eq!((quantity(&s, "wave_mode").0, quantity(&s, "wave_mode").2), (1.0, Some(1.0)));
    let m = fig3();
    let w = phcf_theory::waves::dominant(&m);
    assert!(w.mode == 1 && (w.speed - theory).abs() < 1e-12, "{w:?} vs {theory}");
    assert!((theory + 4.2).abs() < 0.05, "c_1 = {theory}");
    // δ: the window average of p* − h* Im(b P_qp/P_pp)/k_1 − c_1 (trapezoid on 151 points).
    let b = phcf_theory::modes::drift(&m, 1)[(1, 0)];
    let winding = |t: f64| {
        let p = phcf_theory::continuous::moments(&m, t, 2.05).modes[0];
        2.05 - 7.05 * (b * p[(0, 1)] / p[(1, 1)]).im / w.wave_number
    };
    let ts: Vec<f64> = (0..=150).map(|i| 100.0 + i as f64).collect();
    let avg = ts.windows(2).map(|t| 0.5 * (winding(t[0]) + winding(t[1]))).sum::<f64>() / 150.0;
    let delta = avg - theory;
    assert!(delta.abs() < 0.5 * se, "offset δ = {delta} vs SE {se}");
    assert!(z.abs() < Z_MAX, "wave_speed {est} ± {se} vs c_1 = {theory}: z = {z} (δ = {delta})");
}
