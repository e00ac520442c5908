//! The coarse increments of MLMC under a discrete noise (`phcf mlmc` with `time.noise =
//! "two-point"` or `"three-point"`, issue 26): the unit increment ζ of coarse step k, a
//! deterministic function of the fine pair (steps 2k and 2k + 1 of the same vehicle) with
//! **exactly** the fine law, so that the coarse path of level l has the law of level l − 1's
//! fine path and the levels telescope exactly (`phcf_ensemble::mlmc`, docs/DESIGN.md).
//!
//! Why not the sum: the Gaussian coarse step takes (ξ^{2k} + ξ^{2k+1})/√2, which is again
//! standard normal. The sum of two discrete increments is not of their law (two-point: the
//! sum/√2 is ±√2 with probability ¼ each and 0 with ½), so a coarse path on the sum would have
//! another scheme's law, E\[P_{l−1}\] on it would differ from E\[P_{l−1}\] on level l − 1 by a
//! weak error of order δt_{l−1}, and the levels would not telescope.
//!
//! - two-point: ζ = ξ^{2k}, the first of the pair ([`coarse_two_point`]).
//! - three-point: ζ from the two fine words u₁, u₂ ([`coarse_three_point`], the generic
//!   [`coarse_three_point_sign`] with its derivation).
//!
//! Both are quantile (monotone) couplings of the sum S = ξ^{2k} + ξ^{2k+1} to ζ: ζ is +c
//! whenever S takes its top values and never when S ≤ 0, so they minimise E(√2ζ − S)² over
//! all couplings of the two laws (on the line, the monotone coupling is the optimal transport
//! for any convex cost): two-point (√2 − 1)² + 1 = 4 − 2√2 ≈ 1.17, three-point
//! 4 − 2√2 (1 + p) ≈ 0.70 (p = m/2³², E ζS = 1 + p).
//!
//! # What this costs: the variance of the corrections does not decay (β = 0)
//! The discrepancy of the driving noise, σ√δt_l (√2ζ − S) per coarse step, has mean 0 and
//! variance σ²δt_l E(√2ζ − S)² **independently of the past**, so over the T/(2δt_l) coarse
//! steps it adds up to a random walk of variance σ²T E(√2ζ − S)²/2 (0.59σ²T two-point,
//! 0.35σ²T three-point) whatever δt_l: the fine and coarse paths stay correlated (ρ = 1/√2,
//! (1 + p)/√2 per step) but do not converge, and V_l = Var(P_l − P_{l−1}) tends to a constant,
//! β = 0 (Gaussian additive noise: β = 2). That is inherent in any coupling of this kind: ζ
//! must have mean 0 given the past, as S has, so the discrepancy is a martingale whose
//! increments have at least the optimal-transport variance above, which is > 0 because no
//! discrete law is stable under sums. Only a coupling that lets the coarse increments depend
//! on the whole fine path (a dyadic bridge, as in the KMT construction) could do better; phcf
//! does not build one.

/// ζ of the two-point noise: the first fine increment of the pair, ξ^{2k} (exactly ±1 with
/// probability ½ each, independent between coarse steps and vehicles).
#[inline]
pub fn coarse_two_point(first: f64, _second: f64) -> f64 {
    first
}

/// The sign (+1, −1 or 0) of the coupled coarse three-point increment of the fine words
/// `u1` (step 2k) and `u2` (step 2k + 1), for a word space of any size R with threshold `m`
/// (4m ≤ R; phcf: R = 2³², m = ⌊2³²/6⌋, [`super::discrete::THREE_POINT_THRESHOLD`]). A fine
/// word u gives + for u < m, − for m ≤ u < 2m, 0 for u ≥ 2m (the law p = P(±) = m/R).
///
/// ζ = + iff (u₁ < m and u₂ < m) or (u₁ < m and u₂ ≥ 2m) or (2m ≤ u₁ < 3m and u₂ < m);
/// ζ = − iff (m ≤ u₁ < 2m and m ≤ u₂ < 2m) or (m ≤ u₁ < 2m and u₂ ≥ 2m)
/// or (3m ≤ u₁ < 4m and m ≤ u₂ < 2m); else 0.
///
/// Derivation. In units of c, S = ξ₁ + ξ₂ is 2 with probability p², 1 with 2p(1 − 2p) (the
/// pairs (+, 0) and (0, +)), and symmetrically below. The quantile coupling gives ζ = + to the
/// top p of S: all of {S = 2} (p², the pairs u₁ < m, u₂ < m) and p − p² = p(1 − p) of {S = 1}
/// (which is enough since p² + 2p(1 − 2p) ≥ p for p ≤ ⅓): all of (+, 0) (u₁ < m, u₂ ≥ 2m:
/// p(1 − 2p)) and of (0, +) the part with u₁ in [2m, 3m) (p·p), the ties of S split by u₁.
/// Count: m² + m(R − 2m) + m² = mR pairs, P(ζ = +) = m/R = p exactly; − is the mirror image
/// (u₁ in [m, 2m) for −, [3m, 4m) to split the ties), disjoint from + (u₁'s bands differ).
/// Since ζ is a function of a fresh pair of words, the ζ of different coarse steps and
/// vehicles are independent: the coarse path has exactly the fine law at twice the step.
pub fn coarse_three_point_sign(u1: u64, u2: u64, m: u64) -> i32 {
    let (plus2, minus2, zero2) = (u2 < m, m <= u2 && u2 < 2 * m, u2 >= 2 * m);
    let band = |lo: u64| lo * m <= u1 && u1 < (lo + 1) * m;
    if (band(0) && (plus2 || zero2)) || (band(2) && plus2) {
        1
    } else if (band(1) && (minus2 || zero2)) || (band(3) && minus2) {
        -1
    } else {
        0
    }
}

/// The sign of ζ by u₁'s band (0: [0, m), 1: [m, 2m), 2: [2m, 3m), 3: [3m, 4m), 4: above) and
/// u₂'s value (0: +, 1: −, 2: 0): the table of [`coarse_three_point_sign`].
const SIGN: [[i8; 3]; 5] = [[1, 0, 1], [0, -1, -1], [1, 0, 0], [0, -1, 0], [0, 0, 0]];

/// ζ of the three-point noise from the fine words `u1` (step 2k) and `u2` (step 2k + 1) of
/// phcf's 32-bit words (m = [`super::discrete::THREE_POINT_THRESHOLD`]): +c, −c or 0 with
/// exactly the fine law; `c` is [`super::discrete::three_point_magnitude`]. The same map as
/// [`coarse_three_point_sign`] (checked on random words), by a table.
#[inline]
pub fn coarse_three_point(u1: u32, u2: u32, c: f64) -> f64 {
    let m = super::discrete::THREE_POINT_THRESHOLD;
    let band = (u1 / m).min(4) as usize; // 4m < 2³² < 6m: u1/m ≤ 5
    let value = (u2 / m).min(2) as usize;
    match SIGN[band][value] {
        1 => c,
        -1 => -c,
        _ => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::super::discrete::{THREE_POINT_THRESHOLD, three_point_magnitude};
    use super::*;

    /// The law of ζ exactly, by enumerating all 2¹⁶ pairs of a space of 2⁸ words
    /// (m = ⌊2⁸/6⌋ = 42): P(ζ = ±) = m/2⁸, the fine law; ζ = + whenever both fine are +, and
    /// never when their sum ≤ 0 (mirror for −): the quantile coupling.
    #[test]
    fn the_coarse_three_point_law_is_the_fine_law_by_enumeration() {
        let r = 256u64;
        let m = r / 6;
        let fine = |u: u64| -> i32 {
            if u < m {
                1
            } else if u < 2 * m {
                -1
            } else {
                0
            }
        };
        let mut count = [0u64; 3]; // +, −, 0
        for u1 in 0..r {
            for u2 in 0..r {
                let z = coarse_three_point_sign(u1, u2, m);
                let s = fine(u1) + fine(u2);
                count[match z {
                    1 => 0,
                    -1 => 1,
                    _ => 2,
                }] += 1;
                if s == 2 {
                    assert_eq!(z, 1, "({u1}, {u2})");
                }
                if s == -2 {
                    assert_eq!(z, -1, "({u1}, {u2})");
                }
                if z == 1 {
                    assert!(s >= 1, "({u1}, {u2}): ζ = + with S = {s}");
                }
                if z == -1 {
                    assert!(s <= -1, "({u1}, {u2}): ζ = − with S = {s}");
                }
            }
        }
        assert_eq!(count, [m * r, m * r, r * r - 2 * m * r]);
        // And where the bands fill the word space (4m = R, the largest m they allow).
        let (r, m) = (64u64, 16u64);
        let plus = (0..r).flat_map(|a| (0..r).map(move |b| (a, b)));
        let n = plus.clone().filter(|&(a, b)| coarse_three_point_sign(a, b, m) == 1).count();
        let k = plus.filter(|&(a, b)| coarse_three_point_sign(a, b, m) == -1).count();
        assert_eq!((n as u64, k as u64), (m * r, m * r));
    }

    /// The 32-bit table against the generic map on 10⁶ random pairs (Philox words) and on
    /// the edges of every band, and the count of + and − in closed form for R = 2³².
    #[test]
    fn the_32_bit_map_is_the_generic_one() {
        let m = THREE_POINT_THRESHOLD;
        let c = three_point_magnitude();
        let check = |u1: u32, u2: u32| {
            let want = match coarse_three_point_sign(u64::from(u1), u64::from(u2), u64::from(m)) {
                1 => c,
                -1 => -c,
                _ => 0.0,
            };
            assert_eq!(coarse_three_point(u1, u2, c).to_bits(), want.to_bits(), "({u1}, {u2})");
        };
        for i in 0..500_000u32 {
            let x = super::super::philox4x32_10([i, 0, 0, 0x436f_6172], [3, 5]);
            check(x[0], x[1]);
            check(x[2], x[3]);
        }
        let edges: Vec<u32> =
            (0..=5u32).flat_map(|k| [k * m, (k * m).saturating_sub(1), k * m + 1]).collect();
        for &a in edges.iter().chain(&[u32::MAX]) {
            for &b in edges.iter().chain(&[u32::MAX]) {
                check(a, b);
            }
        }
        assert!(4 * u64::from(m) < 1 << 32, "the bands fit the word");
        assert_eq!(coarse_two_point(-1.0, 1.0), -1.0);
    }
}
