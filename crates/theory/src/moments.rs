//! The first and second moments of the state at one time, by Fourier mode, and the expected
//! observables they give.

use crate::modes::ModeMatrix;
use phcf_core::Model;

/// Σ_{j≥1} E|Δq̂_j|² and Σ_{j≥1} E|p̂_j|² (Parseval: the deviation energies).
#[derive(Debug, Clone, Copy)]
pub(crate) struct DeviationSums {
    pub(crate) gap: f64,
    pub(crate) speed: f64,
    n: f64,
}

impl DeviationSums {
    pub(crate) fn new(modes: &[ModeMatrix]) -> Self {
        let gap = modes.iter().map(|p| p[(0, 0)].re).sum();
        let speed = modes.iter().map(|p| p[(1, 1)].re).sum();
        DeviationSums { gap, speed, n: (modes.len() + 1) as f64 }
    }
    /// E\[V\] = (1/(N−1)) Σ_{j≥1} E|p̂_j|².
    pub(crate) fn speed_variance(&self) -> f64 {
        self.speed / (self.n - 1.0)
    }
    /// E\[G\] = (1/(N−1)) Σ_{j≥1} E|Δq̂_j|².
    pub(crate) fn gap_variance(&self) -> f64 {
        self.gap / (self.n - 1.0)
    }
    /// Var(p_n − p̄) = (1/N) Σ_{j≥1} E|p̂_j|².
    pub(crate) fn relative_speed_variance(&self) -> f64 {
        self.speed / self.n
    }
    /// Var(Δq_n) = (1/N) Σ_{j≥1} E|Δq̂_j|².
    pub(crate) fn vehicle_gap_variance(&self) -> f64 {
        self.gap / self.n
    }
    /// E\[H/N\] = (1/N)[½ E|p|² + ½α² E|Δq|²], with E|p|² = N(E[p̄]² + Var p̄) + Σ_{j≥1} E|p̂_j|²
    /// and E|Δq|² = L²/N + Σ_{j≥1} E|Δq̂_j|².
    pub(crate) fn energy(&self, model: &Model, mean_speed: f64, mean_speed_variance: f64) -> f64 {
        let n = self.n;
        let kinetic = n * (mean_speed * mean_speed + mean_speed_variance) + self.speed;
        let potential = model.length() * model.length() / n + self.gap;
        (0.5 * kinetic + 0.5 * model.drift().alpha2 * potential) / n
    }
}

/// The moments of the state at one time. By the symmetry of the ring and of the uniform start,
/// the modes are uncorrelated with each other, the deviation modes j ≥ 1 have mean 0, and mode 0
/// is (Δq̂_0, p̂_0) = (L/√N, √N p̄) with Δq̂_0 fixed.
#[derive(Debug, Clone, PartialEq)]
pub struct Moments {
    /// E[p̄].
    pub mean_speed: f64,
    /// Var[p̄].
    pub mean_speed_variance: f64,
    /// The covariances P_j = E[ẑ_j ẑ_j*] of the deviation modes, ẑ_j = (Δq̂_j, p̂_j): element
    /// j − 1 is mode j, for j = 1, …, N−1 (so the length is N − 1). P_{N−j} = conj(P_j).
    pub modes: Vec<ModeMatrix>,
}

impl Moments {
    fn sums(&self) -> DeviationSums {
        DeviationSums::new(&self.modes)
    }
    /// N, the number of vehicles.
    pub fn vehicles(&self) -> usize {
        self.modes.len() + 1
    }
    /// P_j, for 1 ≤ j < N.
    ///
    /// # Panics
    /// If j = 0 or j ≥ N.
    pub fn mode(&self, j: usize) -> &ModeMatrix {
        assert!(j >= 1 && j < self.vehicles(), "deviation mode j = {j} is not in 1..N");
        &self.modes[j - 1]
    }
    /// E\[V\], V = (1/(N−1)) Σ(p_n − p̄)²: (1/(N−1)) Σ_{j≥1} E|p̂_j|².
    pub fn speed_variance(&self) -> f64 {
        self.sums().speed_variance()
    }
    /// E\[G\], G = (1/(N−1)) Σ(Δq_n − L/N)²: (1/(N−1)) Σ_{j≥1} E|Δq̂_j|².
    pub fn gap_variance(&self) -> f64 {
        self.sums().gap_variance()
    }
    /// Var(p_n − p̄), the same for every n: (1/N) Σ_{j≥1} E|p̂_j|².
    pub fn relative_speed_variance(&self) -> f64 {
        self.sums().relative_speed_variance()
    }
    /// Var(Δq_n), the same for every n: (1/N) Σ_{j≥1} E|Δq̂_j|².
    pub fn vehicle_gap_variance(&self) -> f64 {
        self.sums().vehicle_gap_variance()
    }
    /// Var(p_n), the same for every n (vehicle 1 included): Var[p̄] + Var(p_n − p̄).
    pub fn vehicle_speed_variance(&self) -> f64 {
        self.mean_speed_variance + self.relative_speed_variance()
    }
    /// E\[H/N\], H = ½Σp_n² + ½α²ΣΔq_n² (the Hamiltonian of section 3.1).
    pub fn energy(&self, model: &Model) -> f64 {
        self.sums().energy(model, self.mean_speed, self.mean_speed_variance)
    }
}
