//! Philox4x32-10, the counter-based generator of Random123 (Salmon, Moraes, Dror, Shaw,
//! "Parallel random numbers: as easy as 1, 2, 3", SC 2011).
//!
//! A bijection of a 128-bit counter under a 64-bit key: ten rounds of two 32×32→64-bit
//! multiplications, with the Weyl key schedule between rounds.

const M0: u32 = 0xD251_1F53;
const M1: u32 = 0xCD9E_8D57;
const W0: u32 = 0x9E37_79B9;
const W1: u32 = 0xBB67_AE85;

#[inline(always)]
fn mulhilo(a: u32, b: u32) -> (u32, u32) {
    let p = u64::from(a) * u64::from(b);
    ((p >> 32) as u32, p as u32)
}

#[inline(always)]
fn round(c: [u32; 4], k: [u32; 2]) -> [u32; 4] {
    let (hi0, lo0) = mulhilo(M0, c[0]);
    let (hi1, lo1) = mulhilo(M1, c[2]);
    [hi1 ^ c[1] ^ k[0], lo1, hi0 ^ c[3] ^ k[1], lo0]
}

/// One block of Philox4x32-10: the four output words for `counter` under `key`.
#[inline]
pub fn philox4x32_10(counter: [u32; 4], key: [u32; 2]) -> [u32; 4] {
    let mut c = counter;
    let mut k = key;
    c = round(c, k);
    for _ in 1..10 {
        k = [k[0].wrapping_add(W0), k[1].wrapping_add(W1)];
        c = round(c, k);
    }
    c
}

/// The two 64-bit words of a block, in the order every stream takes them:
/// `x[1]·2³² + x[0]`, then `x[3]·2³² + x[2]`.
#[inline(always)]
pub(crate) fn block_words(x: [u32; 4]) -> [u64; 2] {
    [u64::from(x[1]) << 32 | u64::from(x[0]), u64::from(x[3]) << 32 | u64::from(x[2])]
}

/// Fills `dst` with the words of `next`, eight little-endian bytes a word (the last one cut
/// short): how every word source of phcf hands out bytes.
pub(crate) fn fill_bytes(dst: &mut [u8], mut next: impl FnMut() -> u64) {
    for chunk in dst.chunks_mut(8) {
        chunk.copy_from_slice(&next().to_le_bytes()[..chunk.len()]);
    }
}

/// Four blocks of Philox4x32-10 at once, `LANES` independent counters under one key: the
/// same values as four calls of [`philox4x32_10`], computed round by round across the lanes
/// so the multiplications pipeline (and vectorise).
#[inline]
pub fn philox4x32_10_lanes<const LANES: usize>(
    counters: [[u32; 4]; LANES],
    key: [u32; 2],
) -> [[u32; 4]; LANES] {
    let mut c = counters;
    let mut k = key;
    for r in 0..10 {
        if r > 0 {
            k = [k[0].wrapping_add(W0), k[1].wrapping_add(W1)];
        }
        for lane in c.iter_mut() {
            *lane = round(*lane, k);
        }
    }
    c
}

/// The low 32 bits of a 64-bit lane.
const LO: u64 = 0xffff_ffff;

/// Philox4x32-10 of `L` counters held as columns: `c[j][l]` is word j of counter l, in the low
/// 32 bits of a 64-bit lane. Returns the stream words of each counter, `(w0, w1)` with
/// `w0 = x1·2³² + x0`, `w1 = x3·2³² + x2` (see [`crate::ReplicaStream`]).
///
/// The same values as [`philox4x32_10`]: each 32×32→64-bit product is one 64-bit
/// multiplication of zero-extended words, which LLVM maps to `pmuludq` lane by lane (four at
/// once under AVX2). The high halves of the lanes are left holding garbage between rounds:
/// the products only read the low halves, and the output masks them off.
#[allow(clippy::needless_range_loop)] // lanes index several columns
#[inline(always)]
pub(crate) fn philox_columns<const L: usize>(
    mut c: [[u64; L]; 4],
    key: [u32; 2],
) -> ([u64; L], [u64; L]) {
    let mut k = key;
    for r in 0..10 {
        if r > 0 {
            k = [k[0].wrapping_add(W0), k[1].wrapping_add(W1)];
        }
        let (k0, k1) = (u64::from(k[0]), u64::from(k[1]));
        for l in 0..L {
            // round(): [hi1 ^ c1 ^ k0, lo1, hi0 ^ c3 ^ k1, lo0].
            let p0 = u64::from(M0) * (c[0][l] & LO);
            let p1 = u64::from(M1) * (c[2][l] & LO);
            c[0][l] = (p1 >> 32) ^ c[1][l] ^ k0;
            c[1][l] = p1;
            c[2][l] = (p0 >> 32) ^ c[3][l] ^ k1;
            c[3][l] = p0;
        }
    }
    let w0 = std::array::from_fn(|l| c[1][l] << 32 | (c[0][l] & LO));
    let w1 = std::array::from_fn(|l| c[3][l] << 32 | (c[2][l] & LO));
    (w0, w1)
}

/// The round keys of Philox4x32-10 under `key`: round r uses (k0 + r·W0, k1 + r·W1) mod 2³².
#[inline]
pub(crate) fn round_keys(key: [u32; 2]) -> [[u64; 2]; 10] {
    std::array::from_fn(|r| {
        let r = r as u32;
        [
            u64::from(key[0].wrapping_add(r.wrapping_mul(W0))),
            u64::from(key[1].wrapping_add(r.wrapping_mul(W1))),
        ]
    })
}

/// Philox4x32-10 with `std::arch` vectors of 64-bit lanes, each holding one counter's 32-bit
/// word in its low half (as [`philox_columns`]): SSE2 (2 counters per vector, the x86-64
/// baseline) and AVX2 (4 per vector, where [`crate::Isa`] says this machine runs it). `K` vectors go through each
/// round together so that the multiplications pipeline.
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use super::{M0, M1};
    use std::arch::x86_64::*;

    /// Ten rounds on `K` vectors of 4 counters: `c[j][v]` is word j of the counters of vector v.
    #[allow(clippy::needless_range_loop)] // lanes index several columns
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn rounds_avx2<const K: usize>(c: &mut [[__m256i; K]; 4], keys: &[[u64; 2]; 10]) {
        let m0 = _mm256_set1_epi64x(i64::from(M0));
        let m1 = _mm256_set1_epi64x(i64::from(M1));
        // Ten rounds, unrolled (a loop keeps register copies and a counter per round).
        for k in keys {
            round_avx2(c, k, m0, m1);
        }
    }

    /// One round on `K` vectors of 4 counters (round(): [hi1 ^ c1 ^ k0, lo1, hi0 ^ c3 ^ k1, lo0]).
    #[allow(clippy::needless_range_loop)] // lanes index several columns
    #[target_feature(enable = "avx2")]
    #[inline]
    fn round_avx2<const K: usize>(
        c: &mut [[__m256i; K]; 4],
        k: &[u64; 2],
        m0: __m256i,
        m1: __m256i,
    ) {
        let k0 = _mm256_set1_epi64x(k[0] as i64);
        let k1 = _mm256_set1_epi64x(k[1] as i64);
        for v in 0..K {
            let p0 = _mm256_mul_epu32(m0, c[0][v]);
            let p1 = _mm256_mul_epu32(m1, c[2][v]);
            // hi into the low half: a shuffle and a shift, which issue on different pipes (the
            // high halves are don't-care).
            let hi1 = _mm256_shuffle_epi32::<0b11_11_01_01>(p1);
            let hi0 = _mm256_srli_epi64::<32>(p0);
            // c1 ^ k0 is ready a round early: one xor on the critical path, not two.
            c[0][v] = _mm256_xor_si256(hi1, _mm256_xor_si256(c[1][v], k0));
            c[1][v] = p1;
            c[2][v] = _mm256_xor_si256(hi0, _mm256_xor_si256(c[3][v], k1));
            c[3][v] = p0;
        }
    }

    /// The rounds of the counters `[b, lo, hi, r_l]` (one block index and one step for every
    /// lane, the replicas `r` in the lanes of two vectors), returning the state after ten
    /// rounds as [`rounds_avx2`] does. The first three rounds multiply words that do not depend
    /// on the replica (b in round 1; the step's words in rounds 1–3), so those products are
    /// scalar: 16 vector multiplications per lane instead of 20, and fewer xors.
    #[allow(clippy::needless_range_loop)] // lanes index several columns
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn rounds_of_step_avx2(
        b: u32,
        lo: u32,
        hi: u32,
        r: [__m256i; 2],
        keys: &[[u64; 2]; 10],
    ) -> [[__m256i; 2]; 4] {
        let k = |round: usize, j: usize| keys[round][j] as u32;
        let mul = |m: u32, x: u32| {
            let p = u64::from(m) * u64::from(x);
            ((p >> 32) as u32, p as u32)
        };
        let splat = |x: u32| _mm256_set1_epi64x(i64::from(x));
        let (m0, m1) = (_mm256_set1_epi64x(i64::from(M0)), _mm256_set1_epi64x(i64::from(M1)));
        // Round 1: c = [b, lo, hi, r].
        let (hi0, lo0) = mul(M0, b);
        let (hi1, lo1) = mul(M1, hi);
        let c0 = hi1 ^ lo ^ k(0, 0); // step only
        let c1 = lo1; // step only
        let c2v = r.map(|r| _mm256_xor_si256(r, splat(hi0 ^ k(0, 1)))); // lanes
        let c3 = lo0; // b only
        // Round 2: p0 = M0 c0 is the step's; p1 = M1 c2 is per lane.
        let (hi0, lo0) = mul(M0, c0);
        let p1 = c2v.map(|c2| _mm256_mul_epu32(m1, c2));
        let c0v = p1.map(|p| _mm256_xor_si256(_mm256_srli_epi64::<32>(p), splat(c1 ^ k(1, 0))));
        let c1v = p1;
        let c2 = hi0 ^ c3 ^ k(1, 1); // (step, b)
        let c3 = lo0; // step only
        // Round 3: p0 = M0 c0 per lane; p1 = M1 c2 is the (step, b)'s.
        let p0 = c0v.map(|c0| _mm256_mul_epu32(m0, c0));
        let (hi1, lo1) = mul(M1, c2);
        let mut c = [[_mm256_setzero_si256(); 2]; 4];
        for v in 0..2 {
            c[0][v] = _mm256_xor_si256(c1v[v], splat(hi1 ^ k(2, 0)));
            c[1][v] = splat(lo1);
            c[2][v] = _mm256_xor_si256(_mm256_srli_epi64::<32>(p0[v]), splat(c3 ^ k(2, 1)));
            c[3][v] = p0[v];
        }
        // Rounds 4–10 on vectors.
        for k in &keys[3..] {
            round_avx2(&mut c, k, m0, m1);
        }
        c
    }

    /// The words (w0, w1) of 4 counters after [`rounds_avx2`]: w0 = x1·2³² + x0, w1 = x3·2³² + x2.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn words_avx2(c: [__m256i; 4]) -> (__m256i, __m256i) {
        let w0 = _mm256_blend_epi32::<0b1010_1010>(c[0], _mm256_slli_epi64::<32>(c[1]));
        let w1 = _mm256_blend_epi32::<0b1010_1010>(c[2], _mm256_slli_epi64::<32>(c[3]));
        (w0, w1)
    }

    /// One round on `K` vectors of 8 counters with AVX-512F (as [`round_avx2`]; the two xors
    /// of each new word are one three-input `vpternlogq`).
    #[allow(clippy::needless_range_loop)] // lanes index several columns
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn round_avx512<const K: usize>(
        c: &mut [[__m512i; K]; 4],
        k: &[u64; 2],
        m0: __m512i,
        m1: __m512i,
    ) {
        let k0 = _mm512_set1_epi64(k[0] as i64);
        let k1 = _mm512_set1_epi64(k[1] as i64);
        for v in 0..K {
            let p0 = _mm512_mul_epu32(m0, c[0][v]);
            let p1 = _mm512_mul_epu32(m1, c[2][v]);
            let hi1 = _mm512_shuffle_epi32::<0b11_11_01_01>(p1);
            let hi0 = _mm512_srli_epi64::<32>(p0);
            // 0x96: a ^ b ^ c.
            c[0][v] = _mm512_ternarylogic_epi64::<0x96>(hi1, c[1][v], k0);
            c[1][v] = p1;
            c[2][v] = _mm512_ternarylogic_epi64::<0x96>(hi0, c[3][v], k1);
            c[3][v] = p0;
        }
    }

    /// [`rounds_of_step_avx2`] with AVX-512F for the `K` blocks `b, b + 1, …` of one step: the
    /// eight replicas `r` in the lanes of one vector, the `K` blocks' vectors through each
    /// round together (their multiplications pipeline). `c[j][v]` is word j of block b + v.
    #[allow(clippy::needless_range_loop)] // lanes index several columns
    #[target_feature(enable = "avx512f")]
    #[inline]
    pub(crate) fn rounds_of_step_avx512<const K: usize>(
        b: u32,
        lo: u32,
        hi: u32,
        r: __m512i,
        keys: &[[u64; 2]; 10],
    ) -> [[__m512i; K]; 4] {
        let k = |round: usize, j: usize| keys[round][j] as u32;
        let mul = |m: u32, x: u32| {
            let p = u64::from(m) * u64::from(x);
            ((p >> 32) as u32, p as u32)
        };
        let splat = |x: u32| _mm512_set1_epi64(i64::from(x));
        let (m0, m1) = (_mm512_set1_epi64(i64::from(M0)), _mm512_set1_epi64(i64::from(M1)));
        let mut c = [[_mm512_setzero_si512(); K]; 4];
        for v in 0..K {
            let b = b.wrapping_add(v as u32);
            // Round 1: c = [b, lo, hi, r]; only c2 = hi0 ^ r ^ k01 depends on the lane.
            let (hi0, lo0) = mul(M0, b);
            let (hi1, lo1) = mul(M1, hi);
            let c0 = hi1 ^ lo ^ k(0, 0);
            let c1 = lo1;
            let c2v = _mm512_xor_si512(r, splat(hi0 ^ k(0, 1)));
            let c3 = lo0;
            // Round 2: p0 = M0 c0 is the step's; p1 = M1 c2 is per lane.
            let (hi0, lo0) = mul(M0, c0);
            let p1 = _mm512_mul_epu32(m1, c2v);
            let c0v = _mm512_xor_si512(_mm512_srli_epi64::<32>(p1), splat(c1 ^ k(1, 0)));
            let c1v = p1;
            let c2 = hi0 ^ c3 ^ k(1, 1);
            let c3 = lo0;
            // Round 3: p0 = M0 c0 per lane; p1 = M1 c2 is the (step, b)'s.
            let p0 = _mm512_mul_epu32(m0, c0v);
            let (hi1, lo1) = mul(M1, c2);
            c[0][v] = _mm512_xor_si512(c1v, splat(hi1 ^ k(2, 0)));
            c[1][v] = splat(lo1);
            c[2][v] = _mm512_xor_si512(_mm512_srli_epi64::<32>(p0), splat(c3 ^ k(2, 1)));
            c[3][v] = p0;
        }
        // Rounds 4–10 on vectors.
        for k in &keys[3..] {
            round_avx512(&mut c, k, m0, m1);
        }
        c
    }

    /// The words (w0, w1) of 8 counters after the AVX-512F rounds: w0 = x1·2³² + x0,
    /// w1 = x3·2³² + x2.
    #[target_feature(enable = "avx512f")]
    #[inline]
    pub(crate) fn words_avx512(c: [__m512i; 4]) -> (__m512i, __m512i) {
        // One instruction per word: the odd dwords (the high halves) take the low dword of the
        // other counter word, shuffled up (dword 2i → 2i + 1).
        let odd = 0b1010_1010_1010_1010;
        let w0 = _mm512_mask_shuffle_epi32::<0b10_10_00_00>(c[0], odd, c[1]);
        let w1 = _mm512_mask_shuffle_epi32::<0b10_10_00_00>(c[2], odd, c[3]);
        (w0, w1)
    }

    /// Ten rounds on `K` vectors of 2 counters (SSE2).
    #[allow(clippy::needless_range_loop)] // lanes index several columns
    #[target_feature(enable = "sse2")]
    #[inline]
    pub(crate) fn rounds_sse2<const K: usize>(c: &mut [[__m128i; K]; 4], keys: &[[u64; 2]; 10]) {
        let m0 = _mm_set1_epi64x(i64::from(M0));
        let m1 = _mm_set1_epi64x(i64::from(M1));
        for k in keys {
            let k0 = _mm_set1_epi64x(k[0] as i64);
            let k1 = _mm_set1_epi64x(k[1] as i64);
            for v in 0..K {
                let p0 = _mm_mul_epu32(m0, c[0][v]);
                let p1 = _mm_mul_epu32(m1, c[2][v]);
                let hi1 = _mm_srli_epi64::<32>(p1);
                let hi0 = _mm_srli_epi64::<32>(p0);
                c[0][v] = _mm_xor_si128(_mm_xor_si128(hi1, c[1][v]), k0);
                c[1][v] = p1;
                c[2][v] = _mm_xor_si128(_mm_xor_si128(hi0, c[3][v]), k1);
                c[3][v] = p0;
            }
        }
    }

    /// The words (w0, w1) of 2 counters after [`rounds_sse2`].
    #[target_feature(enable = "sse2")]
    #[inline]
    pub(crate) fn words_sse2(c: [__m128i; 4]) -> (__m128i, __m128i) {
        let lo = _mm_set1_epi64x(0xffff_ffff);
        let w0 = _mm_or_si128(_mm_and_si128(c[0], lo), _mm_slli_epi64::<32>(c[1]));
        let w1 = _mm_or_si128(_mm_and_si128(c[2], lo), _mm_slli_epi64::<32>(c[3]));
        (w0, w1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published known-answer vectors of Random123 (`kat_vectors`, philox4x32 10).
    #[test]
    fn random123_known_answers() {
        let cases: [([u32; 4], [u32; 2], [u32; 4]); 3] = [
            ([0; 4], [0; 2], [0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8]),
            ([u32::MAX; 4], [u32::MAX; 2], [0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd]),
            (
                [0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344],
                [0xa4093822, 0x299f31d0],
                [0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1],
            ),
        ];
        for (ctr, key, want) in cases {
            assert_eq!(philox4x32_10(ctr, key), want, "counter {ctr:08x?} key {key:08x?}");
            assert_eq!(philox4x32_10_lanes([ctr; 3], key), [want; 3], "lanes");
            let col = |j: usize| [u64::from(ctr[j]); 5];
            let (w0, w1) = philox_columns([col(0), col(1), col(2), col(3)], key);
            let words = (
                u64::from(want[1]) << 32 | u64::from(want[0]),
                u64::from(want[3]) << 32 | u64::from(want[2]),
            );
            assert_eq!((w0, w1), ([words.0; 5], [words.1; 5]), "columns");
        }
    }

    /// The SSE2 and AVX2 rounds give each counter's block, lane by lane.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_rounds_match_block_by_block() {
        use std::arch::x86_64::*;
        let ctrs: [[u32; 4]; 8] = std::array::from_fn(|l| {
            let l = l as u32;
            [l.wrapping_mul(0x9E37_79B9), 3 * l + 1, u32::MAX - l, l << 28 | 5]
        });
        let key = [0xdead_beef, 0x0123_4567];
        let keys = round_keys(key);
        let want: Vec<(u64, u64)> = ctrs
            .iter()
            .map(|c| {
                let x = philox4x32_10(*c, key);
                (u64::from(x[1]) << 32 | u64::from(x[0]), u64::from(x[3]) << 32 | u64::from(x[2]))
            })
            .collect();
        let lanes = |v: &[u64]| v.iter().map(|&x| x as i64).collect::<Vec<_>>();
        // SSE2: 4 vectors of 2 counters.
        // SAFETY: an all-zero vector is a valid __m128i.
        let mut c: [[__m128i; 4]; 4] = unsafe { std::mem::zeroed() };
        for (j, col) in c.iter_mut().enumerate() {
            for (v, x) in col.iter_mut().enumerate() {
                let l = lanes(&[u64::from(ctrs[2 * v][j]), u64::from(ctrs[2 * v + 1][j])]);
                // SAFETY: SSE2 is part of the x86-64 baseline.
                *x = unsafe { _mm_set_epi64x(l[1], l[0]) };
            }
        }
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe { x86::rounds_sse2(&mut c, &keys) };
        for (v, want) in want.chunks(2).enumerate() {
            // SAFETY: as above.
            let (w0, w1) = unsafe { x86::words_sse2([c[0][v], c[1][v], c[2][v], c[3][v]]) };
            // SAFETY: a vector of two 64-bit lanes is two u64.
            let (a, b) = unsafe {
                (
                    std::mem::transmute::<__m128i, [u64; 2]>(w0),
                    std::mem::transmute::<__m128i, [u64; 2]>(w1),
                )
            };
            assert_eq!([(a[0], b[0]), (a[1], b[1])], want, "sse2");
        }
        if !crate::Isa::Avx2.is_supported() {
            return;
        }
        #[target_feature(enable = "avx2")]
        fn avx2(ctrs: &[[u32; 4]; 8], keys: &[[u64; 2]; 10]) -> Vec<(u64, u64)> {
            let mut c: [[__m256i; 2]; 4] = [[_mm256_setzero_si256(); 2]; 4];
            for (j, col) in c.iter_mut().enumerate() {
                for (v, x) in col.iter_mut().enumerate() {
                    let w = |l: usize| i64::from(ctrs[4 * v + l][j]);
                    *x = _mm256_set_epi64x(w(3), w(2), w(1), w(0));
                }
            }
            x86::rounds_avx2(&mut c, keys);
            let mut out = Vec::new();
            #[allow(clippy::needless_range_loop)] // v indexes the four columns
            for v in 0..2 {
                let (w0, w1) = x86::words_avx2([c[0][v], c[1][v], c[2][v], c[3][v]]);
                // SAFETY: a vector of four 64-bit lanes is four u64.
                let (a, b) = unsafe {
                    (
                        std::mem::transmute::<__m256i, [u64; 4]>(w0),
                        std::mem::transmute::<__m256i, [u64; 4]>(w1),
                    )
                };
                out.extend((0..4).map(|l| (a[l], b[l])));
            }
            out
        }
        // SAFETY: `Isa::Avx2` is supported (checked above): AVX2.
        assert_eq!(unsafe { avx2(&ctrs, &keys) }, want, "avx2");
    }

    /// The step-specialised rounds give the block of every (b, step, replica).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn rounds_of_a_step_match_block_by_block() {
        use std::arch::x86_64::*;
        if !crate::Isa::Avx2.is_supported() {
            return;
        }
        #[target_feature(enable = "avx2")]
        fn run(b: u32, lo: u32, hi: u32, r: [u32; 8], keys: &[[u64; 2]; 10]) -> [(u64, u64); 8] {
            let r = r.map(i64::from);
            let r = [
                _mm256_set_epi64x(r[3], r[2], r[1], r[0]),
                _mm256_set_epi64x(r[7], r[6], r[5], r[4]),
            ];
            let c = x86::rounds_of_step_avx2(b, lo, hi, r, keys);
            let mut out = [(0, 0); 8];
            for v in 0..2 {
                let (w0, w1) = x86::words_avx2([c[0][v], c[1][v], c[2][v], c[3][v]]);
                // SAFETY: a vector of four 64-bit lanes is four u64.
                let (a, b) = unsafe {
                    (
                        std::mem::transmute::<__m256i, [u64; 4]>(w0),
                        std::mem::transmute::<__m256i, [u64; 4]>(w1),
                    )
                };
                for l in 0..4 {
                    out[4 * v + l] = (a[l], b[l]);
                }
            }
            out
        }
        let key = [0x1234_5678, 0x9abc_def0];
        let keys = round_keys(key);
        let r: [u32; 8] = std::array::from_fn(|l| 1000 + 7 * l as u32);
        for (b, lo, hi) in [(0, 0, 0), (9, 12345, 0), (3, u32::MAX, 7), (u32::MAX, 1, u32::MAX)] {
            // SAFETY: `Isa::Avx2` is supported (checked above): AVX2.
            let got = unsafe { run(b, lo, hi, r, &keys) };
            for (l, &r) in r.iter().enumerate() {
                let x = philox4x32_10([b, lo, hi, r], key);
                let want = (
                    u64::from(x[1]) << 32 | u64::from(x[0]),
                    u64::from(x[3]) << 32 | u64::from(x[2]),
                );
                assert_eq!(got[l], want, "b {b}, step ({lo}, {hi}), lane {l}");
            }
        }
    }

    /// The AVX-512F step rounds give the block of every (b, step, replica), for 1 to 4
    /// blocks per pass.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx512_rounds_of_a_step_match_block_by_block() {
        use std::arch::x86_64::*;
        if !crate::Isa::Avx512.is_supported() {
            eprintln!("philox: no AVX-512F on this host, its rounds not checked");
            return;
        }
        #[target_feature(enable = "avx512f")]
        fn run<const K: usize>(
            b: u32,
            lo: u32,
            hi: u32,
            r: [u32; 8],
            keys: &[[u64; 2]; 10],
        ) -> Vec<[(u64, u64); 8]> {
            let r = r.map(u64::from);
            // SAFETY: `r` holds 8 words (unaligned load).
            let r = unsafe { _mm512_loadu_epi64(r.as_ptr().cast()) };
            let c = x86::rounds_of_step_avx512::<K>(b, lo, hi, r, keys);
            (0..K)
                .map(|v| {
                    let (w0, w1) = x86::words_avx512([c[0][v], c[1][v], c[2][v], c[3][v]]);
                    // SAFETY: a vector of eight 64-bit lanes is eight u64.
                    let (a, b) = unsafe {
                        (
                            std::mem::transmute::<__m512i, [u64; 8]>(w0),
                            std::mem::transmute::<__m512i, [u64; 8]>(w1),
                        )
                    };
                    std::array::from_fn(|l| (a[l], b[l]))
                })
                .collect()
        }
        let key = [0x1234_5678, 0x9abc_def0];
        let keys = round_keys(key);
        let r: [u32; 8] = std::array::from_fn(|l| 1000 + 7 * l as u32);
        for (b, lo, hi) in [(0, 0, 0), (9, 12345, 0), (3, u32::MAX, 7), (u32::MAX, 1, u32::MAX)] {
            // SAFETY: `Isa::Avx512` is supported (checked above): AVX-512F.
            let got = unsafe {
                [run::<1>(b, lo, hi, r, &keys), run::<2>(b, lo, hi, r, &keys)]
                    .into_iter()
                    .chain([run::<3>(b, lo, hi, r, &keys), run::<4>(b, lo, hi, r, &keys)])
            };
            for (k, got) in got.enumerate() {
                assert_eq!(got.len(), k + 1);
                for (v, got) in got.iter().enumerate() {
                    let b = b.wrapping_add(v as u32);
                    for (l, &r) in r.iter().enumerate() {
                        let x = philox4x32_10([b, lo, hi, r], key);
                        let want = (
                            u64::from(x[1]) << 32 | u64::from(x[0]),
                            u64::from(x[3]) << 32 | u64::from(x[2]),
                        );
                        assert_eq!(got[l], want, "K {}, b {b}, step ({lo}, {hi}), lane {l}", k + 1);
                    }
                }
            }
        }
    }

    /// Columns of distinct counters give each counter's block, lane by lane.
    #[test]
    fn columns_match_block_by_block() {
        let ctrs: [[u32; 4]; 9] = std::array::from_fn(|l| {
            let l = l as u32;
            [l.wrapping_mul(0x9E37_79B9), 3 * l + 1, u32::MAX - l, l << 28 | 5]
        });
        let key = [0xdead_beef, 0x0123_4567];
        let col = |j: usize| std::array::from_fn(|l| u64::from(ctrs[l][j]));
        let (w0, w1) = philox_columns::<9>([col(0), col(1), col(2), col(3)], key);
        for (l, ctr) in ctrs.iter().enumerate() {
            let x = philox4x32_10(*ctr, key);
            assert_eq!(w0[l], u64::from(x[1]) << 32 | u64::from(x[0]), "w0 of lane {l}");
            assert_eq!(w1[l], u64::from(x[3]) << 32 | u64::from(x[2]), "w1 of lane {l}");
        }
    }
}
