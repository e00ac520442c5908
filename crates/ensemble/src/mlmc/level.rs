//! The coupled level estimator: P_l − P_{l−1} on one Brownian path, its sums over samples.

use super::problem::Problem;
use super::stream::{LevelStream, level_seed};
use phcf_core::{EulerMaruyama, LANES, Noise, Observables, ReplicaGroup, coarse};
use rayon::prelude::*;
use std::f64::consts::FRAC_1_SQRT_2;
use std::ops::Range;

/// Samples per block. Part of the determinism contract: a call of [`sample_level`] cuts its
/// samples at the multiples of `SAMPLE_BLOCK` and folds the blocks in sample order, so the
/// sums are bit-identical for any thread count.
pub const SAMPLE_BLOCK: u64 = 64;

/// One coupled sample of level l: P_l on the fine path and P_{l−1} on the coarse path (0 on
/// level 0, as Giles sets it), and the vehicle-steps it took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coupled {
    /// P_l, the quantity at T on the fine path (step δt_l).
    pub fine: f64,
    /// P_{l−1} on the coarse path (step δt_{l−1}), 0 on level 0.
    pub coarse: f64,
    /// The vehicle-steps of both paths: N (T/δt_l + T/δt_{l−1}), N T/δt_0 on level 0.
    pub cost: u64,
}

/// Sample `sample` of level `level`: the fine path at δt_l = δt_0/2^l with the normals ξ^k of
/// its [`LevelStream`], and (l ≥ 1) the coarse path at δt_{l−1} driven by (ξ^{2k} + ξ^{2k+1})/√2,
/// both by the paper's scheme ([`EulerMaruyama::step`]) from the problem's initial state.
/// Under a discrete [`Problem::noise`] the fine path takes the discrete increments of the
/// level's stream and the coarse path their coupling of [`phcf_core::coarse`] instead
/// (`mlmc/discrete.rs`).
pub fn coupled_sample(p: &Problem, level: u32, sample: u64) -> Coupled {
    match p.noise() {
        Noise::Gaussian => paired(p, level, sample, |a, b| (a + b) * FRAC_1_SQRT_2),
        // ζ^k = ξ^{2k}, the first of the pair.
        Noise::TwoPoint => paired(p, level, sample, coarse::coarse_two_point),
        // The coarse increments come from the fine words (level 0 has no coarse path).
        Noise::ThreePoint if level > 0 => super::discrete::coupled_three_point(p, level, sample),
        Noise::ThreePoint => paired(p, level, sample, |_, _| unreachable!("level 0")),
    }
}

/// Sample `sample` of level `level` on the increments ξ^k of the level's stream under the
/// problem's noise: the fine path on each of them, the coarse path (l ≥ 1) on
/// `coarse(ξ^{2k}, ξ^{2k+1})` of each pair.
pub(super) fn paired(
    p: &Problem,
    level: u32,
    sample: u64,
    coarse: impl Fn(f64, f64) -> f64,
) -> Coupled {
    let model = p.model();
    let n = model.vehicles();
    let mut stream = LevelStream::with_noise(p.seed(), level, sample as u32, p.noise());
    let fine_scheme = EulerMaruyama::new(model, p.dt(level));
    let mut fine = p.initial().clone();
    let mut xi = vec![0.0; n];
    let steps = p.steps(level);
    if level == 0 {
        for _ in 0..steps {
            stream.fill_step(&mut xi);
            fine_scheme.step(&mut fine, &xi);
        }
        let f = p.quantity().of(&Observables::of(model, &fine));
        return Coupled { fine: f, coarse: 0.0, cost: n as u64 * steps };
    }
    let coarse_scheme = EulerMaruyama::new(model, p.dt(level - 1));
    let mut coarse_state = p.initial().clone();
    let mut xi2 = vec![0.0; n];
    let mut xc = vec![0.0; n];
    for _ in 0..steps / 2 {
        stream.fill_step(&mut xi);
        fine_scheme.step(&mut fine, &xi);
        stream.fill_step(&mut xi2);
        fine_scheme.step(&mut fine, &xi2);
        for ((c, &a), &b) in xc.iter_mut().zip(&xi).zip(&xi2) {
            *c = coarse(a, b);
        }
        coarse_scheme.step(&mut coarse_state, &xc);
    }
    Coupled {
        fine: p.quantity().of(&Observables::of(model, &fine)),
        coarse: p.quantity().of(&Observables::of(model, &coarse_state)),
        cost: n as u64 * (steps + steps / 2),
    }
}

/// The sums of one level over its samples so far, as Giles keeps them: with d = P_l − P_{l−1}
/// and f = P_l, Σd, Σd², Σd³, Σd⁴, Σf, Σf², the samples and the vehicle-steps.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LevelSums {
    /// The samples N_l.
    pub samples: u64,
    /// Σd^k for k = 1, 2, 3, 4.
    pub diff: [f64; 4],
    /// Σf and Σf².
    pub fine: [f64; 2],
    /// The vehicle-steps of all samples.
    pub cost: u64,
    /// The samples whose fine or coarse value is not finite (a diverged path).
    pub non_finite: u64,
}

impl LevelSums {
    fn push(&mut self, c: &Coupled) {
        if !(c.fine.is_finite() && c.coarse.is_finite()) {
            self.non_finite += 1;
        }
        let d = c.fine - c.coarse;
        let d2 = d * d;
        self.samples += 1;
        self.diff[0] += d;
        self.diff[1] += d2;
        self.diff[2] += d2 * d;
        self.diff[3] += d2 * d2;
        self.fine[0] += c.fine;
        self.fine[1] += c.fine * c.fine;
        self.cost += c.cost;
    }

    /// Adds the sums of later samples.
    pub fn merge(&mut self, o: &LevelSums) {
        self.samples += o.samples;
        for k in 0..4 {
            self.diff[k] += o.diff[k];
        }
        self.fine[0] += o.fine[0];
        self.fine[1] += o.fine[1];
        self.cost += o.cost;
        self.non_finite += o.non_finite;
    }

    fn n(&self) -> f64 {
        self.samples as f64
    }

    /// The mean of P_l − P_{l−1}, Σd/N.
    pub fn mean_diff(&self) -> f64 {
        self.diff[0] / self.n()
    }

    /// The variance of P_l − P_{l−1}, max(0, Σd²/N − (Σd/N)²) (Giles' biased form).
    pub fn var_diff(&self) -> f64 {
        (self.diff[1] / self.n() - self.mean_diff().powi(2)).max(0.0)
    }

    /// The mean of P_l, Σf/N.
    pub fn mean_fine(&self) -> f64 {
        self.fine[0] / self.n()
    }

    /// The variance of P_l, max(0, Σf²/N − (Σf/N)²).
    pub fn var_fine(&self) -> f64 {
        (self.fine[1] / self.n() - self.mean_fine().powi(2)).max(0.0)
    }

    /// The kurtosis of P_l − P_{l−1} from the raw sums, as Giles' `mlmc_test`:
    /// (m₄ − 4m₃m + 6m₂m² − 3m⁴)/(m₂ − m²)², m_k = Σd^k/N, m = m₁; NaN when the variance is 0.
    pub fn kurtosis(&self) -> f64 {
        let n = self.n();
        let [m1, m2, m3, m4] = self.diff.map(|s| s / n);
        let v = m2 - m1 * m1;
        (m4 - 4.0 * m3 * m1 + 6.0 * m2 * m1 * m1 - 3.0 * m1.powi(4)) / (v * v)
    }

    /// The cost of one sample, vehicle-steps / N.
    pub fn cost_per_sample(&self) -> f64 {
        self.cost as f64 / self.n()
    }
}

/// The sums of samples `samples` of level `level`, on the current rayon pool: the samples are
/// cut at the multiples of [`SAMPLE_BLOCK`], each block sums its samples in order, and the
/// blocks are folded in order, so the result does not depend on the number of threads.
///
/// # Panics
/// If a sample index is ≥ 2³² (the stream counter).
pub fn sample_level(p: &Problem, level: u32, samples: Range<u64>) -> LevelSums {
    assert!(samples.end <= 1 << 32, "MLMC sample indices must be < 2^32");
    let first = samples.start / SAMPLE_BLOCK;
    let last = samples.end.div_ceil(SAMPLE_BLOCK);
    let blocks: Vec<LevelSums> = (first..last)
        .into_par_iter()
        .map(|b| {
            let from = (b * SAMPLE_BLOCK).max(samples.start);
            let to = ((b + 1) * SAMPLE_BLOCK).min(samples.end);
            match p.uniform_start() {
                Some(p0) if level == 0 => level0_groups(p, p0, from..to),
                _ => one_by_one(p, level, from..to),
            }
        })
        .collect();
    let mut total = LevelSums::default();
    for b in &blocks {
        total.merge(b);
    }
    total
}

/// The samples of one block, one [`coupled_sample`] after the other.
fn one_by_one(p: &Problem, level: u32, samples: Range<u64>) -> LevelSums {
    let mut s = LevelSums::default();
    for i in samples {
        s.push(&coupled_sample(p, level, i));
    }
    s
}

/// The samples of one block of level 0 from the uniform start at speed p0, [`LANES`] at a
/// time in a [`ReplicaGroup`] under the level seed, drawing the problem's noise: every lane is
/// bit-identical to the sample run alone (the group's contract, under every noise; checked by
/// a test here), so this only changes the speed.
fn level0_groups(p: &Problem, p0: f64, samples: Range<u64>) -> LevelSums {
    let model = p.model();
    let scheme = EulerMaruyama::new(model, p.dt(0));
    let seed = level_seed(p.seed(), 0);
    let steps = p.steps(0);
    let cost = model.vehicles() as u64 * steps;
    let mut state = p.initial().clone();
    let mut s = LevelSums::default();
    let mut first = samples.start;
    while first < samples.end {
        let lanes = ((samples.end - first) as usize).min(LANES);
        let mut group = ReplicaGroup::new(model, Some(p0), seed, first as u32, lanes)
            .expect("the initial speed is that of a valid state")
            .with_noise(p.noise());
        group.advance(&scheme, steps);
        for lane in 0..lanes {
            group.state_into(lane, &mut state);
            let fine = p.quantity().of(&Observables::of(model, &state));
            s.push(&Coupled { fine, coarse: 0.0, cost });
        }
        first += lanes as u64;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mlmc::Quantity;
    use phcf_core::{Control, Model, State};

    /// Level 0 in groups is bit-identical to the samples one by one (uniform start), under
    /// every noise, and a perturbed start takes the one-by-one path.
    #[test]
    fn level_zero_groups_are_the_samples_one_by_one() {
        let c = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
        let m = Model::new(20, 141.0, 0.5, 1.0, 1.0, c).unwrap();
        let q = Quantity::parse("energy").unwrap();
        let u = State::uniform(&m, Some(1.5)).unwrap();
        for noise in phcf_core::Noise::ALL {
            let p = Problem::new(m, u.clone(), 2.0, 0.05, 11, q).unwrap().with_noise(noise);
            assert_eq!(p.uniform_start(), Some(1.5));
            for range in [0..64, 3..50, 7..8] {
                let want = one_by_one(&p, 0, range.clone());
                assert_eq!(level0_groups(&p, 1.5, range.clone()), want, "{noise:?} {range:?}");
            }
        }
        let wave = State::perturbed(&m, None, 1, 0.5).unwrap();
        assert_eq!(Problem::new(m, wave, 2.0, 0.05, 11, q).unwrap().uniform_start(), None);
    }
}
