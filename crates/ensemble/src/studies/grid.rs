//! The grid of a sweep: the `--grid` axes (`table.key=START:STOP:COUNT` or `table.key=v1,v2,…`),
//! their product as numbered cells, and each cell's overrides and seed.
//!
//! - `START:STOP:COUNT` is COUNT ≥ 1 values linearly spaced from START to STOP (START < STOP
//!   when COUNT > 1): x_i = ((COUNT − 1 − i)·START + i·STOP)/(COUNT − 1), i = 0 … COUNT − 1,
//!   rounded to 15 significant decimal digits, so both ends are exact and every point is the
//!   f64 of its decimal as typed (`0.4:2.4:11` gives 0.4, 0.6, …, 2.2, 2.4, not
//!   2.1999999999999997); COUNT = 1 is START alone.
//! - `v1,v2,…` is the list, in order (each value once).
//! - Cells are numbered 0 … C − 1 in row-major order: the first axis varies slowest, the last
//!   fastest. Cell c sets each key with `--set table.key=value`, after the sweep's own `--set`s;
//!   a whole number |x| < 2⁵³ is written as a TOML integer (so integer keys such as
//!   `road.vehicles` can be swept and real keys read it exactly), any other number in Rust's
//!   shortest round-trip form, so the value the cell runs with is the f64 of its column.

use crate::EnsembleError;

fn invalid(message: impl Into<String>) -> EnsembleError {
    EnsembleError::Invalid(message.into())
}

/// One axis of the grid: a scenario key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// `table.key`, e.g. `control.gamma`.
    pub key: String,
    /// The values, in order.
    pub values: Vec<f64>,
    /// The `--grid` text as given.
    pub given: String,
}

/// The product of the axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The axes, in the order given (the first varies slowest).
    pub axes: Vec<Axis>,
    cells: u32,
}

/// The cell-seed family of `--independent-cells` ("SWEE"): its tag and the seed of a cell are
/// defined with every other stream family in `phcf_core::families`.
pub use phcf_core::{CELL_SEED_WORD, cell_seed};

/// A value as the text of a `--set`: a whole number |x| < 2⁵³ as an integer, otherwise the
/// shortest text that reads back as the same f64.
pub fn format_value(x: f64) -> String {
    if x == x.trunc() && x.abs() < 9_007_199_254_740_992.0 {
        format!("{}", x as i64)
    } else {
        format!("{x:?}")
    }
}

impl Grid {
    /// Parses the `--grid` texts: at least one, each key once, every key a numeric scenario key
    /// by `numeric`: Ok(true) for a key whose value is a number, Ok(false) for a key of another
    /// type, Err(why) for no key of the format (phcf-scenario's `is_numeric_key`).
    pub fn parse(
        given: &[String],
        numeric: &dyn Fn(&str) -> Result<bool, String>,
    ) -> Result<Grid, EnsembleError> {
        if given.is_empty() {
            return Err(invalid(
                "phcf sweep: no --grid given: give at least one --grid table.key=START:STOP:COUNT \
                 or table.key=v1,v2,…",
            ));
        }
        let mut axes: Vec<Axis> = Vec::new();
        for text in given {
            let axis = parse_axis(text, numeric)?;
            if let Some(first) = axes.iter().find(|a| a.key == axis.key) {
                return Err(invalid(format!(
                    "--grid {text}: the key {} is already swept by --grid {}: give each key once",
                    axis.key, first.given
                )));
            }
            axes.push(axis);
        }
        let mut cells: u64 = 1;
        for a in &axes {
            cells *= a.values.len() as u64;
            if cells > u64::from(u32::MAX) {
                return Err(invalid(format!(
                    "--grid: the grid has more than 2^32 - 1 cells (at {})",
                    a.given
                )));
            }
        }
        Ok(Grid { axes, cells: cells as u32 })
    }

    /// The number of cells C.
    pub fn cells(&self) -> u32 {
        self.cells
    }

    /// The value of each axis at cell `cell` (< C).
    pub fn point(&self, cell: u32) -> Vec<f64> {
        let mut rest = cell as usize;
        let mut point = vec![0.0; self.axes.len()];
        for (k, a) in self.axes.iter().enumerate().rev() {
            point[k] = a.values[rest % a.values.len()];
            rest /= a.values.len();
        }
        point
    }

    /// The `--set table.key=value` overrides of cell `cell`, one per axis.
    pub fn sets(&self, cell: u32) -> Vec<String> {
        let point = self.point(cell);
        self.axes.iter().zip(point).map(|(a, x)| format!("{}={}", a.key, format_value(x))).collect()
    }

    /// `table.key=value, …` of cell `cell`, for messages.
    pub fn describe(&self, cell: u32) -> String {
        self.sets(cell).join(", ")
    }
}

/// `x` rounded to 15 significant decimal digits (the most a decimal keeps through an f64), so
/// that a grid point is the f64 of its decimal as typed: 2.1999999999999997 becomes 2.2.
fn snap(x: f64) -> f64 {
    format!("{x:.14e}").parse().expect("a formatted float parses")
}

fn parse_axis(
    text: &str,
    numeric: &dyn Fn(&str) -> Result<bool, String>,
) -> Result<Axis, EnsembleError> {
    let bad = |why: String| invalid(format!("--grid {text}: {why}"));
    const FORM: &str = "expected table.key=START:STOP:COUNT or table.key=v1,v2,…";
    let (key, spec) = text.split_once('=').ok_or_else(|| bad(format!("no `=`; {FORM}")))?;
    let (key, spec) = (key.trim(), spec.trim());
    if key.is_empty() {
        return Err(bad(format!("the key is empty; {FORM}")));
    }
    if spec.is_empty() {
        return Err(bad(format!("no values; {FORM}")));
    }
    check_key(key, numeric).map_err(bad)?;
    let number = |s: &str, what: &str| -> Result<f64, EnsembleError> {
        let s = s.trim();
        match s.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(bad(format!("{what} `{s}` is not a finite number"))),
        }
    };
    let values = if spec.contains(':') {
        let parts: Vec<&str> = spec.split(':').collect();
        let [start, stop, count] = parts[..] else {
            return Err(bad(format!("`{spec}` is not START:STOP:COUNT")));
        };
        let (start, stop) = (number(start, "START")?, number(stop, "STOP")?);
        let count: u32 = match count.trim().parse::<i64>() {
            Ok(n) if n >= 1 && n <= i64::from(u32::MAX) => n as u32,
            _ => return Err(bad(format!("COUNT `{}` must be an integer >= 1", count.trim()))),
        };
        if count > 1 && start >= stop {
            return Err(bad(format!(
                "START = {start} must be < STOP = {stop} when COUNT = {count} > 1"
            )));
        }
        let n1 = f64::from(count - 1);
        (0..count)
            .map(|i| {
                if count == 1 {
                    start
                } else {
                    let i = f64::from(i);
                    snap(((n1 - i) * start + i * stop) / n1)
                }
            })
            .collect::<Vec<f64>>()
    } else {
        let mut values = Vec::new();
        for v in spec.split(',') {
            let x = number(v, "value")?;
            if values.contains(&x) {
                return Err(bad(format!("the value {x} appears twice")));
            }
            values.push(x);
        }
        values
    };
    Ok(Axis { key: key.to_string(), values, given: text.to_string() })
}

/// The key must be a key of the scenario format whose value is a number (string keys such as
/// `name` or `control.kind` cannot be swept).
fn check_key(key: &str, numeric: &dyn Fn(&str) -> Result<bool, String>) -> Result<(), String> {
    match numeric(key)? {
        true => Ok(()),
        false => Err(format!("`{key}` is not a numeric scenario key (only numbers can be swept)")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A few keys of the scenario format, as phcf-scenario's `is_numeric_key` answers.
    fn numeric(key: &str) -> Result<bool, String> {
        match key {
            "control.gamma" | "control.time_gap" | "model.alpha" => Ok(true),
            "control.kind" | "name" => Ok(false),
            _ => Err(format!("`{key}` is not a key")),
        }
    }

    fn grid(axes: &[&str]) -> Result<Grid, EnsembleError> {
        Grid::parse(&axes.iter().map(|s| s.to_string()).collect::<Vec<_>>(), &numeric)
    }

    #[test]
    fn linear_axes_are_exact_at_both_ends_and_as_typed() {
        let g = grid(&["control.gamma=0:1:11"]).unwrap();
        let typed = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0];
        assert_eq!(g.axes[0].values, typed);
        let g = grid(&["control.gamma=0.5:2:4"]).unwrap();
        assert_eq!(g.axes[0].values, [0.5, 1.0, 1.5, 2.0]);
        assert_eq!(grid(&["model.alpha=0.3:0.3:1"]).unwrap().axes[0].values, [0.3]);
        let g = grid(&["control.time_gap=0.4:2.4:11", "model.alpha=0.1:1.1:11"]).unwrap();
        for (axis, first, step) in [(&g.axes[0], 0.4, 0.2), (&g.axes[1], 0.1, 0.1)] {
            for (i, x) in axis.values.iter().enumerate() {
                let decimal: f64 = format!("{:.1}", first + step * i as f64).parse().unwrap();
                assert_eq!(*x, decimal, "{}: point {i}", axis.key);
            }
        }
    }

    #[test]
    fn cells_are_row_major_with_the_first_axis_slowest() {
        let g = grid(&["control.gamma=1,2", "control.time_gap=0.5:1.5:3"]).unwrap();
        assert_eq!(g.cells(), 6);
        assert_eq!(g.point(0), [1.0, 0.5]);
        assert_eq!(g.point(2), [1.0, 1.5]);
        assert_eq!(g.point(3), [2.0, 0.5]);
        assert_eq!(g.sets(4), ["control.gamma=2", "control.time_gap=1"]);
    }

    #[test]
    fn values_read_back_as_the_same_f64() {
        for x in [0.1, 1.0 / 3.0, 1e-7, 2.5e300, -4.0, 141.0, 1e16] {
            let t = format_value(x);
            // An integer text (no `.`, no exponent) for whole numbers, so TOML reads an integer.
            assert_eq!(x == x.trunc() && x.abs() < 1e15, t.parse::<i64>().is_ok(), "{t}");
            assert_eq!(t.parse::<f64>(), Ok(x), "{t}");
        }
    }

    #[test]
    fn bad_grids_are_refused() {
        for bad in [
            vec![],
            vec!["control.gamma="],
            vec!["control.gamma=1:2:0"],
            vec!["control.gamma=2:1:3"],
            vec!["control.gamma=1:1:3"],
            vec!["control.gama=1:2:3"],
            vec!["control.kind=1,2"],
            vec!["name=1,2"],
            vec!["control.gamma=1,2", "control.gamma=3"],
            vec!["control.gamma=1,x"],
            vec!["control.gamma=1,1"],
            vec!["control.gamma=1:2"],
            vec!["control.gamma=1:inf:2"],
        ] {
            assert!(grid(&bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn cell_seeds_are_distinct_and_in_range() {
        let seeds: std::collections::BTreeSet<u64> = (0..1000).map(|c| cell_seed(1, c)).collect();
        assert_eq!(seeds.len(), 1000);
        assert!(seeds.iter().all(|&s| s < 1 << 63));
        assert_ne!(cell_seed(1, 0), cell_seed(2, 0));
    }
}
