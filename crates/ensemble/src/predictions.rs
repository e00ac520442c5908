//! The theory beside the estimates, from phcf-theory.

use crate::EnsembleError;
use crate::estimators::{Predictions, WaveSetup};
use crate::runner::Ensemble;
use phcf_core::Integrator;
use phcf_theory::mixed::{Clock, Ring};
use phcf_theory::{
    Stationary, TheoryKind, Transient, continuous, integrator, linearisation,
    linearisation::Linearisation, waves,
};

/// |growth rate| below which the deviation process is called marginal (no theory value).
const MARGINAL: f64 = 1e-12;

impl Predictions {
    /// The predictions for `ens`: the exact moments of its scheme (`ens.integrator()`: the paper's or
    /// BAOAB) at its step δt (what a finite-δt simulation must match), and the continuous-time
    /// stability verdict and max Re λ. Under the exact sampler (`Integrator::Exact`) the
    /// moments are those of the continuous-time model itself (transient at the record times,
    /// stationary, growth rate max Re λ), which is what it samples (kind `exact`).
    ///
    /// The theory of a limit estimate (a per-replica average over the window) is the window
    /// average of the scheme's exact transient moment, which is the estimator's exact
    /// expectation and equals the stationary limit once the window is past the transient; it
    /// is `None` when the regime has no limit.
    ///
    /// A nonlinear model is linearised here, once ([`Linearisation::of`]): every value is then
    /// that of the linearisation, of kind `linearised`. Where V has a kink at h* there is no
    /// theory: every theory value is `None`, [`Predictions::note`] says why, E p̄ is taken as
    /// the uniform-flow speed V(h*) (to centre the deviations of p̄) and the final-time
    /// histograms have no bins.
    ///
    /// A mixed fleet ([`Ensemble::mixed_fleet`]) has the dense theory of its ring at its
    /// equilibrium ([`Ring`]): the paper's scheme's moments from the run's start, its limits,
    /// the dense verdict and max Re λ (of kind `exact`/`scheme` for linear classes,
    /// `linearised` otherwise); no wave speeds (its modes are not Fourier modes). Where a V has
    /// a kink at a vehicle's equilibrium gap, or there is no equilibrium, there is no theory.
    pub fn new(ens: &Ensemble) -> Self {
        if let Some(fleet) = ens.mixed_fleet() {
            return match Ring::of(ens.model(), fleet, ens.initial_speed()) {
                Ok(ring) => Self::mixed(ens, &ring),
                Err(e) => {
                    let eq = phcf_core::Equilibrium::of(ens.model(), fleet, ens.initial_speed());
                    let v = eq.map_or(f64::NAN, |e| e.speed());
                    let note = format!("a mixed fleet without theory: {e}");
                    Self::without_theory(ens, ens.initial_speed().unwrap_or(v), note)
                }
            };
        }
        match Linearisation::of(ens.model()) {
            Ok(lin) => Self::linearised(ens, &lin),
            Err(kink) => {
                let speed = ens.initial_speed().unwrap_or(ens.model().uniform_speed());
                Self::without_theory(ens, speed, linearisation::kink_note(&kink))
            }
        }
    }

    /// The predictions without theory (every theory value `None`, `note` saying why), E p̄
    /// taken as `speed` (to centre the deviations of p̄; the final-time histograms have no
    /// bins).
    fn without_theory(ens: &Ensemble, speed: f64, note: String) -> Self {
        Predictions {
            mean_speed: vec![speed; ens.grid().records()],
            final_mean_speed_variance: f64::NAN,
            final_deviation_sd: f64::NAN,
            gap_mean: ens.model().mean_gap(),
            final_gap_sd: f64::NAN,
            horizon: ens.grid().horizon(),
            window_times: window_times(ens),
            limit_mean_speed: None,
            limit_mean_speed_variance: None,
            limit_speed_variance: None,
            limit_gap_variance: None,
            growth_rate: None,
            max_re_lambda: None,
            stable: None,
            continuous_kind: None,
            scheme_kind: None,
            note: Some(note),
            wave_speeds: Vec::new(),
            wave_mode: None,
            waves: waves(ens),
            gaussian_noise: ens.noise().is_gaussian(),
        }
    }

    /// [`Predictions::new`] with the theory's Fourier modes spread over `threads` threads (the
    /// pool [`crate::pool`] of a run; 0: rayon's default). Every value is bit-identical to
    /// [`Predictions::new`] on one thread: each mode's operations are the same on any thread,
    /// and what combines modes runs in mode order on one. (`Predictions::new` itself uses the
    /// threads of the rayon pool it is called in, and only the calling thread outside one.)
    ///
    /// # Errors
    /// [`EnsembleError::ThreadPool`] if the pool cannot start.
    pub fn on_threads(ens: &Ensemble, threads: usize) -> Result<Self, EnsembleError> {
        Ok(crate::pool(threads)?.install(|| Self::new(ens)))
    }

    /// The predictions of a mixed fleet from the dense theory of its ring.
    fn mixed(ens: &Ensemble, ring: &Ring) -> Self {
        let grid = ens.grid();
        let dt = grid.dt();
        let start = ens.start().expect("the initial state is validated with the scenario");
        let clock = Clock::EulerMaruyama { dt };
        let tr = ring.transient(clock, grid, start.gaps(), start.speeds());
        let st = ring.stationary(clock);
        let spectrum = ring.spectrum();
        let radius = ring.scheme_radius(dt);
        let scheme = (radius < 1.0, radius.ln() / dt);
        let verdict = (spectrum.max_re_lambda, spectrum.stable);
        Self::of_moments(ens, &tr, &st, scheme, verdict, (ring.continuous(), ring.scheme()))
    }

    /// The predictions from the scheme's exact moments `tr` at the record times and its limit
    /// law `st`, its stability `scheme` (stable, growth rate of the deviations), the
    /// continuous-time `verdict` (max Re λ, stable) and the `kinds` (continuous, scheme) of
    /// the theory; no wave speeds.
    fn of_moments(
        ens: &Ensemble,
        tr: &Transient,
        st: &Stationary,
        scheme: (bool, f64),
        verdict: (f64, bool),
        kinds: (TheoryKind, TheoryKind),
    ) -> Self {
        let grid = ens.grid();
        let last = tr.mean_speed.len() - 1;
        let window = ens.window_start();
        // The expectation of a window average is the window average of the exact transient
        // moment; past the transient it is the stationary limit itself.
        let avg = |v: &[f64]| v[window..].iter().sum::<f64>() / (v.len() - window) as f64;
        let growth_rate = match scheme {
            (true, _) => Some(0.0),
            (false, r) if r > MARGINAL => Some(2.0 * r),
            _ => None,
        };
        Predictions {
            mean_speed: tr.mean_speed.clone(),
            final_mean_speed_variance: tr.mean_speed_variance[last],
            final_deviation_sd: tr.relative_speed_variance[last].sqrt(),
            gap_mean: ens.model().mean_gap(),
            final_gap_sd: tr.vehicle_gap_variance[last].sqrt(),
            horizon: grid.horizon(),
            window_times: window_times(ens),
            limit_mean_speed: st.mean_speed.map(|_| avg(&tr.mean_speed)),
            limit_mean_speed_variance: st.mean_speed_variance.map(|_| avg(&tr.mean_speed_variance)),
            limit_speed_variance: st.speed_variance.map(|_| avg(&tr.speed_variance)),
            limit_gap_variance: st.gap_variance.map(|_| avg(&tr.gap_variance)),
            growth_rate,
            max_re_lambda: Some(verdict.0),
            stable: Some(verdict.1),
            continuous_kind: Some(kinds.0),
            scheme_kind: Some(kinds.1),
            note: None,
            wave_speeds: Vec::new(),
            wave_mode: None,
            waves: waves(ens),
            gaussian_noise: ens.noise().is_gaussian(),
        }
    }

    fn linearised(ens: &Ensemble, lin: &Linearisation) -> Self {
        let (model, grid) = (lin.model(), ens.grid());
        let p0 = ens.initial_speed().unwrap_or(model.uniform_speed());
        let exact = continuous::stability(model);
        let tr = integrator::transient_by(ens.integrator(), model, grid, p0, ens.transient());
        let st = integrator::stationary(ens.integrator(), model, grid.dt());
        let ss = integrator::stability(ens.integrator(), model, grid.dt());
        let rate = (ss.stable, ss.growth_rate);
        let scheme_kind =
            if ens.integrator() == Integrator::Exact { lin.continuous() } else { lin.integrator() };
        let verdict = (exact.max_re_lambda, exact.stable);
        let mut p = Self::of_moments(ens, &tr, &st, rate, verdict, (lin.continuous(), scheme_kind));
        // c_j with p* replaced by the window average of E p̄(t), the road-frame speed the
        // estimator adds (p̄ keeps its initial mean without control).
        let window = ens.window_start();
        let avg = |v: &[f64]| v[window..].iter().sum::<f64>() / (v.len() - window) as f64;
        p.wave_speeds = waves::per_mode(model)
            .iter()
            .take(p.waves.modes)
            .map(|w| w.speed - model.uniform_speed() + avg(&tr.mean_speed))
            .collect();
        p.wave_mode = Some(waves::dominant(model).mode);
        p
    }
}

fn waves(ens: &Ensemble) -> WaveSetup {
    WaveSetup::new(ens.model().vehicles(), ens.model().mean_gap())
}

/// The record times of the window of `ens`.
fn window_times(ens: &Ensemble) -> Vec<f64> {
    (ens.window_start()..ens.grid().records()).map(|i| ens.grid().record_time(i)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimators::{Estimators, summary};
    use phcf_core::{Control, Model, SpeedFunction, TimeGrid};
    use phcf_theory::TheoryKind;

    fn ensemble(model: Model) -> Ensemble {
        let grid = TimeGrid::new(0.01, 2.0, 0.1).unwrap();
        Ensemble::new(model, grid, 1, 10).unwrap().with_stationary_from(1.0)
    }

    #[test]
    fn a_nonlinear_model_is_predicted_by_its_linearisation_with_kind_linearised() {
        let v = SpeedFunction::bando(2.0, 2.0, 1.0).unwrap();
        let m = Model::new(10, 25.0, 0.5, 0.2, 0.3, Control::feedback(1.5, v).unwrap()).unwrap();
        let lin = *Linearisation::of(&m).unwrap().model();
        let (p, q) = (Predictions::new(&ensemble(m)), Predictions::new(&ensemble(lin)));
        assert_eq!(p.continuous_kind, Some(TheoryKind::Linearised));
        assert_eq!(p.scheme_kind, Some(TheoryKind::Linearised));
        assert_eq!(
            (q.continuous_kind, q.scheme_kind),
            (Some(TheoryKind::Exact), Some(TheoryKind::Scheme))
        );
        let strip = |p: Predictions| Predictions { continuous_kind: None, scheme_kind: None, ..p };
        assert_eq!(strip(p), strip(q));
    }

    #[test]
    fn the_theory_on_threads_is_the_theory_on_one_thread() {
        // N = 1000 and 1001 (500 modes: spread over the pool), every scheme, an unstable closed
        // loop and a stable open loop; Debug prints every f64 by its shortest round trip, so
        // equal strings are equal bits.
        for n in [1000, 1001] {
            let l = 7.05 * n as f64;
            let c = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
            let o = Control::open_loop(0.3, 2.05).unwrap();
            for control in [c, o] {
                for scheme in [Integrator::EulerMaruyama, Integrator::Baoab, Integrator::Exact] {
                    let m = Model::new(n, l, 0.5, 1.0, 1.0, control).unwrap();
                    let ens = ensemble(m).with_integrator(scheme);
                    let one = format!("{:?}", Predictions::new(&ens));
                    for threads in [1, 3] {
                        let par = format!("{:?}", Predictions::on_threads(&ens, threads).unwrap());
                        assert!(one == par, "N = {n}, {scheme:?}, {threads} threads");
                    }
                }
            }
        }
    }

    #[test]
    fn a_kink_gives_no_theory_and_no_panic() {
        let v = SpeedFunction::saturated(1.0, 5.0, 3.0).unwrap();
        let m = Model::new(10, 50.0, 0.5, 0.2, 0.3, Control::feedback(1.0, v).unwrap()).unwrap();
        let p = Predictions::new(&ensemble(m));
        assert!(p.note.as_deref().unwrap().contains("h* = 5"));
        assert_eq!(p.mean_speed, vec![0.0; 21], "V(ℓ) = 0");
        let rows = summary(&Estimators::new(&p), &p);
        for r in &rows {
            assert_eq!((r.theory, r.theory_kind, r.z), (None, None, None), "{}", r.quantity);
        }
    }

    #[test]
    fn each_row_of_the_linear_model_has_its_kind() {
        let p = Predictions::new(&ensemble(crate::fixtures::fig3()));
        let rows = summary(&Estimators::new(&p), &p);
        for r in &rows {
            let want = match r.quantity {
                "max_re_lambda" | "stable" | "wave_mode" => Some(TheoryKind::Exact),
                _ if r.theory.is_some() => Some(TheoryKind::Scheme),
                _ => None,
            };
            assert_eq!(r.theory_kind, want, "{}", r.quantity);
        }
        assert!(rows.iter().filter(|r| r.theory_kind == Some(TheoryKind::Scheme)).count() >= 2);
    }
}
