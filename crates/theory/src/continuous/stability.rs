//! Stability of the continuous-time model: the seed's exact closed-loop condition for every
//! mode, its sufficient condition, and the eigenvalue verdict of the other regimes.

use super::eigen::eigenvalues;
use crate::linearisation::Linearisation;
use crate::modes::wave;
use phcf_core::{Control, Model};

/// How [`Stability::stable`] was decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Criterion {
    /// Closed loop: the seed's exact condition (section 3.3) for every j ≥ 1.
    ExactCondition,
    /// Open loop and uncontrolled: Re λ_{j,k} < 0 for every j ≥ 1 and k.
    Eigenvalues,
    /// A nonlinear closed loop whose V has a kink at h*: there is no linearisation, so no
    /// verdict (`stable` is false, the margin and max Re λ are NaN).
    NoLinearisation,
}

/// The seed's sufficient closed-loop condition γ > 0, γT + 2(αT)² > 2 (Eq. (CS1)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sufficient {
    /// γT + 2(αT)².
    pub value: f64,
    /// value > 2.
    pub holds: bool,
}

/// The stability verdict of the deviation modes j ≥ 1 and of the mean speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stability {
    /// Every deviation mode j ≥ 1 decays: the deviation process (Δq, p − p̄) converges in law.
    pub stable: bool,
    /// How `stable` was decided.
    pub criterion: Criterion,
    /// The worst margin over j ≥ 1, positive iff `stable`. Closed loop: the minimum over j of the
    /// left side of the exact condition, (2β(1 − c_j) + γ)²(γ/T + 2α²) − (γ/T)²(1 + c_j);
    /// otherwise −max Re λ_{j,k}.
    pub margin: f64,
    /// The mode j ≥ 1 of the worst margin (the smallest such j; j and N − j tie).
    pub worst_mode: usize,
    /// max Re λ_{j,k} over j ≥ 1 (see [`max_re_lambda`](super::max_re_lambda)). For the closed
    /// loop it is negative iff `stable`, up to rounding where the margin is within rounding of 0.
    pub max_re_lambda: f64,
    /// The sufficient condition γT + 2(αT)² > 2, closed loop only.
    pub sufficient: Option<Sufficient>,
    /// γ > 0: p̄ is an Ornstein-Uhlenbeck process and converges; γ = 0: p̄ is a Brownian motion
    /// of variance σ²t/N and diverges (section 3.1).
    pub mean_speed_converges: bool,
}

impl Stability {
    /// The whole state converges to a Gaussian limit law: `stable` and `mean_speed_converges`.
    pub fn converges(&self) -> bool {
        self.stable && self.mean_speed_converges
    }
}

/// The left side of the seed's exact closed-loop condition for mode j ≥ 1 (section 3.3):
/// (2β(1 − c_j) + γ)²(γ/T + 2α²) − (γ/T)²(1 + c_j), c_j = cos(2πj/N). It is κ_j²ν_j − ρ_j² of
/// Frank's criterion [Frank1946, Th. 3.2] (with η_j = 0) divided by 1 − c_j > 0.
fn exact_margin(gamma: f64, time_gap: f64, alpha2: f64, beta: f64, n: usize, j: usize) -> f64 {
    let w = wave(n, j);
    let g_t = gamma / time_gap;
    let kappa = beta * w.mu + gamma; // 2β(1 − c_j) + γ, with μ_j = 2(1 − c_j)
    kappa * kappa * (g_t + 2.0 * alpha2) - g_t * g_t * w.one_plus_cos
}

/// The stability verdict (seed, section 3) of a linear model; a nonlinear model is decided by
/// its [`Linearisation`] (the linearised verdict), and has none at a kink of V
/// ([`Criterion::NoLinearisation`]).
///
/// - Closed loop: `stable` iff γ > 0 and the exact condition holds for every j ≥ 1; the
///   sufficient condition is reported separately.
/// - Open loop: from the eigenvalues. Every j ≥ 1 decays iff α > 0 (the factor j is
///   λ² + λ(βμ_j + γ) + α²μ_j: with α = 0 it has the root λ = 0, and β does not help).
/// - Uncontrolled: from the eigenvalues; the deviation modes decay iff α > 0 and β > 0
///   (β = 0 leaves λ = ±iα√μ_j, α = 0 leaves λ = 0), while p̄ always diverges.
pub fn stability(model: &Model) -> Stability {
    if !model.is_linear() {
        return match Linearisation::of(model) {
            Ok(lin) => stability(lin.model()),
            Err(_) => Stability {
                stable: false,
                criterion: Criterion::NoLinearisation,
                margin: f64::NAN,
                worst_mode: 0,
                max_re_lambda: f64::NAN,
                sufficient: None,
                mean_speed_converges: model.gamma() > 0.0,
            },
        };
    }
    let n = model.vehicles();
    let eig = eigenvalues(model);
    let re = |j: usize| eig[j][0].re.max(eig[j][1].re);
    let max_re_lambda = (1..n).map(re).fold(f64::NEG_INFINITY, f64::max);
    // f of every mode j ≥ 1 on the current pool's threads for long rings, the minimum in mode
    // order on this thread (the same bits).
    let argmin = |f: &(dyn Fn(usize) -> f64 + Sync)| {
        let v = crate::parallel::map_modes(n - 1, |i| f(i + 1));
        (1..n).zip(v).fold((0, f64::INFINITY), |b, x| if x.1 < b.1 { x } else { b })
    };
    let gamma = model.gamma();
    let mean_speed_converges = gamma > 0.0;
    match model.control() {
        Control::ClosedLoop { gamma, time_gap, .. } => {
            let alpha2 = model.alpha() * model.alpha();
            let (worst_mode, margin) =
                argmin(&|j| exact_margin(gamma, time_gap, alpha2, model.beta(), n, j));
            let value = gamma * time_gap + 2.0 * alpha2 * time_gap * time_gap;
            Stability {
                stable: gamma > 0.0 && margin > 0.0,
                criterion: Criterion::ExactCondition,
                margin,
                worst_mode,
                max_re_lambda,
                sufficient: Some(Sufficient { value, holds: gamma > 0.0 && value > 2.0 }),
                mean_speed_converges,
            }
        }
        // A linear model has no Feedback control (decided through its linearisation above).
        Control::OpenLoop { .. } | Control::None | Control::Feedback { .. } => {
            let (worst_mode, margin) = argmin(&|j| -re(j));
            Stability {
                stable: margin > 0.0,
                criterion: Criterion::Eigenvalues,
                margin,
                worst_mode,
                max_re_lambda,
                sufficient: None,
                mean_speed_converges,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::continuous::max_re_lambda;
    use crate::fixtures::fig3;

    fn closed(n: usize, alpha: f64, beta: f64, gamma: f64, t: f64) -> Model {
        let c = Control::closed_loop(gamma, t, 5.0).unwrap();
        Model::new(n, 7.05 * n as f64, alpha, beta, 1.0, c).unwrap()
    }

    #[test]
    fn figure_3_is_unstable_and_fails_the_sufficient_condition() {
        let s = stability(&fig3(20));
        assert!(!s.stable && !s.converges());
        assert_eq!(s.criterion, Criterion::ExactCondition);
        assert_eq!(s.worst_mode, 1);
        assert!(s.max_re_lambda > 0.0);
        let suff = s.sufficient.unwrap();
        assert!((suff.value - 1.5).abs() < 1e-15 && !suff.holds, "the seed's 1.5 > 2 fails");
        // By hand, j = 1: 1 − c = 0.0489435, κ = 1.0978870, κ²·1.5 − (1 + c) = −0.1430.
        assert!((s.margin - (-0.143_023)).abs() < 1e-5, "margin {}", s.margin);
    }

    fn bisect(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> f64 {
        let (mut lo, mut hi) = (lo, hi);
        assert!(f(lo) < 0.0 && f(hi) > 0.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if f(mid) > 0.0 { hi = mid } else { lo = mid }
        }
        0.5 * (lo + hi)
    }

    #[test]
    fn verdict_flips_where_the_exact_condition_and_the_eigenvalues_change_sign() {
        for (n, beta, gamma, t) in [(20, 1.0, 1.0, 1.0f64), (5, 0.1, 0.5, 1.5), (8, 0.0, 2.0, 0.4)]
        {
            // The sufficient condition holds for α > threshold.
            let threshold = ((2.0 - gamma * t) / (2.0 * t * t)).max(0.0).sqrt();
            let hi = threshold + 1e-3;
            let margin = |a: f64| stability(&closed(n, a, beta, gamma, t)).margin;
            let a_exact = bisect(0.0, hi, margin);
            let a_eig = bisect(0.0, hi, |a| -max_re_lambda(&closed(n, a, beta, gamma, t)));
            assert!((a_exact - a_eig).abs() < 1e-9, "{a_exact} vs {a_eig}");
            let below = stability(&closed(n, a_exact - 1e-6, beta, gamma, t));
            let above = stability(&closed(n, a_exact + 1e-6, beta, gamma, t));
            assert!(!below.stable && below.max_re_lambda > 0.0);
            assert!(above.stable && above.max_re_lambda < 0.0);
            assert!(a_exact + 1e-6 < threshold && !above.sufficient.unwrap().holds);
        }
    }

    #[test]
    fn sufficient_implies_exact_and_exact_agrees_with_eigenvalues_on_a_grid() {
        let (mut sufficient, mut exact_only) = (0, 0);
        for n in [2, 3, 5, 20] {
            for alpha in [0.0, 0.25, 0.5, 0.75, 1.0, 2.0] {
                for beta in [0.0, 0.5, 2.0] {
                    for gamma in [0.1, 1.0, 3.0] {
                        for t in [0.3, 1.0, 2.5] {
                            let s = stability(&closed(n, alpha, beta, gamma, t));
                            if s.sufficient.unwrap().holds {
                                sufficient += 1;
                                assert!(s.stable, "N={n} α={alpha} β={beta} γ={gamma} T={t}");
                            } else if s.stable {
                                exact_only += 1;
                            }
                            if s.margin.abs() > 1e-9 {
                                assert_eq!(s.stable, s.max_re_lambda < 0.0);
                            }
                        }
                    }
                }
            }
        }
        assert!(sufficient > 50 && exact_only > 20, "{sufficient} {exact_only}");
    }

    #[test]
    fn open_loop_is_stable_iff_alpha_is_positive() {
        let open =
            |a, b| Model::new(6, 42.0, a, b, 1.0, Control::open_loop(0.1, 2.0).unwrap()).unwrap();
        for (a, b, stable) in
            [(0.5, 1.0, true), (0.5, 0.0, true), (0.0, 1.0, false), (0.0, 0.0, false)]
        {
            let s = stability(&open(a, b));
            assert_eq!(
                (s.stable, s.criterion, s.sufficient),
                (stable, Criterion::Eigenvalues, None)
            );
            assert!(s.mean_speed_converges);
            assert_eq!(s.margin, -s.max_re_lambda);
        }
    }

    #[test]
    fn uncontrolled_deviations_need_both_alpha_and_beta_and_the_mean_diverges() {
        let none = |a, b| Model::new(6, 42.0, a, b, 1.0, Control::None).unwrap();
        for (a, b, stable) in [(1.0, 1.0, true), (1.0, 0.0, false), (0.0, 1.0, false)] {
            let s = stability(&none(a, b));
            assert_eq!(s.stable, stable, "α = {a}, β = {b}");
            assert!(!s.mean_speed_converges && !s.converges());
        }
    }

    #[test]
    fn a_nonlinear_model_has_the_verdict_of_its_linearisation_and_none_at_a_kink() {
        use phcf_core::SpeedFunction;
        let v = SpeedFunction::bando(2.0, 2.0, 1.0).unwrap();
        let m = Model::new(10, 25.0, 0.0, 0.0, 0.3, Control::feedback(1.5, v).unwrap()).unwrap();
        let lin = Linearisation::of(&m).unwrap();
        assert_eq!(stability(&m), stability(lin.model()));
        let v = SpeedFunction::saturated(1.0, 5.0, 3.0).unwrap();
        let m = Model::new(10, 50.0, 0.5, 0.2, 0.3, Control::feedback(1.0, v).unwrap()).unwrap();
        let s = stability(&m);
        assert_eq!(
            (s.criterion, s.stable, s.sufficient),
            (Criterion::NoLinearisation, false, None)
        );
        assert!(s.margin.is_nan() && s.max_re_lambda.is_nan() && s.mean_speed_converges);
    }

    /// Bando's criterion. With α = β = 0 and u_n = V(Δq_n) the linearisation has α² = U''(h*) = 0
    /// and 1/T = V'(h*) =: v' (> 0 for the bando function), and the seed's exact condition for
    /// mode j, (2β(1 − c_j) + γ)²(γ/T + 2α²) − (γ/T)²(1 + c_j) > 0, becomes
    /// γ²·γv' − γ²v'²(1 + c_j) > 0, i.e. γ > v'(1 + c_j) (divide by γ²v' > 0). The same
    /// follows from the factor j of the characteristic equation, λ² + γλ + γv'(1 − ω^j) = 0, by
    /// Frank's criterion. The largest 1 + c_j over j ≥ 1 is at j = 1 (and N − 1), so the uniform
    /// flow is linearly stable iff γ > V'(h*)(1 + cos(2π/N)), which tends to Bando et al.'s
    /// a > 2V'(h*) as N → ∞ (sensitivity a = γ).
    #[test]
    fn bando_criterion_on_a_grid_of_gamma_and_gap() {
        use phcf_core::SpeedFunction;
        let v = SpeedFunction::bando(2.0, 2.0, 1.0).unwrap();
        let (mut stable, mut unstable) = (0, 0);
        for n in [3, 5, 20, 100] {
            let bound = 1.0 + (2.0 * std::f64::consts::PI / n as f64).cos();
            for gap in [0.5, 1.0, 1.5, 1.8, 2.0, 2.3, 3.0, 4.0, 6.0] {
                let slope = v.derivative(gap).unwrap();
                for gamma in [0.05, 0.2, 0.5, 0.9, 1.0, 1.3, 1.7, 1.95, 2.5, 4.0] {
                    let c = Control::feedback(gamma, v).unwrap();
                    let m = Model::new(n, gap * n as f64, 0.0, 0.0, 1.0, c).unwrap();
                    let critical = slope * bound;
                    if (gamma - critical).abs() < 1e-9 * critical {
                        continue;
                    }
                    let s = stability(&m);
                    let want = gamma > critical;
                    assert_eq!(s.stable, want, "N = {n}, h* = {gap}, γ = {gamma} vs {critical}");
                    assert_eq!(s.max_re_lambda < 0.0, want, "the eigenvalues agree");
                    if !want {
                        assert_eq!(s.worst_mode, 1, "N = {n}, h* = {gap}, γ = {gamma}");
                    }
                    if want { stable += 1 } else { unstable += 1 }
                }
            }
        }
        assert!(stable > 50 && unstable > 50, "{stable} {unstable}");
    }
}
