//! The stability diagram of a sweep over two keys: a heat map of the quantity, one rectangle
//! per cell reaching half-way to its neighbours, on a diverging colour map centred on 0 (blue
//! < 0 < red, symmetric about 0), with a colour bar. Over it the exact stability boundary of
//! phcf-theory (the zero line of [`phcf_theory::continuous::stability`]'s margin on the fine grid, not only
//! at the cells) and, for the closed loop, the seed's sufficient boundary γT + 2(αT)² = 2
//! (grey; for a nonlinear model that of its linearisation at the uniform flow). A cross marks
//! each cell whose estimate contradicts the theory by more than 3 standard errors, a ring the
//! point of the sweep's scenario.

use crate::diagram::Diagram;
use crate::style::{
    Area, BOUNDARY, DrawResult, FONT, LABEL, SUFFICIENT, Swatch, TICK, diverging, sci, tick,
};
use crate::sweep::Cell;
use plotters::prelude::*;

impl Diagram {
    pub(crate) fn heat_map<DB: DrawingBackend>(
        &self,
        body: &Area<DB>,
        entries: &mut Vec<(Swatch, String)>,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let s = &self.sweep;
        let (plot, bar) = body.split_horizontally(body.dim_in_pixel().0 - 130);
        let mut chart = self.chart(&plot, 24, 70)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(s.keys[0].as_str())
            .y_desc(s.keys[1].as_str())
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style(LABEL)
            .label_style(TICK)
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
            exact.iter().map(|seg| PathElement::new(seg.clone(), BOUNDARY.stroke_width(3))),
        )?;
        entries.push((Swatch::Line(BOUNDARY, 3), "exact stability boundary (phcf-theory)".into()));
        let sufficient = self.contour(|m| m.1);
        if self.fine.iter().flatten().any(|m| m.1.is_finite()) {
            chart.draw_series(
                sufficient
                    .iter()
                    .map(|seg| PathElement::new(seg.clone(), SUFFICIENT.stroke_width(2))),
            )?;
            entries.push((Swatch::Line(SUFFICIENT, 2), s.sufficient_label().into()));
        }
        let bad: Vec<&Cell> = s.cells.iter().filter(|c| s.contradicts(c)).collect();
        chart.draw_series(
            bad.iter().map(|c| Cross::new((c.point[0], c.point[1]), 9, BLACK.stroke_width(2))),
        )?;
        entries
            .push((Swatch::Cross, format!("contradicts theory by > 3 SE ({} cells)", bad.len())));
        if let (Some(bx), Some(by)) = (s.base_value(&s.keys[0]), s.base_value(&s.keys[1])) {
            chart.draw_series(std::iter::once(Circle::new((bx, by), 9, BLACK.stroke_width(2))))?;
            let name = format!("scenario {} ({}, {})", s.base.name, tick(&bx), tick(&by));
            entries.push((Swatch::Ring, name));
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
            .axis_desc_style(TICK)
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
}
