//! The events of `phcf rare` and their score: the running maximum of a coordinate ξ of the
//! state, so that the event is {max_{0 ≤ k ≤ K} ξ(X_k) > target}.

use crate::error::EnsembleError;
use phcf_core::State;

/// The observable an event watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Watch {
    /// min_n Δq_n, the smallest gap.
    MinGap,
    /// p̄ = (1/N) Σ p_n.
    MeanSpeed,
    /// V = (1/(N−1)) Σ (p_n − p̄)².
    SpeedVariance,
}

/// The score of a path: the running maximum of ξ(k, X_k) over its steps k.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Score {
    /// ξ(k, X) = ξ(X), the running maximum of the event's coordinate (the default).
    Max,
    /// ξ(k, X) = target − (target − ξ(X)) √(K/(K − k + 1)): the distance to the target
    /// measured in the standard deviations a diffusion still has before T (for a random
    /// walk, a function of its committor 2Φ̄((x − y)/(σ√(T − t))) up to the discrete
    /// time). ξ(k, X) > target exactly when ξ(X) > target, so the event is the same; the
    /// space-time chain (k, X_k) is Markov, so the generalised AMS stays unbiased.
    TimeToGo,
}

impl Score {
    /// Parses `max` or `time`.
    pub fn parse(text: &str) -> Result<Score, EnsembleError> {
        match text {
            "max" => Ok(Score::Max),
            "time" => Ok(Score::TimeToGo),
            _ => Err(EnsembleError::Invalid(format!("--score {text}: must be max or time"))),
        }
    }

    /// The name, `max` or `time`.
    pub fn name(&self) -> &'static str {
        match self {
            Score::Max => "max",
            Score::TimeToGo => "time",
        }
    }
}

/// An event "the observable crosses x at some step k ≤ K" (checked at every step of the
/// scheme, as `collision_probability` is): `min_gap<x`, `mean_speed>x`, `mean_speed<x`,
/// `speed_variance>x`. Its coordinate is ξ = sign · observable, its target sign · x, so that
/// the event is max_k ξ(X_k) > target in every case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// The observable.
    pub watch: Watch,
    /// True for `<` (ξ = −observable), false for `>`.
    pub below: bool,
    /// x.
    pub x: f64,
}

/// The allowed events, for messages.
pub const EVENTS: &str =
    "min_gap<x, mean_speed>x, mean_speed<x or speed_variance>x (x a finite number)";

impl Event {
    /// Parses `min_gap<x`, `mean_speed>x`, `mean_speed<x` or `speed_variance>x`.
    pub fn parse(text: &str) -> Result<Event, EnsembleError> {
        let bad = || EnsembleError::Invalid(format!("--event {text}: must be {EVENTS}"));
        let at = text.find(['<', '>']).ok_or_else(bad)?;
        let (name, rest) = (text[..at].trim(), &text[at..]);
        let below = rest.starts_with('<');
        let x: f64 = rest[1..].trim().parse().map_err(|_| bad())?;
        if !x.is_finite() {
            return Err(bad());
        }
        let watch = match (name, below) {
            ("min_gap", true) => Watch::MinGap,
            ("mean_speed", _) => Watch::MeanSpeed,
            ("speed_variance", false) => Watch::SpeedVariance,
            _ => return Err(bad()),
        };
        Ok(Event { watch, below, x })
    }

    /// The canonical name, e.g. `min_gap<5.5`.
    pub fn name(&self) -> String {
        let obs = match self.watch {
            Watch::MinGap => "min_gap",
            Watch::MeanSpeed => "mean_speed",
            Watch::SpeedVariance => "speed_variance",
        };
        format!("{obs}{}{}", if self.below { '<' } else { '>' }, self.x)
    }

    /// The observable of `state` (its sums in vehicle order, as [`phcf_core::Observables`]).
    #[inline]
    pub fn observable(&self, state: &State) -> f64 {
        match self.watch {
            Watch::MinGap => state.gaps().iter().fold(f64::INFINITY, |m, &g| m.min(g)),
            Watch::MeanSpeed => mean(state.speeds()),
            Watch::SpeedVariance => {
                let p = state.speeds();
                let m = mean(p);
                p.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (p.len() as f64 - 1.0)
            }
        }
    }

    /// ξ(state) = ± the observable; NaN for a non-finite observable.
    #[inline]
    pub fn coordinate(&self, state: &State) -> f64 {
        let v = self.observable(state);
        if self.below { -v } else { v }
    }

    /// The target of ξ: the event is max_k ξ(X_k) > target.
    pub fn target(&self) -> f64 {
        if self.below { -self.x } else { self.x }
    }
}

fn mean(p: &[f64]) -> f64 {
    p.iter().sum::<f64>() / p.len() as f64
}
