//! The uniform-speed equilibrium of a mixed fleet: every vehicle at one speed v*, the gaps
//! h_n constant in time (docs/DESIGN.md, "Mixed fleets"). With Δq_n = h_n and p_n = v* for all
//! n, Eq. (ModMicro) is at rest iff every p-row of the drift vanishes,
//!
//! F_n(h, v*) = γ_n (u_n(h_n) − v*) + U'(h_n) − U'(h_{n−1}) = 0, n = 1, …, N (h_0 = h_N),
//!
//! with Σ_n h_n = L: N + 1 equations in the N + 1 unknowns (h, v*) (the Δq-rows
//! p_{n+1} − p_n vanish at equal speeds). Summing the F_n, the interaction telescopes:
//! v* = Σ γ_n u_n(h_n) / Σ γ_n. A homogeneous fleet (one control for every vehicle) has equal
//! gaps L/N and v* = u(L/N); a fleet without any control has equal gaps and keeps the speed
//! it starts with.
//!
//! The solve is Newton's method from the homogeneous guess (h_n = L/N, v* the γ-weighted mean
//! of u_n(L/N)), with the step halved until every gap stays above the contact distance and the
//! residual decreases. Each Newton system
//!
//! a_n x_n − c_{n−1} x_{n−1} − γ_n y = −F_n,  Σ x_n = L − Σ h_n,
//!
//! a_n = γ_n u_n'(h_n) + U''(h_n), c_n = U''(h_n), is cyclic bidiagonal with a border: x_n is
//! carried around the ring as an affine function of the unknowns s = x_N (the gap behind
//! vehicle 1) and y, which two equations then fix. O(N) per step.

use crate::error::{ErrorKind, ParamError};
use crate::fleet::Fleet;
use crate::functions::Potential;
use crate::params::{Control, Model};

/// The equilibrium gaps and speed of a fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    gaps: Vec<f64>,
    speed: f64,
}

/// The parameter the errors name.
const PARAM: &str = "fleet (the uniform-speed equilibrium)";
/// Newton steps before giving up.
const STEPS: usize = 100;

/// u_n(h) and u_n'(h) of a control (0 for none; a kink's slope from central differences).
fn target(control: &Control, h: f64) -> (f64, f64) {
    match *control {
        Control::None => (0.0, 0.0),
        Control::OpenLoop { speed, .. } => (speed, 0.0),
        Control::ClosedLoop { time_gap, vehicle_length, .. } => {
            ((h - vehicle_length) / time_gap, 1.0 / time_gap)
        }
        Control::Feedback { function, .. } => {
            let slope = function.derivative(h).unwrap_or_else(|_| {
                let e = 1e-7 * h.abs().max(1.0);
                (function.value(h + e) - function.value(h - e)) / (2.0 * e)
            });
            (function.value(h), slope)
        }
    }
}

impl Equilibrium {
    /// The equilibrium of `fleet` on the ring and with the interaction of `model` (N, L, α and
    /// U; the model's own control and σ are not used). `speed` is the speed of a fleet without
    /// any control (its initial speed; 0 if `None`), ignored otherwise.
    ///
    /// # Errors
    /// A fleet of another N than the model, no equilibrium found (Newton does not converge,
    /// or its system is singular: the gaps are then not determined), or an equilibrium gap at
    /// or below the contact distance (d of the log barrier; 0 for the quadratic potential).
    pub fn of(model: &Model, fleet: &Fleet, speed: Option<f64>) -> Result<Self, ParamError> {
        let n = model.vehicles();
        if fleet.len() != n {
            return Err(ParamError::new(
                ErrorKind::OutOfRange,
                "fleet (its number of vehicles)",
                fleet.len(),
                format!("road.vehicles = {n}"),
            ));
        }
        let h = model.mean_gap();
        let v = fleet.vehicles();
        if v.iter().all(|x| x.control == v[0].control) {
            let speed = match v[0].control {
                Control::None => speed.unwrap_or(0.0),
                c => target(&c, h).0,
            };
            return Ok(Equilibrium { gaps: vec![h; n], speed });
        }
        let contact = match model.potential() {
            Potential::LogBarrier { contact, .. } => contact,
            Potential::Quadratic => 0.0,
        };
        let mut e = Equilibrium { gaps: vec![h; n], speed: 0.0 };
        let gsum: f64 = v.iter().map(|x| x.control.gamma()).sum();
        e.speed = v.iter().map(|x| x.control.gamma() * target(&x.control, h).0).sum::<f64>() / gsum;
        let scale = model.length() + e.speed.abs();
        let mut norm = e.residual_norm(model, fleet);
        for _ in 0..STEPS {
            let (dh, dv) = e.newton_step(model, fleet).ok_or_else(|| {
                ParamError::new(
                    ErrorKind::OutOfRange,
                    PARAM,
                    "not determined (a singular Newton system)",
                    "a fleet whose gaps the control and the potential fix (U'' > 0 or V' > 0)",
                )
            })?;
            let size = dh.iter().fold(dv.abs(), |m, x| m.max(x.abs()));
            let mut lambda = 1.0;
            let mut accepted = None;
            for _ in 0..40 {
                let trial = Equilibrium {
                    gaps: e.gaps.iter().zip(&dh).map(|(g, d)| g + lambda * d).collect(),
                    speed: e.speed + lambda * dv,
                };
                if trial.gaps.iter().all(|&g| g > contact) {
                    let r = trial.residual_norm(model, fleet);
                    if r.is_finite() && (r < norm || r <= 1e-14 * scale) {
                        accepted = Some((trial, r));
                        break;
                    }
                }
                lambda *= 0.5;
            }
            let Some((trial, r)) = accepted else { break };
            (e, norm) = (trial, r);
            if size <= 1e-13 * scale {
                return e.checked(contact);
            }
        }
        if norm <= 1e-10 * scale {
            return e.checked(contact);
        }
        Err(ParamError::new(
            ErrorKind::OutOfRange,
            PARAM,
            format!("none found (Newton from equal gaps, residual {norm:.3e})"),
            format!("a fleet with an equilibrium whose gaps are all > {contact}"),
        ))
    }

    /// The gaps h_n, in ring order (h_n = Δq_n = q_{n+1} − q_n).
    pub fn gaps(&self) -> &[f64] {
        &self.gaps
    }

    /// v*, the speed of every vehicle.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    fn checked(self, contact: f64) -> Result<Self, ParamError> {
        match self
            .gaps
            .iter()
            .enumerate()
            .find(|(_, g)| g.partial_cmp(&&contact) != Some(std::cmp::Ordering::Greater))
        {
            Some((i, g)) => Err(ParamError::new(
                ErrorKind::OutOfRange,
                PARAM,
                format!("a gap of {g} behind vehicle {}", i + 1),
                format!("every gap > {contact} (the contact distance)"),
            )),
            None => Ok(self),
        }
    }

    /// F_n of every vehicle, then Σ h_n − L.
    fn residuals(&self, model: &Model, fleet: &Fleet) -> Vec<f64> {
        let a2 = model.alpha() * model.alpha();
        let u = model.potential();
        let n = self.gaps.len();
        let mut r: Vec<f64> = (0..n)
            .map(|i| {
                let (h, h_prev) = (self.gaps[i], self.gaps[(i + n - 1) % n]);
                let c = &fleet.vehicles()[i].control;
                c.gamma() * (target(c, h).0 - self.speed) + u.derivative(a2, h)
                    - u.derivative(a2, h_prev)
            })
            .collect();
        r.push(self.gaps.iter().sum::<f64>() - model.length());
        r
    }

    fn residual_norm(&self, model: &Model, fleet: &Fleet) -> f64 {
        self.residuals(model, fleet).iter().fold(0.0, |m: f64, x| m.max(x.abs()))
    }

    /// The Newton step (x, y) of the module's bordered cyclic system, or `None` if singular.
    fn newton_step(&self, model: &Model, fleet: &Fleet) -> Option<(Vec<f64>, f64)> {
        let a2 = model.alpha() * model.alpha();
        let u = model.potential();
        let n = self.gaps.len();
        let r = self.residuals(model, fleet);
        let c: Vec<f64> = self.gaps.iter().map(|&h| u.second_derivative(a2, h)).collect();
        // x_i = k0 + ks s + ky y, from x_{i−1} (x_{−1} = s).
        let (mut prev, mut coef) = ([0.0, 1.0, 0.0], Vec::with_capacity(n));
        for i in 0..n {
            let ctl = &fleet.vehicles()[i].control;
            let g = ctl.gamma();
            let a = g * target(ctl, self.gaps[i]).1 + c[i];
            if a == 0.0 || !a.is_finite() {
                return None;
            }
            let cp = c[(i + n - 1) % n];
            let x = [(-r[i] + cp * prev[0]) / a, cp * prev[1] / a, (g + cp * prev[2]) / a];
            coef.push(x);
            prev = x;
        }
        // x_{N−1} = s and Σ x_i = −(Σh − L).
        let last = coef[n - 1];
        let sum = coef.iter().fold([0.0; 3], |m, x| [m[0] + x[0], m[1] + x[1], m[2] + x[2]]);
        let (m11, m12, b1) = (last[1] - 1.0, last[2], -last[0]);
        let (m21, m22, b2) = (sum[1], sum[2], -r[n] - sum[0]);
        let det = m11 * m22 - m12 * m21;
        let tiny = 1e-14 * (m11.abs() + m12.abs()) * (m21.abs() + m22.abs());
        if det.abs().partial_cmp(&tiny) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let s = (b1 * m22 - m12 * b2) / det;
        let y = (m11 * b2 - m21 * b1) / det;
        Some((coef.iter().map(|x| x[0] + x[1] * s + x[2] * y).collect(), y))
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // the closed forms index as the module's formulas do
mod tests {
    use super::*;
    use crate::fleet::Vehicle;
    use crate::functions::SpeedFunction;

    fn fleet(controls: &[Control]) -> Fleet {
        let vehicles = controls
            .iter()
            .enumerate()
            .map(|(i, &control)| Vehicle { class: i % 2, control, sigma: 0.5 })
            .collect();
        Fleet::new(vec!["a".into(), "b".into()], vehicles).unwrap()
    }

    fn model(n: usize, length: f64, alpha: f64) -> Model {
        Model::new(n, length, alpha, 0.7, 0.5, Control::None).unwrap()
    }

    /// α = 0: F_n = γ_n ((h_n − ℓ_n)/T_n − v*) = 0 gives h_n = ℓ_n + T_n v*, and Σ h_n = L
    /// v* = (L − Σ ℓ_n)/Σ T_n, in closed form, for two linear classes in any order.
    #[test]
    fn two_linear_classes_without_interaction() {
        let a = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
        let b = Control::closed_loop(2.5, 1.6, 4.0).unwrap();
        let order = [a, a, b, a, b, b, a, a, b, a];
        let (l, t): (Vec<f64>, Vec<f64>) = order
            .iter()
            .map(|c| match *c {
                Control::ClosedLoop { time_gap, vehicle_length, .. } => (vehicle_length, time_gap),
                _ => unreachable!(),
            })
            .unzip();
        let m = model(10, 120.0, 0.0);
        let e = Equilibrium::of(&m, &fleet(&order), None).unwrap();
        let v = (120.0 - l.iter().sum::<f64>()) / t.iter().sum::<f64>();
        assert!((e.speed() - v).abs() < 1e-12, "{} vs {v}", e.speed());
        for i in 0..10 {
            assert!((e.gaps()[i] - (l[i] + t[i] * v)).abs() < 1e-12, "gap {i}");
        }
    }

    /// Open loops with U = (αx)²/2: v* = Σγ_n x_n/Σγ_n, and α²(h_n − h_{n−1}) = −γ_n(x_n − v*)
    /// fixes the gaps up to a constant, which Σh = L fixes: closed form by cumulative sums.
    #[test]
    fn open_loops_with_quadratic_interaction() {
        let a = Control::open_loop(0.5, 2.0).unwrap();
        let b = Control::open_loop(1.5, 3.0).unwrap();
        let order = [a, b, b, a, a, b, a];
        let m = model(7, 70.0, 0.8);
        let e = Equilibrium::of(&m, &fleet(&order), None).unwrap();
        let (g, x): (Vec<f64>, Vec<f64>) = order
            .iter()
            .map(|c| {
                (c.gamma(), if let Control::OpenLoop { speed, .. } = *c { speed } else { 0.0 })
            })
            .unzip();
        let v = g.iter().zip(&x).map(|(g, x)| g * x).sum::<f64>() / g.iter().sum::<f64>();
        assert!((e.speed() - v).abs() < 1e-13);
        // h_n = h_0 + Σ_{k=1}^{n} −γ_k (x_k − v)/α², with h_0 from Σ h = L.
        let mut offsets = vec![0.0];
        for k in 1..7 {
            offsets.push(offsets[k - 1] - g[k] * (x[k] - v) / 0.64);
        }
        let h0 = (70.0 - offsets.iter().sum::<f64>()) / 7.0;
        for i in 0..7 {
            assert!((e.gaps()[i] - (h0 + offsets[i])).abs() < 1e-12, "gap {i}");
        }
    }

    /// Two linear closed-loop classes with α > 0 and the log barrier / Bando humans: the
    /// residual vanishes at the solution, Σ h = L, and v* is the γ-weighted mean of u_n(h_n).
    #[test]
    fn nonlinear_fleets_solve_their_equations() {
        let human = Control::feedback(0.6, SpeedFunction::bando(2.0, 6.0, 1.5).unwrap()).unwrap();
        let acc = Control::closed_loop(1.5, 1.2, 4.0).unwrap();
        let order = [human, human, acc, human, human, human, acc, human];
        for u in [Potential::Quadratic, Potential::log_barrier(0.4, 2.0).unwrap()] {
            let m = model(8, 60.0, 0.5).with_potential(u).unwrap();
            let f = fleet(&order);
            let e = Equilibrium::of(&m, &f, None).unwrap();
            assert!(e.residual_norm(&m, &f) < 1e-12, "{u:?}");
            let w: f64 = order.iter().map(|c| c.gamma()).sum();
            let mean =
                order.iter().zip(e.gaps()).map(|(c, &h)| c.gamma() * target(c, h).0).sum::<f64>();
            assert!((mean / w - e.speed()).abs() < 1e-12);
            assert!(e.gaps().iter().any(|&g| (g - 7.5).abs() > 1e-3), "the gaps differ");
        }
    }

    #[test]
    fn homogeneous_and_uncontrolled_fleets() {
        let m = crate::fixtures::fig3();
        let e = Equilibrium::of(&m, &Fleet::homogeneous(&m, "all"), None).unwrap();
        assert_eq!(e.gaps(), vec![m.mean_gap(); 20]);
        assert_eq!(e.speed(), m.uniform_speed());
        let none = fleet(&[Control::None; 6]);
        let e = Equilibrium::of(&model(6, 30.0, 1.0), &none, Some(1.5)).unwrap();
        assert_eq!((e.gaps(), e.speed()), (&[5.0; 6][..], 1.5));
    }

    /// α = 0 and linear classes whose equilibrium has a gap ≤ 0 (a long ℓ in a short ring),
    /// and open loops without interaction (no gap is fixed): refused, naming the fleet.
    #[test]
    fn refuses_fleets_without_an_equilibrium() {
        let a = Control::closed_loop(1.0, 1.0, 0.0).unwrap();
        let b = Control::closed_loop(1.0, 10.0, 9.0).unwrap();
        let e = Equilibrium::of(&model(4, 16.0, 0.0), &fleet(&[b, a, b, a]), None);
        let e = e.unwrap_err();
        assert_eq!(e.key(), "fleet");
        assert!(e.to_string().contains("the uniform-speed equilibrium"), "{e}");
        let open = [Control::open_loop(1.0, 1.0).unwrap(), Control::open_loop(1.0, 2.0).unwrap()];
        let e = Equilibrium::of(
            &model(4, 20.0, 0.0),
            &fleet(&[open[0], open[1], open[0], open[1]]),
            None,
        );
        assert!(e.unwrap_err().to_string().contains("not determined"));
    }
}
