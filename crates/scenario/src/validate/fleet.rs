//! `[[fleet]]`: the classes of a mixed fleet, and `road.placement` / `road.order`, which put
//! their vehicles on the ring (README, "Mixed fleets").
//!
//! A class has a `name`, a `count` (one class may leave it out and take the vehicles that
//! remain; 0 is an empty class), `sigma` and any key of `[control]`, which override
//! `model.sigma` and `[control]` for its vehicles. A class that names another `kind` or
//! `function` than `[control]`'s drops the keys of `[control]` that its own kind does not
//! take. A number key may be a list of `count` numbers, one per vehicle of the class in ring
//! order (quenched heterogeneity).
//!
//! Vehicle n follows vehicle n + 1 (Δq_n = q_{n+1} − q_n; vehicle N follows vehicle 1).
//! `road.placement = "block"` (the default) puts the classes one after another in file order,
//! vehicles 1..c_1 the first class; `"spread"` spreads each class as evenly as possible (the
//! j-th vehicle of a class of c vehicles at the ring fraction (j + ½)/c, ties in file order);
//! `road.order` lists the N classes by name, vehicle 1 first.

use phcf_core::{Control, Fleet, Model, Potential, State, Vehicle};
use toml::{Table, Value};

use super::control;
use crate::error::{ErrorKind, ScenarioError};
use crate::keys;
use crate::kinds::{self, and_list};
use crate::read::Doc;
use crate::render::{fmt_float, show};

/// What the scenario table held of a fleet, taken out before the tables are checked.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Taken {
    classes: Vec<Value>,
    placement: Option<Value>,
    order: Option<Value>,
}

/// The keys of a class beyond those of `[control]`.
const OWN_KEYS: [&str; 3] = ["name", "count", "sigma"];

/// The keys of `road` that only a fleet takes.
const ROAD_KEYS: [&str; 2] = ["placement", "order"];

/// A bad fleet: one line naming the key.
fn bad(kind: ErrorKind, message: String) -> ScenarioError {
    ScenarioError::bare(kind, message)
}

/// Takes `[[fleet]]`, `road.placement` and `road.order` out of `root` (the other tables are
/// checked as without a fleet); `None` when there is no `[[fleet]]`.
pub(super) fn take(root: &mut Table) -> Result<Option<Taken>, ScenarioError> {
    let road = root.get_mut("road").and_then(Value::as_table_mut);
    let (placement, order) = match road {
        Some(t) => (t.remove("placement"), t.remove("order")),
        None => (None, None),
    };
    let Some(fleet) = root.remove("fleet") else {
        if let Some(k) = [("placement", &placement), ("order", &order)]
            .iter()
            .find_map(|(k, v)| v.as_ref().map(|_| *k))
        {
            return Err(bad(ErrorKind::Conflict, format!("road.{k}: needs [[fleet]] classes")));
        }
        return Ok(None);
    };
    let Value::Array(classes) = fleet else {
        return Err(ScenarioError::wrong_type("fleet", &fleet, "an array of tables [[fleet]]"));
    };
    if classes.is_empty() {
        return Err(bad(ErrorKind::Missing, "fleet: at least one [[fleet]] class".into()));
    }
    Ok(Some(Taken { classes, placement, order }))
}

/// Puts back what [`take`] took, for the resolved TOML.
pub(super) fn restore(root: &mut Table, taken: Taken) {
    if let Some(road) = root.get_mut("road").and_then(Value::as_table_mut) {
        for (k, v) in ROAD_KEYS.iter().zip([taken.placement, taken.order]) {
            if let Some(v) = v {
                road.insert(k.to_string(), v);
            }
        }
    }
    root.insert("fleet".into(), Value::Array(taken.classes));
}

/// One class as read: its name, its table and its count (None: the vehicles that remain).
struct Class<'t> {
    name: String,
    table: &'t Table,
    count: Option<usize>,
}

/// The fleet of `taken` on the ring of `model` (N, the shared potential), each class over
/// the `[control]` of `root` and `model.sigma`.
pub(super) fn fleet(taken: &Taken, root: &Table, model: &Model) -> Result<Fleet, ScenarioError> {
    let n = model.vehicles();
    let classes = read_classes(&taken.classes)?;
    let order = order_of(taken, &classes)?;
    let counts = counts(&classes, n, order.as_deref())?;
    let ring = match order {
        Some(order) => order,
        None => placement(taken, &counts)?,
    };
    let base = root.get("control").and_then(Value::as_table).cloned().unwrap_or_default();
    let mut vehicles: Vec<Option<Vehicle>> = vec![None; n];
    for (c, class) in classes.iter().enumerate() {
        let laws = class_laws(class, counts[c], &base, model.sigma())?;
        let members = ring.iter().enumerate().filter(|(_, k)| **k == c).map(|(i, _)| i);
        for (slot, (control, sigma)) in members.zip(laws) {
            vehicles[slot] = Some(Vehicle { class: c, control, sigma });
        }
    }
    let names = classes.iter().map(|c| c.name.clone()).collect();
    let vehicles = vehicles.into_iter().map(|v| v.expect("every slot has a class")).collect();
    Fleet::new(names, vehicles).map_err(ScenarioError::from_param)
}

/// The classes' names (unique, of A-Z a-z 0-9 _ -, not `all`), counts and keys.
fn read_classes(values: &[Value]) -> Result<Vec<Class<'_>>, ScenarioError> {
    let mut classes: Vec<Class> = Vec::new();
    for (i, value) in values.iter().enumerate() {
        let Value::Table(table) = value else {
            let what = format!("fleet[{}]", i + 1);
            return Err(ScenarioError::wrong_type(&what, value, "a table [[fleet]]"));
        };
        let name = match table.get("name") {
            Some(Value::String(s)) => s.clone(),
            Some(v) => {
                let what = format!("fleet[{}].name", i + 1);
                return Err(ScenarioError::wrong_type(&what, v, "a class name (a string)"));
            }
            None => {
                let m = format!("fleet[{}]: missing key `name` (the class's name)", i + 1);
                return Err(bad(ErrorKind::Missing, m));
            }
        };
        let ok = (1..=64).contains(&name.len())
            && name.bytes().all(|b| b.is_ascii_alphanumeric() || b"_-".contains(&b))
            && name != "all";
        if !ok {
            let allowed = "1 to 64 characters A-Z a-z 0-9 _ - (not \"all\")".to_string();
            let shown = show(&Value::String(name.clone()));
            let key = format!("fleet[{}].name", i + 1);
            return Err(ScenarioError::range(ErrorKind::OutOfRange, &key, shown, allowed));
        }
        if classes.iter().any(|c| c.name == name) {
            let m = format!("fleet.{name}.name: two [[fleet]] classes are named {name:?}");
            return Err(bad(ErrorKind::Conflict, m));
        }
        for key in table.keys() {
            if !OWN_KEYS.contains(&key.as_str()) && keys::key("control", key).is_none() {
                let m = format!(
                    "fleet.{name}: unknown key `{key}` (a class takes name, count, sigma and the \
                     keys of [control])"
                );
                return Err(bad(ErrorKind::Unknown, m));
            }
        }
        let count = match table.get("count") {
            None => None,
            Some(Value::Integer(c)) if *c >= 0 => Some(*c as usize),
            Some(Value::Integer(c)) => {
                let key = format!("fleet.{name}.count");
                let allowed = "an integer >= 0".to_string();
                return Err(ScenarioError::range(ErrorKind::OutOfRange, &key, c, allowed));
            }
            Some(v) => {
                let key = format!("fleet.{name}.count");
                return Err(ScenarioError::wrong_type(&key, v, "an integer >= 0"));
            }
        };
        classes.push(Class { name, table, count });
    }
    Ok(classes)
}

/// `road.order` as class indices, if given (N names of classes).
fn order_of(taken: &Taken, classes: &[Class]) -> Result<Option<Vec<usize>>, ScenarioError> {
    let Some(order) = &taken.order else { return Ok(None) };
    if taken.placement.is_some() {
        let m = "road.order: absent with road.placement (one of the two places the classes)";
        return Err(bad(ErrorKind::Conflict, m.into()));
    }
    let names: Vec<String> = classes.iter().map(|c| format!("{:?}", c.name)).collect();
    let what = format!("a list of N class names ({})", and_list(&names).replace(" and ", " or "));
    let Value::Array(items) = order else {
        return Err(ScenarioError::wrong_type("road.order", order, &what));
    };
    items
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let found = v.as_str().and_then(|s| classes.iter().position(|c| c.name == s));
            found.ok_or_else(|| {
                let key = format!("road.order[{}]", i + 1);
                ScenarioError::range(ErrorKind::OutOfRange, &key, show(v), what.clone())
            })
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

/// The count of every class: as given, the one class without a count taking the vehicles
/// that remain; they add up to N (and, with `road.order`, to the order's tallies).
fn counts(
    classes: &[Class],
    n: usize,
    order: Option<&[usize]>,
) -> Result<Vec<usize>, ScenarioError> {
    let open: Vec<&Class> = classes.iter().filter(|c| c.count.is_none()).collect();
    if let [_, second, ..] = open[..] {
        let m = format!(
            "fleet.{}.count: required (only one class, here fleet.{}, may leave its count out)",
            second.name, open[0].name
        );
        return Err(bad(ErrorKind::Missing, m));
    }
    if let Some(order) = order
        && order.len() != n
    {
        let m = format!("road.order: {} names, must be road.vehicles = {n}", order.len());
        return Err(bad(ErrorKind::OutOfRange, m));
    }
    let given: usize = classes.iter().filter_map(|c| c.count).sum();
    let sum_text = || {
        let parts: Vec<String> = classes
            .iter()
            .filter(|c| c.count.is_some())
            .map(|c| format!("fleet.{}.count", c.name))
            .collect();
        parts.join(" + ")
    };
    let counts: Vec<usize> = match open.first() {
        Some(_) if given <= n => classes.iter().map(|c| c.count.unwrap_or(n - given)).collect(),
        Some(rest) => {
            let m = format!(
                "{} = {given}: must be <= road.vehicles = {n} (fleet.{} takes the vehicles that remain)",
                sum_text(),
                rest.name
            );
            return Err(bad(ErrorKind::OutOfRange, m));
        }
        None if given == n => classes.iter().map(|c| c.count.unwrap_or(0)).collect(),
        None => {
            let m = format!("{} = {given}: must add up to road.vehicles = {n}", sum_text());
            return Err(bad(ErrorKind::OutOfRange, m));
        }
    };
    if let Some(order) = order {
        for (c, class) in classes.iter().enumerate() {
            let tally = order.iter().filter(|&&k| k == c).count();
            if tally != counts[c] {
                let m = format!(
                    "fleet.{}.count = {}: must be its number in road.order, {tally}",
                    class.name, counts[c]
                );
                return Err(bad(ErrorKind::Conflict, m));
            }
        }
    }
    Ok(counts)
}

/// The ring order of `road.placement`: `block` (the default) or `spread`.
fn placement(taken: &Taken, counts: &[usize]) -> Result<Vec<usize>, ScenarioError> {
    let names = ["block", "spread"];
    let chosen = match &taken.placement {
        None => "block",
        Some(Value::String(s)) if names.contains(&s.as_str()) => s.as_str(),
        Some(Value::String(s)) => return Err(kinds::one_of("road.placement", s, &names)),
        Some(v) => {
            return Err(ScenarioError::wrong_type("road.placement", v, r#""block" or "spread""#));
        }
    };
    if chosen == "block" {
        return Ok(counts
            .iter()
            .enumerate()
            .flat_map(|(c, &k)| std::iter::repeat_n(c, k))
            .collect());
    }
    Ok(spread(counts))
}

/// The classes spread as evenly as possible: the j-th vehicle of a class of c at the ring
/// fraction (j + ½)/c, sorted (ties in class order).
pub(crate) fn spread(counts: &[usize]) -> Vec<usize> {
    let mut slots: Vec<(f64, usize)> = counts
        .iter()
        .enumerate()
        .flat_map(|(c, &k)| (0..k).map(move |j| ((j as f64 + 0.5) / k as f64, c)))
        .collect();
    slots.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    slots.into_iter().map(|(_, c)| c).collect()
}

/// The control and σ of each of the `count` vehicles of `class` (in ring order), over the
/// `[control]` table `base` and `model.sigma` = `sigma`.
fn class_laws(
    class: &Class,
    count: usize,
    base: &Table,
    sigma: f64,
) -> Result<Vec<(Control, f64)>, ScenarioError> {
    let name = &class.name;
    let mut merged = base.clone();
    for selector in ["kind", "function"] {
        if let Some(v) = class.table.get(selector) {
            merged.insert(selector.into(), v.clone());
        }
    }
    let switched = ["kind", "function"]
        .iter()
        .any(|s| class.table.get(*s).is_some_and(|v| base.get(*s) != Some(v)));
    if switched && let Some(v) = kinds::variant_of("control", &merged) {
        merged.retain(|k, _| {
            !kinds::is_kind_dependent("control", k) || v.takes(k) || class.table.contains_key(k)
        });
    }
    // Every number key: one value, or a list of `count` (per vehicle).
    let mut lists: Vec<(&str, &[Value])> = Vec::new();
    for (k, v) in class.table {
        if ["name", "count", "kind", "function"].contains(&k.as_str()) {
            continue;
        }
        match v {
            Value::Array(items) => {
                if items.len() != count {
                    let m = format!(
                        "fleet.{name}.{k}: a list of {} numbers, must be one per vehicle of the \
                         class ({count})",
                        items.len()
                    );
                    return Err(bad(ErrorKind::OutOfRange, m));
                }
                lists.push((k, items));
            }
            other if k != "sigma" => {
                merged.insert(k.clone(), other.clone());
            }
            _ => {}
        }
    }
    let rename = |e: ScenarioError| e.in_class(name);
    let own_sigma = |v: &Value| -> Result<f64, ScenarioError> {
        let x = match v {
            Value::Float(x) => *x,
            Value::Integer(i) => *i as f64,
            v => {
                return Err(ScenarioError::wrong_type(
                    &format!("fleet.{name}.sigma"),
                    v,
                    "a number >= 0",
                ));
            }
        };
        if x.is_finite() && x >= 0.0 {
            Ok(x)
        } else {
            let key = format!("fleet.{name}.sigma (σ)");
            let kind = if x.is_finite() { ErrorKind::OutOfRange } else { ErrorKind::NotFinite };
            Err(ScenarioError::range(kind, &key, fmt_float(x), ">= 0".into()))
        }
    };
    let law_of = |table: Table| -> Result<Control, ScenarioError> {
        let mut root = Table::new();
        root.insert("control".into(), Value::Table(table));
        kinds::check_kind(&root, "control").map_err(rename)?;
        control::control(&Doc { root: &root }).map_err(rename)
    };
    let scalar_sigma = match class.table.get("sigma") {
        Some(v @ (Value::Float(_) | Value::Integer(_))) => own_sigma(v)?,
        Some(Value::Array(_)) | None => sigma,
        Some(v) => own_sigma(v)?,
    };
    if lists.is_empty() {
        let shared = law_of(merged)?;
        return Ok(vec![(shared, scalar_sigma); count]);
    }
    (0..count)
        .map(|j| {
            let mut table = merged.clone();
            let mut s = scalar_sigma;
            for (k, items) in &lists {
                if *k == "sigma" {
                    s = own_sigma(&items[j])
                        .map_err(|e| e.with_note(&format!(" (vehicle {} of the class)", j + 1)))?;
                } else {
                    table.insert(k.to_string(), items[j].clone());
                }
            }
            let note = format!(" (vehicle {} of the class)", j + 1);
            Ok((law_of(table).map_err(|e| e.with_note(&note))?, s))
        })
        .collect()
}

/// The default collision gap of a mixed fleet: the smallest of its vehicles' defaults
/// ([`Model::default_collision_gap`] of the model with each vehicle's control).
pub(super) fn default_collision_gap(model: &Model, fleet: &Fleet) -> f64 {
    fleet
        .vehicles()
        .iter()
        .map(|v| with_vehicle(model, v).default_collision_gap())
        .fold(f64::INFINITY, f64::min)
}

/// `model` with the control and σ of vehicle `v`.
pub(super) fn with_vehicle(model: &Model, v: &Vehicle) -> Model {
    Model::new(model.vehicles(), model.length(), model.alpha(), model.beta(), v.sigma, v.control)
        .and_then(|m| m.with_potential(model.potential()))
        .expect("a vehicle of a validated fleet on a validated model")
}

/// `--set fleet.<class>.<key>=<value>` (the class made if the table has none of that name,
/// the key one of a class's), `--set road.placement=…` and `--set road.order=[…]`: the key
/// set, or `None` for another key; `Err(why)` for a bad one.
pub(crate) fn fleet_set(
    root: &mut Table,
    path: &str,
    text: &str,
) -> Result<Option<String>, String> {
    if let Some(k) = path.strip_prefix("road.").filter(|k| ROAD_KEYS.contains(k)) {
        let value = match text.parse::<Value>() {
            Ok(v @ (Value::String(_) | Value::Array(_))) => v,
            _ => Value::String(text.to_string()),
        };
        let road = root.entry("road").or_insert_with(|| Value::Table(Table::new()));
        let Value::Table(road) = road else {
            return Err("`road` in the scenario is not a table [road]".into());
        };
        road.insert(k.to_string(), value);
        return Ok(Some(path.to_string()));
    }
    let Some(rest) = path.strip_prefix("fleet.") else { return Ok(None) };
    let Some((class, key)) = rest.split_once('.').filter(|(c, k)| !c.is_empty() && !k.is_empty())
    else {
        return Err("expected --set fleet.<class>.<key>=value".into());
    };
    let string_key = ["name", "kind", "function"].contains(&key);
    if !OWN_KEYS.contains(&key) && keys::key("control", key).is_none() {
        return Err(format!(
            "fleet.{class}: unknown key `{key}` (a class takes name, count, sigma and the keys of [control])"
        ));
    }
    let value = match text.parse::<Value>() {
        Ok(Value::String(s)) => Value::String(s),
        Ok(_) | Err(_) if string_key => Value::String(text.to_string()),
        Ok(v) => v,
        Err(_) => Value::String(text.to_string()),
    };
    let classes = root.entry("fleet").or_insert_with(|| Value::Array(Vec::new()));
    let Value::Array(classes) = classes else {
        return Err("`fleet` in the scenario is not [[fleet]]".into());
    };
    let named = |v: &Value| v.get("name").and_then(Value::as_str) == Some(class);
    let slot = match classes.iter().position(named) {
        Some(i) => i,
        None => {
            let mut t = Table::new();
            t.insert("name".into(), Value::String(class.to_string()));
            classes.push(Value::Table(t));
            classes.len() - 1
        }
    };
    let Value::Table(t) = &mut classes[slot] else {
        return Err(format!("fleet.{class} is not a table"));
    };
    t.insert(key.to_string(), value);
    Ok(Some(path.to_string()))
}

/// `--unset fleet.<class>.<key>` (or the whole class, `--unset fleet.<class>`), `--unset
/// road.placement`, `--unset road.order`: `None` for another key.
pub(crate) fn fleet_unset(root: &mut Table, path: &str) -> Option<Result<(), String>> {
    if path.strip_prefix("road.").is_some_and(|k| ROAD_KEYS.contains(&k)) {
        let (_, k) = path.split_once('.')?;
        let gone = root.get_mut("road").and_then(Value::as_table_mut).and_then(|t| t.remove(k));
        return Some(gone.map(|_| ()).ok_or_else(|| format!("the file has no key `{path}`")));
    }
    let rest = path.strip_prefix("fleet.")?;
    let (class, key) = match rest.split_once('.') {
        Some((c, k)) => (c, Some(k)),
        None => (rest, None),
    };
    let Some(Value::Array(classes)) = root.get_mut("fleet") else {
        return Some(Err("the file has no [[fleet]]".into()));
    };
    let Some(i) = classes.iter().position(|v| v.get("name").and_then(Value::as_str) == Some(class))
    else {
        return Some(Err(format!("the file has no [[fleet]] class named {class:?}")));
    };
    Some(match key {
        None => {
            classes.remove(i);
            Ok(())
        }
        Some(k) => match classes[i].as_table_mut().and_then(|t| t.remove(k)) {
            Some(_) => Ok(()),
            None => Err(format!("the file has no key `{path}`")),
        },
    })
}

/// The start of a mixed fleet exists: its equilibrium ([`State::fleet_start`]), and under a
/// log barrier every initial gap above the contact distance d.
pub(super) fn start(
    model: &Model,
    fleet: &Fleet,
    speed: Option<f64>,
    perturbation: Option<(usize, f64)>,
) -> Result<(), ScenarioError> {
    let state =
        State::fleet_start(model, fleet, speed, perturbation).map_err(ScenarioError::from_param)?;
    if let Potential::LogBarrier { contact, .. } = model.potential() {
        let min = state.gaps().iter().copied().fold(f64::INFINITY, f64::min);
        if min <= contact {
            let m = format!(
                "initial.amplitude: the perturbed equilibrium of the fleet has a gap {} <= \
                 model.contact = {}",
                fmt_float(min),
                fmt_float(contact)
            );
            return Err(bad(ErrorKind::OutOfRange, m));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::spread;
    use crate::parse;
    use phcf_core::Control;

    const CLOSED: &str = include_str!("../../../../scenarios/closed-loop.toml");

    fn classes(fleet: &str, sets: &[&str]) -> Vec<usize> {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let s = parse(&format!("{CLOSED}\n{fleet}"), "t.toml", &sets).unwrap();
        s.fleet.unwrap().vehicles().iter().map(|v| v.class).collect()
    }

    #[test]
    fn block_spread_and_order_place_the_classes() {
        let two = "[[fleet]]\nname = \"h\"\n[[fleet]]\nname = \"a\"\ncount = 4\ngamma = 2.0\n";
        let block = classes(two, &[]);
        assert_eq!(block[..16], [0; 16]);
        assert_eq!(block[16..], [1; 4]);
        let spread_ring = classes(two, &["road.placement=spread"]);
        assert_eq!(spread_ring.iter().filter(|&&c| c == 1).count(), 4);
        // Evenly: the automated vehicles 5 apart.
        let at: Vec<usize> = (0..20).filter(|&n| spread_ring[n] == 1).collect();
        assert!(at.windows(2).all(|w| w[1] - w[0] == 5), "{at:?}");
        assert_eq!(spread(&[3, 1]), [0, 0, 1, 0]);
        let order: Vec<String> =
            (0..20).map(|n| if n % 5 == 2 { "\"a\"" } else { "\"h\"" }.into()).collect();
        let set = format!("road.order=[{}]", order.join(","));
        let ordered = classes(two, &[&set]);
        assert_eq!((0..20).filter(|&n| ordered[n] == 1).collect::<Vec<_>>(), [2, 7, 12, 17]);
    }

    #[test]
    fn a_class_switches_function_and_takes_lists() {
        let fleet = "[[fleet]]\nname = \"h\"\nfunction = \"bando\"\nmax_speed = 2.0\n\
                     critical_gap = 7.0\n[[fleet]]\nname = \"a\"\ncount = 2\n\
                     function = \"linear\"\ntime_gap = [1.5, 2.0]\nvehicle_length = 4.0\n\
                     sigma = [0.1, 0.2]\n";
        let text = CLOSED.replace(
            "time_gap = 1.0 # T\nvehicle_length = 5.0 # ℓ\n",
            "function = \"bando\"\nmax_speed = 2.0\ncritical_gap = 7.0\n",
        );
        let s = parse(&format!("{text}\n{fleet}"), "t.toml", &[]).unwrap();
        let f = s.fleet.unwrap();
        assert!(!f.is_homogeneous());
        let v = f.vehicles();
        assert_eq!(v[18].control, Control::closed_loop(1.0, 1.5, 4.0).unwrap());
        assert_eq!((v[18].sigma, v[19].sigma, v[0].sigma), (0.1, 0.2, 1.0));
        assert_eq!(v[19].control, Control::closed_loop(1.0, 2.0, 4.0).unwrap());
        assert_eq!(v[0].control.function_name(), Some("bando"));
        // The resolved TOML loads back to the same fleet.
        let again = parse(&s.resolved, "resolved.toml", &[]).unwrap();
        assert_eq!(again.fleet.as_ref(), Some(&f));
    }
}
