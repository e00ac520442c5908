//! BAOAB for [`LANES`] replicas at once, structure of arrays across replicas.

use crate::baoab::Baoab;
use crate::collision::CollisionWatch;
use crate::error::ParamError;
use crate::isa::Isa;
use crate::params::Model;
use crate::rng::lanes::LaneNormals;
use crate::rows::{LANES, Lanes, lane_group_accessors, lane_start};
use crate::state::State;

/// Up to [`LANES`] replicas with consecutive indices advanced together by [`Baoab`]
/// (`speeds[n][lane]`, one SIMD lane per replica).
///
/// The normals of every lane are drawn as [`crate::ReplicaGroup::normals`] draws them (those of
/// [`crate::ReplicaStream`] for the lane's replica), and the kernel is the one of
/// [`Baoab::step`] with the lanes as the inner index: the same IEEE-754 operations in the same
/// order, so **every lane is bit-identical to the replica run alone**, whatever the [`Isa`].
///
/// ```
/// use phcf_core::{Baoab, BaoabGroup, Control, Model, ReplicaStream, State};
///
/// let model = Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0)?)?;
/// let baoab = Baoab::new(&model, 0.05);
/// let mut group = BaoabGroup::new(&model, &baoab, None, 42, 100, 8)?; // replicas 100..108
/// group.advance(&baoab, 200);
///
/// let (mut alone, mut scratch) = (State::uniform(&model, None)?, baoab.scratch());
/// let mut stream = ReplicaStream::new(42, 103);
/// let mut xi = vec![0.0; 20];
/// for _ in 0..200 {
///     stream.fill_step(&mut xi);
///     baoab.step(&mut alone, &xi, &mut scratch);
/// }
/// assert_eq!(group.state(3), alone);
/// # Ok::<(), phcf_core::ParamError>(())
/// ```
#[derive(Debug, Clone)]
pub struct BaoabGroup {
    /// The lanes' streams, and the instruction set of the group (theirs).
    normals: LaneNormals,
    step: u64,
    gaps: Vec<Lanes>,
    speeds: Vec<Lanes>,
    lead: Lanes,
    /// F(Δq) of the current gaps.
    force: Vec<Lanes>,
    pad: Vec<Lanes>,
    xi_pad: Vec<Lanes>,
    /// The collision watch of each lane, fed the smallest gap after every step.
    watch: [CollisionWatch; LANES],
}

impl BaoabGroup {
    lane_group_accessors!();

    /// Replicas `first .. first + lanes` of `seed` (1 ≤ `lanes` ≤ [`LANES`]) at the uniform
    /// start of [`State::uniform`] with `initial_speed`, at step 0, for the scheme `baoab` of
    /// `model`, computed with [`Isa::current`].
    ///
    /// # Errors
    /// If `initial_speed` is not finite.
    ///
    /// # Panics
    /// As [`crate::ReplicaGroup::new`].
    pub fn new(
        model: &Model,
        baoab: &Baoab,
        initial_speed: Option<f64>,
        seed: u64,
        first: u32,
        lanes: usize,
    ) -> Result<Self, ParamError> {
        let start = State::uniform(model, initial_speed)?;
        let c = model.default_collision_gap();
        Ok(Self::from_state(model, baoab, &start, c, seed, first, lanes))
    }

    /// Replicas `first .. first + lanes` of `seed` from the state `start` (e.g.
    /// [`State::perturbed`]) at step 0, watched for collisions below `collision_gap` at every
    /// step ([`CollisionWatch`], as [`crate::ReplicaGroup::from_state`]).
    ///
    /// # Panics
    /// As [`crate::ReplicaGroup::from_state`].
    pub fn from_state(
        model: &Model,
        baoab: &Baoab,
        start: &State,
        collision_gap: f64,
        seed: u64,
        first: u32,
        lanes: usize,
    ) -> Self {
        let (normals, watch) = lane_start(model, start, collision_gap, seed, first, lanes);
        let n = model.vehicles();
        let gaps: Vec<Lanes> = start.gaps.iter().map(|&g| [g; LANES]).collect();
        let mut force = vec![[0.0; LANES]; n];
        baoab.forces(&gaps, &mut force);
        let pad = vec![[0.0; LANES]; n + 2 * baoab.band()];
        BaoabGroup {
            normals,
            step: 0,
            gaps,
            speeds: start.speeds.iter().map(|&p| [p; LANES]).collect(),
            lead: [start.lead; LANES],
            force,
            xi_pad: pad.clone(),
            pad,
            watch,
        }
    }

    /// Advances every lane by `steps` steps of `baoab` (the scheme the group was made for).
    pub fn advance(&mut self, baoab: &Baoab, steps: u64) {
        assert_eq!(self.pad.len(), self.gaps.len() + 2 * baoab.band(), "the group's scheme");
        match self.normals.isa() {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the group's instruction set is supported on this machine (the invariant
            // of `LaneNormals::isa`), and `Isa::Avx512` guarantees AVX-512F and AVX2.
            Isa::Avx512 => unsafe { self.advance_avx512(baoab, steps) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above; `Isa::Avx2` guarantees AVX2.
            Isa::Avx2 => unsafe { self.advance_avx2(baoab, steps) },
            _ => self.advance_portable(baoab, steps),
        }
    }

    #[inline(always)]
    fn advance_portable(&mut self, baoab: &Baoab, steps: u64) {
        for _ in 0..steps {
            let xi = self.normals.normals(self.step);
            let pads = (&mut self.pad[..], &mut self.xi_pad[..]);
            let (g, p, lead, f) =
                (&mut self.gaps, &mut self.speeds, &mut self.lead, &mut self.force);
            baoab.step_lanes(g, p, lead, xi, f, pads);
            self.step += 1;
            let lanes = self.normals.lanes();
            for (lane, w) in self.watch[..lanes].iter_mut().enumerate() {
                let m = self.gaps.iter().fold(f64::INFINITY, |m, g| m.min(g[lane]));
                if w.is_news(m) {
                    w.observe(self.step, m);
                }
            }
        }
    }

    /// [`Self::advance_portable`] compiled for AVX2 (no FMA: the same roundings).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn advance_avx2(&mut self, baoab: &Baoab, steps: u64) {
        self.advance_portable(baoab, steps);
    }

    /// [`Self::advance_portable`] compiled for AVX-512F (no FMA: the same roundings); its
    /// normals come from the AVX-512F words and draw of the lanes (`rng/lanes.rs`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2")]
    fn advance_avx512(&mut self, baoab: &Baoab, steps: u64) {
        self.advance_portable(baoab, steps);
    }
}
