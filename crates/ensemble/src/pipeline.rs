//! A long ring's single group on several threads: the normals of the coming steps are drawn
//! in parallel while the scheme's kernel advances the state through the current ones.
//!
//! The normals of step k of a lane are a pure function of (seed, replica, k) (the stream
//! contract), so they can be drawn ahead of the state, in any order and on any thread;
//! [`ReplicaGroup::normals`] draws them for every lane of a group exactly as
//! [`ReplicaGroup::advance`] does, and [`ReplicaGroup::step_with`] performs the kernel of
//! `advance` on given normals. A [`PipedGroup`] therefore computes the bits of the group's
//! `advance`, step by step in order, with its collision watches updated at every step as
//! `advance` does; only the time changes.
//!
//! Per chunk of [`chunk`] steps one task runs the kernel through the chunk's normals while
//! the normals of the next chunk are drawn step by step, each step a task of the run's pool
//! (work-stealing balances the two: the draws are about three quarters of a step's cost).

use phcf_core::{CollisionWatch, LANES, ReplicaGroup, Scheme};
use rayon::prelude::*;
use std::sync::Mutex;

/// Steps per chunk of the pipeline on a ring of `vehicles` vehicles: the normals of two chunks
/// are held at a time (64 bytes per vehicle and step), at most about 8 MB, and 4 to 16 steps
/// (more steps per chunk balance the threads better: a chunk ends when both its kernel and
/// the next chunk's draws are done).
pub(crate) fn chunk(vehicles: usize) -> usize {
    (65_536 / vehicles.max(1)).clamp(4, 16)
}

/// A [`ReplicaGroup`] whose steps draw the normals ahead on the run's pool.
pub(crate) struct PipedGroup<'a> {
    /// The state of the lanes, advanced by [`ReplicaGroup::step_with`].
    group: ReplicaGroup,
    /// A copy of the group at step 0 that only draws normals (its state is never used).
    template: ReplicaGroup,
    /// More such copies: one per task in flight, taken and put back.
    streams: Mutex<Vec<ReplicaGroup>>,
    scheme: &'a Scheme,
    /// The collision watch of every lane, as `advance` keeps it.
    watch: Vec<CollisionWatch>,
    /// The steps done.
    step: u64,
    /// The normals of the steps `step .. step + chunk` (`[step][vehicle][lane]`), drawn ahead.
    cur: Vec<Vec<[f64; LANES]>>,
    /// The buffers of the next chunk.
    next: Vec<Vec<[f64; LANES]>>,
}

impl<'a> PipedGroup<'a> {
    /// The group `group` (at step 0) advanced with `scheme`.
    pub(crate) fn new(group: ReplicaGroup, scheme: &'a Scheme) -> Self {
        assert_eq!(group.steps_done(), 0, "a piped group starts at step 0");
        let n = group.state(0).vehicles();
        let watch = (0..group.lanes()).map(|l| *group.watch(l)).collect();
        let buffers = || vec![vec![[0.0; LANES]; n]; chunk(n)];
        let mut piped = PipedGroup {
            template: group.clone(),
            streams: Mutex::new(Vec::new()),
            group,
            scheme,
            watch,
            step: 0,
            cur: buffers(),
            next: buffers(),
        };
        draw(&piped.template, &piped.streams, &mut piped.cur, 0);
        piped
    }

    /// The group (its state and lanes).
    pub(crate) fn group(&self) -> &ReplicaGroup {
        &self.group
    }

    /// The collision watch of lane `lane`.
    pub(crate) fn watch(&self, lane: usize) -> &CollisionWatch {
        &self.watch[lane]
    }

    /// Advances every lane by `steps` steps, as [`ReplicaGroup::advance`] does.
    pub(crate) fn advance(&mut self, steps: u64) {
        let end = self.step + steps;
        while self.step < end {
            let k = (end - self.step).min(self.cur.len() as u64) as usize;
            let PipedGroup { group, template, streams, scheme, watch, step, cur, next, .. } = self;
            let first = *step;
            rayon::join(
                || {
                    for xi in &cur[..k] {
                        let min_gap = group.step_with(scheme, xi);
                        *step += 1;
                        for (w, &m) in watch.iter_mut().zip(&min_gap) {
                            w.observe(*step, m);
                        }
                    }
                },
                || draw(template, streams, next, first + k as u64),
            );
            // `next` holds the chunk of steps after the last one done (also when the record
            // cut this chunk short).
            std::mem::swap(&mut self.cur, &mut self.next);
        }
    }
}

/// The normals of steps `first .. first + rows.len()` of the group `template` into `rows`, one
/// task per step, each on a copy of the template taken from `streams` (or a new one).
fn draw(
    template: &ReplicaGroup,
    streams: &Mutex<Vec<ReplicaGroup>>,
    rows: &mut [Vec<[f64; LANES]>],
    first: u64,
) {
    let pool = || streams.lock().unwrap_or_else(|e| e.into_inner());
    rows.par_iter_mut().with_max_len(1).enumerate().for_each(|(i, row)| {
        // Every copy draws the same normals (they depend on the step only).
        let mut g = pool().pop().unwrap_or_else(|| template.clone());
        row.copy_from_slice(g.normals(first + i as u64));
        pool().push(g);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use phcf_core::{Control, Model, State};

    /// The piped group is the group: the same states and watches after advances of every
    /// length around the chunk (shorter, equal, longer, cut in the middle), on 1 and 3 threads.
    #[test]
    fn a_piped_group_advances_as_the_group_does() {
        let control = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
        let model = Model::new(37, 37.0 * 7.05, 0.5, 1.0, 1.0, control).unwrap();
        let scheme = Scheme::new(&model, 0.01);
        let start = State::uniform(&model, None).unwrap();
        // A collision gap the lanes cross at different steps.
        let group = || ReplicaGroup::from_state(&model, &start, 6.6, 7, 40, 6);
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut plain = group();
            let mut piped = PipedGroup::new(group(), &scheme);
            for steps in [3, 8, 13, 1, 16, 30] {
                plain.advance(&scheme, steps);
                pool.install(|| piped.advance(steps));
                for lane in 0..6 {
                    assert_eq!(piped.group().state(lane), plain.state(lane), "lane {lane}");
                    assert_eq!(piped.watch(lane), plain.watch(lane), "lane {lane}");
                }
            }
            assert!((0..6).any(|l| plain.watch(l).first_collision().is_some()));
            assert!((0..6).any(|l| plain.watch(l).first_collision().is_none()));
        }
    }
}
