//! The key table: one row per key of the format ([`KEYS`]) with its type and range, what its
//! absence means, which kinds take it and what it means. The messages' "must be …" texts,
//! the keys' types when a `--set` is read, the typo suggestions, the kinds' keys
//! (`crate::kinds`) and the README's key table ([`keys_markdown`]) all come from it.
//!
//! The ranges that a core constructor checks ([`phcf_core::Model::new`], …) are written here
//! as the core writes them, and a test sets every such key out of its range to check that the
//! core's message says the same; the rules between keys (`model.contact` < L/N,
//! `analysis.stationary_from` < `time.horizon`, the kinds) are named functions of
//! `crate::validate`.

/// The tables, in the order of the format, and whether each is required.
pub(crate) const TABLES: [(&str, bool); 7] = [
    ("road", true),
    ("model", true),
    ("control", true),
    ("initial", false),
    ("time", true),
    ("ensemble", true),
    ("analysis", false),
];

/// The TOML type of a key's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Ty {
    /// A float or an integer.
    Real,
    /// An integer.
    Int,
    /// A string.
    Str,
}

/// The lower end of a real key's range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Lo {
    /// None: any finite number.
    Any,
    /// Greater than the number.
    Above(f64),
    /// At least the number.
    AtLeast(f64),
}

/// One allowed value of a string key.
#[derive(Debug)]
pub(crate) struct Name {
    /// The value.
    pub(crate) name: &'static str,
    /// What the messages say of it beside "the default" (`"the paper's scheme"`), or empty.
    pub(crate) note: &'static str,
    /// What it means, for the README (`U = (αx)²/2`).
    pub(crate) meaning: &'static str,
}

const fn name(name: &'static str, meaning: &'static str) -> Name {
    Name { name, note: "", meaning }
}

/// What a key accepts.
#[derive(Debug)]
pub(crate) enum Domain {
    /// The name of the run: 1 to 255 of A-Z a-z 0-9 . _ -, not starting with `.`.
    RunName,
    /// An integer from `min`, up to `max` when bounded (the bound's text: `N - 1`).
    Int { min: i64, max: Option<&'static str> },
    /// A finite real from `lo`, below `below` when bounded by other keys (its text: `L/N`).
    Real { lo: Lo, below: Option<&'static str> },
    /// A time in whole steps of `time.dt`, with its rule (checked by [`phcf_core::TimeGrid::new`]).
    Steps(&'static str),
    /// One of these strings (a kind's selector, or `initial.kind`).
    Names(&'static [Name]),
}

/// What an absent key means.
#[derive(Debug)]
pub(crate) enum Absent {
    /// The key is required (in its table, or in its kind).
    Required,
    /// The value, as TOML (a string without its quotes).
    Value(&'static str),
    /// A default computed from other keys (its text).
    Derived(&'static str),
    /// Optional, but only together with the other key named.
    With(&'static str),
}

/// Which kinds of its table take a key.
#[derive(Debug)]
pub(crate) enum Takes {
    /// Every kind (or the table has no kinds).
    Every,
    /// The kinds labelled so: a kind's selector values joined by spaces (`closed-loop bando`);
    /// a label names every kind it starts (`closed-loop`).
    Only(&'static [&'static str]),
    /// Every kind but the one labelled so, which accepts the key only as 0.
    ZeroFor(&'static str),
}

/// One key of the format.
#[derive(Debug)]
pub(crate) struct Key {
    /// Its table (empty for the top level).
    pub(crate) table: &'static str,
    /// Its name in the table.
    pub(crate) key: &'static str,
    /// Its symbol in the model (`L`, `α`), shown after the key in range errors, or empty.
    pub(crate) symbol: &'static str,
    /// What it accepts.
    pub(crate) domain: Domain,
    /// What its absence means.
    pub(crate) absent: Absent,
    /// Which kinds take it.
    pub(crate) takes: Takes,
    /// What it means, with its unit where it has one (for the README).
    pub(crate) meaning: &'static str,
}

use Absent::{Derived, Required, Value, With};
use Domain::{Int, Names, Real, RunName, Steps};
use Lo::{Above, Any, AtLeast};
use Takes::{Every, Only, ZeroFor};

const fn real(lo: Lo) -> Domain {
    Real { lo, below: None }
}

const fn int(min: i64) -> Domain {
    Int { min, max: None }
}

/// The rule of `name`, as the messages say it.
pub(crate) const NAME_RULE: &str =
    "a string of 1 to 255 characters A-Z a-z 0-9 . _ - (not starting with .)";

/// Every key of the format, in the order of the format (the messages list a table's keys in
/// this order).
pub(crate) static KEYS: [Key; 39] = [
    Key {
        table: "",
        key: "name",
        symbol: "",
        domain: RunName,
        absent: Required,
        takes: Every,
        meaning: "the run's name, also its output folder `runs/<name>`",
    },
    Key {
        table: "road",
        key: "vehicles",
        symbol: "N",
        domain: int(2),
        absent: Required,
        takes: Every,
        meaning: "the number of vehicles on the ring",
    },
    Key {
        table: "road",
        key: "length",
        symbol: "L",
        domain: real(Above(0.0)),
        absent: Required,
        takes: Every,
        meaning: "the length of the ring road",
    },
    Key {
        table: "model",
        key: "alpha",
        symbol: "α",
        domain: real(AtLeast(0.0)),
        absent: Required,
        takes: Every,
        meaning: "the stiffness of the potential (αx)²/2",
    },
    Key {
        table: "model",
        key: "beta",
        symbol: "β",
        domain: real(AtLeast(0.0)),
        absent: Required,
        takes: Every,
        meaning: "the speed alignment",
    },
    Key {
        table: "model",
        key: "sigma",
        symbol: "σ",
        domain: real(AtLeast(0.0)),
        absent: Required,
        takes: Every,
        meaning: "the noise volatility",
    },
    Key {
        table: "model",
        key: "potential",
        symbol: "",
        domain: Names(&[
            name("quadratic", "U = (αx)²/2"),
            name("log-barrier", "U = (αx)²/2 − κ ln(x − d), x > d"),
        ]),
        absent: Value("quadratic"),
        takes: Every,
        meaning: "the potential U of the gaps",
    },
    Key {
        table: "model",
        key: "barrier",
        symbol: "κ",
        domain: real(Above(0.0)),
        absent: Required,
        takes: Only(&["log-barrier"]),
        meaning: "the strength of the log barrier",
    },
    Key {
        table: "model",
        key: "contact",
        symbol: "d",
        domain: Real { lo: AtLeast(0.0), below: Some("L/N") },
        absent: Required,
        takes: Only(&["log-barrier"]),
        meaning: "the contact distance: the barrier keeps every gap above it",
    },
    Key {
        table: "control",
        key: "kind",
        symbol: "",
        domain: Names(&[
            name("none", "no control, γ = 0"),
            name("open-loop", "u_n = x"),
            name("closed-loop", "u_n = V(Δq_n)"),
        ]),
        absent: Required,
        takes: Every,
        meaning: "the control u_n",
    },
    Key {
        table: "control",
        key: "function",
        symbol: "",
        domain: Names(&[
            name("linear", "V = (h − ℓ)/T"),
            name("bando", "V = (v_max/2)[tanh((h − h_c)/w) + tanh(h_c/w)]"),
            name("saturated", "V = min(v_max, max(0, (h − ℓ)/T))"),
            name("tanh", "V = V1 + V2 tanh(C1 (h − l_c) − C2) (Helbing & Tilch 1998; V < 0 kept)"),
            name(
                "cosine",
                "V = (v_max/2)(1 − cos(π (h − h_st)/(h_go − h_st))) between h_st and h_go, 0 \
                 below, v_max above (Orosz et al. 2009)",
            ),
        ]),
        absent: Value("linear"),
        takes: Only(&["closed-loop"]),
        meaning: "the speed function V of the gap h",
    },
    Key {
        table: "control",
        key: "gamma",
        symbol: "γ",
        domain: real(Above(0.0)),
        absent: Required,
        takes: ZeroFor("none"),
        meaning: "the relaxation rate to u_n",
    },
    Key {
        table: "control",
        key: "time_gap",
        symbol: "T",
        domain: real(Above(0.0)),
        absent: Required,
        takes: Only(&["closed-loop linear", "closed-loop saturated"]),
        meaning: "the time gap",
    },
    Key {
        table: "control",
        key: "vehicle_length",
        symbol: "ℓ",
        domain: real(AtLeast(0.0)),
        absent: Required,
        takes: Only(&["closed-loop linear", "closed-loop saturated"]),
        meaning: "the vehicle length: V = 0 at h = ℓ",
    },
    Key {
        table: "control",
        key: "max_speed",
        symbol: "v_max",
        domain: real(Above(0.0)),
        absent: Required,
        takes: Only(&["closed-loop bando", "closed-loop saturated", "closed-loop cosine"]),
        meaning: "the largest speed of V",
    },
    Key {
        table: "control",
        key: "critical_gap",
        symbol: "h_c",
        domain: real(Any),
        absent: Required,
        takes: Only(&["closed-loop bando"]),
        meaning: "the gap of V's inflection",
    },
    Key {
        table: "control",
        key: "width",
        symbol: "w",
        domain: real(Above(0.0)),
        absent: Value("1"),
        takes: Only(&["closed-loop bando"]),
        meaning: "the width of V's step",
    },
    Key {
        table: "control",
        key: "v1",
        symbol: "V1",
        domain: real(Any),
        absent: Required,
        takes: Only(&["closed-loop tanh"]),
        meaning: "V1: the speed at V's inflection (Helbing & Tilch: 6.75 m/s)",
    },
    Key {
        table: "control",
        key: "v2",
        symbol: "V2",
        domain: real(Above(0.0)),
        absent: Required,
        takes: Only(&["closed-loop tanh"]),
        meaning: "V2: half the range of V, V → V1 + V2 as h → ∞ (Helbing & Tilch: 7.91 m/s)",
    },
    Key {
        table: "control",
        key: "c1",
        symbol: "C1",
        domain: real(Above(0.0)),
        absent: Required,
        takes: Only(&["closed-loop tanh"]),
        meaning: "C1: the steepness of V, per unit of gap (Helbing & Tilch: 0.13 1/m)",
    },
    Key {
        table: "control",
        key: "c2",
        symbol: "C2",
        domain: real(Any),
        absent: Required,
        takes: Only(&["closed-loop tanh"]),
        meaning: "C2: the shift of V's inflection to h = l_c + C2/C1 (Helbing & Tilch: 1.57)",
    },
    Key {
        table: "control",
        key: "l_c",
        symbol: "l_c",
        domain: real(AtLeast(0.0)),
        absent: Required,
        takes: Only(&["closed-loop tanh"]),
        meaning: "l_c: the vehicle length of V's fit (Helbing & Tilch: 5 m)",
    },
    Key {
        table: "control",
        key: "h_st",
        symbol: "h_st",
        domain: real(AtLeast(0.0)),
        absent: Required,
        takes: Only(&["closed-loop cosine"]),
        meaning: "h_st: the gap at and below which V = 0 (Orosz et al.: 5 m)",
    },
    Key {
        table: "control",
        key: "h_go",
        symbol: "h_go",
        domain: real(Above(0.0)),
        absent: Required,
        takes: Only(&["closed-loop cosine"]),
        meaning: "h_go: the gap at and above which V = v_max, > h_st (Orosz et al.: 35 m)",
    },
    Key {
        table: "control",
        key: "speed",
        symbol: "x",
        domain: real(Any),
        absent: Required,
        takes: Only(&["open-loop"]),
        meaning: "the target speed of the open loop",
    },
    Key {
        table: "initial",
        key: "kind",
        symbol: "",
        domain: Names(&[name("uniform", "equal gaps L/N")]),
        absent: Value("uniform"),
        takes: Every,
        meaning: "the initial condition",
    },
    Key {
        table: "initial",
        key: "speed",
        symbol: "",
        domain: real(Any),
        absent: Derived("the uniform-flow speed"),
        takes: Every,
        meaning: "the initial speed of every vehicle",
    },
    Key {
        table: "initial",
        key: "mode",
        symbol: "j",
        domain: Int { min: 1, max: Some("N - 1") },
        absent: With("initial.amplitude"),
        takes: Every,
        meaning: "the Fourier mode of a perturbed start: gaps L/N + a cos(2πj(n−1)/N)",
    },
    Key {
        table: "initial",
        key: "amplitude",
        symbol: "a",
        domain: real(Any),
        absent: With("initial.mode"),
        takes: Every,
        meaning: "the amplitude of the perturbed start (under a log barrier every initial gap > d)",
    },
    Key {
        table: "time",
        key: "dt",
        symbol: "δt",
        domain: real(Above(0.0)),
        absent: Required,
        takes: Every,
        meaning: "the time step",
    },
    Key {
        table: "time",
        key: "horizon",
        symbol: "",
        domain: Steps("a number >= time.dt, a whole number of steps"),
        absent: Required,
        takes: Every,
        meaning: "the end of the run",
    },
    Key {
        table: "time",
        key: "record_every",
        symbol: "",
        domain: Steps("a whole number of steps dividing time.horizon"),
        absent: Required,
        takes: Every,
        meaning: "the interval between record times",
    },
    Key {
        table: "time",
        key: "scheme",
        symbol: "",
        domain: Names(&[
            Name {
                name: "euler-maruyama",
                note: "the paper's scheme",
                meaning: "the paper's scheme",
            },
            name("exact", "the exact Gaussian transition (the linear model only)"),
            name("baoab", "the BAOAB splitting"),
        ]),
        absent: Value("euler-maruyama"),
        takes: Every,
        meaning: "the integrator",
    },
    Key {
        table: "time",
        key: "noise",
        symbol: "",
        domain: Names(&[
            name("gaussian", "standard normals (the only one with \"exact\")"),
            name("two-point", "ξ = ±1, probability 1/2 each (weak order 1)"),
            name(
                "three-point",
                "ξ = ±c (c ≈ √3), probability ⌊2³²/6⌋/2³² ≈ 1/6 each, 0 otherwise (weak order 2 with baoab)",
            ),
        ]),
        absent: Value("gaussian"),
        takes: Every,
        meaning: "the law of the increments ξ of the scheme (Kloeden & Platen §14.1)",
    },
    Key {
        table: "ensemble",
        key: "replicas",
        symbol: "",
        domain: int(1),
        absent: Required,
        takes: Every,
        meaning: "the number of replicas",
    },
    Key {
        table: "ensemble",
        key: "seed",
        symbol: "",
        domain: Int { min: 0, max: Some("2^63 - 1") },
        absent: Required,
        takes: Every,
        meaning: "the seed of the counter-based streams",
    },
    Key {
        table: "analysis",
        key: "stationary_from",
        symbol: "",
        domain: Real { lo: AtLeast(0.0), below: Some("time.horizon") },
        absent: Derived("0.4 × time.horizon"),
        takes: Every,
        meaning: "the start of the window for limit estimates",
    },
    Key {
        table: "analysis",
        key: "transient",
        symbol: "",
        domain: Names(&[
            name("stepwise", "the moment recursion step by step (value-stable)"),
            name(
                "per-record",
                "one jump of S steps per record with each mode's S-step map (faster on long rings; its own rounding)",
            ),
        ]),
        absent: Value("stepwise"),
        takes: Every,
        meaning: "how the theory computes the scheme's exact transient moments",
    },
    Key {
        table: "analysis",
        key: "collision_gap",
        symbol: "",
        domain: real(AtLeast(0.0)),
        absent: Derived("ℓ (linear or saturated closed loop), d (log barrier), 0 otherwise"),
        takes: Every,
        meaning: "the gap below which two vehicles have collided",
    },
];

/// The row of `table.key` (`table` empty for `name`).
pub(crate) fn key(table: &str, key: &str) -> Option<&'static Key> {
    KEYS.iter().find(|k| k.table == table && k.key == key)
}

/// The row of a key of the format named by the code (a test reads every one it names).
pub(crate) fn the(table: &str, name: &str) -> &'static Key {
    key(table, name).unwrap_or_else(|| unreachable!("{table}.{name} is a key of the format"))
}

/// What is allowed for a key, e.g. `a number > 0`.
pub(crate) fn what(table: &str, name: &str) -> String {
    key(table, name).map_or("a valid value".to_string(), Key::what)
}

/// The keys of a table, e.g. `vehicles, length`.
pub(crate) fn keys_of(table: &str) -> String {
    let keys: Vec<_> = KEYS.iter().filter(|k| k.table == table).map(|k| k.key).collect();
    keys.join(", ")
}

/// `table.key`, or `key` at the top level.
pub(crate) fn full(table: &str, key: &str) -> String {
    if table.is_empty() { key.to_string() } else { format!("{table}.{key}") }
}

/// "a", "a or b", "a, b or c".
fn or_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// Labels of kinds as one phrase, their common first word once: `closed-loop linear or
/// saturated`.
fn labels_phrase(labels: &[&str]) -> String {
    let first = |l: &str| l.split(' ').next().unwrap_or("").to_string();
    let head = first(labels[0]);
    let shared =
        labels.len() > 1 && labels.iter().all(|l| first(l) == head && l.len() > head.len());
    if shared {
        let rest: Vec<String> = labels.iter().map(|l| l[head.len() + 1..].to_string()).collect();
        format!("{head} {}", or_list(&rest))
    } else {
        or_list(&labels.iter().map(|l| l.to_string()).collect::<Vec<_>>())
    }
}

impl Lo {
    /// Whether `x` (finite) is in the range.
    pub(crate) fn holds(self, x: f64) -> bool {
        match self {
            Any => true,
            Above(lo) => x > lo,
            AtLeast(lo) => x >= lo,
        }
    }
}

impl Key {
    /// `table.key`, or `name`.
    pub(crate) fn full(&self) -> String {
        full(self.table, self.key)
    }

    /// The key as range errors name it: with its symbol, `road.length (L)`.
    pub(crate) fn param(&self) -> String {
        if self.symbol.is_empty() {
            self.full()
        } else {
            format!("{} ({})", self.full(), self.symbol)
        }
    }

    /// The TOML type of its value.
    pub(crate) fn ty(&self) -> Ty {
        match self.domain {
            RunName | Names(_) => Ty::Str,
            Int { .. } => Ty::Int,
            Real { .. } | Steps(_) => Ty::Real,
        }
    }

    /// The allowed names of a string key (empty for other keys).
    pub(crate) fn names(&self) -> Vec<&'static str> {
        match self.domain {
            Names(names) => names.iter().map(|n| n.name).collect(),
            _ => Vec::new(),
        }
    }

    /// Its default value, if it has a fixed one.
    pub(crate) fn default(&self) -> Option<&'static str> {
        match self.absent {
            Value(v) => Some(v),
            _ => None,
        }
    }

    /// The range as the range errors say it after "must be": `> 0`, `>= 0 and < L/N`, `an
    /// integer >= 2`, `a finite number`.
    pub(crate) fn range(&self) -> String {
        match self.domain {
            RunName => NAME_RULE.to_string(),
            Int { min, max: None } => format!("an integer >= {min}"),
            Int { min, max: Some(max) } => format!("an integer from {min} to {max}"),
            Real { lo: Any, below: None } => "a finite number".to_string(),
            Real { lo: Any, below: Some(b) } => format!("< {b}"),
            Real { lo, below } => {
                let lo = match lo {
                    Above(x) => format!("> {x}"),
                    AtLeast(x) => format!(">= {x}"),
                    Any => unreachable!("matched above"),
                };
                match below {
                    None => lo,
                    Some(b) => format!("{lo} and < {b}"),
                }
            }
            Steps(rule) => rule.to_string(),
            Names(_) => self.values(),
        }
    }

    /// What it accepts, without the kinds: `a number > 0`, `"quadratic" (the default) or
    /// "log-barrier"`.
    pub(crate) fn values(&self) -> String {
        match self.domain {
            Real { lo: Above(_) | AtLeast(_), .. } => format!("a number {}", self.range()),
            Names(names) => {
                let default = self.default().filter(|_| names.len() > 1);
                let shown: Vec<String> = names
                    .iter()
                    .map(|n| {
                        let mut notes: Vec<&str> = Vec::new();
                        if !n.note.is_empty() {
                            notes.push(n.note);
                        }
                        if default == Some(n.name) {
                            notes.push("the default");
                        }
                        if notes.is_empty() {
                            format!("{:?}", n.name)
                        } else {
                            format!("{:?} ({})", n.name, notes.join(", "))
                        }
                    })
                    .collect();
                or_list(&shown)
            }
            _ => self.range(),
        }
    }

    /// The kinds that take it, as a phrase (`closed-loop linear or saturated`), if not all.
    fn kinds_phrase(&self) -> Option<String> {
        match self.takes {
            Only(labels) => Some(labels_phrase(labels)),
            Every | ZeroFor(_) => None,
        }
    }

    /// What is allowed, as the messages of a missing key or a wrong type say it: `a number > 0
    /// (default 1), closed-loop bando only`.
    pub(crate) fn what(&self) -> String {
        let mut what = self.values();
        if let (Value(v), Real { .. } | Int { .. }) = (&self.absent, &self.domain) {
            what.push_str(&format!(" (default {v})"));
        }
        if let Some(kinds) = self.kinds_phrase() {
            what.push_str(&format!(", {kinds} only"));
        }
        if let ZeroFor(label) = self.takes {
            what.push_str(&format!("; absent or 0 for kind {label:?}"));
        }
        match self.absent {
            Derived(_) => what.push_str(", optional"),
            With(other) => what.push_str(&format!(", with {other}")),
            Required | Value(_) => {}
        }
        what
    }

    /// The README's row.
    fn markdown_row(&self) -> String {
        let values = match self.domain {
            Names(names) => {
                let shown: Vec<String> =
                    names.iter().map(|n| format!("`{:?}`: {}", n.name, n.meaning)).collect();
                shown.join("; ")
            }
            _ => self.values(),
        };
        let absent = match self.absent {
            Required => "required".to_string(),
            Value(v) if self.ty() == Ty::Str => format!("`{v:?}`"),
            Value(v) => format!("`{v}`"),
            Derived(text) => text.to_string(),
            With(other) => format!("none; both or neither with `{other}`"),
        };
        let kinds = match self.takes {
            Every => String::new(),
            Only(_) => self.kinds_phrase().unwrap_or_default(),
            ZeroFor(label) => format!("all but {label:?} (there absent or 0)"),
        };
        let meaning = if self.symbol.is_empty() {
            self.meaning.to_string()
        } else {
            format!("{}: {}", self.symbol, self.meaning)
        };
        format!("| `{}` | {values} | {absent} | {kinds} | {meaning} |", self.full())
    }
}

/// The README's key table (Markdown): one row per key of the format, from the key table.
///
/// ```
/// let table = phcf_scenario::keys_markdown();
/// assert!(table.contains("| `road.length` | a number > 0 | required |"));
/// ```
pub fn keys_markdown() -> String {
    let mut out = String::from(
        "| key | values | if absent | kinds that take it | meaning |\n|---|---|---|---|---|\n",
    );
    for key in &KEYS {
        out.push_str(&key.markdown_row());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_texts_of_the_rows() {
        let what = |t, k| the(t, k).what();
        assert_eq!(what("control", "width"), "a number > 0 (default 1), closed-loop bando only");
        assert_eq!(
            what("control", "time_gap"),
            "a number > 0, closed-loop linear or saturated only"
        );
        assert_eq!(what("control", "gamma"), "a number > 0; absent or 0 for kind \"none\"");
        assert_eq!(
            what("control", "function"),
            r#""linear" (the default), "bando", "saturated", "tanh" or "cosine", closed-loop only"#
        );
        assert_eq!(
            what("time", "scheme"),
            r#""euler-maruyama" (the paper's scheme, the default), "exact" or "baoab""#
        );
        assert_eq!(what("initial", "kind"), r#""uniform""#);
        assert_eq!(what("initial", "mode"), "an integer from 1 to N - 1, with initial.amplitude");
        assert_eq!(
            what("analysis", "stationary_from"),
            "a number >= 0 and < time.horizon, optional"
        );
        assert_eq!(what("ensemble", "seed"), "an integer from 0 to 2^63 - 1");
        assert_eq!(the("model", "contact").param(), "model.contact (d)");
        assert_eq!(keys_of("road"), "vehicles, length");
    }

    #[test]
    fn the_rows_are_distinct_and_in_their_tables() {
        for (i, k) in KEYS.iter().enumerate() {
            assert!(
                k.table.is_empty() || TABLES.iter().any(|(t, _)| *t == k.table),
                "{}",
                k.full()
            );
            assert!(KEYS[i + 1..].iter().all(|o| o.full() != k.full()), "{} twice", k.full());
            assert!(!k.meaning.is_empty() && !k.meaning.contains('|'), "{}", k.full());
        }
        let stationary = the("analysis", "stationary_from");
        let Derived(text) = stationary.absent else { panic!("a derived default") };
        assert!(text.starts_with(&format!("{} ×", crate::STATIONARY_FRACTION)), "{text}");
    }
}
