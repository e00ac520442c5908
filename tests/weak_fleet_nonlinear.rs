//! Statistical: a nonlinear mixed fleet — the shipped `mixed-ring` (Helbing & Tilch's tanh
//! drivers and k = 3 of the seed's linear closed loop, spread around the ring) — in the
//! small-noise limit against the dense linearisation at its equilibrium (the summary rows of
//! kind `linearised`), as `tests/general_model.rs` does for a homogeneous nonlinear ring.
//!
//! The linearisation is exact to first order in σ²: the limit variances of the deviations
//! (the ring's speed variance, the variance of p̄) are σ² times the linearisation's to
//! relative O(σ²), and the limit mean of p̄ carries a bias of O(σ²) (the curvature of V). So:
//!
//! 1. at the small noise σ = 0.05 the variances agree with their theory within z (CLT of the
//!    replica mean, two-sided): their relative SE does not shrink with σ, their relative bias
//!    does, as σ²;
//! 2. the bias b(σ) = estimate − theory of the limit mean of p̄ scales as σ²: the ratio
//!    b(0.1)/b(0.05) equals 4 within z times its standard error (delta method, the two runs on
//!    independent seeds). The gap variance's bias (it holds the deterministic spread of the
//!    unequal equilibrium gaps) scales so too, but at 400 replicas it stands at about 3 SE at
//!    σ = 0.1, too close to the noise for its ratio to tell σ² from σ: it is left out;
//! 3. negative controls: the theory of another fleet (k = 2) is rejected by the check of 1.,
//!    and a bias of order σ (ratio 2) is rejected by the check of 2.
//!
//! False-alarm probability [`ALPHA`] over the checks of 1. and 2. (Bonferroni).

use crate::util::*;
use crate::weak_common::*;

const VARIANCES: [&str; 2] = ["speed_variance_limit_mean", "mean_speed_limit_variance"];
const MEANS: [&str; 1] = ["mean_speed_limit_mean"];

/// The summary of `mixed-ring` with k automated vehicles at noise σ (400 replicas).
fn summary(dir: &std::path::Path, k: u32, sigma: f64, seed: u64) -> phcf_output::Table {
    let out = dir.join(format!("k{k}-s{sigma}"));
    let file = scenario("mixed-ring");
    phcf_ok(&[
        "run",
        file.to_str().unwrap(),
        "--set",
        &format!("fleet.automated.count={k}"),
        "--set",
        &format!("model.sigma={sigma}"),
        "--seed",
        &seed.to_string(),
        "--replicas",
        "400",
        "--trajectories",
        "0",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    read(&out, "summary.parquet").0
}

#[test]
fn a_nonlinear_mixed_fleet_converges_to_its_linearisation_as_sigma_goes_to_zero() {
    let dir = temp_dir("weak-fleet-nonlinear");
    let checks = VARIANCES.len() + MEANS.len();
    let crit = normal_quantile(1.0 - ALPHA / (2.0 * checks as f64));
    let (big, small) = (summary(&dir, 3, 0.1, 2008), summary(&dir, 3, 0.05, 2009));
    for q in VARIANCES {
        let (est, se, theory, _) = quantity(&small, q);
        assert_eq!(theory_kind(&small, q).as_deref(), Some("linearised"), "{q}");
        let z = (est - theory.unwrap()) / se;
        assert!(z.abs() <= crit, "{q}: z = {z:.2} beyond {crit:.2}");
    }
    let ratio = |q: &str| {
        let ((e1, s1, t1, _), (e2, s2, t2, _)) = (quantity(&big, q), quantity(&small, q));
        let (b1, b2) = (e1 - t1.unwrap(), e2 - t2.unwrap());
        let r = b1 / b2;
        (r, r * ((s1 / b1).powi(2) + (s2 / b2).powi(2)).sqrt())
    };
    for q in MEANS {
        let (r, se) = ratio(q);
        assert!(((r - 4.0) / se).abs() <= crit, "{q}: bias ratio {r:.3} ± {se:.3}, not 4");
        // An O(σ) bias (ratio 2) would be told apart.
        assert!(((r - 2.0) / se).abs() > crit, "{q}: ratio {r:.3} ± {se:.3} cannot tell σ from σ²");
    }
    // The linearisation of another fleet (k = 2) is rejected: the check has power.
    let other = summary(&dir, 2, 0.05, 2010);
    let (est, se, _, _) = quantity(&small, VARIANCES[0]);
    let (_, _, theory, _) = quantity(&other, VARIANCES[0]);
    let z = (est - theory.unwrap()) / se;
    assert!(z.abs() > crit, "k = 2's theory not rejected for k = 3: z = {z:.2}");
    let _ = std::fs::remove_dir_all(&dir);
}
