//! The discrete Lyapunov equation C = A C Aᵀ + Q of a dense map, by doubling (Smith's method):
//! C = Σ_k A^k Q (A^k)ᵀ, summed as S ← S + A_m S A_mᵀ, A_m ← A_m², which doubles the number of
//! terms per product.

use nalgebra::DMatrix;

/// Doublings at most: 2⁶⁴ terms.
const DOUBLINGS: usize = 64;

/// C = Σ_k A^k Q (A^k)ᵀ, when the sum converges (`None` otherwise): the stationary covariance
/// of z⁺ = A z + η, E ηηᵀ = Q. A may keep an eigenvalue 1 on a direction that Q does not feed
/// (the conserved Σ Δq): the sum converges when A decays on the range of Q.
pub(crate) fn discrete(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let mut s = q.clone();
    let mut a = a.clone();
    for _ in 0..DOUBLINGS {
        let add = &a * &s * a.transpose();
        s += &add;
        let (size, total) = (add.amax(), s.amax());
        if !size.is_finite() || !total.is_finite() {
            return None;
        }
        if size <= 1e-17 * total {
            return Some((&s + s.transpose()) * 0.5);
        }
        a = &a * &a;
    }
    None
}
