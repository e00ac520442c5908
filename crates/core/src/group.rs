//! Several replicas advanced together, one per SIMD lane: the multi-replica kernel.

use crate::collision::CollisionWatch;
use crate::error::ParamError;
use crate::isa::Isa;
use crate::params::Model;
use crate::philox::{philox_columns, philox4x32_10, round_keys};
use crate::scheme::{Coefs, Scheme};
use crate::simd::Real;
use crate::state::State;
use crate::terms::{Interaction, Steering, with_terms};
use crate::ziggurat;
use rand_core::{Infallible, TryRng};

/// The replicas of a [`ReplicaGroup`] (its SIMD width: two AVX2 vectors of f64, or one AVX-512
/// vector).
pub const LANES: usize = 8;
// The AVX2 code holds the lanes in two vectors of 4, the AVX-512 code in one of 8, and `passed`
// keeps a bit per lane in a u8.
const _: () = assert!(LANES == 8);

type Lanes = [f64; LANES];

/// Rows of [`LANES`] values, each row on a cache line of its own (64-byte aligned), so that
/// no vector load or store of a row splits across two lines; read as a slice of rows.
#[derive(Debug, Clone, PartialEq)]
struct Rows<T>(Vec<Row<T>>);

/// One row of [`Rows`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
struct Row<T>([T; LANES]);

impl<T: Copy> Rows<T> {
    /// `n` rows of `row`.
    fn new(row: [T; LANES], n: usize) -> Self {
        Rows(vec![Row(row); n])
    }
}

impl<T> FromIterator<[T; LANES]> for Rows<T> {
    fn from_iter<I: IntoIterator<Item = [T; LANES]>>(rows: I) -> Self {
        Rows(rows.into_iter().map(Row).collect())
    }
}

impl<T> std::ops::Deref for Rows<T> {
    type Target = [[T; LANES]];

    #[inline(always)]
    fn deref(&self) -> &[[T; LANES]] {
        const { assert!(size_of::<Row<T>>() == size_of::<[T; LANES]>()) };
        // SAFETY: `Row<T>` is `[T; LANES]` with a stricter alignment and the same size (no
        // padding, checked above), so the rows are a slice of `[T; LANES]`.
        unsafe { std::slice::from_raw_parts(self.0.as_ptr().cast(), self.0.len()) }
    }
}

impl<T> std::ops::DerefMut for Rows<T> {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut [[T; LANES]] {
        const { assert!(size_of::<Row<T>>() == size_of::<[T; LANES]>()) };
        // SAFETY: as in `deref`.
        unsafe { std::slice::from_raw_parts_mut(self.0.as_mut_ptr().cast(), self.0.len()) }
    }
}

/// The AVX-512F Philox computes up to this many block indices through the rounds together (2
/// and 8 were slower, 6 the same on the machine measured: see BENCHMARKS.md).
#[cfg(target_arch = "x86_64")]
const PHILOX_PASS: usize = 4;

/// The AVX-512F redo gathers the rows of every lane (see `x86::redo_avx512`) when the lanes
/// to redo have more than this many times as many rows to move in all as the gathers would
/// have rows; else it redoes them lane by lane.
#[cfg(target_arch = "x86_64")]
const REDO_GATHER_RATIO: usize = 6;

/// Up to [`LANES`] replicas with consecutive indices, stored as structure of arrays across
/// replicas (`speeds[n][lane]`), advanced together by the seed's scheme.
///
/// Each step computes the Philox blocks of every lane at once (one vector lane per replica),
/// draws the normals by the ziggurat's common case across lanes, redoes in scalar code the
/// rare lanes where a draw needs more words, and then runs the kernel of [`Scheme`] across
/// lanes. The normals are those of [`crate::ReplicaStream`] for the same (seed, replica,
/// step), and the kernel performs the same IEEE-754 operations in the same order as
/// [`Scheme::step`], so **every lane is bit-identical to the replica run alone**, whatever the
/// [`Isa`].
///
/// ```
/// use phcf_core::{Control, Model, ReplicaGroup, ReplicaStream, Scheme, State};
///
/// let model = Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0)?)?;
/// let scheme = Scheme::new(&model, 0.001);
/// let mut group = ReplicaGroup::new(&model, None, 42, 100, 8)?; // seed 42, replicas 100..108
/// group.advance(&scheme, 1000);
///
/// let mut alone = State::uniform(&model, None)?; // replica 103 on its own
/// let mut stream = ReplicaStream::new(42, 103);
/// let mut xi = vec![0.0; 20];
/// for _ in 0..1000 {
///     stream.fill_step(&mut xi);
///     scheme.step(&mut alone, &xi);
/// }
/// assert_eq!(group.state(3), alone);
/// # Ok::<(), phcf_core::ParamError>(())
/// ```
#[derive(Debug, Clone)]
pub struct ReplicaGroup {
    lanes: usize,
    key: [u32; 2],
    keys: [[u64; 2]; 10],
    replicas: [u32; LANES],
    step: u64,
    gaps: Rows<f64>,
    speeds: Rows<f64>,
    lead: Lanes,
    /// The words of the current step: row 2b + i holds word i of block b of every lane,
    /// for the ⌈N/2⌉ blocks the step needs and one more.
    words: Rows<u64>,
    xi: Rows<f64>,
    /// Bit l of `passed[j]`: word j of lane l passed the ziggurat's first test.
    passed: Vec<u8>,
    isa: Isa,
    /// The smallest new gap of every lane at the last step.
    min_gap: Lanes,
    /// The collision watch of every lane, updated at every step.
    watch: [CollisionWatch; LANES],
}

impl ReplicaGroup {
    /// Replicas `first .. first + lanes` of `seed` (1 ≤ `lanes` ≤ [`LANES`]) at the uniform
    /// start of [`State::uniform`] with `initial_speed`, at step 0, computed with [`Isa::best`].
    ///
    /// # Errors
    /// If `initial_speed` is not finite.
    ///
    /// # Panics
    /// If `lanes` is not in 1..=[`LANES`] or the replica indices pass 2³² − 1.
    pub fn new(
        model: &Model,
        initial_speed: Option<f64>,
        seed: u64,
        first: u32,
        lanes: usize,
    ) -> Result<Self, ParamError> {
        let start = State::uniform(model, initial_speed)?;
        Ok(Self::from_state(model, &start, model.default_collision_gap(), seed, first, lanes))
    }

    /// Replicas `first .. first + lanes` of `seed` (1 ≤ `lanes` ≤ [`LANES`]) from the state
    /// `start` (e.g. [`State::perturbed`]) at step 0, watched for collisions below
    /// `collision_gap` at every step ([`CollisionWatch`]), computed with [`Isa::best`].
    ///
    /// # Panics
    /// If `lanes` is not in 1..=[`LANES`], the replica indices pass 2³² − 1, or `start` does
    /// not have the model's N vehicles.
    pub fn from_state(
        model: &Model,
        start: &State,
        collision_gap: f64,
        seed: u64,
        first: u32,
        lanes: usize,
    ) -> Self {
        assert!((1..=LANES).contains(&lanes), "a group has 1 to {LANES} lanes, not {lanes}");
        assert!(first.checked_add(lanes as u32 - 1).is_some(), "replica indices are < 2^32");
        let n = model.vehicles();
        assert_eq!(start.vehicles(), n, "a start of N = {n} vehicles");
        let key = [seed as u32, (seed >> 32) as u32];
        let mut watch = CollisionWatch::new(model, collision_gap);
        watch.observe_state(0, start);
        ReplicaGroup {
            lanes,
            key,
            keys: round_keys(key),
            // Lanes past `lanes` run the streams of the next indices; their results are unused.
            replicas: std::array::from_fn(|l| first.wrapping_add(l as u32)),
            step: 0,
            gaps: start.gaps.iter().map(|&g| [g; LANES]).collect(),
            speeds: start.speeds.iter().map(|&p| [p; LANES]).collect(),
            lead: [start.lead; LANES],
            // One block more than the step needs, for the draws that take more words.
            words: Rows::new([0; LANES], 2 * n.div_ceil(2) + 2),
            xi: Rows::new([0.0; LANES], n),
            passed: vec![0; n],
            isa: Isa::best(),
            min_gap: [f64::INFINITY; LANES],
            watch: [watch; LANES],
        }
    }

    /// The collision watch of lane `lane`: collisions and contacts up to the current step.
    pub fn watch(&self, lane: usize) -> &CollisionWatch {
        assert!(lane < self.lanes, "lane {lane} of a group of {}", self.lanes);
        &self.watch[lane]
    }

    /// The watches take the step just done (its smallest gaps in `min_gap`).
    #[inline(always)]
    fn watch_step(&mut self) {
        for (w, &m) in self.watch[..self.lanes].iter_mut().zip(&self.min_gap) {
            if w.is_news(m) {
                w.observe(self.step, m);
            }
        }
    }

    /// The number of replicas in the group.
    pub fn lanes(&self) -> usize {
        self.lanes
    }

    /// The replica of lane `lane`.
    pub fn replica(&self, lane: usize) -> u32 {
        assert!(lane < self.lanes, "lane {lane} of a group of {}", self.lanes);
        self.replicas[lane]
    }

    /// The number of steps done.
    pub fn steps_done(&self) -> u64 {
        self.step
    }

    /// The instruction set the group is computed with.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Computes the group with `isa` (the values do not change).
    ///
    /// # Panics
    /// If this machine does not support `isa`.
    pub fn set_isa(&mut self, isa: Isa) {
        assert!(isa.is_supported(), "{} is not supported on this machine", isa.name());
        self.isa = isa;
    }

    /// The state of lane `lane`, into `state` (its buffers are reused).
    pub fn state_into(&self, lane: usize, state: &mut State) {
        assert!(lane < self.lanes, "lane {lane} of a group of {}", self.lanes);
        lane_state_into(&self.gaps, &self.speeds, &self.lead, lane, state);
    }

    /// The state of lane `lane`.
    pub fn state(&self, lane: usize) -> State {
        let mut s = State { gaps: Vec::new(), speeds: Vec::new(), lead: 0.0 };
        self.state_into(lane, &mut s);
        s
    }

    /// Advances every lane by `steps` steps of `scheme` (the scheme of the group's model).
    pub fn advance(&mut self, scheme: &Scheme, steps: u64) {
        match self.isa {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 if std::arch::is_x86_feature_detected!("avx512f") => {
                // SAFETY: AVX-512F was detected on this machine just above.
                unsafe { x86::advance_avx512(self, scheme, steps) }
            }
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 if std::arch::is_x86_feature_detected!("avx2") => {
                // SAFETY: AVX2 was detected on this machine just above.
                unsafe { x86::advance_avx2(self, scheme, steps) }
            }
            // SAFETY: SSE2 is part of the x86-64 baseline.
            #[cfg(target_arch = "x86_64")]
            _ => unsafe { x86::advance_sse2(self, scheme, steps) },
            #[cfg(not(target_arch = "x86_64"))]
            _ => with_terms!(scheme.kinds(), steps_portable(self, scheme, steps)),
        }
    }

    /// The standard normals of every lane at step `step` (`[vehicle][lane]`): those of
    /// [`crate::ReplicaStream`] for the lane's replica. The state and the position of the
    /// group do not change.
    pub fn normals(&mut self, step: u64) -> &[[f64; LANES]] {
        let position = std::mem::replace(&mut self.step, step);
        match self.isa {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX-512F was detected on this machine just above.
            Isa::Avx512 if std::arch::is_x86_feature_detected!("avx512f") => unsafe {
                let all = x86::words_and_draw_avx512(self);
                x86::redo_avx512(self, all, REDO_GATHER_RATIO);
            },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX2 was detected on this machine just above.
            Isa::Avx2 if std::arch::is_x86_feature_detected!("avx2") => unsafe {
                x86::words_avx2(self);
                self.draw_avx2();
            },
            // SAFETY: SSE2 is part of the x86-64 baseline.
            #[cfg(target_arch = "x86_64")]
            _ => {
                unsafe { x86::words_sse2(self) };
                self.draw();
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => {
                self.words_columns();
                self.draw();
            }
        }
        self.step = position;
        &self.xi
    }

    /// Advances the state of every lane by one step of `scheme` with the normals `xi`
    /// (`[vehicle][lane]`) instead of the group's own, as [`Scheme::step`] does for one
    /// replica, and returns the smallest new gap of every lane; the streams and the collision
    /// watches do not move.
    ///
    /// # Panics
    /// If `xi` does not have one row per vehicle.
    pub fn step_with(&mut self, scheme: &Scheme, xi: &[[f64; LANES]]) -> [f64; LANES] {
        assert_eq!(xi.len(), self.speeds.len(), "one row of normals per vehicle");
        let ReplicaGroup { speeds, gaps, lead, min_gap, .. } = self;
        let kinds = scheme.kinds();
        match self.isa {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 if std::arch::is_x86_feature_detected!("avx512f") => {
                // SAFETY: AVX-512F was detected on this machine just above.
                unsafe { x86::kernel_avx512(scheme, speeds, gaps, lead, min_gap, xi) }
            }
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 if std::arch::is_x86_feature_detected!("avx2") => {
                // SAFETY: AVX2 was detected on this machine just above.
                unsafe { x86::kernel_avx2(scheme, speeds, gaps, lead, min_gap, xi) }
            }
            #[cfg(target_arch = "x86_64")]
            _ => {
                let k = Coefs::<x86::F64x2>::of(scheme);
                with_terms!(kinds, kernel::<x86::F64x2>(&k, speeds, gaps, lead, min_gap, xi))
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => {
                let k = Coefs::<f64>::of(scheme);
                with_terms!(kinds, kernel::<f64>(&k, speeds, gaps, lead, min_gap, xi))
            }
        }
        self.min_gap
    }

    /// The counter words of block `b` of every lane at the current step, as 64-bit columns.
    #[inline(always)]
    fn counters(&self, b: u32) -> [[u64; LANES]; 4] {
        let (lo, hi) = (u64::from(self.step as u32), u64::from((self.step >> 32) as u32));
        [[u64::from(b); LANES], [lo; LANES], [hi; LANES], self.replicas.map(u64::from)]
    }

    /// The words of the current step in portable Rust (targets other than x86-64).
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
    fn words_columns(&mut self) {
        for b in 0..self.words.len() / 2 {
            let (w0, w1) = philox_columns(self.counters(b as u32), self.key);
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
        let ReplicaGroup { xi, words, passed, step, replicas, key, .. } = self;
        let n = xi.len();
        let first = first_rejected(&passed[..n], lane);
        let src = LaneWords::at(words, lane, first, (*step, replicas[lane]), *key);
        redo_rows(&mut xi[..n], &passed[..n], src, first);
    }

    /// The lanes that are replicas of the group (bit l for lane l).
    #[inline(always)]
    fn live(&self) -> u8 {
        ((1u16 << self.lanes) - 1) as u8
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

/// One step of the scheme across lanes, `V::WIDTH` lanes at a time, from the normals `xi`:
/// the two passes of `step_ring` in the scheme (the speeds from the old state, then the gaps
/// from the new speeds), with the same operations lane by lane, for the terms I and C of the
/// model class; the smallest new gap of every lane into `min_gap`.
#[inline(always)]
fn kernel<V: Real, I: Interaction, C: Steering>(
    k: &Coefs<V>,
    speeds: &mut [Lanes],
    gaps: &mut [Lanes],
    lead: &mut Lanes,
    min_gap: &mut Lanes,
    xi: &[Lanes],
) {
    let n = speeds.len();
    let (gaps, xi) = (&mut gaps[..n], &xi[..n]);
    for h in (0..LANES).step_by(V::WIDTH) {
        let ld = |row: &Lanes| V::load(&row[h..]);
        let st = |row: &mut Lanes, v: V| v.store(&mut row[h..]);
        let p_first = ld(&speeds[0]);
        let mut p_prev = ld(&speeds[n - 1]);
        let g_last = ld(&gaps[n - 1]);
        let f_last = I::force(k, g_last);
        let (mut g_prev, mut f_prev) = (g_last, f_last);
        for i in 0..n - 1 {
            let (p, g) = (ld(&speeds[i]), ld(&gaps[i]));
            let f = I::force(k, g);
            let new = k.speed::<I, C>(
                (g, g_prev),
                (f, f_prev),
                p_prev,
                p,
                ld(&speeds[i + 1]),
                ld(&xi[i]),
            );
            st(&mut speeds[i], new);
            (p_prev, g_prev, f_prev) = (p, g, f);
        }
        let p = ld(&speeds[n - 1]);
        let new_last =
            k.speed::<I, C>((g_last, g_prev), (f_last, f_prev), p_prev, p, p_first, ld(&xi[n - 1]));
        st(&mut speeds[n - 1], new_last);
        // The smallest new gap in four running minima (gap i into minimum i mod 4), as in
        // `step_ring`: four chains of `min` instead of one.
        let mut m = [k.infinity; 4];
        let mut i = 0;
        while i + 4 < n {
            for (u, m) in m.iter_mut().enumerate() {
                let new = k.gap(ld(&gaps[i + u]), ld(&speeds[i + u]), ld(&speeds[i + u + 1]));
                st(&mut gaps[i + u], new);
                *m = m.min(new);
            }
            i += 4;
        }
        for i in i..n - 1 {
            let new = k.gap(ld(&gaps[i]), ld(&speeds[i]), ld(&speeds[i + 1]));
            st(&mut gaps[i], new);
            m[i % 4] = m[i % 4].min(new);
        }
        let new = k.gap(g_last, new_last, ld(&speeds[0]));
        st(&mut gaps[n - 1], new);
        m[(n - 1) % 4] = m[(n - 1) % 4].min(new);
        Coefs::min4(m).store(&mut min_gap[h..]);
        (ld(lead) + k.dt * ld(&speeds[0])).store(&mut lead[h..]);
    }
}

/// The steps in portable Rust (targets other than x86-64).
#[cfg(not(target_arch = "x86_64"))]
fn steps_portable<I: Interaction, C: Steering>(g: &mut ReplicaGroup, scheme: &Scheme, steps: u64) {
    let k = Coefs::<f64>::of(scheme);
    for _ in 0..steps {
        g.words_columns();
        g.draw();
        kernel::<f64, I, C>(&k, &mut g.speeds, &mut g.gaps, &mut g.lead, &mut g.min_gap, &g.xi);
        g.step += 1;
        g.watch_step();
    }
}

/// The x86-64 paths: Philox across lanes with `std::arch`, the kernel on vectors of doubles
/// (SSE2: 2, AVX2: 4, AVX-512F: 8 lanes per vector).
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{
        Interaction, LANES, LaneWords, Lanes, PHILOX_PASS, REDO_GATHER_RATIO, ReplicaGroup,
        Steering, first_rejected, kernel, redo_rows, with_terms,
    };
    use crate::philox::x86::{
        rounds_of_step_avx2, rounds_of_step_avx512, rounds_sse2, words_avx2 as pack_avx2,
        words_avx512 as pack_avx512, words_sse2 as pack_sse2,
    };
    use crate::scheme::{Coefs, Scheme};
    pub(super) use crate::simd::x86::{F64x2, F64x4, F64x8};
    use std::arch::x86_64::*;

    /// The words of the current step with AVX2: 4 lanes per vector, two vectors per block
    /// index (the first rounds' lane-independent products on scalars).
    #[target_feature(enable = "avx2")]
    pub(super) fn words_avx2(g: &mut ReplicaGroup) {
        let r = g.replicas.map(u64::from);
        // SAFETY: `r` holds 8 words; the two loads read 0..4 and 4..8.
        let r = unsafe { [0, 4].map(|v| _mm256_loadu_si256(r[v..v + 4].as_ptr().cast())) };
        let (lo, hi) = (g.step as u32, (g.step >> 32) as u32);
        for b in 0..g.words.len() / 2 {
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
    /// words as it is made the ziggurat's common case ([`ReplicaGroup::draw`] fused in, so
    /// that the words are tested while in registers). Returns the AND of the rows' masks, for
    /// [`ReplicaGroup::redo_rejected`].
    #[target_feature(enable = "avx512f")]
    pub(super) fn words_and_draw_avx512(g: &mut ReplicaGroup) -> u8 {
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

    /// Blocks b .. b + K of the step into their rows of words, and the normals of the rows
    /// below N into `xi` and `passed` (their masks ANDed into `all`); returns K.
    #[allow(clippy::needless_range_loop)] // v indexes the four columns
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn pass_avx512<const K: usize>(
        g: &mut ReplicaGroup,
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
                    let (x, ok) = crate::ziggurat::fast_x8_avx512(w);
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
    pub(super) fn redo_avx512(g: &mut ReplicaGroup, all: u8, ratio: usize) {
        let live = g.live();
        if all & live != live {
            redo_lanes_avx512(g, all, live, ratio);
        }
    }

    /// [`redo_avx512`] when some lane is to redo.
    #[target_feature(enable = "avx512f")]
    #[inline(never)]
    fn redo_lanes_avx512(g: &mut ReplicaGroup, all: u8, live: u8, ratio: usize) {
        let ReplicaGroup { xi, words, passed, step, replicas, key, .. } = g;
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
            let mut event = 0u8;
            for (l, &a) in at.iter().enumerate() {
                event |= u8::from(a == j) << l;
            }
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
                    crate::ziggurat::slow(words[pos][l], &mut s)
                } else {
                    crate::ziggurat::sample(&mut s)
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

    /// The words of the current step with SSE2: 2 lanes per vector, four vectors per block.
    #[target_feature(enable = "sse2")]
    pub(super) fn words_sse2(g: &mut ReplicaGroup) {
        let [lo, hi, r] = g.counters(0)[1..].try_into().unwrap();
        let [lo, hi] = [lo[0], hi[0]].map(|w| _mm_set1_epi64x(w as i64));
        // SAFETY: `r` holds 8 words; the loads read 0..2, 2..4, 4..6 and 6..8.
        let r = unsafe { [0, 2, 4, 6].map(|v| _mm_loadu_si128(r[v..v + 2].as_ptr().cast())) };
        for b in 0..g.words.len() / 2 {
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

    /// The steps with AVX2, the model class chosen once.
    #[target_feature(enable = "avx2")]
    pub(super) fn advance_avx2(g: &mut ReplicaGroup, scheme: &Scheme, steps: u64) {
        with_terms!(scheme.kinds(), steps_avx2(g, scheme, steps))
    }

    #[target_feature(enable = "avx2")]
    fn steps_avx2<I: Interaction, C: Steering>(g: &mut ReplicaGroup, scheme: &Scheme, steps: u64) {
        let k = Coefs::<F64x4>::of(scheme);
        for _ in 0..steps {
            words_avx2(g);
            g.draw_avx2();
            kernel::<F64x4, I, C>(
                &k,
                &mut g.speeds,
                &mut g.gaps,
                &mut g.lead,
                &mut g.min_gap,
                &g.xi,
            );
            g.step += 1;
            g.watch_step();
        }
    }

    /// The steps with AVX-512F, the model class chosen once.
    #[target_feature(enable = "avx512f")]
    pub(super) fn advance_avx512(g: &mut ReplicaGroup, scheme: &Scheme, steps: u64) {
        with_terms!(scheme.kinds(), steps_avx512(g, scheme, steps))
    }

    #[target_feature(enable = "avx512f")]
    fn steps_avx512<I: Interaction, C: Steering>(
        g: &mut ReplicaGroup,
        scheme: &Scheme,
        steps: u64,
    ) {
        let k = Coefs::<F64x8>::of(scheme);
        for _ in 0..steps {
            let all = words_and_draw_avx512(g);
            redo_avx512(g, all, REDO_GATHER_RATIO);
            kernel::<F64x8, I, C>(
                &k,
                &mut g.speeds,
                &mut g.gaps,
                &mut g.lead,
                &mut g.min_gap,
                &g.xi,
            );
            g.step += 1;
            g.watch_step();
        }
    }

    /// The kernel alone with AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) fn kernel_avx512(
        scheme: &Scheme,
        speeds: &mut [Lanes],
        gaps: &mut [Lanes],
        lead: &mut Lanes,
        min_gap: &mut Lanes,
        xi: &[Lanes],
    ) {
        let k = Coefs::<F64x8>::of(scheme);
        with_terms!(scheme.kinds(), kernel::<F64x8>(&k, speeds, gaps, lead, min_gap, xi))
    }

    /// The steps with SSE2 (the x86-64 baseline), the model class chosen once.
    #[target_feature(enable = "sse2")]
    pub(super) fn advance_sse2(g: &mut ReplicaGroup, scheme: &Scheme, steps: u64) {
        with_terms!(scheme.kinds(), steps_sse2(g, scheme, steps))
    }

    #[target_feature(enable = "sse2")]
    fn steps_sse2<I: Interaction, C: Steering>(g: &mut ReplicaGroup, scheme: &Scheme, steps: u64) {
        let k = Coefs::<F64x2>::of(scheme);
        for _ in 0..steps {
            words_sse2(g);
            g.draw();
            kernel::<F64x2, I, C>(
                &k,
                &mut g.speeds,
                &mut g.gaps,
                &mut g.lead,
                &mut g.min_gap,
                &g.xi,
            );
            g.step += 1;
            g.watch_step();
        }
    }

    /// The kernel alone with AVX.
    #[target_feature(enable = "avx2")]
    pub(super) fn kernel_avx2(
        scheme: &Scheme,
        speeds: &mut [Lanes],
        gaps: &mut [Lanes],
        lead: &mut Lanes,
        min_gap: &mut Lanes,
        xi: &[Lanes],
    ) {
        let k = Coefs::<F64x4>::of(scheme);
        with_terms!(scheme.kinds(), kernel::<F64x4>(&k, speeds, gaps, lead, min_gap, xi))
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
        self.spare = Some(u64::from(x[3]) << 32 | u64::from(x[2]));
        Ok(u64::from(x[1]) << 32 | u64::from(x[0]))
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(8) {
            let Ok(w) = self.try_next_u64();
            chunk.copy_from_slice(&w.to_le_bytes()[..chunk.len()]);
        }
        Ok(())
    }
}

/// The state of lane `lane` of a structure of arrays across lanes, into `state` (its buffers
/// are reused): the one way every group hands out a replica.
pub(crate) fn lane_state_into(
    gaps: &[[f64; LANES]],
    speeds: &[[f64; LANES]],
    lead: &[f64; LANES],
    lane: usize,
    state: &mut State,
) {
    state.gaps.clear();
    state.gaps.extend(gaps.iter().map(|g| g[lane]));
    state.speeds.clear();
    state.speeds.extend(speeds.iter().map(|p| p[lane]));
    state.lead = lead[lane];
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Control;
    use crate::stream::ReplicaStream;

    fn isas() -> Vec<Isa> {
        if !Isa::Avx512.is_supported() {
            eprintln!("group: no AVX-512F on this host, its lanes not checked");
        }
        Isa::supported()
    }

    /// Every potential × control; the last one is the paper's closed loop.
    fn models(n: usize) -> Vec<Model> {
        use crate::{Potential, SpeedFunction};
        let bando = SpeedFunction::bando(2.0, 7.0, 1.5).unwrap();
        let saturated = SpeedFunction::saturated(1.0, 5.0, 3.0).unwrap();
        let controls = [
            Control::None,
            Control::open_loop(0.3, 1.7).unwrap(),
            Control::feedback(1.0, bando).unwrap(),
            Control::feedback(1.0, saturated).unwrap(),
            Control::closed_loop(1.0, 1.0, 5.0).unwrap(),
        ];
        let barrier = Potential::log_barrier(0.02, 6.6).unwrap();
        [barrier, Potential::Quadratic]
            .into_iter()
            .flat_map(|u| {
                controls.into_iter().map(move |c| {
                    let m = Model::new(n, 7.05 * n as f64, 0.5, 1.0, 1.0, c).unwrap();
                    m.with_potential(u).unwrap()
                })
            })
            .collect()
    }

    /// Every lane equals its replica run alone (ReplicaStream + Scheme::step) bit for bit, at
    /// every step, for every potential × control, instruction set, lane count and odd and
    /// even N, and so does its collision watch (a collision gap of 6.7 below L/N = 7.05 is
    /// crossed at different steps in different lanes; the weak barrier κ = 0.02, d = 6.6 is
    /// overshot by the explicit step in some lanes, compared up to their contact). The contract asks for
    /// relative agreement within 1e-12 per step; the kernels agree exactly.
    #[test]
    fn every_lane_is_its_replica_alone_bit_for_bit() {
        let (mut collisions, mut contacts) = (0, 0);
        for isa in isas() {
            for (n, lanes) in [(20, 8), (7, 5), (2, 1), (33, 8)] {
                for model in models(n) {
                    let scheme = Scheme::new(&model, 0.01);
                    let start = State::perturbed(&model, None, 1, 0.2).unwrap();
                    let mut group = ReplicaGroup::from_state(&model, &start, 6.7, 99, 1000, lanes);
                    group.set_isa(isa);
                    let mut alone: Vec<(State, ReplicaStream, CollisionWatch)> = (0..lanes)
                        .map(|l| {
                            let mut w = CollisionWatch::new(&model, 6.7);
                            w.observe_state(0, &start);
                            (start.clone(), ReplicaStream::new(99, 1000 + l as u32), w)
                        })
                        .collect();
                    let mut xi = vec![0.0; n];
                    for step in 0..2000 {
                        group.advance(&scheme, 1);
                        for (l, (state, stream, watch)) in alone.iter_mut().enumerate() {
                            if watch.contact().is_some() {
                                continue;
                            }
                            stream.fill_step(&mut xi);
                            let m = scheme.step(state, &xi);
                            watch.observe(step + 1, m);
                            assert_eq!(
                                group.watch(l),
                                watch,
                                "{} lane {l} step {step}",
                                isa.name()
                            );
                            let got = group.state(l);
                            let same = got
                                .gaps
                                .iter()
                                .zip(&state.gaps)
                                .all(|(a, b)| a.to_bits() == b.to_bits())
                                && got
                                    .speeds
                                    .iter()
                                    .zip(&state.speeds)
                                    .all(|(a, b)| a.to_bits() == b.to_bits())
                                && got.lead.to_bits() == state.lead.to_bits();
                            assert!(
                                same,
                                "{} {} {:?} N={n} lane {l}: step {step} differs",
                                isa.name(),
                                model.potential().name(),
                                model.control().function_name()
                            );
                        }
                    }
                    assert_eq!(group.steps_done(), 2000);
                    for (_, _, w) in &alone {
                        collisions += usize::from(w.first_collision().is_some());
                        contacts += usize::from(w.contact().is_some());
                    }
                }
            }
        }
        eprintln!("{collisions} collisions, {contacts} contacts");
        assert!(collisions > 0 && contacts > 0, "{collisions} collisions, {contacts} contacts");
    }

    /// On long rings (several rejected words per lane and step, all redone) the normals are
    /// still the lanes' streams, for every instruction set and lane count.
    #[test]
    fn normals_of_long_rings_are_the_streams() {
        let (mut slow, mut total) = (0usize, 0usize);
        for isa in isas() {
            for (n, lanes) in [(1000, 8), (333, 3), (64, 8)] {
                let model = Model::new(n, 7.05 * n as f64, 0.5, 1.0, 1.0, Control::None).unwrap();
                let mut g = ReplicaGroup::new(&model, None, 11, 70, lanes).unwrap();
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
            let model = Model::new(n, 7.05 * n as f64, 0.5, 1.0, 1.0, Control::None).unwrap();
            let mut g = ReplicaGroup::new(&model, None, seed, first, 8).unwrap();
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
            let common = |g: &mut ReplicaGroup| {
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

    /// `normals(step)` is the lanes' streams at that step; `step_with` is `Scheme::step`.
    #[test]
    fn normals_and_step_with_are_the_stream_and_the_scheme() {
        let model = models(20).pop().unwrap();
        let scheme = Scheme::new(&model, 0.001);
        for isa in isas() {
            let mut g = ReplicaGroup::new(&model, None, 5, 40, 8).unwrap();
            g.set_isa(isa);
            let mut alone: Vec<State> =
                (0..8).map(|_| State::uniform(&model, None).unwrap()).collect();
            let mut xi = vec![0.0; 20];
            for step in [0, 1, 17, 1 << 33] {
                let rows = g.normals(step).to_vec();
                for (l, state) in alone.iter_mut().enumerate() {
                    let mut s = ReplicaStream::new(5, 40 + l as u32);
                    s.seek(step);
                    s.fill_step(&mut xi);
                    let col: Vec<f64> = rows.iter().map(|r| r[l]).collect();
                    assert_eq!(col, xi, "{}: lane {l}, step {step}", isa.name());
                    scheme.step(state, &xi);
                }
                g.step_with(&scheme, &rows);
                assert_eq!(g.steps_done(), 0);
                for (l, state) in alone.iter().enumerate() {
                    assert_eq!(&g.state(l), state, "{}: lane {l} after step {step}", isa.name());
                }
            }
        }
    }

    /// The portable words and kernel of targets other than x86-64 agree with the vector ones.
    #[test]
    fn portable_words_and_kernel_agree() {
        let model = models(7).pop().unwrap();
        let scheme = Scheme::new(&model, 0.01);
        let mut g = ReplicaGroup::new(&model, None, 3, 11, 8).unwrap();
        g.step = 1 << 32 | 9;
        g.words_columns();
        let columns = g.words.clone();
        g.words.iter_mut().for_each(|w| *w = [0; LANES]);
        #[cfg(target_arch = "x86_64")]
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe {
            x86::words_sse2(&mut g)
        };
        assert_eq!(g.words, columns);
        g.draw();
        let xi = g.xi.clone();
        let mut h = g.clone();
        g.set_isa(Isa::Portable);
        g.step_with(&scheme, &xi);
        let (speeds, gaps, lead) = (&mut h.speeds, &mut h.gaps, &mut h.lead);
        let (k, m) = (Coefs::<f64>::of(&scheme), &mut [0.0; LANES]);
        with_terms!(scheme.kinds(), kernel::<f64>(&k, speeds, gaps, lead, m, &xi));
        assert_eq!((g.speeds, g.gaps, g.lead), (h.speeds, h.gaps, h.lead));
    }

    /// Long runs in one call agree with step-by-step calls, and the instruction sets agree.
    #[test]
    fn instruction_sets_and_batching_agree() {
        let model = models(20).pop().unwrap();
        let scheme = Scheme::new(&model, 0.001);
        let runs: Vec<ReplicaGroup> = isas()
            .into_iter()
            .flat_map(|isa| {
                let mut a = ReplicaGroup::new(&model, Some(1.5), 7, 0, 8).unwrap();
                a.set_isa(isa);
                let mut b = a.clone();
                a.advance(&scheme, 5000);
                for _ in 0..50 {
                    b.advance(&scheme, 100);
                }
                [a, b]
            })
            .collect();
        for r in &runs[1..] {
            assert_eq!(r.speeds, runs[0].speeds);
            assert_eq!(r.gaps, runs[0].gaps);
            assert_eq!(r.lead, runs[0].lead);
        }
    }
}
