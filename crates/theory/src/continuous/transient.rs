//! The moments of the continuous-time model at given times from the uniform start: p̄ in closed
//! form, each deviation mode by Van Loan's integral, propagated from one time to the next.

use crate::lyapunov::{Increment, ou_increment};
use crate::modes::{ModeMatrix, drift, noise};
use crate::moments::Moments;
use crate::parallel::{Snapshots, parallel, window};
use crate::transient::{Transient, expand, half, moments_of, row};
use phcf_core::Model;
use rayon::prelude::*;

/// E[p̄(t)] and Var[p̄(t)] in continuous time: with r = c0 + c_gap L/N, E[p̄] = r/γ + (p0 − r/γ)e^{−γt}
/// and Var[p̄] = σ²(1 − e^{−2γt})/(2γN) for γ > 0; E[p̄] = p0 and Var[p̄] = σ²t/N for γ = 0
/// (seed, sections 3.1–3.2).
fn mean_speed_law(model: &Model, t: f64, p0: f64) -> (f64, f64) {
    let d = model.drift();
    let n = model.vehicles() as f64;
    let s2 = model.sigma() * model.sigma();
    let r = d.c0 + d.c_gap * model.mean_gap();
    if d.gamma > 0.0 {
        let target = r / d.gamma;
        let mean = target + (p0 - target) * (-d.gamma * t).exp();
        (mean, -s2 * (-2.0 * d.gamma * t).exp_m1() / (2.0 * d.gamma * n))
    } else {
        (p0 + r * t, s2 * t / n)
    }
}

/// Propagates the mode covariances of the continuous model from one time to the next, reusing
/// the increment when the time step repeats.
struct ContinuousPropagator<'a> {
    model: &'a Model,
    drifts: Vec<ModeMatrix>,
    q: ModeMatrix,
    cache: Option<(f64, Vec<Increment>)>,
    t: f64,
    cov: Vec<ModeMatrix>,
}

impl<'a> ContinuousPropagator<'a> {
    fn new(model: &'a Model) -> Self {
        let n = model.vehicles();
        ContinuousPropagator {
            model,
            drifts: half(n).map(|j| drift(model, j)).collect(),
            q: noise(model),
            cache: None,
            t: 0.0,
            cov: vec![ModeMatrix::zeros(); n / 2],
        }
    }

    /// P_j(t) = e^{B_j h} P_j(t − h) e^{B_j* h} + P_j(h), from the previous time if t is not
    /// earlier, else from 0.
    fn advance(&mut self, t: f64, p0: f64) -> Moments {
        assert!(t >= 0.0 && t.is_finite(), "time t = {t} must be finite and >= 0");
        if t < self.t {
            self.t = 0.0;
            self.cov.iter_mut().for_each(|p| *p = ModeMatrix::zeros());
        }
        let h = t - self.t;
        if self.cache.as_ref().is_none_or(|(ch, _)| ch.to_bits() != h.to_bits()) {
            let inc = self.drifts.iter().map(|b| ou_increment(b, &self.q, h)).collect();
            self.cache = Some((h, inc));
        }
        let inc = &self.cache.as_ref().expect("just filled").1;
        for (p, i) in self.cov.iter_mut().zip(inc) {
            *p = i.exp * *p * i.exp.adjoint() + i.cov;
        }
        self.t = t;
        let (mean_speed, mean_speed_variance) = mean_speed_law(self.model, t, p0);
        let modes = expand(self.model.vehicles(), &self.cov);
        Moments { mean_speed, mean_speed_variance, modes }
    }
}

/// The exact moments of the continuous-time model at time t ≥ 0 from the uniform start at speed
/// p0: each deviation mode has mean 0 and covariance P_j(t) = ∫_0^t e^{B_j s} Q e^{B_j* s} ds
/// (Van Loan's integral, evaluated by scaling and squaring), Q = diag(0, σ²).
///
/// # Panics
/// If t is not finite and ≥ 0.
pub fn moments(model: &Model, t: f64, p0: f64) -> Moments {
    ContinuousPropagator::new(model).advance(t, p0)
}

/// The exact expected observables of the continuous-time model at the given times (each finite
/// and ≥ 0; nondecreasing times are propagated from one to the next), from the uniform start at
/// speed p0. The reference for the integrators' weak error.
///
/// # Panics
/// If a time is not finite and ≥ 0.
pub fn transient(model: &Model, times: &[f64], p0: f64) -> Transient {
    if parallel(model.vehicles() / 2) {
        transient_windowed(model, times, p0, window(model.vehicles()))
    } else {
        transient_sequential(model, times, p0)
    }
}

/// [`transient`] on one thread, time after time.
pub(crate) fn transient_sequential(model: &Model, times: &[f64], p0: f64) -> Transient {
    let mut prop = ContinuousPropagator::new(model);
    let mut out = Transient::default();
    for &t in times {
        let m = prop.advance(t, p0);
        out.push(model, t, &m);
    }
    out
}

/// [`transient`] by windows of at most `max_window` times (≥ 1): what
/// [`ContinuousPropagator::advance`] does at each time (restart from 0 when t goes back, a new
/// increment when h changes) is the same for every mode, so it is decided first, on this
/// thread; then chunks of modes advance in parallel through a window's times, each mode its own
/// operations in order (its increment recomputed, by the same pure function, where the shared
/// cache would be refilled), and each time's moments are built from the snapshots as before.
pub(crate) fn transient_windowed(
    model: &Model,
    times: &[f64],
    p0: f64,
    max_window: usize,
) -> Transient {
    let n = model.vehicles();
    let prop = ContinuousPropagator::new(model);
    // (restart, h, fresh increment) at each time, as `advance` decides them.
    let mut plan = Vec::with_capacity(times.len());
    let (mut last, mut cached) = (0.0_f64, None::<f64>);
    for &t in times {
        assert!(t >= 0.0 && t.is_finite(), "time t = {t} must be finite and >= 0");
        let restart = t < last;
        if restart {
            last = 0.0;
        }
        let h = t - last;
        let fresh = cached.is_none_or(|ch| ch.to_bits() != h.to_bits());
        if fresh {
            cached = Some(h);
        }
        plan.push((restart, h, fresh));
        last = t;
    }
    let zero = Increment { exp: ModeMatrix::zeros(), cov: ModeMatrix::zeros() };
    let mut states = vec![(ModeMatrix::zeros(), zero); n / 2];
    let mut out = Transient::default();
    let mut first = 0;
    while first < times.len() {
        let w = max_window.max(1).min(times.len() - first);
        let snaps = Snapshots::advance(&mut states, w, |j, states, k, out| {
            let (restart, h, fresh) = plan[first + k];
            for (m, ((p, inc), o)) in states.iter_mut().zip(out).enumerate() {
                if restart {
                    *p = ModeMatrix::zeros();
                }
                if fresh {
                    *inc = ou_increment(&prop.drifts[j + m], &prop.q, h);
                }
                let i = &*inc;
                *p = i.exp * *p * i.exp.adjoint() + i.cov;
                *o = *p;
            }
        });
        let rows: Vec<[f64; 8]> = (0..w)
            .into_par_iter()
            .map(|k| {
                let t = times[first + k];
                row(model, &moments_of(n, mean_speed_law(model, t, p0), &snaps.at(k)))
            })
            .collect();
        for (k, rw) in rows.into_iter().enumerate() {
            out.push_row(times[first + k], rw);
        }
        first += w;
    }
    out
}
