//! The drift of Eq. (ModMicro) and the paper's scheme (seed, section 4): explicit
//! Euler–Maruyama for the speeds, then the positions with the new speeds.

use crate::params::{Drift, Model};
use crate::simd::Real;
use crate::state::State;

/// One step of the seed's scheme for a model and a step δt:
///
/// p⁺_n = p_n + a_n(Δq, p) δt + σ √δt ξ_n,  q⁺_n = q_n + δt p⁺_n  (so Δq⁺_n = Δq_n + δt (p⁺_{n+1} − p⁺_n)),
///
/// with the drift of Eq. (ModMicro) for U(x) = (αx)²/2,
/// a_n = γ (u_n − p_n) + β (Δp_n − Δp_{n−1}) + α² (Δq_n − Δq_{n−1}),
/// written as a_n = c0 + c_gap Δq_n − γ p_n + β (p_{n+1} − 2p_n + p_{n−1}) + α² (Δq_n − Δq_{n−1})
/// (see [`Drift`]), one branch-free formula for the three controls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scheme {
    d: Drift,
    dt: f64,
    noise: f64,
}

impl Scheme {
    /// The scheme of `model` with step `dt` (validated by [`crate::TimeGrid`]).
    pub fn new(model: &Model, dt: f64) -> Self {
        Scheme { d: model.drift(), dt, noise: model.sigma() * dt.sqrt() }
    }

    /// δt.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// σ √δt, the standard deviation of the speed increment from the noise.
    pub fn noise(&self) -> f64 {
        self.noise
    }

    /// Advances `state` by one step with the standard normals `xi` (one per vehicle).
    ///
    /// # Panics
    /// If `xi` does not have one normal per vehicle.
    #[inline]
    pub fn step(&self, state: &mut State, xi: &[f64]) {
        let lead = step_ring(self, &mut state.gaps, &mut state.speeds, xi);
        state.lead += lead;
    }
}

/// The coefficients of the scheme as values of `V` (scalars, or vectors of lanes).
#[derive(Clone, Copy)]
pub(crate) struct Coefs<V> {
    c0: V,
    c_gap: V,
    gamma: V,
    beta: V,
    alpha2: V,
    two: V,
    /// δt.
    pub(crate) dt: V,
    noise: V,
}

impl<V: Real> Coefs<V> {
    #[inline(always)]
    pub(crate) fn of(s: &Scheme) -> Self {
        let Drift { c0, c_gap, gamma, beta, alpha2 } = s.d;
        Coefs {
            c0: V::splat(c0),
            c_gap: V::splat(c_gap),
            gamma: V::splat(gamma),
            beta: V::splat(beta),
            alpha2: V::splat(alpha2),
            two: V::splat(2.0),
            dt: V::splat(s.dt),
            noise: V::splat(s.noise),
        }
    }

    /// The new speed p⁺ = p + δt a + σ√δt ξ of a vehicle with gap g = Δq_n, the gap behind
    /// g_prev = Δq_{n−1}, the speeds p_{n−1}, p_n, p_{n+1} and the normal ξ, with
    /// a = c0 + c_gap g − γ p + β (p_{n+1} − 2 p + p_{n−1}) + α² (g − g_prev):
    /// one expression, in one order of operations, for every kernel, so that they round alike.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn speed(&self, g: V, g_prev: V, p_prev: V, p: V, p_next: V, xi: V) -> V {
        let a = self.c0 + self.c_gap * g - self.gamma * p
            + self.beta * (p_next - self.two * p + p_prev)
            + self.alpha2 * (g - g_prev);
        p + self.dt * a + self.noise * xi
    }

    /// The new gap Δq⁺_n = Δq_n + δt (p⁺_{n+1} − p⁺_n).
    #[inline(always)]
    pub(crate) fn gap(&self, g: V, p_new: V, p_next_new: V) -> V {
        g + self.dt * (p_next_new - p_new)
    }
}

/// The kernel over one ring; returns δt p⁺_1, the displacement of vehicle 1.
///
/// The speeds first, from the old state, then the gaps from the new speeds. The ring
/// boundary is peeled off (vehicle 1 reads p_N and Δq_N, vehicle N reads p_1, gap N reads
/// p⁺_1), so the interior loops have no branch and no modular index.
#[inline]
fn step_ring(s: &Scheme, gaps: &mut [f64], speeds: &mut [f64], xi: &[f64]) -> f64 {
    let n = speeds.len();
    assert!(n >= 2 && gaps.len() == n && xi.len() == n);
    let k = Coefs::<f64>::of(s);
    let p_first = speeds[0];
    let mut p_prev = speeds[n - 1];
    let mut g_prev = gaps[n - 1];
    for i in 0..n - 1 {
        let (p, g) = (speeds[i], gaps[i]);
        speeds[i] = k.speed(g, g_prev, p_prev, p, speeds[i + 1], xi[i]);
        (p_prev, g_prev) = (p, g);
    }
    speeds[n - 1] = k.speed(gaps[n - 1], g_prev, p_prev, speeds[n - 1], p_first, xi[n - 1]);
    for i in 0..n - 1 {
        gaps[i] = k.gap(gaps[i], speeds[i], speeds[i + 1]);
    }
    gaps[n - 1] = k.gap(gaps[n - 1], speeds[n - 1], speeds[0]);
    k.dt * speeds[0]
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // the reference indexes as the seed's formulas do
mod tests {
    use super::*;
    use crate::params::Control;
    use crate::stream::ReplicaStream;

    /// The slow, obviously correct reference: positions on the real line, gaps with modular
    /// indices and the +L wrap, the drift of Eq. (ModMicro) term by term.
    struct Reference {
        model: Model,
        q: Vec<f64>,
        p: Vec<f64>,
    }

    impl Reference {
        fn gap(&self, n: usize) -> f64 {
            let big_n = self.q.len();
            if n + 1 < big_n {
                self.q[n + 1] - self.q[n]
            } else {
                self.model.length() + self.q[0] - self.q[n]
            }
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

    fn models() -> Vec<Model> {
        let none = Control::None;
        let open = Control::open_loop(0.3, 1.7).unwrap();
        let closed = Control::closed_loop(0.8, 1.3, 4.0).unwrap();
        [none, open, closed]
            .into_iter()
            .map(|c| Model::new(7, 50.0, 0.7, 0.6, 0.9, c).unwrap())
            .collect()
    }

    #[test]
    fn fast_kernel_matches_the_reference_for_every_control() {
        let dt = 0.01;
        for model in models() {
            let mut fast = State::uniform(&model, None).unwrap();
            let mut slow = Reference {
                model,
                q: (0..7).map(|n| n as f64 * model.mean_gap()).collect(),
                p: fast.speeds().to_vec(),
            };
            let scheme = Scheme::new(&model, dt);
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
                assert!(dq <= 1e-12 * scale, "{}: q_{n} differs by {dq:e}", model.control().kind());
                assert!(dp <= 1e-12 * scale, "{}: p_{n} differs by {dp:e}", model.control().kind());
                let dg = (fast.gaps()[n] - slow.gap(n)).abs();
                assert!(
                    dg <= 1e-12 * scale,
                    "{}: gap {n} differs by {dg:e}",
                    model.control().kind()
                );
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
            let scheme = Scheme::new(&model, 0.001);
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
        let scheme = Scheme::new(&model, dt);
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
        let model =
            Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0).unwrap());
        let model = model.unwrap();
        let mut s = State::uniform(&model, None).unwrap();
        let scheme = Scheme::new(&model, 0.001);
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
        let model = Model::new(20, 141.0, 1.0, 1.0, 1.0, Control::None).unwrap();
        let mut s = State::uniform(&model, Some(0.3)).unwrap();
        let scheme = Scheme::new(&model, 0.001);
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
