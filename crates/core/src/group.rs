//! Several replicas advanced together by Euler–Maruyama, one per SIMD lane: the multi-replica
//! kernel. The normals of the lanes come from `rng/lanes.rs`.

use std::marker::PhantomData;

use crate::collision::CollisionWatch;
use crate::error::ParamError;
use crate::euler_maruyama::{Coefs, EulerMaruyama};
use crate::isa::Isa;
use crate::params::Model;
use crate::per_vehicle::{PerVehicle, Run};
use crate::rng::lanes::{LaneDraw, LaneNormals};
use crate::rows::{LANES, Lanes, Rows, lane_group_accessors, lane_start};
use crate::simd::Real;
use crate::state::State;
use crate::terms::{Interaction, Steering, with_potential, with_steering, with_terms};

/// Up to [`LANES`] replicas with consecutive indices, stored as structure of arrays across
/// replicas (`speeds[n][lane]`), advanced together by the seed's scheme.
///
/// Each step draws the normals of every lane at once (Philox and the ziggurat's common case
/// across lanes, the rare lanes where a draw needs more words redone in scalar code), and then
/// runs the kernel of [`EulerMaruyama`] across lanes. The normals are those of
/// [`crate::ReplicaStream`] for the same (seed, replica, step), and the kernel performs the
/// same IEEE-754 operations in the same order as [`EulerMaruyama::step`], so **every lane is
/// bit-identical to the replica run alone**, whatever the [`Isa`].
///
/// ```
/// use phcf_core::{Control, Model, ReplicaGroup, ReplicaStream, EulerMaruyama, State};
///
/// let model = Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0)?)?;
/// let scheme = EulerMaruyama::new(&model, 0.001);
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
    /// The lanes' streams, and the instruction set of the group (theirs).
    normals: LaneNormals,
    step: u64,
    gaps: Rows<f64>,
    speeds: Rows<f64>,
    lead: Lanes,
    /// The smallest new gap of every lane at the last step.
    min_gap: Lanes,
    /// The collision watch of every lane, updated at every step.
    watch: [CollisionWatch; LANES],
}

impl ReplicaGroup {
    lane_group_accessors!();

    /// Replicas `first .. first + lanes` of `seed` (1 ≤ `lanes` ≤ [`LANES`]) at the uniform
    /// start of [`State::uniform`] with `initial_speed`, at step 0, computed with
    /// [`Isa::current`].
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
    /// `collision_gap` at every step ([`CollisionWatch`]), computed with [`Isa::current`].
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
        let (normals, watch) = lane_start(model, start, collision_gap, seed, first, lanes);
        ReplicaGroup {
            normals,
            step: 0,
            gaps: start.gaps.iter().map(|&g| [g; LANES]).collect(),
            speeds: start.speeds.iter().map(|&p| [p; LANES]).collect(),
            lead: [start.lead; LANES],
            min_gap: [f64::INFINITY; LANES],
            watch,
        }
    }

    /// The watches take the step just done (its smallest gaps in `min_gap`).
    #[inline(always)]
    fn watch_step(&mut self) {
        let lanes = self.normals.lanes();
        for (w, &m) in self.watch[..lanes].iter_mut().zip(&self.min_gap) {
            if w.is_news(m) {
                w.observe(self.step, m);
            }
        }
    }

    /// The replica of lane `lane`.
    pub fn replica(&self, lane: usize) -> u32 {
        assert!(lane < self.lanes(), "lane {lane} of a group of {}", self.lanes());
        self.normals.replica(lane)
    }

    /// The instruction set the group is computed with.
    pub fn isa(&self) -> Isa {
        self.normals.isa()
    }

    /// Advances every lane by `steps` steps of `scheme` (the scheme of the group's model).
    pub fn advance(&mut self, scheme: &EulerMaruyama, steps: u64) {
        #[cfg(target_arch = "x86_64")]
        use x86::{mixed_avx2, mixed_avx512, mixed_sse2, steps_avx2, steps_avx512, steps_sse2};
        let kinds = scheme.kinds();
        if scheme.fleet().is_some() {
            // SAFETY (every arm): as below.
            match self.isa() {
                #[cfg(target_arch = "x86_64")]
                Isa::Avx512 => unsafe {
                    with_potential!(kinds.0, mixed_avx512(self, scheme, steps))
                },
                #[cfg(target_arch = "x86_64")]
                Isa::Avx2 => unsafe { with_potential!(kinds.0, mixed_avx2(self, scheme, steps)) },
                #[cfg(target_arch = "x86_64")]
                Isa::Portable => unsafe {
                    with_potential!(kinds.0, mixed_sse2(self, scheme, steps))
                },
                #[cfg(not(target_arch = "x86_64"))]
                _ => unsafe { with_potential!(kinds.0, steps_mixed::<f64>(self, scheme, steps)) },
            }
            return;
        }
        // SAFETY (every arm): the group's instruction set is supported on this machine (the
        // invariant of `LaneNormals::isa`), and `Isa::Avx512` guarantees AVX-512F, `Isa::Avx2`
        // AVX2; SSE2 is part of the x86-64 baseline.
        match self.isa() {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { with_terms!(kinds, steps_avx512(self, scheme, steps)) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { with_terms!(kinds, steps_avx2(self, scheme, steps)) },
            #[cfg(target_arch = "x86_64")]
            Isa::Portable => unsafe { with_terms!(kinds, steps_sse2(self, scheme, steps)) },
            #[cfg(not(target_arch = "x86_64"))]
            _ => unsafe { with_terms!(kinds, steps::<f64>(self, scheme, steps)) },
        }
    }

    /// The standard normals of every lane at step `step` (`[vehicle][lane]`): those of
    /// [`crate::ReplicaStream`] for the lane's replica. The state and the position of the
    /// group do not change.
    pub fn normals(&mut self, step: u64) -> &[[f64; LANES]] {
        self.normals.normals(step)
    }

    /// Whether the AVX-512F draw goes through a window of rows (the default on rings of 8192
    /// vehicles and more: `WINDOW_FROM` in rng/lanes.rs) or through the whole ring's rows: the
    /// same values either way; for the benchmarks that compare the two
    /// (`examples/kernel_parts.rs`).
    #[doc(hidden)]
    pub fn set_windowed(&mut self, windowed: bool) {
        #[cfg(target_arch = "x86_64")]
        self.normals.set_window(windowed.then_some(crate::rng::lanes::WINDOW));
        #[cfg(not(target_arch = "x86_64"))]
        let _ = windowed;
    }

    /// [`Self::normals`] into `out` (`[vehicle][lane]`), without the copy where the draw can
    /// write there directly (a long ring's windowed AVX-512F draw).
    ///
    /// # Panics
    /// If `out` does not have one row per vehicle.
    pub fn normals_into(&mut self, step: u64, out: &mut [[f64; LANES]]) {
        self.normals.normals_into(step, out);
    }

    /// Advances the state of every lane by one step of `scheme` with the normals `xi`
    /// (`[vehicle][lane]`) instead of the group's own, as [`EulerMaruyama::step`] does for one
    /// replica, and returns the smallest new gap of every lane; the streams and the collision
    /// watches do not move.
    ///
    /// # Panics
    /// If `xi` does not have one row per vehicle.
    pub fn step_with(&mut self, scheme: &EulerMaruyama, xi: &[[f64; LANES]]) -> [f64; LANES] {
        assert_eq!(xi.len(), self.speeds.len(), "one row of normals per vehicle");
        let isa = self.isa();
        let ReplicaGroup { speeds, gaps, lead, min_gap, .. } = self;
        let rows = (&mut speeds[..], &mut gaps[..], lead, min_gap);
        // SAFETY (every arm): as in `advance`.
        match isa {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { x86::kernel_avx512(scheme, rows, xi) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { x86::kernel_avx2(scheme, rows, xi) },
            #[cfg(target_arch = "x86_64")]
            Isa::Portable => kernel_of::<x86::F64x2>(scheme, rows, xi),
            #[cfg(not(target_arch = "x86_64"))]
            _ => kernel_of::<f64>(scheme, rows, xi),
        }
        self.min_gap
    }
}

/// `steps` steps of the group: each draws the normals of every lane with the instruction set of
/// `V` ([`LaneDraw`]) and runs the [`kernel`] on vectors `V`; then the collision watches.
/// Compiled once per instruction set, through the thin `#[target_feature]` wrappers of `x86`.
///
/// # Safety
/// This machine runs the instruction set of `V`.
#[inline(always)]
unsafe fn steps<V: LaneDraw, I: Interaction, C: Steering>(
    g: &mut ReplicaGroup,
    scheme: &EulerMaruyama,
    steps: u64,
) {
    // SAFETY: the caller's contract.
    unsafe { steps_of::<V, _>(g, scheme, steps, Plain::<I, C>(PhantomData)) }
}

/// [`steps`] for a mixed fleet: the [`kernel_mixed`] of the scheme's per-vehicle coefficients.
///
/// # Safety
/// This machine runs the instruction set of `V`.
#[inline(always)]
unsafe fn steps_mixed<V: LaneDraw, I: Interaction>(
    g: &mut ReplicaGroup,
    scheme: &EulerMaruyama,
    steps: u64,
) {
    let fleet = scheme.fleet().expect("a mixed scheme");
    // SAFETY: the caller's contract.
    unsafe { steps_of::<V, _>(g, scheme, steps, Mixed::<I>(fleet, PhantomData)) }
}

/// One step's kernel on vectors `V` (a method, always inlined into the instruction set's
/// wrapper: a closure would be compiled without its target features).
trait StepKernel<V> {
    fn step(&self, k: &Coefs<V>, rows: StateRows, xi: &[Lanes]);
}

/// The [`kernel`] of the terms I and C.
struct Plain<I, C>(PhantomData<(I, C)>);

impl<V: Real, I: Interaction, C: Steering> StepKernel<V> for Plain<I, C> {
    #[inline(always)]
    fn step(&self, k: &Coefs<V>, (speeds, gaps, lead, min_gap): StateRows, xi: &[Lanes]) {
        kernel::<V, I, C>(k, speeds, gaps, lead, min_gap, xi)
    }
}

/// The [`kernel_mixed`] of a fleet under the interaction I.
struct Mixed<'a, I>(&'a PerVehicle, PhantomData<I>);

impl<V: Real, I: Interaction> StepKernel<V> for Mixed<'_, I> {
    #[inline(always)]
    fn step(&self, k: &Coefs<V>, (speeds, gaps, lead, min_gap): StateRows, xi: &[Lanes]) {
        kernel_mixed::<V, I>(k, self.0, speeds, gaps, lead, min_gap, xi)
    }
}

/// The step loop of [`steps`] and [`steps_mixed`] around the kernel `kern` on vectors `V`.
///
/// # Safety
/// This machine runs the instruction set of `V`.
#[inline(always)]
unsafe fn steps_of<V: LaneDraw, K: StepKernel<V>>(
    g: &mut ReplicaGroup,
    scheme: &EulerMaruyama,
    steps: u64,
    kern: K,
) {
    let k = Coefs::<V>::of(scheme);
    for _ in 0..steps {
        // SAFETY: the caller's contract.
        unsafe { V::draw(&mut g.normals, g.step) };
        let xi = g.normals.xi();
        kern.step(&k, (&mut g.speeds, &mut g.gaps, &mut g.lead, &mut g.min_gap), xi);
        g.step += 1;
        g.watch_step();
    }
}

/// The rows of a group's state that a step changes: speeds, gaps, lead, smallest new gaps.
type StateRows<'a> = (&'a mut [Lanes], &'a mut [Lanes], &'a mut Lanes, &'a mut Lanes);

/// The [`kernel`] alone on vectors `V`, the model class of `scheme` chosen once.
#[inline(always)]
fn kernel_of<V: Real>(
    scheme: &EulerMaruyama,
    (speeds, gaps, lead, min_gap): StateRows,
    xi: &[Lanes],
) {
    let k = Coefs::<V>::of(scheme);
    match scheme.fleet() {
        Some(f) => with_potential!(
            scheme.kinds().0,
            kernel_mixed::<V>(&k, f, speeds, gaps, lead, min_gap, xi)
        ),
        None => with_terms!(scheme.kinds(), kernel::<V>(&k, speeds, gaps, lead, min_gap, xi)),
    }
}

/// One step of the scheme across lanes, `V::WIDTH` lanes at a time, from the normals `xi`:
/// the two passes of `step_ring` in the scheme (the speeds from the old state, then the gaps
/// from the new speeds) fused into one sweep of the ring, with the same operations lane by
/// lane, for the terms I and C of the model class; the smallest new gap of every lane into
/// `min_gap`.
///
/// The sweep computes the new speed of vehicle i and then the new gap i − 1, whose inputs
/// (the old gap i − 1, the new speeds i − 1 and i) are all known by then: each value is the
/// one [`gap_pass`] computes after the speed pass, the gaps enter the four running minima in
/// the same order (gap j into minimum j mod 4), and a long ring's rows are read once a step
/// instead of twice (its state does not fit in the caches).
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
    debug_assert!(n >= 2, "a ring of {n} vehicles");
    let (gaps, xi) = (&mut gaps[..n], &xi[..n]);
    for h in (0..LANES).step_by(V::WIDTH) {
        let ld = |row: &Lanes| V::load(&row[h..]);
        let st = |row: &mut Lanes, v: V| v.store(&mut row[h..]);
        let p_first = ld(&speeds[0]);
        let g_last = ld(&gaps[n - 1]);
        let f_last = I::force(k, g_last);
        // Vehicle 0: its new speed, no gap yet.
        let g0 = ld(&gaps[0]);
        let f0 = I::force(k, g0);
        let new_first = k.speed::<I, C>(
            (g0, g_last),
            (f0, f_last),
            ld(&speeds[n - 1]),
            p_first,
            ld(&speeds[1]),
            ld(&xi[0]),
        );
        st(&mut speeds[0], new_first);
        // The old speed, gap and force of vehicle i − 1, and its new speed.
        let (mut p_prev, mut g_prev, mut f_prev, mut q_prev) = (p_first, g0, f0, new_first);
        let mut m = [k.infinity; 4];
        // Vehicle i's new speed, then gap i − 1 into the running minimum `$m` (a macro, not a
        // closure: a closure would not be compiled for the caller's instruction set).
        macro_rules! vehicle {
            ($i:expr, $m:expr) => {{
                let i = $i;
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
                let gap = k.gap(g_prev, q_prev, new);
                st(&mut gaps[i - 1], gap);
                $m = $m.min(gap);
                (p_prev, g_prev, f_prev, q_prev) = (p, g, f, new);
            }};
        }
        let mut i = 1;
        while i + 4 < n {
            vehicle!(i, m[0]);
            vehicle!(i + 1, m[1]);
            vehicle!(i + 2, m[2]);
            vehicle!(i + 3, m[3]);
            i += 4;
        }
        for i in i..n - 1 {
            vehicle!(i, m[(i - 1) % 4]);
        }
        // Vehicle N (its leader is vehicle 1), then the gaps N − 1 and N.
        let p = ld(&speeds[n - 1]);
        let new_last =
            k.speed::<I, C>((g_last, g_prev), (f_last, f_prev), p_prev, p, p_first, ld(&xi[n - 1]));
        st(&mut speeds[n - 1], new_last);
        let gap = k.gap(g_prev, q_prev, new_last);
        st(&mut gaps[n - 2], gap);
        m[(n - 2) % 4] = m[(n - 2) % 4].min(gap);
        let gap = k.gap(g_last, new_last, new_first);
        st(&mut gaps[n - 1], gap);
        m[(n - 1) % 4] = m[(n - 1) % 4].min(gap);
        Coefs::min4(m).store(&mut min_gap[h..]);
        (ld(lead) + k.dt * new_first).store(&mut lead[h..]);
    }
}

/// The second pass of a step at lanes `h..h + V::WIDTH`: the new gaps from the new speeds,
/// their smallest into `min_gap` and the lead's displacement; `last` is the old gap N and
/// the new speed of vehicle N.
#[inline(always)]
fn gap_pass<V: Real>(
    k: &Coefs<V>,
    h: usize,
    speeds: &[Lanes],
    gaps: &mut [Lanes],
    lead: &mut Lanes,
    min_gap: &mut Lanes,
    (g_last, new_last): (V, V),
) {
    let n = speeds.len();
    let ld = |row: &Lanes| V::load(&row[h..]);
    let st = |row: &mut Lanes, v: V| v.store(&mut row[h..]);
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

/// [`kernel`] for a mixed fleet: the speeds run by run of `fleet` (each run's steering C
/// chosen once, each vehicle's coefficients loaded from its row and broadcast across the
/// lanes: [`PerVehicle`]), then the [`gap_pass`]; the same operations lane by lane as
/// `EulerMaruyama::step` of the fleet.
#[inline(always)]
fn kernel_mixed<V: Real, I: Interaction>(
    k: &Coefs<V>,
    fleet: &PerVehicle,
    speeds: &mut [Lanes],
    gaps: &mut [Lanes],
    lead: &mut Lanes,
    min_gap: &mut Lanes,
    xi: &[Lanes],
) {
    let n = speeds.len();
    assert_eq!(fleet.len(), n, "a fleet of N = {n} vehicles");
    let (gaps, xi) = (&mut gaps[..n], &xi[..n]);
    for h in (0..LANES).step_by(V::WIDTH) {
        let p_first = V::load(&speeds[0][h..]);
        let g_last = V::load(&gaps[n - 1][h..]);
        let mut carry = (V::load(&speeds[n - 1][h..]), g_last, I::force(k, g_last));
        for run in fleet.runs() {
            let rows = (&mut speeds[..], &gaps[..], xi);
            with_steering!(run.kind, speed_run::<V, I>(fleet, run, h, rows, &mut carry, p_first));
        }
        let new_last = V::load(&speeds[n - 1][h..]);
        gap_pass(k, h, speeds, gaps, lead, min_gap, (g_last, new_last));
    }
}

/// The new speeds of the vehicles of `run` (one control kind C) at lanes `h..h + V::WIDTH`,
/// from the old state, as `speed_run_scalar` of the scheme: `carry` is (p, Δq, U'(Δq)) of the
/// vehicle behind the run's first and becomes its last's; vehicle N reads `p_first`.
#[inline(always)]
fn speed_run<V: Real, I: Interaction, C: Steering>(
    fleet: &PerVehicle,
    run: &Run,
    h: usize,
    (speeds, gaps, xi): (&mut [Lanes], &[Lanes], &[Lanes]),
    carry: &mut (V, V, V),
    p_first: V,
) {
    let n = speeds.len();
    let ld = |row: &Lanes| V::load(&row[h..]);
    let (mut p_prev, mut g_prev, mut f_prev) = *carry;
    for i in run.start..run.end.min(n - 1) {
        let k = fleet.coefs::<V>(i);
        let (p, g) = (ld(&speeds[i]), ld(&gaps[i]));
        let f = I::force(&k, g);
        let next = ld(&speeds[i + 1]);
        let new = k.speed::<I, C>((g, g_prev), (f, f_prev), p_prev, p, next, ld(&xi[i]));
        new.store(&mut speeds[i][h..]);
        (p_prev, g_prev, f_prev) = (p, g, f);
    }
    if run.end == n {
        let k = fleet.coefs::<V>(n - 1);
        let (p, g) = (ld(&speeds[n - 1]), ld(&gaps[n - 1]));
        let f = I::force(&k, g);
        let new = k.speed::<I, C>((g, g_prev), (f, f_prev), p_prev, p, p_first, ld(&xi[n - 1]));
        new.store(&mut speeds[n - 1][h..]);
        (p_prev, g_prev, f_prev) = (p, g, f);
    }
    *carry = (p_prev, g_prev, f_prev);
}

/// The step loop and the kernel compiled for each x86-64 instruction set: thin
/// `#[target_feature]` wrappers of [`steps`] and [`kernel_of`] (vectors of 2, 4 and 8 doubles).
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{
        EulerMaruyama, Interaction, Lanes, ReplicaGroup, StateRows, Steering, kernel_of, steps,
        steps_mixed,
    };
    pub(super) use crate::simd::x86::{F64x2, F64x4, F64x8};

    /// [`steps`] with SSE2 (the x86-64 baseline).
    #[target_feature(enable = "sse2")]
    pub(super) fn steps_sse2<I: Interaction, C: Steering>(
        g: &mut ReplicaGroup,
        scheme: &EulerMaruyama,
        n: u64,
    ) {
        // SAFETY: this function is compiled for SSE2, so this machine runs it.
        unsafe { steps::<F64x2, I, C>(g, scheme, n) }
    }

    /// [`steps`] with AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) fn steps_avx2<I: Interaction, C: Steering>(
        g: &mut ReplicaGroup,
        scheme: &EulerMaruyama,
        n: u64,
    ) {
        // SAFETY: this function is compiled for AVX2, so this machine runs it.
        unsafe { steps::<F64x4, I, C>(g, scheme, n) }
    }

    /// [`steps`] with AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) fn steps_avx512<I: Interaction, C: Steering>(
        g: &mut ReplicaGroup,
        scheme: &EulerMaruyama,
        n: u64,
    ) {
        // SAFETY: this function is compiled for AVX-512F, so this machine runs it.
        unsafe { steps::<F64x8, I, C>(g, scheme, n) }
    }

    /// [`steps_mixed`] with SSE2.
    #[target_feature(enable = "sse2")]
    pub(super) fn mixed_sse2<I: Interaction>(g: &mut ReplicaGroup, scheme: &EulerMaruyama, n: u64) {
        // SAFETY: this function is compiled for SSE2, so this machine runs it.
        unsafe { steps_mixed::<F64x2, I>(g, scheme, n) }
    }

    /// [`steps_mixed`] with AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) fn mixed_avx2<I: Interaction>(g: &mut ReplicaGroup, scheme: &EulerMaruyama, n: u64) {
        // SAFETY: this function is compiled for AVX2, so this machine runs it.
        unsafe { steps_mixed::<F64x4, I>(g, scheme, n) }
    }

    /// [`steps_mixed`] with AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) fn mixed_avx512<I: Interaction>(
        g: &mut ReplicaGroup,
        scheme: &EulerMaruyama,
        n: u64,
    ) {
        // SAFETY: this function is compiled for AVX-512F, so this machine runs it.
        unsafe { steps_mixed::<F64x8, I>(g, scheme, n) }
    }

    /// [`kernel_of`] with AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) fn kernel_avx2(scheme: &EulerMaruyama, rows: StateRows, xi: &[Lanes]) {
        kernel_of::<F64x4>(scheme, rows, xi)
    }

    /// [`kernel_of`] with AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) fn kernel_avx512(scheme: &EulerMaruyama, rows: StateRows, xi: &[Lanes]) {
        kernel_of::<F64x8>(scheme, rows, xi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Control;
    use crate::rng::ReplicaStream;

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
        let tanh = SpeedFunction::tanh(1.2, 1.0, 0.5, 0.4, 3.0).unwrap();
        let cosine = SpeedFunction::cosine(3.0, 3.0, 12.0).unwrap();
        let controls = [
            Control::None,
            Control::open_loop(0.3, 1.7).unwrap(),
            Control::feedback(1.0, bando).unwrap(),
            Control::feedback(1.0, saturated).unwrap(),
            Control::feedback(1.0, tanh).unwrap(),
            Control::feedback(1.0, cosine).unwrap(),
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

    /// Every lane equals its replica run alone (ReplicaStream + EulerMaruyama::step) bit for bit, at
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
                    let scheme = EulerMaruyama::new(&model, 0.01);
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

    /// `normals(step)` is the lanes' streams at that step; `step_with` is `EulerMaruyama::step`.
    #[test]
    fn normals_and_step_with_are_the_stream_and_the_scheme() {
        let model = models(20).pop().unwrap();
        let scheme = EulerMaruyama::new(&model, 0.001);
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

    /// The portable kernel of targets other than x86-64 agrees with the vector ones.
    #[test]
    fn portable_kernel_agrees() {
        let model = models(7).pop().unwrap();
        let scheme = EulerMaruyama::new(&model, 0.01);
        let mut g = ReplicaGroup::new(&model, None, 3, 11, 8).unwrap();
        let xi = g.normals(1 << 32 | 9).to_vec();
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
        let scheme = EulerMaruyama::new(&model, 0.001);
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
