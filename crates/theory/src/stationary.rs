//! The Gaussian limit laws ([`Stationary`]): of the continuous-time model (section 3,
//! [`crate::continuous::stationary`]) and of each integrator at a finite step δt
//! ([`crate::euler_maruyama::stationary`], [`crate::baoab::stationary`]).

use crate::modes::ModeMatrix;
use crate::moments::{DeviationSums, Moments};
use phcf_core::Model;

/// The stationary (limit) moments. A field is `None` when the regime has no limit for it: the
/// mean-speed fields when p̄ does not converge (γ = 0: a Brownian motion; for Euler–Maruyama
/// also γδt ≥ 2), the deviation fields when some mode j ≥ 1 does not decay, and the fields that
/// need both (Var(p_n), E\[H/N\]) when either is missing. The limit does not depend on the start.
#[derive(Debug, Clone, PartialEq)]
pub struct Stationary {
    /// lim E[p̄] = (c0 + c_gap L/N)/γ: x (open loop), (L/N − ℓ)/T (closed loop).
    pub mean_speed: Option<f64>,
    /// lim Var[p̄]: σ²/(2γN) in continuous time, σ²/(Nγ(2 − γδt)) for Euler–Maruyama.
    pub mean_speed_variance: Option<f64>,
    /// The stationary covariances P_j of the deviation modes, element j − 1 for j = 1, …, N−1.
    pub modes: Option<Vec<ModeMatrix>>,
    /// lim E\[V\].
    pub speed_variance: Option<f64>,
    /// lim E\[G\].
    pub gap_variance: Option<f64>,
    /// lim Var(p_n − p̄).
    pub relative_speed_variance: Option<f64>,
    /// lim Var(Δq_n).
    pub vehicle_gap_variance: Option<f64>,
    /// lim Var(p_n).
    pub vehicle_speed_variance: Option<f64>,
    /// lim E\[H/N\].
    pub energy: Option<f64>,
}

/// The stationary covariances of the deviation modes j = 1 … N − 1 under a one-step recursion
/// ẑ⁺ = M_j ẑ + noise of covariance Q_j at δt (an integrator's `step` and `noise`): the solutions
/// of P = M_j P M_j* + Q_j, when the integrator is `stable` (None otherwise, or when a mode has
/// no solution).
pub(crate) fn discrete_modes(
    model: &Model,
    dt: f64,
    stable: bool,
    step: fn(&Model, f64, usize) -> ModeMatrix,
    noise: fn(&Model, f64, usize) -> ModeMatrix,
) -> Option<Vec<ModeMatrix>> {
    if !stable {
        return None;
    }
    crate::parallel::map_modes(model.vehicles() - 1, |i| {
        let j = i + 1;
        crate::lyapunov::discrete_lyapunov(&step(model, dt, j), &noise(model, dt, j))
    })
    .into_iter()
    .collect()
}

impl Stationary {
    pub(crate) fn assemble(
        model: &Model,
        mean: Option<(f64, f64)>,
        modes: Option<Vec<ModeMatrix>>,
    ) -> Self {
        let sums = modes.as_deref().map(DeviationSums::new);
        let both = mean.zip(sums);
        Stationary {
            mean_speed: mean.map(|m| m.0),
            mean_speed_variance: mean.map(|m| m.1),
            speed_variance: sums.map(|s| s.speed_variance()),
            gap_variance: sums.map(|s| s.gap_variance()),
            relative_speed_variance: sums.map(|s| s.relative_speed_variance()),
            vehicle_gap_variance: sums.map(|s| s.vehicle_gap_variance()),
            vehicle_speed_variance: both.map(|((_, v), s)| v + s.relative_speed_variance()),
            energy: both.map(|((m, v), s)| s.energy(model, m, v)),
            modes,
        }
    }

    /// The whole limit law as [`Moments`], when it exists.
    pub fn moments(&self) -> Option<Moments> {
        Some(Moments {
            mean_speed: self.mean_speed?,
            mean_speed_variance: self.mean_speed_variance?,
            modes: self.modes.clone()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::Stationary;
    use crate::continuous::stationary;
    use crate::euler_maruyama;
    use crate::fixtures::{self, fig3};
    use crate::{dense, power};
    use phcf_core::{Control, Model};

    // The stable closed loop, the open loop and the uncontrolled model of the fixtures.
    fn closed_stable(n: usize) -> Model {
        fixtures::models(n)[2]
    }
    fn open(n: usize) -> Model {
        fixtures::models(n)[1]
    }
    fn none(n: usize) -> Model {
        fixtures::models(n)[0]
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * a.abs().max(b.abs())
    }

    /// The four deviation variances of a dense solve equal the law's to 1e-10 relative.
    fn assert_deviation_law(obs: &dense::Observed, law: &Stationary, m: &Model) {
        let pairs = [
            (obs.speed_variance, law.speed_variance),
            (obs.gap_variance, law.gap_variance),
            (obs.relative_speed_variance, law.relative_speed_variance),
            (obs.vehicle_gap_variance, law.vehicle_gap_variance),
        ];
        for (dense, law) in pairs {
            assert!(close(dense, law.unwrap(), 1e-10), "{dense} against {law:?} for {m:?}");
        }
    }

    #[test]
    fn euler_maruyama_law_matches_the_dense_recursion_to_convergence() {
        for (m, dt) in [(closed_stable(5), 0.05), (open(5), 0.02), (none(5), 0.05)] {
            let law = euler_maruyama::stationary(&m, dt);
            let (dm, mut dq) = dense::euler_maruyama(&m, dt);
            if m.gamma() == 0.0 {
                // p̄ diverges: drive the dense recursion with the deviation noise only.
                let k = dense::deviation_projector(m.vehicles());
                dq = &k * dq * k.transpose();
            }
            let obs = dense::observe(&dense::discrete_stationary(&dm, &dq));
            assert_deviation_law(&obs, &law, &m);
            if m.gamma() > 0.0 {
                assert!(close(
                    obs.vehicle_speed_variance,
                    law.vehicle_speed_variance.unwrap(),
                    1e-10
                ));
            } else {
                assert_eq!(
                    (law.vehicle_speed_variance, law.mean_speed, law.energy),
                    (None, None, None)
                );
            }
        }
    }

    #[test]
    fn continuous_law_matches_the_dense_restricted_lyapunov_solve() {
        for m in [closed_stable(5), open(5), none(5), closed_stable(4)] {
            let law = stationary(&m);
            let obs = dense::observe(&dense::continuous_deviation_stationary(&m));
            assert_deviation_law(&obs, &law, &m);
        }
    }

    #[test]
    fn mean_speed_laws_of_section_3() {
        let m = open(20);
        let law = stationary(&m);
        assert_eq!(law.mean_speed, Some(2.05));
        assert!(close(law.mean_speed_variance.unwrap(), 0.81 / (2.0 * 0.3 * 20.0), 1e-15));
        let dt = 0.1;
        let law = euler_maruyama::stationary(&m, dt);
        assert!(close(law.mean_speed.unwrap(), 2.05, 1e-15));
        let want = 0.81 / (20.0 * 0.3 * (2.0 - 0.3 * dt));
        assert!(close(law.mean_speed_variance.unwrap(), want, 1e-15));
        let c = closed_stable(20);
        assert!(close(stationary(&c).mean_speed.unwrap(), c.uniform_speed(), 1e-14));
        let u = stationary(&none(20));
        assert_eq!((u.mean_speed, u.mean_speed_variance), (None, None));
        assert!(u.speed_variance.is_some() && u.moments().is_none());
    }

    #[test]
    fn no_deviation_law_when_a_mode_does_not_decay() {
        let fig3 = fig3(20);
        let law = stationary(&fig3);
        assert!(law.modes.is_none() && law.speed_variance.is_none() && law.energy.is_none());
        assert!(law.mean_speed.is_some(), "p̄ still converges");
        assert!(euler_maruyama::stationary(&fig3, 0.001).modes.is_none());
        let no_potential =
            Model::new(6, 42.0, 0.0, 1.0, 1.0, Control::open_loop(0.3, 1.0).unwrap()).unwrap();
        assert!(stationary(&no_potential).gap_variance.is_none());
    }

    #[test]
    fn euler_maruyama_law_converges_to_the_continuous_one() {
        // E[V] and E[H/N] converge with order 1. So does E[G] with the gap feedback of the closed
        // loop; without it (c_gap = 0) Euler–Maruyama's stationary gap law is second-order
        // accurate.
        for m in [closed_stable(8), open(8), none(8)] {
            let exact = stationary(&m);
            let err = |dt: f64| {
                let s = euler_maruyama::stationary(&m, dt);
                let e = match (s.energy, exact.energy) {
                    (Some(a), Some(b)) => a - b,
                    _ => f64::NAN,
                };
                [
                    s.speed_variance.unwrap() - exact.speed_variance.unwrap(),
                    e,
                    s.gap_variance.unwrap() - exact.gap_variance.unwrap(),
                ]
            };
            let errs: Vec<_> = [0.02, 0.01, 0.005].into_iter().map(err).collect();
            let gap_order = if m.drift().c_gap > 0.0 { 2.0 } else { 4.0 };
            for w in errs.windows(2) {
                let ratio = |k: usize| w[0][k] / w[1][k];
                assert!((1.7..2.3).contains(&ratio(0)), "{m:?}: {errs:?}");
                assert!(m.gamma() == 0.0 || (1.7..2.3).contains(&ratio(1)), "{m:?}: {errs:?}");
                assert!((ratio(2) / gap_order - 1.0).abs() < 0.15, "{m:?}: {errs:?}");
            }
        }
    }

    #[test]
    fn continuous_power_balance_vanishes_at_the_limit_law() {
        for m in [closed_stable(7), open(7)] {
            let b = power::balance(&m, &stationary(&m).moments().unwrap());
            let scale = b.noise.abs();
            assert!(b.total().abs() < 1e-12 * scale, "{b:?}");
        }
    }
}
