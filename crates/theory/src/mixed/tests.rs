//! The dense theory of a mixed ring against the circulant theory (homogeneous fleets) and
//! against its own equations.

use super::*;
use crate::fixtures::{close, fig3, models};
use crate::{Stationary, Transient, continuous, euler_maruyama};
use nalgebra::DMatrix;
use phcf_core::{Control, Fleet, Model, TimeGrid, Vehicle};

const REL: f64 = 1e-10;

fn homogeneous(model: &Model) -> Ring {
    Ring::of(model, &Fleet::homogeneous(model, "all"), Some(model.uniform_speed())).unwrap()
}

fn same(name: &str, a: Option<f64>, b: Option<f64>) {
    match (a, b) {
        (Some(a), Some(b)) => assert!(close(a, b, REL), "{name}: {a} vs {b}"),
        (a, b) => assert_eq!(a.is_some(), b.is_some(), "{name}: {a:?} vs {b:?}"),
    }
}

fn same_laws(tag: &str, a: &Stationary, b: &Stationary) {
    same(&format!("{tag} E p̄"), a.mean_speed, b.mean_speed);
    same(&format!("{tag} Var p̄"), a.mean_speed_variance, b.mean_speed_variance);
    same(&format!("{tag} E V"), a.speed_variance, b.speed_variance);
    same(&format!("{tag} E G"), a.gap_variance, b.gap_variance);
    same(&format!("{tag} Var(p − p̄)"), a.relative_speed_variance, b.relative_speed_variance);
    same(&format!("{tag} Var Δq"), a.vehicle_gap_variance, b.vehicle_gap_variance);
    same(&format!("{tag} Var p"), a.vehicle_speed_variance, b.vehicle_speed_variance);
    same(&format!("{tag} E H/N"), a.energy, b.energy);
}

fn same_paths(tag: &str, a: &Transient, b: &Transient) {
    let fields = |t: &Transient| {
        [
            t.mean_speed.clone(),
            t.mean_speed_variance.clone(),
            t.speed_variance.clone(),
            t.gap_variance.clone(),
            t.energy.clone(),
            t.vehicle_speed_variance.clone(),
            t.relative_speed_variance.clone(),
            t.vehicle_gap_variance.clone(),
        ]
    };
    assert_eq!(a.times, b.times);
    for (f, (x, y)) in fields(a).iter().zip(fields(b).iter()).enumerate() {
        for (i, (x, y)) in x.iter().zip(y).enumerate() {
            // Var p̄ and the variances start at 0: compare on the scale of the series.
            let scale = y.abs().max(x.abs());
            assert!(
                (x - y).abs() <= REL * scale.max(1e-12),
                "{tag} field {f} record {i}: {x} vs {y}"
            );
        }
    }
}

/// A homogeneous fleet: the dense eigenvalues are the circulant ones of the modes j ≥ 1 and
/// −γ (mode 0), and every moment (continuous and the paper's scheme, limit and transient at
/// the record times) agrees with the circulant theory to 1e-10 relative.
#[test]
fn a_homogeneous_fleet_is_the_circulant_theory() {
    for n in [7, 8] {
        let mut all = models(n);
        all.push(fig3(n));
        for model in all {
            let ring = homogeneous(&model);
            assert!(ring.is_exact());
            let tag = format!("N = {n}, {}", model.control().kind());
            // Eigenvalues.
            let mut want: Vec<_> =
                continuous::eigenvalues(&model)[1..].iter().flatten().copied().collect();
            if model.gamma() > 0.0 {
                want.push(nalgebra::Complex::new(-model.gamma(), 0.0));
            }
            let got = ring.spectrum();
            assert_eq!(got.eigenvalues.len(), want.len(), "{tag}");
            // Each wanted eigenvalue has its own dense one nearby (conjugate pairs tie in Re).
            let mut free = got.eigenvalues.clone();
            for w in &want {
                let (i, d) = free
                    .iter()
                    .map(|g| (g - w).norm())
                    .enumerate()
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                assert!(d <= 1e-8 * (1.0 + w.norm()), "{tag}: λ {w} is {d} from the nearest");
                free.swap_remove(i);
            }
            let circ = continuous::stability(&model);
            let top = if model.gamma() > 0.0 {
                circ.max_re_lambda.max(-model.gamma())
            } else {
                circ.max_re_lambda
            };
            assert!((got.max_re_lambda - top).abs() <= 1e-10 * (1.0 + top.abs()), "{tag}");
            assert_eq!(got.stable, circ.stable, "{tag}");
            // Limits.
            let dt = 0.01;
            let clock = Clock::EulerMaruyama { dt };
            if circ.stable {
                same_laws(
                    &tag,
                    &ring.stationary(Clock::Continuous),
                    &continuous::stationary(&model),
                );
                same_laws(&tag, &ring.stationary(clock), &euler_maruyama::stationary(&model, dt));
            }
            // Transients from the uniform start.
            let grid = TimeGrid::new(dt, 6.0, 1.5).unwrap();
            let p0 = model.uniform_speed() + 0.3;
            let (gaps, speeds) = (vec![model.mean_gap(); n], vec![p0; n]);
            let em = euler_maruyama::transient(&model, &grid, p0);
            same_paths(&tag, &ring.transient(clock, &grid, &gaps, &speeds), &em);
            let times: Vec<f64> = (0..grid.records()).map(|i| grid.record_time(i)).collect();
            let exact = continuous::transient(&model, &times, p0);
            same_paths(&tag, &ring.transient(Clock::Continuous, &grid, &gaps, &speeds), &exact);
        }
    }
}

/// Three linear classes (different γ, T, ℓ, σ) in a quenched order under α > 0.
fn mixed() -> (Model, Fleet) {
    let model = Model::new(9, 70.0, 0.6, 0.4, 1.0, Control::None).unwrap();
    let a = Control::closed_loop(1.0, 1.2, 5.0).unwrap();
    let b = Control::closed_loop(2.0, 0.8, 4.0).unwrap();
    let c = Control::open_loop(0.7, 1.5).unwrap();
    let order = [
        (0, a, 0.8),
        (0, a, 0.8),
        (1, b, 0.3),
        (0, a, 0.8),
        (2, c, 1.2),
        (1, b, 0.3),
        (0, a, 0.8),
        (2, c, 1.2),
        (0, a, 0.8),
    ];
    let vehicles =
        order.iter().map(|&(class, control, sigma)| Vehicle { class, control, sigma }).collect();
    let fleet = Fleet::new(vec!["human".into(), "acc".into(), "cruise".into()], vehicles).unwrap();
    (model, fleet)
}

fn amax(m: &DMatrix<f64>) -> f64 {
    m.amax()
}

/// The continuous limit solves B C + C Bᵀ + ΣΣᵀ = 0 to 1e-10 (relative to |B||C|), and keeps
/// Σ Δq fixed (C w = 0).
#[test]
fn the_dense_lyapunov_solution_satisfies_its_equation() {
    let (model, fleet) = mixed();
    let ring = Ring::of(&model, &fleet, None).unwrap();
    assert!(ring.spectrum().stable);
    let c = ring.stationary_covariance(Clock::Continuous).unwrap();
    let b = ring.drift();
    let r = &b * &c + &c * b.transpose() + ring.noise();
    let scale = amax(&b) * amax(&c);
    assert!(amax(&r) <= 1e-10 * scale, "residual {} of scale {scale}", amax(&r));
    let w: f64 = (0..9).map(|i| (0..9).map(|j| c[(i, j)]).sum::<f64>().abs()).fold(0.0, f64::max);
    assert!(w <= 1e-10 * amax(&c), "C w = {w}");
    // The scheme's limit solves its own discrete equation.
    let (m, q) = ring.euler_maruyama(0.01);
    let c = ring.stationary_covariance(Clock::EulerMaruyama { dt: 0.01 }).unwrap();
    let r = &m * &c * m.transpose() + q - &c;
    assert!(amax(&r) <= 1e-10 * amax(&c), "discrete residual {}", amax(&r));
}

/// The record-interval recursion C ← A C Aᵀ + Q, iterated until it stops changing, is the
/// stationary solution, under both clocks.
#[test]
fn the_moment_recursion_converges_to_the_stationary_solution() {
    let (model, fleet) = mixed();
    let ring = Ring::of(&model, &fleet, None).unwrap();
    for clock in [Clock::Continuous, Clock::EulerMaruyama { dt: 0.01 }] {
        let (a, q) = ring.record_map(clock, 0.01, 200);
        let mut c = DMatrix::zeros(18, 18);
        for _ in 0..20_000 {
            let next = &a * &c * a.transpose() + &q;
            let done = amax(&(&next - &c)) <= 1e-16 * amax(&next);
            c = next;
            if done {
                break;
            }
        }
        let want = ring.stationary_covariance(clock).unwrap();
        assert!(amax(&(&c - &want)) <= 1e-10 * amax(&want), "{clock:?}: {}", amax(&(&c - &want)));
    }
}

/// The worst eigenvector of a homogeneous unstable ring is a Fourier mode: every class carries
/// its share; a mixed ring's shares add up to 1.
#[test]
fn class_weights_of_the_worst_mode() {
    let model = fig3(20);
    let mut vehicles = Fleet::homogeneous(&model, "x").vehicles().to_vec();
    for v in vehicles.iter_mut().skip(15) {
        v.class = 1;
    }
    let same_law = Fleet::new(vec!["a".into(), "b".into()], vehicles.clone()).unwrap();
    let s = Ring::of(&model, &same_law, None).unwrap().spectrum();
    assert!(!s.stable && s.worst.im != 0.0);
    for w in &s.weights {
        assert!((w.per_vehicle - 1.0).abs() < 1e-6, "{w:?}");
    }
    for v in vehicles.iter_mut().skip(15) {
        v.control = Control::closed_loop(3.0, 1.0, 5.0).unwrap();
    }
    let mixed = Fleet::new(vec!["a".into(), "b".into()], vehicles).unwrap();
    let s = Ring::of(&model, &mixed, None).unwrap().spectrum();
    let total: f64 = s.weights.iter().map(|w| w.share).sum();
    assert!((total - 1.0).abs() < 1e-12);
    assert_eq!(s.eigenvalues.len(), 39);
}

/// An evenly spread ring of optimal-velocity drivers without interaction (repeated eigenvalue
/// pairs; nalgebra's real Schur form stalls on it): the eigenvalues converge and their power
/// sums are the traces of the powers of the reduced drift, Σλ^k = tr B_r^k (k = 1, 2, 3).
#[test]
fn the_eigenvalues_of_a_symmetric_ring_converge() {
    use phcf_core::SpeedFunction;
    let human = Control::feedback(0.6, SpeedFunction::cosine(30.0, 5.0, 35.0).unwrap()).unwrap();
    let acc = Control::closed_loop(4.0, 8.0, 0.0).unwrap();
    let model = Model::new(22, 230.0, 0.0, 0.0, 0.1, human).unwrap();
    let spread = [0, 5, 11, 16];
    let vehicles = (0..22)
        .map(|i| match spread.contains(&i) {
            true => Vehicle { class: 1, control: acc, sigma: 0.1 },
            false => Vehicle { class: 0, control: human, sigma: 0.1 },
        })
        .collect();
    let fleet = Fleet::new(vec!["human".into(), "acc".into()], vehicles).unwrap();
    let ring = Ring::of(&model, &fleet, None).unwrap();
    let b = spectrum::reduce(&ring.drift(), 22, false);
    let l = ring.spectrum().eigenvalues;
    assert_eq!(l.len(), 43);
    let mut power = DMatrix::identity(43, 43);
    for k in 1..=3 {
        power = &power * &b;
        let sum: nalgebra::Complex<f64> = l.iter().map(|x| x.powi(k)).sum();
        let trace = power.trace();
        let scale = l.iter().map(|x| x.norm().powi(k)).sum::<f64>();
        assert!(
            (sum.re - trace).abs() <= 1e-10 * scale && sum.im.abs() <= 1e-10 * scale,
            "k = {k}: {sum} vs {trace}"
        );
    }
}
