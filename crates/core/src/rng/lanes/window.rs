//! The normals of a long ring's lanes through a window of rows (AVX-512F): the same values as
//! [`super::LaneNormals`]'s whole-ring draw, with the words and common-case normals of only a
//! few thousand rows held at a time.
//!
//! Lane l's normal j is rand_distr's normal of the lane's words from word p = j + d_l on, d_l
//! the words its earlier draws of the step took beyond one each ([`super::redo_rows`]). The
//! whole-ring draw computes the words and the common-case normal of every row 0 … N + 1 of
//! the step, then moves each lane's results down by its d_l: on a ring of 10⁵ vehicles that is
//! 6.4 MB of words and 6.4 MB of normals written, read and rewritten each step, past the L2
//! cache. Here the rows are computed into a ring of [`WINDOW`] rows (row p at index
//! p mod WINDOW) just ahead of the rows that read them, and row j of the output is one 8-lane
//! gather of rows j + d_l of the window, up to the next row where some lane's p is a rejected
//! word (its draw goes through rand_distr, fed from the window's words) or leaves the window
//! (the window moves on, never past the row that the slowest lane reads next). A lane so far
//! ahead of the others that its p is past the window draws alone from its words, computed one
//! Philox block at a time, until the window catches up. Every value is that of
//! [`crate::ReplicaStream`] for the lane (tested against it and against the whole-ring draw).

use super::super::philox::x86::{rounds_of_step_avx512, words_avx512 as pack_avx512};
use super::super::philox::{block_words, fill_bytes, philox4x32_10};
use super::super::ziggurat;
use super::{LANES, Lanes, PHILOX_PASS, first_rejected, lanes_at};
use crate::rows::Rows;
use rand_core::{Infallible, TryRng};
use std::arch::x86_64::*;

/// The rows of the window (128 KiB of words and 128 KiB of normals: inside L2).
pub(crate) const WINDOW: usize = 2048;

/// The rows filled at a time when a lane's p reaches the end of the window.
const REFILL: usize = WINDOW / 2;

/// The rows a pass of the Philox computes: [`PHILOX_PASS`] blocks of two words.
const PASS_ROWS: usize = 2 * PHILOX_PASS;

/// A ring of rows of one step: row p of the step (its words of every lane, their common-case
/// normals and the mask of the lanes whose first test passed) at index p mod the length.
#[derive(Debug, Clone)]
pub(crate) struct Window {
    words: Rows<u64>,
    x: Rows<f64>,
    passed: Vec<u8>,
}

impl Window {
    /// A window of `rows` rows: a power of two, at least 4 passes of the Philox.
    pub(crate) fn new(rows: usize) -> Self {
        assert!(rows.is_power_of_two() && rows >= 4 * PASS_ROWS, "window of {rows} rows");
        Window {
            words: Rows::new([0; LANES], rows),
            x: Rows::new([0.0; LANES], rows),
            passed: vec![0; rows],
        }
    }

    fn rows(&self) -> usize {
        self.passed.len()
    }

    /// The first row p in `from..to` (rows held by the window) whose word of `lane` failed the
    /// first test, or `to`.
    fn first_rejected(&self, lane: usize, from: usize, to: usize) -> usize {
        let m = self.rows() - 1;
        let mut p = from;
        while p < to {
            let i = p & m;
            let len = (to - p).min(self.rows() - i);
            let f = first_rejected(&self.passed[i..i + len], lane);
            if f < len {
                return p + f;
            }
            p += len;
        }
        to
    }
}

/// The words of one lane from word `pos` of its step on: from the window's rows while they
/// hold them (`held`), else computed one Philox block at a time.
struct WindowWords<'a> {
    window: &'a Window,
    held: (usize, usize),
    lane: usize,
    pos: usize,
    /// The last block computed: (its index, its two words).
    block: Option<(usize, [u64; 2])>,
    /// (k mod 2³², k >> 32, r): the counter words of the lane's step.
    ctr: [u32; 3],
    key: [u32; 2],
}

impl TryRng for WindowWords<'_> {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        self.try_next_u64().map(|w| w as u32)
    }

    #[inline]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        let q = self.pos;
        self.pos += 1;
        if (self.held.0..self.held.1).contains(&q) {
            return Ok(self.window.words[q & (self.window.rows() - 1)][self.lane]);
        }
        let b = q / 2;
        let words = match self.block {
            Some((at, w)) if at == b => w,
            _ => {
                let [lo, hi, r] = self.ctr;
                let w = block_words(philox4x32_10([b as u32, lo, hi, r], self.key));
                self.block = Some((b, w));
                w
            }
        };
        Ok(words[q % 2])
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        fill_bytes(dst, || {
            let Ok(w) = self.try_next_u64();
            w
        });
        Ok(())
    }
}

/// Rows `from..to` of the step (multiples of [`PASS_ROWS`]) into the window: Philox across
/// the lanes, [`PHILOX_PASS`] blocks at a time, and each row's common case as it is made.
#[allow(clippy::needless_range_loop)] // v indexes the four columns
#[target_feature(enable = "avx512f")]
#[inline]
fn fill(
    window: &mut Window,
    (from, to): (usize, usize),
    (lo, hi, r): (u32, u32, __m512i),
    keys: &[[u64; 2]; 10],
) {
    let m = window.rows() - 1;
    for b in (from / 2..to / 2).step_by(PHILOX_PASS) {
        let c = rounds_of_step_avx512::<PHILOX_PASS>(b as u32, lo, hi, r, keys);
        for v in 0..PHILOX_PASS {
            let (w0, w1) = pack_avx512([c[0][v], c[1][v], c[2][v], c[3][v]]);
            for (row, w) in [(2 * (b + v), w0), (2 * (b + v) + 1, w1)] {
                let i = row & m;
                let (x, ok) = ziggurat::fast_x8_avx512(w);
                // SAFETY: row i of the window holds LANES = 8 words and 8 doubles, 64-byte
                // aligned.
                unsafe {
                    _mm512_store_epi64(window.words[i].as_mut_ptr().cast(), w);
                    _mm512_store_pd(window.x[i].as_mut_ptr(), x);
                }
                window.passed[i] = ok;
            }
        }
    }
}

/// What the draw of one step needs of the group's streams.
pub(super) struct Step<'a> {
    pub(super) step: u64,
    pub(super) key: [u32; 2],
    pub(super) keys: &'a [[u64; 2]; 10],
    pub(super) replicas: [u32; LANES],
}

/// The normals of step `g.step` of the lanes into `out` (N rows), through `window`.
#[target_feature(enable = "avx512f")]
pub(super) fn draw_avx512(g: Step<'_>, window: &mut Window, out: &mut [Lanes]) {
    let n = out.len();
    let w = window.rows();
    let m = w - 1;
    let r = g.replicas.map(u64::from);
    // SAFETY: `r` holds 8 words (unaligned load).
    let rv = unsafe { _mm512_loadu_epi64(r.as_ptr().cast()) };
    let (lo, hi_word) = (g.step as u32, (g.step >> 32) as u32);
    let at_step = (lo, hi_word, rv);
    fill(window, (0, w), at_step, g.keys);
    // The window holds rows held.0 .. held.1 of the step.
    let mut held = (0, w);
    // d_l, and the row j at which lane l's p = j + d_l reaches its next rejected word or the
    // end of the window.
    let mut d = [0usize; LANES];
    let mut at: [usize; LANES] = std::array::from_fn(|l| window.first_rejected(l, 0, w));
    let lanes = _mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0);
    let mask = _mm512_set1_epi64(m as i64);
    let mut dv = _mm512_setzero_si512();
    let out_ptr = out.as_mut_ptr().cast::<f64>();
    let mut j = 0;
    while j < n {
        let next = at.iter().copied().min().unwrap_or(n).min(n);
        let x_ptr = window.x.as_ptr().cast::<f64>();
        // Rows j .. next: every lane's p is a passed word held by the window.
        while j < next {
            let row = _mm512_and_si512(_mm512_add_epi64(dv, _mm512_set1_epi64(j as i64)), mask);
            let idx = _mm512_or_si512(_mm512_slli_epi64::<3>(row), lanes);
            // SAFETY: every index is 8 i + l with i < the window's rows, l < 8: inside its
            // normals; row j is in `out` (unaligned store: `out` may be any caller's rows).
            unsafe {
                let v = _mm512_i64gather_pd::<8>(idx, x_ptr);
                _mm512_storeu_pd(out_ptr.add(8 * j), v);
            }
            j += 1;
        }
        if j == n {
            break;
        }
        let event = lanes_at(&at, j);
        // A lane at the end of the window: move the window on, as far as the slowest lane
        // allows (the rows it drops are below every lane's p).
        if (0..LANES).any(|l| event >> l & 1 == 1 && j + d[l] >= held.1) {
            let slowest = j + d.iter().copied().min().unwrap_or(0);
            // No row past the last one a lane can read with its d so far (words beyond come
            // from the lane's own blocks).
            let last = (n + d.iter().copied().max().unwrap_or(0)).next_multiple_of(PASS_ROWS);
            let to = (held.1 + REFILL).min((slowest + w) / PASS_ROWS * PASS_ROWS).min(last);
            if to > held.1 {
                fill(window, (held.1, to), at_step, g.keys);
                held = (to - w, to);
            }
        }
        // Row j: the lanes not at an event gather, the others draw.
        let row = _mm512_and_si512(_mm512_add_epi64(dv, _mm512_set1_epi64(j as i64)), mask);
        let idx = _mm512_or_si512(_mm512_slli_epi64::<3>(row), lanes);
        // SAFETY: as above.
        unsafe {
            let v = _mm512_mask_i64gather_pd::<8>(
                _mm512_setzero_pd(),
                !event,
                idx,
                window.x.as_ptr().cast(),
            );
            _mm512_storeu_pd(out_ptr.add(8 * j), v);
        }
        let mut e = event;
        while e != 0 {
            let l = e.trailing_zeros() as usize;
            let p = j + d[l];
            let inside = (held.0..held.1).contains(&p);
            let (x, after) = if inside && window.passed[p & m] >> l & 1 == 1 {
                // Only the end of the window was reached: the word passed.
                (window.x[p & m][l], p + 1)
            } else {
                let mut s = WindowWords {
                    window,
                    held,
                    lane: l,
                    pos: p,
                    block: None,
                    ctr: [lo, hi_word, g.replicas[l]],
                    key: g.key,
                };
                let x = if inside {
                    s.pos = p + 1;
                    ziggurat::slow(window.words[p & m][l], &mut s)
                } else {
                    ziggurat::sample(&mut s)
                };
                (x, s.pos)
            };
            // SAFETY: row j of `out` holds 8 doubles, l < 8.
            unsafe { *out_ptr.add(8 * j + l) = x };
            d[l] = after - (j + 1);
            dv = _mm512_mask_set1_epi64(dv, 1 << l, d[l] as i64);
            at[l] =
                if after < held.1 { window.first_rejected(l, after, held.1) - d[l] } else { j + 1 };
            e &= e - 1;
        }
        j += 1;
    }
}
