//! The mean and covariance of a mixed ring at every record time and in the limit, and the
//! observables they give (see the module).
//!
//! On the deviations δz = z − z*, both clocks are linear maps over one record interval τ,
//! δz(t + τ) = A δz(t) + η with E ηηᵀ = Q:
//!
//! - continuous time: A = e^{Bτ}, Q = ∫_0^τ e^{Bs} ΣΣᵀ e^{Bᵀs} ds, by scaling and squaring
//!   of the Taylor series of Van Loan's pair (as `crate::lyapunov::ou_increment` does per mode);
//! - the paper's scheme at δt: the one-step map (M, G Gᵀ) of [`Ring::euler_maruyama`] composed
//!   with itself record_every times by squaring, (A₂, Q₂)∘(A₁, Q₁) = (A₂A₁, A₂Q₁A₂ᵀ + Q₂);
//!
//! then E z_k = z* + A^k (z_0 − z*) and C_{k+1} = A C_k Aᵀ + Q from C_0 = 0 (a deterministic
//! start). The limit solves C = A C Aᵀ + Q on the hyperplane of the structural zero (by
//! doubling; in continuous time it is the solution of B C + C Bᵀ + ΣΣᵀ = 0).

use super::Ring;
use super::lyapunov::discrete;
use crate::{Stationary, Transient};
use nalgebra::{DMatrix, DVector};
use phcf_core::TimeGrid;

/// Which dynamics the moments are of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clock {
    /// The continuous-time model (the exact sampler's law).
    Continuous,
    /// The paper's scheme (Euler–Maruyama for the speeds, then the gaps) at step δt.
    EulerMaruyama {
        /// δt.
        dt: f64,
    },
}

/// (A₂, Q₂) after (A₁, Q₁).
fn compose(first: &(DMatrix<f64>, DMatrix<f64>), then: &(DMatrix<f64>, DMatrix<f64>)) -> Map {
    let (a1, q1) = first;
    let (a2, q2) = then;
    (a2 * a1, a2 * q1 * a2.transpose() + q2)
}

type Map = (DMatrix<f64>, DMatrix<f64>);

/// The exact transition of dz = B z dt + dη, E dη dηᵀ = Q dt, over a time h: (e^{Bh}, P(h)).
fn ou_increment(b: &DMatrix<f64>, q: &DMatrix<f64>, h: f64) -> Map {
    let k = b.nrows();
    let norm = b.column_iter().map(|c| c.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max);
    let (mut s, mut small) = (0, h);
    while norm * small > 0.25 {
        small *= 0.5;
        s += 1;
    }
    let bh = b * small;
    let (mut exp, mut term) = (DMatrix::identity(k, k), DMatrix::identity(k, k));
    let mut cov_term = q * small;
    let mut cov = cov_term.clone();
    for j in 1..40 {
        term = &term * &bh / j as f64;
        exp += &term;
        cov_term = (&bh * &cov_term + &cov_term * bh.transpose()) / (j + 1) as f64;
        cov += &cov_term;
        if term.amax() <= 1e-18 * exp.amax() && cov_term.amax() <= 1e-18 * cov.amax() {
            break;
        }
    }
    for _ in 0..s {
        cov = &cov + &exp * &cov * exp.transpose();
        exp = &exp * &exp;
    }
    let cov = (&cov + cov.transpose()) * 0.5;
    (exp, cov)
}

/// The map `m` composed with itself `k` ≥ 1 times.
fn power(m: Map, mut k: u64) -> Map {
    let n = m.0.nrows();
    let mut out = (DMatrix::identity(n, n), DMatrix::zeros(n, n));
    let mut base = m;
    while k > 0 {
        if k & 1 == 1 {
            out = compose(&out, &base);
        }
        k >>= 1;
        if k > 0 {
            base = compose(&base, &base);
        }
    }
    out
}

impl Ring {
    /// (A, Q) of `clock` over a record interval of `steps` steps of `dt`.
    pub fn record_map(&self, clock: Clock, dt: f64, steps: u64) -> (DMatrix<f64>, DMatrix<f64>) {
        match clock {
            Clock::Continuous => ou_increment(&self.drift(), &self.noise(), dt * steps as f64),
            Clock::EulerMaruyama { dt } => power(self.euler_maruyama(dt), steps),
        }
    }

    /// The observables of the mean `m` and covariance `c` of z, in the order of
    /// [`Transient`]'s fields: E p̄, Var p̄, E V, E G, E H/N (H with ½ U''(h_n) Δq_n², which is
    /// ½α² Δq_n² for the quadratic potential), Var p_1, Var(p_1 − p̄), Var Δq_1.
    pub(crate) fn observables(&self, m: &DVector<f64>, c: &DMatrix<f64>) -> [f64; 8] {
        let n = self.n;
        let nf = n as f64;
        let mp = m.rows(n, n);
        let pbar = mp.sum() / nf;
        let cpp = c.view((n, n), (n, n));
        let var_pbar = cpp.sum() / (nf * nf);
        let spread: f64 = mp.iter().map(|x| (x - pbar) * (x - pbar)).sum();
        let speed_variance = (cpp.trace() - nf * var_pbar + spread) / (nf - 1.0);
        let h = self.length / nf;
        let gaps: f64 = (0..n).map(|i| c[(i, i)] + (m[i] - h) * (m[i] - h)).sum();
        let kinetic: f64 = (0..n).map(|i| cpp[(i, i)] + mp[i] * mp[i]).sum();
        let potential: f64 = (0..n).map(|i| self.curvature[i] * (c[(i, i)] + m[i] * m[i])).sum();
        let cross = cpp.row(0).sum() / nf;
        [
            pbar,
            var_pbar,
            speed_variance,
            gaps / (nf - 1.0),
            (0.5 * kinetic + 0.5 * potential) / nf,
            cpp[(0, 0)],
            cpp[(0, 0)] - 2.0 * cross + var_pbar,
            c[(0, 0)],
        ]
    }

    /// The expected observables at every record time of `grid` from the deterministic start
    /// (`gaps`, `speeds`) (a run's initial state), under `clock`.
    ///
    /// # Panics
    /// If `gaps` or `speeds` do not have N values.
    pub fn transient(
        &self,
        clock: Clock,
        grid: &TimeGrid,
        gaps: &[f64],
        speeds: &[f64],
    ) -> Transient {
        let n = self.n;
        assert!(gaps.len() == n && speeds.len() == n, "one gap and one speed per vehicle");
        let rest = self.rest();
        let start = DVector::from_iterator(2 * n, gaps.iter().chain(speeds).copied());
        let (a, q) = self.record_map(clock, grid.dt(), grid.record_every());
        let mut dev = &start - &rest;
        let mut cov = DMatrix::zeros(2 * n, 2 * n);
        let mut out = Transient::default();
        for i in 0..grid.records() {
            if i > 0 {
                dev = &a * &dev;
                cov = &a * &cov * a.transpose() + &q;
            }
            out.push_row(grid.record_time(i), self.observables(&(&rest + &dev), &cov));
        }
        out
    }

    /// The stationary covariance of z under `clock` (of its deviations from p̄ without any
    /// control, where p̄ has none), or `None` when the deviations do not decay.
    pub fn stationary_covariance(&self, clock: Clock) -> Option<DMatrix<f64>> {
        let n = self.n;
        let mean = !self.controlled();
        let (a, mut q) = match clock {
            Clock::Continuous => ou_increment(&self.drift(), &self.noise(), 1.0),
            Clock::EulerMaruyama { dt } => self.euler_maruyama(dt),
        };
        if mean {
            // Without control p̄ decouples (B (0, 1) = 0, (0, 1)ᵀ B = 0): the deviations from it
            // have the noise Π Q Πᵀ, Π = I − (0, 1)(0, 1)ᵀ/N.
            let pi = DMatrix::from_fn(2 * n, 2 * n, |r, c| {
                f64::from(u8::from(r == c)) - if r >= n && c >= n { 1.0 / n as f64 } else { 0.0 }
            });
            q = &pi * q * pi.transpose();
        }
        let keep: Vec<usize> =
            (0..2 * n).filter(|&i| i != n - 1 && !(mean && i == 2 * n - 1)).collect();
        let ar = super::spectrum::reduce(&a, n, mean);
        let qr = DMatrix::from_fn(keep.len(), keep.len(), |r, c| q[(keep[r], keep[c])]);
        let cr = discrete(&ar, &qr)?;
        // C = V C_r Vᵀ: V y puts y on the kept coordinates and −Σ on the dropped ones.
        let mut v = DMatrix::zeros(2 * n, keep.len());
        for (j, &i) in keep.iter().enumerate() {
            v[(i, j)] = 1.0;
            if i < n {
                v[(n - 1, j)] = -1.0;
            } else if mean {
                v[(2 * n - 1, j)] = -1.0;
            }
        }
        Some(&v * cr * v.transpose())
    }

    /// The limit law's observables under `clock` (`modes` is `None`: a mixed ring has no
    /// Fourier modes): the mean-speed fields need a control, every field needs the deviations
    /// to decay.
    pub fn stationary(&self, clock: Clock) -> Stationary {
        let none = Stationary {
            mean_speed: None,
            mean_speed_variance: None,
            modes: None,
            speed_variance: None,
            gap_variance: None,
            relative_speed_variance: None,
            vehicle_gap_variance: None,
            vehicle_speed_variance: None,
            energy: None,
        };
        let Some(c) = self.stationary_covariance(clock) else { return none };
        let r = self.observables(&self.rest(), &c);
        let with_mean = self.controlled().then_some(());
        Stationary {
            mean_speed: with_mean.map(|_| r[0]),
            mean_speed_variance: with_mean.map(|_| r[1]),
            speed_variance: Some(r[2]),
            gap_variance: Some(r[3]),
            energy: with_mean.map(|_| r[4]),
            vehicle_speed_variance: with_mean.map(|_| r[5]),
            relative_speed_variance: Some(r[6]),
            vehicle_gap_variance: Some(r[7]),
            ..none
        }
    }
}
