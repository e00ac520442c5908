//! Values as the messages show them: TOML-like text on one line, shortened; times without the
//! noise of k·δt in binary.

use toml::Value;

/// Shortens a key or value shown in a message to at most 60 characters.
pub(crate) fn shorten(s: &str) -> String {
    if s.chars().count() <= 60 {
        s.to_string()
    } else {
        let head: String = s.chars().take(57).collect();
        format!("{head}...")
    }
}

/// A value as TOML-like text on one line, shortened.
pub(crate) fn show(v: &Value) -> String {
    fn render(v: &Value, out: &mut String) {
        if out.len() > 80 {
            return;
        }
        match v {
            Value::String(s) => out.push_str(&format!("{s:?}")),
            Value::Integer(i) => out.push_str(&i.to_string()),
            Value::Float(x) => out.push_str(&fmt_float(*x)),
            Value::Boolean(b) => out.push_str(&b.to_string()),
            Value::Datetime(d) => out.push_str(&d.to_string()),
            Value::Array(items) => {
                out.push('[');
                for (i, item) in items.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    render(item, out);
                }
                out.push(']');
            }
            Value::Table(t) => {
                out.push('{');
                for (i, (k, item)) in t.iter().enumerate() {
                    out.push_str(if i > 0 { ", " } else { " " });
                    out.push_str(&format!("{k} = "));
                    render(item, out);
                }
                out.push_str(" }");
            }
        }
    }
    let mut out = String::new();
    render(v, &mut out);
    shorten(&out)
}

/// A float as TOML writes it: `141.0`, `0.001`, `inf`, `nan`.
pub(crate) fn fmt_float(x: f64) -> String {
    if x.is_nan() { "nan".to_string() } else { format!("{x:?}") }
}

/// A time for a message, without the noise of k·δt in binary (12 significant decimals).
pub(crate) fn fmt_time(x: f64) -> String {
    let s = format!("{x:.12}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "0" || s == "-0" { format!("{x}") } else { s.to_string() }
}
