//! What the unit tests of several modules share: their models (the seed's Fig. 3 among them), a
//! relative comparison and the order of an integrator's bias.

use crate::Moments;
use phcf_core::{Control, Model};

/// The uncontrolled, an open-loop and two stable closed-loop models on a ring of `n`.
pub(crate) fn models(n: usize) -> Vec<Model> {
    let l = 7.05 * n as f64;
    let c = |g, t, ell| Control::closed_loop(g, t, ell).unwrap();
    vec![
        Model::new(n, l, 0.8, 0.6, 1.1, Control::None).unwrap(),
        Model::new(n, l, 0.5, 1.0, 0.9, Control::open_loop(0.3, 2.05).unwrap()).unwrap(),
        Model::new(n, l, 1.0, 0.5, 1.3, c(1.0, 1.0, 5.0)).unwrap(),
        Model::new(n, l, 0.3, 0.2, 1.0, c(1.5, 0.8, 5.0)).unwrap(),
    ]
}

/// The closed loop of the seed's Fig. 3 (α = 0.5, β = 1, σ = 1, γ = T = 1, ℓ = 5) on a ring of
/// `n` at its gap h* = 7.05 (L = 141 for N = 20): unstable, although p̄ converges. (L = 141n/20
/// is 7.05n to the bit for every n the tests take but 9.)
pub(crate) fn fig3(n: usize) -> Model {
    let c = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    Model::new(n, 141.0 * n as f64 / 20.0, 0.5, 1.0, 1.0, c).unwrap()
}

/// |a − b| ≤ rel · max(|a|, |b|).
pub(crate) fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-300)
}

/// The ratios of the exact biases of E[V], E[G] and E[H/N] at T = 3 from the start at speed
/// 1.2, between consecutive steps of `dts` (each half the one before), of the integrator whose
/// moments after k steps of δt are `moments(δt, k)`, against the continuous-time moments:
/// 2^order for a weak order `order`.
pub(crate) fn bias_ratios(
    m: &Model,
    dts: [f64; 3],
    moments: impl Fn(f64, u64) -> Moments,
) -> Vec<[f64; 3]> {
    let t = 3.0;
    let exact = crate::continuous::moments(m, t, 1.2);
    let err = |dt: f64| {
        let s = moments(dt, (t / dt).round() as u64);
        [
            s.speed_variance() - exact.speed_variance(),
            s.gap_variance() - exact.gap_variance(),
            s.energy(m) - exact.energy(m),
        ]
    };
    let errs: Vec<_> = dts.into_iter().map(err).collect();
    errs.windows(2).map(|w| std::array::from_fn(|k| w[0][k] / w[1][k])).collect()
}
