//! The counter-based streams of the MLMC levels: one per (seed, level, sample).

pub use phcf_core::{LEVEL_TAG, level_seed};
use phcf_core::{Noise, ReplicaStream};

/// The normals of the fine path of one MLMC sample, step by step.
///
/// # Stream contract (value-stable: changing it is a breaking change)
/// Sample `s` of level `l` under `seed` is the scheme's stream of replica `s` under the level
/// seed [`level_seed`]`(seed, l)`, its step k the **fine** step k of the level; the coarse
/// path sums pairs of fine normals. Under a discrete noise ([`Self::with_noise`]) the stream
/// is that replica's discrete increments under the level seed, and the coarse path takes the
/// coupled increment of each pair ([`phcf_core::coarse`]). The family's key, counter layout and tag are written, with
/// the rest of the contract, at [`LEVEL_TAG`] (phcf-core's `families`, beside every other
/// stream family).
#[derive(Debug, Clone)]
pub struct LevelStream(ReplicaStream);

impl LevelStream {
    /// The stream of sample `sample` of level `level` under `seed`, at fine step 0.
    pub fn new(seed: u64, level: u32, sample: u32) -> Self {
        LevelStream(ReplicaStream::new(level_seed(seed, level), sample))
    }

    /// The stream of sample `sample` of level `level` under `seed` drawing the increments of
    /// `noise` ([`ReplicaStream::with_noise`] under the level seed; [`Self::new`] for the
    /// Gaussian): under a discrete noise its step k is the **fine** step k of the level, as for
    /// the normals, and the coarse path takes the coupled increments of [`phcf_core::coarse`].
    pub fn with_noise(seed: u64, level: u32, sample: u32, noise: Noise) -> Self {
        LevelStream(ReplicaStream::with_noise(level_seed(seed, level), sample, noise))
    }

    /// Fills `out` with the normals of the current fine step and moves to the next one.
    #[inline]
    pub fn fill_step(&mut self, out: &mut [f64]) {
        self.0.fill_step(out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use phcf_core::philox4x32_10;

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
