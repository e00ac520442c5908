//! Typo suggestions: the closest key, table or name to one that is not of the format, by the
//! optimal-string-alignment distance of `strsim` (Levenshtein with adjacent transpositions),
//! within 1 + a third of the length.

use crate::keys::{KEYS, TABLES, full, keys_of};
use crate::render::shorten;

/// The optimal-string-alignment distance, in characters.
pub(crate) fn distance(a: &str, b: &str) -> usize {
    strsim::osa_distance(a, b)
}

/// The largest distance at which `typed` is taken as a typo: 1 + a third of its length.
pub(crate) fn typo_limit(typed: &str) -> usize {
    1 + typed.chars().count() / 3
}

/// The closest valid key (or table) to `leaf` in `table` (`None`: the top level), shown as
/// `` `model.alpha` `` or `[road]`, if it is close enough to be a typo.
pub(crate) fn suggest(table: Option<&str>, leaf: &str) -> Option<String> {
    if leaf.chars().count() > 64 {
        return None;
    }
    let here = table.unwrap_or("");
    let mut best: Option<(usize, String)> = None;
    let mut consider = |score: usize, shown: String| {
        if best.as_ref().is_none_or(|(s, _)| score < *s) {
            best = Some((score, shown));
        }
    };
    for k in &KEYS {
        let moved = usize::from(k.table != here);
        consider(distance(leaf, k.key) + moved, format!("`{}`", k.full()));
    }
    if table.is_none() {
        for (t, _) in TABLES {
            consider(distance(leaf, t), format!("[{t}]"));
        }
    }
    let limit = typo_limit(leaf);
    best.filter(|(score, _)| *score <= limit).map(|(_, shown)| shown)
}

pub(crate) fn unknown_key_message(table: &str, key: &str) -> String {
    let name = shorten(&full(table, key));
    match suggest(Some(table), key) {
        Some(s) => format!("unknown key `{name}` (did you mean {s}?)"),
        None if TABLES.iter().any(|(t, _)| *t == table) => {
            format!("unknown key `{name}` ([{table}] takes {})", keys_of(table))
        }
        None => format!("unknown key `{name}`"),
    }
}

/// The key of `keys` closest to `key`, if it is close enough to be meant: one that contains it
/// or is contained in it (`speed` and `max_speed`), else the nearest within [`typo_limit`].
pub(crate) fn closest<'k>(key: &str, keys: &[&'k str]) -> Option<&'k str> {
    let limit = typo_limit(key);
    keys.iter()
        .map(|k| (!(k.contains(key) || key.contains(*k)), distance(key, k), *k))
        .filter(|&(apart, d, _)| !apart || d <= limit)
        .min()
        .map(|(_, _, k)| k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_distance_counts_characters_and_transpositions() {
        assert_eq!(distance("alpah", "alpha"), 1);
        assert_eq!(distance("ca", "abc"), 3, "each substring is edited once");
        assert_eq!(distance("vélo", "velo"), 1);
        assert_eq!(distance("", "road"), 4);
        assert_eq!(distance("roads", "road"), 1);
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
        assert_eq!(suggest(None, "nmae").as_deref(), Some("`name`"));
        assert_eq!(suggest(None, "roads").as_deref(), Some("[road]"));
        assert_eq!(suggest(Some("road"), "gamma").as_deref(), Some("`control.gamma`"));
    }
}
