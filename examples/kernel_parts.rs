//! The per-part cost of a replica group (issue 19), in ns per vehicle-step on one core, for every
//! instruction set of this machine: the normals alone (`ReplicaGroup::normals`: Philox words,
//! the ziggurat's common case, the redone lanes), the kernel alone (`ReplicaGroup::step_with`
//! with fixed normals), the whole step (`ReplicaGroup::advance`) and BAOAB's
//! (`BaoabGroup::advance`, δt = 0.001), and the normals through the whole ring's rows instead
//! of the AVX-512F window of long rings (`whole`; the same as `normals` where no window is
//! used), on the closed-loop ring of Fig. 3 at density
//! L/N = 7.05 for each N given (default 20 1000).
//!
//! Each figure is the smallest of 15 repetitions of about 2·10⁵ vehicle-steps per lane group,
//! timed by the thread's CPU clock (`CLOCK_THREAD_CPUTIME_ID`): on a shared machine the time the
//! thread waits for a core is not counted, and the minimum drops the repetitions that other
//! processes slowed down (they still share caches and, with SMT, the core).
//!
//! `cargo run --release --example kernel_parts -- 20 100 1000 10000` (`KERNEL_PARTS_ISA=avx512`
//! for one instruction set only, e.g. under `perf record`).
use phcf_core::{Baoab, BaoabGroup, Control, EulerMaruyama, Isa, LANES, Model, ReplicaGroup};
use std::hint::black_box;

/// The thread's CPU time in ns.
fn cpu_ns() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `t` is a valid timespec to write; the clock id is a constant of the platform.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 * 1e9 + t.tv_nsec as f64
}

/// The smallest CPU time of 15 runs of `f`, per unit.
fn min_ns(mut f: impl FnMut(), units: f64) -> f64 {
    (0..15)
        .map(|_| {
            let t = cpu_ns();
            f();
            (cpu_ns() - t) / units
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let ns: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("N")).collect();
    let ns = if ns.is_empty() { vec![20, 1000] } else { ns };
    println!("ns per vehicle-step (thread CPU time, min of 15), one core");
    println!(
        "{:>6} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "N", "isa", "normals", "kernel", "step", "baoab", "whole"
    );
    for n in ns {
        let control = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
        let model = Model::new(n, 7.05 * n as f64, 0.5, 1.0, 1.0, control).unwrap();
        let scheme = EulerMaruyama::new(&model, 0.001);
        let baoab = Baoab::new(&model, 0.001);
        let steps = (200_000 / n as u64).max(20);
        let units = (steps * (n * LANES) as u64) as f64;
        let rows: Vec<[f64; LANES]> =
            (0..n).map(|i| [0.01 * (i % 20) as f64 - 0.095; LANES]).collect();
        let only = std::env::var("KERNEL_PARTS_ISA").ok();
        for isa in Isa::supported() {
            if only.as_deref().is_some_and(|o| o != isa.name()) {
                continue;
            }
            let group = || {
                let mut g = ReplicaGroup::new(&model, None, 1, 0, LANES).unwrap();
                g.set_isa(isa);
                g
            };
            let (mut g, mut k) = (group(), 0);
            let normals = min_ns(
                || {
                    for _ in 0..steps {
                        black_box(g.normals(k));
                        k += 1;
                    }
                },
                units,
            );
            let kernel = min_ns(
                || {
                    for _ in 0..steps {
                        black_box(g.step_with(&scheme, &rows));
                    }
                },
                units,
            );
            // The AVX-512F normals through the whole ring's rows instead of a window.
            let (mut g, mut k) = (group(), 0);
            g.set_windowed(false);
            let whole = min_ns(
                || {
                    for _ in 0..steps {
                        black_box(g.normals(k));
                        k += 1;
                    }
                },
                units,
            );
            let mut g = group();
            let step = min_ns(|| g.advance(&scheme, steps), units);
            let mut b = BaoabGroup::new(&model, &baoab, None, 1, 0, LANES).unwrap();
            b.set_isa(isa);
            let bstep = min_ns(|| b.advance(&baoab, steps), units);
            black_box((g.state(0), b.state(0)));
            println!(
                "{n:>6} {:>9} {normals:>8.3} {kernel:>8.3} {step:>8.3} {bstep:>8.3} {whole:>8.3}",
                isa.name()
            );
        }
    }
}
