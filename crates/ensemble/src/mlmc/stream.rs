//! The counter-based streams of the MLMC levels: one per (seed, level, sample).

use phcf_core::{ReplicaStream, philox4x32_10};

/// The tag of the MLMC family in the key derivation, "MLMC" in ASCII.
pub const LEVEL_TAG: u32 = 0x4d4c_4d43;

/// The normals of the fine path of one MLMC sample, step by step.
///
/// # Stream contract (value-stable: changing it is a breaking change)
/// - The key of level `l` under `seed` is derived with Philox4x32-10 itself:
///   `x = philox4x32_10([l, 0, 0, LEVEL_TAG], [seed mod 2³², seed >> 32])` and the level seed
///   is `x1·2³² + x0`. The scheme's family ([`ReplicaStream`] keyed by the seed) never sees
///   this key but by a 2⁻⁶⁴ accident, and different levels have unrelated keys, so the samples
///   of different levels are independent, as MLMC requires.
/// - Sample `s` of level `l` (s < 2³²) is the scheme's stream of replica `s` under the level
///   seed: its step `k` gives the normals ξ^k (one per vehicle, in vehicle order) of **fine**
///   step k of the level, δt_l = δt_0/2^l. So the normals of (level, sample, fine step) are a
///   pure function of the seed: bit-identical for any thread count and block split.
/// - The coarse path of level l ≥ 1 (step δt_{l−1}) takes, for its step k, the normal
///   (ξ^{2k}_n + ξ^{2k+1}_n)/√2 of each vehicle n: the sum of the two fine Brownian increments
///   σ√δt_l (ξ^{2k} + ξ^{2k+1}) = σ√δt_{l−1} (ξ^{2k} + ξ^{2k+1})/√2, so both paths see the same
///   Brownian path (this is the coupling, not a separate stream).
#[derive(Debug, Clone)]
pub struct LevelStream(ReplicaStream);

impl LevelStream {
    /// The stream of sample `sample` of level `level` under `seed`, at fine step 0.
    pub fn new(seed: u64, level: u32, sample: u32) -> Self {
        LevelStream(ReplicaStream::new(level_seed(seed, level), sample))
    }

    /// Fills `out` with the normals of the current fine step and moves to the next one.
    #[inline]
    pub fn fill_step(&mut self, out: &mut [f64]) {
        self.0.fill_step(out);
    }
}

/// The seed of the streams of level `level` under `seed` (see [`LevelStream`]).
pub fn level_seed(seed: u64, level: u32) -> u64 {
    let x = philox4x32_10([level, 0, 0, LEVEL_TAG], [seed as u32, (seed >> 32) as u32]);
    u64::from(x[1]) << 32 | u64::from(x[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(seed: u64, level: u32, sample: u32, k: u64) -> Vec<f64> {
        let mut s = LevelStream::new(seed, level, sample);
        let mut out = vec![0.0; 5];
        for _ in 0..=k {
            s.fill_step(&mut out);
        }
        out
    }

    /// The contract spelled out: the level seed is the first two words of one Philox block,
    /// and the stream is the scheme's replica stream under it.
    #[test]
    fn level_stream_is_the_replica_stream_under_the_derived_key() {
        let x = philox4x32_10([3, 0, 0, 0x4d4c_4d43], [7, 0]);
        let seed = (u64::from(x[1]) << 32) | u64::from(x[0]);
        assert_eq!(level_seed(7, 3), seed);
        let mut r = ReplicaStream::new(seed, 11);
        let mut want = vec![0.0; 5];
        r.fill_step(&mut want);
        r.fill_step(&mut want);
        assert_eq!(step(7, 3, 11, 1), want);
    }

    #[test]
    fn streams_differ_by_level_sample_step_and_from_the_scheme() {
        let a = step(7, 2, 5, 3);
        assert_ne!(a, step(7, 1, 5, 3));
        assert_ne!(a, step(7, 2, 6, 3));
        assert_ne!(a, step(7, 2, 5, 4));
        assert_ne!(a, step(8, 2, 5, 3));
        let mut r = ReplicaStream::new(7, 5);
        let mut b = vec![0.0; 5];
        for _ in 0..4 {
            r.fill_step(&mut b);
        }
        assert_ne!(a, b, "the MLMC family must not be the scheme's");
    }
}
