//! Benchmarks of issue 6, all on the seed's closed-loop scenario (Figure 3: N = 20, L = 141,
//! α = 0.5, β = 1, σ = 1, γ = 1, T = 1, ℓ = 5, δt = 0.001). Throughput is in elements:
//! vehicle-steps for runs and steps, normals for the generators, blocks for Philox.
//!
//! - `run/*_threads_{1,2}`: the whole ensemble run through `phcf_ensemble::run` (streams,
//!   scheme, observables every 100 steps, the ordered merge), 512 replicas × 2000 steps, with
//!   the kernel of the process (`PHCF_KERNEL` = `scalar`, `portable`, `avx2` or `avx512`; default: the
//!   replica groups on the best instruction set).
//! - `generator/*`: the counter-based normals alone, per replica (`ReplicaStream`) and per
//!   group of 8 replicas (`ReplicaGroup::normals`), and Philox4x32-10 block by block.
//! - `step/*`: one step of a block of 64 replicas without the generator (fixed normals).
//! - `replica/*`: one replica, and one group of 8, over 10⁴ steps with the generator; a group
//!   of 8 on a ring of N = 1000 (L = 7050) over 200 steps, the same vehicle-steps.
//! - `model/*` (issue 12): the general model class against the linear one on the same ring
//!   (Fig. 3's N, L, α, β, γ, σ, δt): `linear` (the paper's closed loop), `bando`
//!   (V(h) = (v_max/2)[tanh((h − h_c)/w) + tanh(h_c/w)], v_max = 4.1, h_c = 7.05, w = 2) and
//!   `log_barrier` (the closed loop with U(x) = (αx)²/2 − κ ln(x − d), κ = 1, d = 3): a group
//!   of 8 over 10⁴ steps with the generator on each instruction set, one replica alone, and
//!   the whole run (512 replicas × 2000 steps, 2 threads).
//! - `fold/*`: the ordered fold of one block's quantile sketches (64 values each) into the
//!   summaries of the seed's horizon (2501 record times × 6 observables) holding 1024 values
//!   each, on 1 thread: the serial work of the quantile columns per block.
//! - `baoab/*`: the same for the BAOAB scheme (issue 17) at δt = 0.001 and 0.05 (its band K
//!   of the O step depends on βδt), and the whole run with `time.scheme = "baoab"`.
//!
//! - `waves/*` (issue 15): the `wave_speed` estimator's work per record, `ReplicaTrace::record`
//!   of one replica over 10 record times (J = min(N/2, 32) Fourier modes of N speeds, their
//!   phase increments and power, and the window statistics), on rings of N = 20, 1000 and
//!   10⁴ vehicles (L = 7.05 N, Fig. 3's closed loop otherwise). Throughput in mode-vehicles
//!   (J·N per record).
//!
//! - `predictions/*` (issue 19, target 4): `Predictions::on_threads`, the theory computed before
//!   a run (the scheme's exact transient at every record, its stationary law and stability, the
//!   continuous stability, the waves), for Fig. 3's closed loop at δt = 0.001, horizon 5,
//!   records every 0.1, on rings of N = 20 and 10⁴ (L = 7.05 N), on 1 and 2 threads.
//!
//! `cargo bench --bench kernels` runs them; BENCHMARKS.md holds the figures.
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use phcf_core::{
    Baoab, BaoabGroup, Control, EulerMaruyama, Integrator, Isa, LANES, Model, Potential,
    ReplicaGroup, ReplicaStream, SpeedFunction, State, TimeGrid, philox4x32_10,
};
use phcf_ensemble::{Accumulator, Ensemble, Hooks, Predictions, QuantileSketch};
use std::hint::black_box;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

const N: usize = 20;

/// The closed loop of the seed's Fig. 3 on its ring of N = 20, L = 141.
fn closed_loop() -> Model {
    let control = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    Model::new(N, 141.0, 0.5, 1.0, 1.0, control).unwrap()
}

/// Fig. 3's closed loop on a ring of `n` at its gap h* = 7.05 (L = 7.05 n).
fn closed_loop_ring(n: usize) -> Model {
    let control = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    Model::new(n, 7.05 * n as f64, 0.5, 1.0, 1.0, control).unwrap()
}

/// The three models of the `model/*` benches, on Fig. 3's ring.
fn models() -> [(&'static str, Model); 3] {
    let bando = SpeedFunction::bando(4.1, 7.05, 2.0).unwrap();
    let bando = Model::new(N, 141.0, 0.5, 1.0, 1.0, Control::feedback(1.0, bando).unwrap());
    let barrier = Potential::log_barrier(1.0, 3.0).unwrap();
    [
        ("linear", closed_loop()),
        ("bando", bando.unwrap()),
        ("log_barrier", closed_loop().with_potential(barrier).unwrap()),
    ]
}

/// Every instruction set of this machine (`portable`, `avx2`, `avx512`).
fn isas() -> Vec<Isa> {
    Isa::supported()
}

fn ensemble(replicas: u64, horizon: f64) -> Ensemble {
    let grid = TimeGrid::new(0.001, horizon, 0.1).unwrap();
    Ensemble::new(closed_loop(), grid, 1, replicas)
        .unwrap()
        .with_collision_gap(5.0)
        .with_stationary_from(horizon / 2.0)
}

fn run(c: &mut Criterion) {
    let ens = ensemble(512, 2.0);
    let predictions = Predictions::new(&ens);
    let kernel = std::env::var("PHCF_KERNEL").unwrap_or_else(|_| "auto".into());
    let mut g = c.benchmark_group("run");
    g.sample_size(10).measurement_time(Duration::from_secs(15));
    g.throughput(Throughput::Elements(ens.replicas() * ens.grid().steps() * N as u64));
    for threads in [1, 2] {
        g.bench_function(format!("closed_loop_512x2000_{kernel}_threads_{threads}"), |b| {
            b.iter(|| run_once(&ens, &predictions, threads))
        });
    }
    g.finish();
}

fn generator(c: &mut Criterion) {
    let mut g = c.benchmark_group("generator");
    g.throughput(Throughput::Elements(N as u64 * 1000));
    for isa in isas() {
        g.bench_function(format!("replica_normals_20x1000_steps_{}", isa.name()), |b| {
            let mut stream = ReplicaStream::new(1, 0);
            stream.set_isa(isa);
            let mut xi = [0.0; N];
            b.iter(|| {
                for _ in 0..1000 {
                    stream.fill_step(&mut xi);
                }
                black_box(xi)
            })
        });
    }
    g.throughput(Throughput::Elements((N * LANES) as u64 * 1000));
    for isa in isas() {
        g.bench_function(format!("group_normals_8x20x1000_steps_{}", isa.name()), |b| {
            let mut group = ReplicaGroup::new(&closed_loop(), None, 1, 0, LANES).unwrap();
            group.set_isa(isa);
            let mut step = 0;
            b.iter(|| {
                for _ in 0..1000 {
                    black_box(group.normals(step));
                    step += 1;
                }
            })
        });
    }
    g.throughput(Throughput::Elements(1000));
    g.bench_function("philox_scalar_blocks_1000", |b| {
        let mut k = 0u32;
        b.iter(|| {
            let mut acc = 0u32;
            for i in 0..1000u32 {
                let x = philox4x32_10([i, k, 0, 7], [1, 0]);
                acc ^= x[0] ^ x[1] ^ x[2] ^ x[3];
            }
            k = k.wrapping_add(1);
            black_box(acc)
        })
    });
    g.finish();
}

fn step(c: &mut Criterion) {
    let model = closed_loop();
    let scheme = EulerMaruyama::new(&model, 0.001);
    let mut g = c.benchmark_group("step");
    g.throughput(Throughput::Elements(64 * N as u64));
    let xi: Vec<f64> = (0..N).map(|n| 0.01 * (n as f64 - 9.5)).collect();
    g.bench_function("block_of_64_no_rng_scalar", |b| {
        let mut states: Vec<State> =
            (0..64).map(|_| State::uniform(&model, None).unwrap()).collect();
        b.iter(|| {
            for s in states.iter_mut() {
                scheme.step(s, black_box(&xi));
            }
        });
        black_box(&states);
    });
    let rows: Vec<[f64; LANES]> = xi.iter().map(|&x| [x; LANES]).collect();
    for isa in isas() {
        g.bench_function(format!("block_of_64_no_rng_group_{}", isa.name()), |b| {
            let mut groups: Vec<ReplicaGroup> = (0..64 / LANES as u32)
                .map(|k| {
                    let mut g = ReplicaGroup::new(&model, None, 1, 8 * k, LANES).unwrap();
                    g.set_isa(isa);
                    g
                })
                .collect();
            b.iter(|| {
                for group in groups.iter_mut() {
                    group.step_with(&scheme, black_box(&rows));
                }
            });
            black_box(&groups);
        });
    }
    g.finish();
}

/// Replica 0 of seed 1 alone, `steps` steps of `scheme` from the uniform start.
fn alone(model: &Model, scheme: &EulerMaruyama, steps: u64) -> State {
    let mut state = State::uniform(model, None).unwrap();
    let mut stream = ReplicaStream::new(1, 0);
    let mut xi = vec![0.0; model.vehicles()];
    for _ in 0..steps {
        stream.fill_step(&mut xi);
        scheme.step(&mut state, &xi);
    }
    state
}

/// Replicas 0..8 of seed 1 as one group on `isa`, `steps` steps; replica 0's state.
fn group(model: &Model, scheme: &EulerMaruyama, isa: Isa, steps: u64) -> State {
    let mut group = ReplicaGroup::new(model, None, 1, 0, LANES).unwrap();
    group.set_isa(isa);
    group.advance(scheme, steps);
    group.state(0)
}

fn replica(c: &mut Criterion) {
    let model = closed_loop();
    let scheme = EulerMaruyama::new(&model, 0.001);
    let steps = 10_000u64;
    let mut g = c.benchmark_group("replica");
    g.throughput(Throughput::Elements(steps * N as u64));
    g.bench_function("closed_loop_n20_1e4_steps", |b| {
        b.iter(|| black_box(alone(&model, &scheme, steps)))
    });
    g.throughput(Throughput::Elements(steps * (N * LANES) as u64));
    for isa in isas() {
        g.bench_function(format!("group_of_8_closed_loop_n20_1e4_steps_{}", isa.name()), |b| {
            b.iter(|| black_box(group(&model, &scheme, isa, steps)))
        });
    }
    // A long ring (issue 19): the same density L/N = 7.05 with N = 1000, 200 steps (the
    // same vehicle-steps as N = 20 over 10⁴), so that the per-vehicle-step figures compare.
    let long = closed_loop_ring(1000);
    let long_scheme = EulerMaruyama::new(&long, 0.001);
    for isa in isas() {
        g.bench_function(format!("group_of_8_closed_loop_n1000_200_steps_{}", isa.name()), |b| {
            b.iter(|| black_box(group(&long, &long_scheme, isa, 200)))
        });
    }
    g.finish();
}

fn model(c: &mut Criterion) {
    let steps = 10_000u64;
    let mut g = c.benchmark_group("model");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for (name, model) in models() {
        let scheme = EulerMaruyama::new(&model, 0.001);
        g.throughput(Throughput::Elements(steps * (N * LANES) as u64));
        for isa in isas() {
            g.bench_function(format!("group_of_8_{name}_n20_1e4_steps_{}", isa.name()), |b| {
                b.iter(|| black_box(group(&model, &scheme, isa, steps)))
            });
        }
        g.throughput(Throughput::Elements(steps * N as u64));
        g.bench_function(format!("replica_{name}_n20_1e4_steps"), |b| {
            b.iter(|| black_box(alone(&model, &scheme, steps)))
        });
        let ens =
            ensemble(512, 2.0).with_model(model).with_collision_gap(model.default_collision_gap());
        let linear = ens.clone().with_model(model.linearised().unwrap());
        let predictions = Predictions::new(&linear);
        g.throughput(Throughput::Elements(ens.replicas() * ens.grid().steps() * N as u64));
        g.bench_function(format!("run_{name}_512x2000_threads_2"), |b| {
            b.iter(|| run_once(&ens, &predictions, 2))
        });
    }
    g.finish();
}

fn fold(c: &mut Criterion) {
    let sketches = 2501 * 6;
    let mut stream = ReplicaStream::new(1, 0);
    let mut xs = vec![0.0; 64];
    let mut block = || {
        let mut b = vec![QuantileSketch::default(); sketches];
        for s in &mut b {
            stream.fill_step(&mut xs);
            xs.iter().for_each(|&x| s.push(x));
            s.seal();
        }
        b
    };
    let mut running = vec![QuantileSketch::default(); sketches];
    for _ in 0..16 {
        running.iter_mut().zip(&block()).for_each(|(a, b)| a.merge(b));
    }
    let next = block();
    let mut g = c.benchmark_group("fold");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.throughput(Throughput::Elements(sketches as u64 * 64));
    g.bench_function("quantiles_block_into_2501x6", |b| {
        b.iter_batched_ref(
            || running.clone(),
            |acc| acc.iter_mut().zip(&next).for_each(|(a, b)| a.merge(b)),
            criterion::BatchSize::LargeInput,
        )
    });
    g.finish();
}

fn baoab(c: &mut Criterion) {
    let model = closed_loop();
    let steps = 10_000u64;
    let mut g = c.benchmark_group("baoab");
    for dt in [0.001, 0.05] {
        let b = Baoab::new(&model, dt);
        g.throughput(Throughput::Elements(steps * N as u64));
        g.bench_function(format!("replica_n20_1e4_steps_dt_{dt}_band_{}", b.band()), |bench| {
            bench.iter(|| {
                let mut state = State::uniform(&model, None).unwrap();
                let mut scratch = b.scratch();
                let mut stream = ReplicaStream::new(1, 0);
                let mut xi = [0.0; N];
                for _ in 0..steps {
                    stream.fill_step(&mut xi);
                    b.step(&mut state, &xi, &mut scratch);
                }
                black_box(state)
            })
        });
        g.throughput(Throughput::Elements(steps * (N * LANES) as u64));
        for isa in isas() {
            let name = format!("group_of_8_n20_1e4_steps_dt_{dt}_{}", isa.name());
            g.bench_function(name, |bench| {
                bench.iter(|| {
                    let mut group = BaoabGroup::new(&model, &b, None, 1, 0, LANES).unwrap();
                    group.set_isa(isa);
                    group.advance(&b, steps);
                    black_box(group.state(0))
                })
            });
        }
    }
    let ens = ensemble(512, 2.0).with_integrator(Integrator::Baoab);
    let predictions = Predictions::new(&ens);
    g.sample_size(10).measurement_time(Duration::from_secs(15));
    g.throughput(Throughput::Elements(ens.replicas() * ens.grid().steps() * N as u64));
    g.bench_function("run_closed_loop_512x2000_threads_1", |b| {
        b.iter(|| run_once(&ens, &predictions, 1))
    });
    g.finish();
}

fn waves(c: &mut Criterion) {
    let mut g = c.benchmark_group("waves");
    for n in [20usize, 1000, 10_000] {
        let model = closed_loop_ring(n);
        let grid = TimeGrid::new(0.1, 1.0, 0.1).unwrap();
        let ens = ensemble(1, 1.0).with_model(model).with_grid(grid).with_stationary_from(0.0);
        let predictions = Predictions::new(&ens);
        let mut speeds = vec![0.0; n];
        ReplicaStream::new(1, 0).fill_step(&mut speeds);
        let states: Vec<State> = (0..10)
            .map(|k| {
                let p = speeds.iter().map(|x| 2.05 + x * (1.0 + 0.1 * k as f64)).collect();
                State::from_parts(vec![7.05; n], p, 0.0)
            })
            .collect();
        let modes = predictions.waves().modes() as u64;
        g.throughput(Throughput::Elements(10 * modes * n as u64));
        g.bench_function(format!("record_10_n{n}_modes_{modes}"), |b| {
            b.iter(|| {
                let mut trace = phcf_ensemble::ReplicaTrace::new(&predictions, 0);
                for (k, state) in states.iter().enumerate() {
                    let obs = phcf_core::Observables::of(&model, state).to_array();
                    trace.record(k, k as f64 * 0.1, &obs, state);
                }
                black_box(trace)
            })
        });
    }
    g.finish();
}

fn predictions(c: &mut Criterion) {
    let mut g = c.benchmark_group("predictions");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for n in [20, 10_000] {
        let model = closed_loop_ring(n);
        let ens = ensemble(8, 5.0).with_model(model);
        for threads in [1, 2] {
            g.bench_function(format!("n_{n}_threads_{threads}"), |b| {
                b.iter(|| black_box(Predictions::on_threads(&ens, threads).unwrap()))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, run, generator, step, replica, model, fold, baoab, waves, predictions);
criterion_main!(benches);

/// One whole run of `ens` on `threads` threads, its last time-series moment (kept from the
/// optimiser).
fn run_once(ens: &Ensemble, predictions: &Predictions, threads: usize) {
    let mut acc = Accumulator::new(ens, predictions, 0..ens.blocks());
    let cancel = AtomicBool::new(false);
    let hooks = Hooks { progress: &|_| {}, cancel: &cancel, rows: &mut |_| Ok(()) };
    phcf_ensemble::run(ens, predictions, threads, &mut acc, hooks).unwrap();
    black_box(acc.timeseries()[acc.timeseries().len() - 1]);
}
