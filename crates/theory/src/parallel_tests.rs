//! The transients on the threads of a pool equal the one-thread transients bit for bit.

use super::*;
use crate::continuous::{transient_sequential, transient_windowed};
use crate::transient::{Transient, at_records_sequential, at_records_windowed};
use crate::{baoab, continuous, euler_maruyama, fixtures};
use phcf_core::{Model, TimeGrid};

/// An open loop (stable) and the closed loop of the seed's Fig. 3 (unstable), N vehicles.
fn models(n: usize) -> Vec<Model> {
    vec![fixtures::models(n)[1], fixtures::fig3(n)]
}

/// δt = 0.01 to t = 0.7, recording every 1, 7 and 35 steps.
fn grids() -> Vec<TimeGrid> {
    [0.01, 0.07, 0.35].into_iter().map(|every| TimeGrid::new(0.01, 0.7, every).unwrap()).collect()
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

/// Every value of `t` as its bits (NaN compared by its bits too).
fn bits(t: &Transient) -> Vec<Vec<u64>> {
    [
        &t.times,
        &t.mean_speed,
        &t.mean_speed_variance,
        &t.speed_variance,
        &t.gap_variance,
        &t.energy,
        &t.vehicle_speed_variance,
        &t.relative_speed_variance,
        &t.vehicle_gap_variance,
    ]
    .iter()
    .map(|v| v.iter().map(|x| x.to_bits()).collect())
    .collect()
}

#[test]
fn the_threads_of_the_pool_are_used_only_inside_it_and_for_long_rings() {
    assert!(!parallel(PARALLEL_MODES), "outside a pool: one thread");
    assert!(pool(3).install(|| parallel(PARALLEL_MODES)));
    assert!(!pool(3).install(|| parallel(PARALLEL_MODES - 1)), "a small ring: one thread");
    assert!(!pool(1).install(|| parallel(PARALLEL_MODES)), "one thread in the pool");
    assert_eq!(
        pool(3).install(|| map_modes(1000, |j| j * j)),
        (0..1000).map(|j| j * j).collect::<Vec<_>>()
    );
}

#[test]
fn euler_maruyama_and_baoab_transients_are_bit_identical_on_any_threads_and_windows() {
    for n in [1000, 1001] {
        for m in models(n) {
            for g in grids() {
                let p0 = m.uniform_speed();
                let what = format!("N = {n}, {m:?}, record every {}", g.record_every());
                let seq =
                    bits(&at_records_sequential(&m, &g, euler_maruyama::recursion(&m, g.dt(), p0)));
                let seq_b = bits(&at_records_sequential(&m, &g, baoab::recursion(&m, g.dt(), p0)));
                assert_eq!(bits(&euler_maruyama::transient(&m, &g, p0)), seq, "{what}");
                assert_eq!(bits(&baoab::transient(&m, &g, p0)), seq_b, "{what}");
                for threads in [1, 3] {
                    let pool = pool(threads);
                    let par = pool.install(|| euler_maruyama::transient(&m, &g, p0));
                    assert_eq!(bits(&par), seq, "{what}, {threads} threads");
                    let par = pool.install(|| baoab::transient(&m, &g, p0));
                    assert_eq!(bits(&par), seq_b, "BAOAB, {what}, {threads} threads");
                    for w in [1, 3] {
                        let r = euler_maruyama::recursion(&m, g.dt(), p0);
                        let par = pool.install(|| at_records_windowed(&m, &g, r, w));
                        assert_eq!(bits(&par), seq, "{what}, {threads} threads, window {w}");
                        let r = baoab::recursion(&m, g.dt(), p0);
                        let par = pool.install(|| at_records_windowed(&m, &g, r, w));
                        assert_eq!(
                            bits(&par),
                            seq_b,
                            "BAOAB, {what}, {threads} threads, window {w}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn continuous_transients_are_bit_identical_on_any_threads_and_windows() {
    let record_times: Vec<f64> =
        (0..8).map(|k| TimeGrid::new(0.01, 0.7, 0.1).unwrap().record_time(k)).collect();
    // Repeated steps (the shared increment reused), a repeated time and a time going back
    // (the propagator restarts from 0).
    let uneven = [0.0, 0.25, 0.5, 0.75, 0.75, 0.3, 0.55, 2.0];
    for n in [1000, 1001] {
        for m in models(n) {
            for times in [&record_times[..], &uneven[..]] {
                let what = format!("N = {n}, {m:?}, times {times:?}");
                let seq = bits(&transient_sequential(&m, times, 1.3));
                assert_eq!(bits(&continuous::transient(&m, times, 1.3)), seq, "{what}");
                for threads in [1, 3] {
                    let pool = pool(threads);
                    let par = pool.install(|| continuous::transient(&m, times, 1.3));
                    assert_eq!(bits(&par), seq, "{what}, {threads} threads");
                    for w in [1, 3] {
                        let par = pool.install(|| transient_windowed(&m, times, 1.3, w));
                        assert_eq!(bits(&par), seq, "{what}, {threads} threads, window {w}");
                    }
                }
            }
        }
    }
}

/// `analysis.transient = "per-record"`: the same moments as the step-by-step recursion up to
/// the rounding (every value within a relative 10⁻¹⁰, the modes and E p̄ of a stable and an
/// unstable model over 70 steps; the rounding of S-step products is of order S·10⁻¹⁶), for both
/// integrators, records every 1, 7 and 35 steps, small and long rings; the same bits on 1 and 3
/// threads; and the exact sampler unchanged (it has no steps).
#[test]
fn the_per_record_transient_is_the_stepwise_one_up_to_rounding() {
    use crate::integrator::{transient, transient_by};
    use phcf_core::{Integrator, TransientMethod};
    let close = |a: &Transient, b: &Transient, what: &str| {
        let (a, b) = (bits(a), bits(b));
        for (col, (x, y)) in a.iter().zip(&b).enumerate() {
            for (k, (x, y)) in x.iter().zip(y).enumerate() {
                let (x, y) = (f64::from_bits(*x), f64::from_bits(*y));
                let tol = 1e-10 * x.abs().max(y.abs()) + 1e-300;
                assert!((x - y).abs() <= tol, "{what}: column {col}, record {k}: {x} against {y}");
            }
        }
    };
    for n in [5, 20, 1000] {
        for m in models(n) {
            for g in grids() {
                let p0 = m.uniform_speed();
                for i in [Integrator::EulerMaruyama, Integrator::Baoab] {
                    let what = format!("{i:?}, N = {n}, {m:?}, every {}", g.record_every());
                    let step = transient(i, &m, &g, p0);
                    let jumped =
                        pool(1).install(|| transient_by(i, &m, &g, p0, TransientMethod::PerRecord));
                    close(&step, &jumped, &what);
                    let on3 =
                        pool(3).install(|| transient_by(i, &m, &g, p0, TransientMethod::PerRecord));
                    assert_eq!(bits(&on3), bits(&jumped), "{what}: 3 threads");
                    // The scenario's default method keeps today's bits.
                    let default = transient_by(i, &m, &g, p0, TransientMethod::default());
                    assert_eq!(bits(&default), bits(&step), "{what}: the default is stepwise");
                }
                let exact = transient_by(Integrator::Exact, &m, &g, p0, TransientMethod::PerRecord);
                assert_eq!(bits(&exact), bits(&transient(Integrator::Exact, &m, &g, p0)));
            }
        }
    }
}
