//! Estimators of the limit laws and divergence rates (seed, section 3), with standard errors
//! from the independence of replicas.
//!
//! Every replica contributes one value per estimator (a time average over the window
//! [stationary_from, horizon], a slope, or its final state); the estimate is the mean of
//! these values across replicas and its standard error the sample standard deviation over
//! √R. Replicas that diverge (a non-finite state) contribute to none of them and are counted;
//! so do replicas that collided under the log barrier (a gap reached its contact distance d).
//! The collision probability counts, over all replicas, those in which some gap fell below
//! the collision gap at some step before they stopped.

use crate::classes::{ClassStats, ClassTrace};
use crate::histogram::{Histogram, normal_cdf};
use crate::moments::Moments;
use phcf_core::State;
use phcf_theory::TheoryKind;

/// Bins of the probability-integral transform u = Φ((p̄(T) − E p̄(T))/sd) used for the KS
/// distance: D is evaluated at the bin edges, so it is within 2⁻¹⁶ of the exact statistic.
pub const KS_BINS: usize = 1 << 16;

/// The theory the estimators need while they accumulate, and beside which they are reported.
#[derive(Debug, Clone, PartialEq)]
pub struct Predictions {
    /// E p̄ at each record time (the scheme's exact mean).
    pub(crate) mean_speed: Vec<f64>,
    /// Var p̄ at the horizon (the scheme's exact value).
    pub(crate) final_mean_speed_variance: f64,
    /// sd of p_n − p̄ at the horizon.
    pub(crate) final_deviation_sd: f64,
    /// E Δq_n = L/N.
    pub(crate) gap_mean: f64,
    /// sd of Δq_n at the horizon.
    pub(crate) final_gap_sd: f64,
    /// The horizon.
    pub(crate) horizon: f64,
    /// Record times of the window, for the slope of log V.
    pub(crate) window_times: Vec<f64>,
    /// The limit of E p̄ (controlled regimes), as its window average (see [`Predictions::new`]).
    pub(crate) limit_mean_speed: Option<f64>,
    /// The limit of Var p̄ (controlled regimes), likewise.
    pub(crate) limit_mean_speed_variance: Option<f64>,
    /// The limit of E V (when the deviation process converges), likewise.
    pub(crate) limit_speed_variance: Option<f64>,
    /// The limit of E gap variance (when the deviation process converges), likewise.
    pub(crate) limit_gap_variance: Option<f64>,
    /// The asymptotic growth rate of V: 0 when the deviation process converges, the scheme's
    /// 2 max_j ln ρ(M_j) / δt when it diverges, None when marginal.
    pub(crate) growth_rate: Option<f64>,
    /// max Re λ over the modes j ≥ 1 (continuous time; None without a linearisation).
    pub(crate) max_re_lambda: Option<f64>,
    /// The verdict of the exact stability condition (None without a linearisation).
    pub(crate) stable: Option<bool>,
    /// The kind of the continuous-time values (`max_re_lambda`, `stable`): `exact` for a
    /// linear model, `linearised` otherwise, None without a linearisation.
    pub(crate) continuous_kind: Option<TheoryKind>,
    /// The kind of the scheme's values (the limits, the diffusion and the growth rate):
    /// `scheme` for a linear model, `linearised` otherwise, None without a linearisation.
    pub(crate) scheme_kind: Option<TheoryKind>,
    /// Why there is no theory (a kink of V at h*), if so.
    pub(crate) note: Option<String>,
    /// The phase speeds c_j in the road frame of the linear modes j = 1..=J (continuous time,
    /// of kind `continuous_kind`; see phcf_theory::waves::per_mode); empty without a linearisation.
    pub(crate) wave_speeds: Vec<f64>,
    /// The least-damped (or most unstable) linear mode j ≤ N/2 (phcf_theory::waves::dominant).
    pub(crate) wave_mode: Option<usize>,
    /// What the `wave_speed` estimator needs: the Fourier modes it follows.
    pub(crate) waves: WaveSetup,
    /// False under a discrete `time.noise`: the first-passage rows (`collision_probability`,
    /// `earliest_collision_time`) are then NaN, since bounded increments bias them beyond the
    /// weak order.
    pub(crate) gaussian_noise: bool,
}

/// Read access to the predictions.
impl Predictions {
    /// E p̄ at each record time (the scheme's exact mean).
    pub fn mean_speed(&self) -> &[f64] {
        &self.mean_speed
    }

    /// Var p̄ at the horizon (the scheme's exact value).
    pub fn final_mean_speed_variance(&self) -> f64 {
        self.final_mean_speed_variance
    }

    /// sd of p_n − p̄ at the horizon.
    pub fn final_deviation_sd(&self) -> f64 {
        self.final_deviation_sd
    }

    /// E Δq_n = L/N.
    pub fn gap_mean(&self) -> f64 {
        self.gap_mean
    }

    /// sd of Δq_n at the horizon.
    pub fn final_gap_sd(&self) -> f64 {
        self.final_gap_sd
    }

    /// The horizon.
    pub fn horizon(&self) -> f64 {
        self.horizon
    }

    /// Record times of the window, for the slope of log V.
    pub fn window_times(&self) -> &[f64] {
        &self.window_times
    }

    /// The limit of E p̄ (controlled regimes), as its window average (see [`Predictions::new`]).
    pub fn limit_mean_speed(&self) -> Option<f64> {
        self.limit_mean_speed
    }

    /// The limit of Var p̄ (controlled regimes), likewise.
    pub fn limit_mean_speed_variance(&self) -> Option<f64> {
        self.limit_mean_speed_variance
    }

    /// The limit of E V (when the deviation process converges), likewise.
    pub fn limit_speed_variance(&self) -> Option<f64> {
        self.limit_speed_variance
    }

    /// The limit of E gap variance (when the deviation process converges), likewise.
    pub fn limit_gap_variance(&self) -> Option<f64> {
        self.limit_gap_variance
    }

    /// The asymptotic growth rate of V: 0 when the deviation process converges, the scheme's
    /// 2 max_j ln ρ(M_j) / δt when it diverges, None when marginal.
    pub fn growth_rate(&self) -> Option<f64> {
        self.growth_rate
    }

    /// max Re λ over the modes j ≥ 1 (continuous time; None without a linearisation).
    pub fn max_re_lambda(&self) -> Option<f64> {
        self.max_re_lambda
    }

    /// The verdict of the exact stability condition (None without a linearisation).
    pub fn stable(&self) -> Option<bool> {
        self.stable
    }

    /// The kind of the continuous-time values (`max_re_lambda`, `stable`): `exact` for a
    /// linear model, `linearised` otherwise, None without a linearisation.
    pub fn continuous_kind(&self) -> Option<TheoryKind> {
        self.continuous_kind
    }

    /// The kind of the scheme's values (the limits, the diffusion and the growth rate):
    /// `scheme` for a linear model, `linearised` otherwise, None without a linearisation.
    pub fn scheme_kind(&self) -> Option<TheoryKind> {
        self.scheme_kind
    }

    /// Why there is no theory (a kink of V at h*), if so.
    pub fn note(&self) -> Option<&str> {
        self.note.as_deref()
    }

    /// The phase speeds c_j in the road frame of the linear modes j = 1..=J (continuous time,
    /// of kind `continuous_kind`; see phcf_theory::waves::per_mode); empty without a linearisation.
    pub fn wave_speeds(&self) -> &[f64] {
        &self.wave_speeds
    }

    /// The least-damped (or most unstable) linear mode j ≤ N/2 (phcf_theory::waves::dominant).
    pub fn wave_mode(&self) -> Option<usize> {
        self.wave_mode
    }

    /// What the `wave_speed` estimator needs: the Fourier modes it follows.
    pub fn waves(&self) -> &WaveSetup {
        &self.waves
    }
}

/// The Fourier modes j = 1, …, J of the speed deviations that the `wave_speed` estimator
/// follows, J = min(⌊N/2⌋, [`WAVE_MODES`]), and the constants of its conversion. Built by
/// [`WaveSetup::new`] only (the table follows from N and J); read through the accessors.
#[derive(Debug, Clone, PartialEq)]
pub struct WaveSetup {
    /// J, the number of modes followed.
    pub(crate) modes: usize,
    /// h* = L/N.
    pub(crate) gap: f64,
    /// N, the number of vehicles.
    pub(crate) vehicles: usize,
    /// cos(2πjn/N) and sin(2πjn/N) (ω^{−jn} = cos − i sin) for j = 1..=J and n = 0..N, eight
    /// modes side by side: at ((g N + n) 2 + c) 8 + m for mode j = 8g + m + 1, c = 0 for cos
    /// and 1 for sin (the last group padded with zeros), so that one vector operation
    /// advances eight modes' sums.
    pub(crate) table: Vec<f64>,
}

/// The most Fourier modes the `wave_speed` estimator follows (j = 1, …, 32): the cost per
/// record is N·J complex multiply-adds, so it stays a small fraction of the record_every·N
/// vehicle-steps between records on long rings. Stop-and-go waves on a ring are long waves.
pub const WAVE_MODES: usize = 32;

impl WaveSetup {
    /// The modes of a ring of `vehicles` vehicles with uniform gap `gap`.
    pub fn new(vehicles: usize, gap: f64) -> Self {
        let modes = (vehicles / 2).min(WAVE_MODES);
        // The angle of (j, n) from jn mod N, so that every row uses the same N angles: each
        // computed once, (sin, cos)(2π r/N) for r = jn mod N.
        let angles: Vec<(f64, f64)> = (0..vehicles)
            .map(|r| (2.0 * std::f64::consts::PI * r as f64 / vehicles as f64).sin_cos())
            .collect();
        let angle = |j: usize, n: usize| angles[(j * n) % vehicles];
        let table = crate::fourier::table(modes, vehicles, angle);
        WaveSetup { modes, gap, vehicles, table }
    }

    /// J, the number of modes followed.
    pub fn modes(&self) -> usize {
        self.modes
    }

    /// h* = L/N.
    pub fn gap(&self) -> f64 {
        self.gap
    }

    /// N, the number of vehicles.
    pub fn vehicles(&self) -> usize {
        self.vehicles
    }

    /// k_j = 2πj/N, the wave number of mode j per vehicle.
    pub fn k(&self, j: usize) -> f64 {
        2.0 * std::f64::consts::PI * j as f64 / self.vehicles as f64
    }
}

/// The per-replica bookkeeping during a replica's run.
#[derive(Debug, Clone)]
pub struct ReplicaTrace<'a> {
    p: &'a Predictions,
    window: usize,
    n: u64,
    mean_speed: f64,
    dev2: f64,
    speed_variance: f64,
    gap_variance: f64,
    log_v: f64,
    t_log_v: f64,
    diverged: Option<f64>,
    /// Per mode j = 1..=J: the previous ẑ_j (re, im), the sum of the phase increments
    /// arg(ẑ_j(t_k) conj ẑ_j(t_{k−1})) (the unwrapped phase change) and the sum of |ẑ_j|².
    wave: Vec<[f64; 4]>,
    collision: Option<f64>,
    collided: Option<f64>,
    /// The window sums of the class observables of a fleet.
    classes: ClassTrace,
}

impl<'a> ReplicaTrace<'a> {
    /// A trace whose window starts at record `window`.
    pub fn new(p: &'a Predictions, window: usize) -> Self {
        ReplicaTrace {
            p,
            window,
            n: 0,
            mean_speed: 0.0,
            dev2: 0.0,
            speed_variance: 0.0,
            gap_variance: 0.0,
            log_v: 0.0,
            t_log_v: 0.0,
            diverged: None,
            wave: vec![[0.0; 4]; p.waves.modes],
            collision: None,
            collided: None,
            classes: ClassTrace::default(),
        }
    }

    /// Takes the class observables `values` of record `record` (summed in the window).
    pub(crate) fn record_classes(&mut self, record: usize, values: &[f64]) {
        if record >= self.window {
            self.classes.record(values);
        }
    }

    /// Pushes the replica's window averages of the class observables into `stats` (none for a
    /// replica that diverged or collided).
    pub(crate) fn finish_classes(&self, stats: &mut ClassStats) {
        let counted = self.collided.is_none() && self.diverged.is_none();
        self.classes.finish(counted, stats);
    }

    /// Takes the observables of record `record` (time `t`) and the replica's state then.
    #[inline]
    pub fn record(&mut self, record: usize, t: f64, obs: &[f64; 6], state: &State) {
        let p = state.speeds();
        self.record_with(record, t, obs, |w, z| crate::fourier::modes(&w.table, p, obs[0], z));
    }

    /// [`ReplicaTrace::record`] with the Fourier modes (re ẑ_j, im ẑ_j), j = 1..=J, of the
    /// state's speed deviations written by `modes` into its second argument (called only for
    /// records in the window): for a caller that computes them for several replicas at once.
    #[inline]
    pub(crate) fn record_with(
        &mut self,
        record: usize,
        t: f64,
        obs: &[f64; 6],
        modes: impl FnOnce(&WaveSetup, &mut [[f64; 2]]),
    ) {
        if record < self.window {
            return;
        }
        let mut z = [[0.0f64; 2]; WAVE_MODES];
        let z = &mut z[..self.wave.len()];
        modes(&self.p.waves, z);
        self.record_waves(z);
        let [pbar, v, g, ..] = *obs;
        let d = pbar - self.p.mean_speed[record];
        self.n += 1;
        self.mean_speed += pbar;
        self.dev2 += d * d;
        self.speed_variance += v;
        self.gap_variance += g;
        let lv = v.ln();
        self.log_v += lv;
        self.t_log_v += t * lv;
    }

    /// The Fourier modes ẑ_j = Σ_n (p_n − p̄) ω^{−jn} of the speed deviations (the DFT of
    /// phcf-theory up to the factor N^{-1/2}; n from 0, which only shifts every phase by a
    /// constant; computed by `crate::fourier`), their phase increments since the last record
    /// and their power.
    fn record_waves(&mut self, z: &[[f64; 2]]) {
        let first = self.n == 0;
        for (acc, &[re, im]) in self.wave.iter_mut().zip(z.iter()) {
            if !first {
                // arg(ẑ conj ẑ_prev) ∈ (−π, π]: the phase change, unwrapped to the nearest turn.
                let (pr, pi) = (acc[0], acc[1]);
                acc[2] += (im * pr - re * pi).atan2(re * pr + im * pi);
            }
            acc[0] = re;
            acc[1] = im;
            acc[3] += re * re + im * im;
        }
    }

    /// Marks the replica as diverged at record time `t`.
    pub fn diverged(&mut self, t: f64) {
        self.diverged = Some(t);
    }

    /// Marks the first time `t` at which a gap of the replica fell below the collision gap.
    pub fn collision(&mut self, t: f64) {
        self.collision = Some(t);
    }

    /// Marks the replica as collided at time `t` (a gap reached the log barrier's contact
    /// distance: the step could not be continued; it contributes nothing from then on).
    pub fn collided(&mut self, t: f64) {
        self.collided = Some(t);
    }

    /// Adds the replica's values to `est`, given its final `state` (unused for a replica that
    /// diverged or collided).
    pub fn finish(self, state: &State, est: &mut Estimators) {
        est.replicas += 1;
        if let Some(t) = self.collision {
            est.collisions += 1;
            est.earliest_collision = est.earliest_collision.min(t);
        }
        if let Some(t) = self.collided {
            est.collided += 1;
            est.earliest_contact = est.earliest_contact.min(t);
            return;
        }
        if let Some(t) = self.diverged {
            est.diverged += 1;
            est.earliest_divergence = est.earliest_divergence.min(t);
            return;
        }
        let n = self.n as f64;
        est.window_mean_speed.push(self.mean_speed / n);
        est.window_mean_speed_dev2.push(self.dev2 / n);
        est.window_speed_variance.push(self.speed_variance / n);
        est.window_gap_variance.push(self.gap_variance / n);
        let times = &self.p.window_times;
        if times.len() >= 2 {
            let tbar = times.iter().sum::<f64>() / times.len() as f64;
            let stt: f64 = times.iter().map(|t| (t - tbar) * (t - tbar)).sum();
            est.log_v_slope.push((self.t_log_v - tbar * self.log_v) / stt);
            // Each mode's mean phase velocity (its unwrapped phase change over the window's
            // duration) in the road frame, and its mean power over the window.
            let duration = times[times.len() - 1] - times[0];
            for (j, a) in (1..).zip(&self.wave) {
                let omega = a[2] / duration;
                let c = self.mean_speed / n - self.p.waves.gap * omega / self.p.waves.k(j);
                est.wave_speed[j - 1].push(c);
                est.wave_power[j - 1].push(a[3] / n);
            }
        }
        let p = state.speeds();
        let pbar = p.iter().sum::<f64>() / p.len() as f64;
        let d = pbar - self.p.mean_speed[self.p.mean_speed.len() - 1];
        est.final_dev2.push(d * d);
        let u = normal_cdf(d / self.p.final_mean_speed_variance.sqrt());
        if u.is_finite() {
            est.ks[((u * KS_BINS as f64) as usize).min(KS_BINS - 1)] += 1;
        }
        est.hist_mean_speed.push(pbar);
        for (&pn, &g) in p.iter().zip(state.gaps()) {
            est.hist_deviation.push(pn - pbar);
            est.hist_gap.push(g);
        }
    }
}

/// The accumulators of the estimators, merged block by block in replica order.
///
/// The fields are closed to other crates (the replicas' traces and [`Estimators::merge`] keep
/// them consistent with one another); read them through the accessors of the same names.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimators {
    /// Per-replica window averages of p̄.
    pub(crate) window_mean_speed: Moments,
    /// Per-replica window averages of (p̄(t) − E p̄(t))².
    pub(crate) window_mean_speed_dev2: Moments,
    /// Per-replica window averages of V.
    pub(crate) window_speed_variance: Moments,
    /// Per-replica window averages of the gap variance.
    pub(crate) window_gap_variance: Moments,
    /// Per-replica least-squares slopes of log V over the window.
    pub(crate) log_v_slope: Moments,
    /// Per-replica (p̄(T) − E p̄(T))².
    pub(crate) final_dev2: Moments,
    /// Per mode j = 1..=J, per-replica road-frame phase speeds over the window.
    pub(crate) wave_speed: Vec<Moments>,
    /// Per mode j = 1..=J, per-replica window averages of |ẑ_j|² (the mode's power).
    pub(crate) wave_power: Vec<Moments>,
    /// Counts of Φ((p̄(T) − E p̄(T))/sd) in [`KS_BINS`] bins.
    pub(crate) ks: Vec<u32>,
    /// The final-time p̄.
    pub(crate) hist_mean_speed: Histogram,
    /// The final-time p_n − p̄, all vehicles.
    pub(crate) hist_deviation: Histogram,
    /// The final-time gaps, all vehicles.
    pub(crate) hist_gap: Histogram,
    /// The number of replicas that diverged.
    pub(crate) diverged: u64,
    /// The earliest record time at which one was seen non-finite (+∞ if none).
    pub(crate) earliest_divergence: f64,
    /// The number of replicas finished (diverged and collided ones included).
    pub(crate) replicas: u64,
    /// The number of replicas in which some gap fell below the collision gap at some step.
    pub(crate) collisions: u64,
    /// The earliest time of such a step (+∞ if none).
    pub(crate) earliest_collision: f64,
    /// The number of replicas that collided under the log barrier (stopped at a contact).
    pub(crate) collided: u64,
    /// The earliest time of a contact (+∞ if none).
    pub(crate) earliest_contact: f64,
}

/// Read access to the accumulators.
impl Estimators {
    /// Per-replica window averages of p̄.
    pub fn window_mean_speed(&self) -> &Moments {
        &self.window_mean_speed
    }

    /// Per-replica window averages of (p̄(t) − E p̄(t))².
    pub fn window_mean_speed_dev2(&self) -> &Moments {
        &self.window_mean_speed_dev2
    }

    /// Per-replica window averages of V.
    pub fn window_speed_variance(&self) -> &Moments {
        &self.window_speed_variance
    }

    /// Per-replica window averages of the gap variance.
    pub fn window_gap_variance(&self) -> &Moments {
        &self.window_gap_variance
    }

    /// Per-replica least-squares slopes of log V over the window.
    pub fn log_v_slope(&self) -> &Moments {
        &self.log_v_slope
    }

    /// Per-replica (p̄(T) − E p̄(T))².
    pub fn final_dev2(&self) -> &Moments {
        &self.final_dev2
    }

    /// Per mode j = 1..=J, per-replica road-frame phase speeds over the window.
    pub fn wave_speed(&self) -> &[Moments] {
        &self.wave_speed
    }

    /// Per mode j = 1..=J, per-replica window averages of |ẑ_j|² (the mode's power).
    pub fn wave_power(&self) -> &[Moments] {
        &self.wave_power
    }

    /// Counts of Φ((p̄(T) − E p̄(T))/sd) in [`KS_BINS`] bins.
    pub fn ks(&self) -> &[u32] {
        &self.ks
    }

    /// The final-time p̄.
    pub fn hist_mean_speed(&self) -> &Histogram {
        &self.hist_mean_speed
    }

    /// The final-time p_n − p̄, all vehicles.
    pub fn hist_deviation(&self) -> &Histogram {
        &self.hist_deviation
    }

    /// The final-time gaps, all vehicles.
    pub fn hist_gap(&self) -> &Histogram {
        &self.hist_gap
    }

    /// The number of replicas that diverged.
    pub fn diverged(&self) -> u64 {
        self.diverged
    }

    /// The earliest record time at which one was seen non-finite (+∞ if none).
    pub fn earliest_divergence(&self) -> f64 {
        self.earliest_divergence
    }

    /// The number of replicas finished (diverged and collided ones included).
    pub fn replicas(&self) -> u64 {
        self.replicas
    }

    /// The number of replicas in which some gap fell below the collision gap at some step.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// The earliest time of such a step (+∞ if none).
    pub fn earliest_collision(&self) -> f64 {
        self.earliest_collision
    }

    /// The number of replicas that collided under the log barrier (stopped at a contact).
    pub fn collided(&self) -> u64 {
        self.collided
    }

    /// The earliest time of a contact (+∞ if none).
    pub fn earliest_contact(&self) -> f64 {
        self.earliest_contact
    }
}

impl Estimators {
    /// Empty accumulators with the histogram bins of `p`.
    pub fn new(p: &Predictions) -> Self {
        let last = p.mean_speed[p.mean_speed.len() - 1];
        Estimators {
            window_mean_speed: Moments::default(),
            window_mean_speed_dev2: Moments::default(),
            window_speed_variance: Moments::default(),
            window_gap_variance: Moments::default(),
            log_v_slope: Moments::default(),
            final_dev2: Moments::default(),
            wave_speed: vec![Moments::default(); p.waves.modes],
            wave_power: vec![Moments::default(); p.waves.modes],
            ks: vec![0; KS_BINS],
            hist_mean_speed: Histogram::new(last, p.final_mean_speed_variance.sqrt()),
            hist_deviation: Histogram::new(0.0, p.final_deviation_sd),
            hist_gap: Histogram::new(p.gap_mean, p.final_gap_sd),
            diverged: 0,
            earliest_divergence: f64::INFINITY,
            replicas: 0,
            collisions: 0,
            earliest_collision: f64::INFINITY,
            collided: 0,
            earliest_contact: f64::INFINITY,
        }
    }

    /// Folds in the accumulators of the next block.
    pub fn merge(&mut self, o: &Estimators) {
        self.window_mean_speed.merge(&o.window_mean_speed);
        self.window_mean_speed_dev2.merge(&o.window_mean_speed_dev2);
        self.window_speed_variance.merge(&o.window_speed_variance);
        self.window_gap_variance.merge(&o.window_gap_variance);
        self.log_v_slope.merge(&o.log_v_slope);
        self.final_dev2.merge(&o.final_dev2);
        for (a, b) in self.wave_speed.iter_mut().zip(&o.wave_speed) {
            a.merge(b);
        }
        for (a, b) in self.wave_power.iter_mut().zip(&o.wave_power) {
            a.merge(b);
        }
        for (a, b) in self.ks.iter_mut().zip(&o.ks) {
            *a += b;
        }
        self.hist_mean_speed.merge(&o.hist_mean_speed);
        self.hist_deviation.merge(&o.hist_deviation);
        self.hist_gap.merge(&o.hist_gap);
        self.diverged += o.diverged;
        self.earliest_divergence = self.earliest_divergence.min(o.earliest_divergence);
        self.replicas += o.replicas;
        self.collisions += o.collisions;
        self.earliest_collision = self.earliest_collision.min(o.earliest_collision);
        self.collided += o.collided;
        self.earliest_contact = self.earliest_contact.min(o.earliest_contact);
    }

    /// The collision probability: the fraction of replicas with a collision, and its binomial
    /// standard error √(p(1 − p)/R) (NaN without replicas).
    pub fn collision_probability(&self) -> (f64, f64) {
        let r = self.replicas as f64;
        let p = self.collisions as f64 / r;
        (p, (p * (1.0 - p) / r).sqrt())
    }

    /// j*, the Fourier mode of the largest mean power across replicas (the smallest such j), or
    /// None without modes or replicas.
    pub fn dominant_wave_mode(&self) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (j, m) in (1..).zip(&self.wave_power) {
            if m.count > 0 && best.is_none_or(|(_, p)| m.mean() > p) {
                best = Some((j, m.mean()));
            }
        }
        best.map(|(j, _)| j)
    }

    /// The KS distance sup_u |F_R(u) − u| of the transformed final p̄, at the bin edges.
    pub fn ks_distance(&self) -> (f64, u64) {
        let n: u64 = self.ks.iter().map(|&c| u64::from(c)).sum();
        let mut cum = 0u64;
        let mut d = 0.0f64;
        for (i, &c) in self.ks.iter().enumerate() {
            let lo = i as f64 / KS_BINS as f64;
            d = d.max((cum as f64 / n as f64 - lo).abs());
            cum += u64::from(c);
            let hi = (i + 1) as f64 / KS_BINS as f64;
            d = d.max((cum as f64 / n as f64 - hi).abs());
        }
        (d, n)
    }
}

/// One row of `summary.parquet`.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryRow {
    /// The name of the quantity.
    pub quantity: &'static str,
    /// The estimate.
    pub estimate: f64,
    /// Its standard error (for `mean_speed_ks`: the critical value at α = 0.01).
    pub std_error: f64,
    /// The theoretical value, if any.
    pub theory: Option<f64>,
    /// (estimate − theory) / std_error, if theory exists.
    pub z: Option<f64>,
    /// What the theory value is (`exact`, `scheme`, `linearised`); None where there is none.
    pub theory_kind: Option<TheoryKind>,
}

fn row(
    quantity: &'static str,
    m: &Moments,
    scale: f64,
    theory: Option<f64>,
    kind: Option<TheoryKind>,
) -> SummaryRow {
    let (estimate, std_error) = (m.mean() * scale, m.std_error() * scale);
    let theory = kind.and(theory);
    let z = theory.map(|t| (estimate - t) / std_error);
    SummaryRow { quantity, estimate, std_error, theory, z, theory_kind: theory.and(kind) }
}

/// A row whose estimate is the theory itself (a verdict of the model, not estimated), or NaN
/// without a theory.
fn fixed(quantity: &'static str, value: Option<f64>, kind: Option<TheoryKind>) -> SummaryRow {
    let theory = kind.and(value);
    SummaryRow {
        quantity,
        estimate: theory.unwrap_or(f64::NAN),
        std_error: 0.0,
        theory,
        z: None,
        theory_kind: theory.and(kind),
    }
}

/// A row without theory.
fn bare(quantity: &'static str, estimate: f64, std_error: f64) -> SummaryRow {
    SummaryRow { quantity, estimate, std_error, theory: None, z: None, theory_kind: None }
}

/// The asymptotic critical value of the Kolmogorov distribution at α = 0.01,
/// √(ln(2/α)/2) = 1.6276; the test rejects when D > 1.6276/√R.
pub const KS_CRITICAL_001: f64 = 1.627_624_076_870_7;

/// The rows of `summary.parquet`, in a fixed order.
pub fn summary(est: &Estimators, p: &Predictions) -> Vec<SummaryRow> {
    let k = p.scheme_kind;
    let mut rows = vec![
        row("mean_speed_limit_mean", &est.window_mean_speed, 1.0, p.limit_mean_speed, k),
        row(
            "mean_speed_limit_variance",
            &est.window_mean_speed_dev2,
            1.0,
            p.limit_mean_speed_variance,
            k,
        ),
        row(
            "speed_variance_limit_mean",
            &est.window_speed_variance,
            1.0,
            p.limit_speed_variance,
            k,
        ),
        row("gap_variance_limit_mean", &est.window_gap_variance, 1.0, p.limit_gap_variance, k),
        row(
            "mean_speed_diffusion",
            &est.final_dev2,
            1.0 / p.horizon,
            Some(p.final_mean_speed_variance / p.horizon),
            k,
        ),
        row("speed_variance_growth_rate", &est.log_v_slope, 1.0, p.growth_rate, k),
    ];
    let (d, n) = est.ks_distance();
    let ks = if n > 0 { d } else { f64::NAN };
    rows.push(bare("mean_speed_ks", ks, KS_CRITICAL_001 / (n as f64).sqrt()));
    rows.push(fixed("max_re_lambda", p.max_re_lambda, p.continuous_kind));
    let stable = p.stable.map(|s| if s { 1.0 } else { 0.0 });
    rows.push(fixed("stable", stable, p.continuous_kind));
    rows.push(bare("diverged_replicas", est.diverged as f64, 0.0));
    let earliest = if est.diverged > 0 { est.earliest_divergence } else { f64::NAN };
    rows.push(bare("earliest_divergence_time", earliest, 0.0));
    // The wave: the mode of the largest mean power over the replicas and the window, j*; the
    // mean across replicas of its phase speed, beside the linear theory c_{j*} of that mode.
    // `wave_mode` is j*, beside the theory's least-damped mode.
    let kind = p.continuous_kind;
    let j = est.dominant_wave_mode();
    let empty = Moments::default();
    let speed = j.map_or(&empty, |j| &est.wave_speed[j - 1]);
    let theory = j.and_then(|j| p.wave_speeds.get(j - 1).copied());
    rows.push(row("wave_speed", speed, 1.0, theory, kind));
    let estimate = j.map_or(f64::NAN, |j| j as f64);
    let theory = kind.and(p.wave_mode.map(|m| m as f64));
    let theory_kind = theory.and(kind);
    rows.push(SummaryRow {
        quantity: "wave_mode",
        estimate,
        std_error: 0.0,
        theory,
        z: None,
        theory_kind,
    });
    let (prob, se) = est.collision_probability();
    let earliest = if est.collisions > 0 { est.earliest_collision } else { f64::NAN };
    let first_passages =
        [bare("collision_probability", prob, se), bare("earliest_collision_time", earliest, 0.0)];
    // First passages below a gap: under bounded (discrete) increments not covered by the weak
    // order, so not estimated (README, "The noise"); the count of stopped replicas is a fact
    // of the run and stays.
    let na = |r: SummaryRow| SummaryRow { estimate: f64::NAN, std_error: f64::NAN, ..r };
    rows.extend(first_passages.map(|r| if p.gaussian_noise { r } else { na(r) }));
    rows.push(bare("collided_replicas", est.collided as f64, 0.0));
    rows
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::Ensemble;
    use phcf_core::{Observables, TimeGrid};

    /// A wave of mode j moving at road speed c past vehicles that drive at p*: vehicle n is at
    /// x_n = n h + p* t and its speed is p* + A cos(K(x_n − c t)), K = 2πj/L. The estimator must
    /// return c (the sign convention of phcf_theory's waves) and find the mode of most power.
    #[test]
    fn wave_speed_of_a_synthetic_travelling_wave_is_its_road_speed() {
        let model = crate::fixtures::fig3();
        let grid = TimeGrid::new(0.1, 20.0, 0.1).unwrap();
        let ens = Ensemble::new(model, grid, 1, 1).unwrap().with_stationary_from(5.0);
        let p = Predictions::new(&ens);
        let (n, h, pstar) = (20usize, 7.05, 2.05);
        for (waves, want_mode, want) in [
            (vec![(1usize, 0.7, -4.2)], 1, -4.2),
            (vec![(1, 0.2, -4.2), (3, 0.9, 3.5)], 3, 3.5),
            (vec![(2, 0.5, 2.05 + 30.0)], 2, 32.05),
        ] {
            let mut trace = ReplicaTrace::new(&p, ens.window_start());
            let mut state = State::uniform(&model, None).unwrap();
            for record in 0..grid.records() {
                let t = grid.record_time(record);
                let speeds = (0..n)
                    .map(|v| {
                        let x = v as f64 * h + pstar * t;
                        let k = |j: usize| 2.0 * std::f64::consts::PI * j as f64 / 141.0;
                        pstar
                            + waves
                                .iter()
                                .map(|&(j, a, c)| a * (k(j) * (x - c * t)).cos())
                                .sum::<f64>()
                    })
                    .collect();
                state = State::from_parts(vec![h; n], speeds, 0.0);
                let obs = Observables::of(&model, &state).to_array();
                trace.record(record, t, &obs, &state);
            }
            let mut est = Estimators::new(&p);
            trace.finish(&state, &mut est);
            assert_eq!(est.dominant_wave_mode(), Some(want_mode));
            let got = est.wave_speed[want_mode - 1].mean();
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
    }
}
