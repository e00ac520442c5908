//! The drift of Eq. (ModMicro) and the paper's scheme (seed, section 4): explicit
//! Euler–Maruyama for the speeds, then the positions with the new speeds.

use std::sync::Arc;

use crate::fleet::Fleet;
use crate::functions::{Potential, SpeedFunction};
use crate::params::{Control, Drift, Model};
use crate::per_vehicle::PerVehicle;
use crate::simd::Real;
use crate::state::State;
use crate::tanh::tanh_f64;
use crate::terms::{Interaction, Steering, with_potential, with_steering, with_terms};

/// One step of the seed's scheme for a model and a step δt:
///
/// p⁺_n = p_n + a_n(Δq, p) δt + σ √δt ξ_n,  q⁺_n = q_n + δt p⁺_n  (so Δq⁺_n = Δq_n + δt (p⁺_{n+1} − p⁺_n)),
///
/// with the drift of Eq. (ModMicro),
/// a_n = γ (u_n − p_n) + β (Δp_n − Δp_{n−1}) + U'(Δq_n) − U'(Δq_{n−1}).
///
/// For the paper's linear model (U(x) = (αx)²/2, u affine in Δq_n) it is written
/// a_n = c0 + c_gap Δq_n − γ p_n + β (p_{n+1} − 2p_n + p_{n−1}) + α² (Δq_n − Δq_{n−1})
/// (see [`Drift`]), one branch-free formula for the three controls. For the general class
/// the control term is γ (V(Δq_n) − p_n) with bando's or the saturated V, and the log
/// barrier's U'(x) = α²x − κ/(x − d) is evaluated once per gap and carried to the next
/// vehicle. The model class is chosen once per call, never per vehicle.
///
/// A mixed fleet ([`EulerMaruyama::with_fleet`]) has γ_n, the control's coefficients and
/// σ_n √δt per vehicle (crates/core/src/per_vehicle.rs): the ring in runs of one control
/// kind, each run's kernel chosen once per step.
#[derive(Debug, Clone, PartialEq)]
pub struct EulerMaruyama {
    d: Drift,
    dt: f64,
    noise: f64,
    kinds: (PotentialKind, ControlKind),
    law: Law,
    fleet: Option<Arc<PerVehicle>>,
}

/// The potential of a scheme, as the kernels know it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PotentialKind {
    /// U(x) = (αx)²/2.
    Quadratic,
    /// U(x) = (αx)²/2 − κ ln(x − d).
    Barrier,
}

/// The control of a scheme, as the kernels know it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ControlKind {
    /// None, open loop or the linear closed loop (the affine part of [`Drift`]).
    Affine,
    /// γ (V(Δq_n) − p_n), bando's V.
    Bando,
    /// γ (V(Δq_n) − p_n), the saturated V.
    Saturated,
    /// γ (V(Δq_n) − p_n), Helbing & Tilch's V1 + V2 tanh(C1 (h − l_c) − C2).
    Tanh,
    /// γ (V(Δq_n) − p_n), Orosz et al.'s cosine V.
    Cosine,
    /// A mixed fleet: the control of each vehicle from [`PerVehicle`] (by runs of the kinds
    /// above).
    Mixed,
}

/// The parameters of the nonlinear terms (0 where the model has none).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Law {
    barrier: f64,
    contact: f64,
    half_max_speed: f64,
    critical_gap: f64,
    inv_width: f64,
    bando_offset: f64,
    vehicle_length: f64,
    inv_time_gap: f64,
    max_speed: f64,
    v1: f64,
    v2: f64,
    c1: f64,
    tanh_shift: f64,
    stop_gap: f64,
    pi_over_span: f64,
}

impl Law {
    /// The potential's parameters of `self` alone (a vehicle's steering is its own).
    pub(crate) fn potential_only(&self) -> Law {
        Law { barrier: self.barrier, contact: self.contact, ..Law::default() }
    }
}

/// The kernel's kind of `control` and its function's parameters, into `law`.
pub(crate) fn steering(control: Control, law: &mut Law) -> ControlKind {
    match control {
        Control::None | Control::OpenLoop { .. } | Control::ClosedLoop { .. } => {
            ControlKind::Affine
        }
        Control::Feedback { function, .. } => match function {
            SpeedFunction::Bando { max_speed, critical_gap, width } => {
                law.half_max_speed = 0.5 * max_speed;
                law.critical_gap = critical_gap;
                law.inv_width = 1.0 / width;
                law.bando_offset = tanh_f64(critical_gap * law.inv_width);
                ControlKind::Bando
            }
            SpeedFunction::Saturated { time_gap, vehicle_length, max_speed } => {
                law.vehicle_length = vehicle_length;
                law.inv_time_gap = 1.0 / time_gap;
                law.max_speed = max_speed;
                ControlKind::Saturated
            }
            SpeedFunction::Tanh { v1, v2, c1, c2, l_c } => {
                (law.v1, law.v2, law.c1) = (v1, v2, c1);
                // C1 (h − l_c) − C2 = C1 h − (C1 l_c + C2): one product and one difference.
                law.tanh_shift = c1 * l_c + c2;
                ControlKind::Tanh
            }
            SpeedFunction::Cosine { max_speed, h_st, h_go } => {
                law.half_max_speed = 0.5 * max_speed;
                law.stop_gap = h_st;
                law.pi_over_span = std::f64::consts::PI / (h_go - h_st);
                ControlKind::Cosine
            }
        },
    }
}

impl EulerMaruyama {
    /// The scheme of `model` with step `dt` (validated by [`crate::TimeGrid`]).
    pub fn new(model: &Model, dt: f64) -> Self {
        let mut law = Law::default();
        let potential = match model.potential() {
            Potential::Quadratic => PotentialKind::Quadratic,
            Potential::LogBarrier { barrier, contact } => {
                (law.barrier, law.contact) = (barrier, contact);
                PotentialKind::Barrier
            }
        };
        let control = steering(model.control(), &mut law);
        EulerMaruyama {
            d: model.drift(),
            dt,
            noise: model.sigma() * dt.sqrt(),
            kinds: (potential, control),
            law,
            fleet: None,
        }
    }

    /// The same scheme for the mixed fleet `fleet` (of the model's N vehicles): γ_n, u_n and
    /// σ_n per vehicle, the potential, α and β the model's. A homogeneous fleet gives the bits
    /// of the scheme of its model.
    ///
    /// # Panics
    /// If `fleet` does not have the model's N vehicles.
    #[must_use]
    pub fn with_fleet(mut self, fleet: &Fleet) -> Self {
        self.fleet = Some(Arc::new(PerVehicle::new(fleet, &self.d, &self.law, self.dt)));
        self.kinds.1 = ControlKind::Mixed;
        self
    }

    /// The per-vehicle coefficients of a mixed fleet, if any.
    pub(crate) fn fleet(&self) -> Option<&PerVehicle> {
        self.fleet.as_deref()
    }

    /// δt.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// σ √δt, the standard deviation of the speed increment from the noise.
    pub fn noise(&self) -> f64 {
        self.noise
    }

    /// The model class of the kernels.
    pub(crate) fn kinds(&self) -> (PotentialKind, ControlKind) {
        self.kinds
    }

    /// The contact distance d of the log barrier, or −∞ (no contact) for the quadratic
    /// potential: a gap ≤ d cannot be continued (see [`crate::CollisionWatch`]).
    pub fn contact(&self) -> f64 {
        match self.kinds.0 {
            PotentialKind::Quadratic => f64::NEG_INFINITY,
            PotentialKind::Barrier => self.law.contact,
        }
    }

    /// Advances `state` by one step with the standard normals `xi` (one per vehicle), and
    /// returns the smallest new gap min_n Δq⁺_n (for [`crate::CollisionWatch`]).
    ///
    /// # Panics
    /// If `xi` does not have one normal per vehicle.
    #[inline]
    pub fn step(&self, state: &mut State, xi: &[f64]) -> f64 {
        let (gaps, speeds) = (&mut state.gaps, &mut state.speeds);
        let (lead, min_gap) = match &self.fleet {
            Some(f) => with_potential!(self.kinds.0, step_ring_mixed(self, f, gaps, speeds, xi)),
            None => with_terms!(self.kinds, step_ring(self, gaps, speeds, xi)),
        };
        state.lead += lead;
        min_gap
    }
}

/// The coefficients of the scheme as values of `V` (scalars, or vectors of lanes).
#[derive(Clone, Copy)]
pub(crate) struct Coefs<V> {
    pub(crate) c0: V,
    pub(crate) c_gap: V,
    pub(crate) gamma: V,
    pub(crate) beta: V,
    pub(crate) alpha2: V,
    pub(crate) two: V,
    /// δt.
    pub(crate) dt: V,
    pub(crate) noise: V,
    pub(crate) zero: V,
    pub(crate) barrier: V,
    pub(crate) contact: V,
    pub(crate) half_max_speed: V,
    pub(crate) critical_gap: V,
    pub(crate) inv_width: V,
    pub(crate) bando_offset: V,
    pub(crate) vehicle_length: V,
    pub(crate) inv_time_gap: V,
    pub(crate) max_speed: V,
    pub(crate) v1: V,
    pub(crate) v2: V,
    pub(crate) c1: V,
    pub(crate) tanh_shift: V,
    pub(crate) stop_gap: V,
    pub(crate) pi_over_span: V,
    /// π.
    pub(crate) pi: V,
    /// 1.
    pub(crate) one: V,
    /// +∞, the start of the minimum of the new gaps.
    pub(crate) infinity: V,
}

impl<V: Real> Coefs<V> {
    #[inline(always)]
    pub(crate) fn of(s: &EulerMaruyama) -> Self {
        Self::of_parts(&s.d, &s.law, s.dt, s.noise)
    }

    /// The coefficients of the drift `d`, the nonlinear terms `l`, the step `dt` and the noise
    /// σ √δt `noise`: those of one vehicle of a mixed fleet ([`crate::per_vehicle`]).
    #[inline(always)]
    pub(crate) fn of_parts(d: &Drift, l: &Law, dt: f64, noise: f64) -> Self {
        let Drift { c0, c_gap, gamma, beta, alpha2 } = *d;
        Coefs {
            c0: V::splat(c0),
            c_gap: V::splat(c_gap),
            gamma: V::splat(gamma),
            beta: V::splat(beta),
            alpha2: V::splat(alpha2),
            two: V::splat(2.0),
            dt: V::splat(dt),
            noise: V::splat(noise),
            zero: V::splat(0.0),
            barrier: V::splat(l.barrier),
            contact: V::splat(l.contact),
            half_max_speed: V::splat(l.half_max_speed),
            critical_gap: V::splat(l.critical_gap),
            inv_width: V::splat(l.inv_width),
            bando_offset: V::splat(l.bando_offset),
            vehicle_length: V::splat(l.vehicle_length),
            inv_time_gap: V::splat(l.inv_time_gap),
            max_speed: V::splat(l.max_speed),
            v1: V::splat(l.v1),
            v2: V::splat(l.v2),
            c1: V::splat(l.c1),
            tanh_shift: V::splat(l.tanh_shift),
            stop_gap: V::splat(l.stop_gap),
            pi_over_span: V::splat(l.pi_over_span),
            pi: V::splat(std::f64::consts::PI),
            one: V::splat(1.0),
            infinity: V::splat(f64::INFINITY),
        }
    }

    /// The new speed p⁺ = p + δt a + σ√δt ξ of a vehicle with gap g = Δq_n, the gap behind
    /// g_prev = Δq_{n−1}, their forces f = U'(g), f_prev = U'(g_prev) (from
    /// [`Interaction::force`]), the speeds p_{n−1}, p_n, p_{n+1} and the normal ξ, with
    /// a = C(g, p) + β (p_{n+1} − 2 p + p_{n−1}) + I(g, g_prev) (see [`crate::terms`]):
    /// one expression, in one order of operations, for every kernel, so that they round alike.
    /// For the linear model it is c0 + c_gap g − γ p + β (p_{n+1} − 2 p + p_{n−1}) + α² (g − g_prev).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn speed<I: Interaction, C: Steering>(
        &self,
        (g, g_prev): (V, V),
        (f, f_prev): (V, V),
        p_prev: V,
        p: V,
        p_next: V,
        xi: V,
    ) -> V {
        let a = C::control(self, g, p)
            + self.beta * (p_next - self.two * p + p_prev)
            + I::interaction(self, g, g_prev, f, f_prev);
        p + self.dt * a + self.noise * xi
    }

    /// The minimum of the four running minima of the new gaps (gap i goes into minimum
    /// i mod 4, in every kernel: four independent chains instead of one long dependent one),
    /// in one order for every kernel.
    #[inline(always)]
    pub(crate) fn min4(m: [V; 4]) -> V {
        m[0].min(m[1]).min(m[2].min(m[3]))
    }

    /// The new gap Δq⁺_n = Δq_n + δt (p⁺_{n+1} − p⁺_n).
    #[inline(always)]
    pub(crate) fn gap(&self, g: V, p_new: V, p_next_new: V) -> V {
        g + self.dt * (p_next_new - p_new)
    }
}

/// The kernel over one ring; returns δt p⁺_1, the displacement of vehicle 1, and the smallest
/// new gap.
///
/// The speeds first, from the old state, then the gaps from the new speeds. The ring
/// boundary is peeled off (vehicle 1 reads p_N and Δq_N, vehicle N reads p_1, gap N reads
/// p⁺_1), so the interior loops have no branch and no modular index.
#[inline]
fn step_ring<I: Interaction, C: Steering>(
    s: &EulerMaruyama,
    gaps: &mut [f64],
    speeds: &mut [f64],
    xi: &[f64],
) -> (f64, f64) {
    let n = speeds.len();
    assert!(n >= 2 && gaps.len() == n && xi.len() == n);
    let k = Coefs::<f64>::of(s);
    let p_first = speeds[0];
    let mut p_prev = speeds[n - 1];
    let g_last = gaps[n - 1];
    let f_last = I::force(&k, g_last);
    let (mut g_prev, mut f_prev) = (g_last, f_last);
    for i in 0..n - 1 {
        let (p, g) = (speeds[i], gaps[i]);
        let f = I::force(&k, g);
        speeds[i] = k.speed::<I, C>((g, g_prev), (f, f_prev), p_prev, p, speeds[i + 1], xi[i]);
        (p_prev, g_prev, f_prev) = (p, g, f);
    }
    let last = k.speed::<I, C>(
        (g_last, g_prev),
        (f_last, f_prev),
        p_prev,
        speeds[n - 1],
        p_first,
        xi[n - 1],
    );
    speeds[n - 1] = last;
    gap_pass(&k, gaps, speeds)
}

/// [`step_ring`] for a mixed fleet: the speeds run by run ([`PerVehicle`]'s runs of one
/// control kind C, each vehicle's coefficients from its own row), the gaps as in `step_ring`;
/// the same operations in the same order, vehicle by vehicle.
#[inline]
fn step_ring_mixed<I: Interaction>(
    s: &EulerMaruyama,
    fleet: &PerVehicle,
    gaps: &mut [f64],
    speeds: &mut [f64],
    xi: &[f64],
) -> (f64, f64) {
    let n = speeds.len();
    assert!(n >= 2 && gaps.len() == n && xi.len() == n && fleet.len() == n);
    let k = Coefs::<f64>::of(s);
    let p_first = speeds[0];
    let g_last = gaps[n - 1];
    let f_last = I::force(&k, g_last);
    let mut carry = (speeds[n - 1], g_last, f_last);
    for run in fleet.runs() {
        let (g, p) = (&gaps[..], &mut speeds[..]);
        with_steering!(run.kind, speed_run_scalar::<I>(fleet, run, g, p, xi, &mut carry, p_first));
    }
    gap_pass(&k, gaps, speeds)
}

/// The gaps of a step from its new speeds (gap N reads p⁺_1) and their smallest, in four
/// running minima (gap i into minimum i mod 4); returns δt p⁺_1 and that minimum.
#[inline(always)]
fn gap_pass(k: &Coefs<f64>, gaps: &mut [f64], speeds: &[f64]) -> (f64, f64) {
    let n = speeds.len();
    let mut m = [k.infinity; 4];
    for i in 0..n - 1 {
        gaps[i] = k.gap(gaps[i], speeds[i], speeds[i + 1]);
        m[i % 4] = Real::min(m[i % 4], gaps[i]);
    }
    gaps[n - 1] = k.gap(gaps[n - 1], speeds[n - 1], speeds[0]);
    m[(n - 1) % 4] = Real::min(m[(n - 1) % 4], gaps[n - 1]);
    (k.dt * speeds[0], Coefs::min4(m))
}

/// The new speeds of the vehicles of `run` (one control kind C), from the old state;
/// `carry` is (p_{n−1}, Δq_{n−1}, U'(Δq_{n−1})) of the vehicle behind the run's first and
/// becomes that of its last; the last vehicle of the ring reads `p_first`, the old p_1.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn speed_run_scalar<I: Interaction, C: Steering>(
    fleet: &PerVehicle,
    run: &crate::per_vehicle::Run,
    gaps: &[f64],
    speeds: &mut [f64],
    xi: &[f64],
    carry: &mut (f64, f64, f64),
    p_first: f64,
) {
    let n = speeds.len();
    let (mut p_prev, mut g_prev, mut f_prev) = *carry;
    let inner = run.end.min(n - 1);
    for i in run.start..inner {
        let k = fleet.coefs::<f64>(i);
        let (p, g) = (speeds[i], gaps[i]);
        let f = I::force(&k, g);
        speeds[i] = k.speed::<I, C>((g, g_prev), (f, f_prev), p_prev, p, speeds[i + 1], xi[i]);
        (p_prev, g_prev, f_prev) = (p, g, f);
    }
    if run.end == n {
        let k = fleet.coefs::<f64>(n - 1);
        let (p, g) = (speeds[n - 1], gaps[n - 1]);
        let f = I::force(&k, g);
        speeds[n - 1] = k.speed::<I, C>((g, g_prev), (f, f_prev), p_prev, p, p_first, xi[n - 1]);
        (p_prev, g_prev, f_prev) = (p, g, f);
    }
    *carry = (p_prev, g_prev, f_prev);
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // the reference indexes as the seed's formulas do
pub(crate) mod tests {
    use super::*;
    use crate::params::Control;
    use crate::rng::ReplicaStream;

    /// The slow, obviously correct reference: positions on the real line, gaps with modular
    /// indices and the +L wrap, the drift of Eq. (ModMicro) term by term.
    struct Reference {
        model: Model,
        q: Vec<f64>,
        p: Vec<f64>,
    }

    impl Reference {
        fn gap(&self, n: usize) -> f64 {
            crate::fixtures::line_gap(&self.q, self.model.length(), n)
        }
        fn dp(&self, n: usize) -> f64 {
            self.p[(n + 1) % self.p.len()] - self.p[n]
        }
        fn step(&mut self, dt: f64, xi: &[f64]) {
            let big_n = self.p.len();
            let a2 = self.model.alpha() * self.model.alpha();
            let u_prime = |x: f64| self.model.potential().derivative(a2, x);
            let mut new_p = vec![0.0; big_n];
            for n in 0..big_n {
                let prev = (n + big_n - 1) % big_n;
                let control = match self.model.control() {
                    Control::None => 0.0,
                    Control::OpenLoop { gamma, speed } => gamma * (speed - self.p[n]),
                    Control::ClosedLoop { gamma, time_gap, vehicle_length } => {
                        gamma * ((self.gap(n) - vehicle_length) / time_gap - self.p[n])
                    }
                    Control::Feedback { gamma, function } => {
                        gamma * (function.value(self.gap(n)) - self.p[n])
                    }
                };
                let a = control
                    + self.model.beta() * (self.dp(n) - self.dp(prev))
                    + u_prime(self.gap(n))
                    - u_prime(self.gap(prev));
                new_p[n] = self.p[n] + a * dt + self.model.sigma() * dt.sqrt() * xi[n];
            }
            for n in 0..big_n {
                self.q[n] += dt * new_p[n];
            }
            self.p = new_p;
        }
    }

    /// Every potential × every control (none, open loop, the linear closed loop, bando,
    /// saturated).
    pub(crate) fn models() -> Vec<Model> {
        use crate::functions::{Potential, SpeedFunction};
        let none = Control::None;
        let open = Control::open_loop(0.3, 1.7).unwrap();
        let closed = Control::closed_loop(0.8, 1.3, 4.0).unwrap();
        let bando = Control::feedback(0.8, SpeedFunction::bando(2.0, 7.0, 1.5).unwrap()).unwrap();
        let saturated =
            Control::feedback(0.8, SpeedFunction::saturated(1.3, 4.0, 3.0).unwrap()).unwrap();
        let tanh = SpeedFunction::tanh(1.2, 1.0, 0.5, 0.4, 3.0).unwrap();
        let tanh = Control::feedback(0.8, tanh).unwrap();
        let cosine =
            Control::feedback(0.8, SpeedFunction::cosine(3.0, 3.0, 12.0).unwrap()).unwrap();
        let barrier = Potential::log_barrier(0.5, 2.0).unwrap();
        [Potential::Quadratic, barrier]
            .into_iter()
            .flat_map(|u| {
                [none, open, closed, bando, saturated, tanh, cosine].into_iter().map(move |c| {
                    Model::new(7, 50.0, 0.7, 0.6, 0.9, c).unwrap().with_potential(u).unwrap()
                })
            })
            .collect()
    }

    /// The fast kernel against the reference over 10⁴ steps of δt = 0.01, for every potential
    /// × control: within 1e-12 relative to 1 + max |q_n|. The reference uses std's tanh and
    /// divisions by w and T where the kernel has its own tanh (≤ 4 ulp) and multiplies by 1/w
    /// and 1/T, so each step differs by a few ulp; the models are stable, so the differences
    /// do not grow beyond the rounding of the positions themselves.
    #[test]
    fn fast_kernel_matches_the_reference_for_every_model() {
        let dt = 0.01;
        for model in models() {
            let mut fast = State::uniform(&model, None).unwrap();
            let mut slow = Reference {
                model,
                q: (0..7).map(|n| n as f64 * model.mean_gap()).collect(),
                p: fast.speeds().to_vec(),
            };
            let scheme = EulerMaruyama::new(&model, dt);
            let mut stream = ReplicaStream::new(5, 1);
            let mut xi = vec![0.0; 7];
            let mut positions = Vec::new();
            for _ in 0..10_000 {
                stream.fill_step(&mut xi);
                scheme.step(&mut fast, &xi);
                slow.step(dt, &xi);
            }
            fast.positions_into(&mut positions);
            let scale = 1.0 + slow.q.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            for n in 0..7 {
                let (dq, dp) =
                    ((positions[n] - slow.q[n]).abs(), (fast.speeds()[n] - slow.p[n]).abs());
                let name = (model.potential().name(), model.control().function_name());
                assert!(dq <= 1e-12 * scale, "{name:?}: q_{n} differs by {dq:e}");
                assert!(dp <= 1e-12 * scale, "{name:?}: p_{n} differs by {dp:e}");
                let dg = (fast.gaps()[n] - slow.gap(n)).abs();
                assert!(dg <= 1e-12 * scale, "{name:?}: gap {n} differs by {dg:e}");
            }
        }
    }

    #[test]
    fn uniform_flow_is_an_equilibrium_without_noise() {
        for control in
            [Control::open_loop(0.1, 2.05).unwrap(), Control::closed_loop(1.0, 1.0, 5.0).unwrap()]
        {
            let model = Model::new(20, 141.0, 0.5, 1.0, 0.0, control).unwrap();
            let mut s = State::uniform(&model, None).unwrap();
            let start = s.clone();
            let scheme = EulerMaruyama::new(&model, 0.001);
            let xi = vec![0.0; 20];
            for _ in 0..100_000 {
                scheme.step(&mut s, &xi);
            }
            for n in 0..20 {
                assert!((s.speeds()[n] - start.speeds()[n]).abs() <= 1e-12, "{}", control.kind());
                assert!((s.gaps()[n] - start.gaps()[n]).abs() <= 1e-12, "{}", control.kind());
            }
        }
    }

    #[test]
    fn open_loop_mean_speed_relaxes_geometrically() {
        // Telescoping sums vanish, so p̄_k − x = (1 − γδt)^k (p̄_0 − x) exactly (σ = 0).
        let (gamma, x, dt) = (0.1, 2.05, 0.001);
        let model = Model::new(20, 141.0, 0.5, 1.0, 0.0, Control::open_loop(gamma, x).unwrap());
        let model = model.unwrap();
        let speeds: Vec<f64> = (0..20).map(|n| 2.05 + 0.3 * (n as f64 * 0.7).sin() + 0.5).collect();
        let gaps: Vec<f64> = (0..20).map(|n| 7.05 + 0.2 * (n as f64 * 1.3).cos()).collect();
        let shift = 141.0 - gaps.iter().sum::<f64>();
        let gaps: Vec<f64> = gaps.iter().map(|g| g + shift / 20.0).collect();
        let mut s = State::from_parts(gaps, speeds, 0.0);
        let p0 = s.speeds().iter().sum::<f64>() / 20.0;
        let scheme = EulerMaruyama::new(&model, dt);
        let xi = vec![0.0; 20];
        for k in 1..=20_000 {
            scheme.step(&mut s, &xi);
            if k % 1000 == 0 {
                let pbar = s.speeds().iter().sum::<f64>() / 20.0;
                let want = x + (1.0 - gamma * dt).powi(k) * (p0 - x);
                assert!((pbar - want).abs() <= 1e-12, "step {k}: {pbar} vs {want}");
            }
        }
    }

    #[test]
    fn sum_of_gaps_is_kept_over_a_million_steps() {
        let model = crate::fixtures::fig3();
        let mut s = State::uniform(&model, None).unwrap();
        let scheme = EulerMaruyama::new(&model, 0.001);
        let mut stream = ReplicaStream::new(1, 0);
        let mut xi = vec![0.0; 20];
        for _ in 0..1_000_000 {
            stream.fill_step(&mut xi);
            scheme.step(&mut s, &xi);
        }
        let sum: f64 = s.gaps().iter().sum();
        assert!(((sum - 141.0) / 141.0).abs() <= 1e-9, "Σ gaps = {sum}");
    }

    #[test]
    fn uncontrolled_mean_speed_moves_by_the_mean_noise() {
        // γ = 0: the drift telescopes (seed, 3.1), so p̄⁺ − p̄ = σ√δt mean(ξ) up to rounding.
        let model = crate::fixtures::fig1();
        let mut s = State::uniform(&model, Some(0.3)).unwrap();
        let scheme = EulerMaruyama::new(&model, 0.001);
        let mut stream = ReplicaStream::new(3, 2);
        let mut xi = vec![0.0; 20];
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        for _ in 0..10_000 {
            stream.fill_step(&mut xi);
            let before = mean(s.speeds());
            scheme.step(&mut s, &xi);
            let jump = mean(s.speeds()) - before;
            let want = scheme.noise() * mean(&xi);
            let tol =
                64.0 * f64::EPSILON * (1.0 + s.speeds().iter().fold(0.0f64, |m, p| m.max(p.abs())));
            assert!((jump - want).abs() <= tol, "{jump} vs {want}");
        }
    }
}
