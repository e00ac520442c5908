//! Tests of the Euler–Maruyama theory against a dense reference and the continuous-time
//! eigenvalues.

use super::*;
use crate::continuous::max_re_lambda;
use crate::dense;
use crate::fixtures::{self, fig3};
use phcf_core::Control;

/// An uncontrolled and an open-loop model, the seed's Fig. 3 on 7 vehicles and a stable closed
/// loop on 8.
fn models() -> Vec<Model> {
    vec![
        Model::new(5, 35.0, 0.7, 0.4, 1.0, Control::None).unwrap(),
        Model::new(6, 42.0, 0.5, 1.0, 0.8, Control::open_loop(0.1, 2.05).unwrap()).unwrap(),
        fig3(7),
        fixtures::models(8)[2],
    ]
}

#[test]
fn mode_maps_are_the_dft_blocks_of_the_dense_euler_maruyama() {
    for m in models() {
        for dt in [0.3, 0.01] {
            let (dm, dq) = dense::euler_maruyama(&m, dt);
            for (j, (mj, qj)) in dense::to_modes(&dm).iter().zip(dense::to_modes(&dq)).enumerate() {
                assert!((mj - step(&m, dt, j)).norm() < 1e-13, "M_{j} of {m:?}");
                let q = noise(&m, dt, j);
                assert!((qj - q).norm() < 1e-13 * q.norm(), "Q_{j} of {m:?}");
            }
        }
    }
}

#[test]
fn eigenvalues_match_the_mode_maps_and_the_dense_euler_maruyama() {
    for m in models() {
        let dt = 0.05;
        let eig = eigenvalues(&m, dt);
        for (j, [m0, m1]) in eig.iter().enumerate() {
            let mj = step(&m, dt, j);
            let (tr, det) = (mj.trace(), mj.determinant());
            assert!((m0 + m1 - tr).norm() < 1e-14 && (m0 * m1 - det).norm() < 1e-14);
            let w = 1.0 - dt * (m.beta() * crate::modes::wave(m.vehicles(), j).mu + m.gamma());
            assert!((det - w).norm() < 1e-15, "det M_j = 1 − δt(βμ_j + γ)");
        }
        let mut dense: Vec<_> =
            dense::euler_maruyama(&m, dt).0.complex_eigenvalues().iter().copied().collect();
        for l in eig.iter().flatten() {
            let i = (0..dense.len())
                .min_by(|&a, &b| (dense[a] - l).norm().total_cmp(&(dense[b] - l).norm()))
                .unwrap();
            assert!((dense.swap_remove(i) - l).norm() < 1e-9);
        }
    }
}

#[test]
fn mode_zero_and_the_mean_speed() {
    let m = &models()[2];
    let s = stability(m, 0.01);
    let [m0, m1] = eigenvalues(m, 0.01)[0];
    assert!(m0 == Complex::new(1.0, 0.0) && (m1 - 0.99).norm() < 1e-15);
    assert_eq!(s.spectral_radius[0], 1.0);
    assert!(s.mean_speed_converges);
    assert!(!stability(m, 2.5).mean_speed_converges, "γδt > 2");
    assert!(!stability(&models()[0], 0.01).mean_speed_converges, "γ = 0");
}

#[test]
fn growth_rate_converges_to_max_re_lambda_with_order_one() {
    for m in models() {
        let exact = max_re_lambda(&m);
        let err: Vec<f64> =
            [0.04, 0.02, 0.01, 0.005].iter().map(|&dt| growth_rate(&m, dt) - exact).collect();
        for w in err.windows(2) {
            let ratio = w[0] / w[1];
            assert!((1.6..2.5).contains(&ratio), "{m:?}: errors {err:?}");
        }
        assert_eq!(stability(&m, 0.005).stable, exact < 0.0);
    }
}

#[test]
fn symplectic_oscillator_is_neutral_and_large_steps_are_unstable() {
    // γ = β = 0: det M_j = 1 and |tr M_j| < 2 for δt α√μ_j < 2: |m_{j,k}| = 1 exactly.
    let m = Model::new(6, 30.0, 1.0, 0.0, 1.0, Control::None).unwrap();
    let s = stability(&m, 0.5);
    assert!(s.growth_rate.abs() < 1e-14, "neutral up to rounding: {}", s.growth_rate);
    assert!(stability(&m, 1.1).growth_rate > 0.0, "δt α √4 > 2 is unstable");
    let stable = &models()[3];
    assert!(stability(stable, 0.01).stable && !stability(stable, 1.5).stable);
}
