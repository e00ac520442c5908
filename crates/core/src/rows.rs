//! Structure of arrays across the lanes of a group: row `n` holds quantity n of every lane.

use crate::state::State;

/// The replicas of a [`crate::ReplicaGroup`] (its SIMD width: two AVX2 vectors of f64, or one
/// AVX-512 vector).
pub const LANES: usize = 8;
// The AVX2 code holds the lanes in two vectors of 4, the AVX-512 code in one of 8, and `passed`
// (rng/lanes.rs) keeps a bit per lane in a u8.
const _: () = assert!(LANES == 8);

/// One value per lane.
pub(crate) type Lanes = [f64; LANES];

/// Rows of [`LANES`] values, each row on a cache line of its own (64-byte aligned), so that
/// no vector load or store of a row splits across two lines; read as a slice of rows.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Rows<T>(Vec<Row<T>>);

/// One row of [`Rows`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Row<T>([T; LANES]);

impl<T: Copy> Rows<T> {
    /// `n` rows of `row`.
    pub(crate) fn new(row: [T; LANES], n: usize) -> Self {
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

/// The streams and the collision watches (one per lane, having seen `start` at step 0) of a
/// new group of replicas `first .. first + lanes` of `seed`: how every group starts.
///
/// # Panics
/// If `lanes` is not in 1..=[`LANES`], the replica indices pass 2³² − 1, or `start` does not
/// have the model's N vehicles.
pub(crate) fn lane_start(
    model: &crate::params::Model,
    start: &State,
    collision_gap: f64,
    seed: u64,
    first: u32,
    lanes: usize,
) -> (crate::rng::lanes::LaneNormals, [crate::collision::CollisionWatch; LANES]) {
    let n = model.vehicles();
    let normals = crate::rng::lanes::LaneNormals::new(seed, first, lanes, n);
    assert_eq!(start.vehicles(), n, "a start of N = {n} vehicles");
    let mut watch = crate::collision::CollisionWatch::new(model, collision_gap);
    watch.observe_state(0, start);
    (normals, [watch; LANES])
}

/// The accessors every lane group ([`crate::ReplicaGroup`], [`crate::BaoabGroup`]) hands out,
/// written once: expanded inside the `impl` block of a group whose fields `normals`
/// (its `LaneNormals`), `step`, `gaps`, `speeds`, `lead` and `watch` (one
/// [`crate::CollisionWatch`] per lane) are the lanes' streams, the steps done and its rows.
macro_rules! lane_group_accessors {
    () => {
        /// The number of replicas in the group.
        pub fn lanes(&self) -> usize {
            self.normals.lanes()
        }

        /// The number of steps done.
        pub fn steps_done(&self) -> u64 {
            self.step
        }

        /// The collision watch of lane `lane` (every step so far).
        pub fn watch(&self, lane: usize) -> &$crate::collision::CollisionWatch {
            assert!(lane < self.lanes(), "lane {lane} of a group of {}", self.lanes());
            &self.watch[lane]
        }

        /// Computes the group with `isa` (the values do not change).
        ///
        /// # Panics
        /// If this machine does not support `isa`.
        pub fn set_isa(&mut self, isa: $crate::isa::Isa) {
            self.normals.set_isa(isa);
        }

        /// The state of lane `lane`, into `state` (its buffers are reused).
        pub fn state_into(&self, lane: usize, state: &mut $crate::state::State) {
            assert!(lane < self.lanes(), "lane {lane} of a group of {}", self.lanes());
            $crate::rows::lane_state_into(&self.gaps, &self.speeds, &self.lead, lane, state);
        }

        /// The state of lane `lane`.
        pub fn state(&self, lane: usize) -> $crate::state::State {
            let mut s = $crate::state::State { gaps: Vec::new(), speeds: Vec::new(), lead: 0.0 };
            self.state_into(lane, &mut s);
            s
        }

        /// The group drawing the increments of `noise` ([`crate::Noise`]) at every step from
        /// now on: those of [`crate::ReplicaStream::with_noise`] for each lane's replica.
        pub fn with_noise(mut self, noise: $crate::Noise) -> Self {
            self.normals.set_noise(noise);
            self
        }

        /// The law of the group's increments.
        pub fn noise(&self) -> $crate::Noise {
            self.normals.noise()
        }
    };
}
pub(crate) use lane_group_accessors;
