//! Unit tests of the AMS pieces: the events, the branch point's replay, the determinism of a
//! run. (The statistics are in the integration tests, `tests/rare.rs`.)

use super::path::End;
use super::*;
use phcf_core::{Control, Integrator, Model, State};

fn open_loop() -> Model {
    Model::new(10, 70.0, 0.5, 1.0, 1.0, Control::open_loop(0.5, 2.0).unwrap()).unwrap()
}

#[test]
fn events_parse_and_name() {
    for (text, watch, below, x) in [
        ("min_gap<5.5", Watch::MinGap, true, 5.5),
        ("mean_speed>3", Watch::MeanSpeed, false, 3.0),
        ("mean_speed<-1.25", Watch::MeanSpeed, true, -1.25),
        ("speed_variance>0.5", Watch::SpeedVariance, false, 0.5),
    ] {
        let e = Event::parse(text).unwrap();
        assert_eq!((e.watch, e.below, e.x), (watch, below, x), "{text}");
        assert_eq!(Event::parse(&e.name()).unwrap(), e, "{text}");
    }
    for bad in ["min_gap>5", "speed_variance<1", "energy>1", "mean_speed>", "mean_speed>nan", "x"] {
        assert!(Event::parse(bad).is_err(), "{bad}");
    }
    let e = Event::parse("min_gap<5").unwrap();
    let s = State::from_parts(vec![6.0, 4.0, 60.0], vec![1.0, 2.0, 3.0], 0.0);
    assert_eq!((e.coordinate(&s), e.target()), (-4.0, -5.0));
    let v = Event::parse("speed_variance>1").unwrap();
    assert_eq!(v.coordinate(&s), 1.0);
}

/// The time-to-go score keeps the event: ξ(k, X) > target exactly when ξ(X) > target.
#[test]
fn the_time_score_keeps_the_event() {
    let e = Event::parse("mean_speed>2.5").unwrap();
    let d =
        Dynamics::with_score(open_loop(), Integrator::EulerMaruyama, 0.01, 100, e, Score::TimeToGo)
            .unwrap();
    for p in [2.0, 2.5, 2.5000001, 3.0] {
        let s = State::from_parts(vec![7.0; 10], vec![p; 10], 0.0);
        for k in [0, 1, 50, 100] {
            assert_eq!(d.coordinate(k, &s) > 2.5, p > 2.5, "p {p}, k {k}");
        }
    }
}

/// A replay of a path on its stream reaches the same state, bit for bit, at its first step
/// above a level (the recomputation of a branch point).
#[test]
fn a_replay_is_the_path_bit_for_bit() {
    let e = Event::parse("mean_speed>10").unwrap();
    for scheme in [Integrator::EulerMaruyama, Integrator::Baoab] {
        let d = Dynamics::new(open_loop(), scheme, 0.01, 300, e).unwrap();
        let start = State::uniform(d.model(), None).unwrap();
        let mut s = d.scratch();
        let mut whole = start.clone();
        let r = d.advance(&mut whole, 0, (99, 3, 4), f64::INFINITY, &mut s);
        assert_eq!((r.end, r.end_step, r.steps), (End::Horizon, 300, 300));
        // A level below the path's max: the replay stops at the first step above it.
        let level = 2.0 + 0.5 * (r.max - 2.0);
        let mut a = start.clone();
        let first = d.advance(&mut a, 0, (99, 3, 4), level, &mut s);
        assert_eq!(first.end, End::Above);
        let step = first.end_step;
        assert!(step < 300 && d.coordinate(step, &a) > level);
        // Continuing the replayed state from the branch step equals the whole path.
        let rest = d.advance(&mut a, step, (99, 3, 4), f64::INFINITY, &mut s);
        assert_eq!(rest.end_step, 300);
        assert_eq!(a, whole, "{scheme:?}: the continued replay differs from the whole path");
    }
}

/// A run is a pure function of (seed, run), and different runs differ.
#[test]
fn a_run_is_a_function_of_seed_and_run() {
    let e = Event::parse("mean_speed>2.8").unwrap();
    let d = Dynamics::new(open_loop(), Integrator::EulerMaruyama, 0.02, 100, e).unwrap();
    let initial = State::uniform(d.model(), None).unwrap();
    let p = Problem { dynamics: d, initial, replicas: 30, kill: 2, seed: 5 };
    let a = p.run(1).unwrap();
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let b = one.install(|| p.run(1)).unwrap();
    assert_eq!(a, b);
    assert_ne!(p.run(2).unwrap().levels, a.levels);
    assert!(a.levels.windows(2).all(|w| w[0].level < w[1].level), "levels increase");
    assert!(a.levels.iter().all(|l| l.killed >= 2), "K_q >= k");
}

/// The counts and steps of a problem: the bounds of n, k, R and K, each refusal naming its flag.
#[test]
fn counts_and_steps_take_their_ranges() {
    assert_eq!(counts(DEFAULT_REPLICAS, 1, 2), Ok(100));
    assert_eq!(counts(2, 1, 2), Ok(2));
    for (n, k, r, flag) in [
        (1, 1, 2, "--replicas 1"),
        (1 << 32, 1, 2, "--replicas 4294967296"),
        (10, 0, 2, "--kill 0"),
        (10, 10, 2, "--kill 10"),
        (10, 1, 1, "--runs 1"),
    ] {
        let e = counts(n, k, r).unwrap_err().to_string();
        assert!(e.starts_with(flag), "{n} {k} {r}: {e}");
    }
    assert_eq!(steps(1.0, 0.01), Ok(100));
    assert_eq!(steps(0.3, 0.1), Ok(3));
    for t in [0.0, -1.0, 0.015, f64::NAN, f64::INFINITY, 1e9] {
        assert!(steps(t, 0.01).unwrap_err().to_string().starts_with("--time "), "{t}");
    }
}

/// The theory is the mean speed's under Euler–Maruyama or uncontrolled BAOAB only, and a
/// probability in (0, 1) where it exists.
#[test]
fn the_theory_is_the_mean_speeds_of_the_affine_walks() {
    let m = open_loop();
    let problem = |integrator, event: &str| {
        let e = Event::parse(event).unwrap();
        let dynamics = Dynamics::new(m, integrator, 0.01, 100, e).unwrap();
        let initial = State::uniform(&m, None).unwrap();
        Problem { dynamics, initial, replicas: 10, kill: 1, seed: 3 }
    };
    let em = problem(Integrator::EulerMaruyama, "mean_speed>2.5");
    let t = theory(&em).unwrap().unwrap();
    assert!(t.value > 0.0 && t.value < 1.0 && t.kind == "scheme", "{t:?}");
    let gap = problem(Integrator::EulerMaruyama, "min_gap<5");
    assert_eq!(theory(&gap), Ok(None));
    let controlled_baoab = problem(Integrator::Baoab, "mean_speed>2.5");
    assert_eq!(theory(&controlled_baoab), Ok(None));
}
