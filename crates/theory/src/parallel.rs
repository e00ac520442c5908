//! The Fourier modes on the threads of the caller's rayon pool, with the bits of one thread.
//!
//! The modes j = 1, …, ⌊N/2⌋ are independent: every per-mode sequence of floating-point
//! operations (a one-step map, an eigenvalue, a Lyapunov solve, the moment recursion of one mode
//! from record to record) is a pure function of the mode, so it gives the same bits on any
//! thread. What combines modes (the sums over modes of [`crate::Moments`], the maximum of the
//! growth rates, E p̄ and Var p̄) still runs on one thread in mode order, as before. So every
//! value is bit-identical for any thread count; only the wall time changes.
//!
//! The threads are those of the rayon pool the caller runs in (`pool.install(..)`): outside any
//! pool, or below [`PARALLEL_MODES`] modes, everything runs on the calling thread (rayon's global
//! pool is never started from here).

use crate::modes::ModeMatrix;
use rayon::prelude::*;

/// The fewest modes worth spreading over the threads (N ≥ 256): below it the rings are small and
/// one thread is faster.
pub(crate) const PARALLEL_MODES: usize = 128;

/// Modes per parallel task of the moment recursions (64 modes: 4 KB of covariances, 8 KB of
/// maps).
pub(crate) const CHUNK: usize = 64;

/// Whether work over `modes` modes runs on the threads of the current pool: more than one
/// thread, the caller inside a rayon pool, and at least [`PARALLEL_MODES`] modes.
pub(crate) fn parallel(modes: usize) -> bool {
    modes >= PARALLEL_MODES
        && rayon::current_thread_index().is_some()
        && rayon::current_num_threads() > 1
}

/// The records per window of a windowed recursion on a ring of N vehicles: the snapshots of a
/// window (and its expanded moments) take at most about 32 MB, W · N · 64 bytes ≤ 2²⁵.
pub(crate) fn window(n: usize) -> usize {
    ((1 << 19) / n.max(1)).max(1)
}

/// `(0..count).map(f).collect()`, on the threads of the current pool when `parallel(count)`
/// (the same elements in the same order either way).
pub(crate) fn map_modes<T: Send>(count: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    if parallel(count) {
        (0..count).into_par_iter().map(f).collect()
    } else {
        (0..count).map(f).collect()
    }
}

/// The covariances of the modes 1..=N/2 at the W record times of a window, kept chunk by chunk
/// ([`CHUNK`] modes each), record by record within a chunk.
pub(crate) struct Snapshots {
    data: Vec<ModeMatrix>,
    records: usize,
}

impl Snapshots {
    /// Advances every mode's state through the `records` records of a window, chunks of
    /// [`CHUNK`] modes in parallel on the current pool, each chunk on one thread in record order:
    /// `advance(j, states, k, out)` moves the states of the chunk's modes j + 1, j + 2, … to the
    /// window's record k and writes their covariances there into `out`. (A chunk steps its
    /// modes together, mode after mode within each step as on one thread, so that the CPU
    /// overlaps the modes' independent operations.)
    pub(crate) fn advance<S: Send>(
        states: &mut [S],
        records: usize,
        advance: impl Fn(usize, &mut [S], usize, &mut [ModeMatrix]) + Sync,
    ) -> Self {
        let mut data = vec![ModeMatrix::zeros(); records * states.len()];
        data.par_chunks_mut(CHUNK * records)
            .zip(states.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (snaps, chunk))| {
                for (k, out) in snaps.chunks_mut(chunk.len()).enumerate() {
                    advance(c * CHUNK, chunk, k, out);
                }
            });
        Snapshots { data, records }
    }

    /// The covariances of the modes 1..=N/2 at the window's record k, in mode order.
    pub(crate) fn at(&self, k: usize) -> Vec<ModeMatrix> {
        let mut cov = Vec::with_capacity(self.data.len() / self.records);
        for s in self.data.chunks(CHUNK * self.records) {
            let len = s.len() / self.records;
            cov.extend_from_slice(&s[k * len..(k + 1) * len]);
        }
        cov
    }
}

#[cfg(test)]
#[path = "parallel_tests.rs"]
mod tests;
