//! The cost of the dense theory of a mixed ring (issue 24), in seconds of the thread's CPU time,
//! for each N given (default 22 50 100 200): a ring of Bando humans at L/N = 7.05 with one
//! linear controlled vehicle in ten, and each part of what `phcf theory` computes for it (the
//! equilibrium and linearisation, the eigenvalues with the worst eigenvector, the continuous and
//! the paper's scheme's limit law at δt = 0.01), then the transient at 2501 record times (the
//! seed's grid, δt = 0.001 to t = 250, a record every 0.1) that a run's theory column needs.
//!
//! `cargo run --release --example mixed_theory_cost -- 22 50 100 200`
use phcf_core::{Control, Fleet, Model, SpeedFunction, TimeGrid, Vehicle};
use phcf_theory::mixed::{Clock, Ring};
use std::hint::black_box;

/// The thread's CPU time in s.
fn cpu_s() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `t` is a valid timespec for clock_gettime to write.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

fn main() {
    let ns: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("N")).collect();
    let ns = if ns.is_empty() { vec![22, 50, 100, 200] } else { ns };
    let human = Control::feedback(0.8, SpeedFunction::bando(2.0, 7.0, 1.5).unwrap()).unwrap();
    let acc = Control::closed_loop(2.0, 1.0, 5.0).unwrap();
    println!(
        "{:>5} {:>10} {:>10} {:>10} {:>10} {:>10} {:>12}",
        "N", "ring", "spectrum", "limit", "scheme", "total", "transient"
    );
    for n in ns {
        let model = Model::new(n, 7.05 * n as f64, 0.5, 0.6, 0.3, human).unwrap();
        let vehicles = (0..n)
            .map(|i| {
                if i % 10 == 0 {
                    Vehicle { class: 1, control: acc, sigma: 0.1 }
                } else {
                    Vehicle { class: 0, control: human, sigma: 0.3 }
                }
            })
            .collect();
        let fleet = Fleet::new(vec!["human".into(), "automated".into()], vehicles).unwrap();
        let t0 = cpu_s();
        let ring = Ring::of(&model, &fleet, None).unwrap();
        let t1 = cpu_s();
        black_box(ring.spectrum());
        let t2 = cpu_s();
        black_box(ring.stationary(Clock::Continuous));
        let t3 = cpu_s();
        black_box(ring.stationary(Clock::EulerMaruyama { dt: 0.01 }));
        let t4 = cpu_s();
        let transient = if n <= 100 {
            let grid = TimeGrid::new(0.001, 250.0, 0.1).unwrap();
            let eq = ring.equilibrium();
            let speeds = vec![eq.speed(); n];
            black_box(ring.transient(
                Clock::EulerMaruyama { dt: 0.001 },
                &grid,
                eq.gaps(),
                &speeds,
            ));
            format!("{:.3}", cpu_s() - t4)
        } else {
            "-".to_string()
        };
        println!(
            "{n:>5} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {transient:>12}",
            t1 - t0,
            t2 - t1,
            t3 - t2,
            t4 - t3,
            t4 - t0
        );
    }
}
