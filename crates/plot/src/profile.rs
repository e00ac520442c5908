//! The stability diagram of a sweep over one key: the estimate ± 2 SE against the key, the
//! theory of the quantity (as `summary.parquet`'s `theory` column computes it) on the fine
//! grid, and the stability boundary as vertical lines where the exact margin changes sign.

use crate::diagram::Diagram;
use crate::style::{
    Area, BOUNDARY, DrawResult, LABEL, REPLICA, Swatch, THEORY, TICK, pieces, sci, tick,
};
use plotters::prelude::*;

impl Diagram {
    pub(crate) fn profile<DB: DrawingBackend>(
        &self,
        body: &Area<DB>,
        entries: &mut Vec<(Swatch, String)>,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let s = &self.sweep;
        let mut chart = self.chart(body, 30, 90)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.08))
            .x_desc(s.keys[0].as_str())
            .y_desc(s.quantity.as_str())
            .x_label_formatter(&tick)
            .y_label_formatter(&sci)
            .axis_desc_style(LABEL)
            .label_style(TICK)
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
        entries.push((Swatch::Line(BOUNDARY, 3), "exact stability boundary (phcf-theory)".into()));
        let xs: Vec<f64> = self.curve.iter().map(|c| c.0).collect();
        let theory: Vec<f64> = self.curve.iter().map(|c| c.1.unwrap_or(f64::NAN)).collect();
        for p in pieces(&xs, &theory).into_iter().filter(|p| p.len() > 1) {
            chart.draw_series(std::iter::once(PathElement::new(p, THEORY.stroke_width(2))))?;
        }
        entries.push((Swatch::Line(THEORY, 2), "theory".into()));
        for c in &s.cells {
            let (x, e, d) = (c.point[0], c.estimate, 2.0 * c.std_error);
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, e - d), (x, e + d)],
                REPLICA.stroke_width(2),
            )))?;
            chart.draw_series(std::iter::once(Circle::new((x, e), 4, REPLICA.filled())))?;
            if s.contradicts(c) {
                chart.draw_series(std::iter::once(Cross::new((x, e), 9, BLACK.stroke_width(2))))?;
            }
        }
        entries.push((Swatch::Dot(REPLICA), "estimate ± 2 SE".into()));
        let bad = s.cells.iter().filter(|c| s.contradicts(c)).count();
        entries.push((Swatch::Cross, format!("contradicts theory by > 3 SE ({bad} cells)")));
        Ok(())
    }
}
