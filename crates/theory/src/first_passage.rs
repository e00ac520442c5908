//! The first passage of the mean speed p̄ over a level x, without simulation: the law that
//! `phcf rare` (adaptive multilevel splitting) is checked against.
//!
//! Summing the speed equation of Eq. (ModMicro) over the ring, the β terms and the potential
//! terms U'(Δq_n) − U'(Δq_{n−1}) telescope (for *any* potential U), so with a control whose
//! mean over the vehicles is affine in p̄ — none, the open loop u_n ≡ x, the paper's linear
//! closed loop V(Δq_n) = (Δq_n − ℓ)/T, whose mean is (L/N − ℓ)/T since Σ Δq_n = L — the mean
//! speed is a process of its own:
//!
//! dp̄ = [c0 + c_gap L/N − γ p̄] dt + (σ/√N) dW  (an Ornstein–Uhlenbeck process; W(t) when γ = 0),
//!
//! and under the paper's scheme (Euler–Maruyama, seed section 4) exactly the Gaussian AR(1)
//!
//! p̄_{k+1} = a p̄_k + b + s Z_k,  a = 1 − γδt,  b = δt (c0 + c_gap L/N),  s = σ √δt / √N,
//!
//! Z_k i.i.d. standard normal ([`Ar1::of_scheme`]). [`Ar1::exceedance`] computes
//! P(max_{1 ≤ k ≤ K} p̄_k > x) of this walk by quadrature of the killed transition density
//! (no Monte Carlo, no AMS); [`reflection`] is the continuous-time value of the uncontrolled
//! case and [`reflection_bgk`] its discrete-monitoring correction.

/// The upper tail Φ̄(z) = P(Z > z) of the standard normal law, accurate in relative terms far
/// into the tail (libm's erfc).
pub fn normal_tail(z: f64) -> f64 {
    0.5 * libm::erfc(z / std::f64::consts::SQRT_2)
}

/// β = −ζ(1/2)/√(2π) = 0.5826…, the shift of Broadie, Glasserman and Kou (Math. Finance 7
/// (1997) 325) that turns a continuously monitored barrier into a discretely monitored one.
pub const BGK_BETA: f64 = 0.582_597_157_939_010_6;

/// P(max_{t ≤ T} (σ_eff W(t)) > d) = 2 Φ̄(d / (σ_eff √T)), d > 0: the reflection principle
/// for the uncontrolled p̄(t) = p̄(0) + (σ/√N) W(t) with d = x − p̄(0), σ_eff = σ/√N.
pub fn reflection(distance: f64, sigma_eff: f64, horizon: f64) -> f64 {
    2.0 * normal_tail(distance / (sigma_eff * horizon.sqrt()))
}

/// The reflection formula monitored at the steps of δt only, by Broadie–Glasserman–Kou's
/// shift of the level: 2 Φ̄((d + β σ_eff √δt) / (σ_eff √T)), with the error o(√δt) of the
/// shift.
pub fn reflection_bgk(distance: f64, sigma_eff: f64, horizon: f64, dt: f64) -> f64 {
    reflection(distance + BGK_BETA * sigma_eff * dt.sqrt(), sigma_eff, horizon)
}

/// The Gaussian AR(1) walk y_{k+1} = a y_k + b + s Z_k (0 < a ≤ 1, s > 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ar1 {
    /// a, the factor of the previous value.
    pub a: f64,
    /// b, the constant.
    pub b: f64,
    /// s > 0, the standard deviation of the innovation.
    pub s: f64,
}

/// The result of [`Ar1::exceedance`]: the probability and the size of its quadrature error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exceedance {
    /// P(max_{1 ≤ k ≤ K} y_k > x), Richardson-extrapolated from the grids h and h/2.
    pub probability: f64,
    /// |P_{h/2} − P_h|/3, the size of the h² term the extrapolation removed: an upper
    /// estimate of its remaining error.
    pub error: f64,
}

/// The grid step of [`Ar1::exceedance`] in units of s (then halved).
const GRID: f64 = 0.2;
/// The kernel is cut where φ < φ(12) ≈ 5·10⁻³² of its peak.
const CUT: f64 = 12.0;

impl Ar1 {
    /// The walk of p̄ under the paper's scheme at step `dt`, where it is one: the affine
    /// controls (none, open loop, the linear closed loop), any potential, σ > 0 and
    /// γδt < 1. None otherwise (a nonlinear speed function: p̄ depends on the gaps).
    pub fn of_scheme(model: &phcf_core::Model, dt: f64) -> Option<Ar1> {
        use phcf_core::Control;
        if matches!(model.control(), Control::Feedback { .. }) || model.sigma() <= 0.0 {
            return None;
        }
        let d = model.drift();
        let a = 1.0 - d.gamma * dt;
        (a > 0.0 && a <= 1.0).then(|| Ar1 {
            a,
            b: dt * (d.c0 + d.c_gap * model.mean_gap()),
            s: model.sigma() * dt.sqrt() / (model.vehicles() as f64).sqrt(),
        })
    }

    /// P(max_{1 ≤ k ≤ steps} y_k > x) from y_0 = `start` ≤ x, by the trapezoidal rule of the
    /// killed density on the grids h = 0.2 s and h/2, Richardson-extrapolated:
    ///
    /// f_1 = φ_s(· − a y_0 − b), f_{k+1}(y) = ∫_{u ≤ x} f_k(u) φ_s(y − a u − b) du (y ≤ x),
    /// P = Σ_k ∫_{u ≤ x} f_k(u) Φ̄((x − a u − b)/s) du + Φ̄((x − a y_0 − b)/s).
    ///
    /// The integrand is smooth on (−∞, x] (the density is cut at x, not smoothed), so the
    /// trapezoid's error is the Euler–Maclaurin h² term of the end point, which the
    /// extrapolation removes; the grid reaches 10 standard deviations below the lowest mean
    /// and the kernel is cut at 12 s. The cost is about 2·K·M·(24/h) multiplications for M
    /// grid points.
    ///
    /// # Panics
    /// If `start` > x, `steps` = 0, or the walk is not 0 < a ≤ 1, s > 0.
    pub fn exceedance(&self, start: f64, x: f64, steps: u64) -> Exceedance {
        assert!(start <= x && steps > 0, "start {start} <= x {x}, steps {steps} > 0");
        assert!(self.a > 0.0 && self.a <= 1.0 && self.s > 0.0, "0 < a <= 1, s > 0: {self:?}");
        let coarse = self.exceedance_on(start, x, steps, GRID);
        let fine = self.exceedance_on(start, x, steps, GRID / 2.0);
        Exceedance { probability: (4.0 * fine - coarse) / 3.0, error: (fine - coarse).abs() / 3.0 }
    }

    /// About how many multiplications [`Self::exceedance`] takes (to decide whether to).
    pub fn exceedance_cost(&self, start: f64, x: f64, steps: u64) -> f64 {
        let (low, _) = self.grid_low(start, x, steps);
        let per_grid = |h: f64| steps as f64 * (-low / h) * (2.0 * CUT / (self.a * h)) * 2.0;
        per_grid(GRID) + per_grid(GRID / 2.0)
    }

    /// The lower end of the standardised grid and c (see [`Self::exceedance_on`]).
    fn grid_low(&self, start: f64, x: f64, steps: u64) -> (f64, f64) {
        let Ar1 { a, b, s } = *self;
        let c = ((a - 1.0) * x + b) / s;
        let u0 = (start - x) / s;
        // The lowest mean over the steps (the mean moves monotonically from u0 to c/(1 − a))
        // and the largest standard deviation (√K for a = 1, else ≤ 1/√(1 − a²)).
        let target = if a < 1.0 { c / (1.0 - a) } else { f64::NEG_INFINITY };
        let k = steps as f64;
        let var = if a < 1.0 { (1.0 - a.powf(2.0 * k)) / (1.0 - a * a) } else { k };
        let drift_low = if a < 1.0 { u0.min(target) } else { u0.min(u0 + k * c) };
        (drift_low - 10.0 * var.sqrt() - CUT, c)
    }

    /// [`Self::exceedance`] on one grid of step `h` (units of s).
    fn exceedance_on(&self, start: f64, x: f64, steps: u64, h: f64) -> f64 {
        let Ar1 { a, s, .. } = *self;
        // Standardised: u = (y − x)/s, u' = a u + c + Z, the level at u = 0.
        let (low, c) = self.grid_low(start, x, steps);
        let u0 = (start - x) / s;
        let m = ((-low) / h).ceil() as usize + 1;
        // Grid u_i = −i h, i = 0..m; trapezoid weights (h/2 at both ends).
        let w = |i: usize| if i == 0 || i + 1 == m { 0.5 * h } else { h };
        let phi0 = 1.0 / (2.0 * std::f64::consts::PI).sqrt();
        let mut f: Vec<f64> =
            (0..m).map(|i| phi0 * (-0.5 * (-(i as f64) * h - a * u0 - c).powi(2)).exp()).collect();
        let mut next = vec![0.0; m];
        let mut total = normal_tail(-(a * u0 + c));
        // The tail Φ̄(−(a u_j + c)) of each grid point, fixed over the steps.
        let tail: Vec<f64> = (0..m).map(|j| normal_tail(-(a * -(j as f64) * h + c))).collect();
        let ah = a * h;
        let q = (-ah * ah).exp();
        for _ in 1..steps {
            total += (0..m).map(|j| w(j) * f[j] * tail[j]).sum::<f64>();
            // next(y_i) = Σ_j w_j f_j φ(y_i − a u_j − c), d_j = y_i − a u_j − c = −i h + a j h − c
            // grows by a h with j: φ(d_{j+1}) = φ(d_j) r_j, r_j = e^{−d_j a h − (ah)²/2},
            // r_{j+1} = r_j e^{−(ah)²}: two multiplications per term, no exp.
            for (i, out) in next.iter_mut().enumerate() {
                let base = -(i as f64) * h - c;
                // j with |d_j| ≤ CUT: d_j = base + a h j.
                let j0 = (((-CUT - base) / ah).ceil().max(0.0)) as usize;
                let j1 = ((((CUT - base) / ah).floor()) as isize).min(m as isize - 1);
                if j1 < j0 as isize {
                    *out = 0.0;
                    continue;
                }
                let d = base + ah * j0 as f64;
                let mut p = phi0 * (-0.5 * d * d).exp();
                let mut r = (-d * ah - 0.5 * ah * ah).exp();
                let mut acc = 0.0;
                for (j, fj) in f.iter().enumerate().take(j1 as usize + 1).skip(j0) {
                    acc += w(j) * fj * p;
                    p *= r;
                    r *= q;
                }
                *out = acc;
            }
            std::mem::swap(&mut f, &mut next);
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One step: exactly Φ̄((x − a y0 − b)/s) (the loop does not run).
    #[test]
    fn one_step_is_the_gaussian_tail() {
        let w = Ar1 { a: 0.9, b: 0.3, s: 0.5 };
        let p = w.exceedance(1.0, 2.5, 1).probability;
        let want = normal_tail((2.5 - 0.9 - 0.3) / 0.5);
        assert!((p - want).abs() < 1e-15 * want, "{p} vs {want}");
    }

    /// Two steps of the random walk: P(max(S1, S2) > x) = Φ̄(x) + ∫_{u ≤ x} φ(u) Φ̄(x − u) du,
    /// against an independent Simpson quadrature on a fine grid: within 10⁻⁶ relative, and
    /// within the stated error (the h² term the extrapolation removed, larger than what is
    /// left).
    #[test]
    fn two_steps_equal_an_independent_quadrature() {
        let w = Ar1 { a: 1.0, b: 0.0, s: 1.0 };
        let x = 3.0;
        let e = w.exceedance(0.0, x, 2);
        let got = e.probability;
        let phi = |u: f64| (-0.5 * u * u).exp() / (2.0 * std::f64::consts::PI).sqrt();
        let (lo, n) = (-15.0, 200_000);
        let h = (x - lo) / n as f64;
        let g = |u: f64| phi(u) * normal_tail(x - u);
        let mut simpson = g(lo) + g(x);
        for i in 1..n {
            simpson += if i % 2 == 1 { 4.0 } else { 2.0 } * g(lo + i as f64 * h);
        }
        let want = normal_tail(x) + simpson * h / 3.0;
        assert!((got - want).abs() <= e.error + 1e-12 * want, "{e:?} vs {want}");
        assert!((got - want).abs() < 1e-6 * want, "{e:?} vs {want}");
    }

    /// The random walk of K steps against the continuous-time reflection formula corrected
    /// by Broadie–Glasserman–Kou's shift, whose error is o(√δt) = o(1/√K) in the level: from
    /// p ≈ 10⁻³ to 10⁻¹² the ratio tends to 1 at the rate 1/K (measured: 1.0164, 1.0040 at
    /// z = 7 for K = 400, 1600), while the uncorrected formula is 10–18 % off at K = 400. A walk
    /// computed wrongly by a constant factor, or with the level shifted by O(1/√K), would not
    /// converge so.
    #[test]
    fn the_random_walk_tends_to_the_bgk_corrected_reflection() {
        let w = Ar1 { a: 1.0, b: 0.0, s: 1.0 };
        for z in [3.3, 5.0, 7.0] {
            let off = |steps: u64| {
                let x = z * (steps as f64).sqrt();
                let e = w.exceedance(0.0, x, steps);
                assert!(e.error < 2e-3 * e.probability, "z {z}, K {steps}: {e:?}");
                let plain = reflection(x, 1.0, steps as f64);
                let far = if steps == 400 { 0.05 } else { 0.0 };
                assert!((e.probability / plain - 1.0).abs() > far, "z {z}: {e:?} vs {plain}");
                (e.probability / reflection_bgk(x, 1.0, steps as f64, 1.0) - 1.0).abs()
            };
            let (coarse, fine) = (off(400), off(1600));
            assert!(fine < coarse / 2.0 && fine < 0.01, "z {z}: off by {coarse}, then {fine}");
        }
    }

    /// An OU walk against plain Monte Carlo at p ≈ 0.05 (2·10⁵ paths of 200 steps, the
    /// binomial SE; |z| < 4.9, two-sided false-alarm probability 10⁻⁶).
    #[test]
    fn an_ou_walk_equals_monte_carlo() {
        let w = Ar1 { a: 0.98, b: 0.02 * 1.0, s: 0.1 };
        let (start, x, steps) = (1.0, 2.3, 200u64);
        let p = w.exceedance(start, x, steps).probability;
        let mut stream = phcf_core::ReplicaStream::new(2027, 0);
        let n = 200_000usize;
        let mut z = vec![0.0; steps as usize];
        let mut hits = 0usize;
        for r in 0..n {
            stream = if r == 0 { stream } else { phcf_core::ReplicaStream::new(2027, r as u32) };
            stream.fill_step(&mut z);
            let mut y = start;
            if z.iter().any(|&zk| {
                y = w.a * y + w.b + w.s * zk;
                y > x
            }) {
                hits += 1;
            }
        }
        let mc = hits as f64 / n as f64;
        let se = (p * (1.0 - p) / n as f64).sqrt();
        assert!(p > 0.01 && p < 0.2, "p = {p}");
        assert!(((mc - p) / se).abs() < 4.9, "MC {mc} vs quadrature {p} (SE {se})");
    }

    /// The scheme's walk of p̄: a = 1 − γδt, b = δt γ x for the open loop, s = σ√δt/√N.
    #[test]
    fn the_scheme_walk_of_the_open_loop() {
        let control = phcf_core::Control::open_loop(0.5, 2.0).unwrap();
        let model = phcf_core::Model::new(16, 100.0, 0.5, 1.0, 2.0, control).unwrap();
        let w = Ar1::of_scheme(&model, 0.01).unwrap();
        assert!((w.a - 0.995).abs() < 1e-15 && (w.b - 0.01).abs() < 1e-15, "{w:?}");
        assert!((w.s - 2.0 * 0.1 / 4.0).abs() < 1e-15, "{w:?}");
    }
}
