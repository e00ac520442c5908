//! Every stream family of phcf: its key, its counter layout and its tag, in one file.
//!
//! All randomness of phcf is Philox4x32-10 ([`crate::philox4x32_10`], pinned against
//! Random123's published vectors) under a key of two 32-bit words, and all its normals are
//! those of the stream construction of [`crate::ReplicaStream`]: under the key (k₀, k₁), the
//! normals of (replica r, step k) are drawn in order by rand_distr's ziggurat from the words
//! of the blocks at the counters `[block i, k mod 2³², k >> 32, r]`, i = 0, 1, …
//! A *family* is the set of (key, counter) pairs that one use of that construction reads;
//! the families below never share a pair (but by the accidents stated), so their draws are
//! independent.
//!
//! | family | key | counter `[w0, w1, w2, w3]` | tag |
//! |---|---|---|---|
//! | the scheme's replica streams | the seed | `[i, k, 0, r]`, k < 2³² the time step | none: w2 = 0 |
//! | the exact sampler | the seed | `[i, 2m + h, EXACT_STREAM_TAG, r]` | w2 = [`EXACT_STREAM_TAG`] |
//! | the discrete increments (`time.noise` two-point, three-point) | the seed | `[b, k, DISCRETE_NOISE_TAG, r]`, k < 2³² the time step | w2 = [`crate::discrete::DISCRETE_NOISE_TAG`] |
//! | MLMC level keys | the seed | `[l, 0, 0, LEVEL_TAG]` (one block per level) | w3 = [`LEVEL_TAG`] |
//! | MLMC samples | [`level_seed`]`(seed, l)` | the scheme's (or, under a discrete noise, the discrete increments'), r = the sample, k = the fine step | the key |
//! | sweep cell seeds | the sweep's seed | `[c, 0, 0, CELL_SEED_WORD]` (one block per cell) | w3 = [`CELL_SEED_WORD`] |
//! | AMS run keys (`phcf rare`) | the seed | `[run, 0, 0, RARE_TAG]` (one block per run: two keys) | w3 = [`RARE_TAG`] |
//! | AMS paths | [`rare_keys`]`(seed, run).0` | `[i, k, q, j]`: iteration q, replica j, time step k | the key |
//! | AMS survivor picks | [`rare_keys`]`(seed, run).1` | `[j, q, a, 0]`: attempt a of replica j's pick at iteration q | the key |
//!
//! The key of a seed s is always (s mod 2³², s >> 32).
//!
//! # The scheme's replica streams (value-stable: changing them is a breaking change)
//! Replica r of `seed` is [`crate::ReplicaStream::new`]`(seed, r)`, and its step k gives the N
//! normals ξ^k (one per vehicle, in vehicle order) of time step k. Euler–Maruyama
//! ([`crate::EulerMaruyama`]) and BAOAB ([`crate::Baoab`], through its O step) both read these
//! normals: BAOAB is no family of its own. The time grid has fewer than 2³² steps
//! ([`crate::TimeGrid`]), so word 2 of the counter (k >> 32) is always 0: the room above is
//! the exact sampler's. The lanes of a group ([`crate::ReplicaGroup`], [`crate::BaoabGroup`])
//! and every instruction set draw the same normals, bit for bit.
//!
//! # The discrete increments (value-stable)
//! Under `time.noise = "two-point"` or `"three-point"` the scheme's increments of (replica r,
//! step k) are not the normals above but the discrete ones of [`crate::discrete`]: bit n
//! (two-point) or 32-bit word n (three-point) of the blocks at `[b, k, DISCRETE_NOISE_TAG, r]`,
//! with the thresholds and exact probabilities stated there. Both laws read the same
//! counters (a run uses one of them), so a two-point and a three-point run of one seed share
//! their bits. Euler–Maruyama and BAOAB read them as they read the normals.
//!
//! # Value stability
//! Every tag, layout and derivation in this file is part of the output contract: the same
//! (seed, replica, step) gives the same normals in every version, on every machine and
//! instruction set ([`crate::Isa`]), for any thread count, block size or shard split, and a
//! resumed run continues the exact stream. **Changing any of them is a breaking change** (it
//! changes every output byte of the runs that use the family). The tests below pin the tags
//! and the derived keys; `tests/value_stability.rs` and `tests/stats_stability.rs` pin the
//! output digests of the scheme's and the exact sampler's runs, `tests/sweep.rs` the cell
//! seeds. A new family takes a tag of its own here, documented the same way.
//!
//! # Where the families can meet
//! - The level keys and the cell seeds are blocks of step 0 of the scheme's replica
//!   `LEVEL_TAG` (1 296 845 123) and `CELL_SEED_WORD` (1 398 228 293) under the same seed: a
//!   plain run would need more than 1.29·10⁹ replicas to read them, and it would use them as
//!   normals, not as keys.
//! - Two keys (two seeds, levels or cells) give unrelated streams; two derived keys coincide
//!   with probability 2⁻⁶⁴ per pair (2⁻⁶³ for the 63-bit cell seeds).

use super::philox::{block_words, philox4x32_10};

/// The word 2 of the Philox counter of the exact sampler's streams (ASCII "EXAC").
///
/// # Stream contract (value-stable: changing it is a breaking change)
/// The 2N normals of record step m (from record m to m + 1) of replica r are, in the order of
/// the coordinates y of [`crate::ExactStep`], the N normals of [`crate::ReplicaStream`] at the
/// step [`exact_stream_step`]`(m, 0)` = `EXACT_STREAM_TAG · 2³² + 2m`, then the N normals of
/// the step [`exact_stream_step`]`(m, 1)` = `EXACT_STREAM_TAG · 2³² + 2m + 1`: Philox4x32-10
/// keyed by the seed with the counters `[block i, 2m + h, EXACT_STREAM_TAG, r]`, h = 0, 1. A
/// family of its own, because the paper's scheme has fewer than 2³² steps and so always has
/// word 2 = 0. (Two steps of N normals rather than one of 2N, so
/// that [`crate::ReplicaGroup::normals`] draws them for 8 replicas at once.)
pub const EXACT_STREAM_TAG: u64 = 0x4558_4143;

/// The stream step of half `half` (0: normals 0..N, 1: normals N..2N) of record step m of the
/// exact sampler (see [`EXACT_STREAM_TAG`]).
///
/// # Panics
/// If m ≥ 2³¹ or `half` > 1.
pub fn exact_stream_step(record_step: u64, half: u64) -> u64 {
    assert!(record_step < 1 << 31 && half < 2, "record step {record_step} < 2^31, half {half}");
    (EXACT_STREAM_TAG << 32) | (2 * record_step + half)
}

/// The tag of the MLMC family in the key derivation, "MLMC" in ASCII.
///
/// # Stream contract (value-stable: changing it is a breaking change)
/// - The key of level `l` under `seed` is derived with Philox4x32-10 itself:
///   `x = philox4x32_10([l, 0, 0, LEVEL_TAG], [seed mod 2³², seed >> 32])` and the level seed
///   is `x1·2³² + x0` ([`level_seed`]). The scheme's family (keyed by the seed) never sees this
///   key but by a 2⁻⁶⁴ accident, and different levels have unrelated keys, so the samples of
///   different levels are independent, as MLMC requires.
/// - Sample `s` of level `l` (s < 2³²) is the scheme's stream of replica `s` under the level
///   seed: its step `k` gives the normals ξ^k (one per vehicle, in vehicle order) of **fine**
///   step k of the level, δt_l = δt_0/2^l. So the normals of (level, sample, fine step) are a
///   pure function of the seed: bit-identical for any thread count and block split.
/// - The coarse path of level l ≥ 1 (step δt_{l−1}) takes, for its step k, the normal
///   (ξ^{2k}_n + ξ^{2k+1}_n)/√2 of each vehicle n: the sum of the two fine Brownian increments
///   σ√δt_l (ξ^{2k} + ξ^{2k+1}) = σ√δt_{l−1} (ξ^{2k} + ξ^{2k+1})/√2, so both paths see the same
///   Brownian path (this is the coupling, not a separate stream).
/// - Under a discrete `time.noise` the fine step k of sample s is the discrete family's step k
///   of replica s under the level seed (what the scheme's run draws for that replica under that
///   seed), and the coarse step k takes the coupled increment of the fine pair (2k, 2k + 1) of
///   [`crate::coarse`] (two-point: the first; three-point: a function of the two 32-bit
///   words), which has exactly the fine law. Again no separate stream.
pub const LEVEL_TAG: u32 = 0x4d4c_4d43;

/// The seed of the streams of level `level` under `seed` (see [`LEVEL_TAG`]).
pub fn level_seed(seed: u64, level: u32) -> u64 {
    let x = philox4x32_10([level, 0, 0, LEVEL_TAG], [seed as u32, (seed >> 32) as u32]);
    block_words(x)[0]
}

/// The counter word of the cell-seed family of `phcf sweep --independent-cells` ("SWEE").
///
/// # Stream contract (value-stable: changing it is a breaking change)
/// Cell c of a sweep under `seed` runs every family above under its own seed
/// [`cell_seed`]`(seed, c)`: the first 63 bits (`(x1·2³² + x0) >> 1`) of Philox4x32-10 keyed by
/// the sweep's seed at the counter `[c, 0, 0, CELL_SEED_WORD]`, a pure function of (seed, cell)
/// in 0 ..= 2⁶³ − 1 as `ensemble.seed` allows. Without `--independent-cells` every cell runs
/// under the sweep's seed (common random numbers).
pub const CELL_SEED_WORD: u32 = 0x5357_4545;

/// The seed of cell `cell` of a sweep under `seed` with `--independent-cells` (see
/// [`CELL_SEED_WORD`]).
pub fn cell_seed(seed: u64, cell: u32) -> u64 {
    let x = philox4x32_10([cell, 0, 0, CELL_SEED_WORD], [seed as u32, (seed >> 32) as u32]);
    block_words(x)[0] >> 1
}

/// The tag of the family of adaptive multilevel splitting (`phcf rare`), "RARE" in ASCII.
///
/// # Stream contract (value-stable: changing it is a breaking change)
/// - Run `run` under `seed` has two keys, the four words of one Philox4x32-10 block
///   `x = philox4x32_10([run, 0, 0, RARE_TAG], [seed mod 2³², seed >> 32])`: the path key
///   `x1·2³² + x0` and the pick key `x3·2³² + x2` ([`rare_keys`]). The scheme's family never
///   sees them but by a 2⁻⁶⁴ accident, and different runs have unrelated keys, so the runs are
///   independent.
/// - The path that replica j (< 2³²) starts at iteration q (< 2³²; q = 0 is the initial
///   sampling, q ≥ 1 a branch) draws the N normals of its step from time step k to k + 1
///   (k < 2³²) from [`crate::ReplicaStream`]`::new(path key, j)` at the stream step
///   [`rare_stream_step`]`(q, k)` = `q·2³² + k`: Philox counters `[block i, k, q, j]`. A branch
///   of iteration q continues on counters no other path reads (another q or j), so its
///   continuation is fresh; the initial paths (q = 0) are the scheme's replica streams under
///   the path key.
/// - Attempt a of the pick of replica j at iteration q is the 64-bit word `x1·2³² + x0` of
///   `philox4x32_10([j, q, a, 0], pick key)`; the survivor is chosen by Lemire's
///   multiply-and-reject, exactly uniform (a rejected attempt moves to a + 1).
///
/// So a run's result is a pure function of (seed, run): bit-identical for any thread count.
pub const RARE_TAG: u32 = 0x5241_5245;

/// The (path key, pick key) of AMS run `run` under `seed` (see [`RARE_TAG`]).
pub fn rare_keys(seed: u64, run: u32) -> (u64, u64) {
    let x = philox4x32_10([run, 0, 0, RARE_TAG], [seed as u32, (seed >> 32) as u32]);
    let [a, b] = block_words(x);
    (a, b)
}

/// The stream step of time step `step` of the path started at iteration `iteration` (see
/// [`RARE_TAG`]): `iteration·2³² + step`.
///
/// # Panics
/// If `step` ≥ 2³² or `iteration` ≥ 2³².
pub fn rare_stream_step(iteration: u64, step: u64) -> u64 {
    assert!(step < 1 << 32 && iteration < 1 << 32, "step {step}, iteration {iteration} < 2^32");
    (iteration << 32) | step
}

/// Attempt `attempt` of the uniform pick of replica `replica` at iteration `iteration` under
/// the pick key `key` (see [`RARE_TAG`]): one 64-bit word.
pub fn rare_pick_word(key: u64, iteration: u32, replica: u32, attempt: u32) -> u64 {
    let x = philox4x32_10([replica, iteration, attempt, 0], [key as u32, (key >> 32) as u32]);
    block_words(x)[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tags are the ASCII words they are said to be, and distinct.
    #[test]
    fn the_tags_are_their_ascii_words() {
        assert_eq!(EXACT_STREAM_TAG.to_be_bytes()[4..], *b"EXAC");
        assert_eq!(LEVEL_TAG.to_be_bytes(), *b"MLMC");
        assert_eq!(CELL_SEED_WORD.to_be_bytes(), *b"SWEE");
        assert_eq!(RARE_TAG.to_be_bytes(), *b"RARE");
    }

    /// The exact sampler's steps: the tag in word 2 (the high half), 2m + h in word 1.
    #[test]
    fn the_exact_family_is_disjoint_from_the_scheme() {
        assert_eq!(exact_stream_step(5, 0) >> 32, EXACT_STREAM_TAG);
        assert_eq!(exact_stream_step(5, 0) as u32, 10);
        assert_eq!(exact_stream_step(5, 1) as u32, 11);
        // The scheme's steps are < 2³² (TimeGrid), so its word 2 is always 0.
        const { assert!(EXACT_STREAM_TAG > 0 && EXACT_STREAM_TAG < 1 << 32) };
    }

    /// The derived keys, spelled out: the first two words of one Philox block, and their
    /// values pinned.
    #[test]
    fn derived_keys_are_one_philox_block_and_value_stable() {
        let x = philox4x32_10([3, 0, 0, 0x4d4c_4d43], [7, 0]);
        assert_eq!(level_seed(7, 3), (u64::from(x[1]) << 32) | u64::from(x[0]));
        let x = philox4x32_10([5, 0, 0, 0x5357_4545], [7, 0]);
        assert_eq!(cell_seed(7, 5), ((u64::from(x[1]) << 32) | u64::from(x[0])) >> 1);
        assert_eq!(level_seed(42, 0), LEVEL_SEED_42_0);
        assert_eq!(cell_seed(42, 1), CELL_SEED_42_1);
        assert_ne!(level_seed(42, 1), level_seed(42, 0));
        assert_ne!(level_seed(43, 0), level_seed(42, 0));
        assert!((0..1000).all(|c| cell_seed(u64::MAX, c) < 1 << 63));
    }

    /// The AMS keys are the four words of one block, the stream steps put the iteration in
    /// word 2 of the counter, and the values are pinned.
    #[test]
    fn rare_keys_are_one_block_and_value_stable() {
        let x = philox4x32_10([3, 0, 0, 0x5241_5245], [7, 0]);
        let (a, b) = rare_keys(7, 3);
        assert_eq!(a, (u64::from(x[1]) << 32) | u64::from(x[0]));
        assert_eq!(b, (u64::from(x[3]) << 32) | u64::from(x[2]));
        assert_ne!(rare_keys(7, 4), rare_keys(7, 3));
        assert_eq!(rare_stream_step(5, 9), (5 << 32) | 9);
        let y = philox4x32_10([2, 5, 1, 0], [b as u32, (b >> 32) as u32]);
        assert_eq!(rare_pick_word(b, 5, 2, 1), (u64::from(y[1]) << 32) | u64::from(y[0]));
        assert_eq!(rare_keys(42, 0), RARE_KEYS_42_0);
    }

    /// `rare_keys(42, 0)`, recorded when the family was added.
    const RARE_KEYS_42_0: (u64, u64) = (7_991_923_100_540_341_118, 5_880_323_935_346_276_416);

    /// `level_seed(42, 0)` and `cell_seed(42, 1)`, recorded when the families were gathered
    /// here (and checked against an independent transcription of Philox4x32-10).
    const LEVEL_SEED_42_0: u64 = 2_090_013_384_806_888_775;
    const CELL_SEED_42_1: u64 = 6_441_177_528_997_945_087;
}
