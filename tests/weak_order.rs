//! `phcf convergence` on the paper's scheme: the fitted weak order of E[V(T)] is 1.

use crate::util::*;
use crate::weak_common::*;
use phcf_ensemble::studies::fit::wls;
use phcf_output::Column;

/// The closed loop of the seed's Fig. 3 at T = 2, δt = 0.1, 0.05, 0.025, 0.0125, 20000
/// replicas per step (seeds 7..10).
///
/// The scheme is weakly first order: its exact bias of E[V(T)] (scheme − continuous, no
/// Monte-Carlo noise) must have a log-log slope within 0.1 of 1 over these steps (the
/// deviation is the O(δt²) term: the local slopes fall towards 1 as δt halves, checked too).
///
/// The Monte-Carlo order p̂ is a weighted least-squares slope with weights (e_i/SE_i)², which
/// by the delta method is ≈ N(p_w, SE²), p_w the same weighted fit to the exact biases. The
/// test fails if |p̂ − p_w| > z·SE, and requires |p̂ − 1| ≤ z·SE + |p_w − 1| ("1 within its
/// error", allowing for the O(δt²) curvature). It also checks each step's estimate against
/// the exact scheme value. These are 5 statistical checks at α/5 each (Bonferroni, α = 10⁻⁴):
/// z = Φ⁻¹(1 − α/10) = 4.26.
#[test]
fn fitted_weak_order_of_the_papers_scheme_is_one() {
    let dir = temp_dir("weak-order");
    let out = phcf_ok(&[
        "convergence",
        scenario("closed-loop").to_str().unwrap(),
        "--dt",
        "0.1,0.05,0.025,0.0125",
        "--time",
        "2",
        "--replicas",
        "20000",
        "--seed",
        "7",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("weak order"), "{stdout}");
    let (t, meta) = read(&dir, "convergence.parquet");
    assert_eq!(meta.get("phcf.convergence.time").map(String::as_str), Some("2"));
    assert_eq!(meta.get("phcf.seed").map(String::as_str), Some("7"));
    let q = strs(&t, "quantity");
    let pick = |name: &str| -> Vec<f64> {
        let col = f64s(&t, name);
        q.iter().zip(col).filter(|(q, _)| *q == "speed_variance").map(|(_, x)| *x).collect()
    };
    let (dt, est, se) = (pick("dt"), pick("estimate"), pick("std_error"));
    let (scheme, cont, err, bias) =
        (pick("scheme"), pick("continuous"), pick("error"), pick("bias"));
    assert_eq!(dt, vec![0.1, 0.05, 0.025, 0.0125]);
    match t.column("replicas") {
        Some(Column::U64(r)) => assert!(r.iter().all(|&r| r == 20000)),
        other => panic!("replicas: {other:?}"),
    }

    // Each estimate against the exact scheme value.
    let z5 = z_crit(ALPHA, 5);
    for i in 0..4 {
        let z = (est[i] - scheme[i]) / se[i];
        assert!(
            z.abs() < z5,
            "δt = {}: {} ± {} vs scheme {}: z = {z}",
            dt[i],
            est[i],
            se[i],
            scheme[i]
        );
        assert!(
            (err[i] - (est[i] - cont[i])).abs() < 1e-15
                && (bias[i] - (scheme[i] - cont[i])).abs() < 1e-15
        );
    }

    // The exact bias: first order, local slopes decreasing to 1.
    let x: Vec<f64> = dt.iter().map(|d| d.ln()).collect();
    let local: Vec<f64> =
        (0..3).map(|i| (bias[i].abs().ln() - bias[i + 1].abs().ln()) / (x[i] - x[i + 1])).collect();
    assert!(local.windows(2).all(|w| w[1] < w[0]) && local[2] > 1.0, "local slopes {local:?}");
    let order_scheme: f64 = meta["phcf.convergence.speed_variance.order_scheme"].parse().unwrap();
    assert!((order_scheme - 1.0).abs() < 0.1, "exact order {order_scheme}");

    // The Monte-Carlo order against the same weighted fit of the exact biases.
    let p: f64 = meta["phcf.convergence.speed_variance.order_mc"].parse().unwrap();
    let p_se: f64 = meta["phcf.convergence.speed_variance.order_mc_se"].parse().unwrap();
    assert!(err.iter().zip(&se).all(|(e, s)| e.abs() >= 2.0 * s), "every step is used");
    let w: Vec<f64> = err.iter().zip(&se).map(|(e, s)| (e / s).powi(2)).collect();
    let y: Vec<f64> = bias.iter().map(|b| b.abs().ln()).collect();
    let exact = wls(&x, &y, &w);
    let p_w = exact.slope;
    assert!((p_se - exact.std_error).abs() < 1e-9 * p_se, "SE {p_se}");
    let p_w_file: f64 =
        meta["phcf.convergence.speed_variance.order_scheme_weighted"].parse().unwrap();
    assert!((p_w_file - p_w).abs() < 1e-9, "{p_w_file} vs {p_w}");
    let z = z5;
    assert!((p - p_w).abs() <= z * p_se, "Monte-Carlo order {p} ± {p_se} vs exact weighted {p_w}");
    assert!((p - 1.0).abs() <= z * p_se + (p_w - 1.0).abs(), "order {p} ± {p_se} is not 1");
    assert!(p_se < 0.1, "the fit is too noisy to tell an order: SE {p_se}");
}

/// Bad input exits with code 2 and one line on stderr, before any work.
#[test]
fn convergence_rejects_bad_steps() {
    let path = scenario("uncontrolled");
    let sc = path.to_str().unwrap();
    let dir = temp_dir("weak-order-bad");
    let out = dir.join("c");
    for (args, needle) in [
        (vec!["--dt", "0.03,0.01", "--time", "2"], "--dt 0.03: --time 2 must be a whole number"),
        (vec!["--dt", "0.1"], "at least two steps"),
        (vec!["--dt", "0.1,0.1"], "given twice"),
        (vec!["--dt", "0.1,-0.05"], "must be finite and > 0"),
        (vec!["--time", "0"], "--time 0: must be finite and > 0"),
        (vec!["--replicas", "3"], "must be >= 4"),
        (vec!["--threads", "0"], "--threads 0"),
    ] {
        let mut all = vec!["convergence", sc, "--out", out.to_str().unwrap()];
        all.extend(args.iter().copied());
        let o = phcf(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle) && err.lines().count() == 1, "{args:?}: {err}");
        assert!(!out.exists(), "{args:?}: nothing is written");
    }
}
