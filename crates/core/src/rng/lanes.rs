//! The normals of [`LANES`] replica streams at once, one SIMD lane per replica: Philox across
//! lanes, the ziggurat's common case across lanes, and the redo of the rare lanes where a
//! draw needs more words.
//!
//! The normals of every lane are those of [`crate::ReplicaStream`] for the lane's (seed,
//! replica, step), bit for bit, whatever the [`Isa`] ([`super::families`]: the scheme's
//! family). Under a non-Gaussian [`Noise`] the lanes draw the discrete increments of
//! [`super::discrete`] instead: the same Philox across lanes on that family's counters, then
//! the bits to increments, again those of [`crate::ReplicaStream::with_noise`] bit for bit.

use super::discrete::{self, DISCRETE_NOISE_TAG};
use super::philox::{block_words, fill_bytes, philox_columns, philox4x32_10, round_keys};
use super::ziggurat;
use crate::isa::Isa;
use crate::params::Noise;
use crate::rows::{LANES, Lanes, Rows};
use crate::simd::Real;
use rand_core::{Infallible, TryRng};

#[cfg(target_arch = "x86_64")]
mod window;
#[cfg(target_arch = "x86_64")]
pub(crate) use window::WINDOW;

/// The rings from which the AVX-512F draw goes through a [`window::Window`] of rows instead of
/// the whole ring's rows (the same values; see `window.rs` and BENCHMARKS.md).
#[cfg(target_arch = "x86_64")]
pub(crate) const WINDOW_FROM: usize = 8192;

/// The AVX-512F Philox computes up to this many block indices through the rounds together (2
/// and 8 were slower, 6 the same on the machine measured: see BENCHMARKS.md).
#[cfg(target_arch = "x86_64")]
const PHILOX_PASS: usize = 4;

/// The AVX-512F redo gathers the rows of every lane (see `x86::redo_avx512`) when the lanes
/// to redo have more than this many times as many rows to move in all as the gathers would
/// have rows; else it redoes them lane by lane.
#[cfg(target_arch = "x86_64")]
const REDO_GATHER_RATIO: usize = 6;

/// The streams of up to [`LANES`] replicas with consecutive indices under one seed, drawn a
/// whole step at a time: `xi[n][lane]` is normal n of the lane's step.
///
/// Each step computes the Philox blocks of every lane at once (one vector lane per replica),
/// draws the normals by the ziggurat's common case across lanes, and redoes in scalar code
/// the rare lanes where a draw needs more words (from that draw on, exactly as
/// [`crate::ReplicaStream`] does).
#[derive(Debug, Clone)]
pub(crate) struct LaneNormals {
    lanes: usize,
    key: [u32; 2],
    keys: [[u64; 2]; 10],
    replicas: [u32; LANES],
    /// The step whose normals are in `xi`.
    step: u64,
    /// The words of the step: row 2b + i holds word i of block b of every lane, for the
    /// ⌈N/2⌉ blocks the step needs and one more.
    words: Rows<u64>,
    xi: Rows<f64>,
    /// Bit l of `passed[j]`: word j of lane l passed the ziggurat's first test.
    passed: Vec<u8>,
    /// Supported on this machine: set from [`Isa::current`] or by [`Self::set_isa`], which
    /// checks it. The `unsafe` dispatch on it rests on this.
    isa: Isa,
    /// The law of the increments.
    noise: Noise,
    /// The window of the AVX-512F draw of a long ring ([`WINDOW_FROM`]).
    #[cfg(target_arch = "x86_64")]
    window: Option<Box<window::Window>>,
}

impl LaneNormals {
    /// The streams of replicas `first .. first + lanes` of `seed` (1 ≤ `lanes` ≤ [`LANES`]),
    /// steps of `n` normals, computed with [`Isa::current`].
    ///
    /// # Panics
    /// If `lanes` is not in 1..=[`LANES`] or the replica indices pass 2³² − 1.
    pub(crate) fn new(seed: u64, first: u32, lanes: usize, n: usize) -> Self {
        assert!((1..=LANES).contains(&lanes), "a group has 1 to {LANES} lanes, not {lanes}");
        assert!(first.checked_add(lanes as u32 - 1).is_some(), "replica indices are < 2^32");
        let key = [seed as u32, (seed >> 32) as u32];
        LaneNormals {
            lanes,
            key,
            keys: round_keys(key),
            // Lanes past `lanes` run the streams of the next indices; their results are unused.
            replicas: std::array::from_fn(|l| first.wrapping_add(l as u32)),
            step: 0,
            // One block more than the step needs, for the draws that take more words.
            words: Rows::new([0; LANES], 2 * n.div_ceil(2) + 2),
            xi: Rows::new([0.0; LANES], n),
            passed: vec![0; n],
            isa: Isa::current(),
            noise: Noise::Gaussian,
            #[cfg(target_arch = "x86_64")]
            window: (n >= WINDOW_FROM).then(|| Box::new(window::Window::new(window::WINDOW))),
        }
    }

    /// Draws through a window of `rows` rows (a power of two ≥ 32) with AVX-512F, or
    /// (`None`) through the whole ring's rows: the same values either way.
    #[cfg(target_arch = "x86_64")]
    pub(crate) fn set_window(&mut self, rows: Option<usize>) {
        self.window = rows.map(|r| Box::new(window::Window::new(r)));
    }

    /// Draws the increments of `noise` from now on ([`Noise::Gaussian`]: the normals).
    pub(crate) fn set_noise(&mut self, noise: Noise) {
        self.noise = noise;
    }

    /// The law of the increments.
    pub(crate) fn noise(&self) -> Noise {
        self.noise
    }

    /// The blocks of a step of the discrete increments, or `None` for the Gaussian noise.
    #[inline(always)]
    fn discrete_blocks(&self) -> Option<usize> {
        (!self.noise.is_gaussian()).then(|| discrete::blocks(self.noise, self.xi.len()))
    }

    /// The discrete increments of the step from the rows of words of its blocks (row 2b + i:
    /// word i of block b, [`super::discrete`]'s layout), lane by lane (the loops vectorise).
    #[inline(always)]
    fn discrete_rows(&mut self) {
        let (words, xi) = (&self.words, &mut self.xi[..]);
        match self.noise {
            Noise::TwoPoint => {
                for (j, x) in xi.iter_mut().enumerate() {
                    let w = &words[2 * (j / 128) + (j % 128) / 64];
                    let bit = (j % 64) as u32;
                    for l in 0..LANES {
                        x[l] = discrete::two_point(w[l], bit);
                    }
                }
            }
            _ => {
                let c = discrete::three_point_magnitude().to_bits();
                for (j, x) in xi.iter_mut().enumerate() {
                    let w = &words[2 * (j / 4) + (j % 4) / 2];
                    let shift = 32 * (j % 2) as u32;
                    for l in 0..LANES {
                        let u = (w[l] >> shift) & 0xffff_ffff;
                        x[l] = f64::from_bits(discrete::three_point_bits(u, c));
                    }
                }
            }
        }
    }

    /// The number of replicas.
    pub(crate) fn lanes(&self) -> usize {
        self.lanes
    }

    /// The replica of lane `lane`.
    pub(crate) fn replica(&self, lane: usize) -> u32 {
        self.replicas[lane]
    }

    /// The instruction set the normals are computed with.
    pub(crate) fn isa(&self) -> Isa {
        self.isa
    }

    /// Computes the normals with `isa` (the values do not change).
    ///
    /// # Panics
    /// If this machine does not support `isa`.
    pub(crate) fn set_isa(&mut self, isa: Isa) {
        assert!(isa.is_supported(), "{} is not supported on this machine", isa.name());
        self.isa = isa;
    }

    /// The normals of the step drawn last (`[vehicle][lane]`).
    #[inline(always)]
    pub(crate) fn xi(&self) -> &[Lanes] {
        &self.xi
    }

    /// The normals of every lane at step `step` (`[vehicle][lane]`), computed with the
    /// instruction set of the streams.
    pub(crate) fn normals(&mut self, step: u64) -> &[Lanes] {
        match self.isa {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `self.isa` is supported on this machine (the field's invariant), and
            // `Isa::Avx512` guarantees AVX-512F.
            Isa::Avx512 => unsafe { x86::draw_avx512(self, step) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above; `Isa::Avx2` guarantees AVX2.
            Isa::Avx2 => unsafe { x86::draw_avx2(self, step) },
            // SAFETY: SSE2 is part of the x86-64 baseline.
            #[cfg(target_arch = "x86_64")]
            Isa::Portable => unsafe { <x86::F64x2 as LaneDraw>::draw(self, step) },
            #[cfg(not(target_arch = "x86_64"))]
            // SAFETY: the portable code runs everywhere.
            _ => unsafe { <f64 as LaneDraw>::draw(self, step) },
        }
        &self.xi
    }

    /// [`Self::normals`] into `out` (one row per vehicle): drawn there directly by the
    /// windowed AVX-512F draw of a long ring, else copied from the group's rows.
    ///
    /// # Panics
    /// If `out` does not have one row per vehicle.
    pub(crate) fn normals_into(&mut self, step: u64, out: &mut [Lanes]) {
        assert_eq!(out.len(), self.xi.len(), "one row of normals per vehicle");
        #[cfg(target_arch = "x86_64")]
        if let (Isa::Avx512, true, Some(window)) =
            (self.isa, self.noise.is_gaussian(), self.window.as_deref_mut())
        {
            let at =
                window::Step { step, key: self.key, keys: &self.keys, replicas: self.replicas };
            // SAFETY: `self.isa` is supported on this machine (the field's invariant), and
            // `Isa::Avx512` guarantees AVX-512F.
            return unsafe { window::draw_avx512(at, window, out) };
        }
        out.copy_from_slice(self.normals(step));
    }

    /// The counter words of block `b` of every lane at the current step, as 64-bit columns.
    #[inline(always)]
    fn counters(&self, b: u32) -> [[u64; LANES]; 4] {
        let (lo, hi) = (u64::from(self.step as u32), u64::from((self.step >> 32) as u32));
        [[u64::from(b); LANES], [lo; LANES], [hi; LANES], self.replicas.map(u64::from)]
    }

    /// The words of the current step in portable Rust.
    fn words_columns(&mut self) {
        self.words_columns_at((self.step >> 32) as u32, self.words.len() / 2);
    }

    /// The words of blocks `0..blocks` of the current step with word 2 of the counters `hi`,
    /// in portable Rust.
    fn words_columns_at(&mut self, hi: u32, blocks: usize) {
        for b in 0..blocks {
            let mut c = self.counters(b as u32);
            c[2] = [u64::from(hi); LANES];
            let (w0, w1) = philox_columns(c, self.key);
            self.words[2 * b] = w0;
            self.words[2 * b + 1] = w1;
        }
    }

    /// The normals of the current step into `xi`: the ziggurat's common case across lanes
    /// (`passed[j]` has bit l set when word j of lane l gave its normal at once), then the
    /// lanes where some draw needs more words, redone from that draw on.
    #[inline(always)]
    fn draw(&mut self) {
        let n = self.xi.len();
        let mut all = u8::MAX;
        for ((x, w), passed) in self.xi.iter_mut().zip(&self.words[..n]).zip(&mut self.passed) {
            let mut bits = 0u8;
            for l in 0..LANES {
                let (v, ok) = ziggurat::fast(w[l]);
                x[l] = v;
                bits |= u8::from(ok) << l;
            }
            *passed = bits;
            all &= bits;
        }
        self.redo_rejected(all);
    }

    /// [`Self::draw`] with AVX, 4 lanes per vector.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    fn draw_avx2(&mut self) {
        let n = self.xi.len();
        let mut all = u8::MAX;
        for ((x, w), passed) in self.xi.iter_mut().zip(&self.words[..n]).zip(&mut self.passed) {
            let mut bits = 0;
            for h in [0, 4] {
                let (v, ok) = ziggurat::fast_x4_avx2(&w[h..]);
                let x = &mut x[h..h + 4];
                // SAFETY: `x` holds 4 doubles (unaligned store).
                unsafe { std::arch::x86_64::_mm256_storeu_pd(x.as_mut_ptr(), v) };
                bits |= ok << h;
            }
            *passed = bits as u8;
            all &= bits as u8;
        }
        self.redo_rejected(all);
    }

    /// Redoes the lanes whose bit is clear in `all`.
    #[inline(always)]
    fn redo_rejected(&mut self, all: u8) {
        let live = (1u16 << self.lanes) - 1;
        let mut redo = !all as u16 & live;
        while redo != 0 {
            let lane = redo.trailing_zeros() as usize;
            self.redo_lane(lane);
            redo &= redo - 1;
        }
    }

    /// Redraws the normals of `lane` from its first rejected word on, exactly as
    /// [`crate::ReplicaStream`] does ([`redo_rows`] from that row on).
    #[cold]
    #[inline(never)]
    fn redo_lane(&mut self, lane: usize) {
        let LaneNormals { xi, words, passed, step, replicas, key, .. } = self;
        let n = xi.len();
        let first = first_rejected(&passed[..n], lane);
        let src = LaneWords::at(words, lane, first, (*step, replicas[lane]), *key);
        redo_rows(&mut xi[..n], &passed[..n], src, first);
    }

    /// The lanes that are replicas (bit l for lane l).
    #[inline(always)]
    fn live(&self) -> u8 {
        ((1u16 << self.lanes) - 1) as u8
    }
}

/// The vector type of an instruction set, with the way that instruction set draws a step of
/// [`LaneNormals`]: what the step loop of a group needs beyond the arithmetic of [`Real`].
pub(crate) trait LaneDraw: Real {
    /// The normals of step `step` of `n` into `n.xi`.
    ///
    /// # Safety
    /// This machine runs the instruction set of `Self` (the caller is compiled for it, or its
    /// [`Isa`] is supported).
    unsafe fn draw(n: &mut LaneNormals, step: u64);
}

/// Portable Rust: Philox on columns of counters, the ziggurat lane by lane.
impl LaneDraw for f64 {
    #[inline(always)]
    unsafe fn draw(n: &mut LaneNormals, step: u64) {
        n.step = step;
        if let Some(blocks) = n.discrete_blocks() {
            n.words_columns_at(DISCRETE_NOISE_TAG, blocks);
            return n.discrete_rows();
        }
        n.words_columns();
        n.draw();
    }
}

/// Redraws the normals of `src.lane` from row `from` on, exactly as [`crate::ReplicaStream`]
/// does, when draw `from` reads its first word at `src.pos` (≥ `from`) and the words before
/// gave rows `..from`: draw j reads the words from its first one on, so its first word is
/// never before word j, and the common-case results already in `xi` (of the words whose bit
/// is set in `passed`) are moved down in place; the other draws go through rand_distr word by
/// word.
#[inline(never)]
fn redo_rows(xi: &mut [Lanes], passed: &[u8], mut src: LaneWords, from: usize) {
    let (n, lane) = (xi.len(), src.lane);
    let ok = |j: usize| passed[j] >> lane & 1 == 1;
    // The cursor lives in a register; it goes through `src` only around the draws that read
    // more words, so the copies carry no dependency through memory.
    let mut pos = src.pos;
    for j in from..n {
        xi[j][lane] = if pos < n && ok(pos) {
            pos += 1;
            xi[pos - 1][lane]
        } else {
            src.pos = pos;
            let x = if pos < n {
                src.pos = pos + 1;
                ziggurat::slow(src.words[pos][lane], &mut src)
            } else {
                ziggurat::sample(&mut src)
            };
            pos = src.pos;
            x
        };
    }
}

/// The mask of the lanes l whose next event row `at[l]` is row `j`.
#[inline(always)]
fn lanes_at(at: &[usize; LANES], j: usize) -> u8 {
    let mut event = 0;
    for (l, &a) in at.iter().enumerate() {
        event |= u8::from(a == j) << l;
    }
    event
}

/// The first j with bit `lane` of `passed[j]` clear (`passed.len()` if none), eight rows per
/// test.
#[inline(always)]
fn first_rejected(passed: &[u8], lane: usize) -> usize {
    const ONES: u64 = 0x0101_0101_0101_0101;
    let mut chunks = passed.chunks_exact(8);
    for (c, chunk) in chunks.by_ref().enumerate() {
        // Byte k of `bits` is bit `lane` of row 8c + k; the lowest clear one is the first.
        let bits = u64::from_le_bytes(chunk.try_into().unwrap()) >> lane & ONES;
        if bits != ONES {
            return 8 * c + ((bits ^ ONES).trailing_zeros() / 8) as usize;
        }
    }
    let rest = chunks.remainder();
    let at = rest.iter().position(|&p| p >> lane & 1 == 0).unwrap_or(rest.len());
    passed.len() - rest.len() + at
}

/// The x86-64 draws: Philox across lanes with `std::arch` (SSE2: 2, AVX2: 4, AVX-512F: 8
/// lanes per vector), the ziggurat's common case on vectors.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::super::philox::x86::{
        rounds_of_step_avx2, rounds_of_step_avx512, rounds_sse2, words_avx2 as pack_avx2,
        words_avx512 as pack_avx512, words_sse2 as pack_sse2,
    };
    use super::super::ziggurat;
    use super::{
        DISCRETE_NOISE_TAG, LANES, LaneDraw, LaneNormals, LaneWords, Lanes, Noise, PHILOX_PASS,
        REDO_GATHER_RATIO, first_rejected, lanes_at, redo_rows,
    };
    pub(super) use crate::simd::x86::{F64x2, F64x4, F64x8};
    use std::arch::x86_64::*;

    /// SSE2 (the x86-64 baseline): the words two lanes per vector, the ziggurat lane by lane.
    impl LaneDraw for F64x2 {
        #[inline(always)]
        unsafe fn draw(n: &mut LaneNormals, step: u64) {
            n.step = step;
            // SAFETY: SSE2 is part of the x86-64 baseline.
            unsafe {
                if let Some(blocks) = n.discrete_blocks() {
                    words_sse2(n, DISCRETE_NOISE_TAG, blocks);
                    return n.discrete_rows();
                }
                let (hi, blocks) = ((n.step >> 32) as u32, n.words.len() / 2);
                words_sse2(n, hi, blocks);
            }
            n.draw();
        }
    }

    /// AVX2: the words and the ziggurat four lanes per vector.
    impl LaneDraw for F64x4 {
        #[inline(always)]
        unsafe fn draw(n: &mut LaneNormals, step: u64) {
            n.step = step;
            // SAFETY: this machine runs AVX2 (the caller's contract).
            unsafe {
                if let Some(blocks) = n.discrete_blocks() {
                    words_avx2(n, DISCRETE_NOISE_TAG, blocks);
                    return discrete_rows_avx2(n);
                }
                let (hi, blocks) = ((n.step >> 32) as u32, n.words.len() / 2);
                words_avx2(n, hi, blocks);
                n.draw_avx2();
            }
        }
    }

    /// AVX-512F: the words and the ziggurat eight lanes per vector, fused, and the redo of
    /// the rejected lanes by gathers.
    impl LaneDraw for F64x8 {
        #[inline(always)]
        unsafe fn draw(n: &mut LaneNormals, step: u64) {
            n.step = step;
            // SAFETY: this machine runs AVX-512F (the caller's contract).
            unsafe {
                if let Some(blocks) = n.discrete_blocks() {
                    words_avx512(n, DISCRETE_NOISE_TAG, blocks);
                    return discrete_rows_avx512(n);
                }
                let LaneNormals { window, xi, keys, key, replicas, .. } = n;
                if let Some(window) = window {
                    let at = super::window::Step { step, key: *key, keys, replicas: *replicas };
                    return super::window::draw_avx512(at, window, xi);
                }
                let all = words_and_draw_avx512(n);
                redo_avx512(n, all, REDO_GATHER_RATIO);
            }
        }
    }

    /// [`LaneNormals::normals`] with AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) fn draw_avx2(n: &mut LaneNormals, step: u64) {
        // SAFETY: this function is compiled for AVX2, so this machine runs it.
        unsafe { F64x4::draw(n, step) }
    }

    /// [`LaneNormals::normals`] with AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) fn draw_avx512(n: &mut LaneNormals, step: u64) {
        // SAFETY: this function is compiled for AVX-512F, so this machine runs it.
        unsafe { F64x8::draw(n, step) }
    }

    /// The words of blocks `0..blocks` of the current step, word 2 of the counters `hi`, with
    /// AVX2: 4 lanes per vector, two vectors per block index (the first rounds'
    /// lane-independent products on scalars).
    #[target_feature(enable = "avx2")]
    pub(super) fn words_avx2(g: &mut LaneNormals, hi: u32, blocks: usize) {
        let r = g.replicas.map(u64::from);
        // SAFETY: `r` holds 8 words; the two loads read 0..4 and 4..8.
        let r = unsafe { [0, 4].map(|v| _mm256_loadu_si256(r[v..v + 4].as_ptr().cast())) };
        let lo = g.step as u32;
        for b in 0..blocks {
            let v = rounds_of_step_avx2(b as u32, lo, hi, r, &g.keys);
            let (row0, row1) = g.words[2 * b..2 * b + 2].split_at_mut(1);
            for k in 0..2 {
                let (w0, w1) = pack_avx2([v[0][k], v[1][k], v[2][k], v[3][k]]);
                // SAFETY: the rows hold LANES = 8 words; 4k..4k+4 is in bounds.
                unsafe {
                    _mm256_storeu_si256(row0[0][4 * k..4 * k + 4].as_mut_ptr().cast(), w0);
                    _mm256_storeu_si256(row1[0][4 * k..4 * k + 4].as_mut_ptr().cast(), w1);
                }
            }
        }
    }

    /// The words of the current step with AVX-512F, the 8 lanes in one vector per block index
    /// and up to [`PHILOX_PASS`] block indices through the rounds together, and on each row of
    /// words as it is made the ziggurat's common case ([`LaneNormals::draw`] fused in, so
    /// that the words are tested while in registers). Returns the AND of the rows' masks, for
    /// [`LaneNormals::redo_rejected`].
    #[target_feature(enable = "avx512f")]
    pub(super) fn words_and_draw_avx512(g: &mut LaneNormals) -> u8 {
        let r = g.replicas.map(u64::from);
        // SAFETY: `r` holds 8 words (unaligned load).
        let r = unsafe { _mm512_loadu_epi64(r.as_ptr().cast()) };
        let (lo, hi) = (g.step as u32, (g.step >> 32) as u32);
        let blocks = g.words.len() / 2;
        let (mut b, mut all) = (0, u8::MAX);
        while b < blocks {
            let at = (b, lo, hi, r);
            b += match (blocks - b).min(PHILOX_PASS) {
                1 => pass_avx512::<1>(g, at, &mut all),
                2 => pass_avx512::<2>(g, at, &mut all),
                3 => pass_avx512::<3>(g, at, &mut all),
                4 => pass_avx512::<4>(g, at, &mut all),
                5 => pass_avx512::<5>(g, at, &mut all),
                6 => pass_avx512::<6>(g, at, &mut all),
                7 => pass_avx512::<7>(g, at, &mut all),
                _ => pass_avx512::<8>(g, at, &mut all),
            };
        }
        all
    }

    /// [`LaneNormals::discrete_rows`] with AVX2, 4 lanes per vector (the compiler keeps the
    /// portable loops scalar): two-point ξ = 1 with the word's bit shifted into the sign;
    /// three-point c masked by u < 2m, the sign by m ≤ u < 2m (signed 64-bit compares of
    /// u < 2³²), the same bits as [`super::discrete::three_point_bits`].
    #[target_feature(enable = "avx2")]
    fn discrete_rows_avx2(g: &mut LaneNormals) {
        let (words, xi) = (&g.words, &mut g.xi[..]);
        let sign = _mm256_set1_epi64x(i64::MIN);
        /// Row `x` of increments from row `w` of words, 4 lanes at a time through `f`.
        #[target_feature(enable = "avx2")]
        #[inline]
        fn rows(x: &mut Lanes, w: &[u64; LANES], f: impl Fn(__m256i) -> __m256i) {
            for h in [0, 4] {
                // SAFETY: rows hold LANES = 8 words; h..h + 4 is in bounds (unaligned).
                unsafe {
                    let v = _mm256_loadu_si256(w[h..h + 4].as_ptr().cast());
                    _mm256_storeu_si256(x[h..h + 4].as_mut_ptr().cast(), f(v));
                }
            }
        }
        match g.noise {
            Noise::TwoPoint => {
                let one = _mm256_set1_epi64x(1f64.to_bits() as i64);
                for (j, x) in xi.iter_mut().enumerate() {
                    let w = &words[2 * (j / 128) + (j % 128) / 64];
                    let count = _mm_cvtsi32_si128(63 - (j % 64) as i32);
                    let f = |v| {
                        _mm256_or_si256(_mm256_and_si256(_mm256_sll_epi64(v, count), sign), one)
                    };
                    rows(x, w, f);
                }
            }
            _ => {
                let m = i64::from(super::super::discrete::THREE_POINT_THRESHOLD);
                let c = _mm256_set1_epi64x(
                    super::super::discrete::three_point_magnitude().to_bits() as i64,
                );
                let (m1, m2) = (_mm256_set1_epi64x(m - 1), _mm256_set1_epi64x(2 * m));
                let lo = _mm256_set1_epi64x(0xffff_ffff);
                for (j, x) in xi.iter_mut().enumerate() {
                    let w = &words[2 * (j / 4) + (j % 4) / 2];
                    let count = _mm_cvtsi32_si128(32 * (j % 2) as i32);
                    let f = |v| {
                        let u = _mm256_and_si256(_mm256_srl_epi64(v, count), lo);
                        let below_2m = _mm256_cmpgt_epi64(m2, u);
                        let from_m = _mm256_cmpgt_epi64(u, m1);
                        let neg = _mm256_and_si256(_mm256_and_si256(from_m, below_2m), sign);
                        _mm256_or_si256(_mm256_and_si256(c, below_2m), neg)
                    };
                    rows(x, w, f);
                }
            }
        }
    }

    /// [`discrete_rows_avx2`] with AVX-512F, the 8 lanes in one vector (the compares into
    /// mask registers).
    #[target_feature(enable = "avx512f")]
    fn discrete_rows_avx512(g: &mut LaneNormals) {
        let (words, xi) = (&g.words, &mut g.xi[..]);
        let sign = _mm512_set1_epi64(i64::MIN);
        /// Row `x` of increments from row `w` of words through `f`.
        #[target_feature(enable = "avx512f")]
        #[inline]
        fn row(x: &mut Lanes, w: &[u64; LANES], f: impl Fn(__m512i) -> __m512i) {
            // SAFETY: rows hold LANES = 8 words (unaligned load and store).
            unsafe {
                let v = _mm512_loadu_epi64(w.as_ptr().cast());
                _mm512_storeu_epi64(x.as_mut_ptr().cast(), f(v));
            }
        }
        match g.noise {
            Noise::TwoPoint => {
                let one = _mm512_set1_epi64(1f64.to_bits() as i64);
                for (j, x) in xi.iter_mut().enumerate() {
                    let w = &words[2 * (j / 128) + (j % 128) / 64];
                    let count = _mm_cvtsi32_si128(63 - (j % 64) as i32);
                    // 0xEA: (a & b) | c.
                    let f = |v| {
                        _mm512_ternarylogic_epi64::<0xEA>(_mm512_sll_epi64(v, count), sign, one)
                    };
                    row(x, w, f);
                }
            }
            _ => {
                let m = i64::from(super::super::discrete::THREE_POINT_THRESHOLD);
                let c = _mm512_set1_epi64(
                    super::super::discrete::three_point_magnitude().to_bits() as i64,
                );
                let (m1, m2) = (_mm512_set1_epi64(m - 1), _mm512_set1_epi64(2 * m));
                let lo = _mm512_set1_epi64(0xffff_ffff);
                for (j, x) in xi.iter_mut().enumerate() {
                    let w = &words[2 * (j / 4) + (j % 4) / 2];
                    let count = _mm_cvtsi32_si128(32 * (j % 2) as i32);
                    let f = |v| {
                        let u = _mm512_and_si512(_mm512_srl_epi64(v, count), lo);
                        let below_2m = _mm512_cmpgt_epi64_mask(m2, u);
                        let neg = _mm512_cmpgt_epi64_mask(u, m1) & below_2m;
                        _mm512_or_si512(
                            _mm512_maskz_mov_epi64(below_2m, c),
                            _mm512_maskz_mov_epi64(neg, sign),
                        )
                    };
                    row(x, w, f);
                }
            }
        }
    }

    /// The words of blocks `0..blocks` of the current step, word 2 of the counters `hi`, with
    /// AVX-512F: the 8 lanes in one vector per block index, up to [`PHILOX_PASS`] block
    /// indices through the rounds together (the discrete increments' words: no ziggurat).
    #[target_feature(enable = "avx512f")]
    pub(super) fn words_avx512(g: &mut LaneNormals, hi: u32, blocks: usize) {
        #[allow(clippy::needless_range_loop)] // v indexes the four columns
        #[target_feature(enable = "avx512f")]
        #[inline]
        fn pass<const K: usize>(g: &mut LaneNormals, b: usize, hi: u32, r: __m512i) -> usize {
            let c = rounds_of_step_avx512::<K>(b as u32, g.step as u32, hi, r, &g.keys);
            for v in 0..K {
                let (w0, w1) = pack_avx512([c[0][v], c[1][v], c[2][v], c[3][v]]);
                let j = 2 * (b + v);
                // SAFETY: the rows hold LANES = 8 words (unaligned stores).
                unsafe {
                    _mm512_storeu_epi64(g.words[j].as_mut_ptr().cast(), w0);
                    _mm512_storeu_epi64(g.words[j + 1].as_mut_ptr().cast(), w1);
                }
            }
            K
        }
        let r = g.replicas.map(u64::from);
        // SAFETY: `r` holds 8 words (unaligned load).
        let r = unsafe { _mm512_loadu_epi64(r.as_ptr().cast()) };
        let mut b = 0;
        while b < blocks {
            b += match (blocks - b).min(PHILOX_PASS) {
                1 => pass::<1>(g, b, hi, r),
                2 => pass::<2>(g, b, hi, r),
                3 => pass::<3>(g, b, hi, r),
                _ => pass::<4>(g, b, hi, r),
            };
        }
    }

    /// Blocks b .. b + K of the step into their rows of words, and the normals of the rows
    /// below N into `xi` and `passed` (their masks ANDed into `all`); returns K.
    #[allow(clippy::needless_range_loop)] // v indexes the four columns
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn pass_avx512<const K: usize>(
        g: &mut LaneNormals,
        (b, lo, hi, r): (usize, u32, u32, __m512i),
        all: &mut u8,
    ) -> usize {
        let c = rounds_of_step_avx512::<K>(b as u32, lo, hi, r, &g.keys);
        let n = g.xi.len();
        for v in 0..K {
            let (w0, w1) = pack_avx512([c[0][v], c[1][v], c[2][v], c[3][v]]);
            let j = 2 * (b + v);
            for (row, w) in [(j, w0), (j + 1, w1)] {
                // SAFETY: the row holds LANES = 8 words (unaligned store).
                unsafe { _mm512_storeu_epi64(g.words[row].as_mut_ptr().cast(), w) };
                if row < n {
                    let (x, ok) = ziggurat::fast_x8_avx512(w);
                    // SAFETY: the row holds LANES = 8 doubles (unaligned store).
                    unsafe { _mm512_storeu_pd(g.xi[row].as_mut_ptr(), x) };
                    g.passed[row] = ok;
                    *all &= ok;
                }
            }
        }
        K
    }

    /// The lanes of `all`'s clear bits redone together, with the draws of
    /// [`super::redo_rows`]: lane l's draw j reads its first word at p = j + d_l, d_l the
    /// words its redrawn normals took beyond one each, so row j of `xi` is one gather of the
    /// common-case normals of rows j + d_l, up to the next row where some lane's p is a
    /// rejected word (or N: the words past row N − 1 are not drawn in `xi`); there those lanes
    /// draw through rand_distr, their d_l grows, and their next rejected word is looked up.
    /// When the lanes have fewer than `ratio` times as many rows to move in all as the gathers
    /// would have rows, they are redone lane by lane instead ([`super::redo_rows`]).
    #[target_feature(enable = "avx512f")]
    #[inline]
    pub(super) fn redo_avx512(g: &mut LaneNormals, all: u8, ratio: usize) {
        let live = g.live();
        if all & live != live {
            redo_lanes_avx512(g, all, live, ratio);
        }
    }

    /// [`redo_avx512`] when some lane is to redo.
    #[target_feature(enable = "avx512f")]
    #[inline(never)]
    fn redo_lanes_avx512(g: &mut LaneNormals, all: u8, live: u8, ratio: usize) {
        let LaneNormals { xi, words, passed, step, replicas, key, .. } = g;
        let n = xi.len();
        let (xi, passed) = (&mut xi[..n], &passed[..n]);
        // The state of each lane's words past the buffer (see `LaneWords`).
        let mut spare = [None; LANES];
        let mut next_block = [(words.len() / 2) as u32; LANES];
        // d_l, and the row at which lane l's p reaches its next rejected word (or N).
        let mut d = [0usize; LANES];
        let mut at = [n; LANES];
        let mut redo = !all & live;
        while redo != 0 {
            let l = redo.trailing_zeros() as usize;
            at[l] = first_rejected(passed, l);
            redo &= redo - 1;
        }
        let mut next = at.iter().copied().min().unwrap_or(n);
        // Few lanes with few rows to move: lane by lane (the gathers would move every lane).
        let moved: usize = at.iter().map(|&a| n - a).sum();
        if moved < ratio.saturating_mul(n - next) {
            let mut redo = !all & live;
            while redo != 0 {
                let l = redo.trailing_zeros() as usize;
                let src = LaneWords::at(words, l, at[l], (*step, replicas[l]), *key);
                redo_rows(xi, passed, src, at[l]);
                redo &= redo - 1;
            }
            return;
        }
        // off = l + 8 d_l in lane l: lane l of row j is element 8 j + off_l of `xi`.
        let mut off = _mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0);
        let base = xi.as_mut_ptr().cast::<f64>();
        let mut j = next;
        while j < n {
            // Rows j .. next: every lane's p passed the test.
            while j < next {
                let idx = _mm512_add_epi64(off, _mm512_set1_epi64(8 * j as i64));
                // SAFETY: j + d_l < N for every lane below `next`, so the elements read are in
                // `xi`; row j is in `xi` (unaligned store).
                unsafe {
                    let v = _mm512_i64gather_pd::<8>(idx, base);
                    _mm512_storeu_pd(base.add(8 * j), v);
                }
                j += 1;
            }
            if j == n {
                break;
            }
            // Row j: the lanes at a rejected word (or past N − 1) draw, the others gather.
            let event = lanes_at(&at, j);
            let idx = _mm512_add_epi64(off, _mm512_set1_epi64(8 * j as i64));
            // SAFETY: the lanes not in `event` have j + d_l < N; row j is in `xi`.
            unsafe {
                let v = _mm512_mask_i64gather_pd::<8>(_mm512_setzero_pd(), !event, idx, base);
                _mm512_storeu_pd(base.add(8 * j), v);
            }
            let mut e = event;
            while e != 0 {
                let l = e.trailing_zeros() as usize;
                let pos = j + d[l];
                let mut s = LaneWords::at(words, l, pos, (*step, replicas[l]), *key);
                (s.spare, s.next_block) = (spare[l], next_block[l]);
                let x = if pos < n {
                    s.pos = pos + 1;
                    ziggurat::slow(words[pos][l], &mut s)
                } else {
                    ziggurat::sample(&mut s)
                };
                // SAFETY: row j is in `xi`, l < 8.
                unsafe { *base.add(8 * j + l) = x };
                (spare[l], next_block[l]) = (s.spare, s.next_block);
                // Past the buffer `s.pos` stays at its end: d_l then keeps p there.
                d[l] = s.pos - (j + 1);
                off = _mm512_mask_set1_epi64(off, 1 << l, (l + 8 * d[l]) as i64);
                let p = s.pos;
                at[l] = if p < n { first_rejected(&passed[p..], l) + p - d[l] } else { j + 1 };
                e &= e - 1;
            }
            next = at.iter().copied().min().unwrap_or(n);
            j += 1;
        }
    }

    /// The words of blocks `0..blocks` of the current step, word 2 of the counters `hi`, with
    /// SSE2: 2 lanes per vector, four vectors per block.
    #[target_feature(enable = "sse2")]
    pub(super) fn words_sse2(g: &mut LaneNormals, hi: u32, blocks: usize) {
        let [lo, _, r] = g.counters(0)[1..].try_into().unwrap();
        let [lo, hi] = [lo[0], u64::from(hi)].map(|w| _mm_set1_epi64x(w as i64));
        // SAFETY: `r` holds 8 words; the loads read 0..2, 2..4, 4..6 and 6..8.
        let r = unsafe { [0, 2, 4, 6].map(|v| _mm_loadu_si128(r[v..v + 2].as_ptr().cast())) };
        for b in 0..blocks {
            let c0 = _mm_set1_epi64x(b as i64);
            let mut v = [[c0; 4], [lo; 4], [hi; 4], r];
            rounds_sse2(&mut v, &g.keys);
            let (row0, row1) = g.words[2 * b..2 * b + 2].split_at_mut(1);
            for k in 0..4 {
                let (w0, w1) = pack_sse2([v[0][k], v[1][k], v[2][k], v[3][k]]);
                // SAFETY: the rows hold LANES = 8 words; 2k..2k+2 is in bounds.
                unsafe {
                    _mm_storeu_si128(row0[0][2 * k..2 * k + 2].as_mut_ptr().cast(), w0);
                    _mm_storeu_si128(row1[0][2 * k..2 * k + 2].as_mut_ptr().cast(), w1);
                }
            }
        }
    }
}

/// The words of one lane's step after its precomputed blocks, block by block (the stream
/// contract of [`crate::ReplicaStream`]).
struct LaneWords<'a> {
    words: &'a [[u64; LANES]],
    lane: usize,
    pos: usize,
    spare: Option<u64>,
    next_block: u32,
    /// (k mod 2³², k >> 32, r).
    ctr: [u32; 3],
    key: [u32; 2],
}

impl<'a> LaneWords<'a> {
    /// The words of `lane` from row `pos` of `words` (the precomputed rows of step `step` of
    /// replica `replica`) on, the blocks past them computed one by one.
    fn at(
        words: &'a [[u64; LANES]],
        lane: usize,
        pos: usize,
        (step, replica): (u64, u32),
        key: [u32; 2],
    ) -> Self {
        LaneWords {
            words,
            lane,
            pos,
            spare: None,
            next_block: (words.len() / 2) as u32,
            ctr: [step as u32, (step >> 32) as u32, replica],
            key,
        }
    }
}

impl TryRng for LaneWords<'_> {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        self.try_next_u64().map(|w| w as u32)
    }

    #[inline]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        if let Some(w) = self.words.get(self.pos) {
            self.pos += 1;
            return Ok(w[self.lane]);
        }
        if let Some(w) = self.spare.take() {
            return Ok(w);
        }
        let [lo, hi, r] = self.ctr;
        let x = philox4x32_10([self.next_block, lo, hi, r], self.key);
        self.next_block = self.next_block.wrapping_add(1);
        let [w0, w1] = block_words(x);
        self.spare = Some(w1);
        Ok(w0)
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        fill_bytes(dst, || {
            let Ok(w) = self.try_next_u64();
            w
        });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::ReplicaStream;

    fn isas() -> Vec<Isa> {
        if !Isa::Avx512.is_supported() {
            eprintln!("lanes: no AVX-512F on this host, its lanes not checked");
        }
        Isa::supported()
    }

    /// On long rings (several rejected words per lane and step, all redone) the normals are
    /// still the lanes' streams, for every instruction set and lane count.
    #[test]
    fn normals_of_long_rings_are_the_streams() {
        let (mut slow, mut total) = (0usize, 0usize);
        for isa in isas() {
            for (n, lanes) in [(1000, 8), (333, 3), (64, 8)] {
                let mut g = LaneNormals::new(11, 70, lanes, n);
                g.set_isa(isa);
                let mut xi = vec![0.0; n];
                for step in (0..40).chain([1 << 32, u64::MAX - 1]) {
                    let rows = g.normals(step).to_vec();
                    for l in 0..lanes {
                        let mut s = ReplicaStream::new(11, 70 + l as u32);
                        s.seek(step);
                        s.fill_step(&mut xi);
                        let col: Vec<u64> = rows.iter().map(|r| r[l].to_bits()).collect();
                        let want: Vec<u64> = xi.iter().map(|x| x.to_bits()).collect();
                        assert!(col == want, "{}: N {n}, lane {l}, step {step}", isa.name());
                    }
                    slow += g
                        .passed
                        .iter()
                        .map(|p| (!p & ((1u16 << lanes) - 1) as u8).count_ones() as usize)
                        .sum::<usize>();
                    total += n * lanes;
                }
            }
        }
        // About 1.2 % of first words fail the test; the redo path was exercised.
        assert!(slow > total / 200, "{slow} rejected words of {total}");
    }

    /// The AVX-512F draw through a window of rows gives the lanes' streams, as the whole-ring
    /// draw does: windows from 32 rows (a lane far ahead of the others then draws alone past
    /// the window, and the window wraps many times a step) to the default, rings below and
    /// above a window, every lane count, steps past 2³².
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_windowed_draw_is_the_streams() {
        if !Isa::Avx512.is_supported() {
            eprintln!("lanes: no AVX-512F on this host, the windowed draw not checked");
            return;
        }
        for (n, lanes, rows) in [
            (1000, 8, 32),
            (5000, 8, 32),
            (5000, 3, 64),
            (200, 8, 256),
            (20_000, 8, window::WINDOW),
            (3001, 5, 128),
        ] {
            let mut g = LaneNormals::new(0xfeed, 40, lanes, n);
            g.set_isa(Isa::Avx512);
            g.set_window(Some(rows));
            let mut whole = LaneNormals::new(0xfeed, 40, lanes, n);
            whole.set_isa(Isa::Avx512);
            whole.set_window(None);
            let mut xi = vec![0.0; n];
            for step in (0..6).chain([1 << 32, u64::MAX - 1]) {
                // The live lanes only: the whole-ring draw leaves the others' redo undone.
                let rows_of = |g: &mut LaneNormals| -> Vec<Vec<u64>> {
                    g.normals(step)
                        .iter()
                        .map(|r| r[..lanes].iter().map(|x| x.to_bits()).collect())
                        .collect()
                };
                let got = rows_of(&mut g);
                assert!(got == rows_of(&mut whole), "N {n}, window {rows}, step {step}");
                for l in 0..lanes {
                    let mut s = ReplicaStream::new(0xfeed, 40 + l as u32);
                    s.seek(step);
                    s.fill_step(&mut xi);
                    let col: Vec<u64> = got.iter().map(|r| r[l]).collect();
                    let want: Vec<u64> = xi.iter().map(|x| x.to_bits()).collect();
                    assert!(col == want, "N {n}, window {rows}, lane {l}, step {step}");
                }
            }
        }
    }

    /// The discrete increments of the lanes are those of `ReplicaStream::with_noise` (the
    /// scalar reference, block by block), bit for bit, for every instruction set, lane count,
    /// N across the block sizes (1 to 300: several blocks of 128 and of 4, odd ends) and
    /// steps up to 2³² − 1.
    #[test]
    fn discrete_increments_of_the_lanes_are_the_streams() {
        for noise in [Noise::TwoPoint, Noise::ThreePoint] {
            for isa in isas() {
                for (n, lanes) in
                    [(1, 8), (3, 2), (4, 8), (5, 8), (20, 8), (127, 3), (129, 8), (300, 7)]
                {
                    let mut g = LaneNormals::new(0x5eed, 90, lanes, n);
                    g.set_isa(isa);
                    g.set_noise(noise);
                    let mut xi = vec![0.0; n];
                    for step in (0..20).chain([u64::from(u32::MAX)]) {
                        let rows = g.normals(step).to_vec();
                        for l in 0..lanes {
                            let mut s = ReplicaStream::with_noise(0x5eed, 90 + l as u32, noise);
                            s.seek(step);
                            s.fill_step(&mut xi);
                            let col: Vec<u64> = rows.iter().map(|r| r[l].to_bits()).collect();
                            let want: Vec<u64> = xi.iter().map(|x| x.to_bits()).collect();
                            let name = (noise.name(), isa.name());
                            assert!(col == want, "{name:?}: N {n}, lane {l}, step {step}");
                        }
                    }
                }
            }
        }
    }

    /// Words of a column that the ziggurat's first test rejects: a wedge word (layer
    /// 1 + k mod 254, |u| just below 1, so |x| ≥ x_{i+1}) or, for `tail`, a word of layer 0
    /// with |u| just below 1 (rand_distr then draws from the tail, two words at least).
    fn rejected_word(k: usize, tail: bool) -> u64 {
        let layer = if tail { 0 } else { 1 + (k % 254) as u64 };
        let m = if k.is_multiple_of(2) { (1u64 << 52) - 1 - k as u64 } else { k as u64 }; // u near ±1
        let w = m << 12 | layer;
        assert!(!ziggurat::fast(w).1, "word {w:#x} passes the test");
        w
    }

    /// Redone lanes with chosen rejections: several in a row in one lane and step, in the
    /// first and last rows, in the extra words past row N − 1 (the extra block and past it),
    /// wedge and tail draws, each lane its own pattern; for N = 2, 3, 7, 20, 64 and 333, the
    /// normals of every redo (lane by lane, and on AVX-512 the gathers and the lane-by-lane
    /// choice forced both ways) are rand_distr's StandardNormal drawn in order from the
    /// lane's words (its column of the buffer, then the Philox blocks after it: the stream
    /// contract), bit for bit.
    #[test]
    fn redone_lanes_with_chosen_rejections_are_rand_distr_s() {
        use rand_distr::{Distribution, StandardNormal};
        /// A lane's words in order, for rand_distr itself.
        struct Column(std::vec::IntoIter<u64>);
        impl TryRng for Column {
            type Error = Infallible;
            fn try_next_u32(&mut self) -> Result<u32, Infallible> {
                self.try_next_u64().map(|w| w as u32)
            }
            fn try_next_u64(&mut self) -> Result<u64, Infallible> {
                Ok(self.0.next().expect("enough words for the step"))
            }
            fn try_fill_bytes(&mut self, _: &mut [u8]) -> Result<(), Infallible> {
                unreachable!("rand_distr's normal draws words")
            }
        }
        let (seed, first, step) = (0x5eed_u64, 30u32, 1u64 << 32 | 77);
        let (mut slow_draws, mut tails) = (0usize, 0usize);
        for n in [2, 3, 7, 20, 64, 333] {
            let mut g = LaneNormals::new(seed, first, 8, n);
            g.step = step;
            g.words_columns();
            let rows = g.words.len();
            // Rows rejected in lane l: lane 0 none; the others runs at the start, in the
            // middle and at the end of the rows, and past row N − 1.
            let patterns: [Vec<(usize, bool)>; LANES] = [
                vec![],
                vec![(0, false), (1, false), (2, true), (3, false)],
                vec![(n - 1, false)],
                vec![(n - 1, true), (n, false), (n + 1, true)],
                (0..rows).step_by(3).map(|j| (j, j % 2 == 1)).collect(),
                (n / 2..rows).map(|j| (j, j % 5 == 0)).collect(),
                (0..n.min(4)).map(|j| (n - 1 - j, true)).collect(),
                (0..rows).map(|j| (j, false)).collect(),
            ];
            for (l, rejected) in patterns.iter().enumerate() {
                for &(j, tail) in rejected {
                    g.words[j][l] = rejected_word(j + 17 * l, tail);
                }
            }
            // The lane's words: its column, then the blocks after the buffer.
            let want: Vec<Vec<u64>> = (0..LANES)
                .map(|l| {
                    let mut col: Vec<u64> = g.words.iter().map(|w| w[l]).collect();
                    let key = [seed as u32, (seed >> 32) as u32];
                    for b in rows / 2..rows / 2 + 4 * n + 64 {
                        let ctr = [b as u32, step as u32, (step >> 32) as u32, first + l as u32];
                        let x = philox4x32_10(ctr, key);
                        col.push(u64::from(x[1]) << 32 | u64::from(x[0]));
                        col.push(u64::from(x[3]) << 32 | u64::from(x[2]));
                    }
                    let mut src = Column(col.into_iter());
                    (0..n).map(|_| StandardNormal.sample(&mut src)).map(f64::to_bits).collect()
                })
                .collect();
            for l in 0..LANES {
                let col: Vec<u64> = g.words[..n].iter().map(|w| w[l]).collect();
                slow_draws += col.iter().filter(|&&w| !ziggurat::fast(w).1).count();
                tails += col.iter().filter(|&&w| !ziggurat::fast(w).1 && w & 0xff == 0).count();
            }
            // The common case of every word of rows < N, then a redo.
            let common = |g: &mut LaneNormals| {
                let mut all = u8::MAX;
                for j in 0..n {
                    let mut bits = 0;
                    for l in 0..LANES {
                        let (x, ok) = ziggurat::fast(g.words[j][l]);
                        g.xi[j][l] = x;
                        bits |= u8::from(ok) << l;
                    }
                    g.passed[j] = bits;
                    all &= bits;
                }
                all
            };
            // None: the lane-by-lane redo of every instruction set but AVX-512; Some(ratio):
            // the AVX-512 redo with that choice threshold (0: gathers, MAX: lane by lane).
            let mut redos = vec![("lane by lane", None)];
            if cfg!(target_arch = "x86_64") && Isa::Avx512.is_supported() {
                redos.extend([("avx512 gathers", Some(0)), ("avx512 by lane", Some(usize::MAX))]);
            }
            for &(name, ratio) in &redos {
                let mut h = g.clone();
                let all = common(&mut h);
                match ratio {
                    None => h.redo_rejected(all),
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: AVX-512F is supported (checked above).
                    Some(ratio) => unsafe { x86::redo_avx512(&mut h, all, ratio) },
                    #[cfg(not(target_arch = "x86_64"))]
                    Some(_) => unreachable!("AVX-512 on x86-64 only"),
                }
                for (l, want) in want.iter().enumerate() {
                    let got: Vec<u64> = h.xi.iter().map(|r| r[l].to_bits()).collect();
                    assert!(&got == want, "{name}: N {n}, lane {l}");
                }
            }
        }
        eprintln!("{slow_draws} rejected first words, {tails} of them tail words");
        assert!(slow_draws > 500 && tails > 50, "{slow_draws} rejected, {tails} tails");
    }

    /// `first_rejected` is the first row whose bit is clear, for every lane, length and
    /// position (against the plain scan).
    #[test]
    fn first_rejected_is_the_plain_scan() {
        for n in 0..40 {
            for at in 0..=n {
                for lane in 0..LANES {
                    let mut passed = vec![u8::MAX; n];
                    if at < n {
                        passed[at] &= !(1 << lane);
                        // Clear bits of other lanes and later rows do not matter.
                        passed[at / 2] &= !(1 << ((lane + 1) % LANES));
                        passed[(at + 3).min(n - 1)] &= !(1 << lane);
                    }
                    let want = (0..n).find(|&j| passed[j] >> lane & 1 == 0).unwrap_or(n);
                    assert_eq!(first_rejected(&passed, lane), want, "n {n}, at {at}, lane {lane}");
                }
            }
        }
    }

    /// The portable words (targets other than x86-64) are the SSE2 ones.
    #[test]
    fn portable_words_are_the_vector_ones() {
        let mut g = LaneNormals::new(3, 11, 8, 7);
        g.step = 1 << 32 | 9;
        g.words_columns();
        let columns = g.words.clone();
        g.words.iter_mut().for_each(|w| *w = [0; LANES]);
        #[cfg(target_arch = "x86_64")]
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe {
            let (hi, blocks) = ((g.step >> 32) as u32, g.words.len() / 2);
            x86::words_sse2(&mut g, hi, blocks)
        };
        #[cfg(not(target_arch = "x86_64"))]
        g.words_columns();
        assert_eq!(g.words, columns);
    }
}
