//! Transient moments from the uniform start (all gaps L/N, all speeds p0), [`Transient`]: the
//! exact moment recursion of an integrator's one-step map, step by step ([`Recursion`], used by
//! [`crate::euler_maruyama::transient`] and [`crate::baoab::transient`]); the continuous-time
//! moments at given times are [`crate::continuous::transient`].

use crate::modes::ModeMatrix;
use crate::moments::Moments;
use crate::parallel::{Snapshots, map_modes, parallel, window};
use phcf_core::{Model, TimeGrid};
use rayon::prelude::*;

/// Expected observables at a sequence of times, one element per time.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Transient {
    /// The times t.
    pub times: Vec<f64>,
    /// E[p̄(t)].
    pub mean_speed: Vec<f64>,
    /// Var[p̄(t)].
    pub mean_speed_variance: Vec<f64>,
    /// E\[V(t)\].
    pub speed_variance: Vec<f64>,
    /// E\[G(t)\].
    pub gap_variance: Vec<f64>,
    /// E\[H/N(t)\].
    pub energy: Vec<f64>,
    /// Var(p_1(t)) (the same for every vehicle).
    pub vehicle_speed_variance: Vec<f64>,
    /// Var(p_n(t) − p̄(t)).
    pub relative_speed_variance: Vec<f64>,
    /// Var(Δq_n(t)).
    pub vehicle_gap_variance: Vec<f64>,
}

impl Transient {
    pub(crate) fn push(&mut self, model: &Model, t: f64, m: &Moments) {
        self.push_row(t, row(model, m));
    }

    pub(crate) fn push_row(&mut self, t: f64, r: [f64; 8]) {
        self.times.push(t);
        self.mean_speed.push(r[0]);
        self.mean_speed_variance.push(r[1]);
        self.speed_variance.push(r[2]);
        self.gap_variance.push(r[3]);
        self.energy.push(r[4]);
        self.vehicle_speed_variance.push(r[5]);
        self.relative_speed_variance.push(r[6]);
        self.vehicle_gap_variance.push(r[7]);
    }
}

/// The observables of one time, in the order of [`Transient`]'s fields after `times`.
pub(crate) fn row(model: &Model, m: &Moments) -> [f64; 8] {
    [
        m.mean_speed,
        m.mean_speed_variance,
        m.speed_variance(),
        m.gap_variance(),
        m.energy(model),
        m.vehicle_speed_variance(),
        m.relative_speed_variance(),
        m.vehicle_gap_variance(),
    ]
}

/// The modes j = 1, …, ⌊N/2⌋ are computed; mode N − j is their exact conjugate, because
/// M_{N−j} = conj(M_j), Q_{N−j} = conj(Q_j) (and B likewise) hold exactly in floating point
/// (see `modes::wave`) and conjugation commutes with every arithmetic operation.
pub(crate) fn half(n: usize) -> std::ops::RangeInclusive<usize> {
    1..=n / 2
}

pub(crate) fn expand(n: usize, half: &[ModeMatrix]) -> Vec<ModeMatrix> {
    (1..n)
        .map(|j| if j <= n / 2 { half[j - 1] } else { half[n - j - 1].map(|z| z.conj()) })
        .collect()
}

/// How E p̄ and Var p̄ advance by one step of an integrator (the mean speed decouples from the
/// deviation modes).
#[derive(Debug, Clone, Copy)]
pub(crate) enum MeanStep {
    /// Euler–Maruyama (the paper's scheme), p̄⁺ = p̄ + δt(c0 + c_gap L/N − γp̄) + σ√δt mean(ξ):
    /// m⁺ = m + δt(c0 + c_gap L/N − γm), v⁺ = (1 − γδt)² v + σ²δt/N.
    EulerMaruyama { dt: f64 },
    /// An exact Ornstein–Uhlenbeck step (BAOAB's O): m⁺ = p* + e^{−γδt}(m − p*),
    /// v⁺ = e^{−2γδt} v + `fresh`.
    Ou { decay: f64, target: f64, fresh: f64 },
}

/// The exact moment recursion of an integrator's one-step map from the uniform start: E p̄ and
/// Var p̄ by [`MeanStep`], and every mode j = 1, …, ⌊N/2⌋ by P_j⁺ = M_j P_j M_j* + Q_j
/// ([`step_mode`]).
pub(crate) struct Recursion<'a> {
    model: &'a Model,
    mean: f64,
    var: f64,
    mean_step: MeanStep,
    /// (M_j, Q_j) of the modes 1..=N/2.
    maps: Vec<(ModeMatrix, ModeMatrix)>,
    /// P_j of the modes 1..=N/2 after the steps so far.
    cov: Vec<ModeMatrix>,
}

impl<'a> Recursion<'a> {
    /// The recursion from the uniform start at speed p0 (every P_j = 0).
    pub(crate) fn new(
        model: &'a Model,
        p0: f64,
        mean_step: MeanStep,
        maps: Vec<(ModeMatrix, ModeMatrix)>,
    ) -> Self {
        let cov = vec![ModeMatrix::zeros(); maps.len()];
        Recursion { model, mean: p0, var: 0.0, mean_step, maps, cov }
    }

    /// Advances E p̄ and Var p̄ by one step.
    pub(crate) fn step_mean(&mut self) {
        match self.mean_step {
            MeanStep::EulerMaruyama { dt } => {
                let d = self.model.drift();
                let n = self.model.vehicles() as f64;
                let s2 = self.model.sigma() * self.model.sigma();
                let a = 1.0 - d.gamma * dt;
                self.mean += dt * (d.c0 + d.c_gap * self.model.mean_gap() - d.gamma * self.mean);
                self.var = a * a * self.var + s2 * dt / n;
            }
            MeanStep::Ou { decay, target, fresh } => {
                self.mean = target + decay * (self.mean - target);
                self.var = decay * decay * self.var + fresh;
            }
        }
    }

    /// (E p̄, Var p̄) after the steps so far.
    pub(crate) fn mean(&self) -> (f64, f64) {
        (self.mean, self.var)
    }

    /// The maps (M_j, Q_j) of the modes 1..=N/2 and their covariances P_j after the steps so
    /// far.
    pub(crate) fn modes(&mut self) -> (&[(ModeMatrix, ModeMatrix)], &mut [ModeMatrix]) {
        (&self.maps, &mut self.cov)
    }

    /// Advances the moments by one step.
    pub(crate) fn step(&mut self) {
        self.step_mean();
        for (p, mq) in self.cov.iter_mut().zip(&self.maps) {
            step_mode(p, mq);
        }
    }

    /// The moments after the steps so far.
    pub(crate) fn moments(&self) -> Moments {
        moments_of(self.model.vehicles(), self.mean(), &self.cov)
    }
}

/// One step of the moment recursion of one mode: P⁺ = M P M* + Q.
#[inline(always)]
pub(crate) fn step_mode(p: &mut ModeMatrix, (m, q): &(ModeMatrix, ModeMatrix)) {
    *p = m * *p * m.adjoint() + q;
}

/// The moments of E p̄, Var p̄ = `mean` and the half modes `cov` (modes 1..=N/2).
pub(crate) fn moments_of(n: usize, mean: (f64, f64), cov: &[ModeMatrix]) -> Moments {
    Moments { mean_speed: mean.0, mean_speed_variance: mean.1, modes: expand(n, cov) }
}

/// The moments of `r` after `steps` steps.
pub(crate) fn after_steps(mut r: Recursion<'_>, steps: u64) -> Moments {
    for _ in 0..steps {
        r.step();
    }
    r.moments()
}

/// The expected observables of `r` at every record time of `grid` (t = 0 included): on the
/// threads of the current pool for long rings ([`parallel`]), else step by step on this one,
/// with the same bits.
pub(crate) fn at_records(model: &Model, grid: &TimeGrid, r: Recursion<'_>) -> Transient {
    if parallel(model.vehicles() / 2) {
        at_records_windowed(model, grid, r, window(model.vehicles()))
    } else {
        at_records_sequential(model, grid, r)
    }
}

/// [`at_records`] on one thread: every step advances E p̄, Var p̄ and every mode.
pub(crate) fn at_records_sequential(
    model: &Model,
    grid: &TimeGrid,
    mut r: Recursion<'_>,
) -> Transient {
    let mut out = Transient::default();
    out.push(model, 0.0, &r.moments());
    for record in 1..grid.records() {
        for _ in 0..grid.record_every() {
            r.step();
        }
        out.push(model, grid.record_time(record), &r.moments());
    }
    out
}

/// [`at_records`] by windows of records: chunks of [`CHUNK`] modes advance in parallel through
/// the window's steps (each mode its own steps in order, as in [`at_records_sequential`]),
/// keeping each mode's covariance at the window's record times; then E p̄ and Var p̄ step on
/// this thread, and each record's moments are built from its snapshots (the sums over modes in
/// mode order, as before). The same operations on every value, so the same bits. `max_window`
/// records at most per window (≥ 1).
pub(crate) fn at_records_windowed(
    model: &Model,
    grid: &TimeGrid,
    r: Recursion<'_>,
    max_window: usize,
) -> Transient {
    windowed(model, grid, r, max_window, None)
}

/// The moments at every record time of `grid` as [`at_records`], each mode jumping from record
/// to record with its S-step map (S = `grid.record_every()`, [`jump`]) instead of stepping S
/// times (`analysis.transient = "per-record"`): O(N/2 · (S + records)) operations instead of
/// O(N/2 · S · records), with their own rounding. E p̄ and Var p̄ still step (O(1) a step).
/// On the threads of the current pool; the same bits for any thread count.
pub(crate) fn at_records_per_record(model: &Model, grid: &TimeGrid, r: Recursion<'_>) -> Transient {
    let every = grid.record_every();
    let jumps = map_modes(r.maps.len(), |j| jump(&r.maps[j], every));
    windowed(model, grid, r, window(model.vehicles()), Some(&jumps))
}

/// The S-step map of one mode: P after S steps of P⁺ = M P M* + Q is M^S P M^S* + Q^(S),
/// with M^S = M·M⋯M and Q^(S) = Σ_{i<S} M^i Q M^{i*}, accumulated by the recursion itself from
/// P = 0 (so Q^(S) is the mode's covariance S steps after a deterministic start).
pub(crate) fn jump(mq: &(ModeMatrix, ModeMatrix), steps: u64) -> (ModeMatrix, ModeMatrix) {
    let (mut power, mut cov) = (ModeMatrix::identity(), ModeMatrix::zeros());
    for _ in 0..steps {
        power = mq.0 * power;
        step_mode(&mut cov, mq);
    }
    (power, cov)
}

/// [`at_records_windowed`], or with `jumps` each mode's one jump per record
/// ([`at_records_per_record`]).
fn windowed(
    model: &Model,
    grid: &TimeGrid,
    mut r: Recursion<'_>,
    max_window: usize,
    jumps: Option<&[(ModeMatrix, ModeMatrix)]>,
) -> Transient {
    let n = model.vehicles();
    let every = grid.record_every();
    let mut out = Transient::default();
    out.push(model, 0.0, &r.moments());
    let mut record = 1;
    while record < grid.records() {
        let w = max_window.max(1).min(grid.records() - record);
        let snaps = {
            let (maps, cov) = r.modes();
            // A record is S steps of each mode's map, or one of its S-step map.
            let (maps, steps) = jumps.map_or((maps, every), |j| (j, 1));
            Snapshots::advance(cov, w, |j, cov, _, out| {
                let maps = &maps[j..j + cov.len()];
                for _ in 0..steps {
                    for (p, mq) in cov.iter_mut().zip(maps) {
                        step_mode(p, mq);
                    }
                }
                out.copy_from_slice(cov);
            })
        };
        let means: Vec<(f64, f64)> = (0..w)
            .map(|_| {
                for _ in 0..every {
                    r.step_mean();
                }
                r.mean()
            })
            .collect();
        let rows: Vec<[f64; 8]> = (0..w)
            .into_par_iter()
            .map(|k| row(model, &moments_of(n, means[k], &snaps.at(k))))
            .collect();
        for (k, rw) in rows.into_iter().enumerate() {
            out.push_row(grid.record_time(record + k), rw);
        }
        record += w;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{bias_ratios, close, fig3, models};
    use crate::{continuous, dense, euler_maruyama};
    use nalgebra::DMatrix;

    /// E\[H/N\] of a dense mean and covariance.
    fn dense_energy(m: &Model, mean: &nalgebra::DVector<f64>, p: &DMatrix<f64>) -> f64 {
        let n = m.vehicles();
        let (q, v) = (mean.rows(0, n), mean.rows(n, n));
        let kin = p.view((n, n), (n, n)).trace() + v.norm_squared();
        let pot = p.view((0, 0), (n, n)).trace() + q.norm_squared();
        (0.5 * kin + 0.5 * m.drift().alpha2 * pot) / n as f64
    }

    #[test]
    fn mode_recursion_equals_the_dense_recursion_step_by_step() {
        for n in [4, 5] {
            for m in models(n) {
                let (dt, p0) = (0.05, 1.7);
                let (dm, dq) = dense::euler_maruyama(&m, dt);
                let mut p = DMatrix::zeros(2 * n, 2 * n);
                let mut done = 0;
                for steps in [1, 2, 7, 50] {
                    while done < steps {
                        p = &dm * p * dm.transpose() + &dq;
                        done += 1;
                    }
                    let obs = dense::observe(&p);
                    let mean = dense::euler_maruyama_mean(&m, dt, steps, p0);
                    let mo = euler_maruyama::moments(&m, dt, steps as u64, p0);
                    let what = format!("{m:?} after {steps} steps");
                    assert!(close(obs.speed_variance, mo.speed_variance(), 1e-12), "{what}");
                    assert!(close(obs.gap_variance, mo.gap_variance(), 1e-12), "{what}");
                    assert!(close(obs.vehicle_speed_variance, mo.vehicle_speed_variance(), 1e-12));
                    assert!(close(
                        obs.relative_speed_variance,
                        mo.relative_speed_variance(),
                        1e-12
                    ));
                    assert!(close(obs.vehicle_gap_variance, mo.vehicle_gap_variance(), 1e-12));
                    let pbar = mean.rows(n, n).sum() / n as f64;
                    assert!(close(pbar, mo.mean_speed, 1e-13), "{what}");
                    assert!(close(dense_energy(&m, &mean, &p), mo.energy(&m), 1e-12), "{what}");
                    // Every gap keeps the mean L/N.
                    assert!(mean.rows(0, n).iter().all(|&g| close(g, m.mean_gap(), 1e-13)));
                }
            }
        }
    }

    #[test]
    fn record_times_follow_the_grid() {
        let m = &models(5)[2];
        let grid = TimeGrid::new(0.01, 1.0, 0.25).unwrap();
        let tr = euler_maruyama::transient(m, &grid, m.uniform_speed());
        assert_eq!(tr.times, vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(
            (tr.speed_variance[0], tr.gap_variance[0], tr.mean_speed_variance[0]),
            (0.0, 0.0, 0.0)
        );
        let mo = euler_maruyama::moments(m, 0.01, 75, m.uniform_speed());
        assert_eq!(tr.speed_variance[3], mo.speed_variance());
        assert_eq!(tr.energy[3], mo.energy(m));
        for v in [
            &tr.mean_speed,
            &tr.vehicle_speed_variance,
            &tr.relative_speed_variance,
            &tr.vehicle_gap_variance,
        ] {
            assert_eq!(v.len(), 5);
        }
        // The uniform flow of the closed loop is an equilibrium of the mean.
        assert!(tr.mean_speed.iter().all(|&v| close(v, m.uniform_speed(), 1e-13)));
    }

    #[test]
    fn mean_speed_variance_of_section_3() {
        let u = &models(20)[0];
        let s2n = 1.1 * 1.1 / 20.0;
        let grid = TimeGrid::new(0.001, 5.0, 0.5).unwrap();
        let tr = euler_maruyama::transient(u, &grid, 0.3);
        for (t, v) in tr.times.iter().zip(&tr.mean_speed_variance) {
            assert!((v - s2n * t).abs() <= 1e-12 * s2n * t.max(1.0), "σ²t/N at t = {t}");
        }
        assert!(tr.mean_speed.iter().all(|&m| m == 0.3), "γ = 0: E[p̄] = p0");
        let ct = continuous::transient(u, &[0.0, 1.0, 7.5], 0.3);
        for (v, want) in ct.mean_speed_variance.iter().zip([0.0, s2n, 7.5 * s2n]) {
            assert!((v - want).abs() <= 1e-15 * want);
        }
        let o = &models(20)[1];
        let late = continuous::moments(o, 200.0, 0.0);
        assert!(close(late.mean_speed_variance, 0.81 / (2.0 * 0.3 * 20.0), 1e-15));
        assert!(close(late.mean_speed, 2.05, 1e-15));
        let grid = TimeGrid::new(0.1, 300.0, 300.0).unwrap();
        let tr = euler_maruyama::transient(o, &grid, 0.0);
        let want = 0.81 / (20.0 * 0.3 * (2.0 - 0.03));
        assert!(close(tr.mean_speed_variance[1], want, 1e-13));
    }

    #[test]
    fn continuous_moments_match_the_dense_van_loan_exponential() {
        for m in models(5) {
            let (b, q) = (dense::b(&m), dense::noise(&m));
            for t in [0.5, 2.0, 5.0] {
                let obs = dense::observe(&dense::van_loan(&b, &q, t));
                let mo = continuous::moments(&m, t, m.uniform_speed());
                let what = format!("{m:?} at t = {t}");
                assert!(close(obs.speed_variance, mo.speed_variance(), 1e-9), "{what}");
                assert!(close(obs.gap_variance, mo.gap_variance(), 1e-9), "{what}");
                assert!(close(obs.vehicle_speed_variance, mo.vehicle_speed_variance(), 1e-9));
                assert!(close(obs.vehicle_gap_variance, mo.vehicle_gap_variance(), 1e-9));
            }
        }
    }

    #[test]
    fn propagated_times_agree_with_direct_evaluation() {
        let m = &models(6)[3];
        let times = [0.0, 0.1, 0.2, 0.30000000000000004, 1.7, 0.4, 0.5];
        let tr = continuous::transient(m, &times, 1.0);
        for (k, &t) in times.iter().enumerate() {
            let direct = continuous::moments(m, t, 1.0);
            assert!(close(tr.speed_variance[k], direct.speed_variance(), 1e-12), "t = {t}");
            assert!(close(tr.gap_variance[k], direct.gap_variance(), 1e-12), "t = {t}");
            assert!(close(tr.energy[k], direct.energy(m), 1e-12), "t = {t}");
        }
    }

    #[test]
    fn euler_maruyama_moments_converge_to_the_continuous_ones_with_order_one() {
        for m in models(8) {
            let ratios = bias_ratios(&m, [0.02, 0.01, 0.005], |dt, k| {
                euler_maruyama::moments(&m, dt, k, 1.2)
            });
            assert!(ratios.iter().flatten().all(|r| (1.6..2.5).contains(r)), "{m:?}: {ratios:?}");
        }
    }

    #[test]
    fn long_runs_reach_the_stationary_laws() {
        for m in &models(6)[1..3] {
            let dt = 0.05;
            let s = euler_maruyama::stationary(m, dt).moments().unwrap();
            let late = euler_maruyama::moments(m, dt, 20_000, 0.0);
            assert!(close(late.speed_variance(), s.speed_variance(), 1e-12));
            assert!(close(late.energy(m), s.energy(m), 1e-12));
            let c = continuous::stationary(m).moments().unwrap();
            let late = continuous::moments(m, 1000.0, 0.0);
            assert!(close(late.gap_variance(), c.gap_variance(), 1e-12));
            assert!(close(late.energy(m), c.energy(m), 1e-12));
        }
    }

    #[test]
    fn unstable_modes_grow_at_twice_the_growth_rate() {
        let fig3 = fig3(20);
        let dt = 0.01;
        let rate = euler_maruyama::growth_rate(&fig3, dt);
        // Late enough for E[V] ∝ e^{2rt} (rt ≫ 1): the slope of log E[V] from t = 2000 to 4000.
        let a = euler_maruyama::moments(&fig3, dt, 200_000, 2.05);
        let b = euler_maruyama::moments(&fig3, dt, 400_000, 2.05);
        let slope = (b.speed_variance().ln() - a.speed_variance().ln()) / 2000.0;
        assert!((slope - 2.0 * rate).abs() < 1e-6 * rate, "slope {slope} vs 2·{rate}");
    }
}
