//! A block of replicas under the exact sampler (`time.scheme = "exact"`): one exact Gaussian
//! transition per record interval ([`phcf_core::ExactStep`], from phcf-theory), observables at
//! every record time as under the scheme.

use crate::estimators::{Predictions, ReplicaTrace, WaveSetup};
use crate::runner::{Accumulator, BlockRows, Ensemble, record_replica, record_values, watched};
use phcf_core::{
    CollisionWatch, EXACT_LANES, ExactStep, LANES, OBSERVABLES, ReplicaGroup, State,
    exact_stream_step,
};
use std::sync::{Arc, Mutex};

/// The kernel of `ens`, computed once per (model, record interval) and shared by the blocks.
fn kernel(ens: &Ensemble) -> Arc<ExactStep> {
    static CACHE: Mutex<Option<(phcf_core::Model, u64, Arc<ExactStep>)>> = Mutex::new(None);
    let interval = ens.grid().record_time(1);
    let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    match &*cache {
        Some((m, i, k)) if m == ens.model() && *i == interval.to_bits() => Arc::clone(k),
        _ => {
            let k = Arc::new(phcf_theory::exact::kernel(ens.model(), interval));
            *cache = Some((*ens.model(), interval.to_bits(), Arc::clone(&k)));
            k
        }
    }
}

/// The index of `min_gap` among the observables.
const MIN_GAP: usize = 3;
const _: () = assert!(matches!(OBSERVABLES[MIN_GAP].as_bytes(), b"min_gap"));

const _: () = assert!(LANES == EXACT_LANES, "the streams' groups are the kernel's");
const _: () = assert!(crate::fourier::LANES == EXACT_LANES, "the modes' lanes are the kernel's");

/// Block `b` of `ens` under the exact sampler, into `acc` and `rows`.
///
/// Replicas run [`EXACT_LANES`] at a time; each lane's arithmetic is that of
/// [`ExactStep::step_one`] and its normals are those of its own stream (record step m of
/// replica r: `ReplicaStream` at [`exact_stream_step`]`(m, 0)` and `(m, 1)`, drawn for the 8
/// lanes at once by [`ReplicaGroup::normals`]), so the grouping changes nothing but the speed. Rows and estimators are handed over in replica order, as
/// `replica_group` does for the scheme.
pub(crate) fn simulate_block_exact(
    ens: &Ensemble,
    predictions: &Predictions,
    b: u64,
    progress: &(dyn Fn(u64) + Sync),
    acc: &mut Accumulator,
    rows: &mut BlockRows,
) {
    let step = kernel(ens);
    let d = step.dim();
    let replicas = ens.block_replicas(b);
    let start = State::uniform(ens.model(), ens.initial_speed())
        .expect("the initial speed is validated with the scenario");
    let mut state = start.clone();
    let mut positions = Vec::with_capacity(ens.model().vehicles());
    let waves = &predictions.waves;
    let mut z = vec![[[0.0; EXACT_LANES]; 2]; waves.modes];
    let (mut y, mut next, mut xi) =
        (vec![[0.0; EXACT_LANES]; d], vec![[0.0; EXACT_LANES]; d], vec![[0.0; EXACT_LANES]; d]);
    let n = ens.model().vehicles();
    let window = ens.window_start();
    let mut first = replicas.start;
    while first < replicas.end {
        let lanes = ((replicas.end - first) as usize).min(EXACT_LANES);
        // Only its streams are used (`normals`), not its scheme.
        let mut streams =
            ReplicaGroup::new(ens.model(), ens.initial_speed(), ens.seed(), first as u32, lanes)
                .expect("the initial speed is validated with the scenario");
        for lane in 0..EXACT_LANES {
            step.load(&start, &mut y, lane);
        }
        let mut traces: Vec<_> =
            (0..lanes).map(|_| ReplicaTrace::new(predictions, window)).collect();
        let mut alive = vec![true; lanes];
        // Collisions at the record times only (the exact sampler has no steps in between): each
        // record is observed at its step of the grid, as the scheme observes every step.
        let mut watches = vec![CollisionWatch::new(ens.model(), ens.collision_gap()); lanes];
        let keep_rows = ens.per_replica() || first < ens.trajectories();
        let mut lane_rows: Vec<BlockRows> = std::iter::repeat_with(BlockRows::default)
            .take(if keep_rows { lanes } else { 0 })
            .collect();
        for record in 0..ens.grid().records() {
            let record_step = record as u64 * ens.grid().record_every();
            if record > 0 {
                if !alive.contains(&true) {
                    break;
                }
                for half in 0..2 {
                    let rows = streams.normals(exact_stream_step(record as u64 - 1, half));
                    xi[half as usize * n..(half as usize + 1) * n].copy_from_slice(rows);
                }
                step.advance(&mut y, &xi, &mut next);
            }
            // Without rows to write, the observables of the 8 lanes come straight from y (the
            // bits of `record_replica` on the stored states; see `ExactStep::observables`).
            // (A fleet's class observables come from the stored states.)
            let direct = record > 0 && !keep_rows && ens.classes().is_none();
            let lane_obs = direct.then(|| step.observables(ens.model(), &y));
            // And so do the Fourier modes of the wave estimator (in its window), 8 lanes at once.
            let lane_modes = lane_obs.as_ref().filter(|_| record >= window).map(|(obs, _)| {
                let pbar = obs.map(|o| o[0]);
                crate::fourier::modes_lanes(&waves.table, &y[n - 1..2 * n - 1], &pbar, &mut z);
                &z
            });
            for lane in 0..lanes {
                if !alive[lane] {
                    continue;
                }
                if let Some((obs, finite)) = &lane_obs {
                    let modes = |_: &WaveSetup, out: &mut [[f64; 2]]| {
                        let z = lane_modes.expect("modes in the window");
                        for (o, zj) in out.iter_mut().zip(z.iter()) {
                            *o = [zj[0][lane], zj[1][lane]];
                        }
                    };
                    watches[lane].observe(record_step, obs[lane][MIN_GAP]);
                    let trace = &mut traces[lane];
                    alive[lane] =
                        record_values(ens, record, &obs[lane], finite[lane], trace, acc, modes);
                    continue;
                }
                // Record 0 is the start itself (Δq_N as given, not L − Σ of the others).
                if record == 0 {
                    state.clone_from(&start);
                } else {
                    step.store(&y, lane, &mut state);
                }
                watches[lane].observe_state(record_step, &state);
                let lane_out = if keep_rows { &mut lane_rows[lane] } else { &mut *rows };
                let r = first + lane as u64;
                let trace = &mut traces[lane];
                alive[lane] =
                    record_replica(ens, record, r, &state, trace, acc, lane_out, &mut positions);
            }
        }
        for (lane, mut trace) in traces.into_iter().enumerate() {
            watched(ens, &watches[lane], ens.grid().steps(), &mut trace);
            step.store(&y, lane, &mut state);
            trace.finish_classes(&mut acc.classes);
            trace.finish(&state, &mut acc.estimators);
            if keep_rows {
                let kept = std::mem::take(&mut lane_rows[lane]);
                rows.trajectories.extend(kept.trajectories);
                rows.replicas.extend(kept.replicas);
            }
        }
        progress(lanes as u64);
        first += lanes as u64;
    }
}
