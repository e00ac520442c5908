//! The one place where a model of the general class becomes the linear model that the rest of
//! this crate computes on, and the kind of every theory value that follows from it.
//!
//! Every other function of this crate (eigenvalues, stability, limit laws, the integrators'
//! moments, waves) is the theory of a *linear* model ([`Model::is_linear`]): the quadratic
//! potential with no control, the open loop or the linear closed loop (docs/DESIGN.md, "The
//! model in one screen"). A consumer holding any model calls [`Linearisation::of`] once and
//! passes [`Linearisation::model`] on; the kinds of the values it then reports are
//! [`Linearisation::continuous`] and [`Linearisation::integrator`].

use crate::TheoryKind;
use phcf_core::{Control, Kink, Model};

/// A model and its linearisation at the uniform flow h* = L/N, speeds p* = V(h*) (closed
/// loop), x (open loop) or the initial speed (none):
///
/// - α² → U''(h*) (for the quadratic potential U'' = α²; for the log barrier α² + κ/(h* − d)²),
/// - for a closed loop u_n = V(Δq_n): 1/T → V'(h*) and ℓ = h* − V(h*)/V'(h*), so that the
///   linear law (h − ℓ)/T is the tangent of V at h* (its speed at h* is V(h*)); where
///   V'(h*) = 0 the tangent is the constant V(h*), the open loop u ≡ V(h*),
///
/// from [`Model::linearised`]. The drift of the deviations δz = z − z* of Eq. (ModMicro) to first
/// order is then that of the linear model, so its eigenvalues, stability verdicts and Gaussian
/// laws are the linearised theory of the model (exact for a linear model, which is its own
/// linearisation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linearisation {
    linear: Model,
    exact: bool,
    curvature: f64,
    speed: f64,
    slope: Option<f64>,
}

impl Linearisation {
    /// The linearisation of `model`, or the kink of V at h* where V has no derivative (the
    /// saturated function at h* = ℓ or ℓ + T v_max): there the theory is refused.
    pub fn of(model: &Model) -> Result<Self, Kink> {
        let linear = model.linearised()?;
        let h = model.mean_gap();
        let curvature = model.potential().second_derivative(model.alpha() * model.alpha(), h);
        let slope = match model.control() {
            Control::None | Control::OpenLoop { .. } => None,
            Control::ClosedLoop { time_gap, .. } => Some(1.0 / time_gap),
            Control::Feedback { function, .. } => Some(function.derivative(h)?),
        };
        Ok(Linearisation {
            linear,
            exact: model.is_linear(),
            curvature,
            speed: model.uniform_speed(),
            slope,
        })
    }

    /// The linear model the theory is computed on (the model itself when it is linear).
    pub fn model(&self) -> &Model {
        &self.linear
    }

    /// Whether the model is linear, so that its theory is exact.
    pub fn is_exact(&self) -> bool {
        self.exact
    }

    /// The kind of a continuous-time value: `exact` for a linear model, else `linearised`.
    pub fn continuous(&self) -> TheoryKind {
        if self.exact { TheoryKind::Exact } else { TheoryKind::Linearised }
    }

    /// The kind of a value of the integrator at δt (Euler–Maruyama or BAOAB): `scheme` for a
    /// linear model, else `linearised`.
    pub fn integrator(&self) -> TheoryKind {
        if self.exact { TheoryKind::Scheme } else { TheoryKind::Linearised }
    }

    /// h* = L/N, the gap of the uniform flow.
    pub fn gap(&self) -> f64 {
        self.linear.mean_gap()
    }

    /// U''(h*), the α² of the linear model.
    pub fn curvature(&self) -> f64 {
        self.curvature
    }

    /// The uniform-flow speed of the model: V(h*) (closed loop), x (open loop), 0 (none).
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// V'(h*) for a closed loop (1/T of the linear one), `None` for the other controls.
    pub fn slope(&self) -> Option<f64> {
        self.slope
    }
}

/// The note printed in place of the theory where V has a kink at h*.
pub fn kink_note(kink: &Kink) -> String {
    format!(
        "V is not differentiable at the uniform gap h* = {}: no linearisation, no theory",
        kink.gap
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::fig3;
    use crate::{continuous, euler_maruyama};
    use nalgebra::Complex;
    use phcf_core::{Potential, SpeedFunction};
    use std::f64::consts::PI;

    #[test]
    fn a_linear_model_is_its_own_exact_linearisation() {
        let m = fig3(20);
        let l = Linearisation::of(&m).unwrap();
        assert_eq!(*l.model(), m);
        assert_eq!((l.continuous(), l.integrator()), (TheoryKind::Exact, TheoryKind::Scheme));
        assert_eq!((l.curvature(), l.slope(), l.gap()), (0.25, Some(1.0), 7.05));
        assert!((l.speed() - 2.05).abs() < 1e-15);
    }

    #[test]
    fn bando_and_barrier_linearise_to_the_tangent() {
        let v = SpeedFunction::bando(2.0, 2.0, 1.0).unwrap();
        let barrier = Potential::log_barrier(0.5, 1.0).unwrap();
        let m = Model::new(10, 25.0, 0.5, 0.2, 0.3, Control::feedback(1.5, v).unwrap())
            .unwrap()
            .with_potential(barrier)
            .unwrap();
        let l = Linearisation::of(&m).unwrap();
        assert_eq!(l.continuous(), TheoryKind::Linearised);
        assert_eq!(l.integrator(), TheoryKind::Linearised);
        // h* = 2.5: U'' = 0.25 + 0.5/1.5², V' = 1 − tanh²(0.5), V = tanh(0.5) + tanh(2).
        let (u2, v1) = (0.25 + 0.5 / 2.25, 1.0 - 0.5f64.tanh().powi(2));
        assert!((l.curvature() - u2).abs() < 1e-15 && (l.slope().unwrap() - v1).abs() < 1e-15);
        assert!((l.speed() - (0.5f64.tanh() + 2.0f64.tanh())).abs() < 1e-15);
        let lin = l.model();
        assert!(lin.is_linear() && (lin.alpha() * lin.alpha() - u2).abs() < 1e-15);
        assert!((lin.uniform_speed() - l.speed()).abs() < 1e-14, "the tangent's speed is V(h*)");
    }

    #[test]
    fn a_kink_is_refused_with_its_gap() {
        let v = SpeedFunction::saturated(1.0, 5.0, 3.0).unwrap();
        let m = Model::new(10, 50.0, 0.5, 0.2, 0.3, Control::feedback(1.0, v).unwrap()).unwrap();
        let k = Linearisation::of(&m).unwrap_err();
        assert_eq!(k.gap, 5.0);
        assert!(kink_note(&k).contains("h* = 5"));
        // On the flat part the tangent is the open loop u ≡ V(h*) = v_max.
        let m = Model::new(10, 90.0, 0.5, 0.2, 0.3, Control::feedback(1.0, v).unwrap()).unwrap();
        let l = Linearisation::of(&m).unwrap();
        assert_eq!(l.slope(), Some(0.0));
        assert_eq!(l.model().control(), Control::OpenLoop { gamma: 1.0, speed: 3.0 });
    }

    /// Euler–Maruyama for the general model, written out for this test (a slow reference:
    /// p⁺_n = p_n + δt[γ(V(Δq_n) − p_n) + β(Δp_n − Δp_{n−1}) + U'(Δq_n) − U'(Δq_{n−1})], then
    /// Δq⁺_n = Δq_n + δt(p⁺_{n+1} − p⁺_n)), without noise.
    fn step(m: &Model, dt: f64, gaps: &mut [f64], speeds: &mut [f64]) {
        let n = gaps.len();
        let (u, a2) = (m.potential(), m.alpha() * m.alpha());
        let Control::Feedback { gamma, function } = m.control() else { panic!("feedback") };
        let old = speeds.to_vec();
        for i in 0..n {
            let (prev, next) = ((i + n - 1) % n, (i + 1) % n);
            let align = m.beta() * ((old[next] - old[i]) - (old[i] - old[prev]));
            let force = u.derivative(a2, gaps[i]) - u.derivative(a2, gaps[prev]);
            speeds[i] = old[i] + dt * (gamma * (function.value(gaps[i]) - old[i]) + align + force);
        }
        for i in 0..n {
            gaps[i] += dt * (speeds[(i + 1) % n] - speeds[i]);
        }
    }

    /// ẑ_j = N^{-1/2} Σ_n (Δq_n − h*, p_n − p*) ω^{−jn}.
    fn mode(gaps: &[f64], speeds: &[f64], h: f64, p: f64, j: usize) -> [Complex<f64>; 2] {
        let n = gaps.len();
        let mut z = [Complex::ZERO; 2];
        for i in 0..n {
            let w =
                Complex::from_polar(1.0 / (n as f64).sqrt(), -2.0 * PI * (j * i) as f64 / n as f64);
            z[0] += w * (gaps[i] - h);
            z[1] += w * (speeds[i] - p);
        }
        z
    }

    /// σ = 0 from a small perturbation ε of mode 1: the nonlinear scheme follows the linearised
    /// scheme's mode map M_1 ([`euler_maruyama::step`] of the linearisation): after 30 time units
    /// the relative distance is below 10ε and falls by 4 when ε halves (second order, see below),
    /// for a stable and an unstable Bando flow with the log barrier.
    #[test]
    fn nonlinear_euler_maruyama_follows_the_linearised_one_from_a_small_perturbation() {
        let v = SpeedFunction::bando(2.0, 2.0, 1.0).unwrap();
        let barrier = Potential::log_barrier(0.2, 0.5).unwrap();
        let (n, dt, steps) = (10, 0.01, 3000);
        for gamma in [0.6, 2.5] {
            let m =
                Model::new(n, 2.3 * n as f64, 0.3, 0.1, 0.0, Control::feedback(gamma, v).unwrap())
                    .unwrap()
                    .with_potential(barrier)
                    .unwrap();
            let lin = Linearisation::of(&m).unwrap();
            let (h, p) = (lin.gap(), lin.speed());
            let mut errs = Vec::new();
            for eps in [1e-3, 5e-4] {
                let mut gaps: Vec<f64> =
                    (0..n).map(|i| h + eps * (2.0 * PI * i as f64 / n as f64).cos()).collect();
                let mut speeds = vec![p; n];
                let z0 = mode(&gaps, &speeds, h, p, 1);
                for _ in 0..steps {
                    step(&m, dt, &mut gaps, &mut speeds);
                }
                let mm = euler_maruyama::step(lin.model(), dt, 1);
                let mut z = nalgebra::Vector2::new(z0[0], z0[1]);
                for _ in 0..steps {
                    z = mm * z;
                }
                let got = mode(&gaps, &speeds, h, p, 1);
                let diff = ((got[0] - z[0]).norm_sqr() + (got[1] - z[1]).norm_sqr()).sqrt();
                let err = diff / z.norm();
                assert!(err < 10.0 * eps, "γ = {gamma}, ε = {eps}: relative distance {err}");
                errs.push(err);
            }
            // The quadratic terms of U' and V carry a mode-1 wave only into modes 0 and 2, so the
            // first correction to mode 1 is cubic: the relative distance is O(ε²).
            let ratio = errs[0] / errs[1];
            assert!((3.2..4.8).contains(&ratio), "γ = {gamma}: second order in ε, ratio {ratio}");
            let stable = continuous::stability(&m).stable;
            assert_eq!(stable, gamma > 1.0, "γ = {gamma}: the linearised verdict");
        }
    }
}
