//! The crate's tests of loading: every rule of the format with its exact message, the shipped
//! scenarios, the resolved TOML, and property tests that the loader never panics.

use std::path::Path;

use phcf_core::{Control, Model, OBSERVABLES, Potential, SpeedFunction, TimeGrid};
use proptest::prelude::*;
use toml::{Table, Value};

use crate::keys::{Domain, KEYS, Key, Lo, TABLES, Takes, Ty};
use crate::read::parse_bytes;
use crate::render::show;
use crate::validate::sub;
use crate::*;

const CLOSED: &str = include_str!("../../../scenarios/closed-loop.toml");
const OPEN: &str = include_str!("../../../scenarios/open-loop.toml");
const NONE: &str = include_str!("../../../scenarios/uncontrolled.toml");

fn strings(s: &[&str]) -> Vec<String> {
    s.iter().map(|s| s.to_string()).collect()
}

fn ok(text: &str, sets: &[&str]) -> Scenario {
    parse(text, "t.toml", &strings(sets)).unwrap_or_else(|e| panic!("{e}"))
}

/// The error of a bad scenario, checked to be one line naming the file.
fn fails(text: &str, sets: &[&str]) -> (ScenarioError, String) {
    let e = parse(text, "t.toml", &strings(sets)).expect_err("must be rejected");
    let m = e.to_string();
    assert!(m.starts_with("t.toml: "), "{m}");
    assert!(!m.contains('\n') && !m.contains('\r'), "{m}");
    (e, m)
}

/// The message of `text` with `sets` applied, checked to contain each of `parts`.
fn says(text: &str, sets: &[&str], kind: ErrorKind, parts: &[&str]) -> String {
    let (e, m) = fails(text, sets);
    assert_eq!(e.kind(), kind, "{m}");
    for p in parts {
        assert!(m.contains(p), "{m:?} lacks {p:?}");
    }
    m
}

fn edit(text: &str, f: impl FnOnce(&mut Table)) -> String {
    let mut t: Table = text.parse().unwrap();
    f(&mut t);
    toml::to_string(&t).unwrap()
}

fn without(text: &str, table: &str, key: &str) -> String {
    edit(text, |t| {
        if key.is_empty() {
            t.remove(table);
        } else {
            t[table].as_table_mut().unwrap().remove(key);
        }
    })
}

fn shipped(file: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios").join(file);
    load(&path, &[]).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_shipped_scenarios_are_the_papers_figures() {
    let grid = TimeGrid::new(0.001, 250.0, 0.1).unwrap();
    let cases = [
        ("uncontrolled.toml", 1.0, Control::None),
        ("open-loop.toml", 0.5, Control::open_loop(0.1, 2.05).unwrap()),
        ("closed-loop.toml", 0.5, Control::closed_loop(1.0, 1.0, 5.0).unwrap()),
    ];
    for (file, alpha, control) in cases {
        let s = shipped(file);
        assert_eq!(s.model, Model::new(20, 141.0, alpha, 1.0, 1.0, control).unwrap());
        assert_eq!(s.grid, grid);
        assert_eq!((s.grid.steps(), s.grid.record_every(), s.grid.records()), (250_000, 100, 2501));
        assert_eq!((s.replicas, s.seed, s.stationary_from), (1000, 1, 100.0));
        assert_eq!(s.initial_speed, None);
        assert_eq!(format!("{}.toml", s.name), file);
    }
    assert!((shipped("closed-loop.toml").model.uniform_speed() - 2.05).abs() < 1e-12);
}

#[test]
fn the_shipped_scenarios_of_the_general_model_class() {
    let grid = TimeGrid::new(0.001, 250.0, 0.1).unwrap();
    let bando = SpeedFunction::bando(2.0, 7.05, 1.0).unwrap();
    let s = shipped("bando.toml");
    let control = Control::feedback(1.0, bando).unwrap();
    assert_eq!(s.model, Model::new(20, 141.0, 0.0, 0.0, 0.1, control).unwrap());
    assert_eq!((s.grid, s.replicas, s.seed, s.stationary_from), (grid, 1000, 1, 100.0));
    assert_eq!((s.collision_gap, s.perturbation, s.name.as_str()), (0.0, None, "bando"));
    // Bando's criterion, as the file's comments say: unstable iff γ < V'(h*)(1 + cos 2π/N).
    let slope = bando.derivative(s.model.mean_gap()).unwrap();
    let critical = slope * (1.0 + (std::f64::consts::TAU / 20.0).cos());
    assert!((slope - 1.0).abs() < 1e-12 && (critical - 1.951_056_516).abs() < 1e-9);
    assert!(s.model.gamma() < critical, "the uniform flow is linearly unstable");

    let s = shipped("log-barrier.toml");
    let control = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    let barrier = Potential::log_barrier(0.5, 5.0).unwrap();
    let model = Model::new(20, 141.0, 0.5, 1.0, 1.0, control).unwrap();
    assert_eq!(s.model, model.with_potential(barrier).unwrap());
    assert_eq!((s.grid, s.replicas, s.seed, s.stationary_from), (grid, 1000, 1, 100.0));
    assert_eq!((s.collision_gap, s.name.as_str()), (5.0, "log-barrier"), "d = ℓ");
    // The comments' linearised stiffness U''(h*) = α² + κ/(h* − d)² and effective α.
    let u2 = s.model.potential().second_derivative(0.25, 7.05);
    assert!((u2 - 0.368_976_8).abs() < 1e-7 && (u2.sqrt() - 0.607_434_605).abs() < 1e-9);
    // Both reload from their resolved TOML.
    for file in ["bando.toml", "log-barrier.toml"] {
        let s = shipped(file);
        assert_eq!(parse(&s.resolved, "resolved", &[]).unwrap(), s);
    }
}

#[test]
fn missing_table() {
    let m = says(&without(CLOSED, "road", ""), &[], ErrorKind::Missing, &[]);
    assert_eq!(m, "t.toml: missing table [road] (with vehicles, length)");
    says(&without(CLOSED, "ensemble", ""), &[], ErrorKind::Missing, &["[ensemble]", "replicas"]);
    // The optional tables have defaults.
    let s = ok(&without(&without(CLOSED, "analysis", ""), "initial", ""), &[]);
    assert_eq!(s.stationary_from, 0.4 * 250.0);
    assert!(s.resolved.contains("stationary_from = 100.0"), "{}", s.resolved);
    assert!(s.resolved.contains("kind = \"uniform\""), "{}", s.resolved);
}

#[test]
fn missing_key() {
    let m = says(&without(CLOSED, "road", "length"), &[], ErrorKind::Missing, &[]);
    assert_eq!(m, "t.toml: missing key `road.length` (a number > 0)");
    let text = without(CLOSED, "control", "time_gap");
    says(&text, &[], ErrorKind::Missing, &["`control.time_gap`", "> 0"]);
    says(&without(OPEN, "control", "speed"), &[], ErrorKind::Missing, &["`control.speed`"]);
    says(&without(CLOSED, "name", ""), &[], ErrorKind::Missing, &["`name`", "A-Z"]);
    says(&without(CLOSED, "control", "kind"), &[], ErrorKind::Missing, &["`control.kind`"]);
}

#[test]
fn wrong_type() {
    let m = says(CLOSED, &["road.vehicles=\"twenty\""], ErrorKind::WrongType, &[]);
    assert_eq!(m, "t.toml: `road.vehicles` = \"twenty\": must be an integer >= 2");
    says(CLOSED, &["road.vehicles=20.5"], ErrorKind::WrongType, &["= 20.5", ">= 2"]);
    says(CLOSED, &["road.length=long"], ErrorKind::WrongType, &["`road.length`", "> 0"]);
    says(CLOSED, &["ensemble.seed=1.0"], ErrorKind::WrongType, &["`ensemble.seed` = 1.0"]);
    let text = CLOSED.replace("name = \"closed-loop\"", "name = [1, 2]");
    says(&text, &[], ErrorKind::WrongType, &["`name` = [1, 2]", "a string"]);
    let text = edit(CLOSED, |t| {
        t.insert("road".into(), Value::Integer(5));
    });
    says(&text, &[], ErrorKind::WrongType, &["`road` = 5", "a table [road]"]);
    // A real accepts a TOML integer.
    assert_eq!(ok(CLOSED, &["road.length=141"]).model.length(), 141.0);
}

#[test]
fn unknown_key_suggests_the_closest() {
    let text = CLOSED.replace("alpha = 0.5", "alpah = 0.5");
    let m = says(&text, &[], ErrorKind::Unknown, &[]);
    assert_eq!(m, "t.toml: unknown key `model.alpah` (did you mean `model.alpha`?)");
    let text = CLOSED.replace("vehicles = 20", "vehicles = 20\ngamma = 1.0");
    says(&text, &[], ErrorKind::Unknown, &["`road.gamma`", "did you mean `control.gamma`?"]);
    let text = CLOSED.replace("beta = 1.0", "beta = 1.0\nviscosity = 2.0");
    let m = says(&text, &[], ErrorKind::Unknown, &[]);
    assert_eq!(
        m,
        "t.toml: unknown key `model.viscosity` ([model] takes alpha, beta, sigma, potential, \
         barrier, contact)"
    );
    let text = CLOSED.replace("name =", "nmae =");
    says(&text, &[], ErrorKind::Unknown, &["`nmae`", "did you mean `name`?"]);
}

#[test]
fn unknown_table() {
    let text = CLOSED.replace("[road]", "[roads]");
    let m = says(&text, &[], ErrorKind::Unknown, &[]);
    assert_eq!(m, "t.toml: unknown table [roads] (did you mean [road]?)");
    let text = format!("{CLOSED}\n[plot]\nwidth = 3\n");
    says(&text, &[], ErrorKind::Unknown, &["[plot]", "the tables are road, model"]);
    let text = format!("{CLOSED}\n[model.extra]\nx = 3\n");
    says(&text, &[], ErrorKind::Unknown, &["`model.extra`"]);
}

#[test]
fn fewer_than_two_vehicles() {
    let m = says(CLOSED, &["road.vehicles=1"], ErrorKind::OutOfRange, &[]);
    assert_eq!(m, "t.toml: road.vehicles (N) = 1: must be an integer >= 2");
    says(CLOSED, &["road.vehicles=-3"], ErrorKind::OutOfRange, &["(N) = -3", ">= 2"]);
    assert_eq!(ok(CLOSED, &["road.vehicles=2"]).model.vehicles(), 2);
}

#[test]
fn non_positive_length() {
    let m = says(CLOSED, &["road.length=0"], ErrorKind::OutOfRange, &[]);
    assert_eq!(m, "t.toml: road.length (L) = 0: must be > 0");
    says(CLOSED, &["road.length=-1.5"], ErrorKind::OutOfRange, &["road.length (L) = -1.5"]);
}

#[test]
fn non_finite_numbers() {
    let m = says(CLOSED, &["road.length=inf"], ErrorKind::NotFinite, &[]);
    assert_eq!(m, "t.toml: road.length (L) = inf: must be finite and > 0");
    let cases = [
        ("model.alpha=nan", "model.alpha"),
        ("model.sigma=-inf", "model.sigma"),
        ("control.gamma=nan", "control.gamma"),
        ("control.time_gap=inf", "control.time_gap"),
        ("time.dt=inf", "time.dt"),
        ("time.horizon=nan", "time.horizon"),
        ("initial.speed=nan", "initial.speed"),
        ("analysis.stationary_from=inf", "analysis.stationary_from"),
    ];
    for (set, key) in cases {
        let (e, m) = fails(CLOSED, &[set]);
        assert_eq!((e.kind(), e.key()), (ErrorKind::NotFinite, Some(key)), "{m}");
        assert!(m.contains("finite"), "{m}");
    }
    says(OPEN, &["control.speed=inf"], ErrorKind::NotFinite, &["control.speed (x) = inf"]);
    says(NONE, &["control.gamma=inf"], ErrorKind::NotFinite, &["control.gamma (γ) = inf"]);
    says(CLOSED, &["road.vehicles=inf"], ErrorKind::WrongType, &["`road.vehicles` = inf"]);
}

#[test]
fn negative_alpha_beta_sigma_gamma() {
    for (set, param) in [
        ("model.alpha=-0.5", "model.alpha (α) = -0.5: must be >= 0"),
        ("model.beta=-1", "model.beta (β) = -1: must be >= 0"),
        ("model.sigma=-1", "model.sigma (σ) = -1: must be >= 0"),
        ("control.gamma=-1", "control.gamma (γ) = -1: must be > 0 for closed-loop control"),
    ] {
        assert_eq!(says(CLOSED, &[set], ErrorKind::OutOfRange, &[]), format!("t.toml: {param}"));
    }
    says(OPEN, &["control.gamma=-0.1"], ErrorKind::OutOfRange, &["(γ) = -0.1", "> 0"]);
    says(NONE, &["control.gamma=-1"], ErrorKind::OutOfRange, &["(γ) = -1", "absent or 0"]);
    assert_eq!(ok(CLOSED, &["model.alpha=0", "model.beta=0", "model.sigma=0"]).model.sigma(), 0.0);
}

#[test]
fn zero_gamma_with_a_control() {
    let m = says(CLOSED, &["control.gamma=0"], ErrorKind::OutOfRange, &[]);
    assert_eq!(
        m,
        "t.toml: control.gamma (γ) = 0: must be > 0 for closed-loop control \
         (γ = 0 is control.kind = \"none\")"
    );
    says(OPEN, &["control.gamma=0.0"], ErrorKind::OutOfRange, &["(γ) = 0", "open-loop"]);
    // And the converse: γ > 0 needs a control kind.
    let m = says(NONE, &["control.gamma=0.5"], ErrorKind::Conflict, &[]);
    assert!(m.contains("control.gamma (γ) = 0.5: must be absent or 0"), "{m}");
    assert!(m.contains("γ > 0 needs a control kind"), "{m}");
    assert_eq!(ok(NONE, &["control.gamma=0"]).model.control(), Control::None);
}

#[test]
fn keys_that_do_not_belong_to_the_control_kind() {
    let m = says(CLOSED, &["control.speed=2.05"], ErrorKind::Conflict, &[]);
    assert_eq!(
        m,
        "t.toml: control.speed = 2.05: must be absent for control.kind = \"closed-loop\" \
         (it takes gamma, time_gap and vehicle_length; speed is for \"open-loop\")"
    );
    says(OPEN, &["control.time_gap=1"], ErrorKind::Conflict, &["control.time_gap", "open-loop"]);
    says(NONE, &["control.vehicle_length=5"], ErrorKind::Conflict, &["control.vehicle_length"]);
}

const BARRIER: [&str; 3] = ["model.potential=log-barrier", "model.barrier=2", "model.contact=1"];
const BANDO: [&str; 5] = [
    "control.function=bando",
    "control.max_speed=2",
    "control.critical_gap=7",
    "--unset control.time_gap",
    "--unset control.vehicle_length",
];
/// Helbing & Tilch's published V.
const TANH: [&str; 8] = [
    "control.function=tanh",
    "control.v1=6.75",
    "control.v2=7.91",
    "control.c1=0.13",
    "control.c2=1.57",
    "control.l_c=5",
    "--unset control.time_gap",
    "--unset control.vehicle_length",
];
/// Orosz et al.'s cosine V.
const COSINE: [&str; 6] = [
    "control.function=cosine",
    "control.max_speed=30",
    "control.h_st=5",
    "control.h_go=35",
    "--unset control.time_gap",
    "--unset control.vehicle_length",
];

/// `CLOSED` with its linear function replaced by `sets` (the `--unset`s of `BANDO` done on
/// the text).
fn closed_with(sets: &[&'static str]) -> (String, Vec<&'static str>) {
    let mut text = CLOSED.to_string();
    let mut keep = Vec::new();
    for s in sets {
        match s.strip_prefix("--unset control.") {
            Some(k) => text = without(&text, "control", k),
            None => keep.push(*s),
        }
    }
    (text, keep)
}

#[test]
fn the_log_barrier_potential() {
    let s = ok(CLOSED, &BARRIER);
    assert_eq!(s.model.potential(), Potential::LogBarrier { barrier: 2.0, contact: 1.0 });
    assert_eq!(s.collision_gap, 1.0, "the default collision gap of the barrier is d");
    assert_eq!(ok(CLOSED, &["model.potential=quadratic"]).model.potential(), Potential::Quadratic);
    let m = says(CLOSED, &BARRIER[..2], ErrorKind::Missing, &[]);
    assert_eq!(
        m,
        "t.toml: missing key `model.contact` (a number >= 0 and < L/N, log-barrier only)"
    );
    let cases = [
        ("model.barrier=0", "model.barrier (κ) = 0: must be > 0"),
        ("model.barrier=-1", "model.barrier (κ) = -1: must be > 0"),
        ("model.contact=-0.5", "model.contact (d) = -0.5: must be >= 0 and < L/N"),
        ("model.contact=7.05", "model.contact (d) = 7.05: must be >= 0 and < L/N = 7.05"),
    ];
    for (set, want) in cases {
        let m =
            says(CLOSED, &[BARRIER[0], BARRIER[1], BARRIER[2], set], ErrorKind::OutOfRange, &[]);
        assert!(m.starts_with(&format!("t.toml: {want}")), "{m}");
    }
    says(
        CLOSED,
        &[BARRIER[0], BARRIER[1], "model.contact=nan"],
        ErrorKind::NotFinite,
        &["model.contact (d)"],
    );
    let m = says(CLOSED, &["model.barrier=2"], ErrorKind::Conflict, &[]);
    assert_eq!(
        m,
        "t.toml: model.barrier = 2: must be absent for model.potential = \"quadratic\" \
         (it takes no key of its own; barrier is for \"log-barrier\")"
    );
    let m = says(CLOSED, &["model.potential=log_barrier"], ErrorKind::OutOfRange, &[]);
    assert_eq!(
        m,
        "t.toml: model.potential = \"log_barrier\": must be one of \"quadratic\", \
         \"log-barrier\" (did you mean \"log-barrier\"?)"
    );
    says(CLOSED, &["model.potential=2"], ErrorKind::OutOfRange, &["model.potential = \"2\""]);
    let text = CLOSED.replace("sigma = 1.0", "sigma = 1.0\npotential = 2");
    says(&text, &[], ErrorKind::WrongType, &["`model.potential` = 2"]);
}

#[test]
fn the_bando_and_saturated_functions() {
    let (text, sets) = closed_with(&BANDO);
    let s = ok(&text, &sets);
    let bando = SpeedFunction::bando(2.0, 7.0, 1.0).unwrap();
    assert_eq!(s.model.control(), Control::feedback(1.0, bando).unwrap(), "w defaults to 1");
    assert_eq!(s.collision_gap, 0.0);
    let s = ok(&text, &[&sets[..], &["control.width=0.5"]].concat());
    assert_eq!(s.model.control().function_name(), Some("bando"));
    for (set, want) in [
        ("control.width=0", "control.width (w) = 0: must be > 0"),
        ("control.max_speed=0", "control.max_speed (v_max) = 0: must be > 0"),
        ("control.gamma=0", "control.gamma (γ) = 0: must be > 0 for closed-loop control (γ = 0 is"),
    ] {
        let m = says(&text, &[&sets[..], &[set]].concat(), ErrorKind::OutOfRange, &[]);
        assert!(m.starts_with(&format!("t.toml: {want}")), "{m}");
    }
    says(
        &text,
        &[&sets[..], &["control.critical_gap=inf"]].concat(),
        ErrorKind::NotFinite,
        &["control.critical_gap (h_c)"],
    );
    let m = says(&without(&text, "control", "critical_gap"), &sets[..2], ErrorKind::Missing, &[]);
    assert_eq!(
        m,
        "t.toml: missing key `control.critical_gap` (a finite number, closed-loop bando only)"
    );
    // The keys of the linear function are not Bando's (in the file; a `--set` of the
    // function would drop them, `crate::overrides`).
    let bando_file = CLOSED.replace(
        "kind = \"closed-loop\"",
        "kind = \"closed-loop\"\nfunction = \"bando\"\nmax_speed = 2\ncritical_gap = 7",
    );
    let m = says(&bando_file, &[], ErrorKind::Conflict, &[]);
    assert_eq!(
        m,
        "t.toml: control.time_gap = 1.0: must be absent for control.function = \"bando\" \
         (it takes gamma, max_speed, critical_gap and width; time_gap is for \"linear\" or \
         \"saturated\")"
    );
    // Bando's keys are not the open loop's, nor is the function.
    says(
        OPEN,
        &["control.function=bando"],
        ErrorKind::Conflict,
        &[
            "control.function = \"bando\": must be absent for control.kind = \"open-loop\"",
            "function is for \"closed-loop\"",
        ],
    );
    let m = says(OPEN, &["control.max_speed=3"], ErrorKind::Conflict, &[]);
    assert!(m.ends_with("(it takes gamma and speed; did you mean `control.speed`?)"), "{m}");
    says(
        NONE,
        &["control.width=1"],
        ErrorKind::Conflict,
        &["(it takes no other key, or gamma = 0; width is for \"closed-loop\")"],
    );
    says(
        CLOSED,
        &["control.function=band"],
        ErrorKind::OutOfRange,
        &[
            "one of \"linear\", \"bando\", \"saturated\", \"tanh\", \"cosine\" (did you mean \"bando\"?)",
        ],
    );
    // Saturated: the linear keys and v_max.
    let s = ok(CLOSED, &["control.function=saturated", "control.max_speed=3"]);
    let saturated = SpeedFunction::saturated(1.0, 5.0, 3.0).unwrap();
    assert_eq!(s.model.control(), Control::feedback(1.0, saturated).unwrap());
    assert_eq!(s.collision_gap, 5.0, "the default collision gap of the saturated V is ℓ");
    says(CLOSED, &["control.function=saturated"], ErrorKind::Missing, &["`control.max_speed`"]);
    says(
        CLOSED,
        &["control.function=saturated", "control.max_speed=3", "control.width=1"],
        ErrorKind::Conflict,
        &["control.width", "control.function = \"saturated\""],
    );
    // The linear function by name is the paper's closed loop.
    assert_eq!(ok(CLOSED, &["control.function=linear"]).model, ok(CLOSED, &[]).model);
}

#[test]
fn the_perturbed_start() {
    let s = ok(CLOSED, &["initial.mode=1", "initial.amplitude=0.5"]);
    assert_eq!(s.perturbation, Some((1, 0.5)));
    assert_eq!(ok(CLOSED, &[]).perturbation, None);
    let m = says(CLOSED, &["initial.mode=1"], ErrorKind::Missing, &[]);
    assert_eq!(m, "t.toml: missing key `initial.amplitude` (a finite number, with initial.mode)");
    says(CLOSED, &["initial.amplitude=1"], ErrorKind::Missing, &["`initial.mode`"]);
    for j in ["0", "20", "-1"] {
        let m = says(
            CLOSED,
            &[&format!("initial.mode={j}"), "initial.amplitude=1"],
            ErrorKind::OutOfRange,
            &[],
        );
        assert_eq!(
            m,
            format!("t.toml: initial.mode (j) = {j}: must be an integer from 1 to N - 1 = 19")
        );
    }
    assert_eq!(
        ok(CLOSED, &["initial.mode=19", "initial.amplitude=-2"]).perturbation,
        Some((19, -2.0))
    );
    says(
        CLOSED,
        &["initial.mode=1", "initial.amplitude=nan"],
        ErrorKind::NotFinite,
        &["initial.amplitude (a) = NaN"],
    );
    says(
        CLOSED,
        &["initial.mode=1.5", "initial.amplitude=1"],
        ErrorKind::WrongType,
        &["`initial.mode` = 1.5"],
    );
    // Under a log barrier every initial gap must exceed d: 7.05 − a > d = 5 for mode 1.
    let sets = ["model.potential=log-barrier", "model.barrier=1", "model.contact=5"];
    ok(CLOSED, &[&sets[..], &["initial.mode=1", "initial.amplitude=2"]].concat());
    let m = says(
        CLOSED,
        &[&sets[..], &["initial.mode=1", "initial.amplitude=2.05"]].concat(),
        ErrorKind::OutOfRange,
        &[],
    );
    assert_eq!(
        m,
        "t.toml: initial.amplitude (a) = 2.05: must be small enough that every initial gap \
         is > model.contact (d) = 5 (the smallest is 5)"
    );
}

#[test]
fn the_collision_gap() {
    assert_eq!(ok(CLOSED, &[]).collision_gap, 5.0, "ℓ");
    assert_eq!(ok(OPEN, &[]).collision_gap, 0.0);
    assert_eq!(ok(NONE, &[]).collision_gap, 0.0);
    assert_eq!(ok(OPEN, &["analysis.collision_gap=1.5"]).collision_gap, 1.5);
    assert_eq!(
        ok(&without(CLOSED, "analysis", ""), &["analysis.collision_gap=0"]).collision_gap,
        0.0
    );
    let m = says(CLOSED, &["analysis.collision_gap=-1"], ErrorKind::OutOfRange, &[]);
    assert_eq!(m, "t.toml: analysis.collision_gap = -1.0: must be >= 0");
    says(CLOSED, &["analysis.collision_gap=inf"], ErrorKind::NotFinite, &["finite and >= 0"]);
}

#[test]
fn the_papers_resolved_scenarios_are_unchanged() {
    // Today's rule for the paper's model: the table after the overrides with only the
    // defaults of initial.kind and analysis.stationary_from written in.
    for (text, sets) in [
        (CLOSED, &[][..]),
        (OPEN, &["initial.speed=1"][..]),
        (NONE, &[][..]),
        (
            &without(&without(CLOSED, "analysis", ""), "initial", "kind")[..],
            &["time.horizon=10"][..],
        ),
        (CLOSED, &["initial.mode=2", "initial.amplitude=0.1"][..]),
    ] {
        let mut table: Table = text.parse().unwrap();
        for set in sets {
            apply_override(&mut table, set).unwrap();
        }
        let s = ok(text, sets);
        sub(&mut table, "initial").unwrap().entry("kind").or_insert("uniform".into());
        let from = Value::Float(s.stationary_from);
        sub(&mut table, "analysis").unwrap().entry("stationary_from").or_insert(from);
        assert_eq!(s.resolved, toml::to_string(&table).unwrap());
    }
    for file in [CLOSED, OPEN, NONE] {
        let s = ok(file, &[]);
        for new in ["potential", "function", "collision_gap", "scheme", "width"] {
            assert!(!s.resolved.contains(new), "{new} in {}", s.resolved);
        }
    }
}

#[test]
fn the_general_models_resolved_scenarios_hold_their_defaults() {
    let (text, sets) = closed_with(&BANDO);
    let s = ok(&text, &sets);
    for line in [
        "potential = \"quadratic\"",
        "function = \"bando\"",
        "width = 1.0",
        "collision_gap = 0.0",
        "scheme = \"euler-maruyama\"",
    ] {
        assert!(s.resolved.contains(line), "{line} not in {}", s.resolved);
    }
    let s = ok(CLOSED, &BARRIER);
    assert!(
        s.resolved.contains("collision_gap = 1.0") && s.resolved.contains("function = \"linear\"")
    );
    assert!(!s.resolved.contains("width"));
}

#[test]
fn non_positive_time_gap_and_negative_vehicle_length() {
    let m = says(CLOSED, &["control.time_gap=0"], ErrorKind::OutOfRange, &[]);
    assert_eq!(m, "t.toml: control.time_gap (T) = 0: must be > 0");
    says(CLOSED, &["control.time_gap=-1"], ErrorKind::OutOfRange, &["(T) = -1"]);
    let m = says(CLOSED, &["control.vehicle_length=-0.1"], ErrorKind::OutOfRange, &[]);
    assert_eq!(m, "t.toml: control.vehicle_length (ℓ) = -0.1: must be >= 0");
    assert!(ok(CLOSED, &["control.vehicle_length=0"]).model.uniform_speed() > 7.0);
}

#[test]
fn non_positive_time_step() {
    let m = says(CLOSED, &["time.dt=0"], ErrorKind::OutOfRange, &[]);
    assert_eq!(m, "t.toml: time.dt (δt) = 0: must be > 0");
    says(CLOSED, &["time.dt=-0.001"], ErrorKind::OutOfRange, &["time.dt (δt) = -0.001"]);
}

#[test]
fn horizon_shorter_than_a_step_or_not_whole_steps() {
    let m = says(CLOSED, &["time.horizon=0.0005"], ErrorKind::OutOfRange, &[]);
    assert_eq!(m, "t.toml: time.horizon = 0.0005: must be >= time.dt");
    let sets = ["time.horizon=1.0005", "time.record_every=0.001"];
    says(CLOSED, &sets, ErrorKind::NotWholeSteps, &["time.horizon = 1.0005", "whole number"]);
}

#[test]
fn record_interval_not_a_whole_number_of_steps() {
    let m = says(CLOSED, &["time.record_every=0.0015"], ErrorKind::NotWholeSteps, &[]);
    assert_eq!(
        m,
        "t.toml: time.record_every = 0.0015: must be a whole number of steps of time.dt = 0.001"
    );
    says(CLOSED, &["time.record_every=0.3"], ErrorKind::NotWholeSteps, &["divisor"]);
    says(CLOSED, &["time.record_every=0.0001"], ErrorKind::OutOfRange, &[">= time.dt"]);
}

#[test]
fn more_than_ten_million_record_rows() {
    let sets = ["time.horizon=2000", "time.record_every=0.001"];
    let m = says(CLOSED, &sets, ErrorKind::OutOfRange, &[]);
    assert_eq!(
        m,
        "t.toml: time.record_every = 0.001: must be an interval giving at most 10^7 rows \
         (2000001 record times × 6 observables = 12000006); the smallest that fits is 0.002 \
         (2 steps of time.dt)"
    );
    // The suggested interval does fit, and 10^7 rows exactly would be allowed.
    ok(CLOSED, &["time.horizon=2000", "time.record_every=0.002"]);
    let s = ok(CLOSED, &["time.horizon=1666.665", "time.record_every=0.001"]);
    assert_eq!(s.grid.records() * 6, 9_999_996);
}

#[test]
fn zero_replicas_and_negative_seed() {
    let m = says(CLOSED, &["ensemble.replicas=0"], ErrorKind::OutOfRange, &[]);
    assert_eq!(m, "t.toml: ensemble.replicas = 0: must be an integer >= 1");
    says(CLOSED, &["ensemble.replicas=-2"], ErrorKind::OutOfRange, &["= -2"]);
    let m = says(CLOSED, &["ensemble.seed=-1"], ErrorKind::OutOfRange, &[]);
    assert_eq!(m, "t.toml: ensemble.seed = -1: must be an integer from 0 to 2^63 - 1");
    let s = ok(CLOSED, &["ensemble.seed=9223372036854775807", "ensemble.replicas=1"]);
    assert_eq!((s.seed, s.replicas), (i64::MAX as u64, 1));
}

#[test]
fn unknown_control_kind() {
    let m = says(CLOSED, &["control.kind=pid"], ErrorKind::OutOfRange, &[]);
    assert_eq!(
        m,
        "t.toml: control.kind = \"pid\": must be one of \"none\", \"open-loop\", \"closed-loop\""
    );
    says(
        CLOSED,
        &["control.kind=closed_loop"],
        ErrorKind::OutOfRange,
        &["(did you mean \"closed-loop\"?)"],
    );
    says(CLOSED, &["control.kind=7"], ErrorKind::OutOfRange, &["control.kind = \"7\""]);
    let text = CLOSED.replace("kind = \"closed-loop\"", "kind = 7");
    says(&text, &[], ErrorKind::WrongType, &["`control.kind` = 7"]);
}

#[test]
fn bad_name_initial_kind_and_stationary_window() {
    for name in ["", "../etc", "a b", ".hidden", "ü"] {
        let text = CLOSED.replace("name = \"closed-loop\"", &format!("name = {name:?}"));
        says(&text, &[], ErrorKind::OutOfRange, &["name = ", "A-Z a-z 0-9 . _ -"]);
    }
    assert_eq!(ok(CLOSED, &["name=run_2.v-1"]).name, "run_2.v-1");
    says(
        CLOSED,
        &["initial.kind=random"],
        ErrorKind::OutOfRange,
        &["initial.kind = \"random\"", "\"uniform\""],
    );
    let m = says(CLOSED, &["analysis.stationary_from=250"], ErrorKind::OutOfRange, &[]);
    assert_eq!(
        m,
        "t.toml: analysis.stationary_from = 250.0: must be >= 0 and < time.horizon = 250"
    );
    says(CLOSED, &["analysis.stationary_from=-1"], ErrorKind::OutOfRange, &["-1"]);
    assert_eq!(ok(CLOSED, &["analysis.stationary_from=0"]).stationary_from, 0.0);
    assert_eq!(ok(CLOSED, &["initial.speed=-3"]).initial_speed, Some(-3.0));
}

/// The `--set`s that end an error message (`; add --set a=1 --set b=2`).
fn the_fix(m: &str) -> Vec<String> {
    let (_, fix) = m.rsplit_once("; add ").unwrap_or_else(|| panic!("no fix in {m}"));
    fix.split("--set ").map(str::trim).filter(|s| !s.is_empty()).map(String::from).collect()
}

#[test]
fn an_override_that_invalidates_a_key_of_the_file_says_the_fix() {
    let cases: [(&[&str], &str); 5] = [
        (
            &["time.horizon=5"],
            "t.toml: analysis.stationary_from = 100.0: must be >= 0 and < time.horizon = 5; \
             add --set analysis.stationary_from=2",
        ),
        (
            &["time.horizon=0.05"],
            "t.toml: time.record_every = 0.1: must be a divisor of time.horizon = 0.05 (in \
             steps of 0.001); add --set time.record_every=0.05 --set \
             analysis.stationary_from=0.02",
        ),
        (
            &["time.horizon=0.15"],
            "t.toml: time.record_every = 0.1: must be a divisor of time.horizon = 0.15 (in \
             steps of 0.001); add --set time.record_every=0.075 --set \
             analysis.stationary_from=0.06",
        ),
        (
            &["time.dt=0.2"],
            "t.toml: time.record_every = 0.1: must be >= time.dt; add --set \
             time.record_every=0.2",
        ),
        (
            &["time.dt=0.003"],
            "t.toml: time.horizon = 250: must be a whole number (1 to 2^32 - 1) of steps of \
             time.dt = 0.003; add --set time.horizon=249.999 --set time.record_every=0.003",
        ),
    ];
    for (sets, want) in cases {
        let m = fails(CLOSED, sets).1;
        assert_eq!(m, want);
        // The fix is exact: with it the scenario loads.
        let mut fixed: Vec<String> = strings(sets);
        fixed.extend(the_fix(&m));
        parse(CLOSED, "t.toml", &fixed).unwrap_or_else(|e| panic!("{sets:?} + fix: {e}"));
    }
    // The defaults' window moves with the horizon; no error, no fix.
    let s = ok(&without(CLOSED, "analysis", ""), &["time.horizon=5"]);
    assert_eq!(s.stationary_from, 2.0);
    // A typed value that is wrong gets no fix (the range says it all), nor does a file that
    // is wrong by itself.
    for sets in [
        &["time.horizon=5", "analysis.stationary_from=5"][..],
        &["time.record_every=0.3"][..],
        &["time.horizon=1.0005"][..],
    ] {
        assert!(!fails(CLOSED, sets).1.contains("; add"), "{sets:?}");
    }
    let text = CLOSED.replace("stationary_from = 100.0", "stationary_from = 300.0");
    assert!(!fails(&text, &[]).1.contains("; add"));
}

#[test]
fn malformed_set() {
    let cases = [
        ("model.alpha", "no `=`"),
        ("alpha=1", "`alpha` is not a table.key, did you mean `model.alpha`?"),
        ("=1", "the key is empty"),
        ("model.=1", "empty table or key"),
        (".alpha=1", "empty table or key"),
        ("model.alpha=", "the value is empty"),
        ("model.alpah=1", "unknown key `model.alpah` (did you mean `model.alpha`?)"),
        ("road.vehicles.x=1", "unknown key `road.vehicles.x`"),
        ("plot.width=1", "unknown key `plot.width`"),
    ];
    for (set, why) in cases {
        let (e, m) = fails(CLOSED, &[set]);
        assert_eq!(e.kind(), ErrorKind::BadSet, "{m}");
        assert!(m.starts_with(&format!("t.toml: --set `{set}`: ")), "{m}");
        assert!(m.contains(why), "{m:?} lacks {why:?}");
    }
    let text = edit(CLOSED, |t| {
        t.insert("model".into(), Value::Integer(1));
    });
    says(&text, &["model.alpha=1"], ErrorKind::BadSet, &["`model` in the scenario is not a table"]);
}

#[test]
fn not_utf8() {
    let e = parse_bytes(b"name = \"caf\xe9\"\n", "t.toml", &[]).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotUtf8);
    assert_eq!(e.to_string(), "t.toml: not UTF-8 text (invalid byte at 11)");
    let dir = std::env::temp_dir().join(format!("phcf-scenario-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("latin1.toml");
    std::fs::write(&path, b"\xff\xfe").unwrap();
    let m = load(&path, &[]).unwrap_err().to_string();
    assert_eq!(m, format!("{}: not UTF-8 text (invalid byte at 0)", path.display()));
    let e = load(&dir.join("absent.toml"), &[]).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Read);
    assert!(e.to_string().contains("absent.toml: cannot read the file: "), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
    // A byte-order mark is not an error.
    ok(&format!("\u{feff}{CLOSED}"), &[]);
}

#[test]
fn not_toml() {
    let m = says("name = \"x\"\n[road\nvehicles = 3", &[], ErrorKind::NotToml, &[]);
    assert!(m.starts_with("t.toml: not a TOML file: line 2, column "), "{m}");
    says("{\"name\": 1}", &[], ErrorKind::NotToml, &["not a TOML file: line 1"]);
    says("a = 1\na = 2\n", &[], ErrorKind::NotToml, &["line 2", "duplicate"]);
    let deep = format!("a = {}", "[".repeat(100_000));
    says(&deep, &[], ErrorKind::NotToml, &["not a TOML file"]);
}

#[test]
fn messages_stay_on_one_line() {
    let text = CLOSED.replace("[road]", "[road]\n\"bad\\nkey\" = 1");
    let m = says(&text, &[], ErrorKind::Unknown, &["bad\\nkey"]);
    assert!(!m.contains('\n'));
    let e = parse(CLOSED, "dir\nname.toml", &strings(&["name=\"a\\nb\""])).unwrap_err();
    assert_eq!(
        e.to_string(),
        "dir\\nname.toml: name = \"a\\nb\": must be a string of 1 to 255 characters A-Z a-z 0-9 . _ - (not starting with .)"
    );
}

#[test]
fn overrides_apply_in_order() {
    let s = ok(CLOSED, &["model.alpha=0.7", "ensemble.replicas=5", "model.alpha=0.9"]);
    assert_eq!((s.model.alpha(), s.replicas), (0.9, 5));
    let sets = ["control.kind=open-loop", "control.gamma=0.1", "control.speed=2.05"];
    let s = ok(NONE, &sets);
    assert_eq!(s.model.control(), Control::open_loop(0.1, 2.05).unwrap());
    assert_eq!(
        ok(NONE, &["control.kind=\"open-loop\"", "control.gamma=1", "control.speed=1"])
            .model
            .gamma(),
        1.0
    );
    assert_eq!(ok(CLOSED, &["name=2024"]).name, "2024");
    assert_eq!(ok(CLOSED, &[" name = foo "]).name, "foo");
    // An override may add a table the file lacks.
    let s = ok(&without(CLOSED, "analysis", ""), &["analysis.stationary_from=20"]);
    assert_eq!(s.stationary_from, 20.0);
    // The CLI's path: overrides on a table, then validation.
    let mut table: Table = CLOSED.parse().unwrap();
    apply_override(&mut table, "ensemble.replicas=3").unwrap();
    apply_override(&mut table, "ensemble.seed=9").unwrap();
    let s = from_table(table, "t.toml").unwrap();
    assert_eq!((s.replicas, s.seed), (3, 9));
    let e = apply_override(&mut Table::new(), "x").unwrap_err();
    assert_eq!(e.to_string(), "--set `x`: no `=`; expected --set table.key=value (or name=value)");
    assert_eq!(e.in_file("f.toml").to_string().split(": ").next(), Some("f.toml"));
}

#[test]
fn the_resolved_scenario_reloads_to_the_same_scenario() {
    let variants = [
        ok(CLOSED, &[]),
        ok(OPEN, &["initial.speed=1.5", "model.alpha=0.25"]),
        ok(NONE, &["time.horizon=500", "ensemble.seed=7"]),
        ok(&without(CLOSED, "analysis", ""), &["road.length=141", "time.horizon=0.3"]),
        ok(CLOSED, &BARRIER),
        ok(
            CLOSED,
            &[
                "control.function=saturated",
                "control.max_speed=3",
                "initial.mode=3",
                "initial.amplitude=0.2",
            ],
        ),
        ok(&closed_with(&BANDO).0, &closed_with(&BANDO).1),
        ok(OPEN, &["analysis.collision_gap=2"]),
    ];
    for s in variants {
        let again = parse(&s.resolved, "resolved", &[]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(again, s);
    }
    let s = ok(NONE, &["time.horizon=500"]);
    assert_eq!(s.stationary_from, 100.0, "an explicit stationary_from is kept");
}

/// A scenario in which every kind that takes `key` is chosen (the text and its `--set`s).
fn taking(key: &Key) -> (String, Vec<String>) {
    let label = match key.takes {
        Takes::Only(labels) => labels[0],
        Takes::Every | Takes::ZeroFor(_) => "",
    };
    let (text, sets): (String, Vec<&str>) = match label {
        "log-barrier" => (CLOSED.to_string(), BARRIER.to_vec()),
        "closed-loop bando" => closed_with(&BANDO),
        "closed-loop saturated" => {
            (CLOSED.to_string(), vec!["control.function=saturated", "control.max_speed=3"])
        }
        "closed-loop tanh" => closed_with(&TANH),
        "closed-loop cosine" => closed_with(&COSINE),
        "open-loop" => (OPEN.to_string(), vec![]),
        _ => (CLOSED.to_string(), vec![]),
    };
    let mut sets: Vec<String> = strings(&sets);
    if ["initial.mode", "initial.amplitude"].contains(&key.full().as_str()) {
        sets.extend(strings(&["initial.mode=1", "initial.amplitude=0.1"]));
    }
    (text, sets)
}

/// The key table's ranges are those that validation (here or in a core constructor) checks:
/// every real or integer key just out of its row's range is refused, naming the key as the
/// row does (with its symbol) and what is allowed as the row says it; and every real key is
/// refused when not finite.
#[test]
fn the_key_tables_ranges_are_the_ones_checked() {
    let mut checked = 0;
    for key in &KEYS {
        let (text, sets) = taking(key);
        ok(&text, &sets.iter().map(String::as_str).collect::<Vec<_>>());
        let bad = match key.domain {
            Domain::Real { lo: Lo::Above(x), .. } => Some(format!("{x}")),
            Domain::Real { lo: Lo::AtLeast(x), .. } => Some(format!("{}", x - 1.0)),
            Domain::Int { min, .. } => Some(format!("{}", min - 1)),
            _ => None,
        };
        let mut values: Vec<String> = bad.into_iter().collect();
        if key.ty() == Ty::Real {
            values.push("inf".into());
        }
        for value in values {
            let mut with = sets.clone();
            with.push(format!("{}={value}", key.full()));
            let with: Vec<&str> = with.iter().map(String::as_str).collect();
            let (e, m) = fails(&text, &with);
            assert_eq!(e.key(), Some(key.full().as_str()), "{m}");
            assert!(m.contains(&format!(" {} = ", key.param())), "{m}");
            let allowed = e.allowed().unwrap();
            if value == "inf" {
                assert_eq!(e.kind(), ErrorKind::NotFinite, "{m}");
                assert!(allowed.contains("finite"), "{m}");
            } else {
                assert_eq!(e.kind(), ErrorKind::OutOfRange, "{m}");
                assert!(allowed.starts_with(&key.range()), "{m} is not {}", key.range());
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 23 + 27, "23 ranges, 27 real keys");
}

// Property tests: the loader never panics, every rejection is an error value on one line,
// and every accepted scenario is consistent and reloads from its resolved TOML.

fn key_name() -> impl Strategy<Value = String> {
    let known: Vec<String> = KEYS
        .iter()
        .map(|k| k.key.to_string())
        .chain(TABLES.iter().map(|(t, _)| t.to_string()))
        .collect();
    prop_oneof![4 => prop::sample::select(known), 1 => "[a-z_.]{0,8}", 1 => any::<String>()]
}

fn scalar() -> impl Strategy<Value = Value> {
    let floats = vec![
        0.0,
        -0.0,
        0.001,
        0.1,
        0.3,
        1.0,
        2.05,
        141.0,
        250.0,
        1e300,
        -1e-300,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ];
    let words = vec![
        "none",
        "open-loop",
        "closed-loop",
        "uniform",
        "x",
        "",
        "quadratic",
        "log-barrier",
        "linear",
        "bando",
        "saturated",
        "euler-maruyama",
    ];
    prop_oneof![
        any::<i64>().prop_map(Value::Integer),
        (-3i64..30).prop_map(Value::Integer),
        any::<f64>().prop_map(Value::Float),
        prop::sample::select(floats).prop_map(Value::Float),
        any::<bool>().prop_map(Value::Boolean),
        prop::sample::select(words).prop_map(|s| Value::String(s.to_string())),
        any::<String>().prop_map(Value::String),
    ]
}

fn value() -> impl Strategy<Value = Value> {
    scalar().prop_recursive(3, 24, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            prop::collection::btree_map(key_name(), inner, 0..4)
                .prop_map(|m| Value::Table(m.into_iter().collect())),
        ]
    })
}

/// Checks the outcome of one parse: an error on one line, or a consistent scenario.
fn check(outcome: Result<Scenario, ScenarioError>) -> Result<(), TestCaseError> {
    match outcome {
        Err(e) => {
            let m = e.to_string();
            prop_assert!(!m.contains('\n') && !m.contains('\r'), "{}", m);
        }
        Ok(s) => {
            prop_assert!(s.replicas >= 1);
            prop_assert!(s.stationary_from >= 0.0 && s.stationary_from < s.grid.horizon());
            prop_assert!(s.grid.records() * OBSERVABLES.len() <= MAX_RECORD_ROWS);
            let again = parse(&s.resolved, "resolved", &[]);
            prop_assert_eq!(again.as_ref().ok(), Some(&s), "{:?}", again);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        check(parse_bytes(&bytes, "fuzz", &[]))?;
    }

    #[test]
    fn damaged_files_never_panic(at in 0usize..2000, junk in any::<String>(), cut in any::<bool>()) {
        let mut text = CLOSED.to_string();
        let at = (0..=at.min(text.len())).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
        if cut { text.truncate(at) } else { text.insert_str(at, &junk) }
        check(parse(&text, "fuzz", &[]))?;
    }

    #[test]
    fn arbitrary_documents_never_panic(doc in prop::collection::btree_map(key_name(), value(), 0..8)) {
        let table: Table = doc.into_iter().collect();
        if let Ok(text) = toml::to_string(&table) {
            check(parse(&text, "fuzz", &[]))?;
        }
        check(from_table(table, "fuzz"))?;
    }

    #[test]
    fn mutated_scenarios_never_panic(
        base in prop::sample::select(vec![CLOSED, OPEN, NONE]),
        edits in prop::collection::vec(
            (prop::sample::select(vec!["", "road", "model", "control", "initial", "time",
                "ensemble", "analysis"]), key_name(), prop::option::of(value())),
            1..5,
        ),
    ) {
        let mut table: Table = base.parse().unwrap();
        for (t, k, v) in edits {
            let target = if t.is_empty() { Some(&mut table) } else {
                table.get_mut(t).and_then(Value::as_table_mut)
            };
            if let Some(target) = target {
                match v {
                    Some(v) => { target.insert(k, v); }
                    None => { target.remove(&k); }
                }
            }
        }
        if let Ok(text) = toml::to_string(&table) {
            check(parse(&text, "fuzz", &[]))?;
        }
    }

    #[test]
    fn arbitrary_sets_never_panic(
        sets in prop::collection::vec(prop_oneof![
            any::<String>(),
            "(name|[a-z]{1,8}\\.[a-z_]{1,14})=[ -~]{0,12}",
            (prop::sample::select(KEYS.iter().map(|k| k.full()).collect::<Vec<_>>()),
                scalar()).prop_map(|(k, v)| format!("{k}={}", show(&v))),
        ], 0..5),
    ) {
        check(parse(CLOSED, "fuzz", &sets))?;
    }
}
