//! The Fourier modes of the ring: every N×N block of the seed's B is circulant, so the unitary
//! DFT x̂_j = N^{-1/2} Σ_n x_n ω^{-jn}, ω = e^{2πi/N}, splits z = (Δq, p) into N independent
//! two-dimensional complex modes ẑ_j = (Δq̂_j, p̂_j) (seed, section 3).
//!
//! Here: the 2×2 matrix of one mode ([`ModeMatrix`]), the continuous-time drift B_j of mode j
//! ([`drift`]) and its noise ([`noise`]); the one-step maps of the integrators are built from
//! them ([`crate::euler_maruyama::step`], [`crate::baoab::step`]).

use nalgebra::{Complex, Matrix2};
use phcf_core::Model;

/// A 2×2 complex matrix acting on one Fourier mode ẑ_j = (Δq̂_j, p̂_j), gap first: a drift B_j,
/// a one-step map M_j, a noise covariance Q_j, or a covariance P_j = E[ẑ_j ẑ_j*].
pub type ModeMatrix = Matrix2<Complex<f64>>;

/// The wave numbers of mode j. They are computed from the half angle πj/N and for j ≤ N/2 only,
/// so that μ_{N−j} = μ_j and ω^{N−j} = conj(ω^j) hold exactly in floating point.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Wave {
    /// μ_j = 2 − 2cos(2πj/N) = 4 sin²(πj/N) ∈ [0, 4] (seed, characteristic equations).
    pub(crate) mu: f64,
    /// 1 − ω^j = (1 − c_j) − i s_j.
    pub(crate) one_minus_omega: Complex<f64>,
    /// 1 + c_j = 2 cos²(πj/N), with c_j = cos(2πj/N).
    pub(crate) one_plus_cos: f64,
}

/// The wave of mode j on a ring of N vehicles.
///
/// # Panics
/// If j ≥ N.
pub(crate) fn wave(n: usize, j: usize) -> Wave {
    assert!(j < n, "mode j = {j} out of range for N = {n}");
    let k = j.min(n - j);
    let (s, c) = if 2 * k == n {
        (1.0, 0.0)
    } else {
        (std::f64::consts::PI * k as f64 / n as f64).sin_cos()
    };
    // s_j = sin(2πj/N) = 2 sin cos of the half angle; s_{N−k} = −s_k.
    let sin = if k == j { 2.0 * s * c } else { -2.0 * s * c };
    let one_minus_cos = 2.0 * s * s;
    Wave {
        mu: 4.0 * s * s,
        one_minus_omega: Complex::new(one_minus_cos, -sin),
        one_plus_cos: 2.0 * c * c,
    }
}

/// B_j, the drift of mode j of the seed's Ornstein-Uhlenbeck process dz = Bz dt + Σ dW
/// (Eq. (OU); B of sections 3.1–3.3, with c_gap = γ/T for the closed loop and 0 otherwise):
///
/// ```text
///        ⎡ 0                          ω^j − 1  ⎤
/// B_j =  ⎣ c_gap + α² (1 − ω^{−j})   −βμ_j − γ ⎦
/// ```
///
/// from (Ap)_n = p_{n+1} − p_n ↦ (ω^j − 1) p̂_j, −α²Aᵀ ↦ α²(1 − ω^{−j}) and −βAᵀA ↦ −βμ_j. Its
/// characteristic polynomial is the factor j of the seed's characteristic equation,
/// λ² + λ(βμ_j + γ) + α²μ_j + c_gap (1 − ω^j). Mode 0 is (Δq̂_0, p̂_0) = (L/√N, √N p̄) without
/// the constant forcing √N (c0 + c_gap L/N).
///
/// # Panics
/// If j ≥ N.
pub fn drift(model: &Model, j: usize) -> ModeMatrix {
    let d = model.drift();
    let w = wave(model.vehicles(), j);
    ModeMatrix::new(
        Complex::new(0.0, 0.0),
        -w.one_minus_omega,
        d.c_gap + d.alpha2 * w.one_minus_omega.conj(),
        Complex::new(-d.gamma - d.beta * w.mu, 0.0),
    )
}

/// Q, the noise covariance of every mode in continuous time: ΣΣ* in mode coordinates,
/// diag(0, σ²), since the DFT of the standard Brownian motion W is unitary (E|dŴ_j|² = dt).
pub fn noise(model: &Model) -> ModeMatrix {
    let s2 = model.sigma() * model.sigma();
    ModeMatrix::new(Complex::ZERO, Complex::ZERO, Complex::ZERO, Complex::new(s2, 0.0))
}

/// The coefficients (a_j, b_j) of the characteristic polynomial λ² + a_j λ + b_j of mode j:
/// a_j = βμ_j + γ, b_j = α²μ_j + c_gap (1 − ω^j) (seed, sections 3.1–3.3).
pub(crate) fn characteristic(model: &Model, j: usize) -> (Complex<f64>, Complex<f64>) {
    let d = model.drift();
    let w = wave(model.vehicles(), j);
    let a = Complex::new(d.beta * w.mu + d.gamma, 0.0);
    let b = d.alpha2 * w.mu + d.c_gap * w.one_minus_omega;
    (a, b)
}

/// The roots of λ² + aλ + b = 0, ordered [b/r, r] with r = −(a + s)/2 and s = ±√(a² − 4b) the
/// root with Re(ā s) ≥ 0 (no cancellation in a + s; the second root from Vieta, r₀ r₁ = b).
///
/// For real a ≥ 0, s is the principal square root and the order is the seed's: index k = 0 is
/// ½[−a + √(a² − 4b)] and k = 1 is ½[−a − √(a² − 4b)].
///
/// Where a² − 4b overflows (γ near 10³⁰⁸) the roots are those of the polynomial scaled by
/// c = max(|a|, √|b|), λ = cν with ν² + (a/c)ν + b/c² = 0; elsewhere the bits are unscaled.
pub(crate) fn quadratic_roots(a: Complex<f64>, b: Complex<f64>) -> [Complex<f64>; 2] {
    let disc = a * a - 4.0 * b;
    let c = a.norm().max(b.norm().sqrt());
    if !disc.is_finite() && a.is_finite() && b.is_finite() && c.is_finite() && c > 0.0 {
        let (a, b) = (a / c, b / c / c);
        return roots_of(a, b, a * a - 4.0 * b).map(|nu| nu * c);
    }
    roots_of(a, b, disc)
}

/// The roots of λ² + aλ + b = 0 from the discriminant `disc` = a² − 4b (see
/// [`quadratic_roots`]).
fn roots_of(a: Complex<f64>, b: Complex<f64>, disc: Complex<f64>) -> [Complex<f64>; 2] {
    let mut s = disc.sqrt();
    if (a.conj() * s).re < 0.0 {
        s = -s;
    }
    let r1 = -(a + s) / 2.0;
    // r1 = 0 only if a = s = 0, hence b = 0: a double root at 0.
    let r0 = if r1 == Complex::ZERO { Complex::ZERO } else { b / r1 };
    [r0, r1]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense;
    use phcf_core::Control;

    #[test]
    fn waves_are_exact_at_the_symmetric_points() {
        let w = wave(8, 4);
        assert_eq!((w.mu, w.one_minus_omega, w.one_plus_cos), (4.0, Complex::new(2.0, 0.0), 0.0));
        let w = wave(8, 0);
        assert_eq!((w.mu, w.one_minus_omega, w.one_plus_cos), (0.0, Complex::ZERO, 2.0));
        for n in [2, 3, 5, 8, 20] {
            for j in 1..n {
                let (a, b) = (wave(n, j), wave(n, n - j));
                assert_eq!(a.mu, b.mu);
                assert_eq!(a.one_minus_omega, b.one_minus_omega.conj());
                let theta = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
                assert!((a.mu - (2.0 - 2.0 * theta.cos())).abs() < 1e-14);
                let om = Complex::new(theta.cos(), theta.sin());
                assert!((a.one_minus_omega - (1.0 - om)).norm() < 1e-14);
            }
        }
    }

    #[test]
    fn the_dft_block_diagonalises_the_dense_b() {
        let models = [
            Model::new(5, 30.0, 0.7, 0.4, 1.0, Control::None).unwrap(),
            Model::new(6, 30.0, 0.5, 1.0, 0.8, Control::open_loop(0.1, 2.0).unwrap()).unwrap(),
            Model::new(7, 50.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.3, 5.0).unwrap())
                .unwrap(),
        ];
        for m in models {
            let blocks = dense::to_modes(&dense::b(&m));
            for (j, bj) in blocks.iter().enumerate() {
                assert!((bj - drift(&m, j)).norm() < 1e-13, "{m:?} j = {j}");
            }
            let q = dense::to_modes(&dense::noise(&m));
            for qj in &q {
                assert!((qj - noise(&m)).norm() < 1e-13);
            }
        }
    }
}
