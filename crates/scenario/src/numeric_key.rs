//! Which keys of the format take a number: the keys `phcf sweep --grid` can sweep.

use crate::apply_override;
use toml::{Table, Value};

/// Whether `key` (`table.key`, or `name`) is a key of the scenario format whose value is a number
/// (an integer or a real): Ok(true) for a number, Ok(false) for a string key (`name`,
/// `control.kind`, …), and Err(why) for a key `--set` refuses (unknown, with its suggestion),
/// `why` being the reason `--set key=…` gives, without its ``--set `key=…`: `` prefix.
pub fn is_numeric_key(key: &str) -> Result<bool, String> {
    let set = format!("{key}=1");
    let mut table = Table::new();
    if let Err(e) = apply_override(&mut table, &set) {
        let m = e.message();
        return Err(m.strip_prefix(&format!("--set `{set}`: ")).unwrap_or(m).to_string());
    }
    // `--set` stores the text of a string key as a string, and `1` of any other key as a number.
    let value = match key.split_once('.') {
        // `fleet.<class>.<key>`: the class the `--set` made.
        Some(("fleet", rest)) => {
            let (_, k) = rest.split_once('.').unwrap_or(("", rest));
            let classes = table.get("fleet").and_then(Value::as_array);
            classes.and_then(|c| c.first()).and_then(|c| c.get(k))
        }
        Some((t, k)) => table.get(t).and_then(|t| t.get(k)),
        None => table.get(key),
    };
    Ok(matches!(value, Some(Value::Integer(_) | Value::Float(_))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_strings_and_unknown_keys() {
        for key in ["control.gamma", "road.vehicles", "model.sigma", "time.dt"] {
            assert_eq!(is_numeric_key(key), Ok(true), "{key}");
        }
        for key in ["name", "control.kind", "model.potential", "time.scheme"] {
            assert_eq!(is_numeric_key(key), Ok(false), "{key}");
        }
        let why = is_numeric_key("control.gama").unwrap_err();
        assert!(why.contains("control.gamma") && !why.starts_with("--set"), "{why}");
        assert!(is_numeric_key("gamma").unwrap_err().contains("is not a table.key"));
    }
}
