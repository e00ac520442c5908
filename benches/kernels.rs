//! Kernel benchmarks: one replica of the seed's closed-loop scenario (N = 20) over 10⁴ steps,
//! and the counter-based normals alone. Throughput is reported in elements: vehicle-steps for
//! the replica, normals for the generator.
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use phcf_core::{Control, Model, ReplicaStream, Scheme, State};
use std::hint::black_box;

fn closed_loop() -> Model {
    let control = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    Model::new(20, 141.0, 0.5, 1.0, 1.0, control).unwrap()
}

fn replica(c: &mut Criterion) {
    let model = closed_loop();
    let scheme = Scheme::new(&model, 0.001);
    let steps = 10_000u64;
    let mut g = c.benchmark_group("replica");
    g.throughput(Throughput::Elements(steps * 20));
    g.bench_function("closed_loop_n20_1e4_steps", |b| {
        b.iter(|| {
            let mut state = State::uniform(&model, None).unwrap();
            let mut stream = ReplicaStream::new(1, 0);
            let mut xi = [0.0; 20];
            for _ in 0..steps {
                stream.fill_step(&mut xi);
                scheme.step(&mut state, &xi);
            }
            black_box(state)
        })
    });
    g.bench_function("closed_loop_n20_1e4_steps_no_rng", |b| {
        let xi = [0.01; 20];
        b.iter(|| {
            let mut state = State::uniform(&model, None).unwrap();
            for _ in 0..steps {
                scheme.step(&mut state, black_box(&xi));
            }
            black_box(state)
        })
    });
    g.finish();
}

fn generator(c: &mut Criterion) {
    let mut g = c.benchmark_group("generator");
    g.throughput(Throughput::Elements(20 * 1000));
    g.bench_function("normals_20x1000_steps", |b| {
        let mut stream = ReplicaStream::new(1, 0);
        let mut xi = [0.0; 20];
        b.iter(|| {
            for _ in 0..1000 {
                stream.fill_step(&mut xi);
            }
            black_box(xi)
        })
    });
    g.finish();
}

criterion_group!(benches, replica, generator);
criterion_main!(benches);
