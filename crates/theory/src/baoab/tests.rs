//! Tests of the BAOAB theory against a dense reference and the continuous-time moments.

use super::*;
use crate::fixtures::{bias_ratios, close, models};
use crate::{continuous, dense, euler_maruyama};
use nalgebra::{DMatrix, SymmetricEigen};

/// BAOAB as a dense linear map of z = (Δq, p), from the blocks of the seed's B =
/// [[0, A], [F, −Γ]]: K = [[I, 0], [hF/2, I]], D = [[I, hA/2], [0, I]], O = diag(I, e^{−Γh}) with
/// the noise diag(0, C), C = σ²(2Γ)^{-1}(I − e^{−2Γh}) from the eigenvectors of the symmetric Γ.
fn dense_baoab(model: &Model, dt: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = model.vehicles();
    let b = dense::b(model);
    let (a, f) = (b.view((0, n), (n, n)).into_owned(), b.view((n, 0), (n, n)).into_owned());
    let gamma = -b.view((n, n), (n, n)).into_owned();
    let eig = SymmetricEigen::new(gamma);
    let s2 = model.sigma() * model.sigma();
    let decay = eig.eigenvalues.map(|l| (-l * dt).exp());
    let var =
        eig.eigenvalues.map(|l| if l > 1e-14 { -(-2.0 * l * dt).exp_m1() / (2.0 * l) } else { dt });
    let v = &eig.eigenvectors;
    let e = v * DMatrix::from_diagonal(&decay) * v.transpose();
    let c = v * DMatrix::from_diagonal(&var) * v.transpose() * s2;
    let id = DMatrix::<f64>::identity(2 * n, 2 * n);
    let mut k = id.clone();
    k.view_mut((n, 0), (n, n)).copy_from(&(&f * (dt / 2.0)));
    let mut d = id.clone();
    d.view_mut((0, n), (n, n)).copy_from(&(&a * (dt / 2.0)));
    let mut o = id.clone();
    o.view_mut((n, n), (n, n)).copy_from(&e);
    let mut noise = DMatrix::zeros(2 * n, 2 * n);
    noise.view_mut((n, n), (n, n)).copy_from(&c);
    let kd = &k * &d;
    (&kd * o * &d * &k, &kd * noise * kd.transpose())
}

#[test]
fn mode_maps_are_the_dft_blocks_of_the_dense_baoab() {
    for m in models(6).into_iter().chain(models(5)) {
        for dt in [0.4, 0.02] {
            let (dm, dq) = dense_baoab(&m, dt);
            for (j, (mj, qj)) in dense::to_modes(&dm).iter().zip(dense::to_modes(&dq)).enumerate() {
                assert!((mj - step(&m, dt, j)).norm() < 1e-12, "M_{j} of {m:?} at {dt}");
                let q = noise(&m, dt, j);
                assert!((qj - q).norm() < 1e-12 * q.norm().max(1e-300), "Q_{j} of {m:?}");
            }
        }
    }
}

#[test]
fn moments_converge_to_the_continuous_ones_with_order_two() {
    // Weak order 2: the exact bias at T = 3 falls by 4 per halving of δt (ratio in (3.4, 4.6)).
    for m in models(8) {
        let ratios = bias_ratios(&m, [0.04, 0.02, 0.01], |dt, k| moments(&m, dt, k, 1.2));
        assert!(ratios.iter().flatten().all(|r| (3.4..4.6).contains(r)), "{m:?}: {ratios:?}");
        let exact = continuous::moments(&m, 3.0, 1.2);
        // p̄ is the exact OU process at every δt.
        let s = moments(&m, 0.1, 30, 1.2);
        assert!(close(s.mean_speed, exact.mean_speed, 1e-13), "{m:?}");
        assert!(close(s.mean_speed_variance, exact.mean_speed_variance, 1e-12), "{m:?}");
    }
}

#[test]
fn long_runs_reach_the_stationary_law_and_the_transient_follows_the_grid() {
    for m in &models(6)[1..3] {
        let dt = 0.1;
        let s = stationary(m, dt).moments().unwrap();
        let late = moments(m, dt, 10_000, 0.0);
        assert!(close(late.speed_variance(), s.speed_variance(), 1e-12));
        assert!(close(late.energy(m), s.energy(m), 1e-12));
        let grid = TimeGrid::new(dt, 2.0, 0.5).unwrap();
        let tr = transient(m, &grid, 0.0);
        let mo = moments(m, dt, 15, 0.0);
        assert_eq!(tr.times, vec![0.0, 0.5, 1.0, 1.5, 2.0]);
        assert_eq!(tr.speed_variance[3], mo.speed_variance());
    }
}

#[test]
fn baoab_is_closer_to_the_continuous_limit_than_euler_maruyama() {
    let m = &models(8)[2];
    let c = continuous::stationary(m).speed_variance.unwrap();
    let (b, e) = (stationary(m, 0.05), euler_maruyama::stationary(m, 0.05));
    let (b, e) = (b.speed_variance.unwrap(), e.speed_variance.unwrap());
    assert!((b - c).abs() < 0.1 * (e - c).abs(), "BAOAB {b}, EM {e}, exact {c}");
}
