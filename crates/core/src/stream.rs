//! The counter-based streams of standard normals: one per (seed, replica, step).

use crate::philox::philox4x32_10_lanes;
use rand_core::{Infallible, TryRng};
use rand_distr::{Distribution, StandardNormal};

/// The random stream of one replica, seekable to any step.
///
/// # Stream contract (value-stable: changing it is a breaking change)
/// - Generator: Philox4x32-10 (Random123), key = (seed mod 2³², seed >> 32).
/// - Counter of block `i` of replica `r` at step `k`: `[i, k mod 2³², k >> 32, r]`
///   (replica indices are < 2³²). Each block gives two 64-bit words, `w0 = x1·2³² + x0` then
///   `w1 = x3·2³² + x2`.
/// - The normals of step `k` are drawn in vehicle order from blocks i = 0, 1, 2, … of that step
///   by rand_distr's `StandardNormal` (the 256-layer ziggurat of Doornik, exact in law), which
///   consumes one 64-bit word per attempt. So the increments ξ^k of replica r are a pure
///   function of (seed, r, k): the same for any thread count, block size or shard split, and a
///   resumed run continues the exact stream.
#[derive(Debug, Clone)]
pub struct ReplicaStream {
    key: [u32; 2],
    replica: u32,
    step: u64,
    block: u32,
    buf: [u64; WORDS],
    used: usize,
}

/// Philox blocks computed per refill: consecutive blocks i..i+4 of the step, in order, so the
/// stream is the same as block by block (unused words are dropped at the end of a step).
const LANES: usize = 4;
const WORDS: usize = 2 * LANES;

impl ReplicaStream {
    /// The stream of `replica` under `seed`, positioned at step 0.
    pub fn new(seed: u64, replica: u32) -> Self {
        let mut s = ReplicaStream {
            key: [seed as u32, (seed >> 32) as u32],
            replica,
            step: 0,
            block: 0,
            buf: [0; WORDS],
            used: WORDS,
        };
        s.seek(0);
        s
    }

    /// Positions the stream at the first draw of step `step`.
    #[inline]
    pub fn seek(&mut self, step: u64) {
        self.step = step;
        self.block = 0;
        self.used = WORDS;
    }

    /// The step the stream is positioned in.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// Fills `out` with the standard normals of the current step, then moves to the next step.
    #[inline]
    pub fn fill_step(&mut self, out: &mut [f64]) {
        for x in out.iter_mut() {
            *x = StandardNormal.sample(self);
        }
        self.seek(self.step + 1);
    }

    #[inline(always)]
    fn word(&mut self) -> u64 {
        if self.used == WORDS {
            let (lo, hi) = (self.step as u32, (self.step >> 32) as u32);
            let ctrs: [[u32; 4]; LANES] =
                std::array::from_fn(|i| [self.block.wrapping_add(i as u32), lo, hi, self.replica]);
            let x = philox4x32_10_lanes(ctrs, self.key);
            for (i, b) in x.iter().enumerate() {
                self.buf[2 * i] = u64::from(b[1]) << 32 | u64::from(b[0]);
                self.buf[2 * i + 1] = u64::from(b[3]) << 32 | u64::from(b[2]);
            }
            self.block = self.block.wrapping_add(LANES as u32);
            self.used = 0;
        }
        let w = self.buf[self.used];
        self.used += 1;
        w
    }
}

impl TryRng for ReplicaStream {
    type Error = Infallible;

    #[inline]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok(self.word() as u32)
    }

    #[inline]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.word())
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(8) {
            let w = self.word().to_le_bytes();
            chunk.copy_from_slice(&w[..chunk.len()]);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn normals(seed: u64, replica: u32, step: u64, n: usize) -> Vec<f64> {
        let mut s = ReplicaStream::new(seed, replica);
        s.seek(step);
        let mut out = vec![0.0; n];
        s.fill_step(&mut out);
        out
    }

    /// Value stability: the first normals of (seed 42, replica 7, step 0) are pinned.
    /// A change here is a change of stream, which is a breaking change.
    #[test]
    fn value_stability_seed_42_replica_7_step_0() {
        let got = normals(42, 7, 0, 4);
        let want: [u64; 4] = PINNED;
        let got_bits: Vec<u64> = got.iter().map(|x| x.to_bits()).collect();
        assert_eq!(got_bits, want, "values {got:?}");
    }
    /// −2.4477404878815823, −0.9410130433401065, 0.4562304714815142, −1.5402103796102449.
    const PINNED: [u64; 4] =
        [13836066277229354801, 13830023148382726784, 4601890337443342772, 13832987346919107589];

    #[test]
    fn steps_are_a_pure_function_of_seed_replica_step() {
        let mut s = ReplicaStream::new(9, 3);
        let mut a = vec![0.0; 20];
        for _ in 0..5 {
            s.fill_step(&mut a);
        }
        assert_eq!(a, normals(9, 3, 4, 20), "sequential and seeked step 4 differ");
        assert_ne!(normals(9, 3, 4, 20), normals(9, 4, 4, 20));
        assert_ne!(normals(9, 3, 4, 20), normals(10, 3, 4, 20));
        assert_ne!(normals(9, 3, 4, 20), normals(9, 3, 5, 20));
        assert_ne!(normals(9, 3, 1 << 32, 20), normals(9, 3, 0, 20), "high step bits are used");
    }

    /// KS test of 10⁶ normals (50 000 steps × 20 vehicles of replica 0) against Φ.
    /// False-alarm probability α = 10⁻⁴; the critical value is the DKW–Massart bound
    /// P(D > ε) ≤ 2 exp(−2nε²), so ε = √(ln(2/α) / (2n)).
    #[test]
    fn ks_test_of_a_million_normals() {
        use statrs::distribution::{ContinuousCDF, Normal};
        let mut s = ReplicaStream::new(2026, 0);
        let mut xs = Vec::with_capacity(1_000_000);
        let mut step = vec![0.0; 20];
        for _ in 0..50_000 {
            s.fill_step(&mut step);
            xs.extend_from_slice(&step);
        }
        xs.sort_by(f64::total_cmp);
        let phi = Normal::standard();
        let n = xs.len() as f64;
        let d = xs.iter().enumerate().fold(0.0f64, |d, (i, &x)| {
            let f = phi.cdf(x);
            d.max((f - i as f64 / n).abs()).max(((i + 1) as f64 / n - f).abs())
        });
        let crit = ((2.0f64 / 1e-4).ln() / (2.0 * n)).sqrt();
        assert!(d < crit, "KS distance {d} >= critical value {crit}");
    }

    /// Sample correlations of pairs that must be independent, each within 5 standard errors
    /// (1/√M for M pairs of independent standard normals; two-sided false alarm 5.7·10⁻⁷ each).
    #[test]
    fn normals_of_different_replicas_steps_and_vehicles_are_uncorrelated() {
        const M: usize = 200_000;
        type Draw = (u32, u64, usize); // (replica, step, vehicle)
        type Pair = fn(usize) -> (Draw, Draw);
        let pairs: [(&str, Pair); 4] = [
            ("replica r, r+1", |i| ((2 * i as u32, 7, 3), (2 * i as u32 + 1, 7, 3))),
            ("step k, k+1", |i| ((1, 2 * i as u64, 0), (1, 2 * i as u64 + 1, 0))),
            ("vehicle n, n+1", |i| ((i as u32, 0, 4), (i as u32, 0, 5))),
            ("replica r, step k+1", |i| ((i as u32, 3, 0), (i as u32 + 1, 4, 0))),
        ];
        for (name, pair) in pairs {
            let mut sxy = 0.0;
            let (mut sx, mut sy, mut sxx, mut syy) = (0.0, 0.0, 0.0, 0.0);
            for i in 0..M {
                let ((ra, ka, na), (rb, kb, nb)) = pair(i);
                let x = normals(11, ra, ka, 6)[na];
                let y = normals(11, rb, kb, 6)[nb];
                sx += x;
                sy += y;
                sxx += x * x;
                syy += y * y;
                sxy += x * y;
            }
            let m = M as f64;
            let cov = sxy / m - sx / m * sy / m;
            let r = cov / ((sxx / m - (sx / m).powi(2)) * (syy / m - (sy / m).powi(2))).sqrt();
            assert!(r.abs() < 5.0 / m.sqrt(), "{name}: correlation {r}");
        }
    }
}
