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

use crate::histogram::{Histogram, normal_cdf};
use crate::moments::Moments;
use phcf_core::State;

/// Bins of the probability-integral transform u = Φ((p̄(T) − E p̄(T))/sd) used for the KS
/// distance: D is evaluated at the bin edges, so it is within 2⁻¹⁶ of the exact statistic.
pub const KS_BINS: usize = 1 << 16;

/// The theory the estimators need while they accumulate, and beside which they are reported.
#[derive(Debug, Clone, PartialEq)]
pub struct Predictions {
    /// E p̄ at each record time (the scheme's exact mean).
    pub mean_speed: Vec<f64>,
    /// Var p̄ at the horizon (the scheme's exact value).
    pub final_mean_speed_variance: f64,
    /// sd of p_n − p̄ at the horizon.
    pub final_deviation_sd: f64,
    /// E Δq_n = L/N.
    pub gap_mean: f64,
    /// sd of Δq_n at the horizon.
    pub final_gap_sd: f64,
    /// The horizon.
    pub horizon: f64,
    /// Record times of the window, for the slope of log V.
    pub window_times: Vec<f64>,
    /// The limit of E p̄ (controlled regimes), as its window average (see [`Predictions::new`]).
    pub limit_mean_speed: Option<f64>,
    /// The limit of Var p̄ (controlled regimes), likewise.
    pub limit_mean_speed_variance: Option<f64>,
    /// The limit of E V (when the deviation process converges), likewise.
    pub limit_speed_variance: Option<f64>,
    /// The limit of E gap variance (when the deviation process converges), likewise.
    pub limit_gap_variance: Option<f64>,
    /// The asymptotic growth rate of V: 0 when the deviation process converges, the scheme's
    /// 2 max_j ln ρ(M_j) / δt when it diverges, None when marginal.
    pub growth_rate: Option<f64>,
    /// max Re λ over the modes j ≥ 1 (continuous time).
    pub max_re_lambda: f64,
    /// The verdict of the exact stability condition.
    pub stable: bool,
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
    collision: Option<f64>,
    collided: Option<f64>,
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
            collision: None,
            collided: None,
        }
    }

    /// Takes the observables of record `record` (time `t`).
    #[inline]
    pub fn record(&mut self, record: usize, t: f64, obs: &[f64; 6]) {
        if record < self.window {
            return;
        }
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
#[derive(Debug, Clone, PartialEq)]
pub struct Estimators {
    /// Per-replica window averages of p̄.
    pub window_mean_speed: Moments,
    /// Per-replica window averages of (p̄(t) − E p̄(t))².
    pub window_mean_speed_dev2: Moments,
    /// Per-replica window averages of V.
    pub window_speed_variance: Moments,
    /// Per-replica window averages of the gap variance.
    pub window_gap_variance: Moments,
    /// Per-replica least-squares slopes of log V over the window.
    pub log_v_slope: Moments,
    /// Per-replica (p̄(T) − E p̄(T))².
    pub final_dev2: Moments,
    /// Counts of Φ((p̄(T) − E p̄(T))/sd) in [`KS_BINS`] bins.
    pub ks: Vec<u32>,
    /// The final-time p̄.
    pub hist_mean_speed: Histogram,
    /// The final-time p_n − p̄, all vehicles.
    pub hist_deviation: Histogram,
    /// The final-time gaps, all vehicles.
    pub hist_gap: Histogram,
    /// The number of replicas that diverged.
    pub diverged: u64,
    /// The earliest record time at which one was seen non-finite (+∞ if none).
    pub earliest_divergence: f64,
    /// The number of replicas finished (diverged and collided ones included).
    pub replicas: u64,
    /// The number of replicas in which some gap fell below the collision gap at some step.
    pub collisions: u64,
    /// The earliest time of such a step (+∞ if none).
    pub earliest_collision: f64,
    /// The number of replicas that collided under the log barrier (stopped at a contact).
    pub collided: u64,
    /// The earliest time of a contact (+∞ if none).
    pub earliest_contact: f64,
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
}

fn row(quantity: &'static str, m: &Moments, scale: f64, theory: Option<f64>) -> SummaryRow {
    let (estimate, std_error) = (m.mean() * scale, m.std_error() * scale);
    let z = theory.map(|t| (estimate - t) / std_error);
    SummaryRow { quantity, estimate, std_error, theory, z }
}

fn fixed(quantity: &'static str, value: f64) -> SummaryRow {
    SummaryRow { quantity, estimate: value, std_error: 0.0, theory: Some(value), z: None }
}

/// The asymptotic critical value of the Kolmogorov distribution at α = 0.01,
/// √(ln(2/α)/2) = 1.6276; the test rejects when D > 1.6276/√R.
pub const KS_CRITICAL_001: f64 = 1.627_624_076_870_7;

/// The rows of `summary.parquet`, in a fixed order.
pub fn summary(est: &Estimators, p: &Predictions) -> Vec<SummaryRow> {
    let mut rows = vec![
        row("mean_speed_limit_mean", &est.window_mean_speed, 1.0, p.limit_mean_speed),
        row(
            "mean_speed_limit_variance",
            &est.window_mean_speed_dev2,
            1.0,
            p.limit_mean_speed_variance,
        ),
        row("speed_variance_limit_mean", &est.window_speed_variance, 1.0, p.limit_speed_variance),
        row("gap_variance_limit_mean", &est.window_gap_variance, 1.0, p.limit_gap_variance),
        row(
            "mean_speed_diffusion",
            &est.final_dev2,
            1.0 / p.horizon,
            Some(p.final_mean_speed_variance / p.horizon),
        ),
        row("speed_variance_growth_rate", &est.log_v_slope, 1.0, p.growth_rate),
    ];
    let (d, n) = est.ks_distance();
    rows.push(SummaryRow {
        quantity: "mean_speed_ks",
        estimate: if n > 0 { d } else { f64::NAN },
        std_error: KS_CRITICAL_001 / (n as f64).sqrt(),
        theory: None,
        z: None,
    });
    rows.push(fixed("max_re_lambda", p.max_re_lambda));
    rows.push(fixed("stable", if p.stable { 1.0 } else { 0.0 }));
    rows.push(SummaryRow {
        quantity: "diverged_replicas",
        estimate: est.diverged as f64,
        std_error: 0.0,
        theory: None,
        z: None,
    });
    rows.push(SummaryRow {
        quantity: "earliest_divergence_time",
        estimate: if est.diverged > 0 { est.earliest_divergence } else { f64::NAN },
        std_error: 0.0,
        theory: None,
        z: None,
    });
    let (p, se) = est.collision_probability();
    rows.push(SummaryRow {
        quantity: "collision_probability",
        estimate: p,
        std_error: se,
        theory: None,
        z: None,
    });
    rows.push(SummaryRow {
        quantity: "earliest_collision_time",
        estimate: if est.collisions > 0 { est.earliest_collision } else { f64::NAN },
        std_error: 0.0,
        theory: None,
        z: None,
    });
    rows.push(SummaryRow {
        quantity: "collided_replicas",
        estimate: est.collided as f64,
        std_error: 0.0,
        theory: None,
        z: None,
    });
    rows
}
