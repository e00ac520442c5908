//! Kinds: the tables whose keys depend on the value of a selector key (`model.potential`,
//! `control.kind`, `control.function`, `time.scheme`). One table of variants says which keys
//! each kind takes; validation refuses the keys of another kind with it, and a `--set` that
//! switches a kind drops the file's keys of the old kind with it (`crate::overrides`).

use toml::{Table, Value};

use super::{ErrorKind, ScenarioError, distance, full, show, what};

/// A key whose value chooses a kind: its table, name, default (`None`: required) and values.
pub(crate) struct Selector {
    pub(crate) table: &'static str,
    pub(crate) key: &'static str,
    pub(crate) default: Option<&'static str>,
    pub(crate) names: &'static [&'static str],
}

/// The selectors, in the order they are read (a later one may apply only under an earlier
/// one: `control.function` only under `control.kind = "closed-loop"`).
pub(crate) const SELECTORS: [Selector; 4] = [
    Selector {
        table: "model",
        key: "potential",
        default: Some("quadratic"),
        names: &["quadratic", "log-barrier"],
    },
    Selector {
        table: "control",
        key: "kind",
        default: None,
        names: &["none", "open-loop", "closed-loop"],
    },
    Selector {
        table: "control",
        key: "function",
        default: Some("linear"),
        names: &["linear", "bando", "saturated"],
    },
    // The names of phcf_core::Integrator::ALL (a test checks that they agree).
    Selector {
        table: "time",
        key: "scheme",
        default: Some("euler-maruyama"),
        names: &["euler-maruyama", "exact", "baoab"],
    },
];

/// One kind of a table: the selector values that choose it and the kind-dependent keys it
/// takes. A key of the table that no variant mentions (`model.alpha`, `time.dt`) is common to
/// every kind.
pub(crate) struct Variant {
    pub(crate) table: &'static str,
    pub(crate) when: &'static [(&'static str, &'static str)],
    pub(crate) keys: &'static [&'static str],
    /// Keys accepted with a fixed value but not taken (`control.gamma = 0` for kind "none",
    /// checked by the control's own validation); a kind switch drops them like the others.
    pub(crate) tolerated: &'static [&'static str],
}

const fn variant(
    table: &'static str,
    when: &'static [(&'static str, &'static str)],
    keys: &'static [&'static str],
) -> Variant {
    Variant { table, when, keys, tolerated: &[] }
}

/// Every kind of every table with kinds.
pub(crate) const VARIANTS: [Variant; 10] = [
    variant("model", &[("potential", "quadratic")], &[]),
    variant("model", &[("potential", "log-barrier")], &["barrier", "contact"]),
    Variant { table: "control", when: &[("kind", "none")], keys: &[], tolerated: &["gamma"] },
    variant("control", &[("kind", "open-loop")], &["gamma", "speed"]),
    variant(
        "control",
        &[("kind", "closed-loop"), ("function", "linear")],
        &["gamma", "time_gap", "vehicle_length"],
    ),
    variant(
        "control",
        &[("kind", "closed-loop"), ("function", "bando")],
        &["gamma", "max_speed", "critical_gap", "width"],
    ),
    variant(
        "control",
        &[("kind", "closed-loop"), ("function", "saturated")],
        &["gamma", "time_gap", "vehicle_length", "max_speed"],
    ),
    variant("time", &[("scheme", "euler-maruyama")], &[]),
    variant("time", &[("scheme", "exact")], &[]),
    variant("time", &[("scheme", "baoab")], &[]),
];

/// The tables that have kinds.
pub(crate) const KIND_TABLES: [&str; 3] = ["model", "control", "time"];

impl Variant {
    /// Whether the variant takes `key` (a selector of its `when` or one of its keys).
    pub(crate) fn takes(&self, key: &str) -> bool {
        self.keys.contains(&key) || self.when.iter().any(|(k, _)| *k == key)
    }

    /// Whether the variant accepts `key` (takes or tolerates it).
    pub(crate) fn accepts(&self, key: &str) -> bool {
        self.takes(key) || self.tolerated.contains(&key)
    }
}

/// Whether `key` of `table` depends on the kind (some variant mentions it).
pub(crate) fn is_kind_dependent(table: &str, key: &str) -> bool {
    VARIANTS.iter().any(|v| v.table == table && (v.takes(key) || v.tolerated.contains(&key)))
}

/// The value of a selector in a table (its default when absent); `None` if it is absent
/// without a default or not a string.
fn selector_value<'t>(t: &'t Table, s: &Selector) -> Option<&'t str> {
    match t.get(s.key) {
        None => s.default,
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
                let s = SELECTORS.iter().find(|s| s.table == name && s.key == *k);
                s.and_then(|s| selector_value(t, s)) == Some(*want)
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
    for s in SELECTORS.iter().filter(|s| s.table == name) {
        if !candidates.iter().any(|v| v.when.iter().any(|(k, _)| *k == s.key)) {
            continue; // not a selector under the kinds chosen so far: checked as a key below
        }
        let value = match t.get(s.key) {
            None => match s.default {
                Some(d) => d,
                None => return Ok(None),
            },
            Some(Value::String(v)) => v.as_str(),
            Some(v) => {
                return Err(ScenarioError::wrong_type(&full(name, s.key), v, what(name, s.key)));
            }
        };
        if !s.names.contains(&value) {
            return Err(one_of(&full(name, s.key), value, s.names));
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
    let limit = 1 + value.chars().count() / 3;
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
    let keys: Vec<String> = chosen.keys.iter().map(|k| k.to_string()).collect();
    let takes = match (keys.is_empty(), chosen.tolerated.is_empty()) {
        (false, _) => and_list(&keys),
        (true, true) => "no key of its own".to_string(),
        (true, false) => {
            let zero: Vec<String> = chosen.tolerated.iter().map(|k| format!("{k} = 0")).collect();
            format!("no other key, or {}", and_list(&zero))
        }
    };
    let mut why = format!("it takes {takes}");
    if let Some(c) = closest(key, chosen.keys) {
        why.push_str(&format!("; did you mean `{}`?", full(table, c)));
    } else if !owners.is_empty() {
        why.push_str(&format!("; {key} is for {}", and_list(&owners).replace(" and ", " or ")));
    }
    let allowed = format!("absent for {table}.{sel} = {val:?} ({why})");
    ScenarioError::range(ErrorKind::Conflict, &full(table, key), show(value), allowed)
}

/// The key of `keys` closest to `key`, if it is close enough to be meant: one that contains it
/// or is contained in it (`speed` and `max_speed`), else the nearest within the typo distance
/// of [`super::suggest`] (1 + a third of the length).
pub(crate) fn closest<'k>(key: &str, keys: &[&'k str]) -> Option<&'k str> {
    let limit = 1 + key.chars().count() / 3;
    keys.iter()
        .map(|k| (!(k.contains(key) || key.contains(*k)), distance(key, k), *k))
        .filter(|&(apart, d, _)| !apart || d <= limit)
        .min()
        .map(|(_, _, k)| k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use phcf_core::Integrator;

    #[test]
    fn the_scheme_names_are_the_integrators() {
        let names: Vec<&str> = Integrator::ALL.iter().map(|i| i.name()).collect();
        let s = SELECTORS.iter().find(|s| s.key == "scheme").unwrap();
        assert_eq!(s.names, &names[..]);
        assert_eq!(Some(Integrator::default().name()), s.default);
    }

    #[test]
    fn the_variants_take_allowed_values_and_differ() {
        for table in KIND_TABLES {
            let sels: Vec<&Selector> = SELECTORS.iter().filter(|s| s.table == table).collect();
            // Every variant's selector values are allowed names, and no two variants agree.
            for (i, v) in VARIANTS.iter().enumerate().filter(|(_, v)| v.table == table) {
                for (k, val) in v.when {
                    let s = sels.iter().find(|s| s.key == *k).expect("a selector");
                    assert!(s.names.contains(val), "{table}.{k} = {val}");
                }
                for w in VARIANTS.iter().skip(i + 1).filter(|w| w.table == table) {
                    assert_ne!(v.when, w.when);
                }
            }
        }
        assert_eq!(VARIANTS.iter().filter(|v| v.table == "control").count(), 5);
    }

    #[test]
    fn the_closest_key() {
        assert_eq!(closest("speed", &["gamma", "time_gap", "max_speed"]), Some("max_speed"));
        assert_eq!(closest("max_speed", &["gamma", "speed"]), Some("speed"));
        assert_eq!(
            closest("critical_gp", &["gamma", "critical_gap", "width"]),
            Some("critical_gap")
        );
        assert_eq!(closest("time_gap", &["gamma", "max_speed", "critical_gap", "width"]), None);
        assert_eq!(and_list(&["a".into(), "b".into(), "c".into()]), "a, b and c");
    }
}
