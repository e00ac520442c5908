//! Covariances of one complex 2-dim linear mode: the continuous and discrete Lyapunov
//! equations and the covariance of an Ornstein-Uhlenbeck increment.

use crate::modes::ModeMatrix;
use nalgebra::{Complex, Matrix4, Vector4};

/// Solves the 4×4 system op · vec(P) = vec(rhs), column-major vec, and returns the Hermitian part
/// of P (None if op is singular).
fn solve_vec(op: Matrix4<Complex<f64>>, rhs: &ModeMatrix) -> Option<ModeMatrix> {
    let v = Vector4::new(rhs[(0, 0)], rhs[(1, 0)], rhs[(0, 1)], rhs[(1, 1)]);
    let x = op.lu().solve(&v)?;
    let p = ModeMatrix::new(x[0], x[2], x[1], x[3]);
    Some((p + p.adjoint()) * Complex::new(0.5, 0.0))
}

/// The 4×4 matrix of X ↦ L X R* on column-major vec(X): conj(R) ⊗ L.
fn sandwich(l: &ModeMatrix, r: &ModeMatrix) -> Matrix4<Complex<f64>> {
    Matrix4::from_fn(|i, k| r[(i / 2, k / 2)].conj() * l[(i % 2, k % 2)])
}

/// P with B P + P B* + Q = 0: the stationary covariance of dz = Bz dt + dη, E[dη dη*] = Q dt,
/// for a stable B (every Re λ < 0; the operator is regular iff λ_a + conj(λ_b) ≠ 0 for all
/// eigenvalue pairs, so None only in marginal cases).
pub(crate) fn continuous_lyapunov(b: &ModeMatrix, q: &ModeMatrix) -> Option<ModeMatrix> {
    let id = ModeMatrix::identity();
    solve_vec(sandwich(b, &id) + sandwich(&id, b), &(-q))
}

/// P with P = M P M* + Q: the stationary covariance of z⁺ = M z + η, E[ηη*] = Q, for ρ(M) < 1
/// (regular iff m_a conj(m_b) ≠ 1 for all eigenvalue pairs).
pub(crate) fn discrete_lyapunov(m: &ModeMatrix, q: &ModeMatrix) -> Option<ModeMatrix> {
    solve_vec(Matrix4::identity() - sandwich(m, m), q)
}

/// The exact transition of dz = Bz dt + dη over a time h: z(h) = e^{Bh} z(0) + w with
/// E[ww*] = P(h) = ∫_0^h e^{Bs} Q e^{B*s} ds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Increment {
    /// e^{Bh}.
    pub(crate) exp: ModeMatrix,
    /// P(h).
    pub(crate) cov: ModeMatrix,
}

/// The increment over h ≥ 0 by scaling and squaring of Van Loan's pair (e^{Bh}, P(h)):
/// on h/2^s with ‖B‖₁h/2^s ≤ 1/4, e^{Bh} = Σ (Bh)^k/k! and P(h) = Σ_{k≥0} h^{k+1}/(k+1)! 𝓛^k(Q)
/// with 𝓛(X) = BX + XB* (the Taylor series of the integrand at 0), then s doublings
/// P(2h) = P(h) + e^{Bh} P(h) e^{B*h}, e^{2Bh} = (e^{Bh})². Every doubling adds a positive
/// semidefinite term, so stable and unstable modes alike lose no accuracy.
pub(crate) fn ou_increment(b: &ModeMatrix, q: &ModeMatrix, h: f64) -> Increment {
    assert!(h >= 0.0 && h.is_finite(), "time step h = {h} must be finite and >= 0");
    let norm = b.column_iter().map(|c| c.iter().map(|z| z.norm()).sum::<f64>()).fold(0.0, f64::max);
    let mut s = 0;
    let mut small = h;
    while norm * small > 0.25 {
        small *= 0.5;
        s += 1;
    }
    let bh = b * Complex::new(small, 0.0);
    let (mut exp, mut term) = (ModeMatrix::identity(), ModeMatrix::identity());
    // 𝓛^k(Q) h^{k+1}/(k+1)!, from the previous term times 𝓛 h/(k+2).
    let mut cov_term = q * Complex::new(small, 0.0);
    let mut cov = cov_term;
    for k in 1..40 {
        term = term * bh / Complex::new(k as f64, 0.0);
        exp += term;
        cov_term = (bh * cov_term + cov_term * bh.adjoint()) / Complex::new((k + 1) as f64, 0.0);
        cov += cov_term;
        if term.norm() <= 1e-18 * exp.norm() && cov_term.norm() <= 1e-18 * cov.norm() {
            break;
        }
    }
    for _ in 0..s {
        cov += exp * cov * exp.adjoint();
        exp *= exp;
    }
    Increment { exp, cov: (cov + cov.adjoint()) * Complex::new(0.5, 0.0) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn c(re: f64, im: f64) -> Complex<f64> {
        Complex::new(re, im)
    }

    /// A stable, non-normal complex drift and the noise of a mode: B_1 of the closed loop with
    /// N = 8, α = 1, β = 0.5, γ = T = 1 (e = ω − 1, b = γ/T + α²(1 − ω̄), d = −γ − βμ_1).
    fn stable() -> (ModeMatrix, ModeMatrix) {
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let b = ModeMatrix::new(c(0.0, 0.0), c(r - 1.0, r), c(2.0 - r, r), c(r - 2.0, 0.0));
        let q = ModeMatrix::new(c(0.0, 0.0), c(0.0, 0.0), c(0.0, 0.0), c(0.8, 0.0));
        (b, q)
    }

    #[test]
    fn lyapunov_residuals_vanish() {
        let (b, q) = stable();
        let p = continuous_lyapunov(&b, &q).unwrap();
        assert!((b * p + p * b.adjoint() + q).norm() < 1e-14);
        assert!((p - p.adjoint()).norm() == 0.0 && p[(0, 0)].re > 0.0 && p.determinant().re > 0.0);
        let m = ModeMatrix::identity() + b * c(0.1, 0.0);
        let p = discrete_lyapunov(&m, &q).unwrap();
        assert!((m * p * m.adjoint() + q - p).norm() < 1e-12 * p.norm());
    }

    #[test]
    fn increment_matches_the_van_loan_block_exponential() {
        let (b, q) = stable();
        for h in [0.0, 0.01, 0.7, 3.0] {
            // exp([[−B, Q], [0, B*]] h) = [[·, F12], [0, F22]], P(h) = F22* F12, e^{Bh} = F22*.
            let mut blk = DMatrix::<Complex<f64>>::zeros(4, 4);
            blk.view_mut((0, 0), (2, 2)).copy_from(&(-b * c(h, 0.0)));
            blk.view_mut((0, 2), (2, 2)).copy_from(&(q * c(h, 0.0)));
            blk.view_mut((2, 2), (2, 2)).copy_from(&(b.adjoint() * c(h, 0.0)));
            let f = blk.exp();
            let f22a = f.view((2, 2), (2, 2)).adjoint();
            let cov = &f22a * f.view((0, 2), (2, 2));
            let inc = ou_increment(&b, &q, h);
            assert!((inc.exp - &f22a).norm() < 1e-13, "h = {h}");
            assert!((inc.cov - &cov).norm() < 1e-13 * (1.0 + cov.norm()), "h = {h}");
        }
    }

    #[test]
    fn increment_tends_to_the_stationary_law_and_grows_when_unstable() {
        let (b, q) = stable();
        let p = continuous_lyapunov(&b, &q).unwrap();
        let inc = ou_increment(&b, &q, 2000.0); // slowest Re λ ≈ −0.21
        assert!((inc.cov - p).norm() < 1e-13 * p.norm() && inc.exp.norm() < 1e-30);
        // An unstable scalar-like mode: B = diag(0.1, 0.1), Q = I: P(t) = (e^{0.2t} − 1)/0.2 · I.
        let u = ModeMatrix::identity() * c(0.1, 0.0);
        let inc = ou_increment(&u, &ModeMatrix::identity(), 50.0);
        let want = (10.0f64).exp_m1() / 0.2;
        assert!((inc.cov[(0, 0)].re - want).abs() < 1e-12 * want);
    }
}
