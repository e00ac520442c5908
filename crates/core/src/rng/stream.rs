//! The counter-based streams of standard normals: one per (seed, replica, step).

use super::philox::{self, philox_columns, round_keys};
use super::{discrete, ziggurat};
use crate::isa::Isa;
use crate::params::Noise;
use rand_core::{Infallible, TryRng};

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
/// - Under a non-Gaussian [`Noise`] ([`Self::with_noise`]) the increments of step `k` are the
///   discrete ones of that family instead (`rng/discrete.rs`: its own counters, the tag
///   [`super::discrete::DISCRETE_NOISE_TAG`] in word 2; k < 2³²), again a pure function of
///   (seed, r, k).
///
/// # How it is computed (not part of the contract)
/// [`ReplicaStream::fill_step`] computes the ⌈n/2⌉ blocks a step of n normals needs in one go,
/// several counters per vector ([`Isa`]), and takes the ziggurat's common case inline; the
/// rare draws that need more words continue block by block. Unused words are dropped at the
/// end of a step. The values are those of the contract whatever the batching.
#[derive(Debug, Clone)]
pub struct ReplicaStream {
    key: [u32; 2],
    /// The round keys of `key`.
    keys: [[u64; 2]; 10],
    replica: u32,
    step: u64,
    /// The next block of the step to compute.
    block: u32,
    buf: [u64; CAP],
    /// Words in `buf`, and words of them used.
    len: usize,
    used: usize,
    /// Supported on this machine: set from [`Isa::current`] or by [`Self::set_isa`], which
    /// checks it. The `unsafe` dispatch on it rests on this.
    isa: Isa,
    /// The law of the increments.
    noise: Noise,
}

/// Words buffered at most: 16 blocks per refill.
const CAP: usize = 32;

impl ReplicaStream {
    /// The stream of `replica` under `seed`, positioned at step 0, computed with
    /// [`Isa::current`].
    pub fn new(seed: u64, replica: u32) -> Self {
        let key = [seed as u32, (seed >> 32) as u32];
        ReplicaStream {
            key,
            keys: round_keys(key),
            replica,
            step: 0,
            block: 0,
            buf: [0; CAP],
            len: 0,
            used: 0,
            isa: Isa::current(),
            noise: Noise::Gaussian,
        }
    }

    /// The stream of `replica` under `seed` whose steps give the increments of `noise`
    /// ([`Self::new`] for [`Noise::Gaussian`]).
    pub fn with_noise(seed: u64, replica: u32, noise: Noise) -> Self {
        ReplicaStream { noise, ..Self::new(seed, replica) }
    }

    /// The law of the increments of [`Self::fill_step`].
    pub fn noise(&self) -> Noise {
        self.noise
    }

    /// Computes the stream with `isa` (the values do not change).
    ///
    /// # Panics
    /// If this machine does not support `isa`.
    pub fn set_isa(&mut self, isa: Isa) {
        assert!(isa.is_supported(), "{} is not supported on this machine", isa.name());
        self.isa = isa;
    }

    /// Positions the stream at the first draw of step `step`.
    #[inline]
    pub fn seek(&mut self, step: u64) {
        self.step = step;
        self.block = 0;
        self.len = 0;
        self.used = 0;
    }

    /// The step the stream is positioned in.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// Fills `out` with the increments of the current step (standard normals, or those of the
    /// stream's [`Noise`]), then moves to the next step.
    #[inline]
    pub fn fill_step(&mut self, out: &mut [f64]) {
        if !self.noise.is_gaussian() {
            discrete::fill(self.noise, self.key, self.replica, self.step, out);
            self.seek(self.step + 1);
            return;
        }
        let n = out.len();
        // The cursor lives in registers; it is written back around the (rare) calls that
        // move it, so the loop carries no dependency through memory.
        let (mut used, mut len) = (self.used, self.len);
        for (j, x) in out.iter_mut().enumerate() {
            if used >= len {
                self.refill((n - j).div_ceil(2));
                (used, len) = (0, self.len);
            }
            // `used < len <= CAP`: the mask only spares the bounds check.
            let w = self.buf[used & (CAP - 1)];
            used += 1;
            *x = match ziggurat::fast(w) {
                (x, true) => x,
                _ => {
                    self.used = used;
                    let x = ziggurat::slow(w, self);
                    (used, len) = (self.used, self.len);
                    x
                }
            };
        }
        self.seek(self.step + 1);
    }

    /// Computes the next `blocks` blocks of the step (1 to CAP/2) into the buffer.
    #[inline(never)]
    fn refill(&mut self, blocks: usize) {
        let blocks = blocks.clamp(1, CAP / 2);
        match self.isa {
            #[cfg(target_arch = "x86_64")]
            // One replica's step needs at most 16 blocks: AVX-512 runs the AVX2 refill.
            // SAFETY: `self.isa` is supported on this machine (the field's invariant), and
            // `Isa::Avx2` and `Isa::Avx512` guarantee AVX2.
            Isa::Avx2 | Isa::Avx512 => unsafe { self.refill_avx2(blocks) },
            // SAFETY: SSE2 is part of the x86-64 baseline.
            #[cfg(target_arch = "x86_64")]
            Isa::Portable => unsafe { self.refill_sse2(blocks) },
            #[cfg(not(target_arch = "x86_64"))]
            _ => self.refill_columns(blocks),
        }
        self.block = self.block.wrapping_add(blocks as u32);
        self.len = 2 * blocks;
        self.used = 0;
    }

    /// The fixed words of this step's counters: (k mod 2³², k >> 32, r).
    #[inline(always)]
    fn counter_words(&self) -> [u64; 3] {
        [u64::from(self.step as u32), u64::from((self.step >> 32) as u32), u64::from(self.replica)]
    }

    /// [`Self::refill`] with AVX2: the blocks in one pass of vectors of 4 (so that their rounds
    /// pipeline), or an SSE2 pair.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn refill_avx2(&mut self, blocks: usize) {
        use std::arch::x86_64::*;
        #[allow(clippy::needless_range_loop)] // lanes index several columns
        #[target_feature(enable = "avx2")]
        fn pass<const K: usize>(s: &mut ReplicaStream, at: usize) {
            let [lo, hi, r] = s.counter_words().map(|w| _mm256_set1_epi64x(w as i64));
            let first = _mm256_set1_epi64x(i64::from(s.block.wrapping_add(at as u32)));
            let mut c = [[lo; K], [lo; K], [hi; K], [r; K]];
            for (v, c0) in c[0].iter_mut().enumerate() {
                let i = 4 * v as i64;
                let lanes = _mm256_set_epi64x(i + 3, i + 2, i + 1, i);
                // Block indices wrap mod 2³² like the counter (the high halves are ignored).
                *c0 = _mm256_add_epi64(first, lanes);
            }
            philox::x86::rounds_avx2(&mut c, &s.keys);
            for v in 0..K {
                let (w0, w1) = philox::x86::words_avx2([c[0][v], c[1][v], c[2][v], c[3][v]]);
                let (a, b) = (_mm256_unpacklo_epi64(w0, w1), _mm256_unpackhi_epi64(w0, w1));
                let dst = &mut s.buf[2 * (at + 4 * v)..2 * (at + 4 * v) + 8];
                // SAFETY: `dst` holds 8 words, written unaligned.
                unsafe {
                    let p = dst.as_mut_ptr().cast::<__m256i>();
                    _mm256_storeu_si256(p, _mm256_permute2x128_si256::<0x20>(a, b));
                    _mm256_storeu_si256(p.add(1), _mm256_permute2x128_si256::<0x31>(a, b));
                }
            }
        }
        // One pass of ⌈blocks/4⌉ vectors: up to 3 spare blocks, and 16 blocks fit the buffer.
        match blocks {
            ..=2 => self.pass_sse2::<1>(0),
            3..=4 => pass::<1>(self, 0),
            5..=8 => pass::<2>(self, 0),
            9..=12 => pass::<3>(self, 0),
            _ => pass::<4>(self, 0),
        }
    }

    /// [`Self::refill`] with SSE2: 4 blocks per pass (two vectors of 2), then a pair.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "sse2")]
    fn refill_sse2(&mut self, blocks: usize) {
        let mut at = 0;
        while at < blocks {
            at += match blocks - at {
                3.. => {
                    self.pass_sse2::<2>(at);
                    4
                }
                _ => {
                    self.pass_sse2::<1>(at);
                    2
                }
            };
        }
    }

    /// Blocks `at ..+ 2K` of the refill with SSE2, into words `2·at ..`.
    #[allow(clippy::needless_range_loop)] // lanes index several columns
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "sse2")]
    #[inline]
    fn pass_sse2<const K: usize>(&mut self, at: usize) {
        use std::arch::x86_64::*;
        let [lo, hi, r] = self.counter_words().map(|w| _mm_set1_epi64x(w as i64));
        let first = _mm_set1_epi64x(i64::from(self.block.wrapping_add(at as u32)));
        let mut c = [[lo; K], [lo; K], [hi; K], [r; K]];
        for (v, c0) in c[0].iter_mut().enumerate() {
            let i = 2 * v as i64;
            *c0 = _mm_add_epi64(first, _mm_set_epi64x(i + 1, i));
        }
        philox::x86::rounds_sse2(&mut c, &self.keys);
        for v in 0..K {
            let (w0, w1) = philox::x86::words_sse2([c[0][v], c[1][v], c[2][v], c[3][v]]);
            let dst = &mut self.buf[2 * (at + 2 * v)..2 * (at + 2 * v) + 4];
            // SAFETY: `dst` holds 4 words, written unaligned.
            unsafe {
                let p = dst.as_mut_ptr().cast::<__m128i>();
                _mm_storeu_si128(p, _mm_unpacklo_epi64(w0, w1));
                _mm_storeu_si128(p.add(1), _mm_unpackhi_epi64(w0, w1));
            }
        }
    }

    /// [`Self::refill`] in portable Rust (targets other than x86-64), 4 blocks per pass.
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
    fn refill_columns(&mut self, blocks: usize) {
        let mut at = 0;
        while at < blocks {
            let first = self.block.wrapping_add(at as u32);
            let [lo, hi, r] = self.counter_words();
            let c = [
                std::array::from_fn(|l| u64::from(first.wrapping_add(l as u32))),
                [lo; 4],
                [hi; 4],
                [r; 4],
            ];
            let (w0, w1) = philox_columns::<4>(c, self.key);
            for l in 0..4 {
                let i = 2 * (at + l);
                if i < CAP {
                    self.buf[i] = w0[l];
                    self.buf[i + 1] = w1[l];
                }
            }
            at += 4;
        }
    }

    #[inline]
    fn word(&mut self) -> u64 {
        if self.used >= self.len {
            self.refill(1);
        }
        let w = self.buf[self.used & (CAP - 1)];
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
        philox::fill_bytes(dst, || self.word());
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

    /// The contract computed the obvious way: block after block, rand_distr's sampler.
    struct Contract {
        key: [u32; 2],
        ctr: [u32; 4],
        spare: Option<u64>,
    }

    impl TryRng for Contract {
        type Error = Infallible;
        fn try_next_u32(&mut self) -> Result<u32, Infallible> {
            self.try_next_u64().map(|w| w as u32)
        }
        fn try_next_u64(&mut self) -> Result<u64, Infallible> {
            if let Some(w) = self.spare.take() {
                return Ok(w);
            }
            let x = philox::philox4x32_10(self.ctr, self.key);
            self.ctr[0] += 1;
            self.spare = Some(u64::from(x[3]) << 32 | u64::from(x[2]));
            Ok(u64::from(x[1]) << 32 | u64::from(x[0]))
        }
        fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
            for chunk in dst.chunks_mut(8) {
                let w = self.try_next_u64()?.to_le_bytes();
                chunk.copy_from_slice(&w[..chunk.len()]);
            }
            Ok(())
        }
    }

    fn contract(seed: u64, replica: u32, step: u64, n: usize) -> Vec<f64> {
        use rand_distr::{Distribution, StandardNormal};
        let ctr = [0, step as u32, (step >> 32) as u32, replica];
        let mut c = Contract { key: [seed as u32, (seed >> 32) as u32], ctr, spare: None };
        (0..n).map(|_| StandardNormal.sample(&mut c)).collect()
    }

    /// The batched stream is the contract, bit for bit, for every instruction set and step
    /// lengths across the buffer's sizes (1 to 70 normals: one refill, several, odd ends).
    #[test]
    fn batched_stream_is_the_contract_for_every_isa() {
        for isa in Isa::supported() {
            for n in 1..=70 {
                let replica = 3 * n as u32;
                let mut s = ReplicaStream::new(0x1234_5678_9abc, replica);
                s.set_isa(isa);
                let mut out = vec![0.0; n];
                for step in 0..400 {
                    s.fill_step(&mut out);
                    let want = contract(0x1234_5678_9abc, replica, step, n);
                    let same = out.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits());
                    assert!(same, "{}: n {n}, step {step}", isa.name());
                }
            }
        }
    }

    /// The portable refill of targets other than x86-64 writes the same words.
    #[test]
    fn portable_refill_writes_the_same_words() {
        for blocks in 1..=CAP / 2 {
            let mut a = ReplicaStream::new(77, 5);
            a.seek(1 << 32 | 3);
            let mut b = a.clone();
            a.refill_columns(blocks);
            b.refill(blocks);
            assert_eq!(a.buf[..2 * blocks], b.buf[..2 * blocks], "{blocks} blocks");
        }
    }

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
