//! Tests of the BAOAB theory against a dense reference and the continuous-time moments.

use super::*;
use crate::fixtures::{bias_ratios, close, models};
use crate::{continuous_moments, dense, scheme_stationary};
use nalgebra::{DMatrix, SymmetricEigen};
use phcf_core::Control;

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
                assert!((mj - baoab_step(&m, dt, j)).norm() < 1e-12, "M_{j} of {m:?} at {dt}");
                let q = baoab_noise(&m, dt, j);
                assert!((qj - q).norm() < 1e-12 * q.norm().max(1e-300), "Q_{j} of {m:?}");
            }
        }
    }
}

#[test]
fn moments_converge_to_the_continuous_ones_with_order_two() {
    // Weak order 2: the exact bias at T = 3 falls by 4 per halving of δt (ratio in (3.4, 4.6)).
    for m in models(8) {
        let ratios = bias_ratios(&m, [0.04, 0.02, 0.01], |dt, k| baoab_moments(&m, dt, k, 1.2));
        assert!(ratios.iter().flatten().all(|r| (3.4..4.6).contains(r)), "{m:?}: {ratios:?}");
        let exact = continuous_moments(&m, 3.0, 1.2);
        // p̄ is the exact OU process at every δt.
        let s = baoab_moments(&m, 0.1, 30, 1.2);
        assert!(close(s.mean_speed, exact.mean_speed, 1e-13), "{m:?}");
        assert!(close(s.mean_speed_variance, exact.mean_speed_variance, 1e-12), "{m:?}");
    }
}

#[test]
fn long_runs_reach_the_stationary_law_and_the_transient_follows_the_grid() {
    for m in &models(6)[1..3] {
        let dt = 0.1;
        let s = baoab_stationary(m, dt).moments().unwrap();
        let late = baoab_moments(m, dt, 10_000, 0.0);
        assert!(close(late.speed_variance(), s.speed_variance(), 1e-12));
        assert!(close(late.energy(m), s.energy(m), 1e-12));
        let grid = TimeGrid::new(dt, 2.0, 0.5).unwrap();
        let tr = baoab_transient(m, &grid, 0.0);
        let mo = baoab_moments(m, dt, 15, 0.0);
        assert_eq!(tr.times, vec![0.0, 0.5, 1.0, 1.5, 2.0]);
        assert_eq!(tr.speed_variance[3], mo.speed_variance());
    }
}

#[test]
fn stability_limits_of_the_undamped_oscillator_and_of_the_mean_speed() {
    // γ = β = 0: both schemes are Störmer–Verlet-like on the modes ω_j² = α²μ_j, stable iff
    // δt α √μ_j < 2 for every j; μ_max = 4 for an even N, so the limit is 1/α.
    let m = Model::new(6, 30.0, 0.8, 0.0, 1.0, Control::None).unwrap();
    for integrator in [Integrator::EulerMaruyama, Integrator::Baoab] {
        let limit = stability_limit(integrator, &m).unwrap();
        assert!(close(limit, 1.0 / 0.8, 1e-8), "{integrator:?}: {limit}");
    }
    // The exact sampler is exact at every step: no limit.
    assert_eq!(stability_limit(Integrator::Exact, &m), None);
    // The paper's scheme loses p̄ at γδt = 2 (its strongly damped modes a little earlier);
    // BAOAB's O step is exact, so its limit is far larger.
    let slow = Model::new(6, 42.0, 0.1, 0.0, 1.0, Control::open_loop(5.0, 2.0).unwrap()).unwrap();
    let em = stability_limit(Integrator::EulerMaruyama, &slow).unwrap();
    assert!(em <= 0.4 * (1.0 + 1e-9) && em > 0.39, "2/γ: {em}");
    assert!(stability_limit(Integrator::Baoab, &slow).unwrap() > em);
    // At the limit the scheme's own verdict flips (stable models).
    for m in &models(8)[1..3] {
        for integrator in [Integrator::EulerMaruyama, Integrator::Baoab] {
            let limit = stability_limit(integrator, m).unwrap();
            let s = |dt| stability_of(integrator, m, dt);
            assert!(s(0.99 * limit).stable, "{integrator:?} {m:?} below {limit}");
            assert!(!s(1.01 * limit).converges(), "{integrator:?} {m:?} above {limit}");
        }
    }
}

#[test]
fn baoab_is_closer_to_the_continuous_limit_than_the_paper_scheme() {
    let m = &models(8)[2];
    let c = crate::stationary(m).speed_variance.unwrap();
    let (b, e) = (baoab_stationary(m, 0.05), scheme_stationary(m, 0.05));
    let (b, e) = (b.speed_variance.unwrap(), e.speed_variance.unwrap());
    assert!((b - c).abs() < 0.1 * (e - c).abs(), "BAOAB {b}, EM {e}, exact {c}");
}

/// `stability_limit` as it was: the same scan and bisection ([`first_failure`]) with the whole
/// `stability_of` at every δt.
fn stability_limit_reference(integrator: Integrator, model: &Model) -> Option<f64> {
    let bounded: Vec<usize> = (1..model.vehicles())
        .filter(|&j| {
            let (a, b) = characteristic(model, j);
            quadratic_roots(a, b).iter().all(|l| l.re <= 0.0)
        })
        .collect();
    first_failure(|dt: f64| {
        if integrator == Integrator::EulerMaruyama && model.gamma() * dt >= 2.0 {
            return false;
        }
        let radius = stability_of(integrator, model, dt).spectral_radius;
        bounded.iter().all(|&j| radius[j] <= 1.0 + NEUTRAL)
    })
}

#[test]
fn stability_limits_from_the_reused_coefficients_are_those_of_the_whole_stability() {
    for n in [5, 20, 300] {
        for m in models(n) {
            for dt in [1e-3, 0.05, 0.7] {
                let whole = crate::scheme_stability(&m, dt).spectral_radius;
                for (j, r) in whole.iter().enumerate() {
                    let fast = radius_of(kappa_of(characteristic(&m, j), dt), dt);
                    assert_eq!(fast.to_bits(), r.to_bits(), "{m:?}, δt = {dt}, mode {j}");
                }
            }
            for integrator in [Integrator::EulerMaruyama, Integrator::Baoab] {
                let want = stability_limit_reference(integrator, &m).map(f64::to_bits);
                assert_eq!(stability_limit(integrator, &m).map(f64::to_bits), want, "{m:?}");
                let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
                let par = pool.install(|| stability_limit(integrator, &m)).map(f64::to_bits);
                assert_eq!(par, want, "{m:?}, 3 threads");
            }
        }
    }
}
