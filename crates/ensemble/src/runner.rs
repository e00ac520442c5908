//! The replica runner: fixed blocks of consecutive replicas on rayon, folded in replica order.

use crate::classes::{ClassStats, Classes};
use crate::error::EnsembleError;
use crate::estimators::{Estimators, Predictions, ReplicaTrace, WaveSetup};
use crate::moments::Moments;
use crate::pipeline::PipedGroup;
use crate::quantiles::QuantileSketch;
use crate::tape::{Record, Sink, Tape};
use crate::trajectories::{SharedSink, Trajectories, TrajectorySink};
use phcf_core::{
    Baoab, BaoabGroup, CollisionWatch, EulerMaruyama, Fleet, Integrator, Isa, LANES, Model, Noise,
    OBSERVABLES, Observables, ReplicaGroup, ReplicaStream, State, TimeGrid, TransientMethod,
};
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// Replicas per block. Part of the determinism contract: blocks are the unit of the ordered
/// merge, so changing it changes the rounding of the statistics (not the streams).
pub const BLOCK: u64 = 64;

/// The magnitude of an observable past which its replica counts as diverged: the squares of
/// the deviations in the ensemble's moments stay finite below it.
pub const DIVERGED: f64 = 1e150;

/// The number of observables per record time.
pub const NOBS: usize = OBSERVABLES.len();

/// What to run: a model on a time grid from the uniform start (or a perturbed one),
/// `replicas` replicas of `seed`.
///
/// Built by [`Ensemble::new`] (which checks the replica count) and the `with_*` setters; read
/// through the accessors of the same names.
#[derive(Debug, Clone)]
pub struct Ensemble {
    /// The model.
    model: Model,
    /// The time grid.
    grid: TimeGrid,
    /// The initial speed (None: the uniform-flow speed).
    initial_speed: Option<f64>,
    /// The perturbation (mode j, amplitude a) of the uniform start's gaps, as in
    /// [`State::perturbed`] (None: the uniform start of [`State::uniform`]).
    perturbation: Option<(usize, f64)>,
    /// The seed of the counter-based streams.
    seed: u64,
    /// The number of replicas of the whole run (≥ 1).
    replicas: u64,
    /// The gap below which two vehicles have collided (the scenario's
    /// `analysis.collision_gap`), checked at every step ([`CollisionWatch`]).
    collision_gap: f64,
    /// The start of the window of the limit estimates, in model time (< horizon).
    stationary_from: f64,
    /// Keep the trajectories of replicas 0..trajectories.
    trajectories: u64,
    /// Keep every replica's observables at every record time.
    per_replica: bool,
    /// Where the kept trajectories go as they are simulated (None: into [`BlockRows`]).
    trajectory_sink: Option<SharedSink>,
    /// The integrator: the paper's Euler–Maruyama scheme at δt, BAOAB, or the exact sampler
    /// (one exact step per record interval; the model must be linear, see `Integrator::check`).
    integrator: Integrator,
    /// The law of the scheme's increments (`time.noise`; Gaussian under the exact sampler).
    noise: Noise,
    /// How the theory computes the scheme's transient moments (`analysis.transient`).
    transient: TransientMethod,
    /// The classes of a mixed fleet (`[[fleet]]`; None: the homogeneous ring of the model).
    /// A fleet that is not homogeneous runs its own laws (the paper's scheme only); every
    /// fleet has its per-class observables ([`Classes`]).
    fleet: Option<Fleet>,
    /// The classes of the fleet whose observables are kept (None without a fleet).
    classes: Option<Classes>,
}

impl Ensemble {
    /// `replicas` replicas of `seed` of `model` on `grid`, from the uniform start at the
    /// uniform-flow speed, with Euler–Maruyama, collision gap 0, the estimation window from
    /// t = 0, and no trajectories or per-replica rows kept (the `with_*` setters change these).
    ///
    /// # Errors
    /// [`EnsembleError::Invalid`] when `replicas` is 0.
    pub fn new(
        model: Model,
        grid: TimeGrid,
        seed: u64,
        replicas: u64,
    ) -> Result<Self, EnsembleError> {
        if replicas == 0 {
            return Err(EnsembleError::Invalid("an ensemble needs at least one replica".into()));
        }
        Ok(Ensemble {
            model,
            grid,
            initial_speed: None,
            perturbation: None,
            seed,
            replicas,
            collision_gap: 0.0,
            stationary_from: 0.0,
            trajectories: 0,
            per_replica: false,
            trajectory_sink: None,
            integrator: Integrator::EulerMaruyama,
            noise: Noise::Gaussian,
            transient: TransientMethod::Stepwise,
            fleet: None,
            classes: None,
        })
    }

    /// The same ensemble of the fleet `fleet` (of the model's N vehicles; None: the
    /// homogeneous ring of the model).
    #[must_use]
    pub fn with_fleet(self, fleet: Option<Fleet>) -> Self {
        let classes = fleet.as_ref().map(Classes::of);
        Ensemble { fleet, classes, ..self }
    }

    /// The classes whose observables are kept (None without a fleet).
    pub fn classes(&self) -> Option<&Classes> {
        self.classes.as_ref()
    }

    /// The fleet (None: the homogeneous ring of the model).
    pub fn fleet(&self) -> Option<&Fleet> {
        self.fleet.as_ref()
    }

    /// The fleet when its vehicles differ (in control or σ): it then runs its own laws.
    pub fn mixed_fleet(&self) -> Option<&Fleet> {
        self.fleet.as_ref().filter(|f| !f.is_homogeneous())
    }

    /// The same ensemble of `model`.
    #[must_use]
    pub fn with_model(self, model: Model) -> Self {
        Ensemble { model, ..self }
    }

    /// The same ensemble on `grid`.
    #[must_use]
    pub fn with_grid(self, grid: TimeGrid) -> Self {
        Ensemble { grid, ..self }
    }

    /// The same ensemble with the streams of `seed`.
    #[must_use]
    pub fn with_seed(self, seed: u64) -> Self {
        Ensemble { seed, ..self }
    }

    /// The same ensemble from the initial speed `p0` (None: the uniform-flow speed).
    #[must_use]
    pub fn with_initial_speed(self, initial_speed: Option<f64>) -> Self {
        Ensemble { initial_speed, ..self }
    }

    /// The same ensemble from the perturbed start (mode j, amplitude a) of
    /// [`State::perturbed`] (None: the uniform start).
    #[must_use]
    pub fn with_perturbation(self, perturbation: Option<(usize, f64)>) -> Self {
        Ensemble { perturbation, ..self }
    }

    /// The same ensemble with the collision gap `gap` (the scenario's `analysis.collision_gap`).
    #[must_use]
    pub fn with_collision_gap(self, collision_gap: f64) -> Self {
        Ensemble { collision_gap, ..self }
    }

    /// The same ensemble with the estimation window from model time `t`.
    #[must_use]
    pub fn with_stationary_from(self, stationary_from: f64) -> Self {
        Ensemble { stationary_from, ..self }
    }

    /// The same ensemble keeping the trajectories of replicas `0..trajectories` (at most all
    /// of them: the count is capped at the number of replicas).
    #[must_use]
    pub fn with_trajectories(self, trajectories: u64) -> Self {
        Ensemble { trajectories: trajectories.min(self.replicas), ..self }
    }

    /// The same ensemble streaming the kept trajectories to `sink` as the replicas run,
    /// instead of keeping them in each block's [`BlockRows`] (which then only lists them).
    #[must_use]
    pub fn with_trajectory_sink(self, sink: Arc<dyn TrajectorySink>) -> Self {
        Ensemble { trajectory_sink: Some(SharedSink(sink)), ..self }
    }

    /// The same ensemble keeping (or not) every replica's observables at every record time.
    #[must_use]
    pub fn with_per_replica(self, per_replica: bool) -> Self {
        Ensemble { per_replica, ..self }
    }

    /// The same ensemble with `integrator`.
    #[must_use]
    pub fn with_integrator(self, integrator: Integrator) -> Self {
        Ensemble { integrator, ..self }
    }

    /// The same ensemble with the increments of `noise` (the scenario's `time.noise`).
    ///
    /// # Panics
    /// Under the exact sampler with a non-Gaussian noise (the scenario refuses it:
    /// [`Noise::check`]).
    #[must_use]
    pub fn with_noise(self, noise: Noise) -> Self {
        assert!(noise.check(self.integrator).is_ok(), "the exact sampler needs Gaussian draws");
        Ensemble { noise, ..self }
    }

    /// The law of the scheme's increments.
    pub fn noise(&self) -> Noise {
        self.noise
    }

    /// The ensemble with its theory's transient moments computed by `method`
    /// (`analysis.transient`; the simulation does not change).
    #[must_use]
    pub fn with_transient(self, method: TransientMethod) -> Self {
        Ensemble { transient: method, ..self }
    }

    /// How the theory computes the scheme's transient moments.
    pub fn transient(&self) -> TransientMethod {
        self.transient
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The time grid.
    pub fn grid(&self) -> &TimeGrid {
        &self.grid
    }

    /// The initial speed (None: the uniform-flow speed).
    pub fn initial_speed(&self) -> Option<f64> {
        self.initial_speed
    }

    /// The perturbation (mode j, amplitude a) of the start (None: the uniform start).
    pub fn perturbation(&self) -> Option<(usize, f64)> {
        self.perturbation
    }

    /// The seed of the counter-based streams.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The number of replicas of the whole run (≥ 1).
    pub fn replicas(&self) -> u64 {
        self.replicas
    }

    /// The gap below which two vehicles have collided.
    pub fn collision_gap(&self) -> f64 {
        self.collision_gap
    }

    /// The start of the window of the limit estimates, in model time.
    pub fn stationary_from(&self) -> f64 {
        self.stationary_from
    }

    /// The trajectories kept: those of replicas `0..trajectories`.
    pub fn trajectories(&self) -> u64 {
        self.trajectories
    }

    /// True when every replica's observables are kept at every record time.
    pub fn per_replica(&self) -> bool {
        self.per_replica
    }

    /// The integrator.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// The number of blocks of the whole run.
    pub fn blocks(&self) -> u64 {
        self.replicas.div_ceil(BLOCK)
    }

    /// The replicas of block `b`.
    pub fn block_replicas(&self, b: u64) -> Range<u64> {
        b * BLOCK..((b + 1) * BLOCK).min(self.replicas)
    }

    /// The initial state of every replica: [`State::perturbed`] with `perturbation` when it
    /// is set, else [`State::uniform`].
    ///
    /// # Errors
    /// If the initial speed is not finite, or the mode or amplitude are out of range.
    pub fn start(&self) -> Result<State, phcf_core::ParamError> {
        if let Some(f) = self.mixed_fleet() {
            return State::fleet_start(&self.model, f, self.initial_speed, self.perturbation);
        }
        match self.perturbation {
            Some((mode, amplitude)) => {
                State::perturbed(&self.model, self.initial_speed, mode, amplitude)
            }
            None => State::uniform(&self.model, self.initial_speed),
        }
    }

    /// The first record in the estimation window (t ≥ stationary_from).
    pub fn window_start(&self) -> usize {
        (0..self.grid.records())
            .find(|&i| self.grid.record_time(i) >= self.stationary_from)
            .unwrap_or(self.grid.records() - 1)
    }
}

/// One row of `trajectories.parquet`: a vehicle of a kept replica at a record time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryRow {
    /// The replica.
    pub replica: u64,
    /// The record time.
    pub t: f64,
    /// The vehicle, 1..=N as in the seed.
    pub vehicle: u32,
    /// Its position on the ring, q_n mod L in [0, L).
    pub position: f64,
    /// Its speed p_n.
    pub speed: f64,
}

/// One row of `replicas.parquet`: the observables of one replica at one record time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplicaRow {
    /// The replica.
    pub replica: u64,
    /// The record time.
    pub t: f64,
    /// The observables in the order of [`OBSERVABLES`].
    pub values: [f64; NOBS],
}

/// The rows a block hands to the writer, in replica order.
#[derive(Debug, Default)]
pub struct BlockRows {
    /// The trajectories of the kept replicas of the block (streamed to the ensemble's
    /// trajectory sink when it has one).
    pub trajectories: Trajectories,
    /// Per-replica rows (when asked for).
    pub replicas: Vec<ReplicaRow>,
}

/// The statistics of a run so far: the blocks `blocks.start..next` are folded in.
///
/// The fields are closed to other crates: `blocks.start ≤ next ≤ blocks.end`, and the moments
/// and sketches cover every (record, observable) of the ensemble; [`Accumulator::new`],
/// [`Accumulator::merge`] and the codec keep that. Read them through the accessors.
#[derive(Debug, Clone, PartialEq)]
pub struct Accumulator {
    /// The blocks of this run (all of them, or a shard's).
    pub(crate) blocks: Range<u64>,
    /// The next block to fold in.
    pub(crate) next: u64,
    /// Moments per record time and observable, at index `record * NOBS + observable`.
    pub(crate) timeseries: Vec<Moments>,
    /// The accumulators of the estimators.
    pub(crate) estimators: Estimators,
    /// Quantile sketches per record time and observable, indexed like `timeseries`.
    pub(crate) quantiles: Vec<QuantileSketch>,
    /// The statistics of the class observables of a fleet (empty without one).
    pub(crate) classes: ClassStats,
}

impl Accumulator {
    /// An empty accumulator for the given blocks of `ens`.
    pub fn new(ens: &Ensemble, predictions: &Predictions, blocks: Range<u64>) -> Self {
        Accumulator {
            next: blocks.start,
            blocks,
            timeseries: vec![Moments::default(); ens.grid.records() * NOBS],
            estimators: Estimators::new(predictions),
            quantiles: vec![QuantileSketch::default(); ens.grid.records() * NOBS],
            classes: ClassStats::new(ens.classes().map_or(&[], Classes::names), ens.grid.records()),
        }
    }

    /// The statistics of the class observables of a fleet (width 0 without one).
    pub fn classes(&self) -> &ClassStats {
        &self.classes
    }

    /// The blocks of this run (all of them, or a shard's).
    pub fn blocks(&self) -> Range<u64> {
        self.blocks.clone()
    }

    /// The next block to fold in.
    pub fn next(&self) -> u64 {
        self.next
    }

    /// Moments per record time and observable, at index `record * NOBS + observable`.
    pub fn timeseries(&self) -> &[Moments] {
        &self.timeseries
    }

    /// The accumulators of the estimators.
    pub fn estimators(&self) -> &Estimators {
        &self.estimators
    }

    /// Quantile sketches per record time and observable, indexed like
    /// [`timeseries`](Self::timeseries).
    pub fn quantiles(&self) -> &[QuantileSketch] {
        &self.quantiles
    }

    /// True when every block has been folded in.
    pub fn is_complete(&self) -> bool {
        self.next >= self.blocks.end
    }

    /// Folds in the block that comes next in replica order.
    pub fn merge(&mut self, block: &Accumulator) {
        self.merge_all(&[block]);
    }

    /// Folds in `blocks`, the blocks that come next in replica order, in their order: the
    /// same as [`Accumulator::merge`] of each in turn (each statistic folds the blocks one
    /// after the other), but each quantile summary folds all of them while it is in cache.
    pub fn merge_all(&mut self, blocks: &[&Accumulator]) {
        for block in blocks {
            debug_assert_eq!(block.blocks.start, self.next);
            for (a, b) in self.timeseries.iter_mut().zip(&block.timeseries) {
                a.merge(b);
            }
            self.estimators.merge(&block.estimators);
            self.classes.merge_moments(&block.classes);
            self.next = block.blocks.end;
        }
        let classes: Vec<&ClassStats> = blocks.iter().map(|b| &b.classes).collect();
        self.classes.merge_sketches(&classes);
        // Each sketch folds on its own, so the sketches are spread over the current rayon
        // pool: the same bits for any number of threads.
        self.quantiles.par_iter_mut().enumerate().with_min_len(256).for_each(|(k, a)| {
            for block in blocks {
                a.merge(&block.quantiles[k]);
            }
        });
    }

    /// The moments of observable `obs` at record `record`.
    pub fn at(&self, record: usize, obs: usize) -> &Moments {
        &self.timeseries[record * NOBS + obs]
    }

    /// The quantile sketch of observable `obs` at record `record`.
    pub fn quantiles_at(&self, record: usize, obs: usize) -> &QuantileSketch {
        &self.quantiles[record * NOBS + obs]
    }
}

/// Hooks of a run: progress, cancellation and the rows of each block.
pub struct Hooks<'a> {
    /// Called with the number of replicas just finished (from any thread).
    pub progress: &'a (dyn Fn(u64) + Sync),
    /// When set, the run stops after the blocks in flight.
    pub cancel: &'a AtomicBool,
    /// Receives each block's rows, in block order (only when rows are asked for).
    pub rows: &'a mut dyn FnMut(&BlockRows) -> Result<(), String>,
}

/// Runs the blocks of `acc` from `acc.next` on a pool of `threads` threads, folding them into
/// `acc` in replica order, until all are done or `hooks.cancel` is set.
pub fn run(
    ens: &Ensemble,
    predictions: &Predictions,
    threads: usize,
    acc: &mut Accumulator,
    hooks: Hooks<'_>,
) -> Result<(), EnsembleError> {
    struct Rows<'a, 'b>(&'a mut (dyn FnMut(&BlockRows) -> Result<(), String> + 'b));
    impl Observer for Rows<'_, '_> {
        fn block(&mut self, _: &Accumulator, rows: &BlockRows) -> Result<(), String> {
            if rows.trajectories.is_empty() && rows.replicas.is_empty() {
                return Ok(());
            }
            (self.0)(rows)
        }
    }
    run_observed(
        ens,
        predictions,
        threads,
        acc,
        hooks.progress,
        hooks.cancel,
        &mut Rows(hooks.rows),
    )
}

/// What a run tells its caller, in replica order, from the calling thread.
pub trait Observer {
    /// A block is done: its own statistics and rows, before it is folded in.
    fn block(&mut self, block: &Accumulator, rows: &BlockRows) -> Result<(), String> {
        let _ = (block, rows);
        Ok(())
    }
    /// A batch of blocks has been folded into `acc` (a consistent point to checkpoint).
    fn folded(&mut self, acc: &Accumulator) -> Result<(), String> {
        let _ = acc;
        Ok(())
    }
}

/// The rayon pool of a run on `threads` threads (0: rayon's default), as [`run`] builds it: for
/// the work before the run (e.g. [`Predictions::on_threads`]) on the run's threads.
///
/// # Errors
/// [`EnsembleError::ThreadPool`] if the pool cannot start.
pub fn pool(threads: usize) -> Result<rayon::ThreadPool, EnsembleError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| EnsembleError::ThreadPool(e.to_string()))
}

/// [`run`] with an [`Observer`] of every block and of every consistent point.
pub fn run_observed(
    ens: &Ensemble,
    predictions: &Predictions,
    threads: usize,
    acc: &mut Accumulator,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
    observer: &mut dyn Observer,
) -> Result<(), EnsembleError> {
    if ens.replicas > u64::from(u32::MAX) {
        return Err(EnsembleError::Invalid(format!(
            "ensemble.replicas = {}: must be <= 2^32 - 1 (the stream counter)",
            ens.replicas
        )));
    }
    let pool = pool(threads)?;
    // Blocks cost the same, so a window of two per thread keeps the threads busy while the
    // run stays responsive to `cancel` and checkpoints come often.
    let window = 2 * threads.max(1) as u64;
    while !acc.is_complete() && !cancel.load(Ordering::Relaxed) {
        let batch = acc.next..(acc.next + window).min(acc.blocks.end);
        let results: Vec<(Accumulator, BlockRows)> = pool.install(|| {
            batch.into_par_iter().map(|b| simulate_block(ens, predictions, b, progress)).collect()
        });
        for (block, rows) in &results {
            observer.block(block, rows).map_err(EnsembleError::Sink)?;
        }
        let blocks: Vec<&Accumulator> = results.iter().map(|(block, _)| block).collect();
        pool.install(|| acc.merge_all(&blocks));
        observer.folded(acc).map_err(EnsembleError::Sink)?;
    }
    Ok(())
}

/// Simulates block `b`: its replicas in order, pushing into the block's own accumulator.
///
/// The replicas run [`LANES`] at a time in a [`ReplicaGroup`] (the paper's scheme) or a
/// [`BaoabGroup`] (`ens.integrator` = BAOAB), structure of arrays across replicas, SIMD on the best
/// [`Isa`] of the machine, or one by one; every path gives the same bits (see
/// [`ReplicaGroup`]), so the choice only changes the speed. `PHCF_KERNEL` = `scalar`,
/// `portable`, `avx2` or `avx512` forces one, for benchmarks. The exact sampler has its own
/// block.
///
/// On long rings a block uses the threads of the current rayon pool itself: its groups run in
/// parallel, each on a tape replayed in group order, or its single group draws its normals
/// ahead on the other threads (`replicas_of`). Both are chosen by N and the block's replica
/// count only and give the same bits.
pub fn simulate_block(
    ens: &Ensemble,
    predictions: &Predictions,
    b: u64,
    progress: &(dyn Fn(u64) + Sync),
) -> (Accumulator, BlockRows) {
    let mut acc = Accumulator::new(ens, predictions, b..b + 1);
    let mut rows = BlockRows::default();
    let replicas = ens.block_replicas(b);
    // Each sketch receives one value per replica and record: no regrowth while the block runs.
    let values = (replicas.end - replicas.start) as usize;
    acc.quantiles.iter_mut().for_each(|s| s.reserve(values));
    let start = ens.start().expect("the initial state is validated with the scenario");
    let mut bufs = Buffers::new(start, ens.model.vehicles());
    let (m, c, seed, noise) = (&ens.model, ens.collision_gap, ens.seed, ens.noise);
    let out = (&mut acc, &mut rows, &mut bufs);
    // A mixed fleet has its own laws only in the paper's scheme (the scenario refuses others).
    let mixed = ens.mixed_fleet().is_some();
    assert!(
        !mixed || ens.integrator == Integrator::EulerMaruyama,
        "a mixed fleet: the paper's scheme"
    );
    match ens.integrator {
        Integrator::Exact => {
            crate::exact::simulate_block_exact(ens, predictions, b, progress, &mut acc, &mut rows);
            rows.trajectories.seal();
            return (acc, rows);
        }
        Integrator::EulerMaruyama => {
            let scheme = match ens.mixed_fleet() {
                Some(f) => EulerMaruyama::new(m, ens.grid.dt()).with_fleet(f),
                None => EulerMaruyama::new(m, ens.grid.dt()),
            };
            let alone = |state: &mut State, xi: &[f64]| scheme.step(state, xi);
            let group = |isa: Isa, first: u64, lanes: usize, start: &State, piped: bool| {
                let g = ReplicaGroup::from_state(m, start, c, seed, first as u32, lanes);
                let mut g = g.with_noise(noise);
                g.set_isa(isa);
                if piped {
                    EulerGroup::Piped(PipedGroup::new(g, &scheme))
                } else {
                    EulerGroup::Plain(g, &scheme)
                }
            };
            replicas_of(ens, predictions, replicas, progress, out, alone, group);
        }
        Integrator::Baoab => {
            let baoab = Baoab::new(m, ens.grid.dt());
            let mut scratch = baoab.scratch();
            let alone = |state: &mut State, xi: &[f64]| {
                baoab.step(state, xi, &mut scratch);
                state.gaps().iter().fold(f64::INFINITY, |m, &g| m.min(g))
            };
            // BaoabGroup draws its normals inside its steps: no pipeline.
            let group = |isa: Isa, first: u64, lanes: usize, start: &State, _piped: bool| {
                let g = BaoabGroup::from_state(m, &baoab, start, c, seed, first as u32, lanes);
                let mut g = g.with_noise(noise);
                g.set_isa(isa);
                SplitGroup(g, &baoab)
            };
            replicas_of(ens, predictions, replicas, progress, out, alone, group);
        }
    }
    acc.quantiles.iter_mut().for_each(QuantileSketch::seal);
    rows.trajectories.seal();
    (acc, rows)
}

/// The replicas of a block, one by one with `alone` (one step, returning the smallest new
/// gap) or in groups made by `group`: one after another into `acc`, or, on long rings
/// ([`parallel_groups`]), in parallel on the run's pool, each on its own [`Tape`] replayed
/// into `acc` in group order (the same pushes in the same order: the same bits).
fn replicas_of<G: Lanes>(
    ens: &Ensemble,
    predictions: &Predictions,
    replicas: Range<u64>,
    progress: &(dyn Fn(u64) + Sync),
    (acc, rows, bufs): (&mut Accumulator, &mut BlockRows, &mut Buffers),
    mut alone: impl FnMut(&mut State, &[f64]) -> f64,
    group: impl Fn(Isa, u64, usize, &State, bool) -> G + Sync,
) {
    let isa = match kernel() {
        Kernel::Scalar => {
            for r in replicas {
                replica_alone(ens, predictions, &mut alone, r, acc, rows, bufs);
                progress(1);
            }
            return;
        }
        Kernel::Group(isa) => isa,
    };
    let groups: Vec<(u64, usize)> = replicas
        .clone()
        .step_by(LANES)
        .map(|first| (first, ((replicas.end - first) as usize).min(LANES)))
        .collect();
    if parallel_groups(ens.model.vehicles(), groups.len()) {
        let start = &bufs.start;
        let tapes: Vec<(Tape<'_>, BlockRows)> = groups
            .par_iter()
            .with_max_len(1)
            .map(|&(first, lanes)| {
                let mut bufs = Buffers::new(start.clone(), ens.model.vehicles());
                let (mut tape, mut rows) = (Tape::default(), BlockRows::default());
                let g = group(isa, first, lanes, start, false);
                replica_group(ens, predictions, g, (first, lanes), &mut tape, &mut rows, &mut bufs);
                progress(lanes as u64);
                (tape, rows)
            })
            .collect();
        for (tape, kept) in tapes {
            tape.replay(acc);
            rows.trajectories.extend(kept.trajectories);
            rows.replicas.extend(kept.replicas);
        }
    } else {
        let piped = piped_group(ens.model.vehicles(), groups.len());
        for (first, lanes) in groups {
            let g = group(isa, first, lanes, &bufs.start, piped);
            replica_group(ens, predictions, g, (first, lanes), acc, rows, bufs);
            progress(lanes as u64);
        }
    }
}

/// The smallest ring ([`Ensemble`]'s N) whose blocks run their groups in parallel.
///
/// Below it a block's groups run one after another: a block is then cheap, the blocks in
/// flight keep the threads busy, and a tape would only cost memory. The choice depends on
/// the ring and the block, never on the thread count (and changes no output bit either way).
const LONG_RING: usize = 100;

/// The smallest ring whose single-group blocks draw the normals ahead on the run's pool
/// ([`PipedGroup`], the paper's scheme only): a step of the group then costs tens of µs, so
/// the pipeline's synchronisation once per step is cheap.
const PIPED_RING: usize = 1000;

/// Whether the groups of a block of `groups` groups of a ring of `vehicles` vehicles draw
/// their normals ahead in a [`PipedGroup`]: when the block is a single group of a long ring
/// (more groups run in parallel instead).
fn piped_group(vehicles: usize, groups: usize) -> bool {
    vehicles >= PIPED_RING && groups == 1
}

/// Whether a block of `groups` groups of a ring of `vehicles` vehicles runs its groups in
/// parallel (each on a [`Tape`]).
fn parallel_groups(vehicles: usize, groups: usize) -> bool {
    vehicles >= LONG_RING && groups >= 2
}

/// Replicas advanced together, one per lane, each with its collision watch.
trait Lanes {
    /// Advances every lane by `steps` steps.
    fn advance(&mut self, steps: u64);
    /// The state of lane `lane`, into `state`.
    fn state_into(&self, lane: usize, state: &mut State);
    /// The collision watch of lane `lane`.
    fn watch(&self, lane: usize) -> &CollisionWatch;
}

/// A [`ReplicaGroup`] with its scheme, advanced by itself or in a [`PipedGroup`].
// One value per group, made once and never copied in a loop: the sizes do not matter.
#[allow(clippy::large_enum_variant)]
enum EulerGroup<'a> {
    /// [`ReplicaGroup::advance`].
    Plain(ReplicaGroup, &'a EulerMaruyama),
    /// The normals drawn ahead on the run's pool (the same bits).
    Piped(PipedGroup<'a>),
}

impl Lanes for EulerGroup<'_> {
    fn advance(&mut self, steps: u64) {
        match self {
            EulerGroup::Plain(g, scheme) => g.advance(scheme, steps),
            EulerGroup::Piped(p) => p.advance(steps),
        }
    }
    fn state_into(&self, lane: usize, state: &mut State) {
        match self {
            EulerGroup::Plain(g, _) => g.state_into(lane, state),
            EulerGroup::Piped(p) => p.group().state_into(lane, state),
        }
    }
    fn watch(&self, lane: usize) -> &CollisionWatch {
        match self {
            EulerGroup::Plain(g, _) => g.watch(lane),
            EulerGroup::Piped(p) => p.watch(lane),
        }
    }
}

/// A [`BaoabGroup`] with its scheme.
struct SplitGroup<'a>(BaoabGroup, &'a Baoab);

impl Lanes for SplitGroup<'_> {
    fn advance(&mut self, steps: u64) {
        self.0.advance(self.1, steps);
    }
    fn state_into(&self, lane: usize, state: &mut State) {
        self.0.state_into(lane, state);
    }
    fn watch(&self, lane: usize) -> &CollisionWatch {
        self.0.watch(lane)
    }
}

/// How [`simulate_block`] advances replicas.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kernel {
    /// One replica at a time: [`ReplicaStream`] and [`EulerMaruyama::step`] (or [`Baoab::step`]).
    Scalar,
    /// [`LANES`] replicas at a time on an instruction set.
    Group(Isa),
}

/// The kernel of this process: `PHCF_KERNEL` = `scalar`, `portable`, `avx2` or `avx512` when
/// set to a kernel this machine runs, else groups on [`Isa::current`].
fn kernel() -> Kernel {
    static KERNEL: OnceLock<Kernel> = OnceLock::new();
    *KERNEL.get_or_init(|| {
        // `scalar` is the runner's own choice (replica by replica); every other name is an
        // instruction set, read once by `Isa::current`.
        match std::env::var("PHCF_KERNEL").as_deref() {
            Ok("scalar") => Kernel::Scalar,
            _ => Kernel::Group(Isa::current()),
        }
    })
}

/// Scratch space of a block: the initial state, a state and the positions of a kept
/// trajectory.
struct Buffers {
    start: State,
    state: State,
    positions: Vec<f64>,
}

impl Buffers {
    /// The buffers of a ring of `vehicles` vehicles starting from `start`.
    fn new(start: State, vehicles: usize) -> Self {
        Buffers { state: start.clone(), start, positions: Vec::with_capacity(vehicles) }
    }
}

/// Replica `r` alone, step by step.
fn replica_alone(
    ens: &Ensemble,
    predictions: &Predictions,
    step_once: &mut impl FnMut(&mut State, &[f64]) -> f64,
    r: u64,
    acc: &mut Accumulator,
    rows: &mut BlockRows,
    bufs: &mut Buffers,
) {
    let n = ens.model.vehicles();
    let mut xi = vec![0.0; n];
    let mut state = bufs.start.clone();
    let mut stream = ReplicaStream::with_noise(ens.seed, r as u32, ens.noise);
    let mut trace = ReplicaTrace::new(predictions, ens.window_start());
    let mut watch = CollisionWatch::new(&ens.model, ens.collision_gap);
    let mut contact = watch.observe_state(0, &state);
    let mut step = 0;
    'records: for record in 0..ens.grid.records() {
        if record > 0 {
            for _ in 0..ens.grid.record_every() {
                stream.fill_step(&mut xi);
                let min_gap = step_once(&mut state, &xi);
                step += 1;
                contact = watch.observe(step, min_gap);
                if contact {
                    break 'records;
                }
            }
        }
        if contact {
            break;
        }
        if !record_replica(ens, record, r, &state, &mut trace, acc, rows, &mut bufs.positions) {
            break;
        }
    }
    watched(ens, &watch, step, &mut trace);
    acc.finish(trace, &state);
}

/// Hands the collisions of `watch` up to step `last` (where the replica stopped) to `trace`.
pub(crate) fn watched(
    ens: &Ensemble,
    watch: &CollisionWatch,
    last: u64,
    trace: &mut ReplicaTrace<'_>,
) {
    if let Some(k) = watch.first_collision().filter(|&k| k <= last) {
        trace.collision(ens.grid.time(k));
    }
    if let Some(k) = watch.contact().filter(|&k| k <= last) {
        trace.collided(ens.grid.time(k));
    }
}

/// The replicas `first .. first + lanes` of `group` together. Per record time
/// the lanes are recorded in replica order, and each replica's rows and estimators are
/// handed over in replica order at the end, so the accumulator and the rows receive exactly
/// what [`replica_alone`] gives them replica after replica. `acc` is the block's accumulator
/// or a [`Tape`] that is replayed into it.
fn replica_group<'p>(
    ens: &Ensemble,
    predictions: &'p Predictions,
    mut group: impl Lanes,
    (first, lanes): (u64, usize),
    acc: &mut impl Sink<'p>,
    rows: &mut BlockRows,
    bufs: &mut Buffers,
) {
    let window = ens.window_start();
    let mut traces: Vec<_> = (0..lanes).map(|_| ReplicaTrace::new(predictions, window)).collect();
    let mut alive = vec![true; lanes];
    // The step at which each lane stopped (diverged or collided), or the last one.
    let mut last = vec![ens.grid.steps(); lanes];
    // Rows are kept per replica (and appended in replica order) only when there are any.
    let keep_rows = ens.per_replica || first < ens.trajectories;
    let mut lane_rows: Vec<BlockRows> = std::iter::repeat_with(BlockRows::default)
        .take(if keep_rows { lanes } else { 0 })
        .collect();
    for record in 0..ens.grid.records() {
        if record > 0 {
            if !alive.contains(&true) {
                break;
            }
            group.advance(ens.grid.record_every());
        }
        let step = record as u64 * ens.grid.record_every();
        for lane in 0..lanes {
            if !alive[lane] {
                continue;
            }
            if let Some(k) = group.watch(lane).contact() {
                (alive[lane], last[lane]) = (false, k);
                continue;
            }
            group.state_into(lane, &mut bufs.state);
            let rows = if keep_rows { &mut lane_rows[lane] } else { &mut *rows };
            let r = first + lane as u64;
            let state = &bufs.state;
            let (trace, positions) = (&mut traces[lane], &mut bufs.positions);
            alive[lane] = record_replica(ens, record, r, state, trace, acc, rows, positions);
            if !alive[lane] {
                last[lane] = step;
            }
        }
    }
    for (lane, mut trace) in traces.into_iter().enumerate() {
        watched(ens, group.watch(lane), last[lane], &mut trace);
        group.state_into(lane, &mut bufs.state);
        acc.finish(trace, &bufs.state);
        if keep_rows {
            let kept = std::mem::take(&mut lane_rows[lane]);
            rows.trajectories.extend(kept.trajectories);
            rows.replicas.extend(kept.replicas);
        }
    }
}

/// Record `record` of replica `r` in `state`: its observables into `acc` (the block's
/// accumulator or a [`Tape`]), `trace` and `rows`.
/// Returns false when the replica diverged here (it contributes nothing from then on).
#[allow(clippy::too_many_arguments)]
pub(crate) fn record_replica(
    ens: &Ensemble,
    record: usize,
    r: u64,
    state: &State,
    trace: &mut ReplicaTrace<'_>,
    acc: &mut impl Record,
    rows: &mut BlockRows,
    positions: &mut Vec<f64>,
) -> bool {
    let t = ens.grid.record_time(record);
    let obs = Observables::of(&ens.model, state).to_array();
    let p = state.speeds();
    let modes = |w: &WaveSetup, z: &mut [[f64; 2]]| crate::fourier::modes(&w.table, p, obs[0], z);
    if !record_values(ens, record, &obs, state.is_finite(), trace, acc, modes) {
        return false;
    }
    if let Some(classes) = &ens.classes {
        let mut values = Vec::with_capacity(classes.len());
        classes.values(state, &mut values);
        acc.classes(record, &values);
        trace.record_classes(record, &values);
    }
    if ens.per_replica {
        rows.replicas.push(ReplicaRow { replica: r, t, values: obs });
    }
    if r < ens.trajectories {
        state.positions_into(positions);
        let l = ens.model.length();
        let on_ring = positions.iter().map(|q| q.rem_euclid(l));
        let sink = ens.trajectory_sink.as_ref();
        rows.trajectories.record(sink, r, t, on_ring, state.speeds());
    }
    true
}

/// The statistics of record `record` of a replica: its observables `obs` (of a state that is
/// `finite` or not) into `acc` and `trace`, with `modes` writing the state's Fourier modes
/// (see `ReplicaTrace::record_with`). Returns false when the replica diverged here (it
/// contributes nothing from then on). [`record_replica`] without the rows, for a caller that
/// has the observables already (the exact block, 8 lanes at once).
pub(crate) fn record_values(
    ens: &Ensemble,
    record: usize,
    obs: &[f64; NOBS],
    finite: bool,
    trace: &mut ReplicaTrace<'_>,
    acc: &mut impl Record,
    modes: impl FnOnce(&WaveSetup, &mut [[f64; 2]]),
) -> bool {
    let t = ens.grid.record_time(record);
    // Diverged: the state is no longer finite, or an observable is beyond DIVERGED,
    // where the ensemble's sums of squares would overflow. The replica stops
    // contributing from this record time on.
    if !finite || obs.iter().any(|x| x.is_nan() || x.abs() > DIVERGED) {
        trace.diverged(t);
        return false;
    }
    acc.observables(record, obs);
    trace.record_with(record, t, obs, modes);
    true
}
