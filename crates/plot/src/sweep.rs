//! Reading a sweep folder for its stability diagram: the cells of `sweep.parquet` (each swept
//! point with the estimate of one quantity and the cell's stability verdict), the sweep's base
//! scenario, and the theory at any point of the plane (the exact stability margin, the seed's
//! sufficient condition, the quantity's theory as `summary.parquet` computes it).

use crate::error::{PlotError, bad_input};
use phcf_ensemble::studies::grid::format_value;
use phcf_ensemble::{Estimators, Predictions, summary};
use phcf_output::schema::SWEEP_FILE;
use phcf_output::{Column, Table, read_table, run_ensemble};
use phcf_scenario::{self as scenario, Scenario};
use std::path::Path;

/// The quantity drawn by default.
pub const DEFAULT_QUANTITY: &str = "speed_variance_growth_rate";

/// One cell of the sweep: its point and the row of the quantity.
pub(crate) struct Cell {
    pub(crate) point: Vec<f64>,
    pub(crate) estimate: f64,
    pub(crate) std_error: f64,
    z: Option<f64>,
    stable: bool,
}

/// A sweep folder, read and checked.
pub(crate) struct Sweep {
    pub(crate) keys: Vec<String>,
    pub(crate) cells: Vec<Cell>,
    text: String,
    pub(crate) base: Scenario,
    pub(crate) quantity: String,
}

fn column<'a>(t: &'a Table, name: &str) -> Result<&'a Column, PlotError> {
    t.column(name)
        .ok_or_else(|| bad_input(format!("{SWEEP_FILE}: no column `{name}`: not a sweep")))
}

impl Sweep {
    pub(crate) fn read(dir: &Path, quantity: &str) -> Result<Sweep, PlotError> {
        let path = dir.join(SWEEP_FILE);
        let (t, meta) =
            read_table(&path).map_err(|e| bad_input(format!("{}: {e}", path.display())))?;
        let text = meta
            .get(phcf_output::KEY_SCENARIO)
            .cloned()
            .ok_or_else(|| bad_input(format!("{}: no phcf.scenario metadata", path.display())))?;
        let origin = format!("{} (phcf.scenario)", path.display());
        let base = scenario::parse(&text, &origin, &[]).map_err(|e| bad_input(e.to_string()))?;
        let names: Vec<&str> = t.columns.iter().map(|(n, _)| n.as_str()).collect();
        let q_at = names.iter().position(|n| *n == "quantity").unwrap_or(names.len());
        let keys: Vec<String> = names[1.min(q_at)..q_at].iter().map(|s| s.to_string()).collect();
        let (Column::U32(cell), Column::Utf8(q), Column::F64(est), Column::F64(se)) = (
            column(&t, "cell")?,
            column(&t, "quantity")?,
            column(&t, "estimate")?,
            column(&t, "std_error")?,
        ) else {
            return Err(bad_input(format!("{}: not a phcf sweep file", path.display())));
        };
        let Column::OptF64(z) = column(&t, "z")? else {
            return Err(bad_input(format!("{}: not a phcf sweep file", path.display())));
        };
        let key_cols: Vec<&[f64]> = keys
            .iter()
            .map(|k| match t.column(k) {
                Some(Column::F64(v)) => Ok(v.as_slice()),
                _ => Err(bad_input(format!("{}: key column `{k}` is not f64", path.display()))),
            })
            .collect::<Result<_, _>>()?;
        if !q.iter().any(|x| x == quantity) {
            let mut known: Vec<&str> = q.iter().map(String::as_str).collect();
            known.dedup();
            known.sort();
            known.dedup();
            return Err(bad_input(format!(
                "--quantity {quantity}: not in {}; one of {}",
                path.display(),
                known.join(", ")
            )));
        }
        let mut cells = Vec::new();
        for i in (0..q.len()).filter(|&i| q[i] == quantity) {
            let stable = (0..q.len())
                .find(|&j| cell[j] == cell[i] && q[j] == "stable")
                .is_some_and(|j| est[j] == 1.0);
            cells.push(Cell {
                point: key_cols.iter().map(|c| c[i]).collect(),
                estimate: est[i],
                std_error: se[i],
                z: z[i],
                stable,
            });
        }
        Ok(Sweep { keys, cells, text, base, quantity: quantity.to_string() })
    }

    /// The scenario at `point` (the swept keys set as `phcf sweep` sets them), if it is valid.
    pub(crate) fn at(&self, point: &[f64]) -> Option<Scenario> {
        let set = |(k, x): (&String, &f64)| format!("{k}={}", format_value(*x));
        let sets: Vec<String> = self.keys.iter().zip(point).map(set).collect();
        scenario::parse(&self.text, "", &sets).ok()
    }

    /// The exact stability margin at `point` (> 0 iff stable) and, for the closed loop,
    /// γT + 2(αT)² − 2; NaN where the parameters are invalid or have no linearisation.
    pub(crate) fn margins(&self, point: &[f64]) -> (f64, f64) {
        let Some(s) = self.at(point) else { return (f64::NAN, f64::NAN) };
        if matches!(s.model.control(), phcf_core::Control::Feedback { .. })
            && s.model.linearised().is_err()
        {
            return (f64::NAN, f64::NAN);
        }
        let st = phcf_theory::continuous::stability(&s.model);
        (st.margin, st.sufficient.map_or(f64::NAN, |c| c.value - 2.0))
    }

    /// The theory of the quantity at `point`, as summary.parquet computes it.
    pub(crate) fn theory(&self, point: &[f64]) -> Option<f64> {
        let s = self.at(point)?;
        let ens = run_ensemble(&s, 0, false);
        let p = Predictions::new(&ens);
        summary(&Estimators::new(&p), &p).into_iter().find(|r| r.quantity == self.quantity)?.theory
    }

    /// The base scenario's value of `key`.
    pub(crate) fn base_value(&self, key: &str) -> Option<f64> {
        let t: toml::Table = self.base.resolved.parse().ok()?;
        let (table, k) = key.split_once('.')?;
        let v = t.get(table)?.get(k)?;
        v.as_float().or(v.as_integer().map(|i| i as f64))
    }

    /// The subtitle: the fixed parameters (the swept keys are the axes, the values as typed),
    /// the perturbed start if any, the replicas and the time grid.
    pub(crate) fn subtitle(&self) -> String {
        let fixed: Vec<String> = [
            ("road.vehicles", "N"),
            ("road.length", "L"),
            ("model.alpha", "α"),
            ("model.beta", "β"),
            ("model.sigma", "σ"),
            ("control.gamma", "γ"),
            ("control.time_gap", "T"),
            ("control.vehicle_length", "ℓ"),
            ("control.max_speed", "v_max"),
            ("control.critical_gap", "h_c"),
            ("control.width", "w"),
        ]
        .iter()
        .filter(|(k, _)| !self.keys.iter().any(|x| x == k))
        .filter_map(|(k, sym)| self.base_value(k).map(|v| format!("{sym} = {v}")))
        .collect();
        let start = self.base.perturbation.map_or(String::new(), |(j, a)| {
            format!("; start: gaps L/N + {a} cos(2π·{j}(n − 1)/N)")
        });
        format!(
            "{}{start}; {} replicas per cell, δt = {}, t ≤ {}",
            fixed.join(", "),
            self.base.replicas,
            self.base.grid.dt(),
            self.base.grid.horizon()
        )
    }

    /// The legend of the sufficient boundary: the seed's condition, for a nonlinear model that
    /// of its linearisation at the uniform flow (T = 1/V'(h*), α² = U''(h*)).
    pub(crate) fn sufficient_label(&self) -> &'static str {
        if self.base.model.is_linear() {
            "sufficient γT + 2(αT)² = 2"
        } else {
            "sufficient, linearised: γ/V' + 2U''/V'² = 2"
        }
    }

    /// Whether cell `c` contradicts the theory by more than 3 standard errors.
    pub(crate) fn contradicts(&self, c: &Cell) -> bool {
        if self.quantity == DEFAULT_QUANTITY {
            let sig = 3.0 * c.std_error;
            (c.stable && c.estimate > sig) || (!c.stable && c.estimate < -sig)
        } else {
            c.z.is_some_and(|z| z.abs() > 3.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep_of(text: &str, keys: &[&str], sets: &[&str]) -> Sweep {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let base = scenario::parse(text, "", &sets).unwrap();
        Sweep {
            keys: keys.iter().map(|k| k.to_string()).collect(),
            cells: Vec::new(),
            text: text.to_string(),
            base,
            quantity: DEFAULT_QUANTITY.to_string(),
        }
    }

    /// Bando's model over (γ, v_max): the subtitle names its speed function's fixed keys (not
    /// the linear law's T and ℓ, which it has not), prints a small σ as typed (not rounded to
    /// 0) and the perturbed start; the sufficient boundary is labelled as the linearisation's.
    /// The seed's closed loop keeps the seed's label and its T and ℓ.
    #[test]
    fn the_nonlinear_model_is_labelled_as_such() {
        let bando = sweep_of(
            include_str!("../../../scenarios/bando.toml"),
            &["control.gamma", "control.max_speed"],
            &["model.sigma=0.000001", "initial.mode=1", "initial.amplitude=0.0001"],
        );
        let sub = bando.subtitle();
        for part in ["σ = 0.000001", "h_c = 7.05", "w = 1;", "+ 0.0001 cos(2π·1(n − 1)/N)"] {
            assert!(sub.contains(part), "{part:?} not in {sub:?}");
        }
        for absent in ["T =", "ℓ =", "γ =", "v_max ="] {
            assert!(!sub.contains(absent), "{absent:?} in {sub:?}");
        }
        assert!(bando.sufficient_label().contains("linearised: γ/V'"));
        let seed = sweep_of(
            include_str!("../../../scenarios/closed-loop.toml"),
            &["control.gamma", "model.alpha"],
            &[],
        );
        assert_eq!(seed.sufficient_label(), "sufficient γT + 2(αT)² = 2");
        let sub = seed.subtitle();
        assert!(sub.contains("T = ") && sub.contains("ℓ = ") && !sub.contains("start"), "{sub}");
    }
}
