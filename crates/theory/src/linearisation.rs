//! The one place where a model of the general class becomes the linear model that the rest of
//! this crate computes on, and the kind of every theory value that follows from it.
//!
//! Every other function of this crate (eigenvalues, stability, limit laws, the scheme's moments,
//! waves) is the theory of a *linear* model ([`Model::is_linear`]): the quadratic potential with
//! no control, the open loop or the linear closed loop (DESIGN.md, "The general model class").
//! A consumer holding any model calls [`Linearisation::of`] once and passes
//! [`Linearisation::model`] on; the kinds of the values it then reports are
//! [`Linearisation::continuous`] and [`Linearisation::scheme`].

use phcf_core::{Control, Kink, Model};
use std::fmt;

/// What a theory value is (the column `theory_kind` of summary.parquet).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TheoryKind {
    /// `exact`: the exact value of the linear model in continuous time.
    Exact,
    /// `scheme`: the exact value of the linear model under the paper's scheme at the run's δt
    /// (what a simulation at that δt must match up to Monte-Carlo error).
    Scheme,
    /// `linearised`: the value of the linearisation at the uniform flow of a nonlinear model
    /// (continuous time or scheme alike): a small-noise approximation, not an exact value.
    Linearised,
}

impl TheoryKind {
    /// The name written to `theory_kind`: `exact`, `scheme` or `linearised`.
    pub fn name(&self) -> &'static str {
        match self {
            TheoryKind::Exact => "exact",
            TheoryKind::Scheme => "scheme",
            TheoryKind::Linearised => "linearised",
        }
    }
}

impl fmt::Display for TheoryKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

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

    /// The kind of a value of the scheme at δt: `scheme` for a linear model, else `linearised`.
    pub fn scheme(&self) -> TheoryKind {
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
    use phcf_core::{Potential, SpeedFunction};

    #[test]
    fn a_linear_model_is_its_own_exact_linearisation() {
        let c = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
        let m = Model::new(20, 141.0, 0.5, 1.0, 1.0, c).unwrap();
        let l = Linearisation::of(&m).unwrap();
        assert_eq!(*l.model(), m);
        assert_eq!((l.continuous(), l.scheme()), (TheoryKind::Exact, TheoryKind::Scheme));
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
        assert_eq!(l.scheme(), TheoryKind::Linearised);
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
}
