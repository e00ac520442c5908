//! What an MLMC estimate is of: a quantity P of the state at time T, the step δt_0 of level 0.

use crate::error::EnsembleError;
use phcf_core::{Model, Noise, OBSERVABLES, Observables, State, TimeGrid};
use phcf_theory::{Transient, continuous, euler_maruyama};

/// The quantity P = φ(X_T) whose mean is estimated: a recorded observable, or its square.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Quantity {
    /// The index of the observable in [`OBSERVABLES`].
    pub observable: usize,
    /// P is the square of the observable (e.g. `mean_speed^2`, so E\[P\] = E\[p̄(T)²\]).
    pub squared: bool,
}

impl Quantity {
    /// Parses `OBS` or `OBS^2`, OBS one of [`OBSERVABLES`].
    pub fn parse(name: &str) -> Result<Quantity, EnsembleError> {
        let (base, squared) = match name.strip_suffix("^2") {
            Some(b) => (b, true),
            None => (name, false),
        };
        let observable = OBSERVABLES.iter().position(|&o| o == base).ok_or_else(|| {
            EnsembleError::Invalid(format!(
                "--quantity {name}: must be one of {}, or one of them followed by ^2",
                OBSERVABLES.join(", ")
            ))
        })?;
        Ok(Quantity { observable, squared })
    }

    /// The name, `OBS` or `OBS^2`.
    pub fn name(&self) -> String {
        let base = OBSERVABLES[self.observable];
        if self.squared { format!("{base}^2") } else { base.to_string() }
    }

    /// P of the observables of a state.
    #[inline]
    pub fn of(&self, o: &Observables) -> f64 {
        let x = o.to_array()[self.observable];
        if self.squared { x * x } else { x }
    }

    /// E\[P\] at time t in continuous time from the uniform start at speed p0, where
    /// phcf-theory has it: the linear model's transient moments (`continuous_transient`).
    /// `mean_speed`: E\[p̄\]; `mean_speed^2`: E\[p̄\]² + Var p̄; `speed_variance`: E\[V\];
    /// `gap_variance`: E\[G\]; `energy`: E\[H/N\]; `vehicle_speed`: E\[p_1\] = E\[p̄\] (the ring's
    /// symmetry); `vehicle_speed^2`: E\[p̄\]² + Var p_1. None for `min_gap`, the other squares
    /// and every nonlinear model.
    pub fn theory(&self, model: &Model, t: f64, p0: f64) -> Option<f64> {
        self.has_theory(model).then(|| self.of_transient(&continuous::transient(model, &[t], p0)))
    }

    /// E\[P\] under the paper's scheme at step δt after T/δt steps (exact, `scheme_transient`):
    /// what level l estimates without bias at δt = δt_l. None where [`Quantity::theory`] is.
    pub fn scheme_theory(&self, model: &Model, dt: f64, t: f64, p0: f64) -> Option<f64> {
        let grid = TimeGrid::new(dt, t, t).ok()?;
        self.has_theory(model)
            .then(|| self.of_transient(&euler_maruyama::transient(model, &grid, p0)))
    }

    fn has_theory(&self, model: &Model) -> bool {
        let with = ["mean_speed", "speed_variance", "gap_variance", "energy", "vehicle_speed"];
        let base = OBSERVABLES[self.observable];
        model.is_linear()
            && if self.squared {
                base == "mean_speed" || base == "vehicle_speed"
            } else {
                with.contains(&base)
            }
    }

    /// E\[P\] at the last time of a transient.
    fn of_transient(&self, tr: &Transient) -> f64 {
        let last = tr.times.len() - 1;
        let m = tr.mean_speed[last];
        match (OBSERVABLES[self.observable], self.squared) {
            ("mean_speed", true) => m * m + tr.mean_speed_variance[last],
            ("vehicle_speed", true) => m * m + tr.vehicle_speed_variance[last],
            ("speed_variance", _) => tr.speed_variance[last],
            ("gap_variance", _) => tr.gap_variance[last],
            ("energy", _) => tr.energy[last],
            _ => m,
        }
    }
}

/// The largest number of levels beyond level 0 (δt_L = δt_0/2^L).
pub const MAX_LEVEL: u32 = 20;

/// An MLMC problem: E\[P(X_T)\] for a model from an initial state, level l stepping
/// δt_l = δt_0/2^l, the streams of `seed` ([`super::LevelStream`]).
#[derive(Debug, Clone)]
pub struct Problem {
    model: Model,
    initial: State,
    horizon: f64,
    dt0: f64,
    steps0: u64,
    seed: u64,
    quantity: Quantity,
    /// Some(p0) when the initial state is the uniform start at speed p0.
    uniform: Option<f64>,
    /// The law of the increments (`time.noise`).
    noise: Noise,
}

impl Problem {
    /// Validates δt_0 > 0 and T a whole number (1 to 2³² − 1) of steps of δt_0. (The streams
    /// count steps in 64 bits, so every level up to [`MAX_LEVEL`] fits.)
    pub fn new(
        model: Model,
        initial: State,
        horizon: f64,
        dt0: f64,
        seed: u64,
        quantity: Quantity,
    ) -> Result<Problem, EnsembleError> {
        if !(dt0.is_finite() && dt0 > 0.0) {
            return Err(EnsembleError::Invalid(format!("--dt0 {dt0}: must be finite and > 0")));
        }
        let grid = TimeGrid::new(dt0, horizon, horizon).map_err(|_| {
            EnsembleError::Invalid(format!(
                "--dt0 {dt0}: --time {horizon} must be a whole number of steps of it"
            ))
        })?;
        let steps0 = grid.steps();
        assert_eq!(initial.vehicles(), model.vehicles(), "initial state of another model");
        let p0 = initial.speeds()[0];
        let uniform = State::uniform(&model, Some(p0)).ok().filter(|u| *u == initial).map(|_| p0);
        let noise = Noise::Gaussian;
        Ok(Problem { model, initial, horizon, dt0, steps0, seed, quantity, uniform, noise })
    }

    /// The problem under the increments of `noise` (`time.noise`; [`Problem::new`] is
    /// Gaussian): the fine path of sample s of level l draws what `phcf run` draws for replica
    /// s under the level seed, and the coarse path the coupled increments of
    /// [`phcf_core::coarse`] (see [`super::coupled_sample`]).
    pub fn with_noise(mut self, noise: Noise) -> Self {
        self.noise = noise;
        self
    }

    /// The law of the increments.
    pub fn noise(&self) -> Noise {
        self.noise
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// The initial state.
    pub fn initial(&self) -> &State {
        &self.initial
    }
    /// Some(p0) when the initial state is exactly [`State::uniform`] at speed p0 (then level 0
    /// runs in [`phcf_core::ReplicaGroup`]s, bit-identical to one sample at a time).
    pub fn uniform_start(&self) -> Option<f64> {
        self.uniform
    }
    /// T.
    pub fn horizon(&self) -> f64 {
        self.horizon
    }
    /// The seed of the level streams.
    pub fn seed(&self) -> u64 {
        self.seed
    }
    /// The quantity P.
    pub fn quantity(&self) -> Quantity {
        self.quantity
    }
    /// δt_l = δt_0/2^l.
    pub fn dt(&self, level: u32) -> f64 {
        self.dt0 / (1u64 << level) as f64
    }
    /// The fine steps of level l, (T/δt_0)·2^l.
    pub fn steps(&self, level: u32) -> u64 {
        self.steps0 << level
    }
}

/// Whether the paper's scheme at δt is numerically stable for `model` by phcf-theory (for a
/// nonlinear model: its linearisation at the uniform flow): every deviation mode j ≥ 1 that
/// decays in continuous time (max_k Re λ_{j,k} < 0) has a scheme matrix of spectral radius
/// ρ(M_j) < 1, and 0 < γδt < 2 when γ > 0 (the scheme's p̄ converges). Modes that grow in
/// continuous time (an unstable closed loop) grow under the scheme at any δt and are not asked
/// to decay. `None` when the model has no linearisation (a kink at the uniform gap).
pub fn step_is_stable(model: &Model, dt: f64) -> Option<bool> {
    let lin = if model.is_linear() { *model } else { model.linearised().ok()? };
    let lambda = continuous::eigenvalues(&lin);
    let s = euler_maruyama::stability(&lin, dt);
    let modes = (1..lin.vehicles()).all(|j| {
        let decays = lambda[j][0].re.max(lambda[j][1].re) < 0.0;
        !decays || s.spectral_radius[j] < 1.0
    });
    let gamma = lin.gamma();
    Some(modes && (gamma == 0.0 || gamma * dt < 2.0))
}

/// The default δt_0: the largest δt = h/m, m = 1, 2, …, 1024, with h the record interval (so
/// that δt divides every T that is a multiple of h) and δt ≤ T, at which [`step_is_stable`]
/// holds. `None` if there is none (or no linearisation).
pub fn default_dt0(model: &Model, record_every: f64, horizon: f64) -> Option<f64> {
    (1..=1024u32)
        .map(|m| record_every / f64::from(m))
        .filter(|&dt| dt <= horizon * (1.0 + 1e-12))
        .find(|&dt| step_is_stable(model, dt) == Some(true))
}

/// The time T and the step δt_0 of `phcf mlmc`, checked, with where δt_0 came from (`given` or
/// `default`): T (`time`, else `horizon`) must be a positive multiple of the record interval
/// `record_every`; a given δt_0 finite, > 0 and not unstable by [`step_is_stable`], else the
/// [`default_dt0`]. The errors name the flag (`--time`, `--dt0`).
pub fn time_and_dt0(
    model: &Model,
    record_every: f64,
    horizon: f64,
    time: Option<f64>,
    dt0: Option<f64>,
) -> Result<(f64, f64, &'static str), EnsembleError> {
    let (h, t) = (record_every, time.unwrap_or(horizon));
    let bad = |m: String| Err(EnsembleError::Invalid(m));
    let k = (t / h).round();
    if !(t.is_finite() && t > 0.0 && k >= 1.0 && (t / h - k).abs() <= 1e-9 * k) {
        return bad(format!("--time {t}: must be a positive multiple of time.record_every = {h}"));
    }
    match dt0 {
        Some(d) if !(d.is_finite() && d > 0.0) => bad(format!("--dt0 {d}: must be finite and > 0")),
        Some(d) if step_is_stable(model, d) == Some(false) => bad(format!(
            "--dt0 {d}: the scheme is unstable at this step by phcf-theory (a decaying mode or \
             the mean speed grows); must be smaller"
        )),
        Some(d) => Ok((t, d, "given")),
        None => match default_dt0(model, h, t) {
            Some(d) => Ok((t, d, "default")),
            None => bad(format!(
                "--dt0: no step record_every/m (m <= 1024) is stable by phcf-theory for this \
                 model; pass --dt0 (> 0, dividing --time {t})"
            )),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use phcf_core::Control;

    #[test]
    fn quantities_parse_and_name_themselves() {
        let q = Quantity::parse("mean_speed^2").unwrap();
        assert_eq!((q.observable, q.squared, q.name()), (0, true, "mean_speed^2".to_string()));
        assert_eq!(Quantity::parse("energy").unwrap().observable, 5);
        assert!(Quantity::parse("speed").unwrap_err().to_string().contains("--quantity speed"));
    }

    /// The stability of Euler–Maruyama at δt on Fig. 3's closed loop (α² = 0.25, β = γ = T = 1,
    /// N = 20), written out by hand, independently of phcf-theory: on the mode e_n = ω^{jn}
    /// (ω = e^{2πij/N}) A is ω − 1, Aᵀ is ω̄ − 1, AᵀA is μ = |1 − ω|², so the scheme
    /// p⁺ = p + δt(B_pq Δq + B_pp p), Δq⁺ = Δq + δt A p⁺ (B_pq = γ/T − α²(ω̄ − 1),
    /// B_pp = −βμ − γ) is the 2 × 2 matrix M_j = [[1 + δt²(ω − 1)B_pq, δt(ω − 1)(1 + δt B_pp)],
    /// [δt B_pq, 1 + δt B_pp]], its eigenvalues from the trace and determinant. A mode is asked
    /// to decay (ρ(M_j) < 1) iff both roots of λ² − B_pp λ − (ω − 1)B_pq have Re λ < 0.
    fn fig3_step_is_stable_by_hand(dt: f64) -> bool {
        use phcf_theory::Complex;
        let (a2, beta, gamma, c_gap) = (0.25, 1.0, 1.0, 1.0);
        let modes = (1..20).all(|j| {
            let w = Complex::from_polar(1.0, 2.0 * std::f64::consts::PI * j as f64 / 20.0);
            let mu = (1.0 - w).norm_sqr();
            let (bpq, bpp) = (c_gap - a2 * (w.conj() - 1.0), -(beta * mu + gamma));
            let s = (bpp * bpp + 4.0 * (w - 1.0) * bpq).sqrt();
            let decays = ((bpp + s) / 2.0).re < 0.0 && ((bpp - s) / 2.0).re < 0.0;
            let m = [
                [1.0 + dt * dt * (w - 1.0) * bpq, dt * (w - 1.0) * (1.0 + dt * bpp)],
                [dt * bpq, Complex::new(1.0 + dt * bpp, 0.0)],
            ];
            let (tr, det) = (m[0][0] + m[1][1], m[0][0] * m[1][1] - m[0][1] * m[1][0]);
            let d = (tr * tr / 4.0 - det).sqrt();
            let rho = (tr / 2.0 + d).norm().max((tr / 2.0 - d).norm());
            !decays || rho < 1.0
        });
        modes && gamma * dt < 2.0
    }

    #[test]
    fn default_step_of_the_seed_scenarios_and_an_unstable_step() {
        let closed = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
        let m = Model::new(20, 141.0, 0.5, 1.0, 1.0, closed).unwrap();
        // The hand-written stability limit is δt ≈ 0.361 (ρ(M_j) = 0.971 at 1/3, 2 at 1/2):
        // step_is_stable agrees with it across the limit, and with record interval 1 the
        // default δt_0 of the family 1/m is 1/3.
        for dt in [0.01, 0.1, 0.2, 0.3, 1.0 / 3.0, 0.35, 0.37, 0.4, 0.5, 1.0, 10.0] {
            let want = fig3_step_is_stable_by_hand(dt);
            assert_eq!(step_is_stable(&m, dt), Some(want), "δt = {dt}");
            assert_eq!(want, dt < 0.36, "δt = {dt}: the limit is not near 0.361");
        }
        assert_eq!(default_dt0(&m, 1.0, 4.0), Some(1.0 / 3.0));
        assert_eq!(default_dt0(&m, 0.1, 1.0), Some(0.1));
        assert_eq!(Quantity::parse("min_gap").unwrap().theory(&m, 1.0, 2.05), None);
        let v = Quantity::parse("mean_speed").unwrap().theory(&m, 1.0, 2.05).unwrap();
        assert!((v - 2.05).abs() < 1e-12, "E[p̄] stays at the uniform speed: {v}");
    }
}
