//! `phcf plot DIR` on a sweep folder: the stability diagram, `stability.png` and `.svg`.
//!
//! - Two swept keys: a heat map of the chosen quantity of `sweep.parquet` (default
//!   `speed_variance_growth_rate`), one rectangle per cell reaching half-way to its neighbours,
//!   on a diverging colour map centred on 0 (blue < 0 < red, symmetric about 0). Over it the
//!   exact stability boundary of phcf-theory (the zero line of [`phcf_theory::stability`]'s
//!   margin, traced by marching squares on a 161 × 161 grid over the plot, not only at the
//!   cells) and, for the closed loop, the seed's sufficient boundary γT + 2(αT)² = 2 (grey;
//!   for a nonlinear model that of its linearisation at the uniform flow).
//!   A cross marks each cell whose estimate contradicts the theory by more than 3 standard
//!   errors: for the growth rate of V, a stable cell whose estimate exceeds +3 SE or an unstable
//!   one below −3 SE; for any other quantity, |z| > 3. A ring marks the point of the sweep's
//!   scenario (for `scenarios/closed-loop.toml`, the seed's Fig. 3).
//! - One swept key: the estimate ± 2 SE against the key, the theory of the quantity (as
//!   `summary.parquet`'s `theory` column computes it) on 121 points, and the stability
//!   boundary as vertical lines.

use crate::fail::{Fail, bad_input};
use crate::plot::{encode_png, register_fonts, write_figure};
use crate::sweep::SWEEP_FILE;
use phcf_ensemble::studies::grid::format_value;
use phcf_ensemble::{Estimators, Predictions, summary};
use phcf_output::{Column, Table, read_table};
use phcf_scenario::{self as scenario, Scenario};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::error::Error;
use std::path::{Path, PathBuf};

/// The quantity drawn by default.
pub const DEFAULT_QUANTITY: &str = "speed_variance_growth_rate";
/// The pixel size of `stability.png`.
pub const SIZE: (u32, u32) = (1100, 860);
/// Points per axis of the fine grid the boundaries are traced on.
const FINE: usize = 161;

type DrawResult = Result<(), Box<dyn Error>>;

/// True when `dir` holds a sweep (`sweep.parquet`).
pub fn is_sweep(dir: &Path) -> bool {
    dir.join(SWEEP_FILE).is_file()
}

/// One cell of the sweep: its point and the row of the quantity.
struct Cell {
    point: Vec<f64>,
    estimate: f64,
    std_error: f64,
    z: Option<f64>,
    stable: bool,
}

/// A sweep folder, read and checked.
struct Sweep {
    keys: Vec<String>,
    cells: Vec<Cell>,
    text: String,
    base: Scenario,
    quantity: String,
}

fn column<'a>(t: &'a Table, name: &str) -> Result<&'a Column, Fail> {
    t.column(name)
        .ok_or_else(|| bad_input(format!("{SWEEP_FILE}: no column `{name}`: not a sweep")))
}

impl Sweep {
    fn read(dir: &Path, quantity: &str) -> Result<Sweep, Fail> {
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

    /// The scenario at `point` (the swept keys set), if it is valid.
    fn at(&self, point: &[f64]) -> Option<Scenario> {
        let sets: Vec<String> =
            self.keys.iter().zip(point).map(|(k, x)| format!("{k}={}", format_value(*x))).collect();
        scenario::parse(&self.text, "", &sets).ok()
    }

    /// The exact stability margin at `point` (> 0 iff stable) and, for the closed loop,
    /// γT + 2(αT)² − 2; NaN where the parameters are invalid or have no linearisation.
    fn margins(&self, point: &[f64]) -> (f64, f64) {
        let Some(s) = self.at(point) else { return (f64::NAN, f64::NAN) };
        if matches!(s.model.control(), phcf_core::Control::Feedback { .. })
            && s.model.linearised().is_err()
        {
            return (f64::NAN, f64::NAN);
        }
        let st = phcf_theory::stability(&s.model);
        (st.margin, st.sufficient.map_or(f64::NAN, |c| c.value - 2.0))
    }

    /// The theory of the quantity at `point`, as summary.parquet computes it.
    fn theory(&self, point: &[f64]) -> Option<f64> {
        let s = self.at(point)?;
        let ens = crate::results::ensemble(&s, 0, false);
        let p = Predictions::new(&ens);
        summary(&Estimators::new(&p), &p).into_iter().find(|r| r.quantity == self.quantity)?.theory
    }

    /// The base scenario's value of `key`.
    fn base_value(&self, key: &str) -> Option<f64> {
        let t: toml::Table = self.base.resolved.parse().ok()?;
        let (table, k) = key.split_once('.')?;
        let v = t.get(table)?.get(k)?;
        v.as_float().or(v.as_integer().map(|i| i as f64))
    }

    /// The subtitle: the fixed parameters (the swept keys are the axes, the values as typed),
    /// the perturbed start if any, the replicas and the time grid.
    fn subtitle(&self) -> String {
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
    fn sufficient_label(&self) -> &'static str {
        if self.base.model.is_linear() {
            "sufficient γT + 2(αT)² = 2"
        } else {
            "sufficient, linearised: γ/V' + 2U''/V'² = 2"
        }
    }

    /// Whether cell `c` contradicts the theory by more than 3 standard errors.
    fn contradicts(&self, c: &Cell) -> bool {
        if self.quantity == DEFAULT_QUANTITY {
            let sig = 3.0 * c.std_error;
            (c.stable && c.estimate > sig) || (!c.stable && c.estimate < -sig)
        } else {
            c.z.is_some_and(|z| z.abs() > 3.0)
        }
    }
}

/// Draws the stability diagram of the sweep folder `dir` into `out` (default `dir`).
pub fn plot(dir: &Path, out: Option<&Path>, quantity: Option<&str>) -> Result<(), Fail> {
    let sweep = Sweep::read(dir, quantity.unwrap_or(DEFAULT_QUANTITY))?;
    if !(1..=2).contains(&sweep.keys.len()) {
        return Err(bad_input(format!(
            "{}: the diagram needs one or two swept keys; this sweep has {} ({})",
            dir.display(),
            sweep.keys.len(),
            sweep.keys.join(", ")
        )));
    }
    let out = out.map_or_else(|| dir.to_path_buf(), Path::to_path_buf);
    std::fs::create_dir_all(&out)
        .map_err(|e| bad_input(format!("--out {}: cannot create it: {e}", out.display())))?;
    register_fonts()?;
    let fig = Figure::new(sweep);
    for path in save(&out, &fig)? {
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// The diagram with its theory computed.
struct Figure {
    sweep: Sweep,
    x: (f64, f64),
    y: (f64, f64),
    /// Two keys: the margins on the fine grid, `fine[i][j]` at the i-th x and the j-th y.
    fine: Vec<Vec<(f64, f64)>>,
    /// One key: (x, theory, margin) on the fine grid.
    curve: Vec<(f64, Option<f64>, f64)>,
}

/// The range of an axis: half a step beyond the first and last value.
fn span(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    v.dedup();
    let n = v.len();
    if n == 1 {
        let h = 0.5 * v[0].abs().max(1.0);
        return (v[0] - h, v[0] + h);
    }
    (v[0] - 0.5 * (v[1] - v[0]), v[n - 1] + 0.5 * (v[n - 1] - v[n - 2]))
}

fn lin(r: (f64, f64), i: usize, n: usize) -> f64 {
    r.0 + (r.1 - r.0) * i as f64 / (n - 1) as f64
}

impl Figure {
    fn new(sweep: Sweep) -> Figure {
        let x = span(sweep.cells.iter().map(|c| c.point[0]).collect());
        let two = sweep.keys.len() == 2;
        let y;
        let (mut fine, mut curve) = (Vec::new(), Vec::new());
        if two {
            y = span(sweep.cells.iter().map(|c| c.point[1]).collect());
            fine = (0..FINE)
                .map(|i| {
                    (0..FINE).map(|j| sweep.margins(&[lin(x, i, FINE), lin(y, j, FINE)])).collect()
                })
                .collect();
        } else {
            curve = (0..121)
                .map(|i| {
                    let p = [lin(x, i, 121)];
                    (p[0], sweep.theory(&p), sweep.margins(&p).0)
                })
                .collect();
            let vals = sweep
                .cells
                .iter()
                .flat_map(|c| [c.estimate - 2.0 * c.std_error, c.estimate + 2.0 * c.std_error])
                .chain(curve.iter().filter_map(|c| c.1))
                .filter(|v| v.is_finite());
            let (lo, hi) =
                vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
            let pad = if hi > lo { 0.06 * (hi - lo) } else { 0.5 };
            y = if lo.is_finite() { (lo - pad, hi + pad) } else { (-1.0, 1.0) };
        }
        Figure { sweep, x, y, fine, curve }
    }

    /// The zero line of the `pick`ed margin on the fine grid, as segments.
    fn contour(&self, pick: fn(&(f64, f64)) -> f64) -> Vec<[(f64, f64); 2]> {
        let f: Vec<Vec<f64>> = self.fine.iter().map(|row| row.iter().map(pick).collect()).collect();
        zero_line(self.x, self.y, &f)
    }
}

/// The zero line of `f`, sampled at `f[i][j]` on the n × n grid spanning `x` × `y`, as segments
/// (marching squares: on each edge of a square whose ends have opposite signs, the linear
/// interpolate of the zero; two crossings make a segment, four make two). NaN samples are
/// skipped.
fn zero_line(x: (f64, f64), y: (f64, f64), f: &[Vec<f64>]) -> Vec<[(f64, f64); 2]> {
    let n = f.len();
    let at = |i: usize, j: usize| (lin(x, i, n), lin(y, j, n));
    let mut segs = Vec::new();
    for i in 0..n.saturating_sub(1) {
        for j in 0..n - 1 {
            let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let mut pts = Vec::new();
            for k in 0..4 {
                let (a, b) = (corners[k], corners[(k + 1) % 4]);
                let (fa, fb) = (f[a.0][a.1], f[b.0][b.1]);
                if fa.is_finite() && fb.is_finite() && (fa > 0.0) != (fb > 0.0) {
                    let w = fa / (fa - fb);
                    let (pa, pb) = (at(a.0, a.1), at(b.0, b.1));
                    pts.push((pa.0 + w * (pb.0 - pa.0), pa.1 + w * (pb.1 - pa.1)));
                }
            }
            for pair in pts.chunks_exact(2) {
                segs.push([pair[0], pair[1]]);
            }
        }
    }
    segs
}

/// Blue (< 0), white (0), red (> 0): `v` in −1 ..= 1.
fn diverging(v: f64) -> RGBColor {
    if !v.is_finite() {
        return RGBColor(190, 190, 190);
    }
    let v = v.clamp(-1.0, 1.0);
    let (end, t) = if v < 0.0 { ((33, 102, 172), -v) } else { ((178, 24, 43), v) };
    let mix = |a: u8| (255.0 + (f64::from(a) - 255.0) * t).round() as u8;
    RGBColor(mix(end.0), mix(end.1), mix(end.2))
}

fn tick(v: &f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".to_string() } else { s.to_string() }
}

fn sci(v: &f64) -> String {
    if *v == 0.0 { "0".into() } else { format!("{v:.2e}") }
}

const FONT: &str = "sans-serif";
const BOUNDARY: RGBColor = RGBColor(0, 0, 0);
const SUFFICIENT: RGBColor = RGBColor(90, 90, 90);
const POINTS: RGBColor = RGBColor(31, 90, 180);
const THEORY: RGBColor = RGBColor(210, 30, 30);

impl Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let s = &self.sweep;
        let (top, rest) = root.split_vertically(64);
        let (body, legend) = rest.split_vertically(rest.dim_in_pixel().1 - 50);
        let w = top.dim_in_pixel().0 as i32;
        let centred = |size: u32| {
            TextStyle::from((FONT, size).into_font()).pos(Pos::new(HPos::Center, VPos::Top))
        };
        top.draw(&Text::new(
            format!("Stability diagram of {}: {}", s.base.name, s.quantity),
            (w / 2, 8),
            centred(22),
        ))?;
        top.draw(&Text::new(s.subtitle(), (w / 2, 39), centred(16)))?;
        let mut entries: Vec<(u8, String)> = Vec::new();
        if s.keys.len() == 2 {
            self.heat_map(&body, &mut entries)?;
        } else {
            self.profile(&body, &mut entries)?;
        }
        // The legend row.
        let style = TextStyle::from((FONT, 14).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
        let widths: Vec<i32> = entries
            .iter()
            .map(|(_, t)| legend.estimate_text_size(t, &style).map_or(120, |(w, _)| w as i32))
            .collect();
        let total: i32 = widths.iter().map(|w| w + 32 + 28).sum();
        let (lw, lh) = legend.dim_in_pixel();
        let (mut x, y) = ((lw as i32 - total).max(0) / 2, lh as i32 / 2);
        for ((kind, text), tw) in entries.iter().zip(widths) {
            match kind {
                0 => legend
                    .draw(&PathElement::new(vec![(x, y), (x + 26, y)], BOUNDARY.stroke_width(3)))?,
                1 => legend.draw(&PathElement::new(
                    vec![(x, y), (x + 26, y)],
                    SUFFICIENT.stroke_width(2),
                ))?,
                2 => legend.draw(&Cross::new((x + 13, y), 6, BLACK.stroke_width(2)))?,
                3 => legend.draw(&Circle::new((x + 13, y), 7, BLACK.stroke_width(2)))?,
                4 => legend.draw(&Circle::new((x + 13, y), 4, POINTS.filled()))?,
                _ => legend
                    .draw(&PathElement::new(vec![(x, y), (x + 26, y)], THEORY.stroke_width(2)))?,
            }
            legend.draw(&Text::new(text.clone(), (x + 32, y), style.clone()))?;
            x += 32 + tw + 28;
        }
        Ok(())
    }

    fn heat_map<DB: DrawingBackend>(
        &self,
        body: &DrawingArea<DB, Shift>,
        entries: &mut Vec<(u8, String)>,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let s = &self.sweep;
        let (plot, bar) = body.split_horizontally(body.dim_in_pixel().0 - 130);
        let mut chart = ChartBuilder::on(&plot)
            .margin(12)
            .margin_right(24)
            .x_label_area_size(48)
            .y_label_area_size(70)
            .build_cartesian_2d(self.x.0..self.x.1, self.y.0..self.y.1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(s.keys[0].as_str())
            .y_desc(s.keys[1].as_str())
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style((FONT, 16))
            .label_style((FONT, 14))
            .draw()?;
        let limit =
            s.cells.iter().map(|c| c.estimate.abs()).filter(|v| v.is_finite()).fold(0.0, f64::max);
        let limit = if limit > 0.0 { limit } else { 1.0 };
        // Each cell reaches half-way to its neighbours along each axis.
        let edges = |k: usize, v: f64, r: (f64, f64)| {
            let mut vals: Vec<f64> = s.cells.iter().map(|c| c.point[k]).collect();
            vals.sort_by(f64::total_cmp);
            vals.dedup();
            let i = vals.iter().position(|&x| x == v).expect("a cell value");
            let lo = if i == 0 { r.0 } else { 0.5 * (vals[i - 1] + v) };
            let hi = if i + 1 == vals.len() { r.1 } else { 0.5 * (vals[i + 1] + v) };
            (lo, hi)
        };
        let rect = |c: &Cell| {
            let (x0, x1) = edges(0, c.point[0], self.x);
            let (y0, y1) = edges(1, c.point[1], self.y);
            [(x0, y0), (x1, y1)]
        };
        chart.draw_series(
            s.cells.iter().map(|c| Rectangle::new(rect(c), diverging(c.estimate / limit).filled())),
        )?;
        chart.draw_series(
            s.cells
                .iter()
                .map(|c| Rectangle::new(rect(c), RGBColor(200, 200, 200).stroke_width(1))),
        )?;
        let exact = self.contour(|m| m.0);
        chart.draw_series(
            exact.iter().map(|seg| PathElement::new(seg.to_vec(), BOUNDARY.stroke_width(3))),
        )?;
        entries.push((0, "exact stability boundary (phcf-theory)".into()));
        let sufficient = self.contour(|m| m.1);
        if self.fine.iter().flatten().any(|m| m.1.is_finite()) {
            chart.draw_series(
                sufficient
                    .iter()
                    .map(|seg| PathElement::new(seg.to_vec(), SUFFICIENT.stroke_width(2))),
            )?;
            entries.push((1, s.sufficient_label().into()));
        }
        let bad: Vec<&Cell> = s.cells.iter().filter(|c| s.contradicts(c)).collect();
        chart.draw_series(
            bad.iter().map(|c| Cross::new((c.point[0], c.point[1]), 9, BLACK.stroke_width(2))),
        )?;
        entries.push((2, format!("contradicts theory by > 3 SE ({} cells)", bad.len())));
        if let (Some(bx), Some(by)) = (s.base_value(&s.keys[0]), s.base_value(&s.keys[1])) {
            chart.draw_series(std::iter::once(Circle::new((bx, by), 9, BLACK.stroke_width(2))))?;
            let name = format!("scenario {} ({}, {})", s.base.name, tick(&bx), tick(&by));
            entries.push((3, name));
        }
        // The colour bar.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(12)
            .margin_bottom(60)
            .margin_right(12)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..1.0, -limit..limit)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(s.quantity.as_str())
            .y_label_formatter(&|v: &f64| sci(&if v.abs() < 1e-9 * limit { 0.0 } else { *v }))
            .axis_desc_style((FONT, 14))
            .label_style((FONT, 12))
            .draw()?;
        const LEVELS: usize = 64;
        let step = 2.0 * limit / LEVELS as f64;
        cb.draw_series((0..LEVELS).map(|k| {
            let a = -limit + step * k as f64;
            Rectangle::new(
                [(0.0, a), (1.0, a + step)],
                diverging((a + 0.5 * step) / limit).filled(),
            )
        }))?;
        Ok(())
    }

    fn profile<DB: DrawingBackend>(
        &self,
        body: &DrawingArea<DB, Shift>,
        entries: &mut Vec<(u8, String)>,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let s = &self.sweep;
        let mut chart = ChartBuilder::on(body)
            .margin(12)
            .margin_right(30)
            .x_label_area_size(48)
            .y_label_area_size(90)
            .build_cartesian_2d(self.x.0..self.x.1, self.y.0..self.y.1)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.08))
            .x_desc(s.keys[0].as_str())
            .y_desc(s.quantity.as_str())
            .x_label_formatter(&tick)
            .y_label_formatter(&sci)
            .axis_desc_style((FONT, 16))
            .label_style((FONT, 14))
            .draw()?;
        // The stability boundary: where the exact margin changes sign.
        for w in self.curve.windows(2) {
            let (a, b) = (w[0].2, w[1].2);
            if a.is_finite() && b.is_finite() && (a > 0.0) != (b > 0.0) {
                let x = w[0].0 + a / (a - b) * (w[1].0 - w[0].0);
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x, self.y.0), (x, self.y.1)],
                    BOUNDARY.stroke_width(2),
                )))?;
            }
        }
        entries.push((0, "exact stability boundary (phcf-theory)".into()));
        let mut piece = Vec::new();
        let mut pieces = Vec::new();
        for &(x, t, _) in &self.curve {
            match t {
                Some(t) if t.is_finite() => piece.push((x, t)),
                _ => pieces.push(std::mem::take(&mut piece)),
            }
        }
        pieces.push(piece);
        for p in pieces.into_iter().filter(|p| p.len() > 1) {
            chart.draw_series(std::iter::once(PathElement::new(p, THEORY.stroke_width(2))))?;
        }
        entries.push((5, "theory".into()));
        for c in &s.cells {
            let (x, e, d) = (c.point[0], c.estimate, 2.0 * c.std_error);
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, e - d), (x, e + d)],
                POINTS.stroke_width(2),
            )))?;
            chart.draw_series(std::iter::once(Circle::new((x, e), 4, POINTS.filled())))?;
            if s.contradicts(c) {
                chart.draw_series(std::iter::once(Cross::new((x, e), 9, BLACK.stroke_width(2))))?;
            }
        }
        entries.push((4, "estimate ± 2 SE".into()));
        let bad = s.cells.iter().filter(|c| s.contradicts(c)).count();
        entries.push((2, format!("contradicts theory by > 3 SE ({bad} cells)")));
        Ok(())
    }
}

/// Renders the figure as `stability.png` and `stability.svg` into `out`, each under a
/// temporary name then renamed.
fn save(out: &Path, fig: &Figure) -> Result<Vec<PathBuf>, Fail> {
    let fail = |e: Box<dyn Error>| Fail::Io(format!("stability: {e}"));
    let mut rgb = vec![255u8; 3 * SIZE.0 as usize * SIZE.1 as usize];
    (|| -> DrawResult {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        fig.draw(&root)?;
        root.present()?;
        Ok(())
    })()
    .map_err(fail)?;
    let png = encode_png(&rgb, SIZE).map_err(|e| fail(e.into()))?;
    let mut svg = String::new();
    (|| -> DrawResult {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        fig.draw(&root)?;
        root.present()?;
        Ok(())
    })()
    .map_err(fail)?;
    write_figure(out, "stability", png, svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The seed's sufficient boundary γT + 2(αT)² = 2 at α = 0.5, traced on the diagram's grid,
    /// lies on the exact curve T(γ) = −γ + √(γ² + 4) (the positive root of T²/2 + γT − 2 = 0)
    /// to within the interpolation error of a grid step, and crosses the whole γ range.
    #[test]
    fn the_zero_line_lies_on_the_sufficient_boundary() {
        let (x, y) = ((0.1, 2.3), (0.3, 2.5));
        let f: Vec<Vec<f64>> = (0..FINE)
            .map(|i| {
                let g = lin(x, i, FINE);
                (0..FINE)
                    .map(|j| {
                        let t = lin(y, j, FINE);
                        g * t + 0.5 * t * t - 2.0
                    })
                    .collect()
            })
            .collect();
        let segs = zero_line(x, y, &f);
        let h = (y.1 - y.0) / (FINE - 1) as f64;
        // Along γ, f is linear: crossings there are exact. Along T, linear interpolation errs
        // by at most (h²/8)·|∂²f/∂T²| = h²/8 in value, so by h²/8 / min|∂f/∂T| in T, with
        // ∂f/∂T = γ + T ≥ 2 on the curve: h²/16. Checked against h² (no rounding worry).
        for (g, t) in segs.iter().flatten() {
            let exact = -g + (g * g + 4.0).sqrt();
            assert!((t - exact).abs() < h * h, "γ = {g}: T = {t}, exact {exact}");
        }
        let xs: Vec<f64> = segs.iter().flatten().map(|p| p.0).collect();
        let span = xs.iter().cloned().fold(f64::INFINITY, f64::min)
            ..xs.iter().cloned().fold(0.0, f64::max);
        assert!(span.start < x.0 + 0.02 && span.end > x.1 - 0.02, "{span:?}");
        assert!(zero_line(x, y, &vec![vec![1.0; FINE]; FINE]).is_empty());
    }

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
            include_str!("../scenarios/bando.toml"),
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
            include_str!("../scenarios/closed-loop.toml"),
            &["control.gamma", "model.alpha"],
            &[],
        );
        assert_eq!(seed.sufficient_label(), "sufficient γT + 2(αT)² = 2");
        let sub = seed.subtitle();
        assert!(sub.contains("T = ") && sub.contains("ℓ = ") && !sub.contains("start"), "{sub}");
    }
}
