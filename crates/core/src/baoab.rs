//! The BAOAB splitting (Leimkuhler & Matthews, Appl. Math. Res. Express 2013; J. Chem. Phys.
//! 138 (2013) 174102), a weak-order-2 scheme for Eq. (ModMicro) of every model of the general
//! class (scenario `time.scheme = "baoab"`).
//!
//! Eq. (ModMicro) is a Langevin system in the gaps and speeds,
//!
//! ```text
//! dΔq_n = (p_{n+1} − p_n) dt
//! dp_n  = F_n(Δq) dt − (Γ (p − p*))_n dt + σ dW_n,
//! F_n(Δq) = U'(Δq_n) − U'(Δq_{n−1}) + γ (u_n(Δq) − p*),     Γ = γI + β·(graph Laplacian),
//! ```
//!
//! with p* the speed of the uniform flow ([`Model::uniform_speed`]): the constant γp* is moved
//! from the force to the friction, an exact rearrangement (Γ 1 = γ 1), so that the uniform flow
//! is an equilibrium of every sub-step and the mean speed of the linear model is the exact
//! Ornstein–Uhlenbeck process. One step of δt = h is
//!
//! ```text
//! B: p ← p + (h/2) F(Δq)                              half a kick by the forces
//! A: Δq_n ← Δq_n + (h/2)(p_{n+1} − p_n), q_1 ← q_1 + (h/2) p_1   half a drift
//! O: p ← p* + e^{−Γh}(p − p*) + S ξ,   S S = σ² (2Γ)^{-1}(I − e^{−2Γh})   the exact OU step
//! A, B as above.
//! ```
//!
//! Γ is circulant and symmetric on the ring: mode j relaxes at λ_j = γ + βμ_j,
//! μ_j = 2 − 2cos(2πj/N), so e^{−Γh} and S are the symmetric circulant matrices with the mode
//! values e^{−λ_j h} and σ √((1 − e^{−2λ_j h})/(2λ_j)) (σ√h for λ_j = 0). Their entries decay
//! geometrically away from the diagonal (the mode values are analytic in cos θ; the ratio is
//! about βh/π), so the O step keeps the entries up to the band K where they fall below the
//! rounding of their own computation, 4 ulp of the diagonal
//! ([`Baoab::band`]): O(N K) per step, and the whole matrix (K = ⌊N/2⌋) when it does not decay.
//!
//! # Stream mapping (value-stable)
//! Step k of replica r uses the N normals ξ_1..ξ_N of [`crate::ReplicaStream`] at step k (the
//! same stream contract, and the same words, as the paper's scheme), and only in the O step:
//! the noise of vehicle n is η_n = Σ_{|m| ≤ K} s_{|m|} ξ_{n+m} (indices mod N), the symmetric
//! circulant square root S applied to ξ. So a replica is a pure function of (seed, r, k), the
//! same for any thread count, shard split and resume.

use crate::functions::Potential;
use crate::params::{Control, Model};
use crate::state::State;

/// One step of BAOAB for a model and a step δt (see the module documentation).
///
/// ```
/// use phcf_core::{Baoab, Control, Model, ReplicaStream, State};
///
/// let model = Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0)?)?;
/// let baoab = Baoab::new(&model, 0.05);
/// let mut scratch = baoab.scratch();
/// let mut state = State::uniform(&model, None)?;
/// let mut stream = ReplicaStream::new(42, 0);
/// let mut xi = vec![0.0; 20];
/// for _ in 0..100 {
///     stream.fill_step(&mut xi);
///     baoab.step(&mut state, &xi, &mut scratch);
/// }
/// assert!((state.gaps().iter().sum::<f64>() - 141.0).abs() < 1e-9);
/// # Ok::<(), phcf_core::ParamError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Baoab {
    model: Model,
    dt: f64,
    /// δt/2.
    half: f64,
    /// α².
    alpha2: f64,
    /// The affine control force c_gap Δq_n + k0 (k0 = c0 − γp*), for the affine controls.
    c_gap: f64,
    k0: f64,
    /// p*, the speed the friction relaxes to.
    target: f64,
    /// (1 − e^{−γh}) p*, the constant of the O step.
    shift: f64,
    /// The entries a_0..a_K of e^{−Γh} (a_K halved when K = N/2 for even N).
    decay: Vec<f64>,
    /// The entries s_0..s_K of S (likewise).
    noise: Vec<f64>,
}

/// The scratch space of [`Baoab::step`] for one replica.
#[derive(Debug, Clone)]
pub struct BaoabScratch {
    force: Vec<[f64; 1]>,
    pad: Vec<[f64; 1]>,
    xi_pad: Vec<[f64; 1]>,
}

impl Baoab {
    /// The scheme of `model` with step `dt` (validated by [`crate::TimeGrid`]).
    ///
    /// # Panics
    /// If `dt` is not finite and > 0.
    pub fn new(model: &Model, dt: f64) -> Self {
        assert!(dt > 0.0 && dt.is_finite(), "δt = {dt} must be finite and > 0");
        let d = model.drift();
        let target = match model.control() {
            Control::None => 0.0,
            _ => model.uniform_speed(),
        };
        let (decay, noise) = circulant_entries(model, dt);
        Baoab {
            model: *model,
            dt,
            half: 0.5 * dt,
            alpha2: d.alpha2,
            c_gap: d.c_gap,
            k0: d.c0 - d.gamma * target,
            target,
            shift: -(-d.gamma * dt).exp_m1() * target,
            decay,
            noise,
        }
    }

    /// δt.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// K, the band of the O step: the entries of e^{−Γh} and S at distance > K from the
    /// diagonal (on the ring) are below 4 ulp of the diagonal entry and are dropped.
    pub fn band(&self) -> usize {
        self.decay.len() - 1
    }

    /// The entries (a_k, s_k), k = 0..=K, of e^{−Γh} and S (the last halved when K = N/2 for an
    /// even N, since ±K are then the same vehicle).
    pub fn entries(&self) -> (&[f64], &[f64]) {
        (&self.decay, &self.noise)
    }

    /// The scratch space of [`Baoab::step`].
    pub fn scratch(&self) -> BaoabScratch {
        let n = self.model.vehicles();
        let k = self.band();
        BaoabScratch {
            force: vec![[0.0]; n],
            pad: vec![[0.0]; n + 2 * k],
            xi_pad: vec![[0.0]; n + 2 * k],
        }
    }

    /// Advances `state` by one step with the standard normals `xi` (one per vehicle).
    ///
    /// # Panics
    /// If `xi` does not have one normal per vehicle or `scratch` is not of this scheme.
    pub fn step(&self, state: &mut State, xi: &[f64], scratch: &mut BaoabScratch) {
        let n = state.vehicles();
        assert!(xi.len() == n && scratch.force.len() == n, "one normal per vehicle");
        let (gaps, _) = state.gaps.as_chunks_mut::<1>();
        let (speeds, _) = state.speeds.as_chunks_mut::<1>();
        let (xi, _) = xi.as_chunks::<1>();
        let mut lead = [state.lead];
        self.forces(gaps, &mut scratch.force);
        let pads = (&mut scratch.pad[..], &mut scratch.xi_pad[..]);
        self.step_lanes(gaps, speeds, &mut lead, xi, &mut scratch.force, pads);
        state.lead = lead[0];
    }

    /// F_n(Δq) = (U'(Δq_n) − U'(Δq_{n−1})) + γ(u_n − p*) of every vehicle and lane, into `out`.
    #[inline(always)]
    pub(crate) fn forces<const L: usize>(&self, gaps: &[[f64; L]], out: &mut [[f64; L]]) {
        let a2 = self.alpha2;
        match (self.model.potential(), self.model.control()) {
            (Potential::Quadratic, Control::Feedback { gamma, function }) => {
                let u = |g: f64| Potential::Quadratic.derivative(a2, g);
                fill(gaps, out, u, |g| gamma * (function.value(g) - self.target));
            }
            (Potential::Quadratic, _) => {
                let u = |g: f64| Potential::Quadratic.derivative(a2, g);
                fill(gaps, out, u, |g| self.c_gap * g + self.k0);
            }
            (potential, Control::Feedback { gamma, function }) => {
                let u = |g: f64| potential.derivative(a2, g);
                fill(gaps, out, u, |g| gamma * (function.value(g) - self.target));
            }
            (potential, _) => {
                let u = |g: f64| potential.derivative(a2, g);
                fill(gaps, out, u, |g| self.c_gap * g + self.k0);
            }
        }
    }

    /// One step of every lane; `force` holds F(Δq) of the gaps on entry and on exit (the last
    /// B of a step and the first of the next see the same gaps, so the force is computed once).
    #[inline(always)]
    pub(crate) fn step_lanes<const L: usize>(
        &self,
        gaps: &mut [[f64; L]],
        speeds: &mut [[f64; L]],
        lead: &mut [f64; L],
        xi: &[[f64; L]],
        force: &mut [[f64; L]],
        (pad, xi_pad): (&mut [[f64; L]], &mut [[f64; L]]),
    ) {
        let h = self.half;
        kick(speeds, force, h);
        drift(gaps, speeds, lead, h);
        self.relax(speeds, xi, (pad, xi_pad));
        drift(gaps, speeds, lead, h);
        self.forces(gaps, force);
        kick(speeds, force, h);
    }

    /// O: p_n ← ((Σ_k a_k (p_{n+k} + p_{n−k})) + (Σ_k s_k (ξ_{n+k} + ξ_{n−k}))) + (1 − e^{−γh}) p*,
    /// each sum from its k = 0 term a_0 p_n (resp. s_0 ξ_n) up to k = K, accumulated in the
    /// order of k, vehicle by vehicle with the lanes in registers.
    #[inline(always)]
    fn relax<const L: usize>(
        &self,
        speeds: &mut [[f64; L]],
        xi: &[[f64; L]],
        (pad, xi_pad): (&mut [[f64; L]], &mut [[f64; L]]),
    ) {
        let k = self.band();
        wrap(speeds, pad, k);
        wrap(xi, xi_pad, k);
        relax_band(k, speeds, pad, xi_pad, (&self.decay, &self.noise, self.shift));
    }
}

/// The sums of [`Baoab::relax`] over the padded rows, band K = `k`.
#[inline(always)]
fn relax_band<const L: usize>(
    k: usize,
    speeds: &mut [[f64; L]],
    pad: &[[f64; L]],
    xi_pad: &[[f64; L]],
    (a, s, shift): (&[f64], &[f64], f64),
) {
    let (a, s) = (&a[..=k], &s[..=k]);
    let (a1, s1) = (&a[1..], &s[1..]);
    for (i, p) in speeds.iter_mut().enumerate() {
        let (win, xw) = (&pad[i..i + 2 * k + 1], &xi_pad[i..i + 2 * k + 1]);
        let (mut acc, mut eta) = ([0.0; L], [0.0; L]);
        for l in 0..L {
            acc[l] = a[0] * win[k][l];
            eta[l] = s[0] * xw[k][l];
        }
        // Rows K + 1 + m and K − 1 − m of the window are x_{n+m+1} and x_{n−m−1}.
        let (up, down, xu, xd) = (&win[k + 1..], &win[..k], &xw[k + 1..], &xw[..k]);
        for m in 0..k {
            let (u, d, yu, yd) = (&up[m], &down[k - 1 - m], &xu[m], &xd[k - 1 - m]);
            let (am, sm) = (a1[m], s1[m]);
            for l in 0..L {
                acc[l] += am * (u[l] + d[l]);
                eta[l] += sm * (yu[l] + yd[l]);
            }
        }
        for l in 0..L {
            p[l] = acc[l] + eta[l] + shift;
        }
    }
}

/// out_n = (U'(g_n) − U'(g_{n−1})) + control(g_n), lane by lane, the ring closed at n = 1.
#[inline(always)]
fn fill<const L: usize>(
    gaps: &[[f64; L]],
    out: &mut [[f64; L]],
    u: impl Fn(f64) -> f64,
    control: impl Fn(f64) -> f64,
) {
    let n = gaps.len();
    let mut prev = gaps[n - 1].map(&u);
    for (g, f) in gaps.iter().zip(out.iter_mut()) {
        let cur = g.map(&u);
        for l in 0..L {
            f[l] = (cur[l] - prev[l]) + control(g[l]);
        }
        prev = cur;
    }
}

/// B: p ← p + (h/2) F (over the flattened rows, so that it vectorises).
#[inline(always)]
fn kick<const L: usize>(speeds: &mut [[f64; L]], force: &[[f64; L]], half: f64) {
    for (p, f) in speeds.as_flattened_mut().iter_mut().zip(force.as_flattened()) {
        *p += half * f;
    }
}

/// A: Δq_n ← Δq_n + (h/2)(p_{n+1} − p_n), q_1 ← q_1 + (h/2) p_1 (over the flattened rows: row
/// n + 1 is L values on; the last row wraps to the first).
#[inline(always)]
fn drift<const L: usize>(gaps: &mut [[f64; L]], speeds: &[[f64; L]], lead: &mut [f64; L], h: f64) {
    let w = gaps.len() * L;
    let (g, p) = (gaps.as_flattened_mut(), speeds.as_flattened());
    let (inner, last) = g.split_at_mut(w - L);
    for ((gi, next), cur) in inner.iter_mut().zip(&p[L..]).zip(&p[..w - L]) {
        *gi += h * (next - cur);
    }
    for ((gi, next), cur) in last.iter_mut().zip(&p[..L]).zip(&p[w - L..]) {
        *gi += h * (next - cur);
    }
    for l in 0..L {
        lead[l] += h * speeds[0][l];
    }
}

/// `pad` = (x_{N−K}, …, x_{N−1}, x_0, …, x_{N−1}, x_0, …, x_{K−1}): x_{n+m} is pad[K + n + m]
/// for |m| ≤ K (0-based vehicles).
#[inline(always)]
fn wrap<const L: usize>(x: &[[f64; L]], pad: &mut [[f64; L]], k: usize) {
    let n = x.len();
    pad[..k].copy_from_slice(&x[n - k..]);
    pad[k..k + n].copy_from_slice(x);
    pad[k + n..].copy_from_slice(&x[..k]);
}

/// The mode values of the O step: (e^{−λh}, σ√((1 − e^{−2λh})/(2λ))) at λ = γ + βμ.
pub(crate) fn mode_values(model: &Model, dt: f64, mu: f64) -> (f64, f64) {
    let lambda = model.gamma() + model.beta() * mu;
    let var = if lambda > 0.0 { -(-2.0 * lambda * dt).exp_m1() / (2.0 * lambda) } else { dt };
    ((-lambda * dt).exp(), model.sigma() * var.sqrt())
}

/// The entries of the symmetric circulant e^{−Γh} and S, k = 0..=K: c_k = (1/N) Σ_j f(μ_j)
/// cos(2πjk/N), up to the first k where both are below 4 ulp of their diagonal entry (the
/// rounding of the sum that computes them).
fn circulant_entries(model: &Model, dt: f64) -> (Vec<f64>, Vec<f64>) {
    let n = model.vehicles();
    // cos(2πm/N) from the half angle, so that the table is symmetric (cos_{N−m} = cos_m).
    let cos: Vec<f64> = (0..n)
        .map(|m| {
            let s = (std::f64::consts::PI * m.min(n - m) as f64 / n as f64).sin();
            1.0 - 2.0 * s * s
        })
        .collect();
    let values: Vec<(f64, f64)> =
        (0..n).map(|j| mode_values(model, dt, 2.0 - 2.0 * cos[j])).collect();
    let entry = |k: usize| {
        let (mut a, mut s) = (0.0, 0.0);
        for (j, &(aj, sj)) in values.iter().enumerate() {
            let c = cos[(j * k) % n];
            a += aj * c;
            s += sj * c;
        }
        (a / n as f64, s / n as f64)
    };
    let (a0, s0) = entry(0);
    let (mut decay, mut noise) = (vec![a0], vec![s0]);
    let ulp = 4.0 * f64::EPSILON;
    for k in 1..=n / 2 {
        let (a, s) = entry(k);
        if a.abs() <= ulp * a0.abs() && s.abs() <= ulp * s0.abs() {
            break;
        }
        // ±N/2 are the same vehicle for an even N: its entry is counted twice.
        let w = if 2 * k == n { 0.5 } else { 1.0 };
        decay.push(w * a);
        noise.push(w * s);
    }
    (decay, noise)
}

#[cfg(test)]
#[path = "baoab_tests.rs"]
mod tests;
