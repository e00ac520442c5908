//! The linearisation of a mixed ring at its uniform-speed equilibrium (see the module).

use crate::TheoryKind;
use nalgebra::{DMatrix, DVector};
use phcf_core::{Control, Equilibrium, Fleet, Kink, Model, ParamError, Potential};
use std::fmt;

/// Why a mixed ring has no theory: no equilibrium, or a speed function with a kink at a
/// vehicle's equilibrium gap.
#[derive(Debug, Clone, PartialEq)]
pub enum MixedError {
    /// The fleet has no uniform-speed equilibrium (core's message).
    Equilibrium(ParamError),
    /// V has no derivative at the equilibrium gap of vehicle `vehicle` (1-based).
    Kink {
        /// The vehicle, 1-based.
        vehicle: usize,
        /// Its gap.
        gap: f64,
    },
}

impl fmt::Display for MixedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MixedError::Equilibrium(e) => e.fmt(f),
            MixedError::Kink { vehicle, gap } => write!(
                f,
                "V of vehicle {vehicle} is not differentiable at its equilibrium gap {gap}: no \
                 linearisation, no theory"
            ),
        }
    }
}

impl std::error::Error for MixedError {}

/// A mixed ring linearised at its equilibrium z* = (h, v*): the drift B of the deviations, the
/// noise intensities σ_n², and what the observables need.
#[derive(Debug, Clone)]
pub struct Ring {
    pub(crate) n: usize,
    pub(crate) length: f64,
    pub(crate) beta: f64,
    pub(crate) equilibrium: Equilibrium,
    /// U''(h_n).
    pub(crate) curvature: Vec<f64>,
    /// γ_n.
    pub(crate) gamma: Vec<f64>,
    /// γ_n u_n'(h_n) + U''(h_n), the coefficient of δΔq_n in row p_n.
    pub(crate) own: Vec<f64>,
    pub(crate) sigma2: Vec<f64>,
    pub(crate) exact: bool,
    pub(crate) classes: Vec<usize>,
    pub(crate) names: Vec<String>,
}

/// u_n'(h) of a control, or its kink.
fn slope(control: &Control, h: f64) -> Result<f64, Kink> {
    match *control {
        Control::None | Control::OpenLoop { .. } => Ok(0.0),
        Control::ClosedLoop { time_gap, .. } => Ok(1.0 / time_gap),
        Control::Feedback { function, .. } => function.derivative(h),
    }
}

impl Ring {
    /// The linearisation of `fleet` on the ring of `model` (N, L, α, β, U) at its equilibrium;
    /// `speed` is the speed of a fleet without any control (see [`Equilibrium::of`]).
    ///
    /// # Errors
    /// No equilibrium, or a kink of some V at its vehicle's equilibrium gap.
    pub fn of(model: &Model, fleet: &Fleet, speed: Option<f64>) -> Result<Self, MixedError> {
        let equilibrium = Equilibrium::of(model, fleet, speed).map_err(MixedError::Equilibrium)?;
        let a2 = model.alpha() * model.alpha();
        let u = model.potential();
        let h = equilibrium.gaps();
        let curvature: Vec<f64> = h.iter().map(|&g| u.second_derivative(a2, g)).collect();
        let mut own = Vec::with_capacity(h.len());
        for (i, v) in fleet.vehicles().iter().enumerate() {
            let s = slope(&v.control, h[i])
                .map_err(|k| MixedError::Kink { vehicle: i + 1, gap: k.gap })?;
            own.push(v.control.gamma() * s + curvature[i]);
        }
        let linear_control = |c: &Control| !matches!(c, Control::Feedback { .. });
        Ok(Ring {
            n: model.vehicles(),
            length: model.length(),
            beta: model.beta(),
            curvature,
            gamma: fleet.vehicles().iter().map(|v| v.control.gamma()).collect(),
            own,
            sigma2: fleet.vehicles().iter().map(|v| v.sigma * v.sigma).collect(),
            exact: u == Potential::Quadratic
                && fleet.vehicles().iter().all(|v| linear_control(&v.control)),
            classes: fleet.vehicles().iter().map(|v| v.class).collect(),
            names: fleet.classes().to_vec(),
            equilibrium,
        })
    }

    /// N.
    pub fn vehicles(&self) -> usize {
        self.n
    }

    /// The equilibrium z* the ring is linearised at.
    pub fn equilibrium(&self) -> &Equilibrium {
        &self.equilibrium
    }

    /// Whether the model is linear (quadratic U, every control linear), so that the theory is
    /// exact rather than linearised.
    pub fn is_exact(&self) -> bool {
        self.exact
    }

    /// The kind of a continuous-time value: `exact` or `linearised`.
    pub fn continuous(&self) -> TheoryKind {
        if self.exact { TheoryKind::Exact } else { TheoryKind::Linearised }
    }

    /// The kind of a value of the paper's scheme at δt: `scheme` or `linearised`.
    pub fn scheme(&self) -> TheoryKind {
        if self.exact { TheoryKind::Scheme } else { TheoryKind::Linearised }
    }

    /// Whether some vehicle has a control (γ_n > 0): the mean speed then converges.
    pub fn controlled(&self) -> bool {
        self.gamma.iter().any(|&g| g > 0.0)
    }

    /// The class names.
    pub fn class_names(&self) -> &[String] {
        &self.names
    }

    /// The class of every vehicle, in ring order.
    pub fn classes(&self) -> &[usize] {
        &self.classes
    }

    /// B, the 2N×2N drift of the deviations δz = (δΔq, δp) (see the module).
    pub fn drift(&self) -> DMatrix<f64> {
        let n = self.n;
        let mut b = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            let (next, prev) = ((i + 1) % n, (i + n - 1) % n);
            b[(i, n + next)] += 1.0;
            b[(i, n + i)] -= 1.0;
            b[(n + i, i)] += self.own[i];
            b[(n + i, prev)] -= self.curvature[prev];
            b[(n + i, n + i)] -= self.gamma[i] + 2.0 * self.beta;
            b[(n + i, n + next)] += self.beta;
            b[(n + i, n + prev)] += self.beta;
        }
        b
    }

    /// ΣΣᵀ = diag(0, σ_n²).
    pub fn noise(&self) -> DMatrix<f64> {
        let n = self.n;
        DMatrix::from_fn(
            2 * n,
            2 * n,
            |r, c| if r == c && r >= n { self.sigma2[r - n] } else { 0.0 },
        )
    }

    /// z* = (h, v* 1).
    pub fn rest(&self) -> DVector<f64> {
        let (h, v) = (self.equilibrium.gaps(), self.equilibrium.speed());
        DVector::from_fn(2 * self.n, |i, _| if i < self.n { h[i] } else { v })
    }

    /// The paper's scheme at δt on the deviations, δz⁺ = M δz + G ξ: p⁺ = p + δt (B_pq Δq +
    /// B_pp p) + σ_n √δt ξ_n, then Δq⁺ = Δq + δt A p⁺ ((A p)_n = p_{n+1} − p_n); returns
    /// (M, G Gᵀ).
    pub fn euler_maruyama(&self, dt: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.n;
        let b = self.drift();
        let a = b.view((0, n), (n, n)).into_owned();
        let id = DMatrix::<f64>::identity(n, n);
        let p_from_q = b.view((n, 0), (n, n)) * dt;
        let p_from_p = &id + b.view((n, n), (n, n)) * dt;
        let mut m = DMatrix::zeros(2 * n, 2 * n);
        m.view_mut((0, 0), (n, n)).copy_from(&(&id + &a * &p_from_q * dt));
        m.view_mut((0, n), (n, n)).copy_from(&(&a * &p_from_p * dt));
        m.view_mut((n, 0), (n, n)).copy_from(&p_from_q);
        m.view_mut((n, n), (n, n)).copy_from(&p_from_p);
        let mut g = DMatrix::zeros(2 * n, n);
        for c in 0..n {
            let s = (self.sigma2[c] * dt).sqrt();
            for r in 0..n {
                g[(r, c)] = a[(r, c)] * dt * s;
            }
            g[(n + c, c)] = s;
        }
        let q = &g * g.transpose();
        (m, q)
    }
}
