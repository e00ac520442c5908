//! The paths of adaptive multilevel splitting: the scheme's steps from a state on a stream of
//! the AMS family, watched at every step, and the recomputation of a branch point.
//!
//! A path is stored as the *segment* that is its own: the state at its start step b (where it
//! branched off its parent, or step 0), the start's coordinate, its stream (iteration q,
//! replica j of the family `phcf_core::families::RARE_TAG`) and its score. The steps before b
//! are the parent's and are never needed again: every later level is above the one it was
//! branched at, and so is first exceeded at a step ≥ b. A branch point inside a survivor's
//! segment is recomputed by replaying the segment on its own stream from its stored start,
//! which gives the same bits as the first time. So the memory of a replica is one state,
//! (2N + 1) f64, and a few words, whatever the number of steps or iterations.

use super::event::{Event, Score};
use phcf_core::families::rare_stream_step;
use phcf_core::{Baoab, BaoabScratch, EulerMaruyama, Integrator, Model, ReplicaStream, State};

/// The scheme of a path: the paper's Euler–Maruyama or BAOAB (not the exact sampler, which
/// has no steps between record times to watch).
#[derive(Debug, Clone)]
enum Scheme {
    EulerMaruyama(EulerMaruyama),
    Baoab(Baoab),
}

/// The model, the scheme, the event and the number of steps K = T/δt of every path.
#[derive(Debug, Clone)]
pub struct Dynamics {
    model: Model,
    scheme: Scheme,
    event: Event,
    score: Score,
    steps: u64,
    contact: f64,
}

/// How a stretch of a path ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum End {
    /// ξ exceeded the stop value at the end step.
    Above,
    /// The horizon K.
    Horizon,
    /// A gap reached the log barrier's contact distance d: the path cannot be continued.
    Contact,
    /// The state became non-finite.
    Diverged,
}

/// What [`Dynamics::advance`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Stretch {
    /// max ξ over the steps taken (−∞ if none).
    pub max: f64,
    /// The step the state is at.
    pub end_step: u64,
    /// Why it stopped.
    pub end: End,
    /// Steps taken.
    pub steps: u64,
}

/// The per-thread scratch of the steps.
pub(crate) struct Scratch {
    xi: Vec<f64>,
    baoab: Option<BaoabScratch>,
}

impl Dynamics {
    /// The dynamics of `model` under `integrator` at step `dt` for `steps` steps, watching
    /// `event` with the running maximum of ξ ([`Score::Max`]). None for the exact sampler.
    pub fn new(
        model: Model,
        integrator: Integrator,
        dt: f64,
        steps: u64,
        event: Event,
    ) -> Option<Dynamics> {
        Self::with_score(model, integrator, dt, steps, event, Score::Max)
    }

    /// [`Self::new`] with the score `score`.
    pub fn with_score(
        model: Model,
        integrator: Integrator,
        dt: f64,
        steps: u64,
        event: Event,
        score: Score,
    ) -> Option<Dynamics> {
        let scheme = match integrator {
            Integrator::EulerMaruyama => Scheme::EulerMaruyama(EulerMaruyama::new(&model, dt)),
            Integrator::Baoab => Scheme::Baoab(Baoab::new(&model, dt)),
            Integrator::Exact => return None,
        };
        let contact = EulerMaruyama::new(&model, dt).contact();
        Some(Dynamics { model, scheme, event, score, steps, contact })
    }

    /// The integrator and its step δt.
    pub fn integrator(&self) -> (Integrator, f64) {
        match &self.scheme {
            Scheme::EulerMaruyama(s) => (Integrator::EulerMaruyama, s.dt()),
            Scheme::Baoab(s) => (Integrator::Baoab, s.dt()),
        }
    }

    /// The event.
    pub fn event(&self) -> &Event {
        &self.event
    }

    /// The score.
    pub fn score(&self) -> Score {
        self.score
    }

    /// ξ(k, state), the score's coordinate at step k (see [`Score`]).
    #[inline]
    pub fn coordinate(&self, step: u64, state: &State) -> f64 {
        let xi = self.event.coordinate(state);
        match self.score {
            Score::Max => xi,
            Score::TimeToGo => {
                let t = self.event.target();
                let k = self.steps as f64;
                t - (t - xi) * (k / (k - step as f64 + 1.0)).sqrt()
            }
        }
    }

    /// K, the steps of a whole path.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    pub(crate) fn scratch(&self) -> Scratch {
        let baoab = match &self.scheme {
            Scheme::Baoab(b) => Some(b.scratch()),
            Scheme::EulerMaruyama(_) => None,
        };
        Scratch { xi: vec![0.0; self.model.vehicles()], baoab }
    }

    /// Advances `state`, at step `from`, on the stream (`key`, iteration `q`, replica `j`),
    /// one step of the scheme at a time (the normals of the step from k to k + 1 are the
    /// stream's step `rare_stream_step(q, k)`), watching ξ after every step, until ξ > `stop`,
    /// the horizon, a contact (a gap ≤ d of the log barrier) or a non-finite state.
    pub(crate) fn advance(
        &self,
        state: &mut State,
        from: u64,
        (key, q, j): (u64, u32, u32),
        stop: f64,
        scratch: &mut Scratch,
    ) -> Stretch {
        let mut stream = ReplicaStream::new(key, j);
        stream.seek(rare_stream_step(u64::from(q), from));
        let mut max = f64::NEG_INFINITY;
        let mut k = from;
        let end = loop {
            if k >= self.steps {
                break End::Horizon;
            }
            stream.fill_step(&mut scratch.xi);
            match &self.scheme {
                Scheme::EulerMaruyama(s) => {
                    s.step(state, &scratch.xi);
                }
                Scheme::Baoab(b) => {
                    b.step(state, &scratch.xi, scratch.baoab.as_mut().expect("BAOAB scratch"))
                }
            }
            k += 1;
            let xi = self.coordinate(k, state);
            if xi.is_nan() {
                break End::Diverged;
            }
            max = max.max(xi);
            if xi > stop {
                break End::Above;
            }
            if self.contact > f64::NEG_INFINITY && state.gaps().iter().any(|&g| g <= self.contact) {
                break End::Contact;
            }
            if !xi.is_finite() {
                break End::Diverged;
            }
        };
        Stretch { max, end_step: k, end, steps: k - from }
    }
}
