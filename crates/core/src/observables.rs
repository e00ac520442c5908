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
    ///
    /// Each sum runs over the vehicles in order from the neutral element of f64's `Sum` (the
    /// bits of the iterator sums [`Observables::reference`] writes out); the sums that do
    /// not need p̄ share one pass, so that their additions overlap.
    pub fn of(model: &Model, state: &State) -> Self {
        let p = state.speeds();
        let g = state.gaps();
        let n = p.len() as f64;
        let h = model.mean_gap();
        let a2 = model.alpha() * model.alpha();
        let u = model.potential();
        let quadratic = u == Potential::Quadratic;
        let zero = std::iter::empty::<f64>().sum::<f64>();
        let (mut sum, mut kinetic, mut gaps, mut potential) = (zero, zero, zero, zero);
        let mut min_gap = f64::INFINITY;
        for (&x, &q) in p.iter().zip(g) {
            sum += x;
            kinetic += x * x;
            gaps += (q - h) * (q - h);
            min_gap = min_gap.min(q);
            // The paper's U: kept as ½α² Σ Δq_n², the value-stable formula.
            potential += if quadratic { q * q } else { u.value(a2, q) };
        }
        let mean = sum / n;
        let mut dev = zero;
        for &x in p {
            dev += (x - mean) * (x - mean);
        }
        let potential = if quadratic { 0.5 * a2 * potential } else { potential };
        Observables {
            mean_speed: mean,
            speed_variance: dev / (n - 1.0),
            gap_variance: gaps / (n - 1.0),
            min_gap,
            vehicle_speed: p[0],
            energy: (0.5 * kinetic + potential) / n,
        }
    }

    /// The observables as first written, one iterator pass per sum: the slow reference of
    /// [`Observables::of`] (the same bits).
    pub fn reference(model: &Model, state: &State) -> Self {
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

    /// The one-pass observables are the reference's bit for bit: random states of several
    /// sizes, with ±0.0, ties and non-finite values, under the quadratic and the log barrier.
    #[test]
    fn one_pass_observables_equal_the_reference() {
        let closed = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
        for n in [2, 3, 5, 20, 101] {
            let quadratic = Model::new(n, 7.0 * n as f64, 0.5, 1.0, 1.0, closed).unwrap();
            let barrier = crate::Potential::log_barrier(0.3, 1.0).unwrap();
            let barrier = quadratic.with_potential(barrier).unwrap();
            let mut xs = vec![0.0; 2 * n];
            crate::ReplicaStream::new(n as u64, 2).fill_step(&mut xs);
            for case in 0..4 {
                let mut gaps: Vec<f64> = xs[..n].iter().map(|x| 7.0 + x).collect();
                let mut speeds = xs[n..].to_vec();
                match case {
                    1 => {
                        speeds[0] = -0.0;
                        speeds[n - 1] = 0.0;
                        gaps[n - 1] = gaps[0];
                    }
                    2 => gaps[n / 2] = f64::NAN,
                    3 => speeds[n - 1] = f64::INFINITY,
                    _ => {}
                }
                let state = State::from_parts(gaps, speeds, 0.0);
                for model in [quadratic, barrier] {
                    let bits = |o: Observables| o.to_array().map(f64::to_bits);
                    let (fast, slow) =
                        (Observables::of(&model, &state), Observables::reference(&model, &state));
                    assert_eq!(bits(fast), bits(slow), "N = {n}, case {case}");
                }
            }
        }
    }
}
