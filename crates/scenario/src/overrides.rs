//! The command-line overrides of a scenario file: `--unset table.key` removes a key of the
//! file, `--set table.key=value` sets one, and a change of kind drops the file's keys that only
//! the old kind takes (with one warning line naming them).

use std::collections::BTreeSet;

use toml::{Table, Value};

use crate::error::{ErrorKind, ScenarioError};
use crate::keys::{Key, Ty, full, key, the};
use crate::kinds::{self, KIND_TABLES, Variant, and_list};
use crate::render::shorten;
use crate::suggest::{distance, suggest, unknown_key_message};
use crate::validate::Scenario;

/// The overrides of a scenario file, as given on the command line (`--set`, `--unset`).
///
/// They apply in this order: the `--unset`s remove keys of the file (each must exist); the
/// `--set`s then apply in order; then, for every table whose kind changed (`model.potential`,
/// `control.kind`, `control.function`, `time.scheme`), the file's keys that the old kind takes
/// and the new one does not are dropped, with one warning line naming them. A key typed in a
/// `--set` is never dropped: if it does not belong to the new kind it stays an error.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Overrides {
    /// The `--set table.key=value`s, in order.
    pub sets: Vec<String>,
    /// The `--unset table.key`s: keys of the file to remove before validation.
    pub unsets: Vec<String>,
}

impl Overrides {
    /// Only `--set`s.
    pub fn sets(sets: &[String]) -> Self {
        Overrides { sets: sets.to_vec(), unsets: Vec::new() }
    }
}

/// A validated scenario with the warnings of its overrides (one line each, naming the file).
#[derive(Debug, Clone, PartialEq)]
pub struct Loaded {
    /// The scenario; its [`Scenario::resolved`] TOML lacks the dropped keys: it is what runs.
    pub scenario: Scenario,
    /// One line per warning, e.g. the keys a change of kind dropped.
    pub warnings: Vec<String>,
}

/// Applies the overrides to a scenario table: the `--unset`s, the `--set`s in order, then the
/// drop of the file's keys of the kinds that changed. Returns the keys typed in `--set`s and
/// the warning naming the dropped keys, if any.
pub(crate) fn apply(
    table: &mut Table,
    overrides: &Overrides,
) -> Result<(BTreeSet<String>, Option<String>), ScenarioError> {
    let file_kinds = kinds_of(table);
    for u in &overrides.unsets {
        unset(table, u)?;
    }
    let mut typed = BTreeSet::new();
    for set in &overrides.sets {
        typed.insert(apply_set(table, set)?);
    }
    let warning = drop_old_kinds(table, &file_kinds, &typed);
    Ok((typed, warning))
}

/// Applies one `--set table.key=value` (or `--set name=value`) to a scenario table.
///
/// The value is read as a TOML value (`0.7`, `"open-loop"`, `true`), and if that fails as a bare
/// string (`open-loop`); for the string keys (`name`, `control.kind`, `initial.kind`) the text is
/// always taken as the string when it is not a quoted TOML string. The key must be a key of the
/// format; its value is checked with the whole scenario.
pub fn apply_override(table: &mut Table, set: &str) -> Result<(), ScenarioError> {
    apply_set(table, set).map(|_| ())
}

/// [`apply_override`], returning the key set (`table.key` or `name`).
pub(crate) fn apply_set(table: &mut Table, set: &str) -> Result<String, ScenarioError> {
    let bad = |why: String| ScenarioError::bare(ErrorKind::BadSet, format!("--set `{set}`: {why}"));
    const FORM: &str = "expected --set table.key=value (or name=value)";
    let (path, text) = set.split_once('=').ok_or_else(|| bad(format!("no `=`; {FORM}")))?;
    let (path, text) = (path.trim(), text.trim());
    if path.is_empty() {
        return Err(bad(format!("the key is empty; {FORM}")));
    }
    if text.is_empty() {
        return Err(bad(format!("the value is empty; {FORM}")));
    }
    if let Some(typed) = crate::validate::fleet_set(table, path, text).map_err(bad)? {
        return Ok(typed);
    }
    let spec = match path.split_once('.') {
        None if path == "name" => the("", "name"),
        None => {
            let hint =
                suggest(None, path).map_or(String::new(), |s| format!(", did you mean {s}?"));
            return Err(bad(format!("`{path}` is not a table.key{hint}; {FORM}")));
        }
        Some((t, k)) if t.is_empty() || k.is_empty() => {
            return Err(bad(format!("empty table or key; {FORM}")));
        }
        Some((t, k)) => match key(t, k) {
            Some(s) => s,
            None => return Err(bad(unknown_key_message(t, k))),
        },
    };
    let value = match text.parse::<Value>() {
        Ok(Value::String(s)) => Value::String(s),
        Ok(_) | Err(_) if spec.ty() == Ty::Str => Value::String(text.to_string()),
        Ok(v) => v,
        Err(_) => Value::String(text.to_string()),
    };
    if spec.table.is_empty() {
        table.insert(spec.key.to_string(), value);
    } else {
        let entry =
            table.entry(spec.table.to_string()).or_insert_with(|| Value::Table(Table::new()));
        let Value::Table(inner) = entry else {
            let t = spec.table;
            return Err(bad(format!("`{t}` in the scenario is not a table [{t}]")));
        };
        inner.insert(spec.key.to_string(), value);
    }
    Ok(full(spec.table, spec.key))
}

/// The variant of each table with kinds (`None` where its selectors name none).
fn kinds_of(root: &Table) -> Vec<Option<&'static Variant>> {
    KIND_TABLES
        .iter()
        .map(|name| {
            root.get(*name).and_then(Value::as_table).and_then(|t| kinds::variant_of(name, t))
        })
        .collect()
}

/// Removes the file's keys of the kinds that changed from `before`, except the keys typed on
/// the command line; the warning naming them, if any were dropped.
fn drop_old_kinds(
    root: &mut Table,
    before: &[Option<&'static Variant>],
    typed: &BTreeSet<String>,
) -> Option<String> {
    let after = kinds_of(root);
    let mut parts = Vec::new();
    for ((name, old), new) in KIND_TABLES.iter().zip(before).zip(after) {
        let (Some(old), Some(new)) = (*old, new) else { continue };
        if std::ptr::eq(old, new) {
            continue;
        }
        let Some(t) = root.get_mut(*name).and_then(Value::as_table_mut) else { continue };
        let gone: Vec<String> = t
            .keys()
            .filter(|k| {
                kinds::is_kind_dependent(name, k)
                    && old.accepts(k)
                    && !new.takes(k)
                    && !typed.contains(&full(name, k))
            })
            .cloned()
            .collect();
        if gone.is_empty() {
            continue;
        }
        for k in &gone {
            t.remove(k);
        }
        // The first selector whose value differs names the change.
        let value = |v: &Variant, key: &str| {
            v.when
                .iter()
                .find(|(k, _)| *k == key)
                .map(|(_, x)| *x)
                .or_else(|| kinds::selector(name, key).and_then(Key::default))
        };
        let (sel, was, now) = new
            .when
            .iter()
            .map(|(k, now)| (*k, value(old, k), *now))
            .find(|(_, was, now)| *was != Some(*now))
            .unwrap_or((new.when[0].0, value(old, new.when[0].0), new.when[0].1));
        let names: Vec<String> = gone.iter().map(|k| full(name, k)).collect();
        let was = was.map_or(String::new(), |w| format!(" (was {w:?})"));
        parts.push(format!(
            "dropped the file's {}, which {name}.{sel} = {now:?} does not take{was}",
            and_list(&names)
        ));
    }
    (!parts.is_empty()).then(|| parts.join("; "))
}

/// Removes the key `table.key` (or `name`) of the file; it must exist.
fn unset(root: &mut Table, u: &str) -> Result<(), ScenarioError> {
    let bad =
        |why: String| ScenarioError::bare(ErrorKind::BadUnset, format!("--unset `{u}`: {why}"));
    let path = u.trim();
    if let Some(done) = crate::validate::fleet_unset(root, path) {
        return done.map_err(bad);
    }
    let (table, key) = match path.split_once('.') {
        None if path == "name" => ("", "name"),
        Some((t, k)) if !t.is_empty() && !k.is_empty() && !k.contains('.') => (t, k),
        _ => return Err(bad("expected --unset table.key (or name)".to_string())),
    };
    let removed = if table.is_empty() {
        root.remove(key)
    } else {
        root.get_mut(table).and_then(Value::as_table_mut).and_then(|t| t.remove(key))
    };
    if removed.is_some() {
        return Ok(());
    }
    // The closest key that the file has.
    let mut keys = Vec::new();
    for (t, v) in root.iter() {
        match v {
            Value::Table(inner) => keys.extend(inner.keys().map(|k| full(t, k))),
            _ => keys.push(t.clone()),
        }
    }
    let hint = keys
        .iter()
        .min_by_key(|k| distance(path, k))
        .map_or(String::new(), |k| format!(" (the closest key it has is `{k}`)"));
    Err(bad(format!("the file has no key `{}`{hint}", shorten(path))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse_with;

    const CLOSED: &str = include_str!("../../../scenarios/closed-loop.toml");
    const OPEN: &str = include_str!("../../../scenarios/open-loop.toml");
    const NONE: &str = include_str!("../../../scenarios/uncontrolled.toml");

    fn with(text: &str, sets: &[&str], unsets: &[&str]) -> Result<Loaded, ScenarioError> {
        let o = Overrides {
            sets: sets.iter().map(|s| s.to_string()).collect(),
            unsets: unsets.iter().map(|s| s.to_string()).collect(),
        };
        parse_with(text, "t.toml", &o)
    }

    fn ok(text: &str, sets: &[&str], unsets: &[&str]) -> Loaded {
        with(text, sets, unsets).unwrap_or_else(|e| panic!("{e}"))
    }

    fn fails(text: &str, sets: &[&str], unsets: &[&str]) -> String {
        let m = with(text, sets, unsets).expect_err("must be rejected").to_string();
        assert!(m.starts_with("t.toml: ") && !m.contains('\n'), "{m}");
        m
    }

    /// Keys of every kind, for the property test.
    const KEYS: [&str; 14] = [
        "control.kind",
        "control.function",
        "control.gamma",
        "control.time_gap",
        "control.vehicle_length",
        "control.speed",
        "control.max_speed",
        "control.critical_gap",
        "control.width",
        "model.potential",
        "model.barrier",
        "model.contact",
        "analysis.stationary_from",
        "time.scheme",
    ];
    const VALUES: [&str; 12] = [
        "none",
        "open-loop",
        "closed-loop",
        "linear",
        "bando",
        "saturated",
        "quadratic",
        "log-barrier",
        "euler-maruyama",
        "1",
        "2.5",
        "0",
    ];

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]

        /// Any sets and unsets of kind keys: never a panic; an error is one line; a loaded
        /// scenario holds every typed key, reloads from its resolved TOML, and warns on at most
        /// one line.
        #[test]
        fn overrides_never_panic_and_keep_the_typed_keys(
            file in proptest::sample::select(vec![CLOSED, OPEN, NONE]),
            sets in proptest::collection::vec((proptest::sample::select(KEYS.to_vec()), proptest::sample::select(VALUES.to_vec())), 0..6),
            unsets in proptest::collection::vec(proptest::sample::select(KEYS.to_vec()), 0..3),
        ) {
            let sets: Vec<String> = sets.iter().map(|(k, v)| format!("{k}={v}")).collect();
            let o = Overrides { sets: sets.clone(), unsets: unsets.iter().map(|s| s.to_string()).collect() };
            match parse_with(file, "p.toml", &o) {
                Err(e) => {
                    let m = e.to_string();
                    proptest::prop_assert!(!m.contains('\n'), "{}", m);
                }
                Ok(l) => {
                    proptest::prop_assert!(l.warnings.len() <= 1);
                    let resolved: Table = l.scenario.resolved.parse().unwrap();
                    for set in &sets {
                        let (t, k) = set.split_once('=').unwrap().0.split_once('.').unwrap();
                        let has = resolved.get(t).and_then(Value::as_table).is_some_and(|t| t.contains_key(k));
                        proptest::prop_assert!(has, "typed {} dropped: {}", set, l.scenario.resolved);
                    }
                    let again = crate::parse(&l.scenario.resolved, "r", &[]);
                    proptest::prop_assert_eq!(again.ok(), Some(l.scenario));
                }
            }
        }
    }

    #[test]
    fn a_switch_of_kind_drops_the_files_keys_of_the_old_kind() {
        let l = ok(CLOSED, &["control.kind=open-loop", "control.speed=2"], &[]);
        assert_eq!(l.scenario.model.control(), phcf_core::Control::open_loop(1.0, 2.0).unwrap());
        assert_eq!(
            l.warnings,
            ["t.toml: dropped the file's control.time_gap and control.vehicle_length, which \
              control.kind = \"open-loop\" does not take (was \"closed-loop\")"]
        );
        assert!(!l.scenario.resolved.contains("time_gap"), "{}", l.scenario.resolved);
        // The linear function to Bando's: the file's T and ℓ go, γ stays.
        let sets = ["control.function=bando", "control.max_speed=2", "control.critical_gap=7"];
        let l = ok(CLOSED, &sets, &[]);
        assert_eq!(l.scenario.model.gamma(), 1.0);
        assert_eq!(l.warnings.len(), 1);
        assert!(
            l.warnings[0]
                .contains("which control.function = \"bando\" does not take (was \"linear\")")
        );
        // To "none" the file's γ goes too; to the open loop from "none" nothing is dropped.
        let l = ok(CLOSED, &["control.kind=none"], &[]);
        assert_eq!(l.scenario.model.control(), phcf_core::Control::None);
        assert!(
            l.warnings[0].contains("control.gamma, control.time_gap and control.vehicle_length")
        );
        let l = ok(NONE, &["control.kind=open-loop", "control.gamma=0.1", "control.speed=1"], &[]);
        assert!(l.warnings.is_empty());
        // Two tables in one line.
        let sets = [
            "model.potential=quadratic",
            "control.kind=closed-loop",
            "control.time_gap=1",
            "control.vehicle_length=5",
        ];
        let text = OPEN.replace(
            "sigma = 1.0",
            "sigma = 1.0\npotential = \"log-barrier\"\nbarrier = 1\ncontact = 2",
        );
        let l = ok(&text, &sets, &[]);
        assert_eq!(l.warnings.len(), 1);
        assert!(
            l.warnings[0].contains("model.barrier and model.contact")
                && l.warnings[0].contains("; dropped the file's control.speed"),
            "{:?}",
            l.warnings
        );
        // No switch, nothing dropped: the file's wrong key is still an error.
        fails(CLOSED, &["control.kind=closed-loop", "control.speed=2"], &[]);
    }

    #[test]
    fn typed_keys_are_never_dropped() {
        let m = fails(
            CLOSED,
            &["control.kind=open-loop", "control.speed=2", "control.time_gap=1"],
            &[],
        );
        assert!(
            m.contains("control.time_gap = 1: must be absent for control.kind = \"open-loop\""),
            "{m}"
        );
        // Typed before the switch, too.
        let m = fails(
            CLOSED,
            &["control.time_gap=2", "control.kind=open-loop", "control.speed=2"],
            &[],
        );
        assert!(m.contains("control.time_gap = 2"), "{m}");
    }

    #[test]
    fn unset_removes_a_key_of_the_file() {
        let l = ok(
            CLOSED,
            &["control.kind=open-loop", "control.speed=2"],
            &["control.time_gap", "control.vehicle_length"],
        );
        assert!(l.warnings.is_empty(), "{:?}", l.warnings);
        let m = fails(CLOSED, &[], &["control.time_gap"]);
        assert_eq!(
            m,
            "t.toml: missing key `control.time_gap` (a number > 0, closed-loop linear or saturated only)"
        );
        let s = ok(CLOSED, &[], &["analysis.stationary_from"]).scenario;
        assert_eq!(s.stationary_from, 100.0);
        let m = fails(OPEN, &[], &["control.sped"]);
        assert_eq!(
            m,
            "t.toml: --unset `control.sped`: the file has no key `control.sped` (the closest key it has is `control.speed`)"
        );
        let m = fails(CLOSED, &[], &["control.speed"]);
        assert!(m.contains("no key `control.speed`"), "{m}");
        let m = fails(CLOSED, &[], &["control.time_gap", "control.time_gap"]);
        assert!(m.contains("--unset `control.time_gap`: the file has no key"), "{m}");
        for bad in ["control", "", ".x", "control.", "a.b.c"] {
            let m = fails(CLOSED, &[], &[bad]);
            assert!(m.contains("expected --unset table.key"), "{m}");
        }
        // An unset acts on the file, before the sets.
        let s = ok(CLOSED, &["control.time_gap=2"], &["control.time_gap"]).scenario;
        assert_eq!(s.model.control(), phcf_core::Control::closed_loop(1.0, 2.0, 5.0).unwrap());
        // Unsetting a selector is a change of kind back to its default.
        let text = CLOSED.replace(
            "vehicle_length = 5.0",
            "vehicle_length = 5.0\nmax_speed = 3\nfunction = \"saturated\"",
        );
        let l = ok(&text, &[], &["control.function"]);
        assert_eq!(l.warnings.len(), 1);
        assert!(l.warnings[0].contains("control.max_speed"), "{:?}", l.warnings);
    }
}
