//! One run of generalised adaptive multilevel splitting (Cérou & Guyader, Stoch. Anal. Appl.
//! 25 (2007) 417; Bréhier, Gazeau, Goudenège, Lelièvre & Rousset, Ann. Appl. Probab. 26 (2016)
//! 3559, arXiv:1505.02674, their Algorithm 3.2 with the score S(X) = max_{k ≤ K} ξ(X_k)).
//!
//! n replicas of the path from the initial state on the streams of iteration 0; then, at
//! iteration q = 1, 2, …: the level Z_q is the k-th smallest score; if Z_q ≥ target, stop;
//! otherwise every replica whose score is ≤ Z_q is killed (all of the ties: K_q ≥ k), and if
//! all n are, the run returns 0; each killed replica j is replaced by a copy of a survivor
//! (score > Z_q) chosen uniformly and independently, cut at the survivor's first step whose
//! coordinate is strictly above Z_q, and continued from there to the horizon on the fresh
//! stream (iteration q, replica j). The estimate is
//!
//! p̂ = Π_q (1 − K_q/n) · #{j : S_j > target}/n,
//!
//! unbiased for any n and k (the paper's Theorem 4.1); its variance for the ideal score is
//! about p²(−ln p)/n for k = 1 (Cérou & Guyader).

use super::path::{Dynamics, End, Scratch};
use crate::error::EnsembleError;
use phcf_core::State;
use phcf_core::families::{rare_keys, rare_pick_word};
use rayon::prelude::*;

/// One replica: its own segment of path (see `path.rs`).
#[derive(Debug, Clone)]
struct Replica {
    start: State,
    start_step: u64,
    start_xi: f64,
    iteration: u32,
    replica: u32,
    score: f64,
    end: End,
}

/// One iteration's level and the replicas it killed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    /// Z_q, the k-th smallest score.
    pub level: f64,
    /// K_q ≥ k, the replicas with a score ≤ Z_q.
    pub killed: u32,
}

/// The result of one AMS run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// The run's index.
    pub run: u32,
    /// p̂ of the run.
    pub estimate: f64,
    /// The levels of the iterations, in order (the iterations that killed).
    pub levels: Vec<Level>,
    /// The replicas whose score is above the target at the end.
    pub reached: u32,
    /// True when an iteration killed all n replicas (p̂ = 0).
    pub extinct: bool,
    /// Steps of the scheme taken, replays included (× N: vehicle-steps).
    pub steps: u64,
    /// Of them, the steps that recomputed a branch point.
    pub replay_steps: u64,
    /// Paths that ended at a contact of the log barrier.
    pub contacts: u64,
    /// Paths whose state became non-finite.
    pub diverged: u64,
}

impl RunResult {
    /// The number of iterations that killed replicas.
    pub fn iterations(&self) -> usize {
        self.levels.len()
    }
}

/// What one AMS run needs: the dynamics, the initial state, n, k and the seed.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The scheme, the model and the event.
    pub dynamics: Dynamics,
    /// The initial state (its coordinate is ≤ the target).
    pub initial: State,
    /// n, the replicas.
    pub replicas: u32,
    /// k, the number of lowest scores that set a level (1 ≤ k < n).
    pub kill: u32,
    /// The seed of the stream family.
    pub seed: u64,
}

/// A uniform index in 0..len by Lemire's multiply-and-reject on the pick words (exactly
/// uniform).
fn pick(key: u64, iteration: u32, replica: u32, len: usize) -> usize {
    let s = len as u64;
    let threshold = s.wrapping_neg() % s;
    for attempt in 0.. {
        let w = rare_pick_word(key, iteration, replica, attempt);
        let m = u128::from(w) * u128::from(s);
        if (m as u64) >= threshold {
            return (m >> 64) as usize;
        }
    }
    unreachable!("a pick is accepted with probability > 1/2 per attempt")
}

impl Problem {
    /// A path from `start` at `start_step`, on the stream of (iteration, replica).
    fn fresh(
        &self,
        start: State,
        start_step: u64,
        start_xi: f64,
        (iteration, replica): (u32, u32),
        path_key: u64,
        s: &mut Scratch,
    ) -> (Replica, u64) {
        let d = &self.dynamics;
        let mut state = start.clone();
        let target = d.event().target();
        let r = d.advance(&mut state, start_step, (path_key, iteration, replica), target, s);
        let score = start_xi.max(r.max);
        let rep = Replica { start, start_step, start_xi, iteration, replica, score, end: r.end };
        (rep, r.steps)
    }

    /// The branch of `parent` at its first step with ξ > `level`, continued on (iteration,
    /// replica): (the new replica, steps continued, steps replayed).
    fn branch(
        &self,
        parent: &Replica,
        level: f64,
        (iteration, replica): (u32, u32),
        path_key: u64,
        s: &mut Scratch,
    ) -> (Replica, u64, u64) {
        let mut state = parent.start.clone();
        let (step, xi, replayed) = if parent.start_xi > level {
            (parent.start_step, parent.start_xi, 0)
        } else {
            let stream = (path_key, parent.iteration, parent.replica);
            let r = self.dynamics.advance(&mut state, parent.start_step, stream, level, s);
            assert_eq!(r.end, End::Above, "the replay of a survivor exceeds its level");
            (r.end_step, r.max, r.steps)
        };
        let (rep, steps) = self.fresh(state, step, xi, (iteration, replica), path_key, s);
        (rep, steps, replayed)
    }

    /// Run `run` of AMS (a pure function of (seed, run): the same bits for any thread count).
    pub fn run(&self, run: u32) -> Result<RunResult, EnsembleError> {
        let (n, k) = (self.replicas as usize, self.kill as usize);
        assert!(k >= 1 && k < n, "1 <= k < n");
        let (path_key, pick_key) = rare_keys(self.seed, run);
        let d = &self.dynamics;
        let target = d.event().target();
        let x0 = d.coordinate(0, &self.initial);
        let first: Vec<(Replica, u64)> = (0..n as u32)
            .into_par_iter()
            .map_init(
                || d.scratch(),
                |s, j| self.fresh(self.initial.clone(), 0, x0, (0, j), path_key, s),
            )
            .collect();
        let mut out = RunResult {
            run,
            estimate: 0.0,
            levels: Vec::new(),
            reached: 0,
            extinct: false,
            steps: first.iter().map(|r| r.1).sum(),
            replay_steps: 0,
            contacts: 0,
            diverged: 0,
        };
        let mut reps: Vec<Replica> = first.into_iter().map(|r| r.0).collect();
        let ended = |out: &mut RunResult, r: &Replica| match r.end {
            End::Contact => out.contacts += 1,
            End::Diverged => out.diverged += 1,
            _ => {}
        };
        reps.iter().for_each(|r| ended(&mut out, r));
        let mut scores: Vec<f64> = Vec::with_capacity(n);
        // Π (1 − K_q/n), as a product of exact ratios.
        let mut weight = 1.0f64;
        for iteration in 1u32.. {
            if iteration == u32::MAX {
                return Err(EnsembleError::Invalid(format!(
                    "run {run}: more than 2^32 - 2 iterations (the stream family's limit)"
                )));
            }
            scores.clear();
            scores.extend(reps.iter().map(|r| r.score));
            let (_, &mut level, _) = scores.select_nth_unstable_by(k - 1, f64::total_cmp);
            if level >= target {
                break;
            }
            let killed: Vec<u32> =
                (0..n as u32).filter(|&j| reps[j as usize].score <= level).collect();
            out.levels.push(Level { level, killed: killed.len() as u32 });
            if killed.len() == n {
                out.extinct = true;
                return Ok(out);
            }
            weight *= (n - killed.len()) as f64 / n as f64;
            let survivors: Vec<usize> = (0..n).filter(|&j| reps[j].score > level).collect();
            let branches: Vec<(Replica, u64, u64)> = killed
                .par_iter()
                .map_init(
                    || d.scratch(),
                    |s, &j| {
                        let parent =
                            &reps[survivors[pick(pick_key, iteration, j, survivors.len())]];
                        self.branch(parent, level, (iteration, j), path_key, s)
                    },
                )
                .collect();
            for (&j, (rep, steps, replayed)) in killed.iter().zip(branches) {
                out.steps += steps + replayed;
                out.replay_steps += replayed;
                ended(&mut out, &rep);
                reps[j as usize] = rep;
            }
        }
        out.reached = reps.iter().filter(|r| r.score > target).count() as u32;
        out.estimate = weight * f64::from(out.reached) / n as f64;
        Ok(out)
    }
}
