//! First statistical checks of the whole pipeline against the seed's section 3.

use crate::util::*;
use phcf_output::schema;

/// Uncontrolled: Var[p̄(t)] = σ² t / N (seed, 3.1; exact for the scheme too, since the drift
/// telescopes). With R = 2000 replicas the sample variance s² of p̄(t) has standard error
/// σ²t/N · √(2/(R−1)) (Gaussian p̄). At 5 SE the two-sided false-alarm probability is
/// 5.7·10⁻⁷ per record time, 2.9·10⁻⁵ over the 50 record times (Bonferroni).
#[test]
fn uncontrolled_mean_speed_variance_grows_as_sigma2_t_over_n() {
    let dir = temp_dir("bm");
    let out = dir.join("run");
    phcf_ok(&[
        "run",
        scenario("uncontrolled").to_str().unwrap(),
        "--replicas",
        "2000",
        "--seed",
        "11",
        "--set",
        "time.horizon=5",
        "--set",
        "analysis.stationary_from=2",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (ts, _) = read(&out, schema::TIMESERIES_FILE);
    let rows = series(&ts, "mean_speed");
    assert_eq!(rows.len(), 51);
    let r = 2000.0f64;
    for &(t, count, _, var) in &rows[1..] {
        assert_eq!(count, 2000);
        let theory = t / 20.0; // σ = 1, N = 20
        let se = theory * (2.0 / (r - 1.0)).sqrt();
        assert!((var - theory).abs() < 5.0 * se, "t = {t}: Var p̄ = {var}, theory {theory} ± {se}");
    }
}
