//! The kind of a theory value: exact, of the integrator at δt, or linearised.

use std::fmt;

/// What a theory value is (the column `theory_kind` of summary.parquet).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TheoryKind {
    /// `exact`: the exact value of the linear model in continuous time.
    Exact,
    /// `scheme`: the exact value of the linear model under the run's integrator (Euler–Maruyama
    /// or BAOAB) at its δt (what a simulation at that δt must match up to Monte-Carlo error).
    Scheme,
    /// `linearised`: the value of the linearisation at the uniform flow of a nonlinear model
    /// (continuous time or integrator alike): a small-noise approximation, not an exact value.
    Linearised,
}

impl TheoryKind {
    /// The name written to `theory_kind`: `exact`, `scheme` or `linearised`.
    pub fn name(&self) -> &'static str {
        match self {
            TheoryKind::Exact => "exact",
            TheoryKind::Scheme => "scheme",
            TheoryKind::Linearised => "linearised",
        }
    }
}

impl fmt::Display for TheoryKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
