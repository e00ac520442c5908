//! Kinds: the tables whose keys depend on the value of a selector key (`model.potential`,
//! `control.kind`, `control.function`, `time.scheme`). The kinds are listed here; which keys
//! each takes comes from the key table (`crate::keys`, a row's `takes`). Validation refuses
//! the keys of another kind with them, and a `--set` that switches a kind drops the file's keys
//! of the old kind with them (`crate::overrides`).

use toml::{Table, Value};

use crate::error::{ErrorKind, ScenarioError};
use crate::keys::{KEYS, Key, Takes, full};
use crate::render::show;
use crate::suggest::{closest, distance, typo_limit};

/// One kind of a table: the selector values that choose it. The keys it takes are the rows of
/// the key table whose `takes` names it; a key whose row takes every kind (`model.alpha`,
/// `time.dt`) is common to every kind.
pub(crate) struct Variant {
    pub(crate) table: &'static str,
    pub(crate) when: &'static [(&'static str, &'static str)],
}

const fn variant(table: &'static str, when: &'static [(&'static str, &'static str)]) -> Variant {
    Variant { table, when }
}

/// Every kind of every table with kinds.
pub(crate) const VARIANTS: [Variant; 12] = [
    variant("model", &[("potential", "quadratic")]),
    variant("model", &[("potential", "log-barrier")]),
    variant("control", &[("kind", "none")]),
    variant("control", &[("kind", "open-loop")]),
    variant("control", &[("kind", "closed-loop"), ("function", "linear")]),
    variant("control", &[("kind", "closed-loop"), ("function", "bando")]),
    variant("control", &[("kind", "closed-loop"), ("function", "saturated")]),
    variant("control", &[("kind", "closed-loop"), ("function", "tanh")]),
    variant("control", &[("kind", "closed-loop"), ("function", "cosine")]),
    variant("time", &[("scheme", "euler-maruyama")]),
    variant("time", &[("scheme", "exact")]),
    variant("time", &[("scheme", "baoab")]),
];

/// Whether the key chooses a kind of its table (some variant's `when` names it).
fn is_selector(k: &Key) -> bool {
    VARIANTS.iter().any(|v| v.table == k.table && v.when.iter().any(|(s, _)| *s == k.key))
}

/// The selectors of a table, in the order of the format, which is the order they are read (a
/// later one may apply only under an earlier one: `control.function` only under
/// `control.kind = "closed-loop"`).
pub(crate) fn selectors(table: &str) -> impl Iterator<Item = &'static Key> + '_ {
    KEYS.iter().filter(move |k| k.table == table && is_selector(k))
}

/// The selector `table.key`, if it is one.
pub(crate) fn selector(table: &str, key: &str) -> Option<&'static Key> {
    selectors(table).find(|k| k.key == key)
}

/// The tables that have kinds.
pub(crate) const KIND_TABLES: [&str; 3] = ["model", "control", "time"];

impl Variant {
    /// Its label, the selector values joined by spaces: `closed-loop bando`.
    fn label(&self) -> String {
        let values: Vec<&str> = self.when.iter().map(|(_, v)| *v).collect();
        values.join(" ")
    }

    /// Whether a label of the key table (`closed-loop`, `closed-loop bando`) names it.
    fn is(&self, label: &str) -> bool {
        let mine = self.label();
        mine == label || mine.strip_prefix(label).is_some_and(|rest| rest.starts_with(' '))
    }

    /// The kind-dependent keys it takes (not its selectors), in the order of the format.
    pub(crate) fn keys(&self) -> Vec<&'static str> {
        let takes = |k: &Key| match k.takes {
            Takes::Every => false,
            Takes::Only(labels) => labels.iter().any(|l| self.is(l)),
            Takes::ZeroFor(label) => !self.is(label),
        };
        KEYS.iter()
            .filter(|k| k.table == self.table && !is_selector(k) && takes(k))
            .map(|k| k.key)
            .collect()
    }

    /// Keys accepted with a fixed value but not taken (`control.gamma = 0` for kind "none",
    /// checked by the control's own validation); a kind switch drops them like the others.
    pub(crate) fn tolerated(&self) -> Vec<&'static str> {
        let zero = |k: &Key| matches!(k.takes, Takes::ZeroFor(label) if self.is(label));
        KEYS.iter().filter(|k| k.table == self.table && zero(k)).map(|k| k.key).collect()
    }

    /// Whether the variant takes `key` (a selector of its `when` or one of its keys).
    pub(crate) fn takes(&self, key: &str) -> bool {
        self.keys().contains(&key) || self.when.iter().any(|(k, _)| *k == key)
    }

    /// Whether the variant accepts `key` (takes or tolerates it).
    pub(crate) fn accepts(&self, key: &str) -> bool {
        self.takes(key) || self.tolerated().contains(&key)
    }
}

/// Whether `key` of `table` depends on the kind (a selector, or a key not every kind takes).
pub(crate) fn is_kind_dependent(table: &str, key: &str) -> bool {
    crate::keys::key(table, key).is_some_and(|k| is_selector(k) || !matches!(k.takes, Takes::Every))
}

/// The value of a selector in a table (its default when absent); `None` if it is absent
/// without a default or not a string.
fn selector_value<'t>(t: &'t Table, s: &Key) -> Option<&'t str> {
    match t.get(s.key) {
        None => s.default(),
        Some(Value::String(v)) => Some(v.as_str()),
        Some(_) => None,
    }
}

/// The variant of table `name` with contents `t`, if its selectors name one (no error: used
/// to see which keys a kind switch drops).
pub(crate) fn variant_of(name: &str, t: &Table) -> Option<&'static Variant> {
    VARIANTS.iter().find(|v| {
        v.table == name
            && v.when.iter().all(|(k, want)| {
                selector(name, k).and_then(|s| selector_value(t, s)) == Some(*want)
            })
    })
}

/// Checks the selectors of table `name` (a string among their names) and that every
/// kind-dependent key of the table belongs to the chosen kind. Returns the chosen variant, or
/// `None` when a required selector is missing (the caller reports it) or the table is absent.
pub(crate) fn check_kind(
    root: &Table,
    name: &str,
) -> Result<Option<&'static Variant>, ScenarioError> {
    let Some(t) = root.get(name).and_then(Value::as_table) else { return Ok(None) };
    let mut candidates: Vec<&'static Variant> =
        VARIANTS.iter().filter(|v| v.table == name).collect();
    for s in selectors(name) {
        if !candidates.iter().any(|v| v.when.iter().any(|(k, _)| *k == s.key)) {
            continue; // not a selector under the kinds chosen so far: checked as a key below
        }
        let value = match t.get(s.key) {
            None => match s.default() {
                Some(d) => d,
                None => return Ok(None),
            },
            Some(Value::String(v)) => v.as_str(),
            Some(v) => {
                return Err(ScenarioError::wrong_type(&s.full(), v, &s.what()));
            }
        };
        if !s.names().contains(&value) {
            return Err(one_of(&s.full(), value, &s.names()));
        }
        candidates.retain(|v| v.when.iter().all(|(k, w)| *k != s.key || *w == value));
    }
    let [chosen] = candidates[..] else {
        unreachable!("the selectors of [{name}] choose exactly one variant")
    };
    for (key, value) in t {
        if is_kind_dependent(name, key) && !chosen.accepts(key) {
            return Err(not_of_kind(chosen, key, value));
        }
    }
    Ok(Some(chosen))
}

/// `<table.key> = "<value>": must be one of "a", "b" (did you mean "a"?)`.
pub(crate) fn one_of(param: &str, value: &str, names: &[&str]) -> ScenarioError {
    let shown = show(&Value::String(value.to_string()));
    let quoted: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
    let mut allowed = format!("one of {}", quoted.join(", "));
    let limit = typo_limit(value);
    let close = names.iter().min_by_key(|k| distance(value, k));
    if let Some(k) = close.filter(|k| value.len() <= 64 && distance(value, k) <= limit) {
        allowed.push_str(&format!(" (did you mean {k:?}?)"));
    }
    ScenarioError::range(ErrorKind::OutOfRange, param, shown, allowed)
}

/// "a", "a and b", "a, b and c".
pub(crate) fn and_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

/// The error for a key of another kind: names the selector that excludes it, the keys the
/// chosen kind takes (and the closest of them, if one is close), and the kinds the key is for.
fn not_of_kind(chosen: &Variant, key: &str, value: &Value) -> ScenarioError {
    let table = chosen.table;
    // The variants under the selector values `prefix` that take the key.
    let under = |prefix: &[(&'static str, &'static str)]| -> Vec<&'static Variant> {
        let fits = |v: &&Variant| {
            v.table == table && prefix.iter().all(|w| v.when.contains(w)) && v.takes(key)
        };
        VARIANTS.iter().filter(fits).collect()
    };
    // The first selector after which no variant left takes the key.
    let culprit = (0..chosen.when.len())
        .find(|&i| under(&chosen.when[..=i]).is_empty())
        .unwrap_or(chosen.when.len() - 1);
    let (sel, val) = chosen.when[culprit];
    let mut owners: Vec<String> = Vec::new();
    for v in under(&chosen.when[..culprit]) {
        if let Some((_, name)) = v.when.iter().find(|(k, _)| *k == sel) {
            let name = format!("{name:?}");
            if !owners.contains(&name) {
                owners.push(name);
            }
        }
    }
    let keys: Vec<String> = chosen.keys().iter().map(|k| k.to_string()).collect();
    let tolerated = chosen.tolerated();
    let takes = match (keys.is_empty(), tolerated.is_empty()) {
        (false, _) => and_list(&keys),
        (true, true) => "no key of its own".to_string(),
        (true, false) => {
            let zero: Vec<String> = tolerated.iter().map(|k| format!("{k} = 0")).collect();
            format!("no other key, or {}", and_list(&zero))
        }
    };
    let mut why = format!("it takes {takes}");
    if let Some(c) = closest(key, &chosen.keys()) {
        why.push_str(&format!("; did you mean `{}`?", full(table, c)));
    } else if !owners.is_empty() {
        why.push_str(&format!("; {key} is for {}", and_list(&owners).replace(" and ", " or ")));
    }
    let allowed = format!("absent for {table}.{sel} = {val:?} ({why})");
    ScenarioError::range(ErrorKind::Conflict, &full(table, key), show(value), allowed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use phcf_core::Integrator;

    #[test]
    fn the_scheme_names_are_the_integrators() {
        let names: Vec<&str> = Integrator::ALL.iter().map(|i| i.name()).collect();
        let s = selector("time", "scheme").unwrap();
        assert_eq!(s.names(), names);
        assert_eq!(Some(Integrator::default().name()), s.default());
    }

    #[test]
    fn the_variants_take_allowed_values_and_differ() {
        for table in KIND_TABLES {
            // Every variant's selector values are allowed names, and no two variants agree.
            for (i, v) in VARIANTS.iter().enumerate().filter(|(_, v)| v.table == table) {
                for (k, val) in v.when {
                    let s = selector(table, k).expect("a selector");
                    assert!(s.names().contains(val), "{table}.{k} = {val}");
                }
                for w in VARIANTS.iter().skip(i + 1).filter(|w| w.table == table) {
                    assert_ne!(v.when, w.when);
                }
            }
        }
        assert_eq!(VARIANTS.iter().filter(|v| v.table == "control").count(), 7);
        let names: Vec<String> =
            KIND_TABLES.iter().flat_map(|t| selectors(t).map(Key::full)).collect();
        assert_eq!(names, ["model.potential", "control.kind", "control.function", "time.scheme"]);
    }

    #[test]
    fn the_kinds_take_the_keys_of_their_rows() {
        let keys: Vec<(String, Vec<&str>, Vec<&str>)> =
            VARIANTS.iter().map(|v| (v.label(), v.keys(), v.tolerated())).collect();
        let want: [(&str, &[&str], &[&str]); 12] = [
            ("quadratic", &[], &[]),
            ("log-barrier", &["barrier", "contact"], &[]),
            ("none", &[], &["gamma"]),
            ("open-loop", &["gamma", "speed"], &[]),
            ("closed-loop linear", &["gamma", "time_gap", "vehicle_length"], &[]),
            ("closed-loop bando", &["gamma", "max_speed", "critical_gap", "width"], &[]),
            ("closed-loop saturated", &["gamma", "time_gap", "vehicle_length", "max_speed"], &[]),
            ("closed-loop tanh", &["gamma", "v1", "v2", "c1", "c2", "l_c"], &[]),
            ("closed-loop cosine", &["gamma", "max_speed", "h_st", "h_go"], &[]),
            ("euler-maruyama", &[], &[]),
            ("exact", &[], &[]),
            ("baoab", &[], &[]),
        ];
        for ((label, keys, tolerated), (l, k, t)) in keys.iter().zip(want) {
            assert_eq!((label.as_str(), &keys[..], &tolerated[..]), (l, k, t));
        }
        // Every label of the key table names a kind of its table.
        for k in &KEYS {
            let labels = match k.takes {
                Takes::Every => continue,
                Takes::Only(labels) => labels,
                Takes::ZeroFor(label) => &[label][..],
            };
            for l in labels {
                assert!(VARIANTS.iter().any(|v| v.table == k.table && v.is(l)), "{l}");
            }
        }
        assert!(is_kind_dependent("control", "kind") && is_kind_dependent("control", "gamma"));
        assert!(!is_kind_dependent("model", "alpha") && !is_kind_dependent("time", "dt"));
    }

    #[test]
    fn and_lists() {
        assert_eq!(and_list(&["a".into(), "b".into(), "c".into()]), "a, b and c");
    }
}
