//! `time.noise`: the simplified weak increments (two-point, three-point) against the exact
//! moments of the schemes, their weak orders, the order BAOAB drops to with two-point
//! increments, nonlinear models against the Gaussian run, bit-identity across threads,
//! shards, resume and instruction sets, and the refusals.

use crate::util::*;
use crate::weak_common::*;
use phcf_core::{
    Baoab, BaoabGroup, Control, EulerMaruyama, Integrator, Isa, Model, Noise, Potential,
    ReplicaGroup, ReplicaStream, SpeedFunction, State, TimeGrid,
};
use phcf_ensemble::Ensemble;
use phcf_ensemble::studies::fit::ols;
use phcf_theory::integrator;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

/// Runs `ens` (a [`test_ensemble`]) under the increments of `noise`.
fn simulate_noise(ens: Ensemble, noise: Noise) -> Run {
    simulate_ensemble(&ens.with_noise(noise))
}

/// The sample variance s² of `xs` and its distribution-free standard error
/// √((m₄ − s⁴(R−3)/(R−1))/R) (m₄ the fourth central moment): p̄ under discrete increments is
/// not Gaussian, so no χ² law.
fn variance_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let s2 = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    let m4 = xs.iter().map(|x| (x - m).powi(4)).sum::<f64>() / n;
    (s2, ((m4 - s2 * s2 * (n - 3.0) / (n - 1.0)) / n).sqrt())
}

/// The models away from the paper of `weak_baoab` (uncontrolled from speed 0.4, open loop
/// from 0, stable closed loop from 2, unstable closed loop), with their start speeds.
fn away_models() -> Vec<(Model, Option<f64>)> {
    let none = Model::new(12, 50.0, 0.8, 0.6, 1.3, Control::None).unwrap();
    let open = Model::new(9, 40.0, 1.2, 0.4, 0.7, Control::open_loop(0.8, 1.1).unwrap()).unwrap();
    let stable =
        Model::new(15, 90.0, 0.9, 0.3, 1.1, Control::closed_loop(1.4, 1.6, 4.0).unwrap()).unwrap();
    let unstable =
        Model::new(25, 150.0, 0.4, 0.8, 0.9, Control::closed_loop(1.2, 0.7, 3.0).unwrap()).unwrap();
    vec![(none, Some(0.4)), (open, Some(0.0)), (stable, Some(2.0)), (unstable, None)]
}

/// Linear model, every regime (uncontrolled, open loop, stable and unstable closed loop), both
/// schemes: at every one of 50 record times (δt = 0.1, records every 2δt) E[V], E[G], E[p̄]
/// (CLT z of the replica mean) and Var[p̄] (the distribution-free SE of the sample variance)
/// of 10000 replicas under `noise` against the scheme's exact moments, which the first two
/// moments of the increments alone fix. 4 models × 2 schemes × 50 records × 4 checks = 1600
/// checks at α/1600 each (Bonferroni, α = 10⁻⁴): z = Φ⁻¹(1 − α/3200) = 5.24.
///
/// Power (so that it cannot pass for the wrong reason): in every case the exact moments of
/// the *other* scheme lie more than 2z SE from the scheme's at some record (E[V] or E[G]).
fn check_linear_moments(noise: Noise, seed: u64) {
    let z = z_crit(ALPHA, 1600);
    let replicas = 10_000u64;
    for (c, (model, p0)) in away_models().into_iter().enumerate() {
        for (s, (scheme, other)) in [
            (Integrator::EulerMaruyama, Integrator::Baoab),
            (Integrator::Baoab, Integrator::EulerMaruyama),
        ]
        .into_iter()
        .enumerate()
        {
            let grid = TimeGrid::new(0.1, 10.0, 0.2).unwrap();
            let seed = seed + 2 * c as u64 + s as u64;
            let run =
                simulate_noise(test_ensemble(scheme, model, grid, p0, seed, replicas, true), noise);
            let start = p0.unwrap_or(model.uniform_speed());
            let tr = integrator::transient(scheme, &model, &grid, start);
            let ot = integrator::transient(other, &model, &grid, start);
            let what = format!("{} {} {model:?}", noise.name(), scheme.name());
            let mut power = 0.0f64;
            for (i, &t) in tr.times.iter().enumerate().skip(1) {
                for (name, want) in [
                    ("speed_variance", tr.speed_variance[i]),
                    ("gap_variance", tr.gap_variance[i]),
                    ("mean_speed", tr.mean_speed[i]),
                ] {
                    let m = run.at(i, name);
                    assert_eq!(m.count(), replicas);
                    let zm = mean_z(m, want);
                    assert!(zm.abs() < z, "{what} t = {t}: E[{name}] vs {want}: z = {zm}");
                }
                let (s2, se) = variance_se(&run.values(i, "mean_speed"));
                let zv = (s2 - tr.mean_speed_variance[i]) / se;
                assert!(zv.abs() < z, "{what} t = {t}: Var p̄ = {s2} ± {se}: z = {zv}");
                let (v, g) = (run.at(i, "speed_variance"), run.at(i, "gap_variance"));
                let pv = (ot.speed_variance[i] - tr.speed_variance[i]).abs() / v.std_error();
                let pg = (ot.gap_variance[i] - tr.gap_variance[i]).abs() / g.std_error();
                power = power.max(pv).max(pg);
            }
            assert!(power > 2.0 * z, "{what}: the other scheme is only {power} SE away");
        }
    }
}

#[test]
fn two_point_moments_are_the_schemes_exact_moments() {
    check_linear_moments(Noise::TwoPoint, 2600);
}

#[test]
fn three_point_moments_are_the_schemes_exact_moments() {
    check_linear_moments(Noise::ThreePoint, 2700);
}

/// Runs `phcf convergence` on Fig. 3's closed loop with `sets` and returns the rows of E[V(T)]
/// (estimate, SE, scheme) and the metadata.
fn convergence(
    tag: &str,
    sets: &[&str],
    dt: &str,
    time: &str,
    replicas: &str,
) -> (Vec<f64>, Vec<f64>, Vec<f64>, std::collections::BTreeMap<String, String>) {
    let dir = temp_dir(tag);
    let sc = scenario("closed-loop");
    let mut args = vec!["convergence", sc.to_str().unwrap()];
    for s in sets {
        args.extend(["--set", s]);
    }
    let out = dir.to_str().unwrap().to_string();
    args.extend(["--dt", dt, "--time", time, "--replicas", replicas, "--seed", "7"]);
    args.extend(["--out", &out]);
    phcf_ok(&args);
    let (t, meta) = read(&dir, "convergence.parquet");
    let q = strs(&t, "quantity");
    let pick = |name: &str| -> Vec<f64> {
        let col = f64s(&t, name);
        q.iter().zip(col).filter(|(q, _)| *q == "speed_variance").map(|(_, x)| *x).collect()
    };
    (pick("estimate"), pick("std_error"), pick("scheme"), meta)
}

/// `phcf convergence --set time.noise=two-point` (the paper's scheme) and `--set
/// time.scheme=baoab --set time.noise=three-point`, as `weak_order` and `weak_baoab` run the
/// Gaussian ones: the exact-bias order of E[V(T)] within 0.1 of 1 (Euler–Maruyama), ≥ 1.8
/// (BAOAB), and the Monte-Carlo order p̂ within z·SE of the same weighted fit of the exact
/// biases (the delta method), with each step's estimate against the exact scheme value.
/// Checks: 4 + 1 (Euler–Maruyama), 3 + 1 (BAOAB): 9 at α/9 each (α = 10⁻⁴): z = 4.39.
#[test]
fn weak_orders_under_discrete_noise() {
    let z = z_crit(ALPHA, 9);
    for (tag, sets, dt, time, replicas, min, max) in [
        (
            "noise-order-em",
            vec!["time.noise=two-point"],
            "0.1,0.05,0.025,0.0125",
            "2",
            "20000",
            0.9,
            1.1,
        ),
        (
            "noise-order-baoab",
            vec!["time.scheme=baoab", "time.noise=three-point"],
            "0.4,0.2,0.1",
            "4",
            "300000",
            1.8,
            f64::INFINITY,
        ),
    ] {
        let (est, se, scheme, meta) = convergence(tag, &sets, dt, time, replicas);
        for i in 0..est.len() {
            let zi = (est[i] - scheme[i]) / se[i];
            assert!(
                zi.abs() < z,
                "{tag} step {i}: {} ± {} vs {}: z = {zi}",
                est[i],
                se[i],
                scheme[i]
            );
        }
        let get = |k: &str| -> f64 {
            meta[&format!("phcf.convergence.speed_variance.{k}")].parse().unwrap()
        };
        let (exact, p, p_se, p_w) = (
            get("order_scheme"),
            get("order_mc"),
            get("order_mc_se"),
            get("order_scheme_weighted"),
        );
        eprintln!("{tag}: exact order {exact}, Monte Carlo {p} ± {p_se} (weighted exact {p_w})");
        assert!(exact >= min && exact <= max, "{tag}: exact order {exact}");
        assert!((p - p_w).abs() <= z * p_se, "{tag}: Monte-Carlo order {p} ± {p_se} vs {p_w}");
        assert!(p_se < 0.3, "{tag}: the fit is too noisy to tell an order: SE {p_se}");
    }
}

/// Why three-point increments exist: BAOAB's second order needs E ξ⁴ = 3.
///
/// On the open loop p̄ is under BAOAB the exact Ornstein–Uhlenbeck AR(1) chain
/// p̄_{k+1} − x = d (p̄_k − x) + a mean_n ξ_{k,n}, d = e^{−γh}, a² = σ²(1 − e^{−2γh})/(2γ),
/// with Gaussian increments exact at every δt: its variance v is the continuous one, and so
/// is its fourth central moment 3v². With increments of fourth cumulant κ = E ξ⁴ − 3 (−2 for
/// two-point, 3·9.3·10⁻¹⁰ for three-point) the fourth moment is 3v² + κ a⁴ N⁻³ Σ_j d^{4j}: a
/// bias ∝ h, weak order 1. (The second moments of a linear model cannot show this: they see
/// only E ξ², so `phcf convergence` on E[V] keeps order 2 under two-point increments.)
///
/// N = 3, γ = 0.5, σ = 1, from p̄ = x, T = 2, δt = 0.4, 0.2, 0.1, 0.05, 10⁶ replicas per
/// step and law: E(p̄(T) − x)⁴ (the mean of i.i.d. values, CLT SE) against the formula at each
/// step, for two-point and three-point (8 checks at α/8: z = 4.37); the formula's bias has
/// log-log slope within 0.05 of 1 for two-point (measured, printed), and the Monte-Carlo
/// estimates of two-point at the coarsest step lie more than 2z SE from 3v² (the test sees the
/// drop) while three-point's lie within z SE of 3v² (the negative control: no drop).
#[test]
fn baoab_with_two_point_noise_drops_to_order_one() {
    let (n, gamma, sigma, x, t) = (3usize, 0.5, 1.0, 1.1, 2.0);
    let model =
        Model::new(n, 12.0, 0.7, 0.4, sigma, Control::open_loop(gamma, x).unwrap()).unwrap();
    let dts = [0.4, 0.2, 0.1, 0.05];
    let z = z_crit(ALPHA, 8);
    let c = phcf_core::discrete::three_point_magnitude();
    let m = f64::from(phcf_core::discrete::THREE_POINT_THRESHOLD) / 2f64.powi(32);
    let kappa = |noise: Noise| match noise {
        Noise::TwoPoint => -2.0,
        _ => 2.0 * m * c.powi(4) - 3.0,
    };
    let v = sigma * sigma * (1.0 - (-2.0 * gamma * t).exp()) / (2.0 * gamma * n as f64);
    let mut bias2 = Vec::new();
    for noise in [Noise::TwoPoint, Noise::ThreePoint] {
        for (i, &h) in dts.iter().enumerate() {
            let grid = TimeGrid::new(h, t, t).unwrap();
            let seed = 2800 + 10 * i as u64 + u64::from(noise == Noise::ThreePoint);
            let run = simulate_noise(
                test_ensemble(Integrator::Baoab, model, grid, None, seed, 1_000_000, true),
                noise,
            );
            let fourth: Vec<f64> =
                run.values(1, "mean_speed").iter().map(|p| (p - x).powi(4)).collect();
            let (est, se) = mean_se(&fourth);
            let (d, a2) = (
                (-gamma * h).exp(),
                sigma * sigma * (1.0 - (-2.0 * gamma * h).exp()) / (2.0 * gamma),
            );
            let k = (t / h).round() as i32;
            let sum: f64 = (0..k).map(|j| d.powi(4 * j)).sum();
            let bias = kappa(noise) * a2 * a2 / (n as f64).powi(3) * sum;
            let want = 3.0 * v * v + bias;
            let zi = (est - want) / se;
            eprintln!(
                "{} δt = {h}: E(p̄ − x)⁴ = {est:.6e} ± {se:.1e}, formula {want:.6e} (bias {bias:.3e}), 3v² {:.6e}",
                noise.name(),
                3.0 * v * v
            );
            assert!(zi.abs() < z, "{} δt = {h}: {est} ± {se} vs {want}: z = {zi}", noise.name());
            let z0 = (est - 3.0 * v * v) / se;
            if noise == Noise::TwoPoint {
                bias2.push(bias.abs());
                if i == 0 {
                    assert!(z0.abs() > 2.0 * z, "two-point δt = {h}: the drop is only {z0} SE");
                }
            } else {
                assert!(z0.abs() < z, "three-point δt = {h}: {z0} SE from 3v²");
            }
        }
    }
    let xs: Vec<f64> = dts.iter().map(|d| d.ln()).collect();
    let ys: Vec<f64> = bias2.iter().map(|b| b.ln()).collect();
    let order = ols(&xs, &ys).slope;
    eprintln!("BAOAB, two-point: weak order of E(p̄ − x)⁴ = {order:.3}");
    assert!((order - 1.0).abs() < 0.05, "two-point order {order}");
}

/// Nonlinear models (a stable Bando loop, the log barrier of `scenarios/log-barrier.toml` at
/// σ = 0.5) at δt = 0.01, T = 20: E p̄, Var p̄ and E V at T under two-point increments against
/// the Gaussian run (independent streams), z = difference / combined SE; Var p̄ with the
/// distribution-free SE of each sample variance. 2 models × 3 quantities = 6 checks at α/6
/// (α = 10⁻⁴): z = 4.31.
#[test]
fn nonlinear_models_under_two_point_noise_match_the_gaussian_run() {
    let z = z_crit(ALPHA, 6);
    let bando = SpeedFunction::bando(2.0, 7.0, 1.5).unwrap();
    let bando =
        Model::new(10, 90.0, 0.0, 0.3, 0.5, Control::feedback(0.8, bando).unwrap()).unwrap();
    let barrier =
        Model::new(20, 141.0, 0.5, 1.0, 0.5, Control::closed_loop(1.0, 1.0, 5.0).unwrap())
            .unwrap()
            .with_potential(Potential::log_barrier(0.5, 5.0).unwrap())
            .unwrap();
    let grid = TimeGrid::new(0.01, 20.0, 20.0).unwrap();
    for (c, model) in [bando, barrier].into_iter().enumerate() {
        let runs: Vec<Run> = [Noise::Gaussian, Noise::TwoPoint]
            .into_iter()
            .map(|noise| {
                let seed = 2900 + c as u64;
                simulate_noise(
                    test_ensemble(Integrator::EulerMaruyama, model, grid, None, seed, 4000, true),
                    noise,
                )
            })
            .collect();
        let what = model.control().function_name();
        for name in ["mean_speed", "speed_variance"] {
            let (a, b) = (runs[0].at(1, name), runs[1].at(1, name));
            let zi = (a.mean() - b.mean()) / (a.std_error().powi(2) + b.std_error().powi(2)).sqrt();
            eprintln!(
                "{what:?} E[{name}]: gaussian {} two-point {}: z = {zi:.2}",
                a.mean(),
                b.mean()
            );
            assert!(zi.abs() < z, "{what:?} E[{name}]: z = {zi}");
        }
        let (va, sa) = variance_se(&runs[0].values(1, "mean_speed"));
        let (vb, sb) = variance_se(&runs[1].values(1, "mean_speed"));
        let zi = (va - vb) / (sa * sa + sb * sb).sqrt();
        eprintln!("{what:?} Var p̄: gaussian {va} two-point {vb}: z = {zi:.2}");
        assert!(zi.abs() < z, "{what:?} Var p̄: z = {zi}");
    }
}

/// Every lane of a group under discrete noise is its replica alone (`ReplicaStream::with_noise`
/// and the scheme's step), bit for bit, for both schemes, both laws and every instruction set.
#[test]
fn groups_under_discrete_noise_are_the_replicas_alone() {
    let model = fig3();
    for noise in [Noise::TwoPoint, Noise::ThreePoint] {
        for isa in Isa::supported() {
            let em = EulerMaruyama::new(&model, 0.01);
            let baoab = Baoab::new(&model, 0.05);
            let mut g = ReplicaGroup::new(&model, None, 5, 16, 8).unwrap().with_noise(noise);
            let mut b = BaoabGroup::new(&model, &baoab, None, 5, 16, 8).unwrap().with_noise(noise);
            g.set_isa(isa);
            b.set_isa(isa);
            g.advance(&em, 300);
            b.advance(&baoab, 300);
            for l in 0..8 {
                let mut xi = vec![0.0; 20];
                let (mut s, mut t) = (State::uniform(&model, None).unwrap(), baoab.scratch());
                let mut u = s.clone();
                let mut stream = ReplicaStream::with_noise(5, 16 + l as u32, noise);
                for _ in 0..300 {
                    stream.fill_step(&mut xi);
                    em.step(&mut s, &xi);
                }
                let mut stream = ReplicaStream::with_noise(5, 16 + l as u32, noise);
                for _ in 0..300 {
                    stream.fill_step(&mut xi);
                    baoab.step(&mut u, &xi, &mut t);
                }
                assert_eq!(g.state(l), s, "{} {}: lane {l}", noise.name(), isa.name());
                assert_eq!(b.state(l), u, "{} {} BAOAB: lane {l}", noise.name(), isa.name());
            }
        }
    }
}

/// The arguments of a small two-point run of Fig. 3's closed loop into `out`.
fn run_args(out: &Path, scheme: &str, extra: &[&str]) -> Vec<String> {
    let scheme = format!("time.scheme={scheme}");
    small_run_args(out, "13", &["time.noise=two-point", &scheme], extra)
}

fn run_ok(args: &[String], kernel: Option<&str>) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_phcf"));
    c.args(args);
    if let Some(k) = kernel {
        c.env("PHCF_KERNEL", k);
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

const FILES: [&str; 3] = ["timeseries.parquet", "summary.parquet", "histograms.parquet"];

/// A two-point run through the whole program, both schemes: 1 and 2 threads, every
/// `PHCF_KERNEL`, and 3 shards merged give the single run bit for bit; it differs from the
/// Gaussian run (the noise is used) and its `collision_probability` is NaN.
#[test]
fn two_point_runs_are_bit_identical_across_threads_shards_and_kernels() {
    let dir = temp_dir("noise-shards");
    for scheme in ["euler-maruyama", "baoab"] {
        let single = dir.join(format!("{scheme}-single"));
        run_ok(&run_args(&single, scheme, &["--threads", "2"]), None);
        let base: Vec<_> = FILES.iter().map(|f| bits(&read(&single, f).0)).collect();
        let one = dir.join(format!("{scheme}-one"));
        run_ok(&run_args(&one, scheme, &["--threads", "1"]), None);
        for kernel in ["scalar", "portable", "avx2", "avx512"] {
            let out = dir.join(format!("{scheme}-{kernel}"));
            run_ok(&run_args(&out, scheme, &[]), Some(kernel));
            for (f, b) in FILES.iter().zip(&base) {
                assert!(*b == bits(&read(&out, f).0), "{scheme} {f}: PHCF_KERNEL={kernel} differs");
            }
        }
        let mut shards = Vec::new();
        for i in 0..3 {
            let out = dir.join(format!("{scheme}-shard-{i}"));
            run_ok(&run_args(&out, scheme, &["--shard", &format!("{i}/3")]), None);
            shards.push(out);
        }
        let merged = dir.join(format!("{scheme}-merged"));
        merge_ok(&shards, &merged);
        for (f, b) in FILES.iter().zip(&base) {
            assert!(*b == bits(&read(&one, f).0), "{scheme} {f}: 1 thread differs from 2");
            assert!(*b == bits(&read(&merged, f).0), "{scheme} {f}: 3 shards merged differ");
        }
        let gaussian = dir.join(format!("{scheme}-gaussian"));
        let mut g = run_args(&gaussian, scheme, &[]);
        let i = g.iter().position(|a| a == "time.noise=two-point").unwrap();
        g[i] = "time.noise=gaussian".into();
        run_ok(&g, None);
        assert!(base[0] != bits(&read(&gaussian, FILES[0]).0), "{scheme}: the noise is unused");
        let (summary, _) = read(&single, "summary.parquet");
        let (p, se, _, _) = quantity(&summary, "collision_probability");
        assert!(p.is_nan() && se.is_nan(), "{scheme}: collision_probability {p} ± {se}");
        let (summary, _) = read(&gaussian, "summary.parquet");
        assert!(!quantity(&summary, "collision_probability").0.is_nan());
    }
}

/// A two-point run (2048 replicas × 4000 steps) interrupted by SIGKILL after a checkpoint
/// resumes to the files of the uninterrupted run, bit for bit.
#[test]
fn an_interrupted_two_point_run_resumes_bit_for_bit() {
    let dir = temp_dir("noise-resume");
    let long = |out: &Path| {
        let mut a =
            run_args(out, "euler-maruyama", &["--threads", "2", "--checkpoint-every", "0.1"]);
        for (from, to) in [
            ("300", "2048"),
            ("time.horizon=10", "time.horizon=200"),
            ("analysis.stationary_from=5", "analysis.stationary_from=100"),
        ] {
            let i = a.iter().position(|x| x == from).unwrap();
            a[i] = to.into();
        }
        a
    };
    let full = dir.join("full");
    run_ok(&long(&full), None);
    let out = dir.join("killed");
    let killed = interrupt_at_checkpoint(&long(&out), &out, "-KILL", Duration::from_secs(15));
    if killed {
        resume_ok(&out);
    }
    for f in FILES {
        assert!(bits(&read(&full, f).0) == bits(&read(&out, f).0), "{f} differs after resume");
    }
    assert!(killed, "no checkpoint was written before the run ended");
}

/// The refusals: a non-Gaussian noise with the exact sampler and an unknown noise: exit 2, one
/// line naming time.noise, nothing written. MLMC under a discrete noise, refused before
/// issue 26, now runs (its coarse paths take the coupled increments of `phcf_core::coarse`;
/// the numerics in `tests/mlmc.rs` and `crates/ensemble/src/mlmc/tests.rs`), with one note on
/// stderr saying that β = 0.
#[test]
fn discrete_noise_refusals() {
    let dir = temp_dir("noise-refused");
    let sc = scenario("closed-loop");
    let out = dir.join("out");
    for (sets, needle) in [
        (
            vec!["time.scheme=exact", "time.noise=two-point"],
            "\"gaussian\" with time.scheme = \"exact\"",
        ),
        (vec!["time.noise=uniform"], "\"two-point\" or \"three-point\""),
    ] {
        let mut a = vec!["run", sc.to_str().unwrap(), "--out", out.to_str().unwrap()];
        for s in &sets {
            a.extend(["--set", s]);
        }
        let o = phcf(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{sets:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("time.noise") && err.contains(needle), "{err}");
        assert!(!out.exists(), "{sets:?}: something was written");
    }
    let o = phcf(&[
        "mlmc",
        sc.to_str().unwrap(),
        "--set",
        "time.noise=three-point",
        "--quantity",
        "energy",
        "--time",
        "1",
        "--epsilon",
        "0.1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let note: Vec<&str> = err.lines().filter(|l| l.starts_with("note: time.noise")).collect();
    assert!(
        note.len() == 1 && note[0].contains("three-point") && note[0].contains("β = 0"),
        "{err}"
    );
    assert!(out.join("mlmc.parquet").exists() && out.join("summary.parquet").exists());
}
