//! The theory beside `phcf rare`, where phcf-theory has it: the probability that the mean
//! speed's exact AR(1) walk under the scheme passes the target before T
//! (`phcf_theory::first_passage`), by quadrature. The walk is that of Euler–Maruyama with an
//! affine control, and of BAOAB without control, where p̄ is the same random walk.

use super::{Estimate, Problem, Watch};
use phcf_core::{Control, Integrator};
use phcf_theory::first_passage::Ar1;

/// The largest quadrature of the theory computed (multiplications; about a minute).
pub const THEORY_BUDGET: f64 = 1e11;

/// The theory of a rare event, where phcf-theory has it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RareTheory {
    /// The probability.
    pub value: f64,
    /// Its kind (`scheme`: the exact law of the scheme's walk, by quadrature).
    pub kind: &'static str,
}

impl RareTheory {
    /// The z of an estimate against this theory: (p̂ − p) / SE.
    pub fn z(&self, e: &Estimate) -> f64 {
        (e.estimate - self.value) / e.std_error
    }
}

/// The quadrature would cost more than [`THEORY_BUDGET`]: K, the steps of a path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TooManySteps(pub u64);

/// The theory of the event of `p` under the integrator and step of its dynamics: `Ok(None)`
/// where phcf-theory has none (another event than the mean speed's, or BAOAB with a control),
/// [`TooManySteps`] where the quadrature is too long.
pub fn theory(p: &Problem) -> Result<Option<RareTheory>, TooManySteps> {
    let (e, model) = (p.dynamics.event(), p.dynamics.model());
    let (integrator, dt) = p.dynamics.integrator();
    let affine_baoab = matches!(model.control(), Control::None);
    if e.watch != Watch::MeanSpeed || (integrator == Integrator::Baoab && !affine_baoab) {
        return Ok(None);
    }
    let Some(walk) = Ar1::of_scheme(model, dt) else { return Ok(None) };
    let walk = if e.below { Ar1 { b: -walk.b, ..walk } } else { walk };
    let start = e.coordinate(&p.initial);
    let steps = p.dynamics.steps();
    if walk.exceedance_cost(start, e.target(), steps) > THEORY_BUDGET {
        return Err(TooManySteps(steps));
    }
    let value = walk.exceedance(start, e.target(), steps).probability;
    Ok(Some(RareTheory { value, kind: "scheme" }))
}
