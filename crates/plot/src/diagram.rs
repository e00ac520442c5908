//! The stability diagram of a sweep folder, `stability.png` and `.svg`: with two swept keys a
//! heat map of the quantity beside the theory's stability boundaries (`heat_map.rs`), with one
//! the estimates against the theory (`profile.rs`); the title, the subtitle of the fixed
//! parameters and the legend row are drawn here.

use crate::error::{PlotError, bad_input};
use crate::save::{Draw, save};
use crate::style::{Area, DrawResult, Swatch, Tx, legend_row, register_fonts, titled};
use crate::sweep::Sweep;
use crate::zero_line::{lin, zero_line};
use phcf_output::schema::SWEEP_FILE;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// The pixel size of `stability.png` (and the SVG's size in px).
pub const STABILITY_SIZE: (u32, u32) = (1100, 860);
/// Points per axis of the fine grid the boundaries are traced on.
pub(crate) const FINE: usize = 161;

/// True when `dir` holds a sweep (`sweep.parquet`).
pub fn is_sweep(dir: &Path) -> bool {
    dir.join(SWEEP_FILE).is_file()
}

/// Draws the stability diagram of the sweep folder `dir` for `quantity` (a quantity of
/// `summary.parquet`, e.g. [`DEFAULT_QUANTITY`](crate::DEFAULT_QUANTITY)) into the folder
/// `out` (created if needed); returns the paths written, `stability.png` then `.svg`.
///
/// The sweep must have one or two swept keys; the scenario and the theory at the points
/// between the cells are those `phcf sweep` would run there. A folder that cannot give the diagram is an
/// [`ErrorKind::BadInput`](crate::ErrorKind::BadInput) error, with nothing written.
pub fn stability_diagram(
    dir: &Path,
    out: &Path,
    quantity: &str,
) -> Result<Vec<PathBuf>, PlotError> {
    let sweep = Sweep::read(dir, quantity)?;
    if !(1..=2).contains(&sweep.keys.len()) {
        return Err(bad_input(format!(
            "{}: the diagram needs one or two swept keys; this sweep has {} ({})",
            dir.display(),
            sweep.keys.len(),
            sweep.keys.join(", ")
        )));
    }
    std::fs::create_dir_all(out)
        .map_err(|e| bad_input(format!("--out {}: cannot create it: {e}", out.display())))?;
    register_fonts()?;
    save(out, "stability", STABILITY_SIZE, &Diagram::new(sweep))
}

/// The diagram with its theory computed.
pub(crate) struct Diagram {
    pub(crate) sweep: Sweep,
    pub(crate) x: (f64, f64),
    pub(crate) y: (f64, f64),
    /// Two keys: the margins on the fine grid, `fine[i][j]` at the i-th x and the j-th y.
    pub(crate) fine: Vec<Vec<(f64, f64)>>,
    /// One key: (x, theory, margin) on the fine grid.
    pub(crate) curve: Vec<(f64, Option<f64>, f64)>,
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

impl Diagram {
    fn new(sweep: Sweep) -> Diagram {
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
        Diagram { sweep, x, y, fine, curve }
    }

    /// The zero line of the `pick`ed margin on the fine grid, as polylines.
    pub(crate) fn contour(&self, pick: fn(&(f64, f64)) -> f64) -> Vec<Vec<(f64, f64)>> {
        let f: Vec<Vec<f64>> = self.fine.iter().map(|row| row.iter().map(pick).collect()).collect();
        zero_line(self.x, self.y, &f)
    }

    /// The chart of either diagram on `area`, over the diagram's ranges: `right` pixels of
    /// margin on the right and `y_labels` pixels of y labels (the rest is the same in both).
    pub(crate) fn chart<'a, DB: DrawingBackend>(
        &self,
        area: &'a Area<DB>,
        right: u32,
        y_labels: u32,
    ) -> Result<DiagramChart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
        ChartBuilder::on(area)
            .margin(12)
            .margin_right(right)
            .x_label_area_size(48)
            .y_label_area_size(y_labels)
            .build_cartesian_2d(self.x.0..self.x.1, self.y.0..self.y.1)
    }
}

/// The chart of a stability diagram: the swept key(s) against the quantity or the second key.
pub(crate) type DiagramChart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

impl Draw for Diagram {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, tx: Tx) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let s = &self.sweep;
        let title = format!("Stability diagram of {}: {}", s.base.name, s.quantity);
        let rest = titled(root, tx, &title, &s.subtitle())?;
        let (body, legend) = rest.split_vertically(rest.dim_in_pixel().1 - 50);
        let mut entries: Vec<(Swatch, String)> = Vec::new();
        if s.keys.len() == 2 {
            self.heat_map(&body, &mut entries)?;
        } else {
            self.profile(&body, &mut entries)?;
        }
        legend_row(&legend, tx, &entries)
    }
}
