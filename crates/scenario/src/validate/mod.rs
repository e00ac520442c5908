//! Validation: a scenario table (after its overrides) to a [`Scenario`], or the first rule it
//! breaks. The structure and the kinds first, then each table in the order of the format
//! (`road` and `model` with `control`, since the model needs the control; `initial`, `time`,
//! `ensemble`, `analysis`), then the resolved TOML with its defaults written in. A key's own
//! range is in its row of the key table (`crate::keys`) or in a core constructor; the rules
//! between keys are named functions of the table's module.

mod analysis;
mod control;
mod ensemble;
mod fleet;
mod initial;
mod model;
mod road;
mod time;

use std::collections::BTreeSet;

use phcf_core::{
    Control, Fleet, Integrator, Model, Noise, SpeedFunction, TimeGrid, TransientMethod,
};
use toml::{Table, Value};

pub use analysis::STATIONARY_FRACTION;
pub(crate) use fleet::{fleet_set, fleet_unset};
pub use time::MAX_RECORD_ROWS;

use crate::error::{ErrorKind, ScenarioError};
use crate::keys::{self, TABLES, keys_of};
use crate::kinds::{self, Variant};
use crate::read::Doc;
use crate::render::{fmt_float, shorten, show};
use crate::suggest::{suggest, unknown_key_message};

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The name, also the output folder `runs/<name>` (characters A-Z a-z 0-9 . _ -).
    pub name: String,
    /// The model: N, L, α, β, σ and the control.
    pub model: Model,
    /// The time grid: δt, the horizon and the record interval.
    pub grid: TimeGrid,
    /// The initial speed of every vehicle; `None` for the uniform-flow speed.
    pub initial_speed: Option<f64>,
    /// The number of replicas (≥ 1).
    pub replicas: u64,
    /// The seed of the counter-based streams (0 ..= 2^63 − 1 from a file).
    pub seed: u64,
    /// The start of the window for limit estimates: 0 ≤ stationary_from < horizon.
    pub stationary_from: f64,
    /// The integrator (`time.scheme`, default the paper's Euler–Maruyama scheme).
    pub integrator: Integrator,
    /// The law of the increments (`time.noise`, default Gaussian; Gaussian under `"exact"`).
    pub noise: Noise,
    /// How the theory computes the scheme's transient moments (`analysis.transient`, default
    /// step by step).
    pub transient: TransientMethod,
    /// The gap below which two vehicles have collided (`analysis.collision_gap`; default
    /// [`Model::default_collision_gap`]).
    pub collision_gap: f64,
    /// The Fourier mode j and amplitude a of a perturbed start (`initial.mode`,
    /// `initial.amplitude`; [`phcf_core::State::perturbed`]), or `None` for the uniform start.
    pub perturbation: Option<(usize, f64)>,
    /// The mixed fleet of `[[fleet]]` (README, "Mixed fleets"), or `None` for the homogeneous
    /// ring of `[control]` and `model.sigma`. A fleet whose vehicles all have one control and
    /// σ has them in [`Scenario::model`] too.
    pub fleet: Option<Fleet>,
    /// The resolved TOML after overrides and defaults: a complete, re-loadable scenario.
    pub resolved: String,
}

/// Every top-level key is `name` or a table of the format, and every key in a table is a key of
/// that table.
fn check_structure(root: &Table) -> Result<(), ScenarioError> {
    for (name, value) in root {
        if name == "name" {
            continue;
        }
        if !TABLES.iter().any(|(t, _)| t == name) {
            let shown = shorten(name);
            let message = match (value, suggest(None, name)) {
                (Value::Table(_), Some(s)) => {
                    format!("unknown table [{shown}] (did you mean {s}?)")
                }
                (_, Some(s)) => format!("unknown key `{shown}` (did you mean {s}?)"),
                (Value::Table(_), None) => {
                    let tables: Vec<_> = TABLES.iter().map(|(t, _)| *t).collect();
                    format!("unknown table [{shown}] (the tables are {})", tables.join(", "))
                }
                (_, None) => format!("unknown key `{shown}` (top-level keys: name and the tables)"),
            };
            return Err(ScenarioError::bare(ErrorKind::Unknown, message));
        }
        let Value::Table(table) = value else {
            let allowed = format!("a table [{name}] of {}", keys_of(name));
            return Err(ScenarioError::wrong_type(name, value, &allowed));
        };
        for key in table.keys() {
            if keys::key(name, key).is_none() {
                return Err(ScenarioError::bare(
                    ErrorKind::Unknown,
                    unknown_key_message(name, key),
                ));
            }
        }
    }
    Ok(())
}

/// Validates a table; `typed` holds the keys given on the command line (for the fixes that
/// an error suggests).
pub(crate) fn validate(
    root: &mut Table,
    typed: &BTreeSet<String>,
) -> Result<Scenario, ScenarioError> {
    let taken = fleet::take(root)?;
    check_structure(root)?;
    let mut variants = Vec::new();
    for t in kinds::KIND_TABLES {
        variants.extend(kinds::check_kind(root, t)?);
    }
    let doc = Doc { root };
    let name = name(&doc)?;
    let mut model = model::model(&doc)?;
    let fleet = match &taken {
        Some(t) => Some(fleet::fleet(t, root, &model)?),
        None => None,
    };
    // A homogeneous fleet is its model: the theory and every integrator apply.
    if let Some(f) = fleet.as_ref().filter(|f| f.is_homogeneous()) {
        model = fleet::with_vehicle(&model, &f.vehicles()[0]);
    }
    let mixed = fleet.as_ref().filter(|f| !f.is_homogeneous());
    let (initial_speed, perturbation) = initial::initial(&doc, &model)?;
    if let Some(f) = mixed {
        fleet::start(&model, f, initial_speed, perturbation)?;
    }
    let times = time::times(&doc)?;
    // A window given by the file (the fixes suggest a new one if an override moves the horizon).
    let given = analysis::given_window(&doc)?;
    let file_window = given.filter(|_| !typed.contains("analysis.stationary_from"));
    let grid = time::grid(times, typed, file_window)?;
    let scheme = time::integrator(&doc, &model)?;
    let noise = time::noise(&doc, scheme)?;
    let transient = analysis::transient(&doc)?;
    if mixed.is_some() && scheme != Integrator::EulerMaruyama {
        return Err(ScenarioError::range(
            ErrorKind::Conflict,
            "time.scheme",
            format!("{:?}", scheme.name()),
            "\"euler-maruyama\" for a mixed fleet (vehicles with different controls or σ)".into(),
        ));
    }
    let (replicas, seed) = ensemble::ensemble(&doc)?;
    let stationary_from = analysis::window(given, &grid, typed)?;
    let collision_gap = match mixed {
        Some(f) if doc.get("analysis", "collision_gap").is_none() => {
            fleet::default_collision_gap(&model, f)
        }
        _ => analysis::collision_gap(&doc, &model)?,
    };
    if let Some(t) = taken {
        fleet::restore(root, t);
    }
    let resolved = resolved(root, &variants, &model, stationary_from, collision_gap)?;
    Ok(Scenario {
        name,
        model,
        grid,
        initial_speed,
        replicas,
        seed,
        stationary_from,
        integrator: scheme,
        noise,
        transient,
        collision_gap,
        perturbation,
        fleet,
        resolved,
    })
}

/// The name: a string of the characters that a folder name may safely hold.
fn name(doc: &Doc) -> Result<String, ScenarioError> {
    let name = doc.require("", "name", doc.string("", "name")?)?;
    let name_ok = (1..=255).contains(&name.len())
        && !name.starts_with('.')
        && name.bytes().all(|b| b.is_ascii_alphanumeric() || b"._-".contains(&b));
    if !name_ok {
        let shown = show(&Value::String(name.to_string()));
        let key = keys::the("", "name");
        return Err(ScenarioError::range(ErrorKind::OutOfRange, &key.param(), shown, key.range()));
    }
    Ok(name.to_string())
}

/// An integer key in its row's range, `bound` being the value of an upper bound by other keys
/// (`initial.mode` ≤ N − 1, shown as `= 19`).
fn int_in_range(table: &str, name: &str, v: i64, bound: Option<i64>) -> Result<i64, ScenarioError> {
    let key = keys::the(table, name);
    let keys::Domain::Int { min, .. } = key.domain else {
        unreachable!("{} is an integer key", key.full())
    };
    if v >= min && bound.is_none_or(|b| v <= b) {
        return Ok(v);
    }
    let allowed = match bound {
        Some(b) => format!("{} = {b}", key.range()),
        None => key.range(),
    };
    Err(ScenarioError::range(ErrorKind::OutOfRange, &key.param(), v, allowed))
}

/// A real key finite and above its row's lower end (its upper bound by other keys, if any, is
/// a rule of its table).
fn real_in_range(table: &str, name: &str, x: f64) -> Result<f64, ScenarioError> {
    let key = keys::the(table, name);
    let keys::Domain::Real { lo, .. } = key.domain else {
        unreachable!("{} is a real key", key.full())
    };
    let (kind, allowed) = if !x.is_finite() {
        let allowed = match lo {
            keys::Lo::Any => key.range(),
            _ => format!("finite and {}", key.range()),
        };
        (ErrorKind::NotFinite, allowed)
    } else if !lo.holds(x) {
        (ErrorKind::OutOfRange, key.range())
    } else {
        return Ok(x);
    };
    Err(ScenarioError::range(kind, &key.param(), fmt_float(x), allowed))
}

/// The resolved TOML: the table with the defaults written in, so that it does not depend on
/// them. The defaults of the general model class only outside the paper's model, whose
/// resolved scenario stays as it was before they existed (users compare `phcf.scenario`).
fn resolved(
    root: &mut Table,
    variants: &[&Variant],
    model: &Model,
    stationary_from: f64,
    collision_gap: f64,
) -> Result<String, ScenarioError> {
    if let Some(t) = sub(root, "initial") {
        t.entry("kind").or_insert_with(|| Value::String("uniform".into()));
    }
    if let Some(t) = sub(root, "analysis") {
        t.entry("stationary_from").or_insert(Value::Float(stationary_from));
    }
    if !model.is_linear() {
        for v in variants {
            let Some(t) = sub(root, v.table) else { continue };
            for (key, value) in v.when {
                t.entry(*key).or_insert_with(|| Value::String(value.to_string()));
            }
        }
        if let (Some(t), Control::Feedback { function: SpeedFunction::Bando { width, .. }, .. }) =
            (sub(root, "control"), model.control())
        {
            t.entry("width").or_insert(Value::Float(width));
        }
        if let Some(t) = sub(root, "analysis") {
            t.entry("collision_gap").or_insert(Value::Float(collision_gap));
        }
    }
    toml::to_string(root).map_err(|e| {
        ScenarioError::bare(ErrorKind::NotToml, format!("cannot write the resolved scenario: {e}"))
    })
}

/// The table `name` of `root`, created if absent (`None` if `name` holds a non-table).
pub(crate) fn sub<'t>(root: &'t mut Table, name: &str) -> Option<&'t mut Table> {
    root.entry(name.to_string()).or_insert_with(|| Value::Table(Table::new())).as_table_mut()
}
