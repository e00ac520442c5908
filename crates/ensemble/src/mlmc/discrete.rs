//! The coupled sample of a level under a discrete noise (`time.noise = "two-point"` or
//! `"three-point"`, issue 26): the fine path on the discrete increments of the level's stream,
//! the coarse path on the coupled increments of [`phcf_core::coarse`], which have exactly the
//! fine law, so that the levels telescope exactly.
//!
//! The price, stated in [`phcf_core::coarse`]: no per-pair coupling of discrete increments
//! keeps the two paths together as δt → 0, so V_l = Var(P_l − P_{l−1}) tends to a constant
//! (β = 0, against β = 2 for Gaussian additive noise). Giles' algorithm ([`super::mlmc`]) is
//! still correct (its RMSE rests on the measured V_l and the weak order α, which is 1), but it
//! costs O(ε⁻³) like plain Monte Carlo, with a larger constant (README, "MLMC").

use super::level::Coupled;
use super::problem::Problem;
#[cfg(doc)]
use super::stream::LevelStream;
use super::stream::level_seed;
use phcf_core::{EulerMaruyama, Observables, coarse, discrete};

/// Sample `sample` of level `level` ≥ 1 under the three-point noise: the fine path at δt_l
/// with the increments ξ^k of the fine words u^k of [`LevelStream::with_noise`] (what
/// `phcf run` draws for replica `sample` under the level seed), and the coarse path at
/// δt_{l−1} with ζ^k = [`coarse::coarse_three_point`]`(u^{2k}, u^{2k+1})`. (The two-point
/// noise takes ζ^k = ξ^{2k}: `level::paired`.)
pub(crate) fn coupled_three_point(p: &Problem, level: u32, sample: u64) -> Coupled {
    assert!(level > 0, "level 0 has no coarse path");
    let model = p.model();
    let n = model.vehicles();
    let fine_scheme = EulerMaruyama::new(model, p.dt(level));
    let mut fine = p.initial().clone();
    let quantity = |s: &phcf_core::State| p.quantity().of(&Observables::of(model, s));
    let steps = p.steps(level);
    let (mut xi, mut xi2, mut zeta) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    // Three-point, l ≥ 1: the words of both fine steps, their increments and the coarse one.
    let seed = level_seed(p.seed(), level);
    let c = discrete::three_point_magnitude();
    let coarse_scheme = EulerMaruyama::new(model, p.dt(level - 1));
    let mut coarse_state = p.initial().clone();
    let (mut u1, mut u2) = (vec![0u32; n], vec![0u32; n]);
    for k in 0..steps / 2 {
        discrete::three_point_words(seed, sample as u32, 2 * k, &mut u1);
        discrete::three_point_words(seed, sample as u32, 2 * k + 1, &mut u2);
        for (x, &u) in xi.iter_mut().zip(&u1) {
            *x = discrete::three_point_of_word(u);
        }
        fine_scheme.step(&mut fine, &xi);
        for (x, &u) in xi2.iter_mut().zip(&u2) {
            *x = discrete::three_point_of_word(u);
        }
        fine_scheme.step(&mut fine, &xi2);
        for ((z, &a), &b) in zeta.iter_mut().zip(&u1).zip(&u2) {
            *z = coarse::coarse_three_point(a, b, c);
        }
        coarse_scheme.step(&mut coarse_state, &zeta);
    }
    Coupled {
        fine: quantity(&fine),
        coarse: quantity(&coarse_state),
        cost: n as u64 * (steps + steps / 2),
    }
}
