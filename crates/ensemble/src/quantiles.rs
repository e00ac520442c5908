//! Quantiles over the replicas: a deterministic streaming summary with a guaranteed rank error.
//!
//! [`QuantileSketch`] is the summary of Greenwald and Khanna ("Space-efficient online
//! computation of quantile summaries", SIGMOD 2001), fed one block of replicas at a time:
//!
//! - A block pushes its values, unsorted, into its own sketch ([`QuantileSketch::push`]): a
//!   block's sketch is exact (it holds every value).
//! - The run folds the blocks in replica order ([`QuantileSketch::merge`]): the block's values
//!   are sorted and inserted into the summary in one merge pass, then the summary is compressed.
//!   The summary is a pure function of the sequence of blocks, so it is bit-identical for any
//!   thread count, shard split and resume (shards keep their blocks' exact sketches in
//!   `partial.bin`, a checkpoint keeps the summary itself).
//!
//! The summary is a sorted list of tuples (vᵢ, gᵢ, Δᵢ): vᵢ is one of the values, and with
//! rminᵢ = g₁ + … + gᵢ and rmaxᵢ = rminᵢ + Δᵢ the rank of vᵢ among the n values (ties broken in
//! insertion order) lies in [rminᵢ, rmaxᵢ]. The invariant gᵢ + Δᵢ ≤ ⌊2εn⌋ (ε = [`RANK_ERROR`])
//! holds after every insertion and compression, and the first and last tuples are the exact
//! minimum and maximum (Δ = 0). Then for every target rank r ∈ [1, n] some tuple has
//! r − εn ≤ rminᵢ and rmaxᵢ ≤ r + εn (GK, Proposition 1; the proof is at [`QuantileSketch::quantile`]),
//! so **the value returned for φ is one of the replicas' values whose rank differs from ⌈φn⌉
//! by at most εn = 0.5 % of the count** — a deterministic guarantee, not a probabilistic one.
//! Below n = 1/ε = 200 values ⌊2εn⌋ ≤ 1 forbids every merge and the quantiles are exact
//! order statistics.
//!
//! Memory: the tuples the compression keeps, O((1/ε) log(εn)) in GK's analysis, in practice
//! a few hundred (measured in the tests and stated in the README); it does not grow with the
//! number of replicas beyond that logarithm.

/// ε, the rank error of every quantile, as a fraction of the count of values.
pub const RANK_ERROR: f64 = 0.005;

/// The quantiles of `timeseries.parquet`: `q05, q25, q50, q75, q95`.
pub const QUANTILES: [(&str, f64); 5] =
    [("q05", 0.05), ("q25", 0.25), ("q50", 0.5), ("q75", 0.75), ("q95", 0.95)];

/// One tuple (v, g, Δ) of the summary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tuple {
    /// v, one of the values.
    value: f64,
    /// g = rmin(v) − rmin(previous tuple).
    g: u32,
    /// Δ = rmax(v) − rmin(v).
    delta: u32,
}

impl Tuple {
    /// The tuple (v, g, Δ) (the codec reads them back; the summary makes its own).
    pub(crate) fn new(value: f64, g: u32, delta: u32) -> Tuple {
        Tuple { value, g, delta }
    }

    /// v, one of the values.
    pub fn value(&self) -> f64 {
        self.value
    }

    /// g = rmin(v) − rmin(previous tuple).
    pub fn g(&self) -> u32 {
        self.g
    }

    /// Δ = rmax(v) − rmin(v).
    pub fn delta(&self) -> u32 {
        self.delta
    }
}

/// A quantile summary of the finite values pushed or merged (see the module documentation).
///
/// The fields are private: the summary's invariant (the tuples sorted, their g summing to the
/// count, g + Δ ≤ ⌊2εn⌋, the extremes exact) is kept by [`push`](Self::push) and
/// [`merge`](Self::merge) only.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct QuantileSketch {
    /// n, the number of values in `tuples`.
    count: u64,
    /// The summary, sorted by value.
    tuples: Vec<Tuple>,
    /// Values pushed and not yet in the summary, in push order (a block's own values).
    pending: Vec<f64>,
}

impl QuantileSketch {
    /// The sketch of its parts as [`tuples`](Self::tuples) and [`pending`](Self::pending) gave
    /// them (the codec's reader); `None` when the tuples' g do not sum to `count`.
    pub(crate) fn from_parts(count: u64, tuples: Vec<Tuple>, pending: Vec<f64>) -> Option<Self> {
        (tuples.iter().map(|t| u64::from(t.g)).sum::<u64>() == count).then_some(QuantileSketch {
            count,
            tuples,
            pending,
        })
    }

    /// n, the number of values in the summary (not counting the pending ones).
    pub fn summarised(&self) -> u64 {
        self.count
    }

    /// The summary's tuples, sorted by value.
    pub fn tuples(&self) -> &[Tuple] {
        &self.tuples
    }

    /// The values pushed and not yet in the summary, in push order.
    pub fn pending(&self) -> &[f64] {
        &self.pending
    }

    /// Reserves room for `additional` more pushed values (a block knows its replica count).
    pub fn reserve(&mut self, additional: usize) {
        self.pending.reserve_exact(additional);
    }

    /// Adds `x` if it is finite (kept exactly until the sketch is merged into another).
    #[inline]
    pub fn push(&mut self, x: f64) {
        if x.is_finite() {
            self.pending.push(x);
        }
    }

    /// The number of finite values pushed or merged.
    pub fn len(&self) -> u64 {
        self.count + self.pending.len() as u64
    }

    /// True when no value has been added.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// True when the sketch holds its values exactly (every g = 1 and Δ = 0).
    pub fn is_exact(&self) -> bool {
        self.tuples.iter().all(|t| t.g == 1 && t.delta == 0)
    }

    /// Sorts the pending values (a block does this at its end, on its own thread, so that the
    /// ordered fold only merges).
    pub fn seal(&mut self) {
        sort_total(&mut self.pending);
    }

    /// Folds in `other`, the values that come after this one's in replica order (a block's).
    ///
    /// # Panics
    /// When `other` is not exact: a summary folds in exact blocks only (that is what makes the
    /// result independent of how the blocks were split into shards).
    pub fn merge(&mut self, other: &QuantileSketch) {
        assert!(other.is_exact(), "a quantile summary folds in exact blocks only");
        self.flush();
        if other.tuples.is_empty() && other.pending.is_sorted_by(|a, b| a.total_cmp(b).is_le()) {
            self.insert_sorted(&other.pending);
        } else {
            let mut batch: Vec<f64> =
                other.tuples.iter().map(|t| t.value).chain(other.pending.iter().copied()).collect();
            sort_total(&mut batch);
            self.insert_sorted(&batch);
        }
    }

    /// Moves the pending values into the summary.
    fn flush(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        let mut batch = std::mem::take(&mut self.pending);
        sort_total(&mut batch);
        self.insert_sorted(&batch);
    }

    /// Inserts `batch` (sorted by `total_cmp`) and compresses, in one pass from the right.
    ///
    /// Insertion: a new value x between the old tuples p and s (x < s; ties go after the old
    /// tuple) gets g = 1 and Δ = g_s + Δ_s − 1: its rank is at least rmin(p) plus the new
    /// values up to it (what the list sums to), and at most rmax(s) − 1 plus the same, so
    /// Δ ≤ rmax(s) − 1 − rmin(p) = g_s + Δ_s − 1, and g + Δ = g_s + Δ_s keeps the invariant.
    /// Before the first old tuple or after the last (the exact extremes) nothing old is on that
    /// side: Δ = 0.
    ///
    /// Compression (with n the new count): tuple i merges into its right neighbour (g_{i+1} +=
    /// g_i, v_i dropped) whenever g_i + g_{i+1} + Δ_{i+1} ≤ ⌊2εn⌋, from right to left; the
    /// first and the last tuple (the exact extremes) are kept. The neighbour's ranks do not
    /// change, and its g + Δ stays within the invariant by the condition. The tests check this
    /// pass against the two passes written out (`reference_insert` there) and against the
    /// pass as it was first written (with a new list per merge, `allocating_insert` there).
    ///
    /// In place: `tuples` grows to the old and new count (plus one slot), and the pass writes
    /// the kept tuples from its end leftwards. When the p-th tuple of the merged order is
    /// taken, i + j = total − p elements are left to read (i old, j new) and at most p − 1
    /// tuples were kept before it, so every write is at an index ≥ total + 1 − p > i + j ≥ i:
    /// never over an old tuple still to be read, nor over the successor old[i] whose g + Δ a
    /// new value's Δ reads. The leftmost kept tuple `right` is written at `w` on every step
    /// (branch-free: when the next tuple merges into it, the next write replaces it); a
    /// sentinel of g = Δ = u32::MAX stands right of the first tuple so that it is kept; the
    /// last tuple, if it merged, is taken out again (its g subtracted) and kept. The kept
    /// tuples then move to the front.
    fn insert_sorted(&mut self, batch: &[f64]) {
        if batch.is_empty() {
            return;
        }
        self.count += batch.len() as u64;
        let cap = self.capacity();
        // The sentinel's g + Δ exceeds every ⌊2εn⌋ of fewer than 2^33 / (2ε) values.
        debug_assert!(cap < 1 << 33);
        let olds = self.tuples.len();
        let total = olds + batch.len();
        let t = &mut self.tuples;
        let sentinel = Tuple { value: f64::NAN, g: u32::MAX, delta: u32::MAX };
        t.resize(total + 1, sentinel);
        let (mut right, mut merged, mut w) = (sentinel, false, total);
        macro_rules! take {
            ($x:expr) => {{
                let x: Tuple = $x;
                merged = u64::from(x.g) + u64::from(right.g) + u64::from(right.delta) <= cap;
                t[w] = right;
                w -= usize::from(!merged);
                let joined = Tuple { g: right.g.wrapping_add(x.g), ..right };
                right = if merged { joined } else { x };
            }};
        }
        // The merged order from the right: each new value after the old tuples above it.
        let mut i = olds;
        for &x in batch.iter().rev() {
            let key = total_key(x);
            while i > 0 && key < total_key(t[i - 1].value) {
                i -= 1;
                take!(t[i]);
            }
            let delta = if i == 0 || i == olds { 0 } else { t[i].g + t[i].delta - 1 };
            take!(Tuple { value: x, g: 1, delta });
        }
        while i > 0 {
            i -= 1;
            take!(t[i]);
        }
        if merged {
            // The last of the merged order, the exact minimum, is always kept: the old first
            // tuple unless the new minimum is below it (t[0] is still unwritten: w > 0).
            let last = if olds > 0 && total_key(batch[0]) >= total_key(t[0].value) {
                t[0]
            } else {
                Tuple { value: batch[0], g: 1, delta: 0 }
            };
            right.g -= last.g;
            t[w] = right;
            w -= 1;
            right = last;
        }
        t[w] = right;
        t.copy_within(w..total, 0);
        t.truncate(total - w);
    }

    /// ⌊2εn⌋, the largest g + Δ the invariant allows.
    fn capacity(&self) -> u64 {
        (2.0 * RANK_ERROR * self.count as f64).floor() as u64
    }

    /// The φ-quantile (0 ≤ φ ≤ 1): a value whose rank is within εn of r = max(1, ⌈φn⌉); NaN
    /// when empty.
    ///
    /// It returns vᵢ of the tuple that minimises max(r − rminᵢ, rmaxᵢ − r) (the first on ties).
    /// That maximum is at most ⌊2εn⌋/2 ≤ εn: with e = ⌊2εn⌋, let i be the first tuple with
    /// rmaxᵢ > r + e/2. If there is none, the last tuple (rmin = rmax = n ≥ r) has
    /// n − r ≤ e/2. Otherwise i > 0 (rmax₁ = 1 ≤ r), rmax_{i−1} ≤ r + e/2, and
    /// rmin_{i−1} = rminᵢ − gᵢ = rmaxᵢ − Δᵢ − gᵢ ≥ rmaxᵢ − e > r − e/2.
    pub fn quantile(&self, phi: f64) -> f64 {
        let mut s = self.clone();
        s.flush();
        if s.count == 0 {
            return f64::NAN;
        }
        let n = s.count;
        let r = ((phi * n as f64).ceil() as u64).clamp(1, n);
        let mut rmin = 0u64;
        let mut best = (u64::MAX, f64::NAN);
        for t in &s.tuples {
            rmin += u64::from(t.g);
            let rmax = rmin + u64::from(t.delta);
            let dev = r.saturating_sub(rmin).max(rmax.saturating_sub(r));
            if dev < best.0 {
                best = (dev, t.value);
            }
        }
        best.1
    }

    /// The values of [`QUANTILES`], in order.
    pub fn quantiles(&self) -> [f64; 5] {
        let mut s = self.clone();
        s.flush();
        QUANTILES.map(|(_, phi)| s.quantile(phi))
    }
}

/// The key of `x` in the order of [`f64::total_cmp`] (the same transform of the bits).
#[inline(always)]
fn total_key(x: f64) -> i64 {
    let bits = x.to_bits() as i64;
    bits ^ ((((bits >> 63) as u64) >> 1) as i64)
}

/// Sorts by [`f64::total_cmp`]: the keys of [`total_key`] sorted as integers (unstable, which
/// gives the sequence of a stable sort: values equal under `total_cmp` have the same bits),
/// on the stack for a block's values.
fn sort_total(xs: &mut [f64]) {
    const STACK: usize = 64;
    let mut stack = [0i64; STACK];
    let mut heap = Vec::new();
    let keys = if xs.len() <= STACK {
        &mut stack[..xs.len()]
    } else {
        heap.resize(xs.len(), 0i64);
        &mut heap[..]
    };
    for (k, &x) in keys.iter_mut().zip(xs.iter()) {
        *k = total_key(x);
    }
    keys.sort_unstable();
    // The transform of the bits is its own inverse (it keeps the sign bit).
    for (x, &k) in xs.iter_mut().zip(keys.iter()) {
        *x = f64::from_bits(total_key(f64::from_bits(k as u64)) as u64);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use phcf_core::ReplicaStream;

    /// The two passes written out: insert every new value after the old tuples below it or
    /// equal to it, then compress from right to left.
    fn reference_insert(s: &mut QuantileSketch, batch: &[f64]) {
        let mut out = Vec::new();
        let mut new = batch.iter().copied().peekable();
        for (i, &t) in s.tuples.iter().enumerate() {
            let delta = if i == 0 { 0 } else { t.g + t.delta - 1 };
            while let Some(x) = new.next_if(|x| x.total_cmp(&t.value).is_lt()) {
                out.push(Tuple { value: x, g: 1, delta });
            }
            out.push(t);
        }
        out.extend(new.map(|x| Tuple { value: x, g: 1, delta: 0 }));
        s.count += batch.len() as u64;
        let cap = s.capacity();
        let mut kept = vec![out[out.len() - 1]];
        if out.len() > 1 {
            for &t in out[1..out.len() - 1].iter().rev() {
                let right = kept.last_mut().unwrap();
                if u64::from(t.g) + u64::from(right.g) + u64::from(right.delta) <= cap {
                    right.g += t.g;
                } else {
                    kept.push(t);
                }
            }
            kept.push(out[0]);
        }
        kept.reverse();
        s.tuples = kept;
    }

    /// The one pass as it was first written (commit b5d1a73): a new list per merge, filled
    /// from the right, then reversed into a second one.
    fn allocating_insert(s: &mut QuantileSketch, batch: &[f64]) {
        if batch.is_empty() {
            return;
        }
        let old = &s.tuples;
        s.count += batch.len() as u64;
        let cap = s.capacity();
        let total = old.len() + batch.len();
        let mut kept: Vec<Tuple> = Vec::with_capacity(total);
        let (mut i, mut j) = (old.len(), batch.len());
        for produced in 1..=total {
            let take_new = j > 0 && (i == 0 || !batch[j - 1].total_cmp(&old[i - 1].value).is_lt());
            let t = if take_new {
                j -= 1;
                let delta = if i == 0 || i == old.len() { 0 } else { old[i].g + old[i].delta - 1 };
                Tuple { value: batch[j], g: 1, delta }
            } else {
                i -= 1;
                old[i]
            };
            let extreme = produced == 1 || produced == total;
            match kept.last_mut() {
                Some(right)
                    if !extreme
                        && u64::from(t.g) + u64::from(right.g) + u64::from(right.delta) <= cap =>
                {
                    right.g += t.g;
                }
                _ => kept.push(t),
            }
        }
        s.tuples = kept.iter().rev().copied().collect();
    }

    /// The in-place pass and the sort give, after every merge, the summary of the first
    /// implementation bit for bit: Gaussian values, heavy ties, ±0.0 mixed in (equal under
    /// `==`, not under `total_cmp`), batches of 1 to 150 values (so the count steps across
    /// n = 200, where compression starts, at many offsets), and sorted and reversed runs.
    #[test]
    fn the_in_place_fold_equals_the_first_implementation() {
        let xs = normals(60_000, 9);
        let sizes = normals(2_000, 10);
        for case in 0..6 {
            let values: Vec<f64> = match case {
                0 => xs[..20_000].to_vec(),
                1 => xs[..20_000].iter().map(|x| (x * 2.0).round()).collect(),
                2 => xs[..20_000]
                    .iter()
                    .map(|&x| match ((x * 1e6).abs() as u64) % 4 {
                        0 => 0.0,
                        1 => -0.0,
                        _ => (x * 4.0).round() / 4.0,
                    })
                    .collect(),
                3 => {
                    let mut v = xs[20_000..40_000].to_vec();
                    v.sort_by(f64::total_cmp);
                    v
                }
                4 => {
                    let mut v = xs[20_000..40_000].to_vec();
                    v.sort_by(|a, b| b.total_cmp(a));
                    v
                }
                _ => xs[40_000..].iter().map(|x| if *x > 1.0 { 7.0 } else { *x }).collect(),
            };
            for restart in 0..3 {
                let (mut fast, mut first) = (QuantileSketch::default(), QuantileSketch::default());
                let mut rest = &values[restart * 97..];
                let mut k = 0;
                while !rest.is_empty() {
                    // Batch sizes 1..=150 from the normals, so the counts step across 200
                    // at many offsets; every 7th batch a full block of 64.
                    let size =
                        if k % 7 == 0 { 64 } else { 1 + ((sizes[k].abs() * 60.0) as usize) % 150 };
                    let (chunk, tail) = rest.split_at(size.min(rest.len()));
                    rest = tail;
                    k += 1;
                    let mut block = QuantileSketch::default();
                    chunk.iter().for_each(|&x| block.push(x));
                    fast.merge(&block);
                    let mut batch = chunk.to_vec();
                    batch.sort_by(f64::total_cmp);
                    allocating_insert(&mut first, &batch);
                    assert_eq!(fast.count, first.count, "case {case}");
                    let bits = |s: &QuantileSketch| -> Vec<(u64, u32, u32)> {
                        s.tuples.iter().map(|t| (t.value.to_bits(), t.g, t.delta)).collect()
                    };
                    assert_eq!(bits(&fast), bits(&first), "case {case}, n = {}", fast.count);
                }
                assert!(first.count > 200 && !first.is_exact(), "case {case}: compressed");
            }
        }
    }

    #[test]
    fn sorting_by_the_total_order_keys_is_total_cmp() {
        let mut xs = normals(5_000, 11);
        xs.extend([0.0, -0.0, 0.0, -0.0, f64::INFINITY, f64::NEG_INFINITY, 1e-310, -1e-310]);
        xs.extend(normals(500, 12).iter().map(|x| x.round()));
        let mut want = xs.clone();
        want.sort_by(f64::total_cmp);
        sort_total(&mut xs);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&xs), bits(&want));
    }

    #[test]
    fn the_one_pass_fold_equals_the_two_passes_written_out() {
        let ties: Vec<f64> = normals(30_000, 7).iter().map(|x| (x * 3.0).round()).collect();
        for values in [normals(30_000, 8), ties] {
            let (mut fast, mut slow) = (QuantileSketch::default(), QuantileSketch::default());
            for chunk in values.chunks(64) {
                let mut block = QuantileSketch::default();
                chunk.iter().for_each(|&x| block.push(x));
                fast.merge(&block);
                block.seal();
                reference_insert(&mut slow, &block.pending);
                assert_eq!(fast, slow);
            }
        }
    }

    /// Folds `values` in blocks of 64, as the runner does.
    fn folded(values: &[f64]) -> QuantileSketch {
        let mut acc = QuantileSketch::default();
        for chunk in values.chunks(64) {
            let mut block = QuantileSketch::default();
            chunk.iter().for_each(|&x| block.push(x));
            acc.merge(&block);
        }
        acc
    }

    /// The rank condition of the guarantee: the ranks v can hold, [#{x < v} + 1, #{x ≤ v}],
    /// meet [r − εn, r + εn] with r = max(1, ⌈φn⌉); and v is one of the values.
    fn check(values: &[f64], s: &QuantileSketch, phi: f64) {
        let n = values.len() as f64;
        let v = s.quantile(phi);
        let r = (phi * n).ceil().max(1.0);
        let below = values.iter().filter(|&&x| x < v).count() as f64;
        let upto = values.iter().filter(|&&x| x <= v).count() as f64;
        let slack = RANK_ERROR * n;
        assert!(values.contains(&v), "phi {phi}: {v} is not a value");
        assert!(below + 1.0 <= r + slack && upto >= r - slack, "phi {phi}, n {n}: rank of {v}");
    }

    fn normals(n: usize, seed: u64) -> Vec<f64> {
        let mut xs = vec![0.0; n];
        ReplicaStream::new(seed, 0).fill_step(&mut xs);
        xs
    }

    #[test]
    fn every_quantile_is_within_the_rank_error() {
        let phis: Vec<f64> = (0..=1000).map(|i| f64::from(i) / 1000.0).collect();
        // Gaussian, skewed (squares), sorted, reversed, and heavily tied data.
        let g = normals(100_000, 1);
        let sq: Vec<f64> = normals(30_000, 2).iter().map(|x| x * x).collect();
        let mut up = normals(20_000, 3);
        up.sort_by(f64::total_cmp);
        let down: Vec<f64> = up.iter().rev().copied().collect();
        let ties: Vec<f64> = normals(20_000, 4).iter().map(|x| (x * 2.0).round()).collect();
        for values in [&g, &sq, &up, &down, &ties] {
            let s = folded(values);
            assert_eq!(s.len(), values.len() as u64);
            let cap = s.capacity();
            assert!(s.tuples.iter().all(|t| u64::from(t.g) + u64::from(t.delta) <= cap));
            assert!(s.tuples.len() < values.len() / 10, "{} tuples", s.tuples.len());
            for &phi in &phis {
                check(values, &s, phi);
            }
        }
    }

    #[test]
    fn small_counts_are_exact_order_statistics() {
        let xs = normals(199, 5);
        let s = folded(&xs);
        assert!(s.is_exact());
        let mut sorted = xs.clone();
        sorted.sort_by(f64::total_cmp);
        for (name, phi) in QUANTILES {
            let r = ((phi * 199.0_f64).ceil() as usize).max(1);
            assert_eq!(s.quantile(phi), sorted[r - 1], "{name}");
        }
        assert_eq!((s.quantile(0.0), s.quantile(1.0)), (sorted[0], sorted[198]));
    }

    #[test]
    fn empty_non_finite_and_constant_values() {
        let mut s = QuantileSketch::default();
        s.push(f64::NAN);
        s.push(f64::INFINITY);
        assert!(s.is_empty() && s.quantiles().iter().all(|q| q.is_nan()));
        let s = folded(&[2.5; 1000]);
        assert_eq!(s.quantiles(), [2.5; 5]);
    }

    #[test]
    fn the_summary_stays_small_as_the_count_grows() {
        // Printed for the README ("memory"): tuples kept after n values.
        for n in [1_000, 10_000, 100_000, 1_000_000] {
            let s = folded(&normals(n, 6));
            println!("n = {n}: {} tuples", s.tuples.len());
            // GK's bound for its banded compression, (11/(2ε)) log2(2εn), as a yardstick.
            let bound = 11.0 / (2.0 * RANK_ERROR) * (2.0 * RANK_ERROR * n as f64).log2();
            assert!((s.tuples.len() as f64) < bound, "n = {n}: {} tuples", s.tuples.len());
        }
    }
}
