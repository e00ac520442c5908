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
//! The steps of an advance are drawn in order into a ring of [`slots`] buffers by
//! [`PRODUCERS`] tasks on the run's pool, each claiming the next step not yet claimed (at most
//! one ring ahead of the kernel). The kernel runs on the calling thread through the steps in
//! order; when the next step is not drawn yet it claims and draws the next unclaimed step
//! itself (the next step straight into the kernel, as `advance` does), and waits only when
//! every step up to the end or the ring is being drawn. On one
//! thread the producers start after the kernel is done (and find nothing to claim), so the
//! kernel draws every step itself; on more threads the draws (about three quarters of a step's
//! cost) spread over them with no barrier between steps.

use phcf_core::{CollisionWatch, EulerMaruyama, LANES, ReplicaGroup};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, TryLockError};

/// The tasks that draw normals ahead of the kernel during an advance (beside the kernel's own
/// thread, which draws too when it would wait): two keep up with the kernel.
pub(crate) const PRODUCERS: usize = 2;

/// The steps of normals held at a time on a ring of `vehicles` vehicles (64 bytes per vehicle
/// and step): 4 to 16, at most about 8 MB.
pub(crate) fn slots(vehicles: usize) -> usize {
    (131_072 / vehicles.max(1)).clamp(4, 16)
}

/// The normals of one step (`[vehicle][lane]`).
struct Slot {
    /// The step they are of (`u64::MAX`: none yet).
    step: u64,
    rows: Vec<[f64; LANES]>,
}

/// A [`ReplicaGroup`] whose steps draw the normals ahead on the run's pool.
pub(crate) struct PipedGroup<'a> {
    /// The state of the lanes, advanced by [`ReplicaGroup::step_with`].
    group: ReplicaGroup,
    /// A copy of the group at step 0 that only draws normals (its state is never used).
    template: ReplicaGroup,
    /// The kernel's own such copy, for the steps it draws itself.
    own: ReplicaGroup,
    /// More such copies: one per draw in flight, taken and put back.
    streams: Mutex<Vec<ReplicaGroup>>,
    scheme: &'a EulerMaruyama,
    /// The collision watch of every lane, as `advance` keeps it.
    watch: Vec<CollisionWatch>,
    /// The steps done.
    step: u64,
    /// The ring of drawn steps: step k in slot k mod its length.
    slots: Vec<Mutex<Slot>>,
}

impl<'a> PipedGroup<'a> {
    /// The group `group` (at step 0) advanced with `scheme`.
    pub(crate) fn new(group: ReplicaGroup, scheme: &'a EulerMaruyama) -> Self {
        assert_eq!(group.steps_done(), 0, "a piped group starts at step 0");
        let n = group.state(0).vehicles();
        let watch = (0..group.lanes()).map(|l| *group.watch(l)).collect();
        let slot = || Mutex::new(Slot { step: u64::MAX, rows: vec![[0.0; LANES]; n] });
        PipedGroup {
            template: group.clone(),
            own: group.clone(),
            streams: Mutex::new(Vec::new()),
            group,
            scheme,
            watch,
            step: 0,
            slots: (0..slots(n)).map(|_| slot()).collect(),
        }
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
        let PipedGroup { group, own, template, streams, scheme, watch, step, slots } = self;
        // Shared by the kernel and the producers.
        let (template, streams, slots) = (&*template, &*streams, &*slots);
        let (begin, end) = (*step, *step + steps);
        let ring = slots.len() as u64;
        // The next step nobody has claimed, and the steps the kernel is done with.
        let (claimed, done) = (AtomicU64::new(begin), AtomicU64::new(begin));
        // Claims the next step to draw: None when all are claimed, or when the next one would
        // overwrite a step the kernel has not used yet.
        let claim = || {
            let mut c = claimed.load(Ordering::Acquire);
            loop {
                if c >= end || c >= done.load(Ordering::Acquire) + ring {
                    return None;
                }
                match claimed.compare_exchange_weak(c, c + 1, Ordering::AcqRel, Ordering::Acquire) {
                    Ok(_) => return Some(c),
                    Err(now) => c = now,
                }
            }
        };
        let draw = |k: u64| {
            let pool = || streams.lock().unwrap_or_else(|e| e.into_inner());
            // Every copy draws the same normals (they depend on the step only).
            let mut g = pool().pop().unwrap_or_else(|| template.clone());
            // Drawn into the slot while it is locked (no copy): the kernel, waiting for step
            // k, finds the slot locked and draws other steps meanwhile instead of blocking.
            let mut slot = slots[(k % ring) as usize].lock().unwrap_or_else(|e| e.into_inner());
            g.normals_into(k, &mut slot.rows);
            slot.step = k;
            drop(slot);
            pool().push(g);
        };
        rayon::scope(|scope| {
            for _ in 0..PRODUCERS {
                scope.spawn(|_| {
                    while claimed.load(Ordering::Acquire) < end {
                        match claim() {
                            Some(k) => draw(k),
                            // The ring is full: the kernel is behind.
                            None => std::thread::yield_now(),
                        }
                    }
                });
            }
            for k in begin..end {
                let min_gap = loop {
                    // Locked: a producer is drawing step k into it (no other step can be
                    // claimed for this slot before step k is done).
                    if let Some(slot) = try_lock(&slots[(k % ring) as usize])
                        && slot.step == k
                    {
                        break group.step_with(scheme, &slot.rows);
                    }
                    // Not drawn yet: draw the next unclaimed step (k itself: straight into the
                    // kernel), else wait for the producer that draws k.
                    match claim() {
                        Some(c) if c == k => break group.step_with(scheme, own.normals(k)),
                        Some(c) => draw(c),
                        None => std::thread::yield_now(),
                    }
                };
                for (w, &m) in watch.iter_mut().zip(&min_gap) {
                    w.observe(k + 1, m);
                }
                done.store(k + 1, Ordering::Release);
            }
        });
        *step = end;
    }
}

/// The slot's lock if it is free (a poisoned lock's data is still the slot's).
fn try_lock(slot: &Mutex<Slot>) -> Option<std::sync::MutexGuard<'_, Slot>> {
    match slot.try_lock() {
        Ok(s) => Some(s),
        Err(TryLockError::Poisoned(e)) => Some(e.into_inner()),
        Err(TryLockError::WouldBlock) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use phcf_core::State;

    /// The piped group is the group: the same states and watches after advances of every
    /// length around the chunk (shorter, equal, longer, cut in the middle), on 1 and 3 threads.
    #[test]
    fn a_piped_group_advances_as_the_group_does() {
        let model = crate::fixtures::fig3_ring(37);
        let scheme = EulerMaruyama::new(&model, 0.01);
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
