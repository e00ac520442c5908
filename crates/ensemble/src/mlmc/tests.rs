//! Tests of the level estimator and of Giles' algorithm against the exact theory of the linear
//! model (phcf-theory's transient moments of the scheme and of the continuous model).

use super::*;
use phcf_core::{Control, Model, State};

fn closed() -> Model {
    Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0).unwrap()).unwrap()
}

fn open() -> Model {
    Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::open_loop(0.1, 2.05).unwrap()).unwrap()
}

fn problem(model: Model, t: f64, dt0: f64, q: &str) -> Problem {
    let initial = State::uniform(&model, None).unwrap();
    Problem::new(model, initial, t, dt0, 2026, Quantity::parse(q).unwrap()).unwrap()
}

/// A two-sided standard normal critical value: P(|Z| > 4.6) = 4.2·10⁻⁶.
const Z46: f64 = 4.6;

/// Level sums do not depend on the thread count (fixed blocks folded in order).
#[test]
fn level_sums_are_bit_identical_for_any_thread_count() {
    let p = problem(closed(), 1.0, 0.1, "speed_variance");
    let one = with_threads(1, || sample_level(&p, 2, 5..300)).unwrap();
    let three = with_threads(3, || sample_level(&p, 2, 5..300)).unwrap();
    assert_eq!(one, three);
    let a = with_threads(1, || mlmc(&p, 0.02, &Options::default())).unwrap().unwrap();
    let b = with_threads(2, || mlmc(&p, 0.02, &Options::default())).unwrap().unwrap();
    assert_eq!(a, b);
}

/// Level 0 is the scheme at δt_0 on the level's stream; level 1's fine path is the scheme at
/// δt_1 on the same stream, its coarse path the scheme at δt_0 on (ξ^{2k} + ξ^{2k+1})/√2.
#[test]
fn coupled_sample_is_the_scheme_on_the_level_stream() {
    use phcf_core::{EulerMaruyama, Observables};
    let p = problem(open(), 0.4, 0.1, "energy");
    let m = *p.model();
    let run = |dt: f64, steps: u64, level: u32, pair: bool| {
        let mut s = LevelStream::new(2026, level, 9);
        let mut x = p.initial().clone();
        let (mut a, mut b) = (vec![0.0; 20], vec![0.0; 20]);
        for _ in 0..steps {
            s.fill_step(&mut a);
            if pair {
                s.fill_step(&mut b);
                for (a, b) in a.iter_mut().zip(&b) {
                    *a = (*a + b) / 2f64.sqrt();
                }
            }
            EulerMaruyama::new(&m, dt).step(&mut x, &a);
        }
        Observables::of(&m, &x).energy
    };
    let c0 = coupled_sample(&p, 0, 9);
    assert_eq!((c0.fine, c0.coarse, c0.cost), (run(0.1, 4, 0, false), 0.0, 80));
    let c1 = coupled_sample(&p, 1, 9);
    assert_eq!(c1.fine, run(0.05, 8, 1, false));
    assert!((c1.coarse - run(0.1, 4, 1, true)).abs() <= 1e-12 * c1.coarse.abs());
    assert_eq!(c1.cost, 20 * (8 + 4));
}

/// The coupling is right: the fine mean of level l is the scheme's exact E\[P\] at δt_l and the
/// mean correction is the exact difference of the scheme at δt_l and δt_{l−1} (so the coarse
/// path has the law of the scheme at δt_{l−1}). Each z = (mean − exact)/SE with SE = s/√N;
/// 4 levels × 2 statistics × 2 quantities = 16 checks at |z| < 4.6, false-alarm probability
/// ≤ 16 · 4.2·10⁻⁶ = 6.8·10⁻⁵ (normal approximation, N = 4000).
#[test]
fn level_means_are_the_exact_scheme_moments() {
    let n = 4000;
    for q in ["speed_variance", "mean_speed^2"] {
        let p = problem(closed(), 1.0, 0.1, q);
        let exact = |l: u32| p.quantity().scheme_theory(p.model(), p.dt(l), 1.0, 2.05).unwrap();
        for l in 0..4 {
            let s = with_threads(2, || sample_level(&p, l, 0..n)).unwrap();
            let se = |v: f64| (v / n as f64).sqrt();
            let z = (s.mean_fine() - exact(l)) / se(s.var_fine());
            assert!(z.abs() < Z46, "{q} level {l}: fine mean z = {z}");
            let diff = if l == 0 { exact(0) } else { exact(l) - exact(l - 1) };
            let z = (s.mean_diff() - diff) / se(s.var_diff());
            assert!(z.abs() < Z46, "{q} level {l}: correction z = {z}");
        }
    }
}

/// Additive noise, so Euler–Maruyama has strong order 1 and V_l = O(δt_l²): the fitted β of
/// `mlmc_test` (levels 2..5, 2000 samples each) is ≥ 1.7 for E\[V(T)\] and E\[p̄(T)²\], open and
/// closed loop. The theory gives β = 2; the sampling error of each log₂ V_l is about
/// √((κ − 1)/N)/ln 2 ≈ 0.05 (kurtosis κ ≈ 3.5), so the slope's SE is about 0.03 and 1.7 lies
/// 10 SE below 2 (false alarm < 10⁻⁹ per fit, normal approximation).
///
/// The cost of a sample is counted by hand: N T/δt_l fine plus N T/δt_{l−1} coarse
/// vehicle-steps, 20 · (10 · 2^l + 10 · 2^{l−1}) = 300 · 2^l on level l ≥ 1 and 200 on level 0
/// (T = 1, δt_0 = 0.1), so γ = log₂(C_L/C_{L−1}) = 1.
///
/// Giles' consistency check c_l = |m_d + m_{l−1} − m_l| / (3(se_d + se_{l−1} + se_l)): the
/// numerator is, under a right coupling, a mean-zero sum whose SE is at most se_d + se_{l−1} +
/// se_l (the triangle inequality, whatever the correlation of m_d and m_l, from the same
/// samples), so P(c_l > z/3) ≤ P(|Z| > z) (normal approximation, N = 2000). Over 5 levels × 4
/// cases at α = 10⁻⁴ in total (Bonferroni): z = Φ⁻¹(1 − α/40) = 4.565, i.e. c_l < 1.52.
/// (Giles' own threshold c_l < 1 is |Z| < 3: α = 2.7·10⁻³ per level.)
#[test]
fn variance_decays_at_strong_order_one() {
    const Z: f64 = 4.565;
    for (m, name) in [(open(), "open"), (closed(), "closed")] {
        for q in ["speed_variance", "mean_speed^2"] {
            let p = problem(m, 1.0, 0.1, q);
            let r = with_threads(2, || mlmc_test(&p, 2000, 5, &[], &Options::default()));
            let r = r.unwrap().unwrap();
            assert!(r.beta >= 1.7, "{name} {q}: β = {}", r.beta);
            for l in &r.levels {
                let steps =
                    if l.level == 0 { 10 } else { 10 * (1 << l.level) + 10 * (1 << (l.level - 1)) };
                assert_eq!(l.sums.cost, 2000 * 20 * steps, "{name} {q}: cost of level {}", l.level);
                assert!(
                    l.check < Z / 3.0,
                    "{name} {q}: consistency check {} at level {}",
                    l.check,
                    l.level
                );
            }
            assert_eq!(r.gamma, 1.0, "{name} {q}: γ");
        }
    }
}

/// Giles' N_l minimise Σ N_l C_l at Σ V_l/N_l = (1 − θ)ε², by hand: V = (4, 1), C = (1, 4),
/// ε = 1, θ = ½ give Σ√(V C) = 4, N_0 = √4 · 4/0.5 = 16 and N_1 = √(1/4) · 4/0.5 = 4, and
/// 4/16 + 1/4 = ½.
#[test]
fn optimal_samples_by_hand() {
    assert_eq!(optimal_samples(&[4.0, 1.0], &[1.0, 4.0], 1.0, 0.5), vec![16, 4]);
    assert!(
        (crate::studies::fit::ols(&[1.0, 2.0, 3.0], &[5.0, 3.0, 1.0]).slope + 2.0).abs() < 1e-15
    );
    assert_eq!(log2_slope(&[9.0, 0.25, 0.0625, 0.0], 1), Some(-2.0));
    assert_eq!(log2_slope(&[1.0, 0.0], 0), None);
}

/// The MLMC estimate at RMSE target ε is within kε of the continuous-time theory, for E\[V(T)\]
/// (ε = 0.0025) and E\[p̄(T)²\] (ε = 0.005) of the open and of the closed loop, T = 1.
///
/// The error is (estimate − E\[P_L\]) + b, b = E\[P_L\] − E\[P\] the exact bias of the finest level
/// (phcf-theory's scheme moments at δt_L against the continuous ones). The first term is
/// ≈ N(0, se²), se ≤ ε/√2 by the algorithm's choice of N_l (its stopping rule, so not asserted:
/// it holds by construction); the algorithm aims at |b| ≤ ε/√2, asserted against the exact b (a
/// failure there is a failure of Giles' bias estimate, not of chance). The check against E\[P_L\]
/// tests the reported se independently: the MLMC estimate is unbiased for the exact scheme at
/// δt_L, so |estimate − E\[P_L\]|/se < 4.6 (an se too small fails it; 4 cases at
/// 4.2·10⁻⁶ = 1.7·10⁻⁵). The kε check fails only if |Z| se > kε − |b|, i.e. (worst case
/// se = |b| = ε/√2) |Z| > √2 k − 1: at k = (z + 1)/√2 with z = Φ⁻¹(1 − 10⁻⁵) = 4.265,
/// k = 3.72, its false-alarm probability is 4 · 2·10⁻⁵ = 8·10⁻⁵, the test's α ≤ 10⁻⁴ in all.
/// (The 3ε is |Z| > 3.24: 4.8·10⁻³ over the 4 cases.)
#[test]
fn estimate_is_within_three_epsilon_of_the_continuous_theory() {
    let k = (4.265 + 1.0) / 2f64.sqrt();
    for (m, name) in [(open(), "open"), (closed(), "closed")] {
        for (q, eps) in [("speed_variance", 0.0025), ("mean_speed^2", 0.005)] {
            let p = problem(m, 1.0, 0.1, q);
            check_against_theory(&p, &m, eps, k, &format!("{name} {q} at ε = {eps}"));
        }
    }
}

/// The checks of `estimate_is_within_three_epsilon_of_the_continuous_theory` on one case: the
/// MLMC estimate of `p` (the linear `m`, T = 1, p0 = 2.05) at `eps` on 2 threads, not at the
/// finest level, Giles' bias |b| ≤ ε/√2, |estimate − E\[P_L\]|/se < 4.6 and |estimate − E\[P\]|
/// ≤ kε.
fn check_against_theory(p: &Problem, m: &Model, eps: f64, k: f64, case: &str) {
    let e = with_threads(2, || mlmc(p, eps, &Options::default())).unwrap().unwrap();
    let theory = p.quantity().theory(m, 1.0, 2.05).unwrap();
    let finest = p.quantity().scheme_theory(m, p.dt(e.finest()), 1.0, 2.05).unwrap();
    assert!(!e.reached_max_level, "{case}: reached the finest level");
    let b = (finest - theory).abs();
    assert!(b <= eps / 2f64.sqrt(), "{case}: bias {b} at level {}", e.finest());
    let z = (e.estimate - finest) / e.std_error;
    assert!(z.abs() < Z46, "{case}: z = {z} against the scheme at δt_L");
    let err = (e.estimate - theory).abs();
    eprintln!(
        "{case}: |error| = {:.2} ε, z = {z:.2}, |b| = {:.2} ε, L = {}, β = {:.2}",
        err / eps,
        b / eps,
        e.finest(),
        e.beta
    );
    assert!(err <= k * eps, "{case}: |{} − {theory}| = {err} > {k} ε", e.estimate);
}

/// The cost grows like ε⁻², not ε⁻³: over ε, 2ε, 4ε (E\[p̄(T)²\] of the closed loop, ε = 0.0025,
/// where the N_0 = 200 initial samples no longer bind) both ratios C(ε)/C(2ε) and C(2ε)/C(4ε)
/// lie within a factor √2 of 4, i.e. closer to 4 (MLMC with β > γ) than to 8 (plain Monte
/// Carlo with a first-order weak error) on the log scale. The cost is
/// (Σ√(V_l C_l))²/((1 − θ)ε²) up to rounding up and the levels added; the V_l are estimated
/// from ≥ 3000 samples (relative SE ≈ √((κ − 1)/N) ≈ 3 %), so a ratio past the √2 band by
/// chance needs a > 10 SE error (false alarm < 10⁻⁹).
#[test]
fn cost_grows_like_epsilon_to_the_minus_two() {
    let p = problem(closed(), 1.0, 0.1, "mean_speed^2");
    let cost = |eps: f64| {
        with_threads(2, || mlmc(&p, eps, &Options::default())).unwrap().unwrap().cost() as f64
    };
    let (c1, c2, c4) = (cost(0.0025), cost(0.005), cost(0.01));
    for (ratio, what) in [(c1 / c2, "C(ε)/C(2ε)"), (c2 / c4, "C(2ε)/C(4ε)")] {
        let band = 4.0 / 2f64.sqrt()..4.0 * 2f64.sqrt();
        assert!(band.contains(&ratio), "{what} = {ratio} (costs {c1}, {c2}, {c4})");
    }
}

// ---- Under a discrete noise (`time.noise`, issue 26) ----

use phcf_core::Noise;

const DISCRETE: [Noise; 2] = [Noise::TwoPoint, Noise::ThreePoint];

/// A sample under a discrete noise is the scheme on the level's discrete stream: the fine path
/// on [`phcf_core::ReplicaStream::with_noise`] under the level seed (what `phcf run` draws for
/// that replica under that seed), the coarse path at δt_{l−1} on the coupled increments of
/// [`phcf_core::coarse`] of each fine pair (two-point: the first; three-point: of the words).
#[test]
fn discrete_coupled_sample_is_the_scheme_on_the_level_stream() {
    use phcf_core::{EulerMaruyama, Observables, ReplicaStream, coarse, discrete};
    for noise in DISCRETE {
        let p = problem(open(), 0.4, 0.1, "energy").with_noise(noise);
        let m = *p.model();
        let energy = |x: &State| Observables::of(&m, x).energy;
        for level in [0, 1, 2] {
            let seed = level_seed(2026, level);
            let mut s = ReplicaStream::with_noise(seed, 9, noise);
            let mut x = p.initial().clone();
            let mut xi = vec![0.0; 20];
            for _ in 0..p.steps(level) {
                s.fill_step(&mut xi);
                EulerMaruyama::new(&m, p.dt(level)).step(&mut x, &xi);
            }
            let c = coupled_sample(&p, level, 9);
            assert_eq!(c.fine.to_bits(), energy(&x).to_bits(), "{noise:?} level {level}");
            if level == 0 {
                assert_eq!((c.coarse, c.cost), (0.0, 80));
                continue;
            }
            let mut y = p.initial().clone();
            let (mut a, mut b, mut z) = (vec![0.0; 20], vec![0.0; 20], vec![0.0; 20]);
            let (mut u1, mut u2) = (vec![0u32; 20], vec![0u32; 20]);
            let mut s = ReplicaStream::with_noise(seed, 9, noise);
            for k in 0..p.steps(level) / 2 {
                s.fill_step(&mut a);
                s.fill_step(&mut b);
                discrete::three_point_words(seed, 9, 2 * k, &mut u1);
                discrete::three_point_words(seed, 9, 2 * k + 1, &mut u2);
                for n in 0..20 {
                    z[n] = match noise {
                        Noise::TwoPoint => a[n],
                        _ => coarse::coarse_three_point(
                            u1[n],
                            u2[n],
                            discrete::three_point_magnitude(),
                        ),
                    };
                }
                EulerMaruyama::new(&m, p.dt(level - 1)).step(&mut y, &z);
            }
            assert_eq!(c.coarse.to_bits(), energy(&y).to_bits(), "{noise:?} level {level}");
            let steps = p.steps(level);
            assert_eq!(c.cost, 20 * (steps + steps / 2));
        }
    }
}

/// Under a discrete noise the level sums and the adaptive estimate do not depend on the
/// thread count, and differ from the Gaussian run and from each other.
#[test]
fn discrete_noise_is_bit_identical_for_any_thread_count() {
    let mut estimates = Vec::new();
    for noise in Noise::ALL {
        let p = problem(closed(), 1.0, 0.1, "speed_variance").with_noise(noise);
        let one = with_threads(1, || sample_level(&p, 2, 5..300)).unwrap();
        let three = with_threads(3, || sample_level(&p, 2, 5..300)).unwrap();
        assert_eq!(one, three, "{noise:?}");
        let a = with_threads(1, || mlmc(&p, 0.02, &Options::default())).unwrap().unwrap();
        let b = with_threads(2, || mlmc(&p, 0.02, &Options::default())).unwrap().unwrap();
        assert_eq!(a, b, "{noise:?}");
        estimates.push(a.estimate);
    }
    assert!(estimates[0] != estimates[1] && estimates[1] != estimates[2], "{estimates:?}");
}

/// The levels telescope under a discrete noise on the linear model: the recursion of the
/// scheme sees the first two moments of the increments only, so E\[P_l\] for a quadratic P is
/// the scheme's exact moment at δt_l whatever the law, and the mean correction of level l is
/// exact(δt_l) − exact(δt_{l−1}) iff the coarse path has the scheme's law at δt_{l−1} in mean
/// and covariance. 2 noises × 4 levels × 2 statistics × 2 quantities = 32 checks at
/// |z| < 4.7 (P(|Z| > 4.7) = 2.6·10⁻⁶): false-alarm probability ≤ 8.3·10⁻⁵ (normal
/// approximation, N = 4000). (This cannot tell the exact coupling from the sum of the pair,
/// which has the same two moments: `discrete_levels_telescope_on_a_nonlinear_model` can.)
#[test]
fn discrete_level_means_are_the_exact_scheme_moments() {
    let n = 4000;
    for noise in DISCRETE {
        for q in ["speed_variance", "mean_speed^2"] {
            let p = problem(closed(), 1.0, 0.1, q).with_noise(noise);
            let exact = |l: u32| p.quantity().scheme_theory(p.model(), p.dt(l), 1.0, 2.05).unwrap();
            for l in 0..4 {
                let s = with_threads(2, || sample_level(&p, l, 0..n)).unwrap();
                let se = |v: f64| (v / n as f64).sqrt();
                let z = (s.mean_fine() - exact(l)) / se(s.var_fine());
                assert!(z.abs() < 4.7, "{noise:?} {q} level {l}: fine mean z = {z}");
                let diff = if l == 0 { exact(0) } else { exact(l) - exact(l - 1) };
                let z = (s.mean_diff() - diff) / se(s.var_diff());
                assert!(z.abs() < 4.7, "{noise:?} {q} level {l}: correction z = {z}");
            }
        }
    }
}

/// The coarse value of sample `sample` of level `level` with the pair's **sum** as the coarse
/// increment, (ξ^{2k} + ξ^{2k+1})/√2, under a discrete noise: the wrong coupling (test only),
/// whose coarse path is not of level l − 1's law.
fn summed_coarse(p: &Problem, level: u32, sample: u64) -> f64 {
    super::level::paired(p, level, sample, |a, b| (a + b) * std::f64::consts::FRAC_1_SQRT_2).coarse
}

/// The mean and the variance of `f(i)` over i = 0..n, on 2 threads (an order-free sum in
/// blocks, as the level sums).
fn mean_var(n: u64, f: impl Fn(u64) -> f64 + Sync) -> (f64, f64) {
    use rayon::prelude::*;
    let sums = with_threads(2, || {
        (0..n)
            .into_par_iter()
            .map(|i| {
                let x = f(i);
                (x, x * x)
            })
            .collect::<Vec<_>>()
    })
    .unwrap();
    let (s1, s2) = sums.iter().fold((0.0, 0.0), |(a, b), (x, x2)| (a + x, b + x2));
    let mean = s1 / n as f64;
    (mean, (s2 / n as f64 - mean * mean) * n as f64 / (n as f64 - 1.0))
}

/// The telescoping identity itself on a nonlinear model and a non-quadratic quantity, where
/// the law of the coarse increments matters beyond two moments: E\[P_{l−1}\] on the coarse
/// path of level l equals E\[P_{l−1}\] on the fine path of level l − 1.
///
/// Case: Bando's optimal-velocity loop of `tests/noise.rs` (V(h) = tanh-shaped, v_max = 2,
/// h_c = 7, w = 1.5, γ = 0.8, β = 0.3) on a ring of 3 vehicles (L = 27), σ = 1, T = 5,
/// δt_0 = 0.2, P = V(T)², quartic in the speeds, so its mean sees the fourth moment of the
/// increments. Statistic: the two means are of independent samples (different level seeds),
/// N = 10⁵ each, z = difference / √(s_c²/N + s_f²/N); 2 noises × levels 1, 2 = 4 checks at
/// α = 10⁻⁴ in total: |z| < Φ⁻¹(1 − α/8) = 4.21.
///
/// Negative control (the test can fail): the sum of the pair as the coarse increment
/// ([`summed_coarse`]), two-point, level 1, is rejected at the same 4.21. Its coarse
/// increment (ξ₁ + ξ₂)/√2 has E ξ⁴ = 2 against the two-point law's 1, so its coarse path has
/// another weak error (of order δt_0); measured when this test was written: a bias of 0.0146
/// = 11 SE at N = 2·10⁵, so ≈ 7.9 SE at N = 10⁵. (Three-point has no such control: the sum
/// of two three-point increments over √2 has E ξ⁴ = 3 like the three-point law, so its
/// mismatch starts at the sixth moment, at order δt², below any affordable SE.)
#[test]
fn discrete_levels_telescope_on_a_nonlinear_model() {
    use phcf_core::SpeedFunction;
    let z = 4.21;
    let f = SpeedFunction::bando(2.0, 7.0, 1.5).unwrap();
    let m = Model::new(3, 27.0, 0.0, 0.3, 1.0, Control::feedback(0.8, f).unwrap()).unwrap();
    let n = 100_000u64;
    let se = |a: f64, b: f64| ((a + b) / n as f64).sqrt();
    for noise in DISCRETE {
        let p = problem(m, 5.0, 0.2, "speed_variance^2").with_noise(noise);
        for level in [1, 2] {
            let (mf, vf) = mean_var(n, |i| coupled_sample(&p, level - 1, i).fine);
            let (mc, vc) = mean_var(n, |i| coupled_sample(&p, level, i).coarse);
            let zc = (mc - mf) / se(vf, vc);
            eprintln!("{noise:?} level {level}: coarse {mc:.5} vs fine {mf:.5}: z = {zc:.2}");
            assert!(zc.abs() < z, "{noise:?} level {level}: z = {zc}");
            if noise == Noise::TwoPoint && level == 1 {
                let (ms, vs) = mean_var(n, |i| summed_coarse(&p, level, i));
                let zs = (ms - mf) / se(vf, vs);
                eprintln!("  summed coupling: {ms:.5}: z = {zs:.2}");
                assert!(zs.abs() > z, "the summed coupling is not rejected: z = {zs}");
            }
        }
    }
}

/// V_l does not decay under a discrete noise (β = 0, `phcf_core::coarse`), where the
/// Gaussian's β is 2 (`variance_decays_at_strong_order_one`): `mlmc_test` on the closed loop,
/// E\[V(T)\], T = 1, levels 0..=6, N = 4000, fits β over levels 3..=6. Its SE from the data:
/// each log₂ V_l has SE √((κ_l − 1)/N)/ln 2 (κ_l the level's kurtosis), combined with the
/// least-squares weights of the slope; |β| < 5 SE (false alarm 5.7·10⁻⁷ per fit, normal
/// approximation), and β = 1 (what a coupling with V_l = O(δt_l) would give) lies outside.
/// Giles' consistency check as in `variance_decays_at_strong_order_one`: c_l < z/3 with
/// z = 4.565, P(|Z| > z) = 5.0·10⁻⁶ per level, over levels 1..=6 × 2 noises: 6.0·10⁻⁵ (level 0
/// has no check).
#[test]
fn discrete_noise_variance_does_not_decay() {
    for noise in DISCRETE {
        let p = problem(closed(), 1.0, 0.1, "speed_variance").with_noise(noise);
        let r = with_threads(2, || mlmc_test(&p, 4000, 6, &[], &Options::default()));
        let r = r.unwrap().unwrap();
        let levels = &r.levels[3..];
        let xbar = levels.iter().map(|l| l.level as f64).sum::<f64>() / levels.len() as f64;
        let sxx: f64 = levels.iter().map(|l| (l.level as f64 - xbar).powi(2)).sum();
        let var: f64 = levels
            .iter()
            .map(|l| {
                let se = ((l.sums.kurtosis() - 1.0) / 4000.0).sqrt() / std::f64::consts::LN_2;
                ((l.level as f64 - xbar) / sxx).powi(2) * se * se
            })
            .sum();
        let se = var.sqrt();
        eprintln!(
            "{noise:?}: β = {:.4} ± {se:.4}, V_6 = {:.3e}",
            r.beta,
            r.levels[6].sums.var_diff()
        );
        assert!(r.beta.abs() < 5.0 * se, "{noise:?}: β = {} ± {se}", r.beta);
        assert!(1.0 - r.beta > 5.0 * se, "{noise:?}: β = {} ± {se}", r.beta);
        for l in &r.levels {
            assert!(
                l.check < 4.565 / 3.0,
                "{noise:?}: consistency check {} at level {}",
                l.check,
                l.level
            );
        }
    }
}

/// The MLMC estimate under a discrete noise against the exact values, as
/// `estimate_is_within_three_epsilon_of_the_continuous_theory` does for the Gaussian: the
/// linear model's scheme has the Gaussian run's mean and covariance under either law, so
/// E\[P_L\] of a quadratic P is phcf-theory's scheme moment at δt_L and the continuous-time
/// value is its limit. E\[V(T)\] and E\[p̄(T)²\] of the closed loop, T = 1, ε = 0.01 and 0.02,
/// both noises: |estimate − E\[P_L\]|/se < 4.6 (4 cases at 4.2·10⁻⁶), |b| ≤ ε/√2 (Giles' bias
/// estimate) and |estimate − E\[P\]| ≤ kε with k = (z + 1)/√2, z = Φ⁻¹(1 − 10⁻⁵/2) = 4.42
/// (4 cases at 10⁻⁵): α ≤ 5.7·10⁻⁵ in all.
#[test]
fn discrete_estimate_is_within_its_rmse_of_the_theory() {
    let k = (4.42 + 1.0) / 2f64.sqrt();
    for noise in DISCRETE {
        for (q, eps) in [("speed_variance", 0.01), ("mean_speed^2", 0.02)] {
            let m = closed();
            let p = problem(m, 1.0, 0.1, q).with_noise(noise);
            check_against_theory(&p, &m, eps, k, &format!("{noise:?} {q} at ε = {eps}"));
        }
    }
}

/// The discrete increments count steps in 32 bits: under a discrete noise a level of 2³² fine
/// steps is refused before it is sampled (δt_0 = 2⁻¹², T = 1: level 20 has 2³² steps), one
/// step fewer is not, and the Gaussian streams take it.
#[test]
fn discrete_levels_stay_below_two_to_the_32_steps() {
    let p = problem(closed(), 1.0, 1.0 / 4096.0, "energy");
    assert_eq!(p.steps(20), 1 << 32);
    assert!(super::adaptive::check_steps(&p, 20).is_ok());
    for noise in DISCRETE {
        let p = p.clone().with_noise(noise);
        assert!(super::adaptive::check_steps(&p, 19).is_ok());
        let e = super::adaptive::check_steps(&p, 20).unwrap_err().to_string();
        assert!(e.contains("level 20") && e.contains(noise.name()), "{e}");
    }
}
