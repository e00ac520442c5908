//! The observables of a replica (seed, section 4).

use crate::functions::Potential;
use crate::params::Model;
use crate::state::State;

/// The names of the observables, in the order of [`Observables::to_array`]; these are the
/// `observable` values of `timeseries.parquet`.
pub const OBSERVABLES: [&str; 6] =
    ["mean_speed", "speed_variance", "gap_variance", "min_gap", "vehicle_speed", "energy"];

/// The observables of one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observables {
    /// p̄ = (1/N) Σ p_n, Eq. (average_velocity).
    pub mean_speed: f64,
    /// V = (1/(N−1)) Σ (p_n − p̄)², the seed's empirical speed variance.
    pub speed_variance: f64,
    /// (1/(N−1)) Σ (Δq_n − L/N)².
    pub gap_variance: f64,
    /// min_n Δq_n.
    pub min_gap: f64,
    /// p_1, the speed of vehicle 1.
    pub vehicle_speed: f64,
    /// H/N = (1/N) [½ Σ p_n² + Σ U(Δq_n)], the Hamiltonian per vehicle.
    pub energy: f64,
}

impl Observables {
    /// The observables of `state` under `model`.
    pub fn of(model: &Model, state: &State) -> Self {
        let p = state.speeds();
        let g = state.gaps();
        let n = p.len() as f64;
        let mean = p.iter().sum::<f64>() / n;
        let speed_variance = p.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
        let h = model.mean_gap();
        let gap_variance = g.iter().map(|x| (x - h) * (x - h)).sum::<f64>() / (n - 1.0);
        let min_gap = g.iter().copied().fold(f64::INFINITY, f64::min);
        let a2 = model.alpha() * model.alpha();
        let kinetic: f64 = p.iter().map(|x| x * x).sum();
        let potential = match model.potential() {
            // The paper's U: kept as ½α² Σ Δq_n², the value-stable formula.
            Potential::Quadratic => 0.5 * a2 * g.iter().map(|x| x * x).sum::<f64>(),
            u => g.iter().map(|&x| u.value(a2, x)).sum(),
        };
        Observables {
            mean_speed: mean,
            speed_variance,
            gap_variance,
            min_gap,
            vehicle_speed: p[0],
            energy: (0.5 * kinetic + potential) / n,
        }
    }

    /// The values in the order of [`OBSERVABLES`].
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.mean_speed,
            self.speed_variance,
            self.gap_variance,
            self.min_gap,
            self.vehicle_speed,
            self.energy,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Control;

    #[test]
    fn observables_of_a_hand_computed_state() {
        let model = Model::new(3, 9.0, 2.0, 1.0, 1.0, Control::None).unwrap();
        let s = State::from_parts(vec![2.0, 3.0, 4.0], vec![1.0, 2.0, 6.0], 0.0);
        let o = Observables::of(&model, &s);
        assert_eq!(o.mean_speed, 3.0);
        assert_eq!(o.speed_variance, (4.0 + 1.0 + 9.0) / 2.0);
        assert_eq!(o.gap_variance, (1.0 + 0.0 + 1.0) / 2.0);
        assert_eq!(o.min_gap, 2.0);
        assert_eq!(o.vehicle_speed, 1.0);
        // H = ½ (1 + 4 + 36) + ½ · 4 · (4 + 9 + 16) = 20.5 + 58 = 78.5, per vehicle / 3.
        assert_eq!(o.energy, 78.5 / 3.0);
    }
}
