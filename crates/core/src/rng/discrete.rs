//! The simplified weak increments of `time.noise` (Kloeden & Platen, Numerical Solution of
//! SDEs, §14.1): two-point ξ = ±1 and three-point ξ ∈ {−c, 0, c}, from the bits of a stream
//! family of their own ([`DISCRETE_NOISE_TAG`]).
//!
//! # Stream contract (value-stable: changing it is a breaking change)
//! Under the key (seed mod 2³², seed >> 32), the increments of (replica r, step k) come from
//! the Philox4x32-10 blocks x = (x₀, x₁, x₂, x₃) at the counters `[b, k mod 2³², TAG, r]`,
//! b = 0, 1, …, TAG = [`DISCRETE_NOISE_TAG`] (the scheme's steps are < 2³², so its word 2 is
//! 0, and the exact sampler's is its own tag: the families never meet). With the block's two
//! 64-bit words w₀ = x₁·2³² + x₀, w₁ = x₃·2³² + x₂ ([`super::ReplicaStream`]'s order):
//! - **two-point**: vehicle n (from 0) reads bit β = n mod 64 of word (n mod 128)/64 of block
//!   ⌊n/128⌋, and ξ_n = +1 if the bit is 0, −1 if it is 1: P(±1) = ½ exactly (one bit each).
//! - **three-point**: vehicle n reads the 32-bit word u = x_{n mod 4} of block ⌊n/4⌋, and
//!   ξ_n = +c if u < m, −c if m ≤ u < 2m, 0 if u ≥ 2m, with m = ⌊2³²/6⌋ = 715 827 882 and
//!   c = √(2³¹/m) (the f64 nearest). So P(+c) = P(−c) = m/2³² = 1/6 − 1/(3·2³¹)
//!   (1/6 − 1.55·10⁻¹⁰) and P(0) = 1 − 2m/2³², exactly: 2³² is not a multiple of 3, so no
//!   fixed number of bits gives 1/6; the threshold keeps the draw one word per vehicle, with
//!   no rejection. c is chosen so that E ξ² = 2m c²/2³² = 1 (up to the rounding of c): the
//!   first two moments, all that a linear model's mean and covariance see, are exact; the
//!   odd moments vanish by symmetry; E ξ⁴ = 2³¹/m = 3 (1 + 9.3·10⁻¹⁰) against the Gaussian's
//!   3, a difference far below any Monte-Carlo error (it enters the weak error of BAOAB at
//!   9.3·10⁻¹⁰ of its δt² term).
//!
//! So a step of N vehicles takes ⌈N/128⌉ blocks (two-point) or ⌈N/4⌉ (three-point), against
//! about N/2 and the ziggurat for the Gaussian; the lanes of a group
//! ([`crate::ReplicaGroup`], [`crate::BaoabGroup`]) compute the same blocks one replica per SIMD lane, and
//! every instruction set gives the same bits.

use super::philox::{block_words, philox4x32_10};
use crate::params::Noise;

/// Word 2 of the counters of the discrete increments ("WEAK" in ASCII).
pub const DISCRETE_NOISE_TAG: u32 = 0x5745_414b;

/// m = ⌊2³²/6⌋: a three-point word u gives +c below m, −c in [m, 2m), 0 above.
pub const THREE_POINT_THRESHOLD: u32 = 715_827_882;

/// c = √(2³¹/m), the magnitude of a nonzero three-point increment (≈ √3), so that E ξ² = 1.
pub fn three_point_magnitude() -> f64 {
    (2f64.powi(31) / f64::from(THREE_POINT_THRESHOLD)).sqrt()
}

/// The increments a Philox block gives: 128 (two-point) or 4 (three-point).
///
/// # Panics
/// For the Gaussian noise (not of this family).
pub(crate) fn per_block(noise: Noise) -> usize {
    match noise {
        Noise::TwoPoint => 128,
        Noise::ThreePoint => 4,
        Noise::Gaussian => unreachable!("the Gaussian noise is the scheme's family"),
    }
}

/// The blocks a step of `n` increments takes.
pub(crate) fn blocks(noise: Noise, n: usize) -> usize {
    n.div_ceil(per_block(noise))
}

/// ±1 from bit `bit` (0..64) of `w`: +1 for 0, −1 for 1 (the bit moved into the sign).
#[inline(always)]
pub(crate) fn two_point(w: u64, bit: u32) -> f64 {
    f64::from_bits(1f64.to_bits() | (w >> bit) << 63)
}

/// The three-point increment of the 32-bit word `u` (see the module's contract); `c` is
/// [`three_point_magnitude`].
#[inline(always)]
pub(crate) fn three_point(u: u32, c: f64) -> f64 {
    f64::from_bits(three_point_bits(u64::from(u), c.to_bits()))
}

/// [`three_point`] on the bits: `u` < 2³² in a 64-bit lane, `c` the bits of c. Only 64-bit
/// integer operations (subtract, logical shift, and, or), so that the lanes of a group
/// vectorise: u < 2m and u ≥ m are the sign bits of u − 2m and u − m.
#[inline(always)]
pub(crate) fn three_point_bits(u: u64, c: u64) -> u64 {
    let m = u64::from(THREE_POINT_THRESHOLD);
    let below_2m = u.wrapping_sub(2 * m) >> 63;
    let from_m = 1 ^ (u.wrapping_sub(m) >> 63);
    (c & below_2m.wrapping_neg()) | (from_m & below_2m) << 63
}

/// Increment `j` (`j < per_block`) of the block whose words are `w` ([w₀, w₁]).
#[inline(always)]
pub(crate) fn of_block(noise: Noise, w: [u64; 2], j: usize, c: f64) -> f64 {
    match noise {
        Noise::TwoPoint => two_point(w[j / 64], (j % 64) as u32),
        _ => three_point((w[j / 2] >> (32 * (j % 2))) as u32, c),
    }
}

/// The three-point increment of the 32-bit word `u` (+c below m, −c in [m, 2m), 0 above),
/// the value the scheme draws for the vehicle that reads `u` (the module's contract).
pub fn three_point_of_word(u: u32) -> f64 {
    three_point(u, three_point_magnitude())
}

/// The 32-bit words u of the three-point increments of (replica, step) under `seed`, one per
/// vehicle (the module's contract: word x_{n mod 4} of block ⌊n/4⌋), so that
/// [`three_point_of_word`] of `out[n]` is vehicle n's three-point increment: what the MLMC
/// coarse path needs beyond the increments (`super::coarse`).
pub fn three_point_words(seed: u64, replica: u32, step: u64, out: &mut [u32]) {
    let key = [seed as u32, (seed >> 32) as u32];
    for (b, chunk) in out.chunks_mut(4).enumerate() {
        let x = philox4x32_10([b as u32, step as u32, DISCRETE_NOISE_TAG, replica], key);
        chunk.copy_from_slice(&x[..chunk.len()]);
    }
}

/// The increments of (replica, step) under `key` into `out`, one per vehicle: the contract
/// computed block by block (the scalar reference of every faster path).
pub(crate) fn fill(noise: Noise, key: [u32; 2], replica: u32, step: u64, out: &mut [f64]) {
    let per = per_block(noise);
    let c = three_point_magnitude();
    for (b, chunk) in out.chunks_mut(per).enumerate() {
        let w =
            block_words(philox4x32_10([b as u32, step as u32, DISCRETE_NOISE_TAG, replica], key));
        for (j, x) in chunk.iter_mut().enumerate() {
            *x = of_block(noise, w, j, c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tag_is_its_ascii_word_and_distinct() {
        assert_eq!(DISCRETE_NOISE_TAG.to_be_bytes(), *b"WEAK");
        assert_ne!(u64::from(DISCRETE_NOISE_TAG), super::super::EXACT_STREAM_TAG);
        assert_ne!(DISCRETE_NOISE_TAG, 0, "the scheme's word 2");
    }

    /// The three-point law's exact probabilities and moments, from the threshold.
    #[test]
    fn three_point_probabilities_and_moments() {
        let m = f64::from(THREE_POINT_THRESHOLD);
        assert_eq!(THREE_POINT_THRESHOLD, ((1u64 << 32) / 6) as u32);
        let p = m / 2f64.powi(32);
        let c = three_point_magnitude();
        assert!((2.0 * p * c * c - 1.0).abs() <= 4.0 * f64::EPSILON, "E ξ² = {}", 2.0 * p * c * c);
        let kurtosis = 2.0 * p * c.powi(4);
        assert!((kurtosis / 3.0 - 1.0 - 9.3e-10).abs() < 1e-11, "E ξ⁴ = {kurtosis}");
        // The map at the edges of the three intervals.
        let t = THREE_POINT_THRESHOLD;
        assert_eq!(three_point(0, c), c);
        assert_eq!(three_point(t - 1, c), c);
        assert_eq!(three_point(t, c), -c);
        assert_eq!(three_point(2 * t - 1, c), -c);
        assert_eq!(three_point(2 * t, c).to_bits(), 0);
        assert_eq!(three_point(u32::MAX, c).to_bits(), 0);
        assert_eq!(two_point(0, 5), 1.0);
        assert_eq!(two_point(1 << 5, 5), -1.0);
        assert_eq!(two_point(u64::MAX, 63), -1.0);
    }

    /// The layout spelled out for one block: bit n of w₀ then of w₁ (two-point), the 32-bit
    /// words x₀..x₃ (three-point).
    #[test]
    fn the_layout_of_one_step() {
        let (key, r, k) = ([7, 9], 3, 1 << 32 | 5);
        let x = philox4x32_10([1, 5, DISCRETE_NOISE_TAG, 3], key);
        let mut out = vec![0.0; 200];
        fill(Noise::TwoPoint, key, r, k, &mut out);
        let w = [u64::from(x[1]) << 32 | u64::from(x[0]), u64::from(x[3]) << 32 | u64::from(x[2])];
        for j in 0..72 {
            let bit = w[j / 64] >> (j % 64) & 1;
            assert_eq!(out[128 + j], if bit == 0 { 1.0 } else { -1.0 }, "vehicle {}", 128 + j);
        }
        let mut out = vec![0.0; 7];
        fill(Noise::ThreePoint, key, r, k, &mut out);
        let c = three_point_magnitude();
        for j in 4..7 {
            assert_eq!(out[j].to_bits(), three_point(x[j - 4], c).to_bits(), "vehicle {j}");
        }
    }

    /// The words of [`three_point_words`] map to the increments [`fill`] draws.
    #[test]
    fn three_point_words_are_the_words_of_fill() {
        let seed = 9u64 << 32 | 7;
        for n in [1, 4, 7, 21] {
            let (mut u, mut want) = (vec![0; n], vec![0.0; n]);
            three_point_words(seed, 3, 5, &mut u);
            fill(Noise::ThreePoint, [7, 9], 3, 5, &mut want);
            let got: Vec<u64> = u.iter().map(|&u| three_point_of_word(u).to_bits()).collect();
            assert_eq!(got, want.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), "n = {n}");
        }
    }

    /// Frequencies of 2·10⁶ increments of each law against their exact probabilities, each
    /// count within 5 binomial standard errors (two-sided false alarm 5.7·10⁻⁷ per count).
    #[test]
    fn frequencies_are_the_stated_probabilities() {
        let c = three_point_magnitude();
        let m = f64::from(THREE_POINT_THRESHOLD) / 2f64.powi(32);
        for (noise, values, probs) in [
            (Noise::TwoPoint, vec![1.0, -1.0], vec![0.5, 0.5]),
            (Noise::ThreePoint, vec![c, -c, 0.0], vec![m, m, 1.0 - 2.0 * m]),
        ] {
            let mut counts = vec![0u64; values.len()];
            let mut out = vec![0.0; 20];
            let steps = 100_000;
            for k in 0..steps {
                fill(noise, [11, 0], (k % 7) as u32, k, &mut out);
                for x in &out {
                    counts[values.iter().position(|v| v == x).expect("a value of the law")] += 1;
                }
            }
            let total = (steps * 20) as f64;
            for (i, (&n, &p)) in counts.iter().zip(&probs).enumerate() {
                let se = (total * p * (1.0 - p)).sqrt();
                let z = (n as f64 - total * p) / se;
                assert!(z.abs() < 5.0, "{}: value {i}: count {n}, z = {z}", noise.name());
            }
        }
    }
}
