//! The eigenvalues λ_{j,k} of B, mode by mode, from the seed's characteristic equations.

use crate::modes::{characteristic, quadratic_roots};
use nalgebra::Complex;
use phcf_core::Model;

/// The eigenvalues [λ_{j,0}, λ_{j,1}] of B for every mode j = 0, …, N−1: the roots of the factor
/// j of the seed's characteristic equation (sections 3.1–3.3),
///
/// λ_{j,k} = ½[−(βμ_j + γ) + (−1)^k √((βμ_j + γ)² − 4(α²μ_j + (γ/T)(1 − ω^j)))],
///
/// with the term (γ/T)(1 − ω^j) for the closed loop only and √ the principal root (so
/// Re λ_{j,0} ≥ Re λ_{j,1}). Mode 0 gives the seed's λ_{0,0} = 0 and λ_{0,1} = −γ. The second
/// root is evaluated through Vieta's product (λ_{j,0} λ_{j,1} = α²μ_j + …) to avoid cancellation.
pub fn eigenvalues(model: &Model) -> Vec<[Complex<f64>; 2]> {
    // Mode by mode, on the current pool's threads for long rings (the same bits).
    crate::parallel::map_modes(model.vehicles(), |j| {
        let (a, b) = characteristic(model, j);
        quadratic_roots(a, b)
    })
}

/// max Re λ_{j,k} over the deviation modes j = 1, …, N−1 and k ∈ {0, 1} (mode 0 holds the
/// structural zero eigenvalue and −γ). Negative iff the deviation process converges.
pub fn max_re_lambda(model: &Model) -> f64 {
    eigenvalues(model)[1..].iter().flatten().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense;
    use crate::fixtures::fig3;
    use phcf_core::Control;

    fn regimes(n: usize) -> Vec<Model> {
        let l = 7.05 * n as f64;
        let c = |g, t, ell| Control::closed_loop(g, t, ell).unwrap();
        vec![
            // (β = α = 1 would make mode N/2 of N = 2 defective: (βμ)² = 4α²μ at μ = 4.)
            Model::new(n, l, 1.0, 0.9, 1.0, Control::None).unwrap(),
            Model::new(n, l, 0.7, 0.3, 1.0, Control::None).unwrap(),
            Model::new(n, l, 0.6, 0.0, 1.0, Control::None).unwrap(),
            Model::new(n, l, 0.5, 1.0, 1.0, Control::open_loop(0.1, 2.05).unwrap()).unwrap(),
            Model::new(n, l, 0.0, 0.8, 1.0, Control::open_loop(0.4, 1.0).unwrap()).unwrap(),
            fig3(n),
            Model::new(n, l, 1.2, 0.3, 1.0, c(0.7, 1.6, 2.0)).unwrap(),
        ]
    }

    /// Matches the closed form against the dense eigenvalues as multisets: each closed-form
    /// eigenvalue takes the nearest unused dense one.
    fn assert_same_multiset(closed: &[Complex<f64>], dense: &[Complex<f64>], what: &str) {
        assert_eq!(closed.len(), dense.len());
        let mut used = vec![false; dense.len()];
        for l in closed {
            let (i, d) = dense
                .iter()
                .enumerate()
                .filter(|(i, _)| !used[*i])
                .map(|(i, x)| (i, (x - l).norm()))
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .unwrap();
            used[i] = true;
            assert!(d <= 1e-9 * l.norm().max(1.0), "{what}: λ = {l} is {d} from the dense one");
        }
    }

    #[test]
    fn closed_form_matches_the_dense_b_of_the_seed() {
        for n in [2, 3, 5, 8, 20] {
            for m in regimes(n) {
                let closed: Vec<_> = eigenvalues(&m).into_iter().flatten().collect();
                let dense = dense::eigenvalues(&dense::b(&m));
                assert_same_multiset(&closed, &dense, &format!("N = {n}, {m:?}"));
            }
        }
    }

    #[test]
    fn roots_solve_their_polynomial_in_the_seed_order() {
        for m in regimes(20) {
            for (j, [l0, l1]) in eigenvalues(&m).into_iter().enumerate() {
                let (a, b) = characteristic(&m, j);
                for l in [l0, l1] {
                    let scale = (l * l).norm() + (a * l).norm() + b.norm() + 1e-300;
                    assert!((l * l + a * l + b).norm() <= 1e-14 * scale);
                }
                assert!(l0.re >= l1.re - 1e-15 * a.norm(), "k = 0 has the principal root");
                let naive = (-a + (a * a - 4.0 * b).sqrt()) / 2.0;
                assert!((naive - l0).norm() <= 1e-12 * (1.0 + a.norm()));
            }
        }
    }

    #[test]
    fn mode_zero_holds_the_structural_zero_and_minus_gamma() {
        for m in regimes(5) {
            let [l0, l1] = eigenvalues(&m)[0];
            assert_eq!((l0, l1), (Complex::ZERO, Complex::new(-m.gamma(), 0.0)), "{m:?}");
        }
    }

    #[test]
    fn marginal_modes_have_real_part_exactly_zero() {
        // Uncontrolled without alignment: λ = ±iα√μ_j; open loop without potential: λ = 0.
        let m = Model::new(6, 30.0, 0.6, 0.0, 1.0, Control::None).unwrap();
        assert_eq!(max_re_lambda(&m), 0.0);
        let [l0, l1] = eigenvalues(&m)[3];
        assert_eq!((l0.re, l1.re), (0.0, 0.0));
        assert!((l0.im.abs() - 1.2).abs() < 1e-15 && (l0 + l1).norm() < 1e-15, "±iα√μ_3 = ±1.2i");
        let m = Model::new(6, 30.0, 0.0, 1.0, 1.0, Control::open_loop(0.5, 1.0).unwrap()).unwrap();
        assert_eq!(max_re_lambda(&m), 0.0);
    }
}
